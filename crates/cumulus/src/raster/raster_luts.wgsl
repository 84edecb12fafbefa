// What the tile pass (raster.wgsl) and the particle shading pass (particle_shading.wgsl) share:
// the particle LUTs' parameters (Rasterizer::new) and the light each particle receives.

#import bindings
#import phase
#import scattering_lookup

struct RasterLuts {
    od_dim: vec4f,
    phase: PhaseParams,
    // The reference particle's mean density over its ball: the homogeneous stand-in for the
    // scattering LUTs' optical radius.
    mean_fill: f32,
    // The phase function's mean cosine g and forward-peak fraction f (field::transport).
    mean_cosine: f32,
    forward_fraction: f32,
    _pad: f32,
    scattering: ScatteringLutInfo,
}

@group(1) @binding(10) var<uniform> luts: RasterLuts;

// The largest finite f16 (the halves of the shading and of the tile pass's targets).
const MAX_HALF: f32 = 65504.0;

// The light that reaches one particle, the same for every pixel that shades it.
struct ParticleShading {
    // Diffuse radiance of the sky and the ground (an isotropic source, field::transport) at the
    // particle's centre, and how it changes per metre toward the sun, as six f16: centre r, g |
    // centre b, change r | change g, b (diffuse_at).
    diffuse: vec3u,
    // The LUTs' single scattering (before the phase function) and multiple scattering toward
    // the eye along the particle's central chord, per unit of that chord's stand-in opacity:
    // two f16, the same for every pixel of the particle.
    scattered: u32,
    // The sun's illuminance at the particle as a fraction of the top of the atmosphere's, per
    // channel, and the transmittance of the sun's beam to it through other particles (its LUT
    // terms scale it; f16: r, g | b, beam).
    sun_fraction: vec2u,
    // The sun's light diffused by other particles toward the eye, per unit of the sun's
    // illuminance at the particle, at its centre and per metre toward the sun (two f16): the
    // particle's own, read where the shared grid holds too little (shared_sunlight).
    sun_own: u32,
    // The optical depth of the cloud under the particle and the share of its own slab's light
    // the cloud round it returns (two f16), as the shading pass's light step measured them for
    // its shade step (particle_shading.wgsl's depth_below and returned_share); the tile pass
    // does not read them. The record is 32 bytes (Rasterizer's SHADING_BYTES).
    below: u32,
}

// The sky's and the ground's diffuse radiance of the particle centred at `center`, shaded as
// `light`, at world point `at` inside it: linear along the sun's ray through it, never negative.
fn diffuse_at(light: ParticleShading, center: vec3f, toward_sun: vec3f, at: vec3f) -> vec3f {
    let a = unpack2x16float(light.diffuse.x);
    let b = unpack2x16float(light.diffuse.y);
    let c = unpack2x16float(light.diffuse.z);
    return max(vec3f(a, b.x) + vec3f(b.y, c) * dot(at - center, toward_sun), vec3f(0.0));
}

// The particle's own diffused sunlight at `at` (per unit sun illuminance), linear along the
// sun's ray, never negative.
fn own_sunlight_at(light: ParticleShading, center: vec3f, toward_sun: vec3f, at: vec3f) -> f32 {
    let s = unpack2x16float(light.sun_own);
    return max(s.x + s.y * dot(at - center, toward_sun), 0.0);
}

// The sun's illuminance at the particle (lux per channel).
fn sun_at_particle(light: ParticleShading) -> vec3f {
    let a = unpack2x16float(light.sun_fraction.x);
    let b = unpack2x16float(light.sun_fraction.y);
    return vec3f(a, b.x) * frame.sun_illuminance.xyz;
}

// The transmittance of the sun's beam to the particle through the other particles.
fn own_beam(light: ParticleShading) -> f32 {
    return unpack2x16float(light.sun_fraction.y).y;
}

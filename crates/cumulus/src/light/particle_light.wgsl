// Light between particles (cumulus-core field::transport is the CPU twin; docs/lighting.md):
// the column of cloud along the sun's ray through a particle, as a conservative two-stream
// (Eddington) slab in scaled optical depth s = (1 - g) tau.

#import math

// Lowest sun elevation sine the vertical column uses (transport::MIN_SUN_SINE).
const MIN_SUN_SINE: f32 = 0.1;

struct ParticleLight {
    // Transmittance of the sun's beam that the particle's LUT terms scale.
    beam: f32,
    // Diffuse radiance of sunlight scattered in other particles, per unit sun illuminance.
    sun_diffuse: f32,
    // Its first moment along the sunlight's direction (negative: flowing back toward the sun).
    sun_flux: f32,
    // Mean radiance of sky light, per unit horizontal sky irradiance.
    sky: f32,
    // Mean radiance of light from the ground, per unit of its upward exitance.
    ground: f32,
}

// Mean radiance (times pi, per unit incident flux) at scaled depth s_above of a conservative
// slab with s_below beneath: (s_b + 2/3) / (s_a + s_b + 4/3).
fn slab_mean_radiance(s_above: f32, s_below: f32) -> f32 {
    return (s_below + 2.0 / 3.0) / (s_above + s_below + 4.0 / 3.0);
}

// The same for a collimated beam along the slab's axis instead of diffuse light, the beam
// decaying as exp(-s) in the scaled depth: the diffuse part of the mean radiance (the beam not
// counted), (5 - (5 - e^-S)(s_a + 2/3) / (S + 4/3) - 3 e^-s_a) / 4; 1/2 at the top of a thick
// slab, where the diffuse-light form gives 1 (transport::slab_mean_radiance_collimated).
fn slab_mean_radiance_collimated(s_above: f32, s_below: f32) -> f32 {
    let s = s_above + s_below;
    return 0.25 * (5.0 - (5.0 - exp(-s)) * (s_above + 2.0 / 3.0) / (s + 4.0 / 3.0) - 3.0 * exp(-s_above));
}

// First moments I1 of the two slab fields (I = I0 + mu I1, times pi per unit flux):
// transport::slab_first_moment and slab_first_moment_collimated.
fn slab_first_moment(s_above: f32, s_below: f32) -> f32 {
    return 1.0 / (s_above + s_below + 4.0 / 3.0);
}

fn slab_first_moment_collimated(s_above: f32, s_below: f32) -> f32 {
    let s = s_above + s_below;
    return 0.25 * ((5.0 - exp(-s)) / (s + 4.0 / 3.0) - 3.0 * exp(-s_above));
}

// The sun's diffused light travelling along cosine mu from the sunlight's direction, toward an
// eye at vertical cosine `up` from the particle: the mean plus the moment of the light a sunlit
// face reflects back toward the sun's side, seen through the tops' area projected toward the eye
// (transport::sun_diffuse_toward).
fn sun_diffuse_toward(light: ParticleLight, mu: f32, up: f32) -> f32 {
    return light.sun_diffuse + max(-mu, 0.0) * max(up, 0.0) * max(-light.sun_flux, 0.0);
}

// Total transmittance of a conservative slab of scaled vertical depth s for a beam at cosine mu.
fn slab_transmittance(s: f32, mu_in: f32) -> f32 {
    let mu = max(mu_in, 0.02);
    return ((2.0 / 3.0 + mu) + (2.0 / 3.0 - mu) * exp(-s / mu)) / (4.0 / 3.0 + s);
}

// The share of the diffused sunlight that cloud far along the sun's ray lets through which
// reaches what lies under it, min(1, 2 sin e) (transport::far_diffuse_share): the rest leaves
// the layer through its top and base before it gets there under a low sun.
fn far_diffuse_share(sun_sine: f32) -> f32 {
    return clamp(2.0 * sun_sine, 0.0, 1.0);
}

// Transmittance of the sun's beam through other particles' optical depth `above` toward the sun,
// the forward-peak fraction f of their scattering counted as unscattered (similarity).
fn sun_beam(above: f32, f: f32) -> f32 {
    return exp(-(1.0 - f) * above);
}

// The mean radiance (times pi) that the particle's own slab holds of its beam at `along`, per
// unit of the beam: what particle_light takes out of the column's light because the particle's
// LUTs hold its own light, a lone sphere's (particle_shading.wgsl gives part of it back).
fn own_slab_radiance(own: f32, g: f32, along: f32) -> f32 {
    let k = 1.0 - g;
    return slab_mean_radiance_collimated(0.5 * k * own * (1.0 - along), 0.5 * k * own * (1.0 + along));
}

// `above`: other particles' optical depth toward the sun; `near`: the same toward and away from
// the sun weighted by nearness (the cloud the particle exchanges diffused light with); `own`:
// the particle's optical diameter; g: the phase function's mean cosine; f: its forward-peak
// fraction; sun_sine: the sun's elevation sine at the particle; `along`: where in the particle,
// from -1 at the side away from the sun to +1 at its sunward side (its own depth splits there
// between above and below, so the diffuse light of a stack of particles runs on from one to the
// next instead of stepping at each particle's outline).
fn particle_light(above: f32, near: vec2f, own: f32, g: f32, f: f32, sun_sine: f32, along: f32) -> ParticleLight {
    let k = 1.0 - g;
    let beam = sun_beam(above, f);
    let own_above = 0.5 * k * own * (1.0 - along);
    let own_below = 0.5 * k * own * (1.0 + along);
    // Farther cloud toward the sun screens the near cloud: what it lets through, direct or
    // diffuse, lights it.
    let far = k * max(above - near.x, 0.0);
    // Sunlight reaches the near column collimated where the far cloud lets it through
    // unscattered, diffuse for the rest of what it transmits: of that, far_diffuse_share.
    let collimated = exp(-far);
    let diffused = (slab_transmittance(far, 1.0) - collimated) * far_diffuse_share(sun_sine);
    let s_above = k * near.x + own_above;
    let s_below = k * near.y + own_below;
    let environment = collimated * slab_mean_radiance_collimated(s_above, s_below)
        + diffused * slab_mean_radiance(s_above, s_below);
    let self_radiance = own_slab_radiance(own, g, along);
    let sun_diffuse = max(environment - beam * self_radiance, 0.0) * INV_PI;
    let sun_flux = (collimated * slab_first_moment_collimated(s_above, s_below)
        + diffused * slab_first_moment(s_above, s_below)
        - beam * slab_first_moment_collimated(own_above, own_below)) * INV_PI;
    let mu = max(sun_sine, MIN_SUN_SINE);
    let up = k * near.x * mu + own_above;
    let down = k * near.y * mu + own_below;
    return ParticleLight(
        beam,
        sun_diffuse,
        sun_flux,
        slab_mean_radiance(up, down) * INV_PI,
        slab_mean_radiance(down, up) * INV_PI,
    );
}

// Ground irradiance under a column of optical depth tau along the sun: (sun, sky) per unit sun
// illuminance and per unit sky irradiance (transport::ground_irradiance).
fn ground_irradiance(tau: f32, g: f32, sun_sine: f32) -> vec2f {
    let k = 1.0 - g;
    let mu = max(sun_sine, MIN_SUN_SINE);
    let s_vertical = k * tau * mu;
    let sun = max(slab_transmittance(s_vertical, mu), exp(-tau)) * max(sun_sine, 0.0);
    return vec2f(sun, 1.0 / (1.0 + 0.75 * s_vertical));
}

// Light bouncing between the ground (albedo `albedo`) and the cloud bases above it, which reflect
// `reflectance` of what the ground sends up: the factor on the ground's irradiance,
// 1 / (1 - albedo reflectance) (transport::ground_bounce).
fn ground_bounce(albedo: vec3f, reflectance: f32) -> vec3f {
    return 1.0 / (1.0 - clamp(albedo * reflectance, vec3f(0.0), vec3f(0.99)));
}

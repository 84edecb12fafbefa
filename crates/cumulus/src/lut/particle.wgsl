// The reference particle (Yusov 2014, "Reference particle"; docs/method.md §1–2): fractal noise,
// metaball falloff, the four density models, the optical-depth LUT coordinate maps and the
// runtime LUT lookup with manual filtering of the 4th coordinate. GPU twin of cumulus-core's
// `noise.rs` and `particle.rs` (the GPU tests in tests/optical_depth_lut.rs hold them equal).
//
// Positions are in unit-sphere space (the particle is the unit ball, y up). The module declares no
// bindings: textures and samplers are arguments, so a pass binds only what it reads.
// - noise: the R8Unorm 3D noise volume (`OpticalDepthLut::noise_view`), with a linear sampler
//   that repeats on all axes (`OpticalDepthLut::noise_sampler`);
// - lut: the optical-depth LUT (`OpticalDepthLut::view`), with a linear sampler that clamps u and
//   the packed w axis and repeats v (`OpticalDepthLut::sampler`); q wraps by hand, see
//   `optical_depth_lookup`.

#import math

/// Frequency ratio of successive noise octaves (method.md §1; `OCTAVE_LACUNARITY` in noise.rs).
const NOISE_LACUNARITY: f32 = 1.7;

/// Density models, `density_model_index` in particle.rs (the sample's DENSITY_GENERATION_METHOD).
const DENSITY_FALLOFF_NOISE: u32 = 0u;
const DENSITY_THRESHOLDED: u32 = 1u;
const DENSITY_PYROCLASTIC: u32 = 2u;
const DENSITY_BILLOWED: u32 = 3u;

// Model parameters (method.md §1; the constants of the same names in particle.rs).
const FALLOFF_NOISE_FREQUENCY: f32 = 0.15;
const FALLOFF_NOISE_GAIN: f32 = 0.7;
const THRESHOLDED_FREQUENCY: f32 = 0.10;
const THRESHOLDED_GAIN: f32 = 0.8;
const THRESHOLDED_LEVEL: f32 = 0.1;
const PYROCLASTIC_FREQUENCY: f32 = 0.15;
const PYROCLASTIC_GAIN: f32 = 0.8;
const PYROCLASTIC_AMPLITUDE: f32 = 0.35;
const PYROCLASTIC_RADIUS: f32 = 0.8;
const BILLOWED_FREQUENCY: f32 = 0.1;
const BILLOWED_GAIN: f32 = 0.9;
const BILLOWED_OCTAVES: u32 = 6u;
const BILLOWED_AMPLITUDE: f32 = 0.6;
const BILLOWED_RADIUS: f32 = 0.7;
const BILLOWED_EDGE: f32 = 0.08;
/// Octaves of the fractal sum of the sample's three models.
const DENSITY_OCTAVES: u32 = 4u;
/// Squared distance from the y axis below which an entry point is at a pole, and squared
/// tangential length below which a direction has no local azimuth (`POLE_EPSILON_SQ`).
const POLE_EPSILON_SQ: f32 = 1e-12;

/// N(p; f0, K, a) = sum_{k<K} a^k (n(p f0 1.7^k) - 0.5), n a trilinear wrapped fetch of mip 0
/// (method.md §1; `NoiseVolume::fractal`).
fn fractal_noise(
    noise: texture_3d<f32>,
    noise_sampler: sampler,
    p: vec3f,
    f0: f32,
    octaves: u32,
    gain: f32,
) -> f32 {
    var sum = 0.0;
    var frequency = f0;
    var amplitude = 1.0;
    for (var k = 0u; k < octaves; k++) {
        sum += amplitude * (textureSampleLevel(noise, noise_sampler, p * frequency, 0.0).r - 0.5);
        frequency *= NOISE_LACUNARITY;
        amplitude *= gain;
    }
    return sum;
}

/// M(r) = sat(-4/9 r^6 + 17/9 r^4 - 22/9 r^2 + 1): 1 at the centre, 0 at the surface (method.md §1).
fn metaball_falloff(r: f32) -> f32 {
    let r2 = r * r;
    let r4 = r2 * r2;
    return saturate(-4.0 / 9.0 * r4 * r2 + 17.0 / 9.0 * r4 - 22.0 / 9.0 * r2 + 1.0);
}

/// Density in [0, 1] of the reference particle at `p` for `model` (method.md §1; `density` in
/// particle.rs, which documents the choices: noise at p itself, density 1 at the pyroclastic centre).
fn particle_density(noise: texture_3d<f32>, noise_sampler: sampler, model: u32, p: vec3f) -> f32 {
    let r = length(p);
    if model == DENSITY_PYROCLASTIC {
        if r * r < POLE_EPSILON_SQ {
            return 1.0;
        }
        let n = fractal_noise(noise, noise_sampler, p / r, PYROCLASTIC_FREQUENCY, DENSITY_OCTAVES, PYROCLASTIC_GAIN);
        return select(0.0, 1.0, r + PYROCLASTIC_AMPLITUDE * n < PYROCLASTIC_RADIUS);
    }
    if model == DENSITY_BILLOWED {
        let n = fractal_noise(noise, noise_sampler, p, BILLOWED_FREQUENCY, BILLOWED_OCTAVES, BILLOWED_GAIN);
        let surface = r + BILLOWED_AMPLITUDE * n;
        return select(0.0, saturate((BILLOWED_RADIUS - surface) / BILLOWED_EDGE + 0.5), r < 1.0);
    }
    let m = metaball_falloff(r);
    if model == DENSITY_THRESHOLDED {
        let n = fractal_noise(noise, noise_sampler, p, THRESHOLDED_FREQUENCY, DENSITY_OCTAVES, THRESHOLDED_GAIN);
        return select(0.0, 1.0, m + sqrt(m) * n > THRESHOLDED_LEVEL);
    }
    let n = fractal_noise(noise, noise_sampler, p, FALLOFF_NOISE_FREQUENCY, DENSITY_OCTAVES, FALLOFF_NOISE_GAIN);
    return saturate(m + sqrt(m) * n);
}

/// Local frame at an entry point A: Z = -A inward, X along the parallel, Y = Z x X.
struct LocalFrame {
    x: vec3f,
    y: vec3f,
    z: vec3f,
}

/// The frame at unit `entry` whose azimuth phi_s has cosine and sine `cos_sin_phi`:
/// X = (-sin phi_s, 0, cos phi_s), the sample's normalize(y x Z) wherever that is defined.
fn frame_on_meridian(entry: vec3f, cos_sin_phi: vec2f) -> LocalFrame {
    let z = -entry;
    let x = vec3f(-cos_sin_phi.y, 0.0, cos_sin_phi.x);
    return LocalFrame(x, cross(z, x), z);
}

/// Unclamped LUT coordinates (u, v, w, q) of the ray entering the unit sphere at `entry` in
/// direction `dir` (both normalised here): u = theta_s/pi, v = phi_s/2pi + 0.5,
/// w = theta_d/(pi/2), q = phi_d/2pi + 0.5 (method.md §2; `optical_depth_coords` in particle.rs).
/// At the poles (A = ±y) the frame is the phi_s = 0 meridian's limit, X = +z with phi_s = 0;
/// where d is along Z, phi_d = 0. Polar angles use atan2(sin, cos), the sample's acos made
/// accurate near 0 and pi.
fn optical_depth_coords(entry: vec3f, dir: vec3f) -> vec4f {
    let a = normalize(entry);
    let d = normalize(dir);
    let h2 = dot(a.xz, a.xz);
    let at_pole = h2 <= POLE_EPSILON_SQ;
    let cos_sin_phi = select(a.xz * inverseSqrt(max(h2, POLE_EPSILON_SQ)), vec2f(1.0, 0.0), at_pole);
    let phi_s = select(atan2(a.z, a.x), 0.0, at_pole);
    let theta_s = atan2(sqrt(h2), a.y);
    let frame = frame_on_meridian(a, cos_sin_phi);
    let local = vec3f(dot(frame.x, d), dot(frame.y, d), dot(frame.z, d));
    let tangential2 = dot(local.xy, local.xy);
    let theta_d = atan2(sqrt(tangential2), max(local.z, 0.0));
    let phi_d = select(0.0, atan2(local.y, local.x), tangential2 > POLE_EPSILON_SQ);
    let angles = vec4f(theta_s, phi_s, theta_d, phi_d);
    return angles / vec4f(PI, 2.0 * PI, 0.5 * PI, 2.0 * PI) + vec4f(0.0, 0.5, 0.0, 0.5);
}

/// A ray into the particle: entry point on the unit sphere and unit direction.
struct ParticleRay {
    entry: vec3f,
    dir: vec3f,
}

/// The ray of LUT coordinates (u, v, w, q), inverse of `optical_depth_coords` (method.md §2,
/// `OpticalDepthLUTCoordsToWorldParams`; `optical_depth_ray` in particle.rs). The frame comes from
/// phi_s directly, so it is defined at the poles too.
fn optical_depth_ray(coords: vec4f) -> ParticleRay {
    let theta_s = coords.x * PI;
    let phi_s = (coords.y - 0.5) * 2.0 * PI;
    let theta_d = coords.z * 0.5 * PI;
    let phi_d = (coords.w - 0.5) * 2.0 * PI;
    let cos_sin_phi = vec2f(cos(phi_s), sin(phi_s));
    let entry = vec3f(sin(theta_s) * cos_sin_phi.x, cos(theta_s), sin(theta_s) * cos_sin_phi.y);
    let frame = frame_on_meridian(entry, cos_sin_phi);
    let dir = frame.z * cos(theta_d) + (frame.x * cos(phi_d) + frame.y * sin(phi_d)) * sin(theta_d);
    return ParticleRay(entry, dir);
}

/// Chord-averaged density and first-matter fraction of the ray entering the reference particle at
/// `entry` (unit sphere space) along `dir`, from the optical-depth LUT (method.md §2, runtime use).
///
/// `dim` is the LUT's (N_theta_s, N_phi_s, N_theta_d, N_phi_d). `azimuth_bias` is the particle's
/// random rotation in turns (1 = 2pi), added to v as GP6's fRndAzimuthBias: the lookup reads the
/// particle rotated by -2pi·bias about its up (y) axis. The local direction angles do not change
/// under rotations about y, so the bias only moves v.
///
/// Manual filtering of q (method.md §2 SAMPLE_4D_LUT): the depth axis packs N_phi_d blocks of
/// N_theta_d slices. Hardware filtering on w stays inside a block because w is clamped to half a
/// slice; neighbouring q bins are two fetches blended by hand. The sample lets a repeat sampler
/// wrap block -1 to the last block; a repeating packed axis would also let w filter across block
/// ends, so here the sampler clamps w and the block indices wrap in integer arithmetic.
fn optical_depth_lookup(
    lut: texture_3d<f32>,
    lut_sampler: sampler,
    dim: vec4f,
    entry: vec3f,
    dir: vec3f,
    azimuth_bias: f32,
) -> vec2f {
    let coords = optical_depth_coords(entry, dir);
    let half_texel = 0.5 / dim;
    let u = clamp(coords.x, half_texel.x, 1.0 - half_texel.x);
    let v = fract(coords.y + azimuth_bias);
    let w = clamp(coords.z, half_texel.z, 1.0 - half_texel.z);
    let q_slice = coords.w * dim.w - 0.5;
    let q_floor = floor(q_slice);
    let q_weight = q_slice - q_floor;
    let block0 = q_floor - dim.w * floor(q_floor / dim.w);
    let block1 = select(block0 + 1.0, 0.0, block0 + 1.0 >= dim.w);
    let near = textureSampleLevel(lut, lut_sampler, vec3f(u, v, (block0 + w) / dim.w), 0.0).rg;
    let far = textureSampleLevel(lut, lut_sampler, vec3f(u, v, (block1 + w) / dim.w), 0.0).rg;
    return mix(near, far, q_weight);
}

// What the compose passes (background, light_shafts, compose) share in group 2: the cloud shadows
// (light/: the light view, its bounds and its optical-depth map) and the layer's altitudes.

#import cloud_shadow
#import shaft_lookup

@group(2) @binding(0) var<uniform> light: LightUniform;
@group(2) @binding(1) var<storage, read> light_bounds: array<u32, 8>;
@group(2) @binding(2) var shadow_map: texture_2d<f32>;

// Light shafts: the clouds' base altitude (m) and whether shafts are drawn; the layer's top (m)
// for the sky light under it.
struct Shafts {
    cloud_base_m: f32,
    enabled: u32,
    _pad: u32,
    cloud_top_m: f32,
}
@group(2) @binding(5) var<uniform> shafts: Shafts;

// Unit view direction through screen position uv (0..1, y down).
fn view_direction_uv(uv: vec2<f32>) -> vec3<f32> {
    let ndc = vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    return normalize(frame.camera_forward.xyz + ndc.x * frame.camera_right.xyz + ndc.y * frame.camera_up.xyz);
}

// How far below the horizon's zenith cosine a lowered ray points (toward_ground).
const BELOW_HORIZON: f32 = 1e-4;

// `dir` moved to the zenith cosine `mu` at the same azimuth, seen from `origin` (planet-centred).
fn at_zenith_cosine(origin: vec3<f32>, dir: vec3<f32>, mu: f32) -> vec3<f32> {
    let up = normalize(origin);
    var across = dir - up * dot(dir, up);
    if length(across) < 1e-6 {
        across = frame.camera_forward.xyz - up * dot(frame.camera_forward.xyz, up);
    }
    return normalize(across) * sqrt(1.0 - mu * mu) + up * mu;
}

// The horizon's zenith cosine seen from `origin`, -sqrt(1 - (R/r)^2), written without
// cancellation.
fn horizon_cosine(origin: vec3<f32>) -> f32 {
    let r = length(origin);
    let bottom = atmosphere.bottom_radius;
    return -sqrt(max((r - bottom) * (r + bottom), 0.0)) / r;
}

// `dir`, or where it misses the ground, the direction of the same azimuth just below the
// horizon: the ray meets the ground where the horizon is.
fn toward_ground(origin: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let lowered = horizon_cosine(origin) - BELOW_HORIZON;
    return select(at_zenith_cosine(origin, dir, lowered), dir, dot(dir, normalize(origin)) <= lowered);
}

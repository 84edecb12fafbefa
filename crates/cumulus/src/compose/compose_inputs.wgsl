// What the compose passes (ground, light_shafts, compose) share in group 2: the cloud shadows
// (light/: the light view, its bounds and its optical-depth map) and the layer's altitudes.

#import cloud_shadow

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

// Farthest light shafts reach, km; the far end of the shaft volume's slices.
const SHAFT_MAX_KM: f32 = 60.0;
// Depth slices of the shaft volume, spaced quadratically to SHAFT_MAX_KM as the aerial
// perspective's are.
const SHAFT_SLICES: u32 = 32u;

// Unit view direction through screen position uv (0..1, y down).
fn view_direction_uv(uv: vec2<f32>) -> vec3<f32> {
    let ndc = vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    return normalize(frame.camera_forward.xyz + ndc.x * frame.camera_right.xyz + ndc.y * frame.camera_up.xyz);
}

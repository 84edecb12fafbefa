// Reading the light-shaft volume (light_shafts.wgsl writes it): what the passes that compose the
// air share, the background pass (compose/background.wgsl) and the tile passes
// (raster/tile_bindings.wgsl). The volume holds zeros where shafts are off (render.light_shafts
// false, or no cloud shadows), so readers need no switch of their own.

#import bindings

// Farthest light shafts reach, km; the far end of the shaft volume's slices.
const SHAFT_MAX_KM: f32 = 60.0;
// Depth slices of the shaft volume, spaced quadratically to SHAFT_MAX_KM as the aerial
// perspective's are.
const SHAFT_SLICES: u32 = 32u;

// The single-scattered sunlight the cloud shadows take out of the air between the camera and
// `distance_km` along the ray through screen position uv, per unit sun illuminance.
fn shadowed_inscatter(volume: texture_3d<f32>, uv: vec2<f32>, distance_km: f32) -> vec3<f32> {
    let w = sqrt(clamp(distance_km / SHAFT_MAX_KM, 0.0, 1.0));
    let first = 0.5 / f32(SHAFT_SLICES);
    let removed = textureSampleLevel(volume, lut_sampler, vec3<f32>(uv, max(w, first)), 0.0).rgb;
    // Before the first slice centre, fade to nothing at the camera.
    return removed * clamp(w / first, 0.0, 1.0);
}

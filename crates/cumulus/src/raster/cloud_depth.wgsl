// The clouds' depth target (raster::CLOUD_DEPTH_FORMAT): the tile passes write the clouds'
// representative depth in kilometres (tile_bindings.wgsl), the compose pass gathers it for its
// depth-aware upsample (compose.wgsl).

// "No clouds": the largest finite 16-bit float.
const NO_CLOUD_KM: f32 = 65504.0;

// The depth target's value for a representative depth of `depth_m` metres (3e38 for none).
fn cloud_depth_km(depth_m: f32) -> f32 {
    return min(depth_m / 1000.0, NO_CLOUD_KM);
}

// Bindings the tile passes share (raster.wgsl, raymarch.wgsl): group 1's camera view, particles,
// sorted tile lists and cloud targets, and group 2's image inputs: the caller's depth and the
// light-shaft volume. Each pass adds its own group-1 entries; a pass's layout holds only the
// bindings its entry point reads.

#import raster_common
#import caller_depth
#import functions
#import shaft_lookup
#import cloud_depth

// Pixels per tile side, and the tile passes' workgroup size: 8, or 4 for small cloud targets
// (raster::tile_size); the Rust side builds one pipeline for each.
const TILE_SIZE: u32 = TILE_SIZE_VALUE;

@group(1) @binding(0) var<uniform> raster: RasterUniform;
@group(1) @binding(1) var<storage, read> particles: array<Particle>;
@group(1) @binding(4) var<storage, read> values: array<u32>;
@group(1) @binding(7) var<storage, read> ranges: array<vec2u>;
@group(1) @binding(8) var cloud_out: texture_storage_2d<rgba16float, write>;
@group(1) @binding(9) var depth_out: texture_storage_2d<rgba16float, write>;
// The caller's depth buffer (library API): clouds end at the caller's geometry.
@group(2) @binding(0) var<uniform> caller: CallerDepth;
@group(2) @binding(1) var caller_depth: texture_depth_2d;
// What the cloud shadows take out of the air's in-scatter (compose/light_shafts.wgsl).
@group(2) @binding(2) var shaft_volume: texture_3d<f32>;

// Writes a cloud target texel: the clouds' radiance `colour` seen through the air in front of
// them, T_air(d) C + (1 - T) (inscatter(0, d) - shadowed(0, d)) at their representative depth d
// (metres; 3e38 for none), the air's in-scatter in front of the cloud not being hidden by it
// and losing what the cloud shadows take out of it there (the light shafts; behind the clouds,
// the background pass takes it out); and T and d, in kilometres (cloud_depth.wgsl). The
// air is added here, at the clouds' resolution, and the compose pass upsamples the result: per
// image pixel the aerial perspective was a fifth of that pass's cost at 1920x1080 on the
// software GPU, the shafts a tenth.
fn write_clouds(pixel: vec2u, dir: vec3f, colour: vec3f, transmittance: f32, depth_m: f32) {
    var seen = colour;
    if transmittance < 1.0 {
        let uv = (vec2f(pixel) + 0.5) / vec2f(raster.size);
        let distance_km = min(depth_m / 1000.0, 1e4);
        let ap = aerial_perspective(uv, dir, distance_km);
        let shadowed = shadowed_inscatter(shaft_volume, uv, distance_km) * frame.sun_illuminance.xyz;
        seen = ap.transmittance * colour + (1.0 - transmittance) * (ap.inscatter - shadowed);
    }
    textureStore(cloud_out, pixel, vec4f(seen, transmittance));
    textureStore(depth_out, pixel, vec4f(cloud_depth_km(depth_m), 0.0, 0.0, 0.0));
}

// Turns the shared light's fixed-point sums (particle_shading.wgsl's first dispatch) into a
// filterable volume, once a frame, so that the tile pass reads a point's light with one
// trilinear sample in place of 24 loads: per cell, weight times light, weight and weight times
// beam, in units of weight (f16 holds them within 0.1 %, and the ratios of their trilinear
// means are what the tile pass's shared_sunlight returns).

#import shared_light

@group(0) @binding(0) var<storage, read> sums: array<u32>;
@group(0) @binding(1) var shared_volume: texture_storage_3d<rgba16float, write>;

@compute @workgroup_size(8, 4, 8)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let c = vec3i(gid);
    let i = grid_index(c);
    if i < 0 {
        return;
    }
    let light = f32(sums[grid_word(i, WORD_LIGHT)]) / GRID_FIXED;
    let weight = f32(sums[grid_word(i, WORD_WEIGHT)]) / GRID_FIXED;
    let beam = f32(sums[grid_word(i, WORD_BEAM)]) / GRID_FIXED;
    // Kept below the largest f16 (a cell holds about 250 of the heaviest particles' weight).
    textureStore(shared_volume, c, vec4f(min(vec3f(light, weight, beam), vec3f(65504.0)), 0.0));
}

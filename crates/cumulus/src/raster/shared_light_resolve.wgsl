// Turns the shared light's fixed-point sums (particle_shading.wgsl's first two dispatches) into
// filterable volumes, one per level of the grid, once a frame, so that the tile pass reads a
// point's light with one trilinear sample in place of 24 loads: per cell, weight times light,
// weight and weight times beam, in units of weight (f16 holds them within 0.1 %, and the
// ratios of their trilinear means are what the tile pass's shared_sunlight returns).

#import shared_light

@group(0) @binding(0) var<storage, read> sums: array<u32>;
@group(0) @binding(1) var coarse_volume: texture_storage_3d<rgba16float, write>;
@group(0) @binding(2) var near_volume: texture_storage_3d<rgba16float, write>;

// Cell `index` of the sums as a volume's texel: its three sums in units of weight, kept below
// the largest f16 (a cell holds about 250 of the heaviest particles' weight).
fn texel(index: i32) -> vec4f {
    let light = f32(sums[grid_word(index, WORD_LIGHT)]) / GRID_FIXED;
    let weight = f32(sums[grid_word(index, WORD_WEIGHT)]) / GRID_FIXED;
    let beam = f32(sums[grid_word(index, WORD_BEAM)]) / GRID_FIXED;
    return vec4f(min(vec3f(light, weight, beam), vec3f(65504.0)), 0.0);
}

// The level's cell at position `n` among its cells (x fastest, then y, then z).
fn cell_of(level: GridLevel, n: i32) -> vec3i {
    return vec3i(n % level.dim.x, (n / level.dim.x) % level.dim.y, n / (level.dim.x * level.dim.y));
}

// One invocation per cell of both levels, the coarse level's first (as in the sums).
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let n = i32(gid.x);
    let coarse = coarse_grid();
    let near = near_grid();
    if n < near.first {
        textureStore(coarse_volume, cell_of(coarse, n), texel(n));
    } else if n < near.first + near.dim.x * near.dim.y * near.dim.z {
        textureStore(near_volume, cell_of(near, n - near.first), texel(n));
    }
}

// The tile pass's dispatch arguments per slice of the tile lists (Rasterizer::encode): slice s
// runs on every workgroup of tiles when the longest list reaches past s slices, and on none otherwise, so
// recording a slice that no list reaches costs an empty indirect dispatch.

struct SliceParams {
    tiles_x: u32,
    tiles_y: u32,
    // Particles per slice and slices recorded.
    slice_particles: u32,
    slices: u32,
    // The tile pass's workgroups across and down (each 8 x 8 pixels: one tile or 2 x 2).
    groups_x: u32,
    groups_y: u32,
    _pad: vec2u,
}

@group(0) @binding(0) var<storage, read> ranges: array<vec2u>;
@group(0) @binding(1) var<uniform> params: SliceParams;
@group(0) @binding(2) var<storage, read_write> args: array<u32>;

var<workgroup> longest: atomic<u32>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32) {
    if t == 0u {
        atomicStore(&longest, 0u);
    }
    workgroupBarrier();
    var m = 0u;
    let tiles = params.tiles_x * params.tiles_y;
    for (var i = t; i < tiles; i += 256u) {
        let r = ranges[i];
        m = max(m, r.y - r.x);
    }
    atomicMax(&longest, m);
    workgroupBarrier();
    let n = atomicLoad(&longest);
    for (var s = t; s < params.slices; s += 256u) {
        let on = s == 0u || n > s * params.slice_particles;
        args[3u * s] = select(0u, params.groups_x, on);
        args[3u * s + 1u] = params.groups_y;
        args[3u * s + 2u] = 1u;
    }
}

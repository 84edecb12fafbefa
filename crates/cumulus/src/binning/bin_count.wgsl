// Counting sort by tile (TileOrder::Counting in bins.rs), step 1: every tile's key count. For
// views of many small tiles that each hold few keys (the light view): the keys are placed by
// tile in one pass (bin_place.wgsl) and each tile's few ordered by depth where they lie
// (bin_order.wgsl), where a radix sort would sort every key through all its tile and depth bits.

@group(0) @binding(0) var<storage, read> keys: array<u32>;
@group(0) @binding(1) var<storage, read> args: array<u32, 4>;
// x: the key's depth bits (the tile index sits above them); y: the view's tiles.
@group(0) @binding(2) var<uniform> shift: vec4u;
@group(0) @binding(3) var<storage, read_write> counts: array<atomic<u32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let k = gid.x;
    if k >= args[3] {
        return;
    }
    // A key whose tile lies outside the view is the stale word of an overflowed frame.
    let tile = keys[k] >> shift.x;
    if tile < shift.y {
        atomicAdd(&counts[tile], 1u);
    }
}

// The output of the binning passes (light_bin.wgsl, camera_bin.wgsl): one key per tile a
// particle covers, (tile << depth_bits) | depth, with the particle's index as its value. Space is
// reserved with one atomic add; keys beyond the capacity are not written, and the counter keeps
// the number needed, so an overflow is seen (and the buffers grown), never silent.

@group(0) @binding(3) var<storage, read_write> keys: array<u32>;
@group(0) @binding(4) var<storage, read_write> values: array<u32>;
@group(0) @binding(5) var<storage, read_write> key_count: atomic<u32>;

// Writes particle `value`'s keys for tiles lo..=hi of a grid `tiles_x` tiles wide, all at
// `depth`, if they fit in `capacity`.
fn emit_tile_keys(lo: vec2i, hi: vec2i, tiles_x: u32, depth: u32, depth_bits: u32, capacity: u32, value: u32) {
    let n = u32((hi.x - lo.x + 1) * (hi.y - lo.y + 1));
    let base = atomicAdd(&key_count, n);
    if base + n > capacity {
        return;
    }
    var k = base;
    for (var y = lo.y; y <= hi.y; y++) {
        for (var x = lo.x; x <= hi.x; x++) {
            keys[k] = ((u32(x) + tiles_x * u32(y)) << depth_bits) | depth;
            values[k] = value;
            k++;
        }
    }
}

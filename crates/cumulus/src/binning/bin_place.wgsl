// Counting sort by tile, step 3: every key and its value to the next free slot of its tile's
// range (the order within a tile is the order the threads ran in; bin_order.wgsl fixes it).

@group(0) @binding(0) var<storage, read> keys: array<u32>;
@group(0) @binding(1) var<storage, read> args: array<u32, 4>;
@group(0) @binding(2) var<uniform> shift: vec4u;
@group(0) @binding(3) var<storage, read_write> cursors: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read> values: array<u32>;
@group(0) @binding(5) var<storage, read_write> placed_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> placed_values: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let k = gid.x;
    if k >= args[3] {
        return;
    }
    let key = keys[k];
    let tile = key >> shift.x;
    if tile >= shift.y {
        return;
    }
    let slot = atomicAdd(&cursors[tile], 1u);
    placed_keys[slot] = key;
    placed_values[slot] = values[k];
}

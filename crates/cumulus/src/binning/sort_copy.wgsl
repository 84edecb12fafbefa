// Radix sort: after an odd number of digit passes the sorted pairs are in the scratch buffers;
// copies the first n back (only those: the caller's elements past n stay as they were).

#import sort_common

@group(0) @binding(1) var<storage, read> info: SortInfo;
@group(0) @binding(2) var<storage, read> keys_in: array<u32>;
@group(0) @binding(5) var<storage, read> values_in: array<u32>;
@group(0) @binding(6) var<storage, read_write> keys_out: array<u32>;
@group(0) @binding(7) var<storage, read_write> values_out: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    for (var i = 0u; i < SORT_ITEMS; i++) {
        let j = wg.x * SORT_BLOCK + i * SORT_WG + t;
        if j < info.n {
            keys_out[j] = keys_in[j];
            values_out[j] = values_in[j];
        }
    }
}

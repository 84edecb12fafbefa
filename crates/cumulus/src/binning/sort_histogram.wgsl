// Radix sort, per digit pass, step 1: each block's count of every digit, stored digit-major
// (hist[digit * blocks + block]) so that one exclusive scan over the whole array gives every
// (digit, block) its first output slot.

#import sort_common

@group(0) @binding(0) var<uniform> digit: SortDigit;
@group(0) @binding(1) var<storage, read> info: SortInfo;
@group(0) @binding(2) var<storage, read> keys_in: array<u32>;
@group(0) @binding(3) var<storage, read_write> hist: array<u32>;

var<workgroup> counts: array<atomic<u32>, 16>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let block = wg.x;
    let first = block * SORT_BLOCK;
    // Dispatched for blocks < info.blocks only, so first < n.
    let m = min(SORT_BLOCK, info.n - first);
    // Order does not matter for counting: read strided, neighbouring threads, neighbouring keys.
    for (var i = 0u; i < SORT_ITEMS; i++) {
        let j = i * SORT_WG + t;
        if j < m {
            let d = (keys_in[first + j] >> digit.shift) & digit.mask;
            atomicAdd(&counts[d], 1u);
        }
    }
    workgroupBarrier();
    if t < SORT_RADIX {
        hist[t * info.blocks + block] = atomicLoad(&counts[t]);
    }
}

// Radix sort, per digit pass, step 2: exclusive prefix sum of the digit-major block histograms,
// SCAN_BLOCK entries per workgroup, in place; each workgroup's total goes to partials, scanned
// by sort_scan_partials and added back by sort_scatter.

#import sort_common
#import sort_scan_common

@group(0) @binding(1) var<storage, read> info: SortInfo;
@group(0) @binding(3) var<storage, read_write> hist: array<u32>;
@group(0) @binding(4) var<storage, read_write> partials: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let len = info.blocks * SORT_RADIX;
    let base = wg.x * SCAN_BLOCK + t * SORT_ITEMS;
    var before: array<u32, 4>;
    var sum = 0u;
    for (var i = 0u; i < SORT_ITEMS; i++) {
        before[i] = sum;
        if base + i < len {
            sum += hist[base + i];
        }
    }
    let scan = workgroup_exclusive_scan(t, sum);
    for (var i = 0u; i < SORT_ITEMS; i++) {
        if base + i < len {
            hist[base + i] = scan.x + before[i];
        }
    }
    if t == 0u {
        partials[wg.x] = scan.y;
    }
}

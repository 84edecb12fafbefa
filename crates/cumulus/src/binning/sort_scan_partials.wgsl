// Radix sort, per digit pass, step 3: exclusive prefix sum, in place, of the scan workgroups'
// totals (at most SCAN_BLOCK of them: one workgroup).

#import sort_common
#import sort_scan_common

@group(0) @binding(1) var<storage, read> info: SortInfo;
@group(0) @binding(4) var<storage, read_write> partials: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32) {
    let len = info.scan_groups;
    let base = t * SORT_ITEMS;
    var before: array<u32, 4>;
    var sum = 0u;
    for (var i = 0u; i < SORT_ITEMS; i++) {
        before[i] = sum;
        if base + i < len {
            sum += partials[base + i];
        }
    }
    let scan = workgroup_exclusive_scan(t, sum);
    for (var i = 0u; i < SORT_ITEMS; i++) {
        if base + i < len {
            partials[base + i] = scan.x + before[i];
        }
    }
}

// Workgroup-wide prefix sum for the radix sort's scan passes.

var<workgroup> scan_sums: array<u32, 256>;

// Exclusive prefix sum of `x` over the workgroup's SORT_WG threads (x: this thread's sum, y: the
// workgroup's total). Hillis-Steele: log2(256) steps, each read, barrier, write, barrier.
// Call from uniform control flow.
fn workgroup_exclusive_scan(t: u32, x: u32) -> vec2<u32> {
    scan_sums[t] = x;
    workgroupBarrier();
    for (var offset = 1u; offset < SORT_WG; offset <<= 1u) {
        var sum = scan_sums[t];
        if t >= offset {
            sum += scan_sums[t - offset];
        }
        workgroupBarrier();
        scan_sums[t] = sum;
        workgroupBarrier();
    }
    let result = vec2<u32>(scan_sums[t] - x, scan_sums[SORT_WG - 1u]);
    workgroupBarrier();
    return result;
}

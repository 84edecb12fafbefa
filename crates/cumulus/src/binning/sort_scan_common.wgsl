// Workgroup-wide prefix sum for the radix sort's scan passes.

// Thread t's value at t + t / 16: a pad word per row of 16 so the row scans hit distinct banks.
var<workgroup> scan_sums: array<u32, 272>;
// Each row's total, then the exclusive prefix of the rows; [16]: the workgroup's total.
var<workgroup> scan_rows: array<u32, 17>;

// Exclusive prefix sum of `x` over the workgroup's SORT_WG threads (x: this thread's sum, y: the
// workgroup's total), in three barriers: 16 threads scan one row of 16 values each, one scans
// the rows' totals, and every thread adds its row's prefix. Call from uniform control flow.
fn workgroup_exclusive_scan(t: u32, x: u32) -> vec2<u32> {
    scan_sums[t + (t >> 4u)] = x;
    workgroupBarrier();
    if t < 16u {
        let base = t * 17u;
        var sum = 0u;
        for (var k = 0u; k < 16u; k++) {
            sum += scan_sums[base + k];
            scan_sums[base + k] = sum;
        }
        scan_rows[t] = sum;
    }
    workgroupBarrier();
    if t == 0u {
        var sum = 0u;
        for (var row = 0u; row < 16u; row++) {
            let r = scan_rows[row];
            scan_rows[row] = sum;
            sum += r;
        }
        scan_rows[16] = sum;
    }
    workgroupBarrier();
    let result = vec2<u32>(scan_sums[t + (t >> 4u)] + scan_rows[t >> 4u] - x, scan_rows[16]);
    // Lets a second call reuse the arrays.
    workgroupBarrier();
    return result;
}

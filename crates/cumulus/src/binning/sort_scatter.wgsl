// Radix sort, per digit pass, step 4: the stable scatter. Each block ranks its keys by digit in
// input order (per-thread digit counts, then a workgroup prefix sum of those counts), reorders
// its pairs in workgroup memory by that rank, and writes them out from there, so neighbouring
// threads write neighbouring slots of each digit's run. A key of digit d that is the r-th of
// the block in (digit, input) order goes to scanned_hist[d][block] + r - (keys of the block
// with a smaller digit): equal digits keep their input order, block after block.

#import sort_common

@group(0) @binding(0) var<uniform> digit: SortDigit;
@group(0) @binding(1) var<storage, read> info: SortInfo;
@group(0) @binding(2) var<storage, read> keys_in: array<u32>;
@group(0) @binding(3) var<storage, read> hist: array<u32>;
@group(0) @binding(4) var<storage, read> partials: array<u32>;
@group(0) @binding(5) var<storage, read> values_in: array<u32>;
@group(0) @binding(6) var<storage, read_write> keys_out: array<u32>;
@group(0) @binding(7) var<storage, read_write> values_out: array<u32>;

// First the per-thread digit counts, 16 bits per digit (a block has 1024 < 2^16 keys): word c
// (digits 2c, 2c+1) of thread t at count_index(c, t), padded one word per 16 threads so the
// serial row scans below hit distinct banks. Then the block's pairs in rank order: keys in
// words 0..1023, values in 1024..2047.
var<workgroup> words: array<u32, 2176>;
// Per (word, row of 16 threads): the row's total, then the exclusive prefix of the rows.
var<workgroup> rows: array<u32, 128>;
// The block's digit counts, packed like the threads'.
var<workgroup> totals: array<u32, 8>;
// Keys of the block with a smaller digit, by digit.
var<workgroup> digit_start: array<u32, 16>;
// Output slot of rank 0 of each digit (wrapping: only digit_base[d] + rank is meaningful).
var<workgroup> digit_base: array<u32, 16>;

fn count_index(c: u32, t: u32) -> u32 {
    return c * 272u + t + (t >> 4u);
}

// One in digit d's 16-bit field, within its half (digits 0..7 or 8..15).
fn one_of(d: u32) -> vec4<u32> {
    return select(vec4(0u), vec4(1u << ((d & 1u) * 16u)), vec4((d >> 1u) & 3u) == vec4(0u, 1u, 2u, 3u));
}

// Digit d's count in packed counts (lo: digits 0..7, hi: 8..15).
fn count_of(lo: vec4<u32>, hi: vec4<u32>, d: u32) -> u32 {
    let v = select(lo, hi, d >= 8u);
    return (v[(d >> 1u) & 3u] >> ((d & 1u) * 16u)) & 0xffffu;
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let block = wg.x;
    let first = block * SORT_BLOCK;
    // Dispatched for blocks < info.blocks only, so first < n.
    let m = min(SORT_BLOCK, info.n - first);

    // Thread t holds the block's keys 4t..4t+3, in order; rank: equal digits before it in them.
    var key: array<u32, 4>;
    var rank: array<u32, 4>;
    var lo = vec4(0u);
    var hi = vec4(0u);
    for (var i = 0u; i < SORT_ITEMS; i++) {
        let j = t * SORT_ITEMS + i;
        if j < m {
            let k = keys_in[first + j];
            let d = (k >> digit.shift) & digit.mask;
            key[i] = k;
            rank[i] = count_of(lo, hi, d);
            if d < 8u {
                lo += one_of(d);
            } else {
                hi += one_of(d);
            }
        }
    }

    // Exclusive prefix sum of the packed counts over threads (fields never carry: <= 1024), in
    // three barriers: 128 threads scan the 16 threads of one row for one word each, 8 scan the
    // rows' totals, and every thread adds its row's prefix.
    for (var c = 0u; c < 4u; c++) {
        words[count_index(c, t)] = lo[c];
        words[count_index(c + 4u, t)] = hi[c];
    }
    workgroupBarrier();
    if t < 128u {
        let c = t >> 4u;
        let row = t & 15u;
        let base = count_index(c, row * 16u);
        var sum = 0u;
        for (var k = 0u; k < 16u; k++) {
            sum += words[base + k];
            words[base + k] = sum;
        }
        rows[c * 16u + row] = sum;
    }
    workgroupBarrier();
    if t < 8u {
        var sum = 0u;
        for (var row = 0u; row < 16u; row++) {
            let x = rows[t * 16u + row];
            rows[t * 16u + row] = sum;
            sum += x;
        }
        totals[t] = sum;
    }
    workgroupBarrier();
    let row = t >> 4u;
    var before_lo = vec4(0u) - lo;
    var before_hi = vec4(0u) - hi;
    var total_lo: vec4<u32>;
    var total_hi: vec4<u32>;
    for (var c = 0u; c < 4u; c++) {
        before_lo[c] += words[count_index(c, t)] + rows[c * 16u + row];
        before_hi[c] += words[count_index(c + 4u, t)] + rows[(c + 4u) * 16u + row];
        total_lo[c] = totals[c];
        total_hi[c] = totals[c + 4u];
    }
    if t < SORT_RADIX {
        var start = 0u;
        for (var e = 0u; e < t; e++) {
            start += count_of(total_lo, total_hi, e);
        }
        digit_start[t] = start;
        let h = t * info.blocks + block;
        digit_base[t] = hist[h] + partials[h / SCAN_BLOCK] - start;
    }
    workgroupBarrier();

    // The block's pairs by rank into workgroup memory (the counts are no longer needed).
    for (var i = 0u; i < SORT_ITEMS; i++) {
        let j = t * SORT_ITEMS + i;
        if j < m {
            let d = (key[i] >> digit.shift) & digit.mask;
            let r = digit_start[d] + count_of(before_lo, before_hi, d) + rank[i];
            words[r] = key[i];
            words[SORT_BLOCK + r] = values_in[first + j];
        }
    }
    workgroupBarrier();

    for (var i = 0u; i < SORT_ITEMS; i++) {
        let r = i * SORT_WG + t;
        if r < m {
            let k = words[r];
            let slot = digit_base[(k >> digit.shift) & digit.mask] + r;
            keys_out[slot] = k;
            values_out[slot] = words[SORT_BLOCK + r];
        }
    }
}

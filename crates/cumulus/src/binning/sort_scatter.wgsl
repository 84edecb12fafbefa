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

// First the per-thread digit counts, 16 bits per digit (a block has 1024 < 2^16 keys): digits
// 0..7 of thread t in words[t], 8..15 in words[SORT_WG + t]; the prefix sum adds them four
// words at a time. Then the block's pairs in rank order: keys in the first 1024 u32s, values in
// the next 1024. 8 KiB either way.
var<workgroup> words: array<vec4<u32>, 512>;
// Keys of the block with a smaller digit, by digit.
var<workgroup> digit_start: array<u32, 16>;
// Output slot of rank 0 of each digit (wrapping: only digit_base[d] + rank is meaningful).
var<workgroup> digit_base: array<u32, 16>;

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

    // Inclusive prefix sum of the packed counts over threads (fields never carry: <= 1024).
    words[t] = lo;
    words[SORT_WG + t] = hi;
    workgroupBarrier();
    for (var offset = 1u; offset < SORT_WG; offset <<= 1u) {
        var a = words[t];
        var b = words[SORT_WG + t];
        if t >= offset {
            a += words[t - offset];
            b += words[SORT_WG + t - offset];
        }
        workgroupBarrier();
        words[t] = a;
        words[SORT_WG + t] = b;
        workgroupBarrier();
    }
    let before_lo = words[t] - lo;
    let before_hi = words[SORT_WG + t] - hi;
    let total_lo = words[SORT_WG - 1u];
    let total_hi = words[2u * SORT_WG - 1u];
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
            words[r >> 2u][r & 3u] = key[i];
            words[SORT_WG + (r >> 2u)][r & 3u] = values_in[first + j];
        }
    }
    workgroupBarrier();

    for (var i = 0u; i < SORT_ITEMS; i++) {
        let r = i * SORT_WG + t;
        if r < m {
            let k = words[r >> 2u][r & 3u];
            let slot = digit_base[(k >> digit.shift) & digit.mask] + r;
            keys_out[slot] = k;
            values_out[slot] = words[SORT_WG + (r >> 2u)][r & 3u];
        }
    }
}

// Shared by the radix sort passes (sort.rs): block geometry, the digit of a pass, and the sizes
// that sort_args derives on the GPU from the pair count.

// Threads per workgroup, keys per thread, and so keys per block (one workgroup per block).
const SORT_WG: u32 = 256u;
const SORT_ITEMS: u32 = 4u;
const SORT_BLOCK: u32 = 1024u;
// Digits are 4 bits wide: 16 buckets.
const SORT_RADIX: u32 = 16u;
// Histogram entries per workgroup of the scan passes (SORT_WG threads, SORT_ITEMS each).
const SCAN_BLOCK: u32 = 1024u;

// Sizes of this sort, written by sort_args: pairs sorted, key blocks, scan workgroups.
struct SortInfo {
    n: u32,
    blocks: u32,
    scan_groups: u32,
    pad: u32,
}

// The digit of one pass: (key >> shift) & mask. The last pass of a sort on fewer than 32 bits
// masks off the bits above the sorted ones.
struct SortDigit {
    shift: u32,
    mask: u32,
    pad0: u32,
    pad1: u32,
}

// Where sort_args finds the count, and the most pairs it may sort.
struct SortCount {
    index: u32,
    capacity: u32,
    pad0: u32,
    pad1: u32,
}

// Reads the pair count on the GPU and derives the sort's sizes and indirect dispatch arguments,
// so the CPU never reads the count back.

#import sort_common

@group(0) @binding(0) var<uniform> slot: SortCount;
@group(0) @binding(1) var<storage, read_write> info: SortInfo;
@group(0) @binding(2) var<storage, read> count: array<u32>;
// [blocks, 1, 1] for the per-block passes, then [scan groups, 1, 1] for sort_scan_blocks.
@group(0) @binding(3) var<storage, read_write> args: array<u32, 6>;

@compute @workgroup_size(1)
fn main() {
    let n = min(count[slot.index], slot.capacity);
    let blocks = (n + SORT_BLOCK - 1u) / SORT_BLOCK;
    let groups = (blocks * SORT_RADIX + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    info = SortInfo(n, blocks, groups, 0u);
    args[0] = blocks;
    args[1] = 1u;
    args[2] = 1u;
    args[3] = groups;
    args[4] = 1u;
    args[5] = 1u;
}

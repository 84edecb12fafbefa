// Counting sort by tile, step 2: the exclusive prefix sum of the tiles' key counts, in one
// workgroup (each thread sums a run of consecutive tiles, the workgroup scans those sums, each
// thread writes its run). Writes every tile's range of the sorted keys, ranges[t] = (first,
// first + count), and turns the counts into the first slots the place pass fills from.

#import sort_scan_common

@group(0) @binding(2) var<uniform> shift: vec4u;
@group(0) @binding(3) var<storage, read_write> counts: array<u32>;
@group(0) @binding(4) var<storage, read_write> ranges: array<vec2u>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) t: u32) {
    let tiles = shift.y;
    let run = (tiles + 255u) / 256u;
    let first = min(t * run, tiles);
    let end = min(first + run, tiles);
    var sum = 0u;
    for (var i = first; i < end; i++) {
        sum += counts[i];
    }
    var slot = workgroup_exclusive_scan(t, sum).x;
    for (var i = first; i < end; i++) {
        let n = counts[i];
        ranges[i] = vec2u(slot, slot + n);
        counts[i] = slot;
        slot += n;
    }
}

// The binned key count as indirect dispatch arguments (one thread per key, 64 per workgroup),
// clamped to the capacity the keys were written within.

@group(0) @binding(0) var<storage, read> key_count: u32;
@group(0) @binding(1) var<storage, read_write> args: array<u32, 4>;
@group(0) @binding(2) var<uniform> capacity: vec4u;

@compute @workgroup_size(1)
fn main() {
    let n = min(key_count, capacity.x);
    args[0] = (n + 63u) / 64u;
    args[1] = 1u;
    args[2] = 1u;
    args[3] = n;
}

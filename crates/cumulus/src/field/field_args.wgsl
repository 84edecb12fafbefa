// Turns the generated particle count into indirect dispatch arguments for the passes that run
// one thread per particle (64 per workgroup), so no count is read back by the CPU.

@group(0) @binding(0) var<storage, read> counts: array<u32, 2>;
// [x, y, z] workgroups, then the count itself for passes that need it.
@group(0) @binding(1) var<storage, read_write> args: array<u32, 4>;

@compute @workgroup_size(1)
fn main() {
    args[0] = (counts[0] + 63u) / 64u;
    args[1] = 1u;
    args[2] = 1u;
    args[3] = counts[0];
}

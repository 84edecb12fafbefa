// Per-tile ranges of the sorted keys: tile t's particles are values[ranges[t].x .. ranges[t].y].
// Each key compares its tile with its neighbours'; tiles with no key keep the cleared (0, 0).

@group(0) @binding(0) var<storage, read> keys: array<u32>;
@group(0) @binding(1) var<storage, read> args: array<u32, 4>;
@group(0) @binding(2) var<uniform> shift: vec4u;
@group(0) @binding(3) var<storage, read_write> ranges: array<vec2u>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let k = gid.x;
    let n = args[3];
    if k >= n {
        return;
    }
    let tile = keys[k] >> shift.x;
    if k == 0u || (keys[k - 1u] >> shift.x) != tile {
        ranges[tile].x = k;
    }
    if k + 1u == n || (keys[k + 1u] >> shift.x) != tile {
        ranges[tile].y = k + 1u;
    }
}

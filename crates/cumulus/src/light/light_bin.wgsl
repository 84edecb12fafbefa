// Bins particles into light-space tiles: one (tile, depth from the sun) key per tile the
// particle's exact orthographic footprint touches, its index as the value. Space is reserved
// with one atomic add; keys beyond the capacity are not written, and the counter keeps the
// number needed, so an overflow is seen (and the buffers grown), never silent.

#import light_common

@group(0) @binding(0) var<uniform> light: LightUniform;
@group(0) @binding(1) var<storage, read> particles: array<Particle>;
@group(0) @binding(2) var<storage, read> field_args: array<u32, 4>;
@group(0) @binding(3) var<storage, read_write> keys: array<u32>;
@group(0) @binding(4) var<storage, read_write> values: array<u32>;
@group(0) @binding(5) var<storage, read_write> key_count: atomic<u32>;
@group(0) @binding(6) var<storage, read> bounds_raw: array<u32, 8>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if i >= field_args[3] {
        return;
    }
    let bounds = decode_bounds(bounds_raw);
    let p = particles[i];
    let c = light_space(light, p.center);
    let e = light_extent(light, p);
    let lo = light_tile(light, bounds, c.xy - e);
    let hi = light_tile(light, bounds, c.xy + e);
    let n = u32((hi.x - lo.x + 1) * (hi.y - lo.y + 1));
    let base = atomicAdd(&key_count, n);
    if base + n > light.capacity {
        return;
    }
    // Nearest the sun first: depth key 0 at the top of the bounds.
    let depth_max = f32((1u << light.depth_bits) - 1u);
    let range = max(bounds.hi.z - bounds.lo.z, 1e-3);
    let depth = u32(clamp((bounds.hi.z - c.z) / range, 0.0, 1.0) * depth_max);
    var k = base;
    for (var y = lo.y; y <= hi.y; y++) {
        for (var x = lo.x; x <= hi.x; x++) {
            let tile = u32(x) + light.tiles * u32(y);
            keys[k] = (tile << light.depth_bits) | depth;
            values[k] = i;
            k++;
        }
    }
}

// Bins particles into light-space tiles: one (tile, depth from the sun) key per tile the
// particle's exact orthographic footprint touches (tile_keys.wgsl).

#import light_common
#import particle_inputs
#import tile_keys

@group(0) @binding(0) var<uniform> light: LightUniform;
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
    // Nearest the sun first: depth key 0 at the top of the bounds.
    let depth_max = f32((1u << light.depth_bits) - 1u);
    let range = max(bounds.hi.z - bounds.lo.z, 1e-3);
    let depth = u32(clamp((bounds.hi.z - c.z) / range, 0.0, 1.0) * depth_max);
    emit_tile_keys(lo, hi, light.tiles, depth, light.depth_bits, light.capacity, i);
}

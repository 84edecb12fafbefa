// Fits the light view to the particles: light-space bounds of every particle's ellipsoid, by
// atomic max over order-preserving integer encodings (no float atomics, no readback).

#import light_common
#import particle_inputs

@group(0) @binding(0) var<uniform> light: LightUniform;
@group(0) @binding(6) var<storage, read_write> bounds: array<atomic<u32>, 8>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if i >= field_args[3] {
        return;
    }
    let p = particles[i];
    let c = light_space(light, p.center);
    let e = vec3f(light_extent(light, p), p.semi_axes.x + p.semi_axes.y + p.semi_axes.z);
    let lo = c - e;
    let hi = c + e;
    atomicMax(&bounds[0], ordered(-lo.x));
    atomicMax(&bounds[1], ordered(-lo.y));
    atomicMax(&bounds[2], ordered(-lo.z));
    atomicMax(&bounds[3], ordered(hi.x));
    atomicMax(&bounds[4], ordered(hi.y));
    atomicMax(&bounds[5], ordered(hi.z));
}

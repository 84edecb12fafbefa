// Per-particle sun transmittance (the talk's "Computing light occlusion"): walk the particle's
// light-space tile list from the sun down to the particle, adding each occluder's optical depth
// along the ray toward the sun from where sunlight enters the particle (its sunward surface,
// pulled in a little; the talk uses the centre) as chord x density x morph x sigma, and stop
// once the transparency falls below 0.01. The orthographic view makes the ray one point in
// light space, so the one tile under that point lists every occluder of that ray.

const SUN_POINT_DEPTH: f32 = 0.8;

#import light_common

@group(0) @binding(0) var<uniform> light: LightUniform;
@group(0) @binding(1) var<storage, read_write> particles: array<Particle>;
@group(0) @binding(2) var<storage, read> field_args: array<u32, 4>;
@group(0) @binding(4) var<storage, read> values: array<u32>;
@group(0) @binding(6) var<storage, read> bounds_raw: array<u32, 8>;
@group(0) @binding(7) var<storage, read> ranges: array<vec2u>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if i >= field_args[3] {
        return;
    }
    let bounds = decode_bounds(bounds_raw);
    // Measured where sunlight enters the particle (field::occlusion::sun_point).
    let me = particles[i];
    let local = quat_rotate(quat_conjugate(me.rotation), light.toward_sun);
    let origin = me.center + light.toward_sun * length(me.semi_axes * local) * SUN_POINT_DEPTH;
    let c = light_space(light, origin);
    let tile = light_tile(light, bounds, c.xy);
    let range = ranges[u32(tile.x) + light.tiles * u32(tile.y)];
    // Depth keys are quantised: allow for two steps of it.
    let cutoff = c.z - light.max_radius - 2.0 * (bounds.hi.z - bounds.lo.z) / f32(1u << light.depth_bits);
    var tau = 0.0;
    for (var k = range.x; k < range.y; k++) {
        let j = values[k];
        if j == i {
            continue;
        }
        let q = particles[j];
        // Sorted from the sun: past this depth no occluder reaches the sun side of the origin.
        if dot(q.center, light.toward_sun) < cutoff {
            break;
        }
        let t = ray_ellipsoid(q, origin, light.toward_sun);
        tau += max(t.y - max(t.x, 0.0), 0.0) * q.density * q.morph * light.sigma;
        // The walk goes on while multiply-scattered light gets through (it outlasts the direct
        // beam: 1 / (1 + k tau) against exp(-tau)).
        if 1.0 / (1.0 + tau * light.ms_scale) < MIN_TRANSMITTANCE {
            break;
        }
    }
    // Direct sunlight, and the two-stream diffuse transmission of the multiply-scattered light.
    particles[i].sun_transmittance = vec2f(exp(-tau), 1.0 / (1.0 + tau * light.ms_scale));
}

// Per-particle optical depths along the sun's ray (the talk's "Computing light occlusion",
// extended to both halves of the ray): walk the particle's light-space tile list, adding each
// other particle's chord x density x morph x sigma along the ray toward the sun from where
// sunlight enters the particle (its sunward surface, pulled in a little; the talk uses the
// centre), and along the ray away from the sun from where it leaves. The first is the cloud
// above the particle, which dims its sunlight; the second the cloud below it, which reflects
// light back up (field::transport turns both into the light the particle receives). The
// orthographic view makes each ray one point in light space, so the one tile under that point
// lists every particle on it. Diffused light is exchanged mostly with nearby cloud: for it each
// chord is weighted by 1 / (1 + (t / L)^2) at distance t along the ray (field::transport).

const SUN_POINT_DEPTH: f32 = 0.8;
// Scaled optical depth (1 - g) tau below a particle past which more cloud under it no longer
// changes its light (field::transport::slab_mean_radiance is within 2% of its limit).
const DEEP_BELOW: f32 = 50.0;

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
    // Measured where sunlight enters and leaves the particle (field::occlusion::sun_point).
    let me = particles[i];
    let reach = ellipsoid_reach(me, light.toward_sun) * SUN_POINT_DEPTH;
    let entry = me.center + light.toward_sun * reach;
    let exit = me.center - light.toward_sun * reach;
    let c = light_space(light, entry);
    let tile = light_tile(light, bounds, c.xy);
    let range = ranges[u32(tile.x) + light.tiles * u32(tile.y)];
    // Depth keys are quantised: allow for two steps of it.
    let cutoff = c.z - light.max_radius - 2.0 * (bounds.hi.z - bounds.lo.z) / f32(1u << light.depth_bits);
    let k = 1.0 - light.mean_cosine;
    let l = light.diffusion_length;
    var above = 0.0;
    var above_near = 0.0;
    var below_near = 0.0;
    var above_done = false;
    for (var n = range.x; n < range.y; n++) {
        let j = values[n];
        if j == i {
            continue;
        }
        let q = particles[j];
        let density = q.density * q.morph * light.sigma;
        // Sorted from the sun: past this depth no occluder reaches the sun side of the entry.
        above_done = above_done || dot(q.center, light.toward_sun) < cutoff;
        if !above_done {
            let t = max(ray_ellipsoid(q, entry, light.toward_sun), vec2f(0.0));
            above += max(t.y - t.x, 0.0) * density;
            above_near += near_chord(t, l) * density;
            // Diffused light outlasts the direct beam (1 / (1 + 3/4 k tau) against exp(-tau)):
            // the walk goes on until that is gone too.
            above_done = 1.0 / (1.0 + 0.75 * k * above) < MIN_TRANSMITTANCE;
        }
        let t = max(ray_ellipsoid(q, exit, -light.toward_sun), vec2f(0.0));
        below_near += near_chord(t, l) * density;
        if above_done && k * below_near > DEEP_BELOW {
            break;
        }
    }
    particles[i].sun_optical_depth = vec2f(above, bitcast<f32>(pack2x16float(vec2f(above_near, below_near))));
}

// The chord [t.x, t.y] (clipped to t >= 0) weighted by 1 / (1 + (t / l)^2): l (atan(t1 / l) -
// atan(t0 / l)); 0 for a miss.
fn near_chord(t: vec2f, l: f32) -> f32 {
    if t.y <= t.x {
        return 0.0;
    }
    return l * (atan(t.y / l) - atan(t.x / l));
}

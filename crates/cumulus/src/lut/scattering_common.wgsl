// Shared by the particle scattering passes (Yusov 2014, "Pre-computed lighting"; method.md §3):
// light transport in ONE homogeneous unit sphere of optical radius tau (extinction tau per unit
// length, albedo 1), lit by a collimated beam of unit irradiance travelling along LIGHT = +z.
//
// Radiance is stored in the viewing convention: L(P, v) is the radiance a camera at P sees when it
// looks along v, i.e. light arriving at P from the chord P + s v, travelling along -v. So
//   L_n(P, v) = integral over s of tau exp(-tau s) J_n(P + s v, v)            (integrate pass)
//   J_n(x, v) = integral over the sphere of p(w . v) L_{n-1}(x, w) dw       (gather pass)
//   J_1(x, v) = p(-LIGHT . v) T_sun(x),  T_sun(x) = exp(-tau * distance from x toward the sun).
//
// Four optical radii are computed at once, one per RGBA channel, sharing every position and fetch.
// Orders >= 2 are solved for the delta-truncated particle (phase.rs `delta_truncated`): the
// droplets' sub-degree forward peak counts as unscattered light, the optical radius shrinks to
// tau_ms = tau (1 - F) and the phase function is the smooth remainder; single scattering keeps
// the true tau and, at run time, the true phase function.
// By symmetry about LIGHT the point is parameterised by (r, theta_s) in the x-z plane; by mirror
// symmetry about that plane the view azimuth needs only [0, pi].
// CPU twin of the coordinate maps: lut/scattering.rs (tests hold them together).

#import phase
#import math

struct ScatteringParams {
    volume_size: vec4<u32>,  // n_theta_s, n_phi, n_theta_v, n_r of the volume (iteration) tables
    surface_size: vec4<u32>, // n_theta_s, n_phi, n_theta_v, n_levels of the surface LUT
    tau: vec4<f32>,          // optical radius of this batch's four levels, one per channel
    tau_ms: vec4<f32>,       // their delta-truncated optical radii, for orders >= 2
    phase: vec4<f32>,        // PhaseParams of the truncated phase function: g_hg, g_d, alpha, w_d
    first_level: u32,        // surface-LUT level of channel 0
    steps: u32,              // segments per chord
    order: u32,              // scattering order the gather pass produces (>= 2)
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: ScatteringParams;
@group(0) @binding(1) var volume_sampler: sampler;

const LIGHT: vec3<f32> = vec3<f32>(0.0, 0.0, 1.0);

fn phase_params() -> PhaseParams {
    return PhaseParams(params.phase.x, params.phase.y, params.phase.z, params.phase.w);
}

// Node i of n spread evenly over [0, range], endpoints included (node-centred grids: the texel
// centres of a linear-filtered texture sit exactly on the nodes).
fn node(i: u32, n: u32, range: f32) -> f32 {
    return f32(i) / f32(n - 1u) * range;
}

// Radius of the volume grid's unit coordinate x: nodes crowd toward the surface, where the sun's
// transmittance falls within one mean free path (1/tau) of thick particles.
fn radius_from_unit(x: f32) -> f32 {
    let y = 1.0 - x;
    return 1.0 - y * y * y;
}
fn unit_from_radius(r: f32) -> f32 {
    return 1.0 - pow(clamp(1.0 - r, 0.0, 1.0), 1.0 / 3.0);
}

struct Frame {
    x: vec3<f32>,
    y: vec3<f32>,
    z: vec3<f32>,
}

// Local frame at a point with unit position p_hat: z inward (-p_hat), x along the light's
// tangential component, y = z cross x (normal to the plane of the point and the light).
fn local_frame(p_hat: vec3<f32>) -> Frame {
    let z = -p_hat;
    var t = LIGHT - dot(LIGHT, z) * z;
    if dot(t, t) < 1e-12 {
        // On the light axis every azimuth is equivalent; any tangent will do.
        t = vec3<f32>(1.0, 0.0, 0.0) - z.x * z;
    }
    let x = normalize(t);
    return Frame(x, cross(z, x), z);
}

// The canonical point at zenith angle theta_s from LIGHT, in the x-z plane (the frame there has
// x = (-cos, 0, sin), y = +y).
fn canonical_direction(theta_s: f32) -> vec3<f32> {
    return vec3<f32>(sin(theta_s), 0.0, cos(theta_s));
}

fn frame_direction(f: Frame, theta_v: f32, phi: f32) -> vec3<f32> {
    return cos(theta_v) * f.z + sin(theta_v) * (cos(phi) * f.x + sin(phi) * f.y);
}

// Distance from p (inside the unit sphere) along unit d to the surface.
fn exit_distance(p: vec3<f32>, d: vec3<f32>) -> f32 {
    let b = dot(p, d);
    let c = dot(p, p) - 1.0;
    return max(0.0, -b + sqrt(max(b * b - c, 0.0)));
}

// Single scattering without the phase function, per channel: the integral over the chord from p
// along v of tau exp(-tau (s + d_sun(s))), the exponent taken linear within each segment (exact for
// any tau when the path to the sun changes linearly). Segments crowd cubically toward p.
fn single_scattering(p: vec3<f32>, v: vec3<f32>, steps: u32, tau: vec4<f32>) -> vec4<f32> {
    let t_exit = exit_distance(p, v);
    var sum = vec4<f32>(0.0);
    var s0 = 0.0;
    var a0 = s0 + exit_distance(p, -LIGHT);
    for (var k = 1u; k <= steps; k++) {
        let x = f32(k) / f32(steps);
        let s1 = t_exit * x * x * x;
        let a1 = s1 + exit_distance(p + v * s1, -LIGHT);
        let ds = s1 - s0;
        let da = a1 - a0;
        let e0 = exp(-tau * a0);
        let e1 = exp(-tau * a1);
        // tau * integral of exp(-tau a(s)) ds with a linear in s.
        let linear = select(tau * ds * e0, ds * (e0 - e1) / da, abs(da) > 1e-6);
        sum += linear;
        s0 = s1;
        a0 = a1;
    }
    return sum;
}

// Coordinates of (p, v) in a volume table: texture coordinates of the two r-blocks around p's
// radius and the weight between them (manual filtering of the 4th coordinate, method.md §2).
struct VolumeLookup {
    uvw0: vec3<f32>,
    uvw1: vec3<f32>,
    f: f32,
}

fn texel_coord(x: f32, n: u32) -> f32 {
    return (clamp(x, 0.0, 1.0) * f32(n - 1u) + 0.5) / f32(n);
}

fn volume_lookup(p: vec3<f32>, v: vec3<f32>) -> VolumeLookup {
    let size = params.volume_size;
    let r = length(p);
    var p_hat = LIGHT;
    if r > 1e-6 {
        p_hat = p / r;
    }
    let f = local_frame(p_hat);
    let theta_s = acos(clamp(dot(p_hat, LIGHT), -1.0, 1.0));
    let theta_v = acos(clamp(dot(v, f.z), -1.0, 1.0));
    let phi = abs(atan2(dot(v, f.y), dot(v, f.x)));
    let c_r = clamp(unit_from_radius(r), 0.0, 1.0) * f32(size.w - 1u);
    let i0 = min(u32(floor(c_r)), size.w - 2u);
    let c_v = clamp(theta_v / PI, 0.0, 1.0) * f32(size.z - 1u);
    let depth = f32(size.z * size.w);
    let u = texel_coord(theta_s / PI, size.x);
    let w = texel_coord(phi / PI, size.y);
    var out: VolumeLookup;
    out.uvw0 = vec3<f32>(u, w, (f32(i0 * size.z) + c_v + 0.5) / depth);
    out.uvw1 = vec3<f32>(u, w, (f32((i0 + 1u) * size.z) + c_v + 0.5) / depth);
    out.f = c_r - f32(i0);
    return out;
}

// Integral over the chord from p along v of tau exp(-tau s) J(p + s v, v), J read from a volume
// table with filtering. Exponential weights are exact per segment; J is taken at the midpoints.
fn integrate_source(source: texture_3d<f32>, p: vec3<f32>, v: vec3<f32>, steps: u32) -> vec4<f32> {
    let t_exit = exit_distance(p, v);
    let tau = params.tau_ms;
    var sum = vec4<f32>(0.0);
    var s0 = 0.0;
    for (var k = 1u; k <= steps; k++) {
        let x = f32(k) / f32(steps);
        let s1 = t_exit * x * x * x;
        let q = volume_lookup(p + v * (0.5 * (s0 + s1)), v);
        let j0 = textureSampleLevel(source, volume_sampler, q.uvw0, 0.0);
        let j1 = textureSampleLevel(source, volume_sampler, q.uvw1, 0.0);
        sum += mix(j0, j1, q.f) * (exp(-tau * s0) - exp(-tau * s1));
        s0 = s1;
    }
    return sum;
}

// Position and direction of volume texel `id` (x: theta_s, y: phi, z: theta_v + n_theta_v * r).
struct VolumeTexel {
    p: vec3<f32>,
    v: vec3<f32>,
    frame: Frame,
}

// Whether invocation `id` lies beyond the volume table (its z runs over levels x view zeniths).
fn outside_volume(id: vec3<u32>) -> bool {
    let size = params.volume_size;
    return id.x >= size.x || id.y >= size.y || id.z >= size.z * size.w;
}

fn volume_texel(id: vec3<u32>) -> VolumeTexel {
    let size = params.volume_size;
    let i_v = id.z % size.z;
    let i_r = id.z / size.z;
    let theta_s = node(id.x, size.x, PI);
    let p_hat = canonical_direction(theta_s);
    let r = radius_from_unit(f32(i_r) / f32(size.w - 1u));
    let f = local_frame(p_hat);
    var t: VolumeTexel;
    t.p = p_hat * r;
    t.v = frame_direction(f, node(i_v, size.z, PI), node(id.y, size.y, PI));
    t.frame = f;
    return t;
}

// Run-time lookup of the particle scattering LUT (lut/scattering.rs): single scattering without
// the phase function (R) and orders >= 2 (G) leaving a particle of optical radius tau toward a
// camera that looks at point p of its unit sphere along v, lit by light travelling along `light`,
// per unit irradiance. Twin of `ScatteringSettings::surface_coords` and `ScatteringLut::lookup`.
// The texture is n_theta_s x n_phi x (n_theta_v * levels), node-centred; the level axis is
// filtered by hand (method.md §2, SAMPLE_4D_LUT). The LUT's texture and sampler are arguments, so
// a pass binds only what it reads.

struct ScatteringLutInfo {
    size: vec4<u32>,  // n_theta_s, n_phi, n_theta_v, levels
    tau_min: f32,     // optical radius of level 0; level k is tau_min 2^k
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

struct ScatteringCoords {
    nodes: vec4<f32>,      // fractional node coordinates: theta_s, phi, theta_v, level
    thin_scale: vec2<f32>, // below tau_min: (tau / tau_min, (tau / tau_min)^2)
}

const SCATTERING_LOOKUP_PI: f32 = 3.14159265358979;

fn scattering_lut_coords(info: ScatteringLutInfo, tau: f32, p: vec3<f32>, v: vec3<f32>, light: vec3<f32>) -> ScatteringCoords {
    let p_hat = normalize(p);
    let z = -p_hat;
    var t = light - dot(light, z) * z;
    if dot(t, t) < 1e-12 {
        // On the light axis every azimuth is equivalent.
        t = vec3<f32>(1.0, 0.0, 0.0) - z.x * z;
    }
    let x = normalize(t);
    let y = cross(z, x);
    let theta_s = acos(clamp(dot(p_hat, light), -1.0, 1.0));
    let theta_v = min(acos(clamp(dot(v, z), -1.0, 1.0)), 0.5 * SCATTERING_LOOKUP_PI);
    let phi = abs(atan2(dot(v, y), dot(v, x)));
    let n = vec4<f32>(info.size - vec4<u32>(1u));
    let ratio = min(tau / info.tau_min, 1.0);
    var c: ScatteringCoords;
    c.nodes = vec4<f32>(
        theta_s / SCATTERING_LOOKUP_PI * n.x,
        phi / SCATTERING_LOOKUP_PI * n.y,
        theta_v / (0.5 * SCATTERING_LOOKUP_PI) * n.z,
        clamp(log2(tau / info.tau_min), 0.0, n.w),
    );
    c.thin_scale = vec2<f32>(ratio, ratio * ratio);
    return c;
}

fn scattering_lookup(lut: texture_3d<f32>, lut_sampler: sampler, info: ScatteringLutInfo, tau: f32, p: vec3<f32>, v: vec3<f32>, light: vec3<f32>) -> vec2<f32> {
    let c = scattering_lut_coords(info, tau, p, v, light);
    let size = vec3<f32>(vec3<u32>(info.size.x, info.size.y, info.size.z * info.size.w));
    let level0 = min(floor(c.nodes.w), f32(info.size.w) - 2.0);
    let f = select(c.nodes.w - level0, 0.0, info.size.w < 2u);
    let level = max(level0, 0.0);
    let u = (c.nodes.x + 0.5) / size.x;
    let w = (c.nodes.y + 0.5) / size.y;
    let z0 = (level * f32(info.size.z) + c.nodes.z + 0.5) / size.z;
    let z1 = (min(level + 1.0, f32(info.size.w) - 1.0) * f32(info.size.z) + c.nodes.z + 0.5) / size.z;
    let a = textureSampleLevel(lut, lut_sampler, vec3<f32>(u, w, z0), 0.0).rg;
    let b = textureSampleLevel(lut, lut_sampler, vec3<f32>(u, w, z1), 0.0).rg;
    return mix(a, b, f) * c.thin_scale;
}

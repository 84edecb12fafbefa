// Run-time lookup of the particle scattering LUT (lut/scattering.rs): single scattering without
// the phase function (R) and orders >= 2 (G) leaving a particle of optical radius tau toward a
// camera that looks at point p of its unit sphere along v, lit by light travelling along `light`,
// per unit irradiance. Twin of `ScatteringSettings::surface_coords` and `ScatteringLut::lookup`.
// The texture is n_theta_s x n_phi x (n_theta_v * levels), node-centred; the level axis is
// filtered by hand (method.md §2, SAMPLE_4D_LUT), here through four levels (cubic in log-log,
// see `scattering_mix_levels`). The LUT's texture and sampler are arguments, so
// a pass binds only what it reads.

#import math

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
    let theta_v = min(acos(clamp(dot(v, z), -1.0, 1.0)), 0.5 * PI);
    let phi = abs(atan2(dot(v, y), dot(v, x)));
    let n = vec4<f32>(info.size - vec4<u32>(1u));
    let ratio = min(tau / info.tau_min, 1.0);
    var c: ScatteringCoords;
    c.nodes = vec4<f32>(
        theta_s / PI * n.x,
        phi / PI * n.y,
        theta_v / (0.5 * PI) * n.z,
        clamp(log2(tau / info.tau_min), 0.0, n.w),
    );
    c.thin_scale = vec2<f32>(ratio, ratio * ratio);
    return c;
}

// Interpolation across the levels, at fractional level t from `first`, of the values of levels
// first..first+n (n <= 4, around t's interval): the cubic in log value over log tau; geometric
// between the two neighbouring levels where a value of the stencil is not positive, linear where
// one of those is not. Twin of `scattering::mix_levels`.
fn scattering_mix_levels(values: array<vec2<f32>, 4>, n: u32, t: f32) -> vec2<f32> {
    if n < 2u {
        return values[0];
    }
    let k = min(u32(max(floor(t), 0.0)), n - 2u);
    let a = values[k];
    let b = values[k + 1u];
    let f = t - f32(k);
    var positive = vec2<bool>(true, true);
    var log_sum = vec2<f32>(0.0);
    // Constant trip counts (n <= 4), so compilers unroll these loops (raster_blend.wgsl says
    // why that matters on the software GPU).
    for (var i = 0u; i < 4u; i++) {
        if i >= n {
            continue;
        }
        var w = 1.0;
        for (var j = 0u; j < 4u; j++) {
            if j != i && j < n {
                w *= (t - f32(j)) / (f32(i) - f32(j));
            }
        }
        positive = positive & (values[i] > vec2<f32>(0.0));
        log_sum += w * log(max(values[i], vec2<f32>(1e-30)));
    }
    let tiny = vec2<f32>(1e-30);
    let geometric = exp(mix(log(max(a, tiny)), log(max(b, tiny)), f));
    let neighbours = (a > vec2<f32>(0.0)) & (b > vec2<f32>(0.0));
    return select(mix(a, b, f), select(geometric, exp(log_sum), positive), neighbours);
}

fn scattering_lookup(lut: texture_3d<f32>, lut_sampler: sampler, info: ScatteringLutInfo, tau: f32, p: vec3<f32>, v: vec3<f32>, light: vec3<f32>) -> vec2<f32> {
    let c = scattering_lut_coords(info, tau, p, v, light);
    let levels = info.size.w;
    let size = vec3<f32>(vec3<u32>(info.size.x, info.size.y, info.size.z * levels));
    // The stencil of levels (`scattering::level_stencil`): four around the interval, shifted
    // inward at the ends.
    let n = min(levels, 4u);
    let k = min(u32(floor(c.nodes.w)), max(levels, 2u) - 2u);
    let first = min(max(k, 1u) - 1u, levels - n);
    let u = (c.nodes.x + 0.5) / size.x;
    let w = (c.nodes.y + 0.5) / size.y;
    var values: array<vec2<f32>, 4>;
    for (var i = 0u; i < 4u; i++) {
        if i < n {
            let z = (f32((first + i) * info.size.z) + c.nodes.z + 0.5) / size.z;
            values[i] = textureSampleLevel(lut, lut_sampler, vec3<f32>(u, w, z), 0.0).rg;
        }
    }
    return scattering_mix_levels(values, n, c.nodes.w - f32(first)) * c.thin_scale;
}

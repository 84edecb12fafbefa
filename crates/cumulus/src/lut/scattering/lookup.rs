//! CPU lookup of the runtime table, the twin of `scattering_lookup.wgsl`: surface coordinates,
//! interpolation, and the cubic mix of levels in log radiance over log tau.

use super::*;

/// Where a (point, view, light) configuration falls in the surface LUT: fractional node
/// coordinates (theta_s, phi, theta_v, level) and the thin-particle scale factors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceCoords {
    pub nodes: [f64; 4],
    /// Below the thinnest level, single scattering scales with tau and orders >= 2 with tau^2.
    pub thin_scale: [f64; 2],
}

impl ScatteringSettings {
    /// Where `p` on the unit sphere, seen along `v` (into it), lit by light travelling along
    /// `light`, falls in the surface LUT of a particle of optical radius `tau`.
    pub fn surface_coords(&self, tau: f64, p: glam::DVec3, v: glam::DVec3, light: glam::DVec3) -> SurfaceCoords {
        let p_hat = p.normalize();
        let z = -p_hat;
        let mut t = light - light.dot(z) * z;
        if t.length_squared() < 1e-12 {
            // On the light axis every azimuth is equivalent (WGSL `local_frame` does the same).
            t = glam::DVec3::X - z.x * z;
        }
        let x = t.normalize();
        let y = z.cross(x);
        let theta_s = p_hat.dot(light).clamp(-1.0, 1.0).acos();
        let theta_v = v.dot(z).clamp(-1.0, 1.0).acos().min(0.5 * PI);
        let phi = v.dot(y).atan2(v.dot(x)).abs();
        let [ns, np, nv] = self.surface;
        let ratio = (tau / f64::from(self.tau_min)).min(1.0);
        SurfaceCoords {
            nodes: [
                theta_s / PI * f64::from(ns - 1),
                phi / PI * f64::from(np - 1),
                theta_v / (0.5 * PI) * f64::from(nv - 1),
                (tau / f64::from(self.tau_min)).log2().clamp(0.0, f64::from(self.levels - 1)),
            ],
            thin_scale: [ratio, ratio * ratio],
        }
    }
}

impl ScatteringLut {
    /// (single scattering without the phase, orders >= 2) leaving the particle toward a camera
    /// that looks at `p` along `v`, per unit irradiance of light travelling along `light`, read
    /// from the table as the shaders read it (linear in every coordinate).
    pub fn lookup(&self, tau: f64, p: glam::DVec3, v: glam::DVec3, light: glam::DVec3) -> [f64; 2] {
        let c = self.settings.surface_coords(tau, p, v, light);
        let [single, multiple] = interpolate(&self.settings, &self.data, &c);
        [single * c.thin_scale[0], multiple * c.thin_scale[1]]
    }

    /// GPU memory of the runtime table, bytes (Rg16Float).
    pub fn bytes(&self) -> u64 {
        self.data.len() as u64 * 4
    }
}

/// Interpolation of a surface table (`[f32; N]` texels, x fastest) at fractional node
/// coordinates, as the shaders read it: trilinear within each level of the stencil around the
/// optical radius (what the texture units do), then across the levels by [`mix_levels`].
pub(super) fn interpolate<const N: usize>(
    settings: &ScatteringSettings,
    data: &[[f32; N]],
    c: &SurfaceCoords,
) -> [f64; N] {
    let [ns, np, nv] = settings.surface;
    let dims = [ns, np, nv];
    let base: [u32; 3] = std::array::from_fn(|a| (c.nodes[a].floor() as u32).min(dims[a].saturating_sub(2)));
    let frac: [f64; 3] = std::array::from_fn(|a| if dims[a] < 2 { 0.0 } else { c.nodes[a] - f64::from(base[a]) });
    let (first, count) = level_stencil(c.nodes[3], settings.levels);
    let mut levels = [[0.0; N]; 4];
    for (l, out) in levels.iter_mut().take(count as usize).enumerate() {
        let level = first + l as u32;
        for corner in 0..8u32 {
            let mut w = 1.0;
            let mut idx = [0u32; 3];
            for a in 0..3 {
                let bit = (corner >> a) & 1;
                idx[a] = (base[a] + bit).min(dims[a] - 1);
                w *= if bit == 1 { frac[a] } else { 1.0 - frac[a] };
            }
            if w == 0.0 {
                continue;
            }
            let t = data[(((idx[2] + nv * level) * np + idx[1]) * ns + idx[0]) as usize];
            for ch in 0..N {
                out[ch] += w * f64::from(t[ch]);
            }
        }
    }
    std::array::from_fn(|ch| {
        let values: Vec<f64> = levels[..count as usize].iter().map(|v| v[ch]).collect();
        mix_levels(&values, first, c.nodes[3])
    })
}

/// Levels read to interpolate at fractional level `x` (in [0, levels - 1]): (first, count), the
/// four around the interval of `x` (shifted inward at the ends), or all when there are fewer.
pub fn level_stencil(x: f64, levels: u32) -> (u32, u32) {
    let count = levels.min(4);
    let k = (x.max(0.0).floor() as u32).min(levels.saturating_sub(2));
    (k.saturating_sub(1).min(levels - count), count)
}

/// Interpolation across the levels (a factor 2 apart in optical radius) of `values`, the levels
/// `first..` of [`level_stencil`], at fractional level `x`: the cubic through the four in log
/// value over log tau, which is exact for power laws of tau (thin particles: single scattering
/// grows like tau, orders >= 2 like tau^2, where linear interpolation is 6% and 25% too bright
/// midway) and follows the bending of thick particles' curves. Where a value of the stencil is
/// not positive (f16 underflow in deep shadow), geometric between the two neighbouring levels,
/// or linear where one of those is not positive either. Twin of WGSL `scattering_mix_levels`.
pub fn mix_levels(values: &[f64], first: u32, x: f64) -> f64 {
    let n = values.len();
    if n < 2 {
        return values.first().copied().unwrap_or(0.0);
    }
    let t = x - f64::from(first);
    let k = (t.max(0.0).floor() as usize).min(n - 2);
    let (a, b, f) = (values[k], values[k + 1], t - k as f64);
    if !(a > 0.0 && b > 0.0) {
        return a + (b - a) * f;
    }
    if values.iter().any(|&v| v <= 0.0) {
        return a.powf(1.0 - f) * b.powf(f);
    }
    let mut log = 0.0;
    for (i, v) in values.iter().enumerate() {
        let mut w = 1.0;
        for j in 0..n {
            if j != i {
                w *= (t - j as f64) / (i as f64 - j as f64);
            }
        }
        log += w * v.ln();
    }
    log.exp()
}

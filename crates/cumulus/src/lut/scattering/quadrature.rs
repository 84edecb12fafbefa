//! Quadrature of the scattering tables: node placement, cell weights, fluxes through the
//! particle's surface, and the gather kernel (CPU side of the precompute).

use super::*;

/// Unscattered fraction of a collimated beam through a sphere of optical radius tau:
/// the disk integral of exp(-2 tau cos) = (1 - (1 + 2 tau) e^{-2 tau}) / (2 tau^2).
pub fn transmitted_fraction(tau: f64) -> f64 {
    if tau < 1e-4 {
        return 1.0 - 4.0 * tau / 3.0;
    }
    (1.0 - (1.0 + 2.0 * tau) * (-2.0 * tau).exp()) / (2.0 * tau * tau)
}

/// Node i of n over [0, range], endpoints included (twin of WGSL `node`).
pub fn node(i: u32, n: u32, range: f64) -> f64 {
    f64::from(i) / f64::from(n - 1) * range
}

/// Radius of the volume grid's unit coordinate (twin of WGSL `radius_from_unit`).
pub fn radius_from_unit(x: f64) -> f64 {
    let y = 1.0 - x;
    1.0 - y * y * y
}

/// Quadrature weights of node i of n over [0, range] clipped to [0, clip]: the integral of
/// `f(theta)` over the node's cell, `f` given as its antiderivative `big_f`.
fn cell_weight(i: u32, n: u32, range: f64, clip: f64, big_f: impl Fn(f64) -> f64) -> f64 {
    let h = range / f64::from(n - 1);
    let c = node(i, n, range);
    let lo = (c - 0.5 * h).max(0.0);
    let hi = (c + 0.5 * h).min(range).min(clip);
    if hi <= lo { 0.0 } else { big_f(hi) - big_f(lo) }
}

/// Outgoing flux through the sphere's surface of a radiance table in the viewing convention,
/// `value(i_theta_s, i_phi, i_theta_v)` at nodes over theta_v in [0, theta_range], of which the
/// inward hemisphere [0, pi/2] counts: the integral over the surface and the hemisphere of
/// L cos(theta_v), by the nodes' cell weights. For smooth tables (orders >= 2); single
/// scattering carries the sharply peaked phase function and uses [`single_scattering_flux`].
pub(super) fn surface_flux(n: [u32; 3], theta_range: f64, value: impl Fn(u32, u32, u32) -> f64) -> f64 {
    let [n_s, n_phi, n_v] = n;
    let d_phi = PI / f64::from(n_phi - 1);
    let mut total = 0.0;
    for i in 0..n_s {
        // Ring of the surface about the light axis: 2 pi sin(theta_s) d theta_s.
        let w_s = cell_weight(i, n_s, PI, PI, |t| -2.0 * PI * t.cos());
        for k in 0..n_phi {
            let w_phi = if k == 0 || k == n_phi - 1 { d_phi } else { 2.0 * d_phi };
            for j in 0..n_v {
                // cos(theta_v) sin(theta_v) d theta_v over the inward hemisphere.
                let w_v = cell_weight(j, n_v, theta_range, 0.5 * PI, |t| 0.5 * t.sin().powi(2));
                total += w_s * w_phi * w_v * value(i, k, j);
            }
        }
    }
    total
}

/// Samples of the single-scattering flux integral.
const SINGLE_FLUX_SAMPLES: u32 = 1 << 16;

/// Single-scattered flux leaving the sphere over the incident flux (pi), for single scattering
/// without the phase `ss(p, v)`: the integral over the surface and the inward hemisphere of
/// phase(-light . v) ss cos(theta_v). The phase function of cloud droplets peaks within a degree,
/// far narrower than any table cell, so directions are drawn from the phase function itself
/// (the scattered light's direction -v around the light) and points uniformly over the surface:
/// flux / pi = 4 mean(ss cos(theta_v)) over samples with v inward. Stratified and deterministic.
pub fn single_scattering_flux(phase: &PhaseFunction, ss: impl Fn(glam::DVec3, glam::DVec3) -> f64) -> f64 {
    let n = (SINGLE_FLUX_SAMPLES as f64).sqrt() as u32;
    let mut sum = 0.0;
    for a in 0..n {
        for b in 0..n {
            // A low-discrepancy offset per stratum (R2 sequence) decorrelates the four dimensions.
            let k = f64::from(a * n + b);
            let u = [
                (f64::from(a) + (k * 0.754_877_666).fract()) / f64::from(n),
                (k * 0.569_840_291).fract(),
                (f64::from(b) + (k * 0.362_437_95).fract()) / f64::from(n),
                (k * 0.618_033_988_7).fract(),
            ];
            let cos_p = 2.0 * u[0] - 1.0;
            let az_p = 2.0 * PI * u[1];
            let sin_p = (1.0 - cos_p * cos_p).max(0.0).sqrt();
            let p = glam::DVec3::new(sin_p * az_p.cos(), sin_p * az_p.sin(), cos_p);
            let cos_scatter = phase.sample(u[3], u[2]);
            let sin_scatter = (1.0 - cos_scatter * cos_scatter).max(0.0).sqrt();
            let az = 2.0 * PI * ((k * 0.414_213_562).fract());
            // The scattered light travels along `out` (angle acos(cos_scatter) from the light);
            // the camera that sees it looks along v = -out.
            let out = glam::DVec3::new(sin_scatter * az.cos(), sin_scatter * az.sin(), cos_scatter);
            let v = -out;
            let cos_v = v.dot(-p);
            if cos_v > 0.0 {
                sum += ss(p, v) * cos_v;
            }
        }
    }
    4.0 * sum / f64::from(n * n)
}

/// Sub-samples per axis of an input cell when averaging the phase function for the gather kernel.
const KERNEL_SUBSAMPLES: u32 = 4;
/// Sinkhorn balancing sweeps; the balance converges geometrically, far below f16 precision.
const KERNEL_BALANCE_SWEEPS: u32 = 200;
/// Most stored directions per point the gather pass stages (WGSL `MAX_POINT_DIRECTIONS`).
pub(super) const MAX_POINT_DIRECTIONS: u32 = 512;
/// Most kernel weights the gather pass's uniform buffer holds (64 KiB of f32).
pub const MAX_KERNEL_WEIGHTS: u32 = 16_384;

/// The gather weights `W[theta_out][theta_in][|delta_phi|]` (offsets 0..=pi, n_phi of them) of
/// scattering_gather.wgsl on the volume grid: the phase function averaged over each input cell times the cell's solid angle, then
/// balanced (Sinkhorn) so that (a) every output direction's weights sum to 1 (a uniform radiance
/// field stays uniform) and (b) sum over outputs of W * cell_out = cell_in (every input
/// direction's energy is scattered out exactly once).
pub fn gather_kernel(phase: &PhaseFunction, settings: &ScatteringSettings) -> Vec<f32> {
    let n_theta = settings.volume[2];
    let n_full = 2 * (settings.volume[1] - 1);
    let d_theta = PI / f64::from(n_theta - 1);
    let d_phi = PI / f64::from(settings.volume[1] - 1);
    // Solid angle of a theta band's cell (over one azimuth step).
    let band = |j: u32| {
        let t = node(j, n_theta, PI);
        let (lo, hi) = ((t - 0.5 * d_theta).max(0.0), (t + 0.5 * d_theta).min(PI));
        (lo.cos() - hi.cos()) * d_phi
    };
    let m = KERNEL_SUBSAMPLES;
    let nt = n_theta as usize;
    let nf = n_full as usize;
    let mut k = vec![0.0f64; nt * nt * nf];
    for o in 0..n_theta {
        let (so, co) = node(o, n_theta, PI).sin_cos();
        for i in 0..n_theta {
            let t = node(i, n_theta, PI);
            let (lo, hi) = ((t - 0.5 * d_theta).max(0.0), (t + 0.5 * d_theta).min(PI));
            for delta in 0..n_full {
                let dphi = f64::from(delta) * d_phi;
                let (mut sum, mut weight) = (0.0, 0.0);
                for a in 0..m {
                    let theta = lo + (hi - lo) * (f64::from(a) + 0.5) / f64::from(m);
                    for b in 0..m {
                        let phi = dphi + d_phi * ((f64::from(b) + 0.5) / f64::from(m) - 0.5);
                        let cos = co * theta.cos() + so * theta.sin() * phi.cos();
                        sum += theta.sin() * phase.eval(cos);
                        weight += theta.sin();
                    }
                }
                k[(o as usize * nt + i as usize) * nf + delta as usize] = sum / weight * band(i);
            }
        }
    }
    // Balance: rows (o) sum to 1; columns satisfy sum_o band(o) A[o][i] = band(i).
    let bands: Vec<f64> = (0..n_theta).map(band).collect();
    let mut row_scale = vec![1.0; nt];
    let mut col_scale = vec![1.0; nt];
    let a = |k: &[f64], o: usize, i: usize| k[(o * nt + i) * nf..(o * nt + i + 1) * nf].iter().sum::<f64>();
    let sums: Vec<f64> = (0..nt * nt).map(|x| a(&k, x / nt, x % nt)).collect();
    for _ in 0..KERNEL_BALANCE_SWEEPS {
        for o in 0..nt {
            row_scale[o] = 1.0 / (0..nt).map(|i| sums[o * nt + i] * col_scale[i]).sum::<f64>();
        }
        for i in 0..nt {
            col_scale[i] = bands[i] / (0..nt).map(|o| bands[o] * row_scale[o] * sums[o * nt + i]).sum::<f64>();
        }
    }
    // Stored for the offsets 0..=pi only: W(delta) = W(-delta) by mirror symmetry (the cell
    // averages are symmetric; the mean of the two removes rounding).
    let np = settings.volume[1] as usize;
    let mut out = Vec::with_capacity(nt * nt * np);
    for o in 0..nt {
        for i in 0..nt {
            let w = &k[(o * nt + i) * nf..(o * nt + i + 1) * nf];
            for d in 0..np {
                let mean = 0.5 * (w[d] + w[(nf - d) % nf]);
                out.push((mean * row_scale[o] * col_scale[i]) as f32);
            }
        }
    }
    out
}

//! Monte-Carlo ground truth for the particle scattering LUTs (Yusov 2014, §3 of
//! `docs/method.md`): light transport in ONE homogeneous sphere.
//!
//! The sphere has unit radius and extinction `τ` per unit length (so `τ` is its optical radius),
//! single-scattering albedo 1 and a [`PhaseFunction`]. It is lit by a collimated beam of unit
//! irradiance propagating along the unit vector `l` (the LUTs' light direction; `l = (0, 0, 1)`
//! there). Every radiance is per unit irradiance and excludes the directly transmitted,
//! unscattered sun.
//!
//! Direction conventions, used throughout:
//! - `l` is the direction the sun's light *travels* (from the sun into the scene); the sun is
//!   seen toward `−l`.
//! - `v` is the direction a camera *looks*: the light it receives travels along `−v`.
//! - The phase function takes the cosine between the propagation directions before and after
//!   scattering. Sunlight (travelling along `l`) scattered toward the camera (travelling along
//!   `−v`) therefore uses `phase(l · (−v))`: looking straight at the sun (`v = −l`) is the
//!   forward peak, `cos = 1`.
//!
//! [`exit_radiance`] traces backward from the camera with next-event estimation toward the sun
//! (and multiple importance sampling of the sun's phase peak);
//! [`forward_energy`] traces photons forward from the sun; [`transmitted_fraction`] is the
//! analytic unscattered transmission. The tests check them against each other and against
//! quadrature of the single-scattering integral.

use std::f64::consts::PI;

use cumulus_core::phase::PhaseFunction;
use glam::DVec3;
use rayon::prelude::*;

use crate::rng::Pcg32;

/// Paths per parallel batch: each batch has its own generator ([`Pcg32::for_batch`]), so a run
/// is reproducible for a seed whatever the number of threads.
const PATHS_PER_BATCH: u32 = 1024;

/// Scattering orders after which a path is abandoned. With albedo 1 every path ends by escaping,
/// and in the diffusion regime the number of orders grows roughly like `τ²`, far below this for
/// the optical radii of cloud particles (tens); reaching it means a broken invariant (a point
/// that left the sphere undetected). Debug builds assert; release builds drop the rest of the
/// path.
const MAX_SCATTERING_ORDER: u32 = 1_000_000;

/// Below this `2τ` the closed form of [`transmitted_fraction`] cancels; its Taylor series is used.
/// Largest probability with which a backward path continues toward the sun (direction drawn
/// about `−l`) rather than from the phase function about its own direction; the probability used
/// at a vertex is this times the vertex's sun transmittance, so deep vertices, which see no
/// aureole, keep plain phase sampling and the path weight (at most `1/(1 − 0.5) = 2` per vertex)
/// cannot grow over long paths. Chosen by measurement (4 seeds each): at `τ = 2` with the 20 µm
/// cloud fit the relative standard error of `multiple` over 256k paths is 1.8–12% without the
/// mixture (varying from seed to seed: a heavy tail), 0.9–1.2% with 0.15, 0.7–0.9% with 0.3 or
/// 0.5; at `τ = 20` over 64k paths, 2.7–10% without, 2.6–4.2% with 0.5.
const SUN_MIXTURE: f64 = 0.5;

const TRANSMISSION_SERIES_BELOW: f64 = 1.0;

/// Terms of that series: at `2τ < 1` the next term is below `1/(30! · 32) ≈ 1e-34`.
const TRANSMISSION_SERIES_TERMS: i32 = 30;

/// A Monte-Carlo estimate of exit radiance, per unit irradiance, split by scattering order, with
/// the standard error of each part (standard deviation of the per-path estimates over
/// `√paths`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// Radiance of light scattered exactly once.
    pub single: f64,
    /// Radiance of light scattered two or more times.
    pub multiple: f64,
    /// Standard error of `single`.
    pub single_stderr: f64,
    /// Standard error of `multiple`.
    pub multiple_stderr: f64,
}

impl Estimate {
    /// All scattered radiance, `single + multiple`.
    #[must_use]
    pub fn total(&self) -> f64 {
        self.single + self.multiple
    }
}

/// Radiance a camera sees when it looks at the point `p` of the unit sphere along `v`: the light
/// scattered toward the camera anywhere in the sphere that leaves through `p` travelling along
/// `−v`, excluding the unscattered sun, per unit irradiance of a beam travelling along `l`.
///
/// `p` is projected onto the sphere and `v`, `l` are normalised. The estimate is zero when there
/// is nothing to see: `v` does not enter the sphere at `p` (`p · v ≥ 0`), `τ` is not positive
/// and finite, `paths` is 0, or a vector is zero or not finite.
///
/// Method: `paths` backward paths start at `p` along `v`. Free-flight distances are sampled
/// exactly (`−ln(1 − ξ)/τ`, homogeneous medium); a path that flies past the boundary escapes and
/// ends. At a scattering vertex `x` with backward direction `d` (light leaves the vertex
/// travelling along `−d`), the sun's in-scattered radiance is `phase(l · (−d)) · exp(−τ s_sun(x))`,
/// with `s_sun` the distance from `x` to the boundary toward the sun (along `−l`). The next
/// backward direction `d'` is sampled from the phase function about `d`: light arriving along
/// `−d'` and leaving along `−d` has scattering cosine `(−d') · (−d) = d' · d`. The path weight
/// stays 1 (albedo 1, distances and directions sampled from their exact densities).
///
/// Order 1 (the first vertex, on the chord from `p`) is next-event estimation: `v` is fixed, so
/// only the distance is sampled. For orders ≥ 2 plain next-event estimation has a heavy tail:
/// the cloud fit's HG lobe (`g_HG ≈ 0.995`) peaks at ~2700 per steradian, so a rare direction
/// that happens to point at the sun carries a huge weight, and so does the sharp aureole of
/// once-scattered light around the sun seen by later vertices. Two remedies, both unbiased:
/// - The direction `ω` from one vertex to the next is sampled by two techniques combined with
///   the balance heuristic (Veach 1997, ch. 9): the path's continuation, with density `q(ω)`, and
///   an extra sample `ω ~ phase(l · (−ω))` (about the sun, `p_B`) with its own free flight,
///   which only gathers the sun and ends. Both share the free-flight density, so the
///   contribution of either is `W p_A p_B / (q + p_B) · exp(−τ s_sun)` at the vertex reached
///   (`W`: path weight before the step, `p_A = phase(d · ω)`), bounded by both peaks.
/// - The continuation itself is drawn from the mixture `q = (1 − ε) p_A + ε p_B`, with
///   `ε = SUN_MIXTURE · exp(−τ s_sun)` at the vertex, so paths also find the aureole of the
///   higher orders; the path weight is multiplied by `p_A / q`.
///
/// About three times the work per vertex of plain next-event estimation. The standard errors
/// come from the sample variance; with forward-peaked phase functions they are reliable from
/// about 10⁵ paths (fewer paths can miss the rare aligned ones and under-report the error).
#[must_use]
pub fn exit_radiance(tau: f64, phase: PhaseFunction, p: DVec3, v: DVec3, l: DVec3, paths: u32, seed: u64) -> Estimate {
    let (Some(p), Some(v), Some(l)) = (p.try_normalize(), v.try_normalize(), l.try_normalize()) else {
        return Estimate::default();
    };
    if !(tau > 0.0 && tau.is_finite()) || paths == 0 || p.dot(v) >= 0.0 {
        return Estimate::default();
    }
    let batches: Vec<[f64; 4]> = (0..paths.div_ceil(PATHS_PER_BATCH))
        .into_par_iter()
        .map(|batch| {
            let mut rng = Pcg32::for_batch(seed, u64::from(batch));
            let count = PATHS_PER_BATCH.min(paths - batch * PATHS_PER_BATCH);
            let mut sums = [0.0; 4];
            for _ in 0..count {
                let (single, multiple) = trace_backward(&mut rng, tau, &phase, p, v, l);
                sums[0] += single;
                sums[1] += single * single;
                sums[2] += multiple;
                sums[3] += multiple * multiple;
            }
            sums
        })
        .collect();
    // Summed in batch order, so the result does not depend on how rayon split the work.
    let sums = batches.iter().fold([0.0; 4], |acc, b| [acc[0] + b[0], acc[1] + b[1], acc[2] + b[2], acc[3] + b[3]]);
    let n = f64::from(paths);
    let (single, single_stderr) = mean_and_stderr(sums[0], sums[1], n);
    let (multiple, multiple_stderr) = mean_and_stderr(sums[2], sums[3], n);
    Estimate { single, multiple, single_stderr, multiple_stderr }
}

/// One backward path from `p` along `v`: its (single, multiple) scattering contributions.
fn trace_backward(rng: &mut Pcg32, tau: f64, phase: &PhaseFunction, p: DVec3, v: DVec3, l: DVec3) -> (f64, f64) {
    let (mut x, mut d) = (p, v);
    // Sunlight travelling along l scattered toward the camera (along −d), for the current d.
    let mut p_sun = phase.eval(l.dot(-d));
    // Path weight W, and the density q with which d was sampled (none for the fixed first d = v).
    let mut weight = 1.0;
    let mut q_of_d: Option<f64> = None;
    let (mut single, mut multiple) = (0.0, 0.0);
    for _ in 0..MAX_SCATTERING_ORDER {
        let s = free_flight(rng, tau);
        if s >= distance_to_boundary(x, d) {
            return (single, multiple);
        }
        x += s * d;
        let sun_transmittance = (-tau * distance_to_boundary(x, -l)).exp();
        match q_of_d {
            None => single += p_sun * sun_transmittance,
            // Reached by the continuation: MIS weight q/(q + p_B) on W p_B T (W includes p_A/q).
            Some(q) => multiple += weight * q * p_sun / (q + p_sun) * sun_transmittance,
        }
        let mixture = SUN_MIXTURE * sun_transmittance;
        // The extra sample about the sun for the next order (technique B).
        let omega = scatter(rng, phase, -l);
        let s = free_flight(rng, tau);
        if s < distance_to_boundary(x, omega) {
            let (p_path, p_sun) = (phase.eval(d.dot(omega)), phase.eval(l.dot(-omega)));
            let q = (1.0 - mixture) * p_path + mixture * p_sun;
            multiple += weight * p_path * p_sun / (q + p_sun) * (-tau * distance_to_boundary(x + s * omega, -l)).exp();
        }
        // Continuation: from phase(d · d') or, with probability `mixture`, about −l.
        let next = if rng.next_f64() < mixture { scatter(rng, phase, -l) } else { scatter(rng, phase, d) };
        let p_path = phase.eval(d.dot(next));
        p_sun = phase.eval(l.dot(-next));
        let q = (1.0 - mixture) * p_path + mixture * p_sun;
        weight *= p_path / q;
        q_of_d = Some(q);
        d = next;
    }
    debug_assert!(false, "backward path reached {MAX_SCATTERING_ORDER} scattering orders");
    (single, multiple)
}

/// Forward photon tracing: `photons` photons enter uniformly over the sphere's projected disk,
/// travelling along the beam, and are followed until they leave. Returns the fractions that
/// leave after scattering at least once and that leave unscattered, `(scattered_out,
/// transmitted)`. With albedo 1 they sum to 1 (every photon escapes); a photon abandoned at
/// the order cap (10⁶) would count in neither. The beam direction is `+z` (the sphere is
/// symmetric). Zero photons, or a `τ` that is not positive and finite, give `(0, 1)`: nothing
/// scatters.
#[must_use]
pub fn forward_energy(tau: f64, phase: PhaseFunction, photons: u32, seed: u64) -> (f64, f64) {
    if !(tau > 0.0 && tau.is_finite()) || photons == 0 {
        return (0.0, 1.0);
    }
    let batches: Vec<[u32; 2]> = (0..photons.div_ceil(PATHS_PER_BATCH))
        .into_par_iter()
        .map(|batch| {
            let mut rng = Pcg32::for_batch(seed, u64::from(batch));
            let count = PATHS_PER_BATCH.min(photons - batch * PATHS_PER_BATCH);
            let mut tally = [0u32; 2];
            for _ in 0..count {
                match trace_forward(&mut rng, tau, &phase) {
                    Some(0) => tally[1] += 1,
                    Some(_) => tally[0] += 1,
                    None => {}
                }
            }
            tally
        })
        .collect();
    let (scattered, transmitted) =
        batches.iter().fold((0u64, 0u64), |(s, t), b| (s + u64::from(b[0]), t + u64::from(b[1])));
    let n = f64::from(photons);
    (scattered as f64 / n, transmitted as f64 / n)
}

/// One photon entering at a uniform point of the projected disk along `+z`: the number of times
/// it scattered before leaving, or `None` if it was abandoned at the order cap.
fn trace_forward(rng: &mut Pcg32, tau: f64, phase: &PhaseFunction) -> Option<u32> {
    let (r, phi) = (rng.next_f64().sqrt(), 2.0 * PI * rng.next_f64());
    let mut x = DVec3::new(r * phi.cos(), r * phi.sin(), -(1.0 - r * r).max(0.0).sqrt());
    let mut d = DVec3::Z;
    for order in 0..MAX_SCATTERING_ORDER {
        let s = free_flight(rng, tau);
        if s >= distance_to_boundary(x, d) {
            return Some(order);
        }
        x += s * d;
        // Forward: the cosine between the photon's old and new directions of travel.
        d = scatter(rng, phase, d);
    }
    debug_assert!(false, "photon reached {MAX_SCATTERING_ORDER} scattering orders");
    None
}

/// Fraction of the flux incident on the sphere that crosses it unscattered: the mean of
/// `exp(−τ · chord)` over the projected disk. With `μ = √(1 − b²)` at impact parameter `b` the
/// chord is `2μ` and `b db = −μ dμ`, so
///
/// ```text
/// T(τ) = 2 ∫₀¹ μ e^{−2τμ} dμ = (1 − (1 + 2τ) e^{−2τ}) / (2τ²)
/// ```
///
/// evaluated by its Taylor series `2 Σ (−2τ)ⁿ / (n! (n + 2))` where the closed form cancels
/// (`2τ < 1`). `τ ≤ 0` (no medium) gives 1.
#[must_use]
pub fn transmitted_fraction(tau: f64) -> f64 {
    if tau.is_nan() {
        return f64::NAN;
    }
    if tau <= 0.0 {
        return 1.0;
    }
    let x = 2.0 * tau;
    if x >= TRANSMISSION_SERIES_BELOW {
        return (1.0 - (1.0 + x) * (-x).exp()) / (2.0 * tau * tau);
    }
    let (mut sum, mut term) = (0.0, 1.0); // term = (−x)ⁿ / n!
    for n in 0..TRANSMISSION_SERIES_TERMS {
        sum += term / f64::from(n + 2);
        term *= -x / f64::from(n + 1);
    }
    2.0 * sum
}

/// A free-flight distance in a homogeneous medium of extinction `tau`: density `τ e^{−τs}`.
fn free_flight(rng: &mut Pcg32, tau: f64) -> f64 {
    // 1 − ξ is in (0, 1]: the logarithm is finite.
    -(1.0 - rng.next_f64()).ln() / tau
}

/// A direction scattered from `d` (unit) by `phase`: polar cosine from the phase function, uniform
/// azimuth, in the orthonormal basis of Duff et al. 2017 ("Building an Orthonormal Basis,
/// Revisited", JCGT 6(1)), renormalised so rounding cannot accumulate over long paths.
fn scatter(rng: &mut Pcg32, phase: &PhaseFunction, d: DVec3) -> DVec3 {
    let cos_theta = phase.sample(rng.next_f64(), rng.next_f64());
    let sin_theta = ((1.0 - cos_theta) * (1.0 + cos_theta)).max(0.0).sqrt();
    let phi = 2.0 * PI * rng.next_f64();
    let (b1, b2) = orthonormal_basis(d);
    (sin_theta * phi.cos() * b1 + sin_theta * phi.sin() * b2 + cos_theta * d).normalize()
}

/// Two unit vectors completing unit `n` to a right-handed orthonormal basis (Duff et al. 2017,
/// listing 3).
fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0_f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), DVec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// Distance from `x` (inside the unit sphere, or on it) along unit `d` to the sphere: the positive
/// root of `|x + s d|² = 1`, `s = −b + √(b² + h)` with `b = x · d`, `h = 1 − |x|²`, in the form
/// `h / (b + √(b² + h))` when `b > 0`, which does not cancel.
fn distance_to_boundary(x: DVec3, d: DVec3) -> f64 {
    let b = x.dot(d);
    let h = (1.0 - x.length_squared()).max(0.0);
    let root = (b * b + h).sqrt();
    if b > 0.0 { h / (b + root) } else { root - b }
}

/// Mean and standard error of the mean from a sum and a sum of squares of `n` samples.
fn mean_and_stderr(sum: f64, sum_squares: f64, n: f64) -> (f64, f64) {
    let mean = sum / n;
    if n < 2.0 {
        return (mean, 0.0);
    }
    let variance = ((sum_squares - n * mean * mean) / (n - 1.0)).max(0.0);
    (mean, (variance / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scene default: the Jendersie–d'Eon fit at 20 µm.
    fn cloud_phase() -> PhaseFunction {
        PhaseFunction::hg_draine(20.0)
    }

    /// A point at angle `theta_s` from `+l` (LUT parameterisation, `l = +z`) and a view direction
    /// into the sphere at it, `theta_v` from the inward normal, rotated `phi_v` about it.
    fn configuration(theta_s: f64, theta_v: f64, phi_v: f64) -> (DVec3, DVec3, DVec3) {
        let l = DVec3::Z;
        let p = DVec3::new(theta_s.sin(), 0.0, theta_s.cos());
        let z = -p;
        let x = l.cross(z).try_normalize().unwrap_or(DVec3::Y);
        let y = z.cross(x);
        let v = theta_v.sin() * (phi_v.cos() * x + phi_v.sin() * y) + theta_v.cos() * z;
        (p, v, l)
    }

    /// First-order radiance by quadrature: `∫₀^chord τ e^{−τs} phase(l·(−v)) e^{−τ s_sun(p + s v)} ds`
    /// (composite Simpson, 20000 panels).
    fn single_scattering_quadrature(tau: f64, phase: PhaseFunction, p: DVec3, v: DVec3, l: DVec3) -> f64 {
        const PANELS: u32 = 20_000;
        let chord = distance_to_boundary(p, v);
        let f = |s: f64| tau * (-tau * (s + distance_to_boundary(p + s * v, -l))).exp();
        let h = chord / f64::from(PANELS);
        let mut sum = f(0.0) + f(chord);
        for i in 1..PANELS {
            sum += f(f64::from(i) * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        phase.eval(l.dot(-v)) * sum * h / 3.0
    }

    #[test]
    fn single_scattering_matches_quadrature() {
        for (tau, paths) in [(0.05, 400_000), (0.5, 200_000), (5.0, 100_000)] {
            for (theta_s, theta_v, phi_v) in [(2.5, 0.3, 1.0), (0.4, 1.2, -2.0), (1.6, 0.8, 3.0)] {
                let (p, v, l) = configuration(theta_s, theta_v, phi_v);
                let exact = single_scattering_quadrature(tau, cloud_phase(), p, v, l);
                let est = exit_radiance(tau, cloud_phase(), p, v, l, paths, 11);
                let z = (est.single - exact) / est.single_stderr;
                eprintln!(
                    "τ={tau} θs={theta_s}: single {:.6e} ± {:.1e}, quadrature {exact:.6e} ({z:+.2}σ)",
                    est.single, est.single_stderr
                );
                assert!(z.abs() < 3.0, "τ={tau} θs={theta_s}: {} ± {} vs {exact}", est.single, est.single_stderr);
            }
        }
    }

    /// 16× the paths give a quarter of the standard error, and both estimates agree with each
    /// other (and, for single scattering, with quadrature). Multiple scattering is checked with
    /// HG g = 0.85: with the cloud fit its per-path distribution keeps a heavy tail (rare paths
    /// aligned with the sun's 0.3° peak), so its sample error at 16k paths ranges from 2.4% to 4.5%
    /// over seeds (measured, 8 seeds), too much for a tight ratio test.
    #[test]
    fn standard_error_falls_as_inverse_sqrt_paths() {
        let (p, v, l) = configuration(2.0, 0.5, 0.7);
        for (phase, check_multiple) in [(cloud_phase(), false), (PhaseFunction::henyey_greenstein(0.85), true)] {
            let few = exit_radiance(2.0, phase, p, v, l, 16_000, 1);
            let many = exit_radiance(2.0, phase, p, v, l, 256_000, 2);
            let exact = single_scattering_quadrature(2.0, phase, p, v, l);
            let mut checks = vec![("single", few.single_stderr, many.single_stderr)];
            if check_multiple {
                checks.push(("multiple", few.multiple_stderr, many.multiple_stderr));
            }
            for (what, a, b) in checks {
                let ratio = a / b;
                eprintln!(
                    "{phase:?} {what}: stderr {a:.3e} at 16k paths, {b:.3e} at 256k: ratio {ratio:.2} (expected 4)"
                );
                assert!((3.2..5.0).contains(&ratio), "{what}: stderr ratio {ratio}");
            }
            assert!((few.single - exact).abs() < 4.0 * few.single_stderr);
            assert!((many.single - exact).abs() < 4.0 * many.single_stderr);
            assert!((few.multiple - many.multiple).abs() < 4.0 * few.multiple_stderr.hypot(many.multiple_stderr));
        }
    }

    #[test]
    fn transmitted_fraction_closed_form_and_series_agree() {
        // Both sides of the switch, and the limits T(0) = 1, T(τ) ≈ 1/(2τ²) for large τ.
        let at = |x: f64| (1.0 - (1.0 + x) * (-x).exp()) / (0.5 * x * x);
        for tau in [0.3, 0.45, 0.499_999] {
            let closed = at(2.0 * tau);
            assert!((transmitted_fraction(tau) - closed).abs() < 1e-14, "τ={tau}");
        }
        assert_eq!(transmitted_fraction(0.0), 1.0);
        assert!((transmitted_fraction(1e-9) - (1.0 - 4.0 / 3.0 * 1e-9)).abs() < 1e-16);
        assert!((transmitted_fraction(1e3) * 2e6 - 1.0).abs() < 1e-12);
        let series = transmitted_fraction(0.499_999_999);
        let closed = transmitted_fraction(0.5);
        assert!((series - closed).abs() < 1e-9, "{series} vs {closed}");
    }

    #[test]
    fn transmitted_fraction_matches_forward_tracing() {
        for tau in [0.1, 1.0, 4.0] {
            let photons = 400_000;
            let (_, transmitted) = forward_energy(tau, cloud_phase(), photons, 5);
            let exact = transmitted_fraction(tau);
            let stderr = (exact * (1.0 - exact) / f64::from(photons)).sqrt();
            eprintln!("τ={tau}: transmitted {transmitted:.5}, analytic {exact:.5} (σ {stderr:.1e})");
            assert!((transmitted - exact).abs() < 4.0 * stderr, "τ={tau}: {transmitted} vs {exact}");
        }
    }

    #[test]
    fn forward_energy_sums_to_one() {
        for tau in [0.01, 1.0, 10.0, 30.0] {
            let (scattered, transmitted) = forward_energy(tau, cloud_phase(), 20_000, 9);
            assert_eq!(scattered + transmitted, 1.0, "τ={tau}: {scattered} + {transmitted}");
        }
    }

    /// Backward and forward tracing agree on the total scattered flux. The flux leaving the
    /// sphere is `∫_sphere ∫_hemisphere L cos dω dA`; with the point uniform on the sphere
    /// (density 1/4π) and the outgoing direction cosine-distributed (density cos/π) it is
    /// `4π² E[L]`, and forward tracing gives `π · scattered_out` (incident flux π).
    #[test]
    fn backward_radiance_integrates_to_forward_flux() {
        const SAMPLES: u32 = 20_000;
        let phase = PhaseFunction::henyey_greenstein(0.7);
        let tau = 2.0;
        let mut rng = Pcg32::new(3, 0);
        let (mut sum, mut sum_squares) = (0.0, 0.0);
        for i in 0..SAMPLES {
            let n = uniform_sphere(rng.next_f64(), rng.next_f64());
            // Cosine-distributed outgoing direction about n; the camera looks opposite to it.
            let (b1, b2) = orthonormal_basis(n);
            let (r, phi) = (rng.next_f64().sqrt(), 2.0 * PI * rng.next_f64());
            let out = (r * phi.cos() * b1 + r * phi.sin() * b2 + (1.0 - r * r).max(0.0).sqrt() * n).normalize();
            let radiance = exit_radiance(tau, phase, n, -out, DVec3::Z, 4, u64::from(i)).total();
            sum += radiance;
            sum_squares += radiance * radiance;
        }
        let (mean, stderr) = mean_and_stderr(sum, sum_squares, f64::from(SAMPLES));
        let backward = 4.0 * PI * mean;
        let (scattered, _) = forward_energy(tau, phase, 200_000, 4);
        eprintln!(
            "τ={tau}: backward 4π·E[L] = {backward:.4} ± {:.4}, forward scattered {scattered:.4}",
            4.0 * PI * stderr
        );
        assert!((backward - scattered).abs() < 4.0 * 4.0 * PI * stderr, "{backward} vs {scattered}");
    }

    fn uniform_sphere(u1: f64, u2: f64) -> DVec3 {
        let z = 1.0 - 2.0 * u1;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u2;
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// Mirroring the configuration in the plane through the centre containing `p` and `l` maps
    /// the sphere, `p` and `l` to themselves and `v` to its mirror image: the radiance must not
    /// change.
    #[test]
    fn mirror_symmetry_about_the_plane_of_p_and_l() {
        let (p, v, l) = configuration(1.9, 0.9, 0.8);
        let normal = p.cross(l).normalize();
        let mirrored = v - 2.0 * v.dot(normal) * normal;
        assert!((mirrored - v).length() > 0.5, "the test needs a view out of the plane");
        let a = exit_radiance(4.0, cloud_phase(), p, v, l, 40_000, 21);
        let b = exit_radiance(4.0, cloud_phase(), p, mirrored, l, 40_000, 22);
        eprintln!("single {:.5e} / {:.5e}, multiple {:.5e} / {:.5e}", a.single, b.single, a.multiple, b.multiple);
        assert!((a.single - b.single).abs() < 4.0 * a.single_stderr.hypot(b.single_stderr));
        assert!((a.multiple - b.multiple).abs() < 4.0 * a.multiple_stderr.hypot(b.multiple_stderr));
    }

    #[test]
    fn estimates_are_reproducible_for_a_seed_whatever_the_thread_count() {
        let (p, v, l) = configuration(2.2, 0.4, 0.3);
        let parallel = exit_radiance(3.0, cloud_phase(), p, v, l, 5_000, 77);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let serial = pool.install(|| exit_radiance(3.0, cloud_phase(), p, v, l, 5_000, 77));
        assert_eq!(parallel, serial);
        assert_ne!(parallel, exit_radiance(3.0, cloud_phase(), p, v, l, 5_000, 78));
    }

    /// Radiance is finite and non-negative for grazing, head-on, sunward and shadowed views over
    /// a range of optical radii (also reports the throughput of the tracer).
    #[test]
    fn radiance_is_finite_and_non_negative() {
        for (tau, paths) in [(0.01, 20_000), (1.0, 20_000), (10.0, 4_000), (50.0, 1_000)] {
            let start = std::time::Instant::now();
            let mut total_paths = 0;
            for theta_s in [0.0, 1.0, 2.0, PI] {
                for theta_v in [0.0, 0.7, 1.5, std::f64::consts::FRAC_PI_2 - 1e-4] {
                    let (p, v, l) = configuration(theta_s, theta_v, 0.9);
                    let est = exit_radiance(tau, cloud_phase(), p, v, l, paths, 5);
                    total_paths += paths;
                    for x in [est.single, est.multiple, est.single_stderr, est.multiple_stderr] {
                        assert!(x.is_finite() && x >= 0.0, "τ={tau} θs={theta_s} θv={theta_v}: {est:?}");
                    }
                }
            }
            let rate = f64::from(total_paths) / start.elapsed().as_secs_f64();
            eprintln!("τ={tau}: {rate:.3e} paths/s ({} threads)", rayon::current_num_threads());
        }
    }

    #[test]
    fn degenerate_inputs_give_zero() {
        let (p, v, l) = configuration(1.0, 0.5, 0.5);
        let zero = Estimate::default();
        assert_eq!(exit_radiance(1.0, cloud_phase(), p, -v, l, 100, 1), zero, "view leaving the sphere");
        assert_eq!(exit_radiance(0.0, cloud_phase(), p, v, l, 100, 1), zero);
        assert_eq!(exit_radiance(f64::NAN, cloud_phase(), p, v, l, 100, 1), zero);
        assert_eq!(exit_radiance(1.0, cloud_phase(), p, v, l, 0, 1), zero);
        assert_eq!(exit_radiance(1.0, cloud_phase(), DVec3::ZERO, v, l, 100, 1), zero);
        assert_eq!(exit_radiance(1.0, cloud_phase(), p, v, DVec3::NAN, 100, 1), zero);
        assert_eq!(forward_energy(-1.0, cloud_phase(), 100, 1), (0.0, 1.0));
        assert_eq!(transmitted_fraction(-1.0), 1.0);
        // A point off the sphere is projected onto it (to within the rounding of normalisation).
        let off = exit_radiance(1.0, cloud_phase(), 3.0 * p, v, l, 100, 1).total();
        let on = exit_radiance(1.0, cloud_phase(), p, v, l, 100, 1).total();
        assert!((off - on).abs() <= 1e-9 * on, "{off} vs {on}");
    }

    #[test]
    fn distance_to_boundary_is_accurate() {
        let x = DVec3::new(0.3, -0.2, 0.5);
        for d in [DVec3::X, DVec3::NEG_Z, DVec3::new(1.0, 2.0, -0.5).normalize()] {
            let s = distance_to_boundary(x, d);
            assert!(((x + s * d).length() - 1.0).abs() < 1e-15);
        }
        // From a point on the sphere: 0 outward, the chord inward.
        let p = DVec3::new(0.6, 0.0, 0.8);
        assert_eq!(distance_to_boundary(p, p), 0.0);
        assert!((distance_to_boundary(p, -p) - 2.0).abs() < 1e-15);
    }
}

//! Phase functions of cloud droplets, in f64: the CPU twin of `cumulus/src/lut/phase.wgsl` and
//! the sampling routines of the reference path tracer.
//!
//! Every phase function here is normalised over the sphere, `∫ p(ω·ω') dω' = 1`, and is written
//! in terms of the cosine `c` of the scattering angle (the angle between the propagation
//! directions of the light before and after the scattering event).
//!
//! Two models, both held in one parameter block with the layout of the WGSL `PhaseParams`
//! (`g_hg`, `g_d`, `alpha`, `w_d`):
//!
//! - Henyey–Greenstein (1941), `HG(c; g) = (1 − g²) / (4π (1 + g² − 2gc)^{3/2})`, stored with
//!   `w_d = 0`.
//! - The fit of Jendersie and d'Eon, "An Approximate Mie Scattering Function for Fog and Cloud
//!   Rendering" (SIGGRAPH 2023 Talks, article 47), to the Lorenz–Mie phase function of water
//!   droplets with a distribution of diameters around `d`:
//!   `p(c) = (1 − w_D) HG(c; g_HG) + w_D Draine(c; g_D, α)`, where Draine's function (Draine 2003,
//!   "Scattering by Interstellar Dust Grains. I.", ApJ 598, eq. 4) is
//!   `Draine(c; g, α) = HG(c; g) (1 + α c²) / (1 + α (1 + 2g²) / 3)`.
//!
//! # Fitted parameters
//!
//! The fit of the talk for `5 µm ≤ d ≤ 50 µm` ([`HG_DRAINE_FIT_DIAMETER_UM`]) is
//!
//! ```text
//! g_HG = exp(−0.0990567 / (d − 1.67154))
//! g_D  = exp(−2.20679 / (d + 3.91029) − 0.428934)
//! α    = exp(3.62489 − 8.29288 / (d + 5.52825))
//! w_D  = exp(−0.599085 / (d − 0.641583) − 0.665888)
//! ```
//!
//! The paper itself was not among the sources searchable while writing this; the constants were
//! checked against public implementations that cite it (its NVIDIA research page,
//! `research.nvidia.com/labs/rtr/approximate-mie/`): Lukas Herzberger's `webgpu-sky-atmosphere`
//! (`src/shaders/common/hg_draine_large.wgsl`, commented "5 µm ≤ d ≤ 50 µm") has the same
//! constants to every printed digit, as do several independent shader ports found by the same
//! search. (The paper's separate fits below 5 µm are not needed: the scene format limits
//! `droplet_diameter_um` to 5..=50.)
//!
//! At the scene default `d = 20 µm` the fit gives `g_HG ≈ 0.99461`, `g_D ≈ 0.59379`,
//! `α ≈ 27.11`, `w_D ≈ 0.49816` and a mean cosine of about 0.879 (Mie theory for cloud droplets
//! gives 0.85–0.88 in the visible).
//!
//! # Sampling
//!
//! [`PhaseFunction::sample`] is exact: the HG lobe by its closed-form inverse CDF, written in a
//! cancellation-free form; the Draine lobe by solving `F(c) = u` for its closed-form CDF
//! (derived at `draine_cdf`) with a safeguarded Newton iteration, converged to rounding.
//! (The talk also gives a closed-form inverse of Draine's CDF, the root of a quartic through
//! nested cube and square roots; the Newton solve was preferred because each step is easy to
//! verify against the CDF, which the tests check against quadrature.)

use std::f64::consts::PI;

use crate::scene;

/// The range of droplet diameters, µm, over which the fit of Jendersie and d'Eon 2023 is
/// defined (the scene format enforces the same range).
pub const HG_DRAINE_FIT_DIAMETER_UM: [f64; 2] = [5.0, 50.0];

/// Largest `|g|` accepted by [`PhaseFunction::henyey_greenstein`]: `g = ±1` is a Dirac delta.
/// At this bound the forward peak is `HG(1) ≈ 3e7` per steradian, still finite in f32.
pub const MAX_ABS_G: f64 = 0.9999;

/// Droplet diameter used when a non-finite diameter is given, µm: the scene default.
const DEFAULT_DIAMETER_UM: f64 = 20.0;

/// Iteration cap of the Newton solve of Draine's CDF. Each step at least halves the bracket
/// (bisection fallback), so 1100 steps would exhaust f64; in practice 4–8 steps converge.
const DRAINE_NEWTON_MAX_STEPS: u32 = 200;

/// A normalised phase function: Henyey–Greenstein, or the HG + Draine blend of Jendersie and
/// d'Eon 2023. Both are held as the WGSL `PhaseParams` block (HG has `w_d = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseFunction {
    /// Asymmetry of the HG lobe, in `(-1, 1)`.
    g_hg: f64,
    /// Asymmetry of the Draine lobe, in `(-1, 1)`.
    g_d: f64,
    /// Draine's `α`, at least 0.
    alpha: f64,
    /// Weight of the Draine lobe, in `[0, 1]`.
    w_d: f64,
}

impl PhaseFunction {
    /// Henyey–Greenstein with asymmetry `g`, clamped to `[-MAX_ABS_G, MAX_ABS_G]`; a NaN `g`
    /// gives the isotropic function (`g = 0`).
    #[must_use]
    pub fn henyey_greenstein(g: f64) -> Self {
        let g = if g.is_nan() { 0.0 } else { g.clamp(-MAX_ABS_G, MAX_ABS_G) };
        Self { g_hg: g, g_d: 0.0, alpha: 0.0, w_d: 0.0 }
    }

    /// The HG + Draine fit of Jendersie and d'Eon 2023 for droplets of diameter `diameter_um`
    /// (µm), clamped to the fit's range [`HG_DRAINE_FIT_DIAMETER_UM`]; a NaN diameter gives the
    /// scene default, 20 µm. The fitted formulas are in the module documentation.
    #[must_use]
    pub fn hg_draine(diameter_um: f64) -> Self {
        let [lo, hi] = HG_DRAINE_FIT_DIAMETER_UM;
        let d = if diameter_um.is_nan() { DEFAULT_DIAMETER_UM } else { diameter_um.clamp(lo, hi) };
        Self {
            g_hg: (-0.0990567 / (d - 1.67154)).exp(),
            g_d: (-2.20679 / (d + 3.91029) - 0.428934).exp(),
            alpha: (3.62489 - 8.29288 / (d + 5.52825)).exp(),
            w_d: (-0.599085 / (d - 0.641583) - 0.665888).exp(),
        }
    }

    /// The phase function of a cloud layer: `phase = "hg"` uses `phase_g`, `phase = "hg_draine"`
    /// uses `droplet_diameter_um` (out-of-range values are clamped as in the constructors).
    #[must_use]
    pub fn from_clouds(clouds: &scene::Clouds) -> Self {
        match clouds.phase {
            scene::PhaseModel::Hg => Self::henyey_greenstein(f64::from(clouds.phase_g)),
            scene::PhaseModel::HgDraine => Self::hg_draine(f64::from(clouds.droplet_diameter_um)),
        }
    }

    /// The function a WGSL `PhaseParams` block `(g_hg, g_d, alpha, w_d)` evaluates, so CPU code
    /// can twin a shader that reads the block. `None` unless `|g_hg| < 1`, `|g_d| < 1`,
    /// `alpha ≥ 0` (finite) and `0 ≤ w_d ≤ 1`.
    #[must_use]
    pub fn from_gpu_params(params: [f32; 4]) -> Option<Self> {
        let [g_hg, g_d, alpha, w_d] = params.map(f64::from);
        let valid =
            g_hg.abs() < 1.0 && g_d.abs() < 1.0 && (0.0..f64::INFINITY).contains(&alpha) && (0.0..=1.0).contains(&w_d);
        valid.then_some(Self { g_hg, g_d, alpha, w_d })
    }

    /// The delta-Eddington truncation of the HG lobe (Joseph, Wiscombe and Weinman 1976): the
    /// lobe HG(g) is replaced by f δ(forward) + (1 - f) HG(g / (1 + g)) with f = g², which keeps
    /// the mean cosine. Returns the remaining smooth phase function (the truncated HG lobe and the
    /// Draine lobe, renormalised) and the truncated fraction F = (1 - w_D) f of all scattering.
    /// Scattering into the forward peak is then treated as no scattering, with extinction scaled
    /// by 1 - F: the similarity principle, which lets multiple scattering be solved on an angular
    /// grid far coarser than the droplets' sub-degree forward peak.
    #[must_use]
    pub fn delta_truncated(&self) -> (PhaseFunction, f64) {
        let g = self.g_hg.max(0.0);
        self.peak_truncated(g * g)
    }

    /// The HG lobe HG(g) replaced by `f` δ(forward) + (1 - f) HG((g - f) / (1 - f)), which keeps
    /// its mean cosine, for a share `f` in `[0, g)` (clamped there; 0 for a lobe with g ≤ 0):
    /// [`PhaseFunction::delta_truncated`] is `f = g²`. A smaller `f` keeps the lobe's shape
    /// beyond a wider angle: for the droplets' HG(0.9946), `f = 0.9` leaves HG(0.946), within
    /// 10 % of the lobe beyond 7° and 100 times lower at 0°. Returns the remaining phase
    /// function (renormalised) and the truncated fraction `(1 - w_D) f` of all scattering.
    #[must_use]
    pub fn peak_truncated(&self, f: f64) -> (PhaseFunction, f64) {
        let g = self.g_hg.max(0.0);
        let f = if f.is_nan() { 0.0 } else { f.clamp(0.0, g * (1.0 - 1e-9)) };
        let fraction = (1.0 - self.w_d) * f;
        let smooth = Self {
            g_hg: if f > 0.0 { (g - f) / (1.0 - f) } else { self.g_hg },
            g_d: self.g_d,
            alpha: self.alpha,
            w_d: if fraction < 1.0 { self.w_d / (1.0 - fraction) } else { 1.0 },
        };
        (smooth, fraction)
    }

    /// The parameter block of the WGSL `PhaseParams` struct, `(g_hg, g_d, alpha, w_d)`; plain HG
    /// is `(g, 0, 0, 0)`.
    #[must_use]
    pub fn gpu_params(&self) -> [f32; 4] {
        [self.g_hg, self.g_d, self.alpha, self.w_d].map(|x| x as f32)
    }

    /// Phase function value, per steradian, at scattering-angle cosine `cos_theta` (clamped to
    /// `[-1, 1]`).
    #[must_use]
    pub fn eval(&self, cos_theta: f64) -> f64 {
        let c = cos_theta.clamp(-1.0, 1.0);
        let hg = henyey_greenstein(c, self.g_hg);
        if self.w_d == 0.0 {
            return hg;
        }
        (1.0 - self.w_d) * hg + self.w_d * draine(c, self.g_d, self.alpha)
    }

    /// A scattering-angle cosine distributed with density `eval` (per unit solid angle, the
    /// azimuth being uniform and left to the caller), from two uniform numbers in `[0, 1]`:
    /// `u1` picks the lobe (Draine when `u1 < w_D`; ignored by plain HG), `u2` inverts the
    /// chosen lobe's CDF. Inputs outside `[0, 1]` are clamped.
    #[must_use]
    pub fn sample(&self, u1: f64, u2: f64) -> f64 {
        let u = if u2.is_nan() { 0.5 } else { u2.clamp(0.0, 1.0) };
        if u1 < self.w_d { sample_draine(u, self.g_d, self.alpha) } else { sample_henyey_greenstein(u, self.g_hg) }
    }

    /// Mean cosine of the scattering angle, `∫ c p(c) dω`: `g` for HG; for Draine's function
    /// `g (1 + α (3 + 2g²)/5) / (1 + α (1 + 2g²)/3)` (Draine 2003, eq. 5, from the HG moments
    /// `⟨c⟩ = g`, `⟨c³⟩ = (3g + 2g³)/5`).
    #[must_use]
    pub fn mean_cosine(&self) -> f64 {
        let g = self.g_d;
        let draine = g * (1.0 + self.alpha * (3.0 + 2.0 * g * g) / 5.0) / draine_norm(g, self.alpha);
        (1.0 - self.w_d) * self.g_hg + self.w_d * draine
    }
}

/// `1 + g² − 2gc`, computed without cancellation: as `(1 − g)² + 2g(1 − c)` for `g ≥ 0` and
/// `(1 + g)² − 2g(1 + c)` for `g < 0`, a sum of two non-negative terms either way. (The naive form
/// loses all precision in the forward peak when `g` is near 1.)
fn hg_denominator(c: f64, g: f64) -> f64 {
    if g >= 0.0 { (1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - c) } else { (1.0 + g) * (1.0 + g) - 2.0 * g * (1.0 + c) }
}

/// Henyey–Greenstein, `(1 − g²) / (4π q^{3/2})` with `q = 1 + g² − 2gc`.
fn henyey_greenstein(c: f64, g: f64) -> f64 {
    let q = hg_denominator(c, g);
    (1.0 - g) * (1.0 + g) / (4.0 * PI * q * q.sqrt())
}

/// Normalisation of Draine's function, `1 + α (1 + 2g²) / 3` (`α ⟨c²⟩_HG + 1`).
fn draine_norm(g: f64, alpha: f64) -> f64 {
    1.0 + alpha * (1.0 + 2.0 * g * g) / 3.0
}

/// Draine 2003, eq. 4: `HG(c; g) (1 + α c²) / (1 + α (1 + 2g²) / 3)`.
fn draine(c: f64, g: f64, alpha: f64) -> f64 {
    henyey_greenstein(c, g) * (1.0 + alpha * c * c) / draine_norm(g, alpha)
}

/// Exact inverse CDF of HG: the `c` with `P(cos θ ≤ c) = u`.
///
/// Inverting `F(c) = (1 − g²)/(2g) (q^{-1/2} − 1/(1 + g))` gives the textbook
/// `c = (1 + g² − ((1 − g²)/(1 − g + 2gu))²) / (2g)`, which cancels catastrophically for small
/// `|g|` and in the forward peak. With `s = 1 − g + 2gu` the same root factors as
///
/// ```text
/// 1 − c = 2 (1 − g)² (1 − u) (1 + g u) / s²
/// 1 + c = 2 (1 + g)² u (1 − g + g u) / s²
/// ```
///
/// (every factor positive for `|g| < 1`), so `c` is formed from whichever of `1 ∓ c` is the
/// smaller: no cancellation, and `g = 0` gives `c = 2u − 1` with no special case.
fn sample_henyey_greenstein(u: f64, g: f64) -> f64 {
    let s = 1.0 - g + 2.0 * g * u;
    let one_minus_c = 2.0 * (1.0 - g) * (1.0 - g) * (1.0 - u) * (1.0 + g * u) / (s * s);
    let one_plus_c = 2.0 * (1.0 + g) * (1.0 + g) * u * (1.0 - g + g * u) / (s * s);
    let c = if one_minus_c < one_plus_c { 1.0 - one_minus_c } else { one_plus_c - 1.0 };
    c.clamp(-1.0, 1.0)
}

/// CDF of Draine's function over the scattering-angle cosine, `P(cos θ ≤ c)`, in closed form.
///
/// Integrating `(1 − g²)(1 + α c'²) / (2N q'^{3/2})` over `c' ∈ [−1, c]` (with
/// `q = t² = 1 + g² − 2gc`, `a = 1 + g`, `N` = [`draine_norm`]) and factoring out
/// `a − t = 2g(1 + c)/(a + t)`, the common factor of every difference of antiderivatives, gives
///
/// ```text
/// F(c) = (1 − g) x (12 + α Q) / (24 N t),   x = 2(1 + c)/(a + t),
/// Q = 12 − 12 a x + 4 a² x² − a g x³
/// ```
///
/// Both `x` and `Q` stay O(1) as `g → 0` (for `g = 0`, `x = 1 + c` and the cubic CDF of
/// `(1 + α c²)` results), so there is no `1/g³` cancellation; `α = 0` gives HG's CDF. Checked
/// against numerical quadrature in the tests, and `F(1) = 1` exactly in exact arithmetic.
fn draine_cdf(c: f64, g: f64, alpha: f64) -> f64 {
    let t = hg_denominator(c, g).sqrt();
    let a = 1.0 + g;
    let x = 2.0 * (1.0 + c) / (a + t);
    let q = 12.0 - 12.0 * a * x + 4.0 * a * a * x * x - a * g * x * x * x;
    (1.0 - g) * x * (12.0 + alpha * q) / (24.0 * draine_norm(g, alpha) * t)
}

/// Exact inverse CDF of Draine's function: solves [`draine_cdf`]`(c) = u` on `[−1, 1]` with
/// Newton steps (the derivative is the density `2π Draine(c)`, positive everywhere), started
/// from the HG inverse with the same `g` and safeguarded by bisection of a bracket that always
/// holds the root. Stops when the step is below an ulp of `c`.
fn sample_draine(u: f64, g: f64, alpha: f64) -> f64 {
    let (mut lo, mut hi) = (-1.0_f64, 1.0_f64);
    let mut c = sample_henyey_greenstein(u, g);
    for _ in 0..DRAINE_NEWTON_MAX_STEPS {
        let f = draine_cdf(c, g, alpha) - u;
        if f == 0.0 {
            return c;
        }
        if f < 0.0 {
            lo = c;
        } else {
            hi = c;
        }
        let newton = c - f / (2.0 * PI * draine(c, g, alpha));
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        // Converged: the step is below an ulp of c (Newton converges quadratically, so this
        // comes a step or two after the residual reaches rounding), or the bracket is empty.
        if (next - c).abs() <= f64::EPSILON * c.abs() || hi - lo <= f64::EPSILON {
            return next;
        }
        c = next;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::rng::SplitMix64;

    /// Panel edges in θ for quadrature of forward-peaked functions: 0, then geometric from
    /// `1e-7` rad to π with ratio 1.02 (every panel is 2% of its distance from the peak, so the
    /// panels resolve an HG peak of any width above 1e-7 rad).
    fn theta_edges() -> Vec<f64> {
        let mut edges = vec![0.0, 1e-7];
        while *edges.last().unwrap() < PI {
            let next = edges.last().unwrap() * 1.02;
            edges.push(next.min(PI));
        }
        edges
    }

    /// `∫ f(cos θ) dω` over `θ ∈ [θ0, θ1]` (all azimuths), 8-point Gauss–Legendre.
    fn integrate_band(f: &impl Fn(f64) -> f64, theta0: f64, theta1: f64) -> f64 {
        // Abscissae and weights of 8-point Gauss–Legendre on [-1, 1] (Abramowitz & Stegun 25.4.30).
        const X: [f64; 4] =
            [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_2];
        const W: [f64; 4] =
            [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];
        let (mid, half) = (0.5 * (theta0 + theta1), 0.5 * (theta1 - theta0));
        let mut sum = 0.0;
        for (x, w) in X.iter().zip(W) {
            for theta in [mid - half * x, mid + half * x] {
                sum += w * f(theta.cos()) * theta.sin();
            }
        }
        2.0 * PI * half * sum
    }

    /// `∫ f(cos θ) dω` over the sphere.
    fn integrate_sphere(f: impl Fn(f64) -> f64) -> f64 {
        theta_edges().windows(2).map(|w| integrate_band(&f, w[0], w[1])).sum()
    }

    /// Every function the tests exercise: HG over a range of g (backward, isotropic, forward,
    /// sharply forward), the Draine lobe alone, and the fit across its diameter range.
    fn functions() -> Vec<(String, PhaseFunction)> {
        let mut out: Vec<_> = [-0.7, 0.0, 0.3, 0.85, 0.99, 0.999]
            .into_iter()
            .map(|g| (format!("HG g={g}"), PhaseFunction::henyey_greenstein(g)))
            .collect();
        for (g, alpha) in [(0.6, 27.0), (0.0, 1.0), (-0.4, 5.0), (1e-6, 10.0)] {
            let f = PhaseFunction::from_gpu_params([0.0, g, alpha, 1.0]).unwrap();
            out.push((format!("Draine g={g} alpha={alpha}"), f));
        }
        for d in [5.0, 10.0, 20.0, 40.0, 50.0] {
            out.push((format!("HG+Draine d={d}"), PhaseFunction::hg_draine(d)));
        }
        out
    }

    #[test]
    fn phase_integrates_to_one_over_the_sphere() {
        for (name, f) in functions() {
            let integral = integrate_sphere(|c| f.eval(c));
            eprintln!("{name}: ∫p dω − 1 = {:.1e}", integral - 1.0);
            assert!((integral - 1.0).abs() < 1e-6, "{name}: ∫p dω = {integral}");
        }
    }

    #[test]
    fn phase_mean_cosine_matches_quadrature() {
        for (name, f) in functions() {
            let numeric = integrate_sphere(|c| c * f.eval(c));
            assert!((numeric - f.mean_cosine()).abs() < 1e-6, "{name}: {numeric} vs {}", f.mean_cosine());
        }
        for g in [-0.5, 0.0, 0.7, 0.99] {
            assert_eq!(PhaseFunction::henyey_greenstein(g).mean_cosine(), g);
        }
    }

    #[test]
    fn phase_draine_cdf_matches_quadrature() {
        for (g, alpha) in [(0.6, 27.0), (0.0, 1.0), (-0.4, 5.0), (1e-6, 10.0), (0.95, 0.5)] {
            assert!((draine_cdf(1.0, g, alpha) - 1.0).abs() < 1e-14, "F(1) for g={g}");
            assert_eq!(draine_cdf(-1.0, g, alpha), 0.0);
            for c in [-0.9, -0.3, 0.0, 0.5, 0.9, 0.999] {
                let theta_c = f64::acos(c);
                let tail: f64 = theta_edges()
                    .windows(2)
                    .filter(|w| w[0] < theta_c)
                    .map(|w| integrate_band(&|x| draine(x, g, alpha), w[0], w[1].min(theta_c)))
                    .sum();
                let cdf = draine_cdf(c, g, alpha);
                assert!((1.0 - tail - cdf).abs() < 1e-9, "g={g} alpha={alpha} c={c}: {cdf} vs {}", 1.0 - tail);
            }
        }
    }

    #[test]
    fn phase_samplers_invert_their_cdf() {
        for g in [-0.9, -0.2, 0.0, 1e-9, 0.5, 0.995, 0.9999] {
            for u in [0.0, 1e-9, 0.1, 0.5, 0.9, 1.0 - 1e-9, 1.0] {
                for alpha in [0.0, 27.0] {
                    let c = if alpha == 0.0 { sample_henyey_greenstein(u, g) } else { sample_draine(u, g, alpha) };
                    // What a few ulps of c move the CDF by (its slope is 2π p(c)).
                    let ulps = 4.0 * f64::EPSILON * 2.0 * PI * draine(c, g, alpha);
                    let residual = (draine_cdf(c, g, alpha) - u).abs();
                    assert!(residual < 1e-13 + ulps, "g={g} alpha={alpha} u={u}: c={c}, F(c) - u = {residual:e}");
                }
            }
        }
    }

    /// Sampled cosines: their mean matches `mean_cosine` within 5 standard errors, and a
    /// histogram over θ bins (geometric toward the forward peak) passes a χ² test against the
    /// bin probabilities from quadrature of `eval`.
    #[test]
    fn phase_samples_match_eval() {
        const SAMPLES: usize = 400_000;
        // Bin edges in θ: [0, 1e-4], then geometric to π (36 bins).
        let mut edges = vec![0.0];
        edges.extend((0..=36).map(|i| 1e-4 * (PI / 1e-4).powf(f64::from(i) / 36.0)));
        let mut rng = SplitMix64(0x00C0_FFEE);
        for (name, f) in functions() {
            let mut counts = vec![0u64; edges.len() - 1];
            let (mut sum, mut sum2) = (0.0, 0.0);
            for _ in 0..SAMPLES {
                let c = f.sample(rng.next_f64(), rng.next_f64());
                assert!((-1.0..=1.0).contains(&c), "{name}: sample {c}");
                sum += c;
                sum2 += c * c;
                let theta = c.acos();
                let bin = edges.partition_point(|&e| e <= theta).clamp(1, counts.len()) - 1;
                counts[bin] += 1;
            }
            let n = SAMPLES as f64;
            let mean = sum / n;
            let stderr = ((sum2 / n - mean * mean) / (n - 1.0)).sqrt();
            assert!(
                (mean - f.mean_cosine()).abs() < 5.0 * stderr + 1e-12,
                "{name}: mean {mean} ± {stderr} vs {}",
                f.mean_cosine()
            );

            // χ² over bins with at least 20 expected samples (sparser bins are pooled).
            let (mut chi2, mut dof, mut pooled_obs, mut pooled_exp, mut max_rel) = (0.0, 0i32, 0.0, 0.0, 0.0_f64);
            for (w, &count) in edges.windows(2).zip(&counts) {
                pooled_exp += n * integrate_band(&|c| f.eval(c), w[0], w[1]);
                pooled_obs += count as f64;
                if pooled_exp >= 20.0 {
                    chi2 += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
                    if pooled_exp > 1000.0 {
                        max_rel = max_rel.max((pooled_obs / pooled_exp - 1.0).abs());
                    }
                    dof += 1;
                    (pooled_obs, pooled_exp) = (0.0, 0.0);
                }
            }
            let dof = f64::from(dof - 1);
            eprintln!(
                "{name}: mean {mean:.5} ± {stderr:.1e} (exact {:.5}), χ² {chi2:.1} / {dof} dof, max binned error {max_rel:.3}",
                f.mean_cosine()
            );
            // Mean dof, standard deviation sqrt(2 dof): allow 5 standard deviations.
            assert!(chi2 < dof + 5.0 * (2.0 * dof).sqrt(), "{name}: χ² = {chi2} for {dof} dof");
            assert!(max_rel < 0.2, "{name}: binned relative error {max_rel}");
        }
    }

    #[test]
    fn phase_fit_parameters_are_plausible() {
        let [g_hg, g_d, alpha, w_d] = PhaseFunction::hg_draine(20.0).gpu_params().map(f64::from);
        assert!((g_hg - 0.994_61).abs() < 1e-4, "g_HG {g_hg}");
        assert!((g_d - 0.593_79).abs() < 1e-4, "g_D {g_d}");
        assert!((alpha - 27.11).abs() < 0.01, "alpha {alpha}");
        assert!((w_d - 0.498_16).abs() < 1e-4, "w_D {w_d}");
        // Mie theory for cloud droplets gives mean cosines of about 0.85-0.88 in the visible.
        let g = PhaseFunction::hg_draine(20.0).mean_cosine();
        assert!((0.85..0.9).contains(&g), "mean cosine {g}");
        // Larger droplets are more forward-scattering.
        let means: Vec<f64> = (5..=50).map(|d| PhaseFunction::hg_draine(f64::from(d)).mean_cosine()).collect();
        assert!(means.windows(2).all(|w| w[1] > w[0]), "mean cosine not increasing: {means:?}");
    }

    #[test]
    fn phase_blend_is_positive_and_forward_peaked() {
        for d in [5.0, 7.5, 10.0, 20.0, 30.0, 40.0, 50.0] {
            let f = PhaseFunction::hg_draine(d);
            let peak = f.eval(1.0);
            for i in 0..=2000 {
                let c = -1.0 + f64::from(i) / 1000.0;
                let p = f.eval(c);
                assert!(p.is_finite() && p > 0.0, "d={d}: p({c}) = {p}");
                if c < 1.0 {
                    assert!(p < peak, "d={d}: p({c}) = {p} ≥ p(1) = {peak}");
                }
            }
            assert!(peak > 1000.0 * f.eval(-1.0), "d={d}: forward {peak}, backward {}", f.eval(-1.0));
            // Strictly decreasing over the forward hemisphere.
            let forward: Vec<f64> = (0..=1000).map(|i| f.eval(f64::from(i) / 1000.0)).collect();
            assert!(forward.windows(2).all(|w| w[1] > w[0]), "d={d}: not monotone on [0, 1]");
        }
    }

    #[test]
    fn phase_constructors_clamp_and_validate() {
        assert_eq!(PhaseFunction::hg_draine(1.0), PhaseFunction::hg_draine(5.0));
        assert_eq!(PhaseFunction::hg_draine(f64::NAN), PhaseFunction::hg_draine(20.0));
        assert_eq!(PhaseFunction::henyey_greenstein(1.0).gpu_params()[0], MAX_ABS_G as f32);
        assert_eq!(PhaseFunction::henyey_greenstein(f64::NAN).eval(0.3), 1.0 / (4.0 * PI));
        assert_eq!(PhaseFunction::henyey_greenstein(0.8).gpu_params(), [0.8, 0.0, 0.0, 0.0]);
        assert!(PhaseFunction::from_gpu_params([1.0, 0.5, 1.0, 0.5]).is_none());
        assert!(PhaseFunction::from_gpu_params([0.5, 0.5, -1.0, 0.5]).is_none());
        assert!(PhaseFunction::from_gpu_params([0.5, 0.5, 1.0, 1.5]).is_none());
        assert!(PhaseFunction::from_gpu_params([0.5, f32::NAN, 1.0, 0.5]).is_none());
        let f = PhaseFunction::hg_draine(20.0);
        let twin = PhaseFunction::from_gpu_params(f.gpu_params()).unwrap();
        assert!((twin.eval(0.9) / f.eval(0.9) - 1.0).abs() < 1e-5);

        let clouds = scene::Clouds { phase: scene::PhaseModel::Hg, phase_g: 0.6, ..Default::default() };
        assert_eq!(PhaseFunction::from_clouds(&clouds), PhaseFunction::henyey_greenstein(f64::from(0.6_f32)));
        let clouds = scene::Clouds { droplet_diameter_um: 12.0, ..Default::default() };
        assert_eq!(PhaseFunction::from_clouds(&clouds), PhaseFunction::hg_draine(12.0));
    }

    /// The truncated functions keep the mean cosine of all scattering (the peak's share counted
    /// as forward, cosine 1), stay normalised, match the lobe beyond 7° for `f = 0.9` within
    /// 10 %, and `f = g²` is the delta-Eddington truncation.
    #[test]
    fn a_truncated_peak_keeps_the_mean_cosine_and_the_lobe_beyond_it() {
        let f = PhaseFunction::hg_draine(20.0);
        let g = f.g_hg;
        assert_eq!(f.peak_truncated(g * g), f.delta_truncated());
        for share in [0.0, 0.5, 0.9, g * g] {
            let (smooth, fraction) = f.peak_truncated(share);
            let kept = fraction + (1.0 - fraction) * smooth.mean_cosine();
            assert!((kept - f.mean_cosine()).abs() < 1e-9, "f = {share}: mean cosine {kept} vs {}", f.mean_cosine());
            assert!((integrate_sphere(|c| smooth.eval(c)) - 1.0).abs() < 1e-6, "f = {share}");
        }
        let (smooth, fraction) = f.peak_truncated(0.9);
        assert!(smooth.eval(1.0) < 0.01 * f.eval(1.0), "peak {} of {}", smooth.eval(1.0), f.eval(1.0));
        for degrees in [7.0f64, 10.0, 20.0, 45.0, 90.0, 150.0] {
            let c = degrees.to_radians().cos();
            let ratio = (1.0 - fraction) * smooth.eval(c) / f.eval(c);
            assert!((ratio - 1.0).abs() < 0.1, "{degrees}°: truncated / exact {ratio}");
        }
        // Out-of-range shares are clamped below the lobe's g.
        assert!(f.peak_truncated(2.0).0.g_hg >= 0.0);
        assert_eq!(f.peak_truncated(f64::NAN), f.peak_truncated(0.0));
    }
}

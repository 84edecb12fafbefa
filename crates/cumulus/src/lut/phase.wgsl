// Phase functions of cloud droplets (module `phase`): Henyey-Greenstein and the HG + Draine blend
// of Jendersie and d'Eon, "An Approximate Mie Scattering Function for Fog and Cloud Rendering"
// (SIGGRAPH 2023 Talks). CPU twin: `PhaseFunction::eval` in cumulus-core/src/phase.rs, which
// documents the fit and builds the parameter block (`PhaseFunction::gpu_params`).
//
// Precision in f32. For g near 1 (the fit's g_hg is 0.986-0.998 over 5-50 um) the textbook
// denominator 1 + g^2 - 2gc cancels in the forward peak, where it is (1 - g)^2 ~ 4e-6 computed as a
// difference of numbers near 2: in f32 the naive form is off by 0.4% at g = 0.9946 (20 um) and 1.1%
// at g = 0.998 (50 um) for c = 1, and at g = 0.9999 it rounds to 0 (an infinite phase). Here it is
// (1 - g)^2 + 2g(1 - c), a sum of two non-negative terms in which 1 - g and 1 - c are exact
// (Sterbenz) for g, c >= 0.5, so a few ulps of relative error remain everywhere; likewise
// 1 - g^2 = (1 - g)(1 + g). q^(3/2) is q * sqrt(q) rather than pow (exp2(1.5 * log2 q), whose
// error grows with |log2 q|). Measured against the f64 twin on the same f32 inputs: at most 4e-7
// relative (crates/cumulus/tests/phase_wgsl.rs). What f32 cannot fix is the input: near c = 1 a
// cosine is quantised to 6e-8, and at g = 0.998 one such step changes HG by about 4%, so the peak
// is only as sharp as the cosine passed in.

const PHASE_INV_4PI: f32 = 0.07957747154594767;

// Parameters of `phase`, the layout of `PhaseFunction::gpu_params`: the HG lobe's asymmetry, the
// Draine lobe's asymmetry and alpha, and the Draine lobe's weight (0 for plain HG).
struct PhaseParams {
    g_hg: f32,
    g_d: f32,
    alpha: f32,
    w_d: f32,
}

// 1 + g^2 - 2gc without cancellation: (1 - g)^2 + 2g(1 - c) for g >= 0, (1 + g)^2 - 2g(1 + c) for
// g < 0; both terms are non-negative.
fn phase_hg_denominator(cos_theta: f32, g: f32) -> f32 {
    if g >= 0.0 {
        return (1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - cos_theta);
    }
    return (1.0 + g) * (1.0 + g) - 2.0 * g * (1.0 + cos_theta);
}

// Henyey-Greenstein, (1 - g^2) / (4 pi (1 + g^2 - 2gc)^(3/2)), per steradian.
fn phase_henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let q = phase_hg_denominator(cos_theta, g);
    return PHASE_INV_4PI * (1.0 - g) * (1.0 + g) / (q * sqrt(q));
}

// Draine 2003, eq. 4: HG(c; g) (1 + alpha c^2) / (1 + alpha (1 + 2 g^2) / 3).
fn phase_draine(cos_theta: f32, g: f32, alpha: f32) -> f32 {
    let norm = 1.0 + alpha * (1.0 + 2.0 * g * g) / 3.0;
    return phase_henyey_greenstein(cos_theta, g) * (1.0 + alpha * cos_theta * cos_theta) / norm;
}

// The phase function at scattering-angle cosine `cos_theta` (clamped to [-1, 1]), per steradian,
// normalised to 1 over the sphere: (1 - w_d) HG(g_hg) + w_d Draine(g_d, alpha).
fn phase(cos_theta: f32, params: PhaseParams) -> f32 {
    let c = clamp(cos_theta, -1.0, 1.0);
    let hg = phase_henyey_greenstein(c, params.g_hg);
    if params.w_d == 0.0 {
        return hg;
    }
    return (1.0 - params.w_d) * hg + params.w_d * phase_draine(c, params.g_d, params.alpha);
}

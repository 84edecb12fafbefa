//! Image error metrics between a test image and a reference, over linear HDR radiance:
//! relMSE, MAPE, RMSE and mean HDR-FLIP (Andersson et al. 2021, "Visualizing Errors in Rendered
//! High Dynamic Range Images"), the last built on the LDR-FLIP of the `nv-flip` crate: the
//! images are exposed over the reference's range, tone mapped (FLIP's ACES fit), and the
//! per-pixel error is the largest LDR-FLIP over the exposures.

use serde::Serialize;

/// Keeps relative errors finite where the reference is black (cd/m², far below any lit pixel).
const RELATIVE_EPSILON: f64 = 1e-2;
/// FLIP's default observer: a 0.7 m wide 4K monitor seen from 0.7 m, pixels per degree.
const PIXELS_PER_DEGREE: f32 = 67.0206;
/// ACES fit of FLIP's HDR mode with its 0.6 pre-exposure cancelled: (k0 x² + k1 x) / (k3 x² + k4 x + k5).
const ACES: [f64; 5] = [0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14];
/// Tone-mapped value that sets HDR-FLIP's exposure range (its `t_max = t_min`).
const EXPOSURE_TARGET: f64 = 0.85;

/// The metrics of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Mean over pixels and channels of (t − r)² / (r² + ε).
    pub relmse: f64,
    /// Mean of |t − r| / (|r| + ε).
    pub mape: f64,
    /// √(mean (t − r)²), cd/m².
    pub rmse: f64,
    /// Mean HDR-FLIP over the compared pixels, in [0, 1].
    pub flip_mean: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// Compares `test` with `reference` (same size, linear RGB) over the pixels where `mask` is
/// true (all when `None`). Also returns the per-pixel HDR-FLIP map (all pixels).
#[must_use]
pub fn compare(test: &[[f32; 3]], reference: &[[f32; 3]], size: [u32; 2], mask: Option<&[bool]>) -> (Metrics, Vec<f32>) {
    let flip = hdr_flip(reference, test, size);
    let keep = |k: usize| mask.is_none_or(|m| m[k]);
    let (mut sq_rel, mut abs_rel, mut sq, mut flip_sum, mut pixels) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
    for k in (0..test.len()).filter(|&k| keep(k)) {
        for c in 0..3 {
            let (t, r) = (f64::from(test[k][c]), f64::from(reference[k][c]));
            let d = t - r;
            sq_rel += d * d / (r * r + RELATIVE_EPSILON);
            abs_rel += d.abs() / (r.abs() + RELATIVE_EPSILON);
            sq += d * d;
        }
        flip_sum += f64::from(flip[k]);
        pixels += 1;
    }
    let n = pixels.max(1) as f64;
    let metrics = Metrics { relmse: sq_rel / (3.0 * n), mape: abs_rel / (3.0 * n), rmse: (sq / (3.0 * n)).sqrt(), flip_mean: flip_sum / n, pixels };
    (metrics, flip)
}

fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
}

/// The exposure (log2 scale) range of HDR-FLIP for `reference`: from the one that maps its
/// brightest pixel to 0.85 to the one that maps its median to 0.85.
fn exposure_range(reference: &[[f32; 3]]) -> Option<(f64, f64)> {
    let [k0, k1, k3, k4, k5] = ACES;
    let t = EXPOSURE_TARGET;
    // The x with tonemap(x) = t: the positive root of (k0 − k3 t) x² + (k1 − k4 t) x − k5 t = 0.
    let c0 = (k1 - k4 * t) / (k0 - k3 * t);
    let c1 = (-k5 * t) / (k0 - k3 * t);
    let x = -0.5 * c0 + (0.25 * c0 * c0 - c1).sqrt();
    let mut y: Vec<f64> = reference.iter().map(|&p| luminance(p)).filter(|v| v.is_finite()).collect();
    if y.is_empty() {
        return None;
    }
    y.sort_by(f64::total_cmp);
    let (median, max) = (y[y.len() / 2], y[y.len() - 1]);
    if max <= 0.0 {
        return None;
    }
    let start = (x / max).log2();
    let stop = if median > 0.0 { (x / median).log2() } else { start };
    Some((start, stop.max(start)))
}

fn tone_map(p: [f32; 3], exposure: f64) -> [u8; 3] {
    let [k0, k1, k3, k4, k5] = ACES;
    p.map(|v| {
        let x = f64::from(v.max(0.0)) * exposure.exp2();
        let y = if x.is_finite() { ((k0 * x * x + k1 * x) / (k3 * x * x + k4 * x + k5)).clamp(0.0, 1.0) } else { 1.0 };
        let srgb = if y <= 0.003_130_8 { 12.92 * y } else { 1.055 * y.powf(1.0 / 2.4) - 0.055 };
        (srgb * 255.0).round() as u8
    })
}

/// Per-pixel HDR-FLIP of `test` against `reference`: the largest LDR-FLIP over
/// max(2, ⌈stop − start⌉) exposures spread over the reference's range.
#[must_use]
pub fn hdr_flip(reference: &[[f32; 3]], test: &[[f32; 3]], size: [u32; 2]) -> Vec<f32> {
    let n = reference.len();
    let Some((start, stop)) = exposure_range(reference) else {
        // A black reference: any light in the test is the whole error.
        return test.iter().map(|&p| if luminance(p) > 0.0 { 1.0 } else { 0.0 }).collect();
    };
    let exposures = ((stop - start).ceil() as usize).max(2);
    let mut worst = vec![0.0f32; n];
    for i in 0..exposures {
        let e = start + (stop - start) * i as f64 / (exposures - 1) as f64;
        let encode = |img: &[[f32; 3]]| img.iter().flat_map(|&p| tone_map(p, e)).collect::<Vec<u8>>();
        let r = nv_flip::FlipImageRgb8::with_data(size[0], size[1], &encode(reference));
        let t = nv_flip::FlipImageRgb8::with_data(size[0], size[1], &encode(test));
        let map = nv_flip::flip(r, t, PIXELS_PER_DEGREE).to_vec();
        for (w, v) in worst.iter_mut().zip(map) {
            *w = w.max(v);
        }
    }
    worst
}

/// The magma colour map of FLIP for an error map, RGBA8.
#[must_use]
pub fn heatmap(flip: &[f32], size: [u32; 2]) -> Vec<[u8; 4]> {
    let map = nv_flip::FlipImageFloat::with_data(size[0], size[1], flip);
    let rgb = map.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2], 255]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(size: [u32; 2]) -> Vec<[f32; 3]> {
        (0..size[0] * size[1]).map(|k| [k as f32 * 10.0, 5000.0, (k % 7) as f32 * 300.0]).collect()
    }

    #[test]
    fn identical_images_have_no_error() {
        let size = [24, 16];
        let a = gradient(size);
        let (m, flip) = compare(&a, &a, size, None);
        assert_eq!((m.relmse, m.mape, m.rmse, m.flip_mean), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(m.pixels, 384);
        assert!(flip.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn metrics_grow_with_the_error() {
        let size = [24, 16];
        let r = gradient(size);
        let scaled = |s: f32| r.iter().map(|p| p.map(|v| v * s)).collect::<Vec<_>>();
        let (small, _) = compare(&scaled(1.05), &r, size, None);
        let (large, _) = compare(&scaled(1.5), &r, size, None);
        assert!(small.relmse > 0.0 && large.relmse > 10.0 * small.relmse);
        assert!((small.mape - 0.05).abs() < 0.01, "{}", small.mape);
        assert!(large.flip_mean > small.flip_mean && small.flip_mean > 0.0);
        // A mask selects pixels.
        let mask: Vec<bool> = (0..r.len()).map(|k| k < 10).collect();
        assert_eq!(compare(&scaled(1.05), &r, size, Some(&mask)).0.pixels, 10);
    }
}

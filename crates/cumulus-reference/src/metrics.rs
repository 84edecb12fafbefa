//! Image error metrics between a test image and a reference, over linear HDR radiance:
//! relMSE, MAPE, RMSE and mean HDR-FLIP (Andersson et al. 2021, "Visualizing Errors in Rendered
//! High Dynamic Range Images"), the last built on the LDR-FLIP of the `nv-flip` crate: the
//! images are exposed over the reference's range, tone mapped (FLIP's ACES fit), and the
//! per-pixel error is the largest LDR-FLIP over the exposures.
//!
//! Beside the per-pixel errors: the same errors of block-averaged images ([`compare_blocks`]),
//! where a path-traced reference's Monte-Carlo noise mostly averages out and a test's bias does
//! not; and the lighting statistics of a set of pixels ([`lighting`], [`compare_lighting`]):
//! how bright and how blue the clouds or the ground are, whatever their per-pixel noise.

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
pub fn compare(
    test: &[[f32; 3]],
    reference: &[[f32; 3]],
    size: [u32; 2],
    mask: Option<&[bool]>,
) -> (Metrics, Vec<f32>) {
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
    let metrics = Metrics {
        relmse: sq_rel / (3.0 * n),
        mape: abs_rel / (3.0 * n),
        rmse: (sq / (3.0 * n)).sqrt(),
        flip_mean: flip_sum / n,
        pixels,
    };
    (metrics, flip)
}

/// The errors of `test` against `reference` averaged over blocks of `block` × `block` pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BlockMetrics {
    /// Side of a block, pixels.
    pub block: u32,
    /// relMSE of the block averages.
    pub relmse: f64,
    /// MAPE of the block averages.
    pub mape: f64,
    /// Mean HDR-FLIP of the image of block averages (one block, one pixel).
    pub flip_mean: f64,
    /// Blocks compared.
    pub blocks: usize,
}

/// The image of the means of `block` × `block` pixel blocks (those at the right and bottom edges
/// hold what remains); returns it and its size.
#[must_use]
pub fn block_average(image: &[[f32; 3]], size: [u32; 2], block: u32) -> (Vec<[f32; 3]>, [u32; 2]) {
    let block = block.max(1);
    let out = [size[0].div_ceil(block), size[1].div_ceil(block)];
    let mut sums = vec![([0.0f64; 3], 0u32); (out[0] * out[1]) as usize];
    for (k, p) in image.iter().enumerate() {
        let (x, y) = (k as u32 % size[0], k as u32 / size[0]);
        let cell = &mut sums[((y / block) * out[0] + x / block) as usize];
        for (sum, &v) in cell.0.iter_mut().zip(p) {
            *sum += f64::from(v);
        }
        cell.1 += 1;
    }
    (sums.iter().map(|(s, n)| s.map(|v| (v / f64::from((*n).max(1))) as f32)).collect(), out)
}

/// The blocks (as [`block_average`] lays them out) at least half of whose pixels `mask` keeps.
#[must_use]
pub fn block_mask(mask: &[bool], size: [u32; 2], block: u32) -> Vec<bool> {
    let block = block.max(1);
    let out = [size[0].div_ceil(block), size[1].div_ceil(block)];
    let mut counts = vec![(0u32, 0u32); (out[0] * out[1]) as usize];
    for (k, &m) in mask.iter().enumerate() {
        let (x, y) = (k as u32 % size[0], k as u32 / size[0]);
        let cell = &mut counts[((y / block) * out[0] + x / block) as usize];
        cell.0 += u32::from(m);
        cell.1 += 1;
    }
    counts.iter().map(|&(kept, all)| 2 * kept >= all && kept > 0).collect()
}

/// Compares the block averages of `test` and `reference` over the blocks most of whose pixels
/// `mask` keeps (all when `None`).
#[must_use]
pub fn compare_blocks(
    test: &[[f32; 3]],
    reference: &[[f32; 3]],
    size: [u32; 2],
    mask: Option<&[bool]>,
    block: u32,
) -> BlockMetrics {
    let (t, blocks) = block_average(test, size, block);
    let (r, _) = block_average(reference, size, block);
    let kept = mask.map(|m| block_mask(m, size, block));
    let (m, _) = compare(&t, &r, blocks, kept.as_deref());
    BlockMetrics { block: block.max(1), relmse: m.relmse, mape: m.mape, flip_mean: m.flip_mean, blocks: m.pixels }
}

/// The noise of `whole`, a reference made of two independent halves of its samples, `first` and
/// `second` (each the mean of its own n1 and n2 samples), in the relMSE of `block` x `block`
/// block averages of a test against it: the part of the test's expected block relMSE that is
/// not its bias. The halves' difference holds the variance of both; the whole holds n1 n2 /
/// (n1 + n2)² of it (a quarter for equal halves); so the noise is the mean of that share of
/// (first − second)² over `whole`² + ε, as [`compare`] normalises a test's error. Over the blocks
/// most of whose pixels `mask` keeps. (Per pixel no such split holds: there the reference's
/// noise in the denominator makes the relMSE of a test against it grow more than this.)
#[must_use]
pub fn reference_block_noise(
    first: &[[f32; 3]],
    second: &[[f32; 3]],
    whole: &[[f32; 3]],
    size: [u32; 2],
    mask: Option<&[bool]>,
    block: u32,
    samples: [u32; 2],
) -> f64 {
    let [n1, n2] = samples.map(f64::from);
    let share = n1 * n2 / ((n1 + n2) * (n1 + n2)).max(1.0);
    let (a, _) = block_average(first, size, block);
    let (b, _) = block_average(second, size, block);
    let (w, _) = block_average(whole, size, block);
    let kept = mask.map(|m| block_mask(m, size, block));
    let (mut sum, mut n) = (0.0f64, 0usize);
    for k in (0..w.len()).filter(|&k| kept.as_ref().is_none_or(|m| m[k])) {
        for c in 0..3 {
            let (d, r) = (f64::from(a[k][c]) - f64::from(b[k][c]), f64::from(w[k][c]));
            sum += share * d * d / (r * r + RELATIVE_EPSILON);
        }
        n += 1;
    }
    sum / (3.0 * n.max(1) as f64)
}

/// How bright and how blue a set of pixels is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Lighting {
    /// Pixels counted (those of the mask with finite radiance).
    pub pixels: usize,
    /// Mean Rec. 709 luminance, cd/m².
    pub mean_luminance: f64,
    /// Median Rec. 709 luminance, cd/m².
    pub median_luminance: f64,
    /// Mean blue over mean red.
    pub blue_red: f64,
}

/// The lighting of the pixels of `image` that `mask` keeps and whose radiance is finite; `None`
/// if there are none.
#[must_use]
pub fn lighting(image: &[[f32; 3]], mask: &[bool]) -> Option<Lighting> {
    let kept: Vec<[f32; 3]> =
        image.iter().zip(mask).filter(|&(p, &m)| m && p.iter().all(|v| v.is_finite())).map(|(p, _)| *p).collect();
    if kept.is_empty() {
        return None;
    }
    let mut y: Vec<f64> = kept.iter().map(|&p| luminance(p)).collect();
    y.sort_by(f64::total_cmp);
    let n = y.len();
    let median = if n % 2 == 1 { y[n / 2] } else { 0.5 * (y[n / 2 - 1] + y[n / 2]) };
    let channel_sum = |c: usize| kept.iter().map(|p| f64::from(p[c])).sum::<f64>();
    Some(Lighting {
        pixels: n,
        mean_luminance: y.iter().sum::<f64>() / n as f64,
        median_luminance: median,
        blue_red: channel_sum(2) / channel_sum(0),
    })
}

/// The lighting of the same pixels in a test image and its reference, and their ratios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LightingComparison {
    pub test: Lighting,
    pub reference: Lighting,
    /// Test mean luminance over the reference's.
    pub mean_luminance_ratio: f64,
    /// Test median luminance over the reference's.
    pub median_luminance_ratio: f64,
    /// Test blue/red over the reference's.
    pub blue_red_ratio: f64,
}

/// [`lighting`] of `test` and `reference` over `mask`, and their ratios; `None` if the mask keeps
/// no finite pixel of either.
#[must_use]
pub fn compare_lighting(test: &[[f32; 3]], reference: &[[f32; 3]], mask: &[bool]) -> Option<LightingComparison> {
    let (t, r) = (lighting(test, mask)?, lighting(reference, mask)?);
    Some(LightingComparison {
        test: t,
        reference: r,
        mean_luminance_ratio: t.mean_luminance / r.mean_luminance,
        median_luminance_ratio: t.median_luminance / r.median_luminance,
        blue_red_ratio: t.blue_red / r.blue_red,
    })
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

    #[test]
    fn block_averages_hold_the_means_of_their_pixels() {
        // 5x3 in blocks of 2: 3x2 blocks, the last column and row partial.
        let size = [5, 3];
        let image: Vec<[f32; 3]> = (0..15).map(|k| [k as f32, 1.0, 2.0]).collect();
        let (blocks, out) = block_average(&image, size, 2);
        assert_eq!(out, [3, 2]);
        assert_eq!(blocks[0], [(0.0 + 1.0 + 5.0 + 6.0) / 4.0, 1.0, 2.0]);
        assert_eq!(blocks[2], [(4.0 + 9.0) / 2.0, 1.0, 2.0]);
        assert_eq!(blocks[5], [14.0, 1.0, 2.0]);
        let mask: Vec<bool> = (0..15).map(|k| k % 5 == 0).collect();
        // Column 0 is half of the first blocks of each row; none of the others.
        assert_eq!(block_mask(&mask, size, 2), vec![true, false, false, true, false, false]);
    }

    #[test]
    fn block_errors_see_through_zero_mean_noise_but_not_a_bias() {
        let size = [32, 32];
        let r: Vec<[f32; 3]> = vec![[100.0; 3]; 1024];
        // ±20 % in a checkerboard: large per-pixel errors, none in 2x2 block averages.
        let noisy: Vec<[f32; 3]> =
            (0..1024u32).map(|k| [if (k % 32 + k / 32) % 2 == 0 { 120.0 } else { 80.0 }; 3]).collect();
        let biased: Vec<[f32; 3]> = vec![[80.0; 3]; 1024];
        let (pixel, _) = compare(&noisy, &r, size, None);
        let block = compare_blocks(&noisy, &r, size, None, 2);
        assert!(pixel.relmse > 0.03 && block.relmse < 1e-12, "{pixel:?} {block:?}");
        assert_eq!((block.block, block.blocks), (2, 256));
        let block = compare_blocks(&biased, &r, size, None, 2);
        assert!((block.mape - 0.2).abs() < 1e-3, "{block:?}");
    }

    #[test]
    fn reference_noise_is_what_the_noise_adds_to_a_tests_error() {
        // A flat truth of 100 and two halves with independent noise of ±10 per pixel: a test
        // equal to the truth has no bias, and its block error against their whole is the
        // whole's noise alone.
        let size = [64, 64];
        let n = 4096;
        let mut rng = crate::rng::Pcg32::for_batch(3, 0);
        let mut half =
            || (0..n).map(|_| [if rng.next_f64() < 0.5 { 90.0 } else { 110.0 }; 3]).collect::<Vec<[f32; 3]>>();
        let (first, second) = (half(), half());
        let whole: Vec<[f32; 3]> =
            first.iter().zip(&second).map(|(a, b)| std::array::from_fn(|c| 0.5 * (a[c] + b[c]))).collect();
        let truth = vec![[100.0f32; 3]; n];
        let noise = reference_block_noise(&first, &second, &whole, size, None, 2, [8, 8]);
        let actual = compare_blocks(&truth, &whole, size, None, 2).relmse;
        // 1/2 of a half's 1 % in the whole, 1/4 of that in 2x2 blocks.
        assert!((actual - 0.00125).abs() < 0.0002, "{actual}");
        assert!((noise / actual - 1.0).abs() < 0.15, "{noise} {actual}");
        // No noise where the halves agree.
        assert_eq!(reference_block_noise(&truth, &truth, &truth, size, None, 2, [8, 8]), 0.0);
    }

    #[test]
    fn lighting_measures_brightness_and_colour() {
        let image = [[1.0, 1.0, 1.0], [2.0, 2.0, 4.0], [10.0, 10.0, 10.0], [f32::NAN, 0.0, 0.0], [7.0, 7.0, 7.0]];
        let mask = [true, true, true, true, false];
        let l = lighting(&image, &mask).unwrap();
        assert_eq!(l.pixels, 3);
        let y1 = luminance([2.0, 2.0, 4.0]);
        assert!((l.median_luminance - y1).abs() < 1e-12);
        assert!((l.mean_luminance - (1.0 + y1 + 10.0) / 3.0).abs() < 1e-9);
        assert!((l.blue_red - 15.0 / 13.0).abs() < 1e-12);
        assert!(lighting(&image, &[false; 5]).is_none());
        let half: Vec<[f32; 3]> = image.iter().map(|p| p.map(|v| v * 0.5)).collect();
        let c = compare_lighting(&half, &image, &mask).unwrap();
        assert!((c.mean_luminance_ratio - 0.5).abs() < 1e-9 && (c.median_luminance_ratio - 0.5).abs() < 1e-9);
        assert!((c.blue_red_ratio - 1.0).abs() < 1e-9);
    }
}

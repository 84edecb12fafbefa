//! CPU twin of the compose pass's display transform (`cumulus/src/compose/tonemap.wgsl`): the
//! scene's exposure, its tone curve and the 8-bit dither, so an image made on the CPU (a path
//! traced reference, a contact sheet) is shown exactly as the renderer shows its own frames.

use crate::scene::{Render, Tonemapper};

/// sRGB opto-electronic transfer function (IEC 61966-2-1), clamped to [0, 1].
#[must_use]
pub fn srgb_encode(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// `AgX` (Troy Sobotka) in the minimal form of B. Wrensch's fit: inset into the `AgX` working
/// space, log2 encoding over [−12.47, 4.03] EV, a polynomial sigmoid, outset. Display-encoded.
#[must_use]
pub fn agx(color: [f32; 3]) -> [f32; 3] {
    // Column-major, as the WGSL mat3x3 constructors of tonemap.wgsl list them.
    const INSET: [[f32; 3]; 3] = [
        [0.842_479_06, 0.042_328_242, 0.042_375_655],
        [0.078_433_6, 0.878_468_6, 0.078_433_6],
        [0.079_223_745, 0.079_166_13, 0.879_143],
    ];
    const OUTSET: [[f32; 3]; 3] = [
        [1.196_879, -0.052_896_852, -0.052_971_635],
        [-0.098_020_88, 1.151_903_1, -0.098_043_45],
        [-0.099_029_74, -0.098_961_18, 1.151_073_7],
    ];
    const MIN_EV: f32 = -12.473_93;
    const MAX_EV: f32 = 4.026_069;
    let mul = |m: &[[f32; 3]; 3], v: [f32; 3]| -> [f32; 3] {
        std::array::from_fn(|row| m[0][row] * v[0] + m[1][row] * v[1] + m[2][row] * v[2])
    };
    let v = mul(&INSET, color.map(|c| c.max(1e-10)));
    let v = v.map(|c| {
        let x = (c.log2().clamp(MIN_EV, MAX_EV) - MIN_EV) / (MAX_EV - MIN_EV);
        let (x2, x4) = (x * x, x * x * x * x);
        15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232
    });
    mul(&OUTSET, v).map(|c| c.clamp(0.0, 1.0))
}

/// Fitted ACES filmic curve (K. Narkowicz 2015), per channel; linear output.
#[must_use]
pub fn aces_fitted(x: f32) -> f32 {
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// Exposed linear radiance to display-encoded values in [0, 1] under `tonemapper`.
#[must_use]
pub fn tonemap(color: [f32; 3], tonemapper: Tonemapper) -> [f32; 3] {
    match tonemapper {
        Tonemapper::Agx => agx(color),
        Tonemapper::Aces => color.map(|c| srgb_encode(aces_fitted(c))),
        Tonemapper::Reinhard => color.map(|c| srgb_encode(c / (1.0 + c))),
        Tonemapper::Linear => color.map(srgb_encode),
    }
}

/// A 2D integer hash (Jarzynski and Olano 2020, "Hash Functions for GPU Rendering", pcg2d).
#[must_use]
pub fn pcg2d(seed: [u32; 2]) -> [u32; 2] {
    let mut v = seed.map(|s| s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223));
    for _ in 0..2 {
        v[0] = v[0].wrapping_add(v[1].wrapping_mul(1_664_525));
        v[1] = v[1].wrapping_add(v[0].wrapping_mul(1_664_525));
        v = v.map(|x| x ^ (x >> 16));
    }
    v
}

/// Triangular dither of ±1 code before 8-bit quantisation, from a stable hash of the pixel
/// (tonemap.wgsl's `dither_8bit`): fades within one code of black and white.
#[must_use]
pub fn dither_8bit(encoded: [f32; 3], pixel: [u32; 2]) -> [f32; 3] {
    let h = pcg2d(pixel);
    let u = h.map(|x| (x >> 8) as f32 * (1.0 / 16_777_216.0));
    encoded.map(|e| {
        let c = e.clamp(0.0, 1.0);
        let room = c.min(1.0 - c) * 255.0;
        c + (u[0] + u[1] - 1.0) * room.min(1.0) / 255.0
    })
}

/// RGBA8 display pixels of the absolute radiance `rgb` (row-major, `width` pixels a row), as the
/// compose pass writes its 8-bit image under `render`'s exposure and tonemapper; non-finite
/// values show as white.
#[must_use]
pub fn display_pixels(rgb: &[[f32; 3]], width: u32, render: &Render) -> Vec<[u8; 4]> {
    let exposure = render.exposure();
    let width = width.max(1) as usize;
    rgb.iter()
        .enumerate()
        .map(|(i, p)| {
            let exposed = p.map(|v| if v.is_finite() { (v * exposure).max(0.0) } else { f32::MAX });
            let pixel = [(i % width) as u32, (i / width) as u32];
            let [r, g, b] = dither_8bit(tonemap(exposed, render.tonemapper), pixel).map(|c| (c * 255.0).round() as u8);
            [r, g, b, 255]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_curve_is_monotone_from_black_to_white() {
        for t in Tonemapper::ALL {
            let mut last = -1.0;
            for i in 0..=400 {
                let x = 1e-4 * 1.05f32.powi(i);
                let y = tonemap([x; 3], t)[1];
                assert!(y >= last - 1e-6, "{} at {x}: {y} after {last}", t.name());
                last = y;
            }
            assert!(tonemap([0.0; 3], t)[1] < 0.02, "{} black", t.name());
            assert!(tonemap([1e4; 3], t)[1] > 0.95, "{} white", t.name());
        }
    }

    #[test]
    fn the_dither_averages_to_the_value_and_keeps_black_and_white() {
        let v = 0.4 + 0.3 / 255.0;
        let n = 256 * 256;
        let mean: f64 = (0..n)
            .map(|i| f64::from((dither_8bit([v; 3], [i % 256, i / 256])[0] * 255.0).round()) / 255.0)
            .sum::<f64>()
            / f64::from(n);
        assert!((mean - f64::from(v)).abs() < 2e-4, "mean {mean} for {v}");
        assert_eq!(dither_8bit([0.0; 3], [3, 5]), [0.0; 3]);
        assert_eq!(dither_8bit([1.0; 3], [3, 5]), [1.0; 3]);
    }
}

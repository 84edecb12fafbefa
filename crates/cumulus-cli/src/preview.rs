//! `cumulus precompute --preview DIR`: PNG slices of every LUT, named after what they show.

use anyhow::Context;
use cumulus::lut::optical_depth::OpticalDepthSettings;
use cumulus::lut::scattering::ScatteringLut;
use std::path::Path;

/// Each LUT texel becomes a block of this many pixels, so small tables are legible.
const TEXEL_PIXELS: u32 = 8;

/// Writes a grey-scale image of `values` (row-major, `w` x `h`) normalised to its maximum, with
/// an sRGB curve so dim structure stays visible.
fn write_slice(path: &Path, w: u32, h: u32, values: &[f32]) -> anyhow::Result<()> {
    let max = values.iter().copied().fold(0.0f32, f32::max).max(1e-20);
    let (pw, ph) = (w * TEXEL_PIXELS, h * TEXEL_PIXELS);
    let pixels: Vec<[u8; 4]> = (0..pw * ph)
        .map(|i| {
            let (x, y) = (i % pw / TEXEL_PIXELS, i / pw / TEXEL_PIXELS);
            let v = (values[(y * w + x) as usize] / max).clamp(0.0, 1.0).powf(1.0 / 2.2);
            let g = (v * 255.0).round() as u8;
            [g, g, g, 255]
        })
        .collect();
    crate::output::write_png(path, [pw, ph], &pixels)
}

/// Per level, two slices of the surface LUT at view azimuth 0 (toward the light's side): single
/// scattering and orders >= 2, theta_s across (0 = shadowed pole, right = lit pole), theta_v down
/// (0 = along the inward normal at the top, grazing at the bottom).
pub fn write_scattering(dir: &Path, lut: &ScatteringLut) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create preview directory {}", dir.display()))?;
    let [ns, np, nv] = lut.settings.surface;
    for level in 0..lut.settings.levels {
        let tau = lut.settings.tau(level);
        for (channel, name) in [(0, "single"), (1, "multiple")] {
            let values: Vec<f32> = (0..nv)
                .flat_map(|j| (0..ns).map(move |i| (i, j)))
                .map(|(i, j)| lut.data[(((j + nv * level) * np) * ns + i) as usize][channel])
                .collect();
            let path = dir.join(format!("scattering_{name}_tau{tau:07.3}_phi0.png"));
            write_slice(&path, ns, nv, &values)?;
        }
    }
    Ok(())
}

/// Slices of the optical-depth LUT: for a few view directions (theta_d, phi_d bins), the chord-mean
/// density over the entry point (theta_s down, phi_s across).
pub fn write_optical_depth(dir: &Path, settings: &OpticalDepthSettings, texels: &[[f32; 4]]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create preview directory {}", dir.display()))?;
    let [ns, np, nd, nq] = settings.resolution;
    for (k, l) in [(0, 0), (nd / 2, 0), (nd - 1, 0), (nd / 2, nq / 4)] {
        let values: Vec<f32> = (0..ns)
            .flat_map(|i| (0..np).map(move |j| (i, j)))
            .map(|(i, j)| texels[(((k + nd * l) * np + j) * ns + i) as usize][0])
            .collect();
        let path = dir.join(format!("optical_depth_theta_d{k:02}_phi_d{l:02}.png"));
        write_slice(&path, np, ns, &values)?;
    }
    Ok(())
}

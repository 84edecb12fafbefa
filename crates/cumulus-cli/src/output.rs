//! Image files, written atomically: to a temporary file beside the target, then renamed, so an
//! interrupted or failed write never leaves a half-written output (the viewer's writers, shared,
//! and the reference's RGBA EXR and its reader).

use anyhow::Context;
use std::path::Path;

pub use cumulus_viewer::output::{atomically, write_exr, write_png};

/// Writes `bytes` to `path`.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    atomically(path, |tmp| std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", path.display())))
}

/// Writes linear RGB radiance and a fourth channel (A) as a 32-bit float OpenEXR image.
pub fn write_exr_rgba(path: &Path, size: [u32; 2], rgb: &[[f32; 3]], alpha: &[f32]) -> anyhow::Result<()> {
    atomically(path, |tmp| {
        let width = size[0] as usize;
        exr::prelude::write_rgba_file(tmp, width, size[1] as usize, |x, y| {
            let k = y * width + x;
            (rgb[k][0], rgb[k][1], rgb[k][2], alpha[k])
        })
        .with_context(|| format!("cannot write EXR {}", path.display()))
    })
}

/// An OpenEXR image read back: RGB and, when the file has one, its A channel.
pub struct ExrImage {
    pub size: [u32; 2],
    pub rgb: Vec<[f32; 3]>,
    pub alpha: Option<Vec<f32>>,
}

/// Reads the first layer's R, G, B (required) and A (optional) channels as f32.
pub fn read_exr(path: &Path) -> anyhow::Result<ExrImage> {
    use exr::prelude::*;
    struct Pixels {
        width: usize,
        rgb: Vec<[f32; 3]>,
        alpha: Vec<f32>,
        has_alpha: bool,
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("R")
        .required("G")
        .required("B")
        .optional("A", 1.0f32)
        .collect_pixels(
            |resolution: Vec2<usize>, channels: &(ChannelDescription, ChannelDescription, ChannelDescription, Option<ChannelDescription>)| {
                let n = resolution.width() * resolution.height();
                Pixels { width: resolution.width(), rgb: vec![[0.0; 3]; n], alpha: vec![1.0; n], has_alpha: channels.3.is_some() }
            },
            |p: &mut Pixels, at: Vec2<usize>, (r, g, b, a): (f32, f32, f32, f32)| {
                let k = at.y() * p.width + at.x();
                p.rgb[k] = [r, g, b];
                p.alpha[k] = a;
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .with_context(|| format!("cannot read {} as an OpenEXR image with R, G and B channels", path.display()))?;
    let size = image.layer_data.size;
    let pixels = image.layer_data.channel_data.pixels;
    Ok(ExrImage {
        size: [size.width() as u32, size.height() as u32],
        rgb: pixels.rgb,
        alpha: pixels.has_alpha.then_some(pixels.alpha),
    })
}

//! Files the viewer writes: screenshots (PNG, EXR), scene files and recorded frames. Every file is
//! written to a temporary name beside the target and renamed, so an interrupted or failed write
//! never leaves a half-written output.

use anyhow::Context;
use std::path::{Path, PathBuf};

/// A temporary path in the same directory as `path` (so the rename stays on one file system).
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Runs `write` on a temporary path and renames the result onto `path`; removes the temporary
/// file on failure.
pub fn atomically(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    if path.file_name().is_none() {
        anyhow::bail!("{} is not a file path", path.display());
    }
    let tmp = temp_path(path);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("could not move the output into place at {}", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes text (a scene file).
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    atomically(path, |tmp| std::fs::write(tmp, text).with_context(|| format!("cannot write {}", path.display())))
}

/// Writes 8-bit sRGB RGBA pixels (row-major, top row first) as PNG.
pub fn write_png(path: &Path, size: [u32; 2], pixels: &[[u8; 4]]) -> anyhow::Result<()> {
    atomically(path, |tmp| {
        image::save_buffer_with_format(tmp, pixels.as_flattened(), size[0], size[1], image::ExtendedColorType::Rgba8, image::ImageFormat::Png)
            .with_context(|| format!("cannot write PNG {}", path.display()))
    })
}

/// Writes linear RGB radiance as a 32-bit float OpenEXR image.
pub fn write_exr(path: &Path, size: [u32; 2], pixels: &[[f32; 4]]) -> anyhow::Result<()> {
    atomically(path, |tmp| {
        let width = size[0] as usize;
        exr::prelude::write_rgb_file(tmp, width, size[1] as usize, |x, y| {
            let p = pixels[y * width + x];
            (p[0], p[1], p[2])
        })
        .with_context(|| format!("cannot write EXR {}", path.display()))
    })
}

/// A name in the current folder that does not exist yet: `prefix-NNNN.ext`, or `prefix-NNNN`
/// when `ext` is empty (a folder).
pub fn next_free(prefix: &str, ext: &str) -> PathBuf {
    let dot = if ext.is_empty() { "" } else { "." };
    (1..)
        .map(|n| PathBuf::from(format!("{prefix}-{n:04}{dot}{ext}")))
        .find(|p| !p.exists())
        .expect("some number is free")
}

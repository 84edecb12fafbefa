//! Image files, written atomically: to a temporary file beside the target, then renamed, so an
//! interrupted or failed write never leaves a half-written output.

use anyhow::Context;
use std::path::{Path, PathBuf};

/// A temporary path in the same directory as `path` (so the rename stays on one file system).
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Runs `write` on a temporary path and renames the result onto `path`; removes the temporary
/// file on failure.
fn atomically(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let tmp = temp_path(path);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("could not move the output into place at {}", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path`.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    atomically(path, |tmp| std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", path.display())))
}

/// Writes 8-bit sRGB RGBA pixels as PNG.
pub fn write_png(path: &Path, size: [u32; 2], pixels: &[[u8; 4]]) -> anyhow::Result<()> {
    atomically(path, |tmp| {
        let file = std::fs::File::create(tmp).with_context(|| format!("cannot create {}", path.display()))?;
        let mut writer = std::io::BufWriter::new(file);
        image::write_buffer_with_format(
            &mut writer,
            bytemuck_bytes(pixels),
            size[0],
            size[1],
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .with_context(|| format!("cannot write PNG {}", path.display()))?;
        use std::io::Write;
        writer.flush().with_context(|| format!("cannot write PNG {}", path.display()))
    })
}

fn bytemuck_bytes(pixels: &[[u8; 4]]) -> &[u8] {
    pixels.as_flattened()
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

//! Files the front ends write: images (PNG, EXR), scene files, recorded frames, data. Every file is
//! written to a temporary name beside the target and renamed, so an interrupted or failed write
//! never leaves a half-written output. Outputs are checked before any work that feeds them
//! ([`check_output`]): a symbolic link is written through (the file it points to is replaced,
//! the link stays), and what is not a regular file (a folder, a FIFO, a device) is refused.
//! Temporaries are removed on failure, by [`remove_temporaries`] (the CLI's interrupt handler),
//! and, when a process was killed before it could, by the next write of the same file.

use anyhow::{Context, bail};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files being written now, for [`remove_temporaries`].
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The temporary name of `path` for process `pid`, in the same directory (so the rename stays on
/// one file system).
fn temp_path_for(path: &Path, pid: u32) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{pid}.tmp"))
}

/// Where the bytes written to `path` go: `path`, or the file a symbolic link there points to.
/// Errors for what must not be replaced (a folder, a FIFO, a device node, a socket, a link to
/// nothing) and for a missing folder, each naming the path.
pub fn destination(path: &Path) -> anyhow::Result<PathBuf> {
    if path.file_name().is_none() {
        bail!("{} is not a file path", path.display());
    }
    let meta = match std::fs::symlink_metadata(path) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
            if !folder.is_dir() {
                bail!("cannot write {}: the folder {} does not exist", path.display(), folder.display());
            }
            return Ok(path.to_path_buf());
        }
        Err(e) => bail!("cannot write {}: {e}", path.display()),
    };
    if meta.file_type().is_symlink() {
        let target = std::fs::canonicalize(path).with_context(|| {
            let to = std::fs::read_link(path).map(|t| t.display().to_string()).unwrap_or_default();
            format!("cannot write {}: it is a symbolic link to {to}, which does not exist", path.display())
        })?;
        if !target.is_file() {
            bail!(
                "cannot write {}: it is a symbolic link to {}, which is not a regular file",
                path.display(),
                target.display()
            );
        }
        return Ok(target);
    }
    if meta.is_dir() {
        bail!("cannot write {}: it is a folder", path.display());
    }
    if !meta.is_file() {
        bail!(
            "cannot write {}: it is not a regular file (a FIFO, device or socket), which an output never replaces",
            path.display()
        );
    }
    Ok(path.to_path_buf())
}

/// Checks, before the work that feeds it, that `path` can be written: [`destination`], and a
/// temporary file can be created beside it (the folder is writable). Writes nothing that stays.
pub fn check_output(path: &Path) -> anyhow::Result<PathBuf> {
    let dest = destination(path)?;
    let probe = temp_path_for(&dest, std::process::id());
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .with_context(|| format!("cannot write {}: cannot create a file in its folder", path.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(dest)
}

/// The file `path` names, as an absolute path with its folder's links resolved, for telling
/// whether two outputs are the same file.
pub fn identity(path: &Path) -> PathBuf {
    let dest = destination(path).unwrap_or_else(|_| path.to_path_buf());
    let absolute = std::path::absolute(&dest).unwrap_or(dest);
    match (absolute.parent().and_then(|p| std::fs::canonicalize(p).ok()), absolute.file_name()) {
        (Some(folder), Some(name)) => folder.join(name),
        _ => absolute,
    }
}

/// Removes the temporaries of `dest` left by processes that no longer run (killed while
/// writing). Only where the process table can be asked (Linux's /proc).
fn remove_stale_temporaries(dest: &Path) {
    let proc = Path::new("/proc/self");
    let (Some(folder), Some(name)) = (dest.parent(), dest.file_name()) else { return };
    if !proc.exists() {
        return;
    }
    let folder = if folder.as_os_str().is_empty() { Path::new(".") } else { folder };
    let prefix = format!(".{}.", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(folder) else { return };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let pid = file
            .strip_prefix(&prefix)
            .and_then(|rest| rest.strip_suffix(".tmp"))
            .and_then(|pid| pid.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !Path::new(&format!("/proc/{pid}")).exists()
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Removes every temporary file this process is writing (for an interrupt handler: the outputs
/// keep their old contents or stay absent).
pub fn remove_temporaries() {
    let temporaries = TEMPORARIES.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    for tmp in temporaries.iter() {
        let _ = std::fs::remove_file(tmp);
    }
}

/// Runs `write` on a temporary path and renames the result onto `path` (onto the file it links
/// to, for a symbolic link); removes the temporary file on failure.
pub fn atomically(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let dest = destination(path)?;
    remove_stale_temporaries(&dest);
    let tmp = temp_path_for(&dest, std::process::id());
    let lock = || TEMPORARIES.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    lock().push(tmp.clone());
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, &dest)
            .with_context(|| format!("could not move the output into place at {}", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    lock().retain(|t| t != &tmp);
    result
}

/// Writes text (a scene file).
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    atomically(path, |tmp| std::fs::write(tmp, text).with_context(|| format!("cannot write {}", path.display())))
}

/// Writes 8-bit sRGB RGBA pixels (row-major, top row first) as PNG.
pub fn write_png(path: &Path, size: [u32; 2], pixels: &[[u8; 4]]) -> anyhow::Result<()> {
    atomically(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            pixels.as_flattened(),
            size[0],
            size[1],
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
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

/// An image file format, chosen by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Tonemapped 8-bit sRGB.
    Png,
    /// Linear radiance, 32-bit float OpenEXR.
    Exr,
}

impl ImageFormat {
    /// The format `path`'s extension names (`.png`, `.exr`, any case), if it is one of `allowed`;
    /// otherwise an error naming the path, its extension and the allowed ones. `option` names
    /// the command-line option in the message.
    pub fn of(path: &Path, option: &str, allowed: &[ImageFormat]) -> anyhow::Result<ImageFormat> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        let format = match ext.as_deref() {
            Some("png") => Some(ImageFormat::Png),
            Some("exr") => Some(ImageFormat::Exr),
            _ => None,
        };
        let names: Vec<&str> = allowed.iter().map(|f| f.extension()).collect();
        match format {
            Some(f) if allowed.contains(&f) => Ok(f),
            _ => {
                let given = ext.map_or_else(|| "has no extension".to_owned(), |e| format!("has the extension `.{e}`"));
                anyhow::bail!(
                    "{option} {}: {given}, and the image format comes from the extension: {}",
                    path.display(),
                    names.join(" or ")
                )
            }
        }
    }

    fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => ".png",
            ImageFormat::Exr => ".exr",
        }
    }
}

/// Checks every output path of a command before it does its work: each can be written
/// ([`check_output`]) and no two name the same file. `outputs` pairs each path with the option
/// that gave it.
pub fn check_outputs(outputs: &[(&str, &Path)]) -> anyhow::Result<()> {
    for (option, path) in outputs {
        check_output(path).with_context(|| option.to_string())?;
    }
    for (i, (a_option, a)) in outputs.iter().enumerate() {
        for (b_option, b) in &outputs[i + 1..] {
            if identity(a) == identity(b) {
                anyhow::bail!(
                    "{a_option} {} and {b_option} {} are the same file: give each output its own path",
                    a.display(),
                    b.display()
                );
            }
        }
    }
    Ok(())
}

/// Writes `bytes` to `path`.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    atomically(path, |tmp| std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", path.display())))
}

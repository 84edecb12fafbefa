//! `cumulus render`: one still to PNG (and EXR).

use crate::SceneArgs;
use anyhow::Context;
use std::path::Path;

pub fn run(args: &SceneArgs, output: &Path, exr: Option<&Path>) -> anyhow::Result<()> {
    let (scene, size) = args.load()?;
    let ctx = cumulus::gpu::GpuContext::new()?;
    let image = cumulus::render_image(&ctx, &scene, size).context("rendering failed")?;
    crate::output::write_png(output, size, &image.ldr)?;
    eprintln!("wrote {} ({}x{}, {})", output.display(), size[0], size[1], ctx.info.name);
    if let Some(exr) = exr {
        crate::output::write_exr(exr, size, &image.hdr)?;
        eprintln!("wrote {} (linear radiance)", exr.display());
    }
    Ok(())
}

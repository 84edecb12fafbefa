//! `cumulus render`: one still to PNG or EXR (by `-o`'s extension), and optionally an EXR too.

use crate::SceneArgs;
use crate::output::ImageFormat;
use anyhow::Context;
use std::path::Path;

pub fn run(args: &SceneArgs, output: &Path, exr: Option<&Path>) -> anyhow::Result<()> {
    let (scene, size) = args.load()?;
    // Every output is checked before the scene is rendered, so a bad path costs no render and
    // writes nothing.
    let format = ImageFormat::of(output, "-o", &[ImageFormat::Png, ImageFormat::Exr])?;
    if let Some(exr) = exr {
        ImageFormat::of(exr, "--exr", &[ImageFormat::Exr])?;
    }
    let mut outputs = vec![("-o", output)];
    outputs.extend(exr.map(|e| ("--exr", e)));
    crate::output::check_outputs(&outputs)?;
    let ctx = cumulus::gpu::GpuContext::new()?;
    let mut luts = lut_store();
    let image = cumulus::render_image(&ctx, &scene, size, &mut luts).context("rendering failed")?;
    match format {
        ImageFormat::Png => crate::output::write_png(output, size, &image.ldr)?,
        ImageFormat::Exr => crate::output::write_exr(output, size, &image.hdr)?,
    }
    let what = if format == ImageFormat::Png { "tonemapped" } else { "linear radiance" };
    eprintln!("wrote {} ({}x{}, {what}, {})", output.display(), size[0], size[1], ctx.info.name);
    if let Some(exr) = exr {
        crate::output::write_exr(exr, size, &image.hdr)?;
        eprintln!("wrote {} (linear radiance)", exr.display());
    }
    Ok(())
}

/// The front end's LUT store: cached where the environment says ([`cumulus_io::lut_cache`]),
/// with [`lut_progress`] on stderr.
pub fn lut_store() -> cumulus::LutStore {
    cumulus_io::lut_cache::store().with_observer(lut_progress())
}

/// A progress bar on stderr while particle LUTs are built (seconds to minutes on a software
/// GPU; hidden when they load from the cache), and one warning when they could not be cached.
pub fn lut_progress() -> impl FnMut(cumulus::LutEvent<'_>) + Send + 'static {
    let mut bar: Option<indicatif::ProgressBar> = None;
    move |event| match event {
        cumulus::LutEvent::Progress { stage, fraction } => {
            let bar = bar.get_or_insert_with(|| {
                let bar = indicatif::ProgressBar::new(1000);
                bar.set_style(
                    indicatif::ProgressStyle::with_template("particle LUTs [{bar:40}] {percent:>3}% {elapsed} {msg}")
                        .expect("valid template")
                        .progress_chars("=> "),
                );
                bar
            });
            bar.set_message(stage.to_owned());
            bar.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
        }
        cumulus::LutEvent::Ready(source) => {
            if let Some(bar) = bar.take() {
                bar.finish_and_clear();
            }
            if let cumulus::lut::LutSource::InMemory { why, .. } = source {
                eprintln!(
                    "warning: the particle LUTs were built in memory only and will be built again next time: {why}"
                );
            }
        }
    }
}

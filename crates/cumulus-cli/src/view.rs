//! `cumulus view`: the interactive viewer (the `cumulus-viewer` crate).

use crate::SceneArgs;

/// The window's size without `--size`: small enough for a software GPU to stay interactive.
const DEFAULT_WINDOW: [u32; 2] = [960, 540];

pub fn run(args: &SceneArgs, options: cumulus_viewer::Options) -> anyhow::Result<()> {
    let (scene, _) = args.load()?;
    // As for `render`: every output is checked before the window opens, so a bad path costs no
    // session and writes nothing.
    use crate::output::ImageFormat;
    if let Some(path) = &options.screenshot {
        ImageFormat::of(path, "--screenshot", &[ImageFormat::Png])?;
    }
    if let Some(path) = &options.screenshot_window {
        ImageFormat::of(path, "--screenshot-window", &[ImageFormat::Png])?;
    }
    if let Some(path) = &options.exr {
        ImageFormat::of(path, "--exr", &[ImageFormat::Exr])?;
    }
    let outputs: Vec<(&str, &std::path::Path)> = [
        ("--screenshot", &options.screenshot),
        ("--screenshot-window", &options.screenshot_window),
        ("--exr", &options.exr),
        ("--save-scene", &options.save_scene),
    ]
    .into_iter()
    .filter_map(|(option, path)| path.as_deref().map(|p| (option, p)))
    .collect();
    crate::output::check_outputs(&outputs)?;
    cumulus_viewer::run(cumulus_viewer::Options { scene, size: args.size.unwrap_or(DEFAULT_WINDOW), ..options })
}

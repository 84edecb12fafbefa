//! `cumulus view`: the interactive viewer (the `cumulus-viewer` crate).

use crate::SceneArgs;
use std::path::PathBuf;

/// The window's size without `--size`: small enough for a software GPU to stay interactive.
const DEFAULT_WINDOW: [u32; 2] = [960, 540];

pub struct Outputs {
    pub frames: Option<u32>,
    pub screenshot: Option<PathBuf>,
    pub screenshot_window: Option<PathBuf>,
    pub exr: Option<PathBuf>,
    pub save_scene: Option<PathBuf>,
    pub record: Option<PathBuf>,
    pub paused: bool,
}

pub fn run(args: &SceneArgs, out: Outputs) -> anyhow::Result<()> {
    let (scene, _) = args.load()?;
    cumulus_viewer::run(cumulus_viewer::Options {
        scene,
        size: args.size.unwrap_or(DEFAULT_WINDOW),
        frames: out.frames,
        screenshot: out.screenshot,
        screenshot_window: out.screenshot_window,
        exr: out.exr,
        save_scene: out.save_scene,
        record: out.record,
        paused: out.paused,
    })
}

//! `cumulus view`: the interactive viewer (the `cumulus-viewer` crate).

use crate::SceneArgs;
use cumulus::gpu::TimingMode;
use cumulus_viewer::debug_views::DebugView;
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
    pub timer: TimerArg,
    pub debug: DebugArg,
}

/// `--timer` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TimerArg {
    /// GPU timestamps; the wall clock per pass on software adapters.
    Auto,
    /// No per-pass timing: the plain frame time.
    Off,
    Timestamps,
    /// Each pass submitted and waited for on its own.
    Wall,
}

/// `--debug` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum DebugArg {
    None,
    LutSlices,
    ParticleBounds,
    LightMap,
    TileHeatMap,
    SegmentCount,
}

pub fn run(args: &SceneArgs, out: Outputs) -> anyhow::Result<()> {
    let (scene, _) = args.load()?;
    // As for `render`: every output is checked before the window opens, so a bad path costs no
    // session and writes nothing.
    use crate::output::ImageFormat;
    if let Some(path) = &out.screenshot {
        ImageFormat::of(path, "--screenshot", &[ImageFormat::Png])?;
    }
    if let Some(path) = &out.screenshot_window {
        ImageFormat::of(path, "--screenshot-window", &[ImageFormat::Png])?;
    }
    if let Some(path) = &out.exr {
        ImageFormat::of(path, "--exr", &[ImageFormat::Exr])?;
    }
    let outputs: Vec<(&str, &std::path::Path)> = [
        ("--screenshot", &out.screenshot),
        ("--screenshot-window", &out.screenshot_window),
        ("--exr", &out.exr),
        ("--save-scene", &out.save_scene),
    ]
    .into_iter()
    .filter_map(|(option, path)| path.as_deref().map(|p| (option, p)))
    .collect();
    crate::output::check_outputs(&outputs)?;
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
        timing: match out.timer {
            TimerArg::Auto => None,
            TimerArg::Off => Some(TimingMode::Off),
            TimerArg::Timestamps => Some(TimingMode::Timestamps),
            TimerArg::Wall => Some(TimingMode::Wall),
        },
        debug_view: match out.debug {
            DebugArg::None => DebugView::None,
            DebugArg::LutSlices => DebugView::LutSlices,
            DebugArg::ParticleBounds => DebugView::ParticleBounds,
            DebugArg::LightMap => DebugView::LightMap,
            DebugArg::TileHeatMap => DebugView::TileHeatMap,
            DebugArg::SegmentCount => DebugView::SegmentCount,
        },
    })
}

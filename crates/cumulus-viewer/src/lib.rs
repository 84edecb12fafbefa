//! `cumulus view`: the interactive viewer. A winit window shows the renderer's image with an
//! egui panel of live parameters, debug views and a timings overlay; screenshots, scene files
//! and frame sequences are written from the same code paths the panel's buttons use.
//!
//! Modules, one job each: [`gpu`] (window surface and device, their loss), [`scene_view`] (the
//! renderer and the image egui shows), [`camera`] (fly camera), [`controls`] (the panel),
//! [`lut_builds`] (particle LUTs computed off the frame loop), [`debug_views`], and `app` (the event loop tying them together).

mod app;
pub mod camera;
pub mod controls;
pub mod debug_views;
pub mod gpu;
pub mod lut_builds;
pub mod scene_view;

use cumulus_core::Scene;
use cumulus_io::files as output;
use std::path::PathBuf;

/// What `cumulus view` was asked to do.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The scene to start from (overrides applied).
    pub scene: Scene,
    /// Window inner size, pixels.
    pub size: [u32; 2],
    /// Render this many frames with the scene's clouds (after their LUTs are ready), write the
    /// requested outputs and exit. Without it the viewer runs until its window is closed.
    pub frames: Option<u32>,
    /// On exit: the scene image (no panel) as PNG, the same function as the panel's button.
    pub screenshot: Option<PathBuf>,
    /// On exit: the whole window, panel included, as PNG.
    pub screenshot_window: Option<PathBuf>,
    /// On exit: the scene's linear radiance as EXR.
    pub exr: Option<PathBuf>,
    /// On exit: the settings of the last frame as a scene file that `cumulus render` reproduces.
    pub save_scene: Option<PathBuf>,
    /// Record every rendered scene frame as PNG into this folder, from the start.
    pub record: Option<PathBuf>,
    /// Start with the clouds' time paused.
    pub paused: bool,
    /// How passes are timed; `None`: GPU timestamps, or the wall clock per pass on software
    /// adapters (whose timestamps do not bracket the work).
    pub timing: Option<cumulus::gpu::TimingMode>,
    /// The debug view shown from the start.
    pub debug_view: debug_views::DebugView,
}

/// Opens the window and runs the viewer until it is closed (or `frames` are done).
pub fn run(options: Options) -> anyhow::Result<()> {
    if options.size[0] == 0 || options.size[1] == 0 || options.size[0] > 16384 || options.size[1] > 16384 {
        anyhow::bail!("window size {}x{} is out of range: 1..=16384 pixels per side", options.size[0], options.size[1]);
    }
    app::run(options)
}

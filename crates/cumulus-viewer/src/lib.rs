//! `cumulus view`: the interactive viewer. A winit window shows the renderer's image with an
//! egui panel of live parameters, debug views and a timings overlay; screenshots, scene files
//! and frame sequences are written from the same code paths the panel's buttons use.
//!
//! Modules, one job each: [`gpu`] (window surface and device, their loss), [`scene_view`] (the
//! renderer and the image egui shows), [`camera`] (fly camera), [`controls`] (the panel),
//! [`debug_views`], and `app` (the event loop tying them together).

mod app;
pub mod camera;
pub mod controls;
pub mod debug_views;
pub mod gpu;
pub mod scene_view;

use cumulus_core::Scene;
use cumulus_io::files as output;
use std::path::PathBuf;

/// What `cumulus view` was asked to do. The command line flattens this into its `view`
/// subcommand; the scene and window size come from its scene arguments.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct Options {
    /// The scene to start from (overrides applied).
    #[arg(skip)]
    pub scene: Scene,
    /// Window inner size, pixels.
    #[arg(skip)]
    pub size: [u32; 2],
    /// Render this many frames with the scene's clouds (after their LUTs are ready), write the
    /// requested outputs and exit. Without it the viewer runs until its window is closed.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: Option<u32>,
    /// On exit: the scene image (without the panel) as PNG, the same function as the panel's
    /// button.
    #[arg(long, value_name = "FILE", requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// On exit: the whole window, panel included, as PNG.
    #[arg(long, value_name = "FILE", requires = "frames")]
    pub screenshot_window: Option<PathBuf>,
    /// On exit: the scene's linear radiance (cd/m^2) as OpenEXR.
    #[arg(long, value_name = "FILE", requires = "frames")]
    pub exr: Option<PathBuf>,
    /// On exit: the last frame's settings as a scene file that `cumulus render` reproduces.
    #[arg(long, value_name = "FILE", requires = "frames")]
    pub save_scene: Option<PathBuf>,
    /// Record every rendered scene frame as PNG into this folder, from the start.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Start with the clouds' time paused.
    #[arg(long)]
    pub paused: bool,
    /// How passes are timed for the timings overlay.
    #[arg(long = "timer", value_name = "MODE", value_enum, default_value_t = Timing::Auto)]
    pub timing: Timing,
    /// Start with this debug view.
    #[arg(long = "debug", value_name = "VIEW", value_enum, default_value_t = debug_views::DebugView::None)]
    pub debug_view: debug_views::DebugView,
}

/// How the viewer times its passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Timing {
    /// GPU timestamps; the wall clock per pass on software adapters (whose timestamps do not
    /// bracket the work).
    #[default]
    Auto,
    /// No per-pass timing: the plain frame time.
    Off,
    Timestamps,
    /// Each pass submitted and waited for on its own.
    Wall,
}

impl Timing {
    /// The renderer's timing mode, `None` for [`Timing::Auto`] (chosen from the adapter).
    pub fn mode(self) -> Option<cumulus::gpu::TimingMode> {
        use cumulus::gpu::TimingMode;
        match self {
            Timing::Auto => None,
            Timing::Off => Some(TimingMode::Off),
            Timing::Timestamps => Some(TimingMode::Timestamps),
            Timing::Wall => Some(TimingMode::Wall),
        }
    }
}

/// Opens the window and runs the viewer until it is closed (or `frames` are done).
pub fn run(options: Options) -> anyhow::Result<()> {
    if options.size[0] == 0 || options.size[1] == 0 || options.size[0] > 16384 || options.size[1] > 16384 {
        anyhow::bail!("window size {}x{} is out of range: 1..=16384 pixels per side", options.size[0], options.size[1]);
    }
    app::run(options)
}

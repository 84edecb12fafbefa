//! `cumulus`: render, benchmark and inspect Cumulus scenes from the command line.

mod bench;
mod compare;
mod export;
mod info;
mod output;
mod precompute;
mod preview;
mod reference;
mod render;
mod report;
mod verify;
mod view;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "cumulus", version, about = "Real-time physically based cumulus cloudscapes (wgpu)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options every scene-taking command shares.
#[derive(clap::Args)]
pub struct SceneArgs {
    /// Scene file (TOML, see docs/scene.md); default: scenes/default.toml.
    pub scene: Option<PathBuf>,
    /// Override a scene key, e.g. `--set sun.elevation_deg=10` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Image size, overriding camera.size.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<[u32; 2]>,
    /// Cloud rendering, overriding render.mode: `volume` (volume-aware blending), `alpha` or
    /// `raymarch` (the brute-force baseline).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
}

/// `--mode` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ModeArg {
    Volume,
    Alpha,
    Raymarch,
}

#[derive(Subcommand)]
enum Command {
    /// Render a still: tonemapped sRGB PNG, optionally linear-radiance EXR.
    Render {
        #[command(flatten)]
        scene: SceneArgs,
        /// Output PNG.
        #[arg(short, long, default_value = "out.png")]
        output: PathBuf,
        /// Also write the linear HDR radiance (cd/m^2 per channel) as OpenEXR.
        #[arg(long, value_name = "FILE")]
        exr: Option<PathBuf>,
    },
    /// Time every pass with GPU timestamp queries over N frames (after warm-up).
    Bench {
        #[command(flatten)]
        scene: SceneArgs,
        /// Frames to time.
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        frames: u32,
        /// Untimed frames first.
        #[arg(long, default_value_t = 5)]
        warmup: u32,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// How to time passes.
        #[arg(long, value_enum, default_value_t = bench::TimerChoice::Auto)]
        timer: bench::TimerChoice,
        /// Also time cloud-field generation over a sweep of lattice sizes (rings x cells).
        #[arg(long)]
        field_sweep: bool,
        /// Also time the tile rasterizer over image sizes, cover (particle count) and modes.
        #[arg(long)]
        raster_sweep: bool,
        /// Time frames of a still view (the clouds' time standing), which reuse the last frame's
        /// particles and light view; by default the clouds' time runs at 30 fps, so every pass
        /// runs every frame.
        #[arg(long)]
        still: bool,
    },
    /// Precompute the reference particle's LUTs (optical depth, single and multiple scattering).
    Precompute {
        #[command(flatten)]
        scene: SceneArgs,
        /// Resolution preset (default: the scene's clouds.lut_quality).
        #[arg(long, value_enum)]
        quality: Option<precompute::Quality>,
        /// Write the LUTs as a cache file (particle_luts.bin) into this directory.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write PNG slices of every LUT into this directory.
        #[arg(long, value_name = "DIR")]
        preview: Option<PathBuf>,
        /// Check the tables against ground truth (energy balance, Monte Carlo).
        #[arg(long)]
        verify: bool,
        /// Print one JSON object instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Export the frame's cloud particles (JSON), their density field (Mitsuba .vol) and a
    /// top-down view (PNG).
    Export {
        #[command(flatten)]
        scene: SceneArgs,
        /// Particles after culling, with scene, camera and sun, as JSON.
        #[arg(long, value_name = "FILE")]
        particles: Option<PathBuf>,
        /// The summed density field over --box, as a Mitsuba grid volume.
        #[arg(long, value_name = "FILE")]
        volume: Option<PathBuf>,
        /// Box of the volume, world metres: x0,y0,z0,x1,y1,z1.
        #[arg(long = "box", value_name = "X0,Y0,Z0,X1,Y1,Z1", value_parser = parse_box)]
        bounds: Option<[f32; 6]>,
        /// Voxels along the box's longest side (voxels are cubes).
        #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(1..=4096))]
        res: u32,
        /// A top-down view of the field's optical depth around the camera, as PNG.
        #[arg(long, value_name = "FILE")]
        top_view: Option<PathBuf>,
        /// Pixels per side of the top view.
        #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(16..=8192))]
        top_view_size: u32,
        /// Ground width of the top view, metres (default: the whole field).
        #[arg(long, value_name = "METRES", value_parser = parse_extent)]
        top_view_extent: Option<f32>,
        /// Structure statistics of the field around the camera as JSON (also printed): slopes of
        /// the optical-depth power spectrum at 50-400 m and 1.5-6 km, area-perimeter dimension.
        #[arg(long, value_name = "FILE")]
        stats: Option<PathBuf>,
        /// Columns per side of the statistics grid (over the innermost ring: 12.5 m columns for
        /// the default scene at 1024).
        #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(64..=4096))]
        stats_columns: u32,
    },
    /// Path-trace the ground truth of the same frame `render` draws (CPU, all scattering
    /// orders): OpenEXR with linear radiance and the clouds' opacity (A), plus a JSON sidecar.
    Reference {
        #[command(flatten)]
        scene: SceneArgs,
        /// Samples per pixel.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(0..=1_000_000))]
        spp: u32,
        /// Random seed (the image is deterministic for a seed).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output OpenEXR.
        #[arg(short, long, default_value = "ref.exr")]
        output: PathBuf,
        /// Also write a PNG, shown as `render` shows its frames (the scene's exposure, tonemapper
        /// and 8-bit dither).
        #[arg(long, value_name = "FILE")]
        png: Option<PathBuf>,
        /// Samples per pixel per progressive pass; the EXR is rewritten after each (default spp/8).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
        pass_spp: Option<u32>,
        /// The air along camera rays: `clear`, the clear sky's in-scatter; `shadowed`, below the
        /// clouds' top less the single scattering their shadows take out (light shafts);
        /// `clouds`, their shadows and their light traced there (about 1.5x slower, and noisier).
        #[arg(long, value_enum, default_value_t = reference::Air::Clear)]
        air: reference::Air,
        /// Light scattered into the droplets' forward peak after a path's first scattering:
        /// `truncated`, nine tenths of the peak's lobe taken as unscattered light (the same
        /// transport outside a few degrees of the sun, 45–70 times less variance per path);
        /// `exact`, the phase function as it is (many fireflies at low sample counts).
        #[arg(long, value_enum, default_value_t = reference::ForwardPeak::Truncated)]
        forward_peak: reference::ForwardPeak,
    },
    /// Compare a linear-radiance EXR with a reference EXR: relMSE, MAPE, RMSE, mean HDR-FLIP,
    /// per pixel and over block averages; the lighting (mean and median luminance, blue/red) of
    /// the clouds and the ground in both; optionally the reference's noise floor.
    Compare {
        /// The image under test.
        test: PathBuf,
        /// The reference.
        reference: PathBuf,
        /// A second reference of the same frame with another seed: the same errors of it against
        /// the reference are the reference's own noise floor.
        #[arg(long, value_name = "REF2.exr")]
        reference2: Option<PathBuf>,
        /// Pixels compared: all, the clouds or the ground (need the opacity or ground channel
        /// references have).
        #[arg(long, value_enum, default_value_t = compare::Mask::All)]
        mask: compare::Mask,
        /// Side of the blocks (pixels) of the block-averaged errors.
        #[arg(long, value_name = "N", default_value_t = compare::DEFAULT_BLOCK, value_parser = clap::value_parser!(u32).range(1..=1024))]
        block: u32,
        /// Write the FLIP error map as a PNG heat map (magma).
        #[arg(long, value_name = "FILE")]
        heatmap: Option<PathBuf>,
        /// Print the results as one JSON object: relmse, mape, rmse, flip_mean, pixels, block,
        /// noise_floor, lighting, excluded_non_finite (see the README).
        #[arg(long)]
        json: bool,
        /// Leave pixels with a NaN or infinite channel (in either image) out of the metrics and
        /// say how many, instead of refusing to compare.
        #[arg(long)]
        exclude_non_finite: bool,
    },
    /// The quality-and-speed report: every preset's reference and its volume, alpha and
    /// ray-march frames, compared and timed; writes DIR/report.md, report.json and
    /// contact_sheet.png.
    Report {
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Image size of every frame.
        #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "96x54")]
        size: [u32; 2],
        /// Samples per pixel of the references (at 64 their noise is about a fifth of the default
        /// view's block relMSE; the report gives it per preset).
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
        spp: u32,
        /// Seed of the references.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Ray-march step counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "8,32,128", value_parser = clap::value_parser!(u32).range(1..=4096))]
        steps: Vec<u32>,
        /// Presets (scenes/NAME.toml), comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = report::PRESETS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
        presets: Vec<String>,
        /// Frames timed per mode (after one untimed).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
        frames: u32,
        /// Override a scene key in every preset (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Describe the GPU adapter the renderer picks: name, backend, driver, features, limits.
    Info,
    /// Open the interactive viewer: a window showing the renderer with a panel of live
    /// parameters, debug views and timings (see docs/viewer.md). --size sets the window size
    /// (default 960x540).
    View {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        options: Box<cumulus_viewer::Options>,
    },
}

/// Parses `x0,y0,z0,x1,y1,z1` (six finite numbers).
fn parse_box(s: &str) -> Result<[f32; 6], String> {
    let bad =
        || format!("`{s}` is not a box: expected x0,y0,z0,x1,y1,z1 in metres, e.g. -2000,1000,-2000,2000,3000,2000");
    let values: Vec<f32> =
        s.split(',').map(|v| v.trim().parse::<f32>()).collect::<Result<_, _>>().map_err(|_| bad())?;
    let values: [f32; 6] = values.try_into().map_err(|_| bad())?;
    if values.iter().any(|v| !v.is_finite()) {
        return Err(bad());
    }
    Ok(values)
}

/// Parses a ground width in metres: 10 to 10,000,000.
fn parse_extent(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if (10.0..=1e7).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a width: expected metres in 10..=10000000")),
    }
}

/// Parses `WxH` (e.g. `320x180`).
fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let bad = || format!("`{s}` is not an image size: expected WxH with positive integers, e.g. 1280x720");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Ok([w, h])
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Interrupted (Ctrl-C, SIGTERM, SIGHUP) while an output is being written: its temporary file
    // goes, the output keeps its old contents (or stays absent). A kill that cannot be caught
    // leaves the temporary, which the next write of that output removes.
    let _ = ctrlc::set_handler(|| {
        output::remove_temporaries();
        eprintln!("interrupted");
        std::process::exit(130);
    });
    let result = match cli.command {
        Command::Render { scene, output, exr } => render::run(&scene, &output, exr.as_deref()),
        Command::Bench { scene, frames, warmup, json, timer, field_sweep, raster_sweep, still } => {
            bench::run(&scene, frames, warmup, json, timer, field_sweep, raster_sweep, still)
        }
        Command::Precompute { scene, quality, out, preview, verify, json } => precompute::run(
            &scene,
            &precompute::Options { quality, out: out.as_deref(), preview: preview.as_deref(), verify, json },
        ),
        Command::Export {
            scene,
            particles,
            volume,
            bounds,
            res,
            top_view,
            top_view_size,
            top_view_extent,
            stats,
            stats_columns,
        } => export::run(
            &scene,
            &export::Options {
                particles: particles.as_deref(),
                volume: volume.as_deref(),
                bounds,
                res,
                top_view: top_view.as_deref(),
                top_view_size,
                top_view_extent,
                stats: stats.as_deref(),
                stats_columns,
            },
        ),
        Command::Reference { scene, spp, seed, output, png, pass_spp, air, forward_peak } => reference::run(
            &scene,
            &reference::Options {
                sampling: reference::Sampling { spp, seed, pass_spp, quiet: false, air: air.into(), forward_peak },
                output: &output,
                png: png.as_deref(),
            },
        ),
        Command::Compare { test, reference, reference2, mask, block, heatmap, json, exclude_non_finite } => {
            compare::run(&compare::Options {
                test: &test,
                reference: &reference,
                reference2: reference2.as_deref(),
                mask,
                block,
                heatmap: heatmap.as_deref(),
                json,
                exclude_non_finite,
            })
        }
        Command::Report { out, size, spp, seed, steps, presets, frames, overrides } => report::run(&report::Options {
            out: &out,
            size,
            spp,
            seed,
            steps: &steps,
            presets: &presets,
            frames,
            overrides: &overrides,
        }),
        Command::Info => info::run(),
        Command::View { scene, options } => view::run(&scene, *options),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

impl SceneArgs {
    /// Loads the scene (or the default preset) with the overrides applied; returns it with the
    /// image size to render.
    pub fn load(&self) -> anyhow::Result<(cumulus_core::Scene, [u32; 2])> {
        let scene = match &self.scene {
            Some(path) => cumulus_core::Scene::load(path, &self.overrides)?,
            None => {
                let default = PathBuf::from("scenes/default.toml");
                if default.exists() {
                    cumulus_core::Scene::load(&default, &self.overrides)?
                } else {
                    // Run from outside the repository: the same preset, built in.
                    cumulus_core::Scene::parse(DEFAULT_SCENE, "scenes/default.toml (built in)", &self.overrides)?
                }
            }
        };
        let mut scene = scene;
        if let Some(mode) = self.mode {
            scene.render.mode = match mode {
                ModeArg::Volume => cumulus_core::scene::BlendMode::Volume,
                ModeArg::Alpha => cumulus_core::scene::BlendMode::Alpha,
                ModeArg::Raymarch => cumulus_core::scene::BlendMode::Raymarch,
            };
        }
        let size = self.size.unwrap_or(scene.camera.size);
        Ok((scene, size))
    }
}

const DEFAULT_SCENE: &str = include_str!("../../../scenes/default.toml");

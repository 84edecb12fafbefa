//! `cumulus reference`: the path-traced ground truth of a scene's frame, as OpenEXR (linear
//! radiance in R, G, B; the clouds' opacity in A; the ground's fraction in `ground`) with a JSON sidecar recording how it was made.

use crate::SceneArgs;
use anyhow::Context;
use cumulus_reference::tracer::{AirLight, FORWARD_PEAK_SHARE, Image, Render};
use std::path::Path;
use std::time::Instant;

/// How a reference is sampled.
pub struct Sampling {
    pub spp: u32,
    pub seed: u64,
    /// Samples per pixel per progressive pass (default spp/8).
    pub pass_spp: Option<u32>,
    /// No progress bar.
    pub quiet: bool,
    /// What the air along camera rays scatters toward the camera.
    pub air: AirLight,
    /// How paths scatter into the droplets' forward peak after their first scattering.
    pub forward_peak: ForwardPeak,
}

/// `--forward-peak`: the droplets' forward peak after a path's first scattering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ForwardPeak {
    /// The phase function as it is.
    Exact,
    /// `FORWARD_PEAK_SHARE` of its HG lobe taken as unscattered light
    /// (`Frame::truncate_forward_peak`).
    Truncated,
}

/// `--air`: the air along camera rays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Air {
    /// The clear sky's in-scatter.
    Clear,
    /// Below the clouds' top, the clear sky's less the single scattering their shadows take out.
    Shadowed,
    /// Below the clouds' top, their shadows and their light, traced.
    Clouds,
}

impl From<Air> for AirLight {
    fn from(air: Air) -> Self {
        match air {
            Air::Clear => AirLight::Clear,
            Air::Shadowed => AirLight::Shadowed,
            Air::Clouds => AirLight::Clouds,
        }
    }
}

/// `cumulus reference`: the sampling and where the result goes.
pub struct Options<'a> {
    pub sampling: Sampling,
    pub output: &'a Path,
    pub png: Option<&'a Path>,
}

/// What the sidecar records.
#[derive(serde::Serialize)]
struct Provenance<'a> {
    scene: String,
    overrides: &'a [String],
    size: [u32; 2],
    spp: u32,
    seed: u64,
    particles: usize,
    seconds: f64,
    threads: usize,
    air: AirLight,
    forward_peak: ForwardPeak,
}

/// Renders the reference of `scene` at `size`, calling `on_pass` after each progressive pass;
/// returns the image, the seconds it took and the particles of its field.
pub fn render(
    scene: &cumulus_core::Scene,
    size: [u32; 2],
    opts: &Sampling,
    on_pass: &mut dyn FnMut(&Image) -> anyhow::Result<()>,
) -> anyhow::Result<(Image, f64, usize)> {
    let start = Instant::now();
    let mut frame =
        cumulus_reference::frame::from_scene(scene, size).context("building the frame's cloud field failed")?;
    frame.air_light = opts.air;
    if opts.forward_peak == ForwardPeak::Truncated {
        frame.truncate_forward_peak(FORWARD_PEAK_SHARE);
    }
    let particles = frame.medium.len();
    let mut render = Render::new(&frame, opts.seed);
    let pass = opts.pass_spp.unwrap_or((opts.spp / 8).max(1)).clamp(1, opts.spp);
    let bar = if opts.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(u64::from(opts.spp) * u64::from(size[1]))
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("reference [{bar:40}] {percent:>3}% {elapsed} (eta {eta}) {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let mut done = 0;
    while done < opts.spp {
        let n = pass.min(opts.spp - done);
        let rows = bar.clone();
        render.add_samples(n, &move |r| rows.inc(u64::from(r) * u64::from(n)));
        done += n;
        bar.set_message(format!("{done}/{} spp", opts.spp));
        on_pass(&render.image())?;
    }
    bar.finish_and_clear();
    Ok((render.image(), start.elapsed().as_secs_f64(), particles))
}

pub fn run(args: &SceneArgs, opts: &Options) -> anyhow::Result<()> {
    let sampling = &opts.sampling;
    if sampling.spp == 0 {
        anyhow::bail!("--spp 0: a reference needs at least one sample per pixel (allowed: 1..=1000000)");
    }
    let (scene, size) = args.load()?;
    use crate::output::ImageFormat;
    ImageFormat::of(opts.output, "-o", &[ImageFormat::Exr])?;
    if let Some(png) = opts.png {
        ImageFormat::of(png, "--png", &[ImageFormat::Png])?;
    }
    let sidecar = sidecar_path(opts.output);
    let mut outputs = vec![("-o", opts.output), ("the sidecar", sidecar.as_path())];
    outputs.extend(opts.png.map(|p| ("--png", p)));
    crate::output::check_outputs(&outputs)?;
    let write = |image: &Image| crate::output::write_reference_exr(opts.output, image);
    // Each pass rewrites the EXR, the last one with the finished image.
    let (image, seconds, particles) = render(&scene, size, sampling, &mut |image| write(image))?;
    let provenance = Provenance {
        scene: args.scene.as_ref().map_or_else(|| "scenes/default.toml".to_string(), |p| p.display().to_string()),
        overrides: &args.overrides,
        size,
        spp: sampling.spp,
        seed: sampling.seed,
        particles,
        seconds,
        threads: rayon::current_num_threads(),
        air: sampling.air,
        forward_peak: sampling.forward_peak,
    };
    crate::output::write_bytes(&sidecar, serde_json::to_string_pretty(&provenance)?.as_bytes())?;
    if let Some(png) = opts.png {
        let pixels = cumulus_core::display::display_pixels(&image.radiance, size[0], &scene.render);
        crate::output::write_png(png, size, &pixels)?;
    }
    eprintln!(
        "wrote {} ({}x{}, {} spp, seed {}, {particles} particles, {seconds:.1} s) and {}",
        opts.output.display(),
        size[0],
        size[1],
        sampling.spp,
        sampling.seed,
        sidecar.display()
    );
    Ok(())
}

/// `ref.exr` → `ref.exr.json`.
pub fn sidecar_path(exr: &Path) -> std::path::PathBuf {
    let mut name = exr.as_os_str().to_owned();
    name.push(".json");
    name.into()
}

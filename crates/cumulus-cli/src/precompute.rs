//! `cumulus precompute`: the reference particle's LUTs, with progress, per-stage timings, preview
//! images and verification against ground truth.

use crate::SceneArgs;
use anyhow::Context;
use cumulus::gpu::{GpuContext, Timer};
use cumulus::lut::scattering::{self, ScatteringLut};
use cumulus::lut::{LutSettings, ParticleLuts};
use cumulus_core::scene::LutQuality;
use serde::Serialize;
use std::path::Path;

#[derive(Serialize)]
struct Stage {
    name: String,
    ms: f64,
}

#[derive(Serialize)]
struct LevelJson {
    tau: f32,
    orders: u32,
    converged: bool,
    single: f64,
    multiple: f64,
    tail: f64,
    transmitted: f64,
    energy_ratio_orders: f64,
    energy_ratio: f64,
}

#[derive(Serialize)]
struct Report {
    adapter: String,
    quality: String,
    stages: Vec<Stage>,
    total_ms: f64,
    bytes: u64,
    levels: Vec<LevelJson>,
    #[serde(flatten)]
    verify: Option<crate::verify::Verification>,
}

/// Quality presets by name, for `--quality`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Quality {
    Low,
    Default,
    High,
}

impl From<Quality> for LutQuality {
    fn from(q: Quality) -> Self {
        match q {
            Quality::Low => LutQuality::Low,
            Quality::Default => LutQuality::Default,
            Quality::High => LutQuality::High,
        }
    }
}

/// Name of the cache file `--out DIR` writes.
pub const CACHE_FILE: &str = "particle_luts.bin";

pub struct Options<'a> {
    pub quality: Option<Quality>,
    pub out: Option<&'a Path>,
    pub preview: Option<&'a Path>,
    pub verify: bool,
    pub json: bool,
}

pub fn run(args: &SceneArgs, opts: &Options<'_>) -> anyhow::Result<()> {
    let (scene, _) = args.load()?;
    let quality: LutQuality = opts.quality.map(Into::into).unwrap_or(scene.clouds.lut_quality);
    let settings = LutSettings::new(&scene.clouds, quality);
    let ctx = GpuContext::new()?;

    let bar = (!opts.json).then(|| {
        let bar = indicatif::ProgressBar::new(1000);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {elapsed} (eta {eta})")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar
    });
    let mut timer = Timer::wall(&ctx.device, &ctx.queue);
    let start = std::time::Instant::now();
    let luts = ParticleLuts::compute(&ctx.device, &ctx.queue, &settings, &mut timer, &mut |stage, done| {
        if let Some(bar) = &bar {
            bar.set_message(stage.to_string());
            bar.set_position((done * 1000.0) as u64);
        }
    })
    .context("LUT precompute failed")?;
    let total_ms = start.elapsed().as_secs_f64() * 1e3;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let stages = stage_totals(&timer.read(&ctx.device)?);

    let (od, lut) = (&luts.optical_depth, &luts.scattering);
    if let Some(dir) = opts.out {
        let path = dir.join(CACHE_FILE);
        luts.save(&ctx.device, &ctx.queue, &settings, &path)?;
        if !opts.json {
            eprintln!("wrote {}", path.display());
        }
    }
    let od_texels = od.read(&ctx.device, &ctx.queue)?;
    if let Some(dir) = opts.preview {
        crate::preview::write_scattering(dir, lut)?;
        crate::preview::write_optical_depth(dir, &od.settings, &od_texels)?;
    }
    let verify = opts.verify.then(|| crate::verify::verify(lut, &od.settings, &od_texels)).transpose()?;
    let report = Report {
        adapter: ctx.info.name.clone(),
        quality: format!("{quality:?}").to_lowercase(),
        stages,
        total_ms,
        bytes: luts.bytes(),
        levels: lut.levels.iter().map(level_json).collect(),
        verify,
    };
    if opts.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report, lut);
    }
    Ok(())
}

fn level_json(l: &scattering::LevelReport) -> LevelJson {
    LevelJson {
        tau: l.tau,
        orders: l.orders,
        converged: l.converged,
        single: l.single,
        multiple: l.multiple,
        tail: l.tail,
        transmitted: l.transmitted,
        energy_ratio_orders: l.energy_ratio_orders(),
        energy_ratio: l.energy_ratio(),
    }
}

/// Sums the wall-clock pass timings by pass name, in first-seen order.
fn stage_totals(timings: &[cumulus::gpu::PassTiming]) -> Vec<Stage> {
    let mut stages: Vec<Stage> = Vec::new();
    for t in timings {
        match stages.iter_mut().find(|s| s.name == t.name) {
            Some(s) => s.ms += t.ms,
            None => stages.push(Stage { name: t.name.to_string(), ms: t.ms }),
        }
    }
    stages
}

fn print_report(r: &Report, lut: &ScatteringLut) {
    println!("{} — {} quality, {:.1} s, {} KiB of LUTs", r.adapter, r.quality, r.total_ms / 1e3, r.bytes / 1024);
    println!("{:<24} {:>10}", "stage", "ms");
    for s in &r.stages {
        println!("{:<24} {:>10.1}", s.name, s.ms);
    }
    println!(
        "{:>8} {:>6} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9}",
        "tau", "orders", "single", "multiple", "tail", "transm.", "E(orders)", "E(final)"
    );
    for l in &lut.levels {
        println!(
            "{:>8.3} {:>6} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>9.4} {:>9.4}",
            l.tau,
            l.orders,
            l.single,
            l.multiple,
            l.tail,
            l.transmitted,
            l.energy_ratio_orders(),
            l.energy_ratio()
        );
    }
    if let Some(v) = &r.verify {
        println!(
            "optical depth: mean |error| of the stored chord-mean density {:.5}, max {:.4}",
            v.od_mean_abs_error, v.od_max_abs_error
        );
        println!("energy ratio (through the runtime lookup, worst level): {:.4}", v.energy_ratio);
        println!(
            "radiance vs Monte Carlo: mean relative error {:.4}, max {:.4} over {} configurations",
            v.ms_mean_rel_error, v.ms_max_rel_error, v.configurations
        );
    }
}

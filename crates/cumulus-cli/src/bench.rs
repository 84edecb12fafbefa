//! `cumulus bench`: per-pass GPU milliseconds (median, min, max) over N frames.

use crate::SceneArgs;
use cumulus::gpu::{GpuContext, Timer, TimingMode};
use cumulus::renderer::MAX_PASSES;
use cumulus::Renderer;
use serde::Serialize;
use std::time::Instant;

/// How `bench` times passes.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TimerChoice {
    /// Timestamp queries on GPUs; wall clock per pass on software (CPU) adapters, whose
    /// timestamps do not bracket the work.
    Auto,
    /// GPU timestamp queries at pass boundaries, one submission per frame.
    Timestamps,
    /// One submission per pass, waited for and timed on the CPU clock.
    Wall,
}

#[derive(Serialize)]
struct PassStats {
    name: &'static str,
    ms_median: f64,
    ms_min: f64,
    ms_max: f64,
    /// False for the LUTs rebuilt only when the atmosphere changes (timed here every frame).
    per_frame: bool,
}

#[derive(Serialize)]
struct Report {
    adapter: String,
    backend: String,
    size: [u32; 2],
    frames: u32,
    /// "timestamps", "wall" or "off" (no timestamp support: totals only).
    timer: &'static str,
    passes: Vec<PassStats>,
    /// Median over frames of the sum of the per-frame passes.
    total_ms_median: f64,
    /// Median CPU wall time of a whole frame, recording to completion (all passes, precompute
    /// included; in wall-timer mode also one wait per pass).
    wall_ms_median: f64,
}

/// Passes that run only when the atmosphere changes.
const PRECOMPUTE_PASSES: &[&str] = &["transmittance_lut", "multiscattering_lut", "irradiance_lut"];

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

pub fn run(args: &SceneArgs, frames: u32, warmup: u32, json: bool, timing: TimerChoice) -> anyhow::Result<()> {
    let (scene, size) = args.load()?;
    let ctx = GpuContext::new()?;
    let mut renderer = Renderer::new(&ctx.device);
    renderer.prepare(&ctx.device, &ctx.queue, &scene, size)?;
    let mut timer = match timing {
        TimerChoice::Timestamps => Timer::timestamps(&ctx.device, &ctx.queue, MAX_PASSES),
        TimerChoice::Wall => Timer::wall(&ctx.device, &ctx.queue),
        TimerChoice::Auto if ctx.info.device_type == wgpu::DeviceType::Cpu => Timer::wall(&ctx.device, &ctx.queue),
        TimerChoice::Auto => Timer::timestamps(&ctx.device, &ctx.queue, MAX_PASSES),
    };
    let mut per_pass: Vec<(&'static str, Vec<f64>)> = Vec::new();
    let mut totals = Vec::new();
    let mut walls = Vec::new();
    for frame in 0..warmup + frames {
        // Rebuild the atmosphere-only LUTs every frame so their cost is measured too.
        renderer.invalidate_luts();
        timer.begin_frame();
        let start = Instant::now();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        renderer.render(&mut encoder, &mut timer);
        ctx.queue.submit([encoder.finish()]);
        let timings = timer.read(&ctx.device)?;
        ctx.device.poll(wgpu::PollType::wait_indefinitely())?;
        let wall = start.elapsed().as_secs_f64() * 1e3;
        if frame < warmup {
            continue;
        }
        walls.push(wall);
        let mut total = 0.0;
        for t in timings {
            if !PRECOMPUTE_PASSES.contains(&t.name) {
                total += t.ms;
            }
            match per_pass.iter_mut().find(|(n, _)| *n == t.name) {
                Some((_, v)) => v.push(t.ms),
                None => per_pass.push((t.name, vec![t.ms])),
            }
        }
        totals.push(total);
    }
    let passes: Vec<PassStats> = per_pass
        .into_iter()
        .map(|(name, mut v)| PassStats {
            name,
            ms_median: median(&mut v),
            ms_min: v.first().copied().unwrap_or(0.0),
            ms_max: v.last().copied().unwrap_or(0.0),
            per_frame: !PRECOMPUTE_PASSES.contains(&name),
        })
        .collect();
    let report = Report {
        adapter: ctx.info.name.clone(),
        backend: format!("{:?}", ctx.info.backend),
        size,
        frames,
        timer: match timer.mode() {
            TimingMode::Timestamps => "timestamps",
            TimingMode::Wall => "wall",
            TimingMode::Off => "off",
        },
        passes,
        total_ms_median: median(&mut totals),
        wall_ms_median: median(&mut walls),
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

fn print_table(r: &Report) {
    println!("{} ({}), {}x{}, {} frames", r.adapter, r.backend, r.size[0], r.size[1], r.frames);
    match r.timer {
        "wall" => println!("(wall clock per pass: one submission each, waited for)"),
        "off" => println!("(no timestamp queries on this adapter: frame wall time only)"),
        _ => println!("(GPU timestamp queries)"),
    }
    println!("{:<24} {:>10} {:>10} {:>10}", "pass", "median ms", "min ms", "max ms");
    for p in &r.passes {
        let tag = if p.per_frame { "" } else { " *" };
        println!("{:<24} {:>10.3} {:>10.3} {:>10.3}", format!("{}{tag}", p.name), p.ms_median, p.ms_min, p.ms_max);
    }
    println!("{:<24} {:>10.3}", "total (per frame)", r.total_ms_median);
    println!("{:<24} {:>10.3}", "wall (whole frame)", r.wall_ms_median);
    println!("* rebuilt only when the atmosphere changes; timed every frame here, not in the total");
}

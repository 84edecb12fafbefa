//! `cumulus bench`: per-pass GPU milliseconds (median, min, max) over N frames.

use crate::SceneArgs;
use cumulus::Renderer;
use cumulus::gpu::{GpuContext, Timer, TimingMode};
use cumulus::renderer::MAX_PASSES;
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
    name: String,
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
    /// The cloud field: memory per particle and of the scene's field, and (with
    /// `--field-sweep`) generation time against lattice size.
    field: Option<FieldReport>,
    /// GPU memory the renderer allocates for this scene at 1920x1080 (rendering with `render`,
    /// after the tile lists have grown to the view): every buffer and texture.
    memory_1080p: Memory,
    /// With `--raster-sweep`: the tile pass against image size, cover and mode.
    raster_sweep: Vec<RasterSweepRow>,
}

#[derive(Serialize)]
struct Memory {
    parts: Vec<MemoryPart>,
    total_bytes: u64,
    /// Tile keys the frame needed and the bins hold, per view (the bins' share of the memory).
    tile_keys: Vec<TileKeys>,
}

#[derive(Serialize)]
struct TileKeys {
    view: &'static str,
    needed: u32,
    capacity: u32,
}

#[derive(Serialize)]
struct MemoryPart {
    name: &'static str,
    bytes: u64,
}

#[derive(Serialize)]
struct FieldReport {
    bytes_per_particle: u64,
    /// Particle slots of the scene's lattice (the particle buffer's capacity).
    slots: u32,
    /// Particles the scene's frame keeps after culling, and of them in view.
    particles: u32,
    visible: u32,
    /// GPU memory of the field: particle buffer, counts, maps, noise.
    bytes: u64,
    sweep: Vec<FieldSweepRow>,
}

#[derive(Serialize)]
struct FieldSweepRow {
    rings: u32,
    cells_per_ring: u32,
    layers: u32,
    slots: u32,
    particles: u32,
    /// Median ms of the generation pass (plus the tiny dispatch-arguments pass).
    generate_ms_median: f64,
}

#[derive(Serialize)]
struct RasterSweepRow {
    mode: &'static str,
    size: [u32; 2],
    coverage: f32,
    /// Particles in view.
    visible: u32,
    /// Median ms of the tile pass (raster or raymarch) and of the whole frame's passes.
    raster_ms_median: f64,
    frame_ms_median: f64,
    /// Particle segments the cloud image's pixels cross (each pixel's ray through the particles
    /// of its tile list, before the early stop behind opaque cloud), and the tile pass's cost per
    /// such pixel x segment, ns.
    pixel_segments: u64,
    ns_per_pixel_segment: f64,
}

/// The raster sweep: image sizes x cover (particle count) x blending mode.
const RASTER_SWEEP_SIZES: &[[u32; 2]] = &[[320, 180], [640, 360]];
const RASTER_SWEEP_COVERAGE: &[f32] = &[0.3, 0.5, 0.7];

/// Times `frames` frames of `scene` at `size` (after one untimed); returns the medians of the
/// tile pass and of the frame, the visible particle count and, when `count_segments`, the
/// particle segments the cloud image's pixels cross (counted on the CPU; 0 otherwise).
pub(crate) fn time_raster(
    ctx: &GpuContext,
    scene: &cumulus_core::Scene,
    size: [u32; 2],
    frames: u32,
    timer: &mut Timer,
    luts: &mut cumulus::LutStore,
    count_segments: bool,
) -> anyhow::Result<(f64, f64, u32, u64)> {
    let mut renderer = Renderer::new(&ctx.device);
    renderer.prepare(&ctx.device, &ctx.queue, scene, size, luts)?;
    let (mut raster, mut frame) = (Vec::new(), Vec::new());
    for i in 0..=frames {
        renderer.update(&ctx.queue, &moving(scene, i));
        timer.begin_frame();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        renderer.render(&mut encoder, timer);
        ctx.queue.submit([encoder.finish()]);
        let timings = timer.read(&ctx.device)?;
        if i > 0 {
            raster.push(timings.iter().filter(|t| t.name == "raster" || t.name == "raymarch").map(|t| t.ms).sum());
            frame.push(timings.iter().filter(|t| !PRECOMPUTE_PASSES.contains(&t.name)).map(|t| t.ms).sum());
        }
    }
    let visible = renderer.read_particle_counts(&ctx.device, &ctx.queue)?[1];
    let segments = if count_segments {
        renderer
            .segments_per_pixel(&ctx.device, &ctx.queue)?
            .map_or(0, |s| s.counts.iter().map(|&c| u64::from(c)).sum())
    } else {
        0
    };
    Ok((median(&mut raster), median(&mut frame), visible, segments))
}

/// Lattices of the field sweep: (rings, cells per ring).
const FIELD_SWEEP: &[(u32, u32)] = &[(2, 32), (3, 32), (4, 32), (4, 64), (5, 64), (4, 128), (5, 128), (6, 128)];

/// Times `frames` generations of `scene`'s field (after 2 untimed ones); returns (median ms,
/// particles kept, visible, bytes).
fn time_field(
    ctx: &GpuContext,
    scene: &cumulus_core::Scene,
    size: [u32; 2],
    frames: u32,
    timer: &mut Timer,
) -> anyhow::Result<(f64, u32, u32, u64)> {
    use cumulus_core::field::{CoverageMaps, FieldParams};
    let maps = CoverageMaps::new(&scene.clouds)?;
    let field = cumulus::field::CloudField::new(&ctx.device, &ctx.queue, &scene.clouds, &maps)?;
    field.prepare(&ctx.queue, &FieldParams::new(scene, size[0] as f32 / size[1] as f32));
    let mut ms = Vec::new();
    for frame in 0..frames + 2 {
        timer.begin_frame();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        field.encode(&mut encoder, timer);
        timer.resolve(&mut encoder);
        ctx.queue.submit([encoder.finish()]);
        let total: f64 = timer.read(&ctx.device)?.iter().map(|t| t.ms).sum();
        if frame >= 2 {
            ms.push(total);
        }
    }
    let (particles, visible) = field.read_particles(&ctx.device, &ctx.queue)?;
    Ok((median(&mut ms), particles.len() as u32, visible, field.bytes_allocated()))
}

/// `scene` at frame `i` of a 30 fps sequence with the clouds' time running: benchmarks time
/// frames of moving clouds, which record every pass (a still view reuses the last frame's
/// particles and light view, see `Renderer`).
fn moving(scene: &cumulus_core::Scene, i: u32) -> cumulus_core::Scene {
    let mut s = scene.clone();
    s.clouds.time_s += i as f32 / 30.0;
    s
}

/// Passes that run only when the atmosphere changes.
const PRECOMPUTE_PASSES: &[&str] = &["transmittance_lut", "multiscattering_lut", "irradiance_lut"];

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

#[allow(clippy::too_many_arguments)]
pub fn run(
    args: &SceneArgs,
    frames: u32,
    warmup: u32,
    json: bool,
    timing: TimerChoice,
    field_sweep: bool,
    raster_sweep: bool,
    still: bool,
) -> anyhow::Result<()> {
    let (scene, size) = args.load()?;
    let ctx = GpuContext::new()?;
    let mut luts = crate::render::lut_store();
    let mut renderer = Renderer::new(&ctx.device);
    renderer.prepare(&ctx.device, &ctx.queue, &scene, size, &mut luts)?;
    let mut timer = match timing {
        TimerChoice::Timestamps => Timer::timestamps(&ctx.device, &ctx.queue, MAX_PASSES),
        TimerChoice::Wall => Timer::wall(&ctx.device, &ctx.queue),
        TimerChoice::Auto if ctx.info.device_type == wgpu::DeviceType::Cpu => Timer::wall(&ctx.device, &ctx.queue),
        TimerChoice::Auto => Timer::timestamps(&ctx.device, &ctx.queue, MAX_PASSES),
    };
    let mut per_pass: Vec<(String, Vec<f64>)> = Vec::new();
    let mut totals = Vec::new();
    let mut walls = Vec::new();
    for frame in 0..warmup + frames {
        // Rebuild the atmosphere-only LUTs every frame so their cost is measured too.
        renderer.invalidate_luts();
        renderer.update(&ctx.queue, &moving(&scene, if still { 0 } else { frame }));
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
        // A pass that runs more than once a frame (each digit of a sort; the light's and the
        // camera's bins) is listed once, with its frame total.
        let mut frame_passes: Vec<(String, f64)> = Vec::new();
        for t in timings {
            if !PRECOMPUTE_PASSES.contains(&t.name) {
                total += t.ms;
            }
            match frame_passes.iter_mut().find(|(n, _)| n == t.name) {
                Some((_, ms)) => *ms += t.ms,
                None => frame_passes.push((t.name.to_owned(), t.ms)),
            }
        }
        for (name, ms) in frame_passes {
            match per_pass.iter_mut().find(|(n, _)| *n == name) {
                Some((_, v)) => v.push(ms),
                None => per_pass.push((name, vec![ms])),
            }
        }
        totals.push(total);
    }
    let passes: Vec<PassStats> = per_pass
        .into_iter()
        .map(|(name, mut v)| PassStats {
            per_frame: !PRECOMPUTE_PASSES.contains(&name.as_str()),
            name,
            ms_median: median(&mut v),
            ms_min: v.first().copied().unwrap_or(0.0),
            ms_max: v.last().copied().unwrap_or(0.0),
        })
        .collect();
    let field = if scene.clouds.enabled {
        let (_, particles, visible, bytes) = time_field(&ctx, &scene, size, 1, &mut timer)?;
        let mut sweep = Vec::new();
        if field_sweep {
            for &(rings, cells) in FIELD_SWEEP {
                let mut s = scene.clone();
                s.clouds.rings = rings;
                s.clouds.cells_per_ring = cells;
                let (ms, kept, _, _) = time_field(&ctx, &s, size, frames.min(20), &mut timer)?;
                let slots = cumulus_core::field::generate::lattice_of(&s.clouds).slots();
                sweep.push(FieldSweepRow {
                    rings,
                    cells_per_ring: cells,
                    layers: s.clouds.layers,
                    slots,
                    particles: kept,
                    generate_ms_median: ms,
                });
            }
        }
        Some(FieldReport {
            bytes_per_particle: cumulus::field::PARTICLE_BYTES,
            slots: cumulus_core::field::generate::lattice_of(&scene.clouds).slots(),
            particles,
            visible,
            bytes,
            sweep,
        })
    } else {
        None
    };
    let memory_1080p = {
        // After rendering until no tile list overflows: the bins start small and grow to what
        // the view needs, so memory after `prepare` alone would understate it.
        let size = [1920, 1080];
        let mut r = Renderer::new(&ctx.device);
        r.prepare(&ctx.device, &ctx.queue, &scene, size, &mut luts)?;
        r.render_still(&ctx.device, &ctx.queue, &mut Timer::disabled())?;
        let parts: Vec<MemoryPart> =
            r.gpu_bytes().into_iter().map(|(name, bytes)| MemoryPart { name, bytes }).collect();
        let total_bytes = parts.iter().map(|p| p.bytes).sum();
        let tile_keys = r
            .tile_keys(&ctx.device, &ctx.queue)?
            .into_iter()
            .map(|(view, needed, capacity)| TileKeys { view, needed, capacity })
            .collect();
        Memory { parts, total_bytes, tile_keys }
    };
    let mut raster_rows = Vec::new();
    if raster_sweep && scene.clouds.enabled {
        use cumulus_core::scene::BlendMode;
        for &size in RASTER_SWEEP_SIZES {
            for &coverage in RASTER_SWEEP_COVERAGE {
                for (mode, name) in [(BlendMode::Volume, "volume"), (BlendMode::Alpha, "alpha")] {
                    let mut s = scene.clone();
                    s.clouds.coverage = coverage;
                    s.render.mode = mode;
                    let (raster_ms_median, frame_ms_median, visible, pixel_segments) =
                        time_raster(&ctx, &s, size, frames.min(5), &mut timer, &mut luts, true)?;
                    raster_rows.push(RasterSweepRow {
                        mode: name,
                        size,
                        coverage,
                        visible,
                        raster_ms_median,
                        frame_ms_median,
                        pixel_segments,
                        ns_per_pixel_segment: raster_ms_median * 1e6 / pixel_segments.max(1) as f64,
                    });
                }
            }
        }
    }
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
        field,
        memory_1080p,
        raster_sweep: raster_rows,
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
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    println!();
    println!("GPU memory at 1920x1080: {:.2} MiB", mib(r.memory_1080p.total_bytes));
    for p in &r.memory_1080p.parts {
        println!("  {:<22} {:>8.2} MiB", p.name, mib(p.bytes));
    }
    for k in &r.memory_1080p.tile_keys {
        println!("  {:<22} {:>8} of {} tile keys used", k.view, k.needed, k.capacity);
    }
    if !r.raster_sweep.is_empty() {
        println!();
        println!(
            "{:>8} {:>9} {:>8} {:>8} {:>10} {:>10} {:>12} {:>12}",
            "mode", "size", "cover", "visible", "raster ms", "frame ms", "pixel x seg", "ns/pix x seg"
        );
        for row in &r.raster_sweep {
            println!(
                "{:>8} {:>9} {:>8.2} {:>8} {:>10.2} {:>10.2} {:>12} {:>12.1}",
                row.mode,
                format!("{}x{}", row.size[0], row.size[1]),
                row.coverage,
                row.visible,
                row.raster_ms_median,
                row.frame_ms_median,
                row.pixel_segments,
                row.ns_per_pixel_segment
            );
        }
    }
    if let Some(f) = &r.field {
        println!();
        println!(
            "cloud field: {} particles ({} in view) of {} slots, {} bytes per particle, {:.2} MiB on the GPU",
            f.particles,
            f.visible,
            f.slots,
            f.bytes_per_particle,
            f.bytes as f64 / (1024.0 * 1024.0)
        );
        if !f.sweep.is_empty() {
            println!(
                "{:>6} {:>7} {:>7} {:>9} {:>10} {:>12}",
                "rings", "cells", "layers", "slots", "particles", "generate ms"
            );
            for row in &f.sweep {
                println!(
                    "{:>6} {:>7} {:>7} {:>9} {:>10} {:>12.3}",
                    row.rings, row.cells_per_ring, row.layers, row.slots, row.particles, row.generate_ms_median
                );
            }
        }
    }
}

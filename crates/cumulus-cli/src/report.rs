//! `cumulus report --out DIR`: the quality-and-speed report. For each preset at a small size:
//! the path-traced reference, the renderer's `volume`, `alpha` and `raymarch` (at several step
//! counts) frames, their error against the reference over the clouds (per pixel and over 4x4
//! block averages), the lighting of their clouds and ground against the reference's, the
//! reference's own noise in the block errors, their GPU times, and a contact sheet of the images
//! and FLIP heat maps; written as `DIR/report.md`, `DIR/report.json` and `DIR/contact_sheet.png`.

use crate::compare::{DEFAULT_BLOCK, LightingReport, Mask, comparison};
use crate::output::ExrImage;
use anyhow::Context;
use cumulus::gpu::{GpuContext, Timer};
use cumulus_core::Scene;
use cumulus_core::scene::BlendMode;
use cumulus_reference::metrics::{self, BlockMetrics, Metrics, heatmap};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The presets the report covers, in `scenes/`.
pub const PRESETS: &[&str] = &["default", "sunset", "overcast", "flythrough", "above"];

pub struct Options<'a> {
    pub out: &'a Path,
    pub size: [u32; 2],
    pub spp: u32,
    pub seed: u64,
    pub steps: &'a [u32],
    pub presets: &'a [String],
    pub frames: u32,
    pub overrides: &'a [String],
}

#[derive(Serialize)]
struct ModeRow {
    mode: String,
    /// Per-pixel errors over the clouds.
    metrics: Metrics,
    /// The same over 4x4 block averages.
    block: BlockMetrics,
    lighting: LightingReport,
    raster_ms: f64,
    frame_ms: f64,
}

#[derive(Serialize)]
struct PresetReport {
    preset: String,
    reference_spp: u32,
    reference_seconds: f64,
    /// The reference's own noise in a test's block relMSE against it (the rest is the test's
    /// bias): `metrics::reference_block_noise` of its two halves; `None` for one sample per
    /// pixel, which has no halves.
    reference_block_noise: Option<f64>,
    particles: usize,
    modes: Vec<ModeRow>,
    /// Frame time of the ray march interpolated to the volume mode's block relMSE (per-pixel
    /// relMSE is mostly the reference's own noise), over the volume mode's frame time; `None`
    /// if no step count tested reached that error.
    speedup_at_matched_error: Option<f64>,
}

#[derive(Serialize)]
struct Report {
    adapter: String,
    size: [u32; 2],
    spp: u32,
    presets: Vec<PresetReport>,
}

fn mode_scene(base: &Scene, mode: BlendMode, steps: u32) -> Scene {
    let mut s = base.clone();
    s.render.mode = mode;
    if mode == BlendMode::Raymarch {
        s.render.raymarch_steps = steps;
    }
    s
}

fn mode_name(mode: BlendMode, steps: u32) -> String {
    match mode {
        BlendMode::Volume => "volume".into(),
        BlendMode::Alpha => "alpha".into(),
        BlendMode::Raymarch => format!("raymarch-{steps}"),
    }
}

/// The ray march's frame time where its error equals `target`, interpolated in log–log between
/// the two step counts that bracket it.
fn time_at_error(rows: &[(f64, f64)], target: f64) -> Option<f64> {
    // rows: (error, frame_ms) by increasing steps.
    if let Some(first) = rows.first()
        && first.0 <= target
    {
        return Some(first.1);
    }
    rows.windows(2).find(|w| w[0].0 > target && w[1].0 <= target).map(|w| {
        let (e0, t0) = (w[0].0.ln(), w[0].1.ln());
        let (e1, t1) = (w[1].0.ln(), w[1].1.ln());
        let f = if e1 == e0 { 1.0 } else { (target.ln() - e0) / (e1 - e0) };
        (t0 + f * (t1 - t0)).exp()
    })
}

pub fn run(opts: &Options) -> anyhow::Result<()> {
    std::fs::create_dir_all(opts.out).with_context(|| format!("cannot create {}", opts.out.display()))?;
    let ctx = GpuContext::new()?;
    let mut luts = crate::render::lut_store();
    let mut report = Report { adapter: ctx.info.name.clone(), size: opts.size, spp: opts.spp, presets: Vec::new() };
    let mut sheet_rows: Vec<Vec<Vec<[u8; 4]>>> = Vec::new();
    for preset in opts.presets {
        let path = PathBuf::from("scenes").join(format!("{preset}.toml"));
        let scene = Scene::load(&path, opts.overrides)
            .with_context(|| format!("preset {preset}: cannot load {}", path.display()))?;
        eprintln!("{preset}: reference, {} spp at {}x{}", opts.spp, opts.size[0], opts.size[1]);
        // Traced in two passes of half the samples each: the first pass's image and the second's
        // are independent estimates (reference_noise).
        let sampling = crate::reference::Sampling {
            spp: opts.spp,
            seed: opts.seed,
            pass_spp: Some(opts.spp.div_ceil(2)),
            quiet: false,
            // The air below the clouds' top in their shadows: what the renderer's light shafts
            // model (the clear air has no shadows; the traced air converges far slower).
            air: cumulus_reference::tracer::AirLight::Shadowed,
            forward_peak: crate::reference::ForwardPeak::Truncated,
        };
        let mut first_half = None;
        let (reference, seconds, particles) = crate::reference::render(&scene, opts.size, &sampling, &mut |image| {
            first_half.get_or_insert_with(|| image.radiance.clone());
            Ok(())
        })?;
        let dir = opts.out.join(preset);
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        crate::output::write_reference_exr(&dir.join("reference.exr"), &reference)?;
        let reference = ExrImage {
            size: opts.size,
            rgb: reference.radiance,
            alpha: Some(reference.cloud_opacity),
            ground: Some(reference.ground_fraction),
        };
        let reference_block_noise =
            first_half.filter(|_| opts.spp >= 2).map(|half| reference_noise(&reference, &half, opts.spp));
        let mut images = vec![cumulus_core::display::display_pixels(&reference.rgb, opts.size[0], &scene.render)];
        let mut heats = vec![vec![[0, 0, 0, 255]; (opts.size[0] * opts.size[1]) as usize]];
        let mut modes = Vec::new();
        let mut runs: Vec<(BlendMode, u32)> = vec![(BlendMode::Volume, 0), (BlendMode::Alpha, 0)];
        runs.extend(opts.steps.iter().map(|&s| (BlendMode::Raymarch, s)));
        for (mode, steps) in runs {
            let s = mode_scene(&scene, mode, steps);
            let name = mode_name(mode, steps);
            let image = cumulus::render_image(&ctx, &s, opts.size, &mut luts)
                .with_context(|| format!("{preset}: rendering {name} failed"))?;
            let rgb: Vec<[f32; 3]> = image.hdr.iter().map(|p| [p[0], p[1], p[2]]).collect();
            let test = ExrImage { size: opts.size, rgb, alpha: None, ground: None };
            crate::output::write_exr(&dir.join(format!("{name}.exr")), opts.size, &image.hdr)?;
            let names = [Path::new(&name), Path::new("reference"), Path::new("")];
            let (c, flip) = comparison(&test, &reference, None, Mask::Clouds, DEFAULT_BLOCK, names, false)?;
            let mut timer = Timer::wall(&ctx.device, &ctx.queue);
            let (raster_ms, frame_ms, _, _) =
                crate::bench::time_raster(&ctx, &s, opts.size, opts.frames, &mut timer, &mut luts, false)?;
            let metrics = c.errors.pixel;
            let clouds = c.lighting.clouds.map_or(f64::NAN, |l| l.mean_luminance_ratio);
            eprintln!(
                "  {name:>13}: relMSE {:.4}, FLIP {:.4}, cloud luminance ratio {clouds:.3}, frame {frame_ms:.1} ms",
                metrics.relmse, metrics.flip_mean
            );
            images.push(cumulus_core::display::display_pixels(&test.rgb, opts.size[0], &scene.render));
            heats.push(heatmap(&flip, opts.size));
            modes.push(ModeRow {
                mode: name,
                metrics,
                block: c.errors.block,
                lighting: c.lighting,
                raster_ms,
                frame_ms,
            });
        }
        let volume = &modes[0];
        let marches: Vec<(f64, f64)> =
            modes.iter().filter(|m| m.mode.starts_with("raymarch")).map(|m| (m.block.relmse, m.frame_ms)).collect();
        let speedup = time_at_error(&marches, volume.block.relmse).map(|t| t / volume.frame_ms);
        sheet_rows.push(images);
        sheet_rows.push(heats);
        report.presets.push(PresetReport {
            preset: preset.clone(),
            reference_spp: opts.spp,
            reference_seconds: seconds,
            reference_block_noise,
            particles,
            modes,
            speedup_at_matched_error: speedup,
        });
    }
    let sheet = contact_sheet(&sheet_rows, opts.size);
    crate::output::write_png(&opts.out.join("contact_sheet.png"), sheet.0, &sheet.1)?;
    crate::output::write_bytes(&opts.out.join("report.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    crate::output::write_bytes(&opts.out.join("report.md"), markdown(&report, opts).as_bytes())?;
    eprintln!("wrote {}", opts.out.join("report.md").display());
    Ok(())
}

/// The reference's noise in the errors against it, from the image of its first half of samples,
/// `first`, and that of the rest, recovered from the whole (`second = (n whole - n1 first) / n2`).
fn reference_noise(whole: &ExrImage, first: &[[f32; 3]], spp: u32) -> f64 {
    let n1 = spp.div_ceil(2);
    let n2 = spp - n1;
    let (n, m1, m2) = (f64::from(spp), f64::from(n1), f64::from(n2));
    let second: Vec<[f32; 3]> = whole
        .rgb
        .iter()
        .zip(first)
        .map(|(w, f)| std::array::from_fn(|c| ((n * f64::from(w[c]) - m1 * f64::from(f[c])) / m2) as f32))
        .collect();
    let mask = whole.alpha.as_deref().map(crate::compare::cloud_pixels);
    metrics::reference_block_noise(first, &second, &whole.rgb, whole.size, mask.as_deref(), DEFAULT_BLOCK, [n1, n2])
}

/// Tiles of `size`, 2 px apart, row by row.
fn contact_sheet(rows: &[Vec<Vec<[u8; 4]>>], size: [u32; 2]) -> ([u32; 2], Vec<[u8; 4]>) {
    let gap = 2;
    let columns = rows.iter().map(Vec::len).max().unwrap_or(1) as u32;
    let (w, h) = (columns * (size[0] + gap) - gap, rows.len() as u32 * (size[1] + gap) - gap);
    let mut out = vec![[255, 255, 255, 255]; (w * h) as usize];
    for (r, row) in rows.iter().enumerate() {
        for (c, tile) in row.iter().enumerate() {
            let (x0, y0) = (c as u32 * (size[0] + gap), r as u32 * (size[1] + gap));
            for y in 0..size[1] {
                for x in 0..size[0] {
                    out[((y0 + y) * w + x0 + x) as usize] = tile[(y * size[0] + x) as usize];
                }
            }
        }
    }
    ([w, h], out)
}

fn markdown(r: &Report, opts: &Options) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Cumulus quality report\n");
    let _ = writeln!(
        md,
        "Adapter: {}. Size {}x{}. Reference: the CPU path tracer, {} spp, seed {}, the droplets' forward peak truncated after \
         the first scattering, the air below the clouds' top in their shadows (`--air shadowed`). Errors over the clouds \
         (pixels whose reference cloud opacity exceeds 0.1), linear radiance; ms: wall clock per pass on this adapter.\n",
        r.adapter, r.size[0], r.size[1], r.spp, opts.seed
    );
    let _ = writeln!(md, "| preset | mode | relMSE | MAPE | FLIP | tile pass ms | frame ms |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for p in &r.presets {
        for m in &p.modes {
            let e = &m.metrics;
            let _ = writeln!(
                md,
                "| {} | {} | {:.4} | {:.3} | {:.3} | {:.1} | {:.1} |",
                p.preset, m.mode, e.relmse, e.mape, e.flip_mean, m.raster_ms, m.frame_ms
            );
        }
    }
    let _ = writeln!(
        md,
        "\nLighting against the reference: mean and median Rec. 709 luminance of the cloud pixels (reference opacity \
         above 0.1) over the reference's, the mean blue over mean red of those pixels in both, the mean luminance of \
         the ground pixels (at least 90 % of the reference's camera rays first meet the ground) over the reference's, \
         and the relMSE of {DEFAULT_BLOCK}x{DEFAULT_BLOCK} block averages over the clouds (where most of the reference's \
         noise averages out).\n"
    );
    let _ = writeln!(
        md,
        "| preset | mode | cloud luminance, mean ratio | median ratio | blue/red, test | blue/red, reference | ground luminance ratio | block relMSE | FLIP |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let ratio = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
    for p in &r.presets {
        for m in &p.modes {
            let (clouds, ground) = (m.lighting.clouds, m.lighting.ground);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {:.4} | {:.3} |",
                p.preset,
                m.mode,
                ratio(clouds.map(|l| l.mean_luminance_ratio)),
                ratio(clouds.map(|l| l.median_luminance_ratio)),
                ratio(clouds.map(|l| l.test.blue_red)),
                ratio(clouds.map(|l| l.reference.blue_red)),
                ratio(ground.map(|l| l.mean_luminance_ratio)),
                m.block.relmse,
                m.metrics.flip_mean
            );
        }
    }
    let _ = writeln!(
        md,
        "\nThe reference's noise: the part of a test's block relMSE that the reference's own Monte-Carlo noise adds to \
         the test's bias, from its two halves of independent samples against each other (a quarter of their block \
         relMSE).\n"
    );
    let _ = writeln!(
        md,
        "| preset | particles | reference s | reference noise in block relMSE | ray march / volume frame time at volume's block relMSE |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for p in &r.presets {
        let speed = p
            .speedup_at_matched_error
            .map_or_else(|| "not reached by the step counts tested".to_string(), |s| format!("{s:.1}x"));
        let noise = p.reference_block_noise.map_or_else(|| "-".to_string(), |n| format!("{n:.4}"));
        let _ = writeln!(md, "| {} | {} | {:.0} | {noise} | {speed} |", p.preset, p.particles, p.reference_seconds);
    }
    let _ = writeln!(
        md,
        "\n![contact sheet](contact_sheet.png)\n\nContact sheet: per preset, a row of images (reference, volume, alpha, then \
         the ray march at {:?} steps) and below it their HDR-FLIP heat maps (magma; the reference's is black).",
        opts.steps
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_at_error_interpolates_between_the_bracketing_step_counts() {
        let rows = [(0.4, 10.0), (0.1, 40.0), (0.05, 160.0)];
        assert_eq!(time_at_error(&rows, 0.5), Some(10.0));
        assert!((time_at_error(&rows, 0.1).unwrap() - 40.0).abs() < 1e-9);
        let mid = time_at_error(&rows, 0.2).unwrap();
        assert!(mid > 10.0 && mid < 40.0);
        assert_eq!(time_at_error(&rows, 0.01), None);
    }
}

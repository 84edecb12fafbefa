//! `cumulus export`: the frame's particles (after culling) as JSON, their summed density field
//! as a Mitsuba `.vol` grid, and a top-down view of the field, for the reference path tracer,
//! external renderers and a quick look.

use crate::SceneArgs;
use anyhow::{Context, bail};
use cumulus_core::Scene;
use cumulus_core::field::density::{Bounds, encode_mitsuba_vol, voxelise};
use cumulus_core::field::statistics::FieldStatistics;
use cumulus_core::field::{FieldParams, Lattice, Particle};
use cumulus_core::noise::NoiseVolume;
use glam::Vec3;
use serde::Serialize;
use std::path::Path;

pub struct Options<'a> {
    pub particles: Option<&'a Path>,
    pub volume: Option<&'a Path>,
    pub bounds: Option<[f32; 6]>,
    pub res: u32,
    pub top_view: Option<&'a Path>,
    pub top_view_size: u32,
    /// Ground width of the top view, metres (default: the whole field).
    pub top_view_extent: Option<f32>,
    pub stats: Option<&'a Path>,
    pub stats_columns: u32,
}

/// Largest voxel count of `--volume` (4 GiB of f32 would not be a sensible export).
const MAX_VOXELS: u64 = 1 << 28;

#[derive(Serialize)]
struct ParticleRecord {
    id: u32,
    ring: u32,
    layer: u32,
    center: [f32; 3],
    semi_axes: [f32; 3],
    rotation: [f32; 4],
    density: f32,
    morph: f32,
    visible: bool,
}

#[derive(Serialize)]
struct CameraRecord {
    position: [f32; 3],
    forward: [f32; 3],
    fov_y_deg: f32,
    size: [u32; 2],
}

#[derive(Serialize)]
struct SunRecord {
    direction: [f32; 3],
    illuminance_lux: f32,
}

#[derive(Serialize)]
struct RingRecord {
    ring: u32,
    cell_size_m: f32,
    slots: u32,
    particles: usize,
}

#[derive(Serialize)]
struct Export<'a> {
    /// World frame: metres, x east, y up, z south; the planet's centre at (0, -R, 0).
    frame: &'static str,
    scene: &'a Scene,
    camera: CameraRecord,
    sun: SunRecord,
    /// Extinction per metre of density 1 (clouds.extinction_per_m x clouds.density): the
    /// medium's extinction is this times the summed particle density.
    extinction_per_m: f32,
    rings: Vec<RingRecord>,
    visible: u32,
    particles: Vec<ParticleRecord>,
}

pub fn run(args: &SceneArgs, opts: &Options<'_>) -> anyhow::Result<()> {
    let (scene, size) = args.load()?;
    let needs_field = opts.particles.is_some() || opts.volume.is_some() || opts.top_view.is_some();
    if !needs_field && opts.stats.is_none() {
        bail!(
            "nothing to export: give --particles FILE.json, --volume FILE.vol, --top-view FILE.png and/or --stats FILE.json"
        );
    }
    if let Some(path) = opts.top_view {
        crate::output::ImageFormat::of(path, "--top-view", &[crate::output::ImageFormat::Png])?;
    }
    let outputs: Vec<(&str, &std::path::Path)> = [
        ("--particles", opts.particles),
        ("--volume", opts.volume),
        ("--top-view", opts.top_view),
        ("--stats", opts.stats),
    ]
    .into_iter()
    .filter_map(|(o, p)| Some((o, p?)))
    .collect();
    crate::output::check_outputs(&outputs)?;
    if let Some(path) = opts.stats {
        write_statistics(&scene, opts.stats_columns as usize, path)?;
        if !needs_field {
            return Ok(());
        }
    }
    let ctx = cumulus::gpu::GpuContext::new()?;
    let (particles, visible, params) =
        cumulus::field::generate_frame(&ctx, &scene, size).context("generating the cloud field failed")?;
    let l = params.lattice;
    let rings: Vec<RingRecord> = (0..l.rings)
        .map(|ring| RingRecord {
            ring,
            cell_size_m: l.step(ring),
            slots: l.cells_in_ring(ring) * l.layers,
            particles: particles.iter().filter(|p| Lattice::unpack_id(p.id).0 == ring).count(),
        })
        .collect();
    for r in &rings {
        eprintln!("ring {}: cell {:.0} m, {} of {} slots", r.ring, r.cell_size_m, r.particles, r.slots);
    }
    eprintln!("{} particles ({visible} in view) on {}", particles.len(), ctx.info.name);
    let extinction = scene.clouds.extinction_per_m * scene.clouds.density;
    if let Some(path) = opts.particles {
        let cam = &scene.camera;
        let export = Export {
            frame: "metres; x east, y up, z south; planet centre at (0, -planet_radius_m, 0)",
            scene: &scene,
            camera: CameraRecord {
                position: params.eye.to_array(),
                forward: cam.forward().to_array(),
                fov_y_deg: cam.fov_y_deg,
                size,
            },
            sun: SunRecord { direction: scene.sun.direction().to_array(), illuminance_lux: scene.sun.illuminance_lux },
            extinction_per_m: extinction,
            rings,
            visible,
            particles: particles.iter().map(record).collect(),
        };
        let json = serde_json::to_vec_pretty(&export)?;
        crate::output::write_bytes(path, &json)?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = opts.volume {
        let bounds = match opts.bounds {
            Some(b) => Bounds { min: Vec3::new(b[0], b[1], b[2]), max: Vec3::new(b[3], b[4], b[5]) },
            None => bail!("--volume needs --box x0,y0,z0,x1,y1,z1 (metres, world frame)"),
        };
        let extent = bounds.max - bounds.min;
        if extent.min_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            bail!("--box {:?}: each max must exceed its min", opts.bounds.unwrap_or_default());
        }
        // `res` voxels along the longest side, cubic voxels.
        let voxel = extent.max_element() / opts.res as f32;
        let res = (extent / voxel).round().max(Vec3::ONE).to_array().map(|n| n as u32);
        let voxels: u64 = res.iter().map(|&n| u64::from(n)).product();
        if voxels > MAX_VOXELS {
            bail!(
                "--res {} over this box gives {}x{}x{} = {voxels} voxels; at most {MAX_VOXELS} allowed",
                opts.res,
                res[0],
                res[1],
                res[2]
            );
        }
        let noise = NoiseVolume::new(scene.clouds.seed);
        let values = voxelise(&particles, scene.clouds.density_model, &noise, bounds, res);
        crate::output::write_bytes(path, &encode_mitsuba_vol(&values, res, bounds))?;
        eprintln!(
            "wrote {} ({}x{}x{} voxels of {voxel:.1} m; extinction = {extinction} /m x value)",
            path.display(),
            res[0],
            res[1],
            res[2]
        );
    }
    if let Some(path) = opts.top_view {
        let n = opts.top_view_size;
        let width = opts.top_view_extent.unwrap_or(2.0 * l.reach());
        let pixels = top_view(&particles, &params, extinction, n, width);
        crate::output::write_png(path, [n, n], &pixels)?;
        eprintln!("wrote {} (top view, {:.1} km across)", path.display(), width / 1000.0);
    }
    Ok(())
}

/// `--stats`: measure the field (CPU, every particle over the innermost ring), print the figures
/// and write them with the spectrum as JSON.
fn write_statistics(scene: &Scene, columns: usize, path: &Path) -> anyhow::Result<()> {
    let stats = FieldStatistics::of_scene(scene, columns).context("measuring the cloud field failed")?;
    let show = |v: Option<f32>| v.map_or_else(|| "n/a".to_owned(), |v| format!("{v:.2}"));
    eprintln!(
        "field statistics over {:.1} km ({} columns of {:.1} m, {} particles):",
        stats.extent_m / 1000.0,
        stats.columns,
        stats.extent_m / stats.columns as f32,
        stats.particles
    );
    eprintln!("  optical-depth spectrum slope,   50-400 m: {}", show(stats.small_scale_slope));
    eprintln!("  optical-depth spectrum slope, 1.5-6 km:   {}", show(stats.large_scale_slope));
    eprintln!(
        "  area-perimeter dimension (tau > 1):       {} over {} clouds",
        show(stats.area_perimeter_dimension),
        stats.clouds_counted
    );
    eprintln!("  cover (tau > 1) {:.3}, mean tau {:.2}", stats.cover, stats.mean_tau);
    crate::output::write_bytes(path, &serde_json::to_vec_pretty(&stats)?)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

fn record(p: &Particle) -> ParticleRecord {
    let (ring, _, _, layer) = Lattice::unpack_id(p.id);
    ParticleRecord {
        id: p.id,
        ring,
        layer,
        center: p.center,
        semi_axes: p.semi_axes,
        rotation: p.rotation,
        density: p.density,
        morph: p.morph,
        visible: p.flags & cumulus_core::field::generate::FLAG_VISIBLE != 0,
    }
}

/// Looking straight down on a `width`-metre square of the field centred on the camera (north up): each pixel shows 1 − exp(−τ), τ the
/// vertical optical depth through the particles taken as uniform ellipsoids (white cloud over a
/// dark ground); particles in the camera's view are tinted warm, shadow-only ones cool.
fn top_view(particles: &[Particle], params: &FieldParams, extinction: f32, n: u32, width: f32) -> Vec<[u8; 4]> {
    let origin = params.camera_ground - glam::Vec2::splat(0.5 * width);
    let pixel = width / n as f32;
    let mut depth = vec![[0.0f32; 2]; (n * n) as usize];
    for p in particles {
        let (c, a, b) = (Vec3::from(p.center), p.semi_axes[0], p.semi_axes[1]);
        let slot = usize::from(p.flags & 1 == 0);
        let to_px = |v: f32, o: f32| (v - o) / pixel;
        let (x0, x1) =
            (to_px(c.x - a, origin.x).floor().max(0.0) as u32, to_px(c.x + a, origin.x).ceil().min(n as f32) as u32);
        let (y0, y1) =
            (to_px(c.z - a, origin.y).floor().max(0.0) as u32, to_px(c.z + a, origin.y).ceil().min(n as f32) as u32);
        for y in y0..y1 {
            for x in x0..x1 {
                let g = origin + (glam::Vec2::new(x as f32, y as f32) + 0.5) * pixel;
                let r2 = (g - glam::Vec2::new(c.x, c.z)).length_squared() / (a * a);
                if r2 < 1.0 {
                    depth[(x + n * y) as usize][slot] += 2.0 * b * (1.0 - r2).sqrt() * p.density * p.morph * extinction;
                }
            }
        }
    }
    depth
        .iter()
        .map(|&[seen, shadow]| {
            let (s, h) = (1.0 - (-seen).exp(), 1.0 - (-shadow).exp());
            let cover = 1.0 - (1.0 - s) * (1.0 - h);
            let tint = if cover > 0.0 { s / (s + h).max(1e-6) } else { 0.5 };
            let ground = [30.0, 45.0, 35.0];
            let cloud = [235.0 + 20.0 * tint, 235.0, 255.0 - 20.0 * tint];
            let mix = |k: usize| (ground[k] + (cloud[k].min(255.0) - ground[k]) * cover).round() as u8;
            [mix(0), mix(1), mix(2), 255]
        })
        .collect()
}

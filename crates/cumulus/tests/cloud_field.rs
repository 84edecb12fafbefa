//! The cloud field on the GPU against the lattice formula and its CPU twin; determinism; smooth
//! animation and camera motion.

mod common;

use cumulus::field::CloudField;
use cumulus::gpu::{GpuContext, Timer};
use cumulus_core::Scene;
use cumulus_core::field::{CoverageMaps, FieldParams, Lattice, Particle};
use cumulus_core::noise::NoiseVolume;
use glam::{Vec2, Vec3};

/// A small lattice: 3 rings of 24 + 8 cells, 2 layers.
fn scene(extra: &[&str]) -> Scene {
    let mut sets: Vec<String> = [
        "clouds.rings=3",
        "clouds.cells_per_ring=24",
        "clouds.layers=2",
        "clouds.cell_size_m=250",
        "clouds.coverage=0.6",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    sets.extend(extra.iter().map(|s| (*s).to_owned()));
    Scene::parse("", "test", &sets).expect("valid scene")
}

fn generate_gpu(ctx: &GpuContext, scene: &Scene, params: &FieldParams) -> (Vec<Particle>, u32) {
    let maps = CoverageMaps::new(&scene.clouds).expect("maps");
    let field = CloudField::new(&ctx.device, &ctx.queue, &scene.clouds, &maps).expect("field");
    field.prepare(&ctx.queue, params);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    field.encode(&mut encoder, &mut Timer::disabled());
    ctx.queue.submit([encoder.finish()]);
    field.read_particles(&ctx.device, &ctx.queue).expect("readback")
}

fn generate_cpu(scene: &Scene, params: &FieldParams) -> Vec<Particle> {
    let maps = CoverageMaps::new(&scene.clouds).expect("maps");
    params.generate(&maps, &NoiseVolume::new(scene.clouds.seed))
}

fn params(scene: &Scene, keep_all: bool) -> FieldParams {
    let mut p = FieldParams::new(scene, 16.0 / 9.0);
    p.keep_all = keep_all;
    p
}

fn close(a: &[f32], b: &[f32], tolerance: f32) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tolerance * (1.0 + x.abs().max(y.abs())))
}

fn assert_particles_match(gpu: &[Particle], cpu: &[Particle]) {
    assert_eq!(gpu.len(), cpu.len());
    for (g, c) in gpu.iter().zip(cpu) {
        assert_eq!(g.id, c.id);
        assert!(close(&g.center, &c.center, 1e-5), "centre {g:?} vs {c:?}");
        assert!(close(&[g.density, g.morph], &[c.density, c.morph], 1e-4), "density/morph {g:?} vs {c:?}");
        assert!(close(&g.semi_axes, &c.semi_axes, 1e-4), "axes {g:?} vs {c:?}");
        // q and -q are the same rotation.
        let dot: f32 = g.rotation.iter().zip(&c.rotation).map(|(a, b)| a * b).sum();
        assert!(dot.abs() > 1.0 - 1e-5, "rotation {g:?} vs {c:?}");
        assert_eq!(g.flags, c.flags, "flags of {}", g.id);
    }
}

#[test]
fn every_slot_of_every_ring_is_generated_once() {
    let Some(ctx) = common::context() else { return };
    let scene = scene(&[]);
    let p = params(&scene, true);
    let (gpu, _) = generate_gpu(&ctx, &scene, &p);
    let l = p.lattice;
    assert_eq!(gpu.len() as u32, l.slots());
    for ring in 0..l.rings {
        let in_ring = gpu.iter().filter(|q| Lattice::unpack_id(q.id).0 == ring).count() as u32;
        assert_eq!(in_ring, l.cells_in_ring(ring) * l.layers, "ring {ring}");
    }
    let mut ids: Vec<u32> = gpu.iter().map(|q| q.id).collect();
    ids.dedup();
    assert_eq!(ids.len(), gpu.len(), "ids are unique");
}

#[test]
fn gpu_generation_equals_its_cpu_twin() {
    let Some(ctx) = common::context() else { return };
    for extra in [&[][..], &["clouds.time_s=1234.5", "camera.position_m=[1830, 900, -770]", "camera.yaw_deg=140"][..]] {
        let scene = scene(extra);
        let all = params(&scene, true);
        assert_particles_match(&generate_gpu(&ctx, &scene, &all).0, &generate_cpu(&scene, &all));
        // With culling, decisions right at a threshold may differ by rounding: allow one in 500.
        let culled = params(&scene, false);
        let (gpu, visible) = generate_gpu(&ctx, &scene, &culled);
        let cpu = generate_cpu(&scene, &culled);
        assert!(!cpu.is_empty() && cpu.len() < all.lattice.slots() as usize, "culling keeps some: {}", cpu.len());
        let common: Vec<(&Particle, &Particle)> =
            gpu.iter().filter_map(|g| cpu.iter().find(|c| c.id == g.id).map(|c| (g, c))).collect();
        assert!(
            gpu.len().abs_diff(common.len()) + cpu.len().abs_diff(common.len()) <= cpu.len() / 500,
            "{} GPU, {} CPU, {} common",
            gpu.len(),
            cpu.len(),
            common.len()
        );
        let (g, c): (Vec<Particle>, Vec<Particle>) = common.into_iter().map(|(g, c)| (*g, *c)).unzip();
        assert_particles_match(&g, &c);
        assert_eq!(visible as usize, gpu.iter().filter(|q| q.flags & 1 != 0).count());
    }
}

/// A weather map whose green channel is the cloud height: generation on the GPU matches its CPU
/// twin, and where the height is 0 no column grows past one layer while where it is 1 columns
/// fill the layer.
#[test]
fn a_weather_map_height_caps_the_columns_on_gpu_and_cpu() {
    let Some(ctx) = common::context() else { return };
    // Two texels 10 km apart on a 20 km repeat: the height falls to 0 at x = 5 km (mod 20) and
    // rises to 1 at x = 15 km, bilinear in between; the cover is 0.8 x 2 x 0.6, clamped to 1.
    let img = image::RgbImage::from_fn(2, 1, |x, _| image::Rgb([204, if x == 0 { 0 } else { 255 }, 0]));
    let path = std::env::temp_dir().join(format!("cumulus-height-map-{}.png", std::process::id()));
    img.save(&path).unwrap();
    let map = format!("clouds.weather_map=\"{}\"", path.display());
    let scene = scene(&[&map, "clouds.weather_map_extent_m=20000", "clouds.weather_map_height=true"]);
    let all = params(&scene, true);
    assert_particles_match(&generate_gpu(&ctx, &scene, &all).0, &generate_cpu(&scene, &all));

    let culled = params(&scene, false);
    let cpu = generate_cpu(&scene, &culled);
    let (gpu, _) = generate_gpu(&ctx, &scene, &culled);
    // Upper-layer particles by where the height is: near 0 (within 2 km of x = 5 km) or near 1.
    let upper_near = |particles: &[Particle], x0: f32| {
        particles
            .iter()
            .filter(|q| Lattice::unpack_id(q.id).3 > 0)
            .filter(|q| ((q.center[0] - x0).rem_euclid(20_000.0) + 2_000.0).rem_euclid(20_000.0) < 4_000.0)
            .count()
    };
    for (name, particles) in [("CPU", &cpu), ("GPU", &gpu)] {
        let (flat, tall) = (upper_near(particles, 5_000.0), upper_near(particles, 15_000.0));
        println!("{name}: upper-layer particles where the height is 0: {flat}, where it is 1: {tall}");
        assert_eq!(flat, 0, "{name}: columns grew past one layer where the map's height is 0");
        assert!(tall > 20, "{name}: too few upper-layer particles where the height is 1: {tall}");
    }
    let _ = std::fs::remove_file(&path);
}

#[test]
fn generation_is_deterministic_for_a_seed() {
    let Some(ctx) = common::context() else { return };
    let a = scene(&["clouds.seed=11"]);
    let p = params(&a, false);
    let first = generate_gpu(&ctx, &a, &p).0;
    assert_eq!(first, generate_gpu(&ctx, &a, &p).0);
    let b = scene(&["clouds.seed=12"]);
    assert_ne!(first, generate_gpu(&ctx, &b, &params(&b, false)).0);
}

/// Particles of the same world cell (ring, layer and cell centre), for matching across frames.
fn by_cell(
    particles: &[Particle],
    lattice: &Lattice,
    camera: Vec2,
) -> std::collections::HashMap<(u32, u32, i32, i32), Particle> {
    particles
        .iter()
        .map(|q| {
            let (ring, i, j, layer) = Lattice::unpack_id(q.id);
            let cell = lattice.cell(ring, i, j, camera);
            ((ring, layer, cell.x, cell.y), *q)
        })
        .collect()
}

#[test]
fn camera_motion_within_a_cell_changes_only_morph_weights() {
    let Some(ctx) = common::context() else { return };
    let s0 = scene(&["camera.position_m=[0, 900, 0]"]);
    // 0.8 cells of ring 0 diagonally: ring 0 snaps, coarser rings may or may not.
    let s1 = scene(&["camera.position_m=[200, 900, -200]"]);
    let (p0, p1) = (params(&s0, true), params(&s1, true));
    let a = by_cell(&generate_gpu(&ctx, &s0, &p0).0, &p0.lattice, p0.camera_ground);
    let b = by_cell(&generate_gpu(&ctx, &s1, &p1).0, &p1.lattice, p1.camera_ground);
    let mut shared = 0;
    let mut morph_changed = 0;
    for (key, x) in &a {
        let Some(y) = b.get(key) else { continue };
        shared += 1;
        assert!(
            close(&x.center, &y.center, 1e-6)
                && close(&x.semi_axes, &y.semi_axes, 1e-6)
                && x.density == y.density
                && x.rotation == y.rotation,
            "{x:?} vs {y:?}"
        );
        if x.morph != y.morph {
            morph_changed += 1;
        }
        // The morph weight moves by at most the camera's Chebyshev step over the fade width.
        let ring = key.0;
        let bound = 2.0 * 200.0 / (3.0 * p0.lattice.step(ring));
        assert!((x.morph - y.morph).abs() <= bound + 1e-5, "ring {ring}: {} -> {}", x.morph, y.morph);
    }
    assert!(shared > a.len() * 9 / 10, "{shared} of {}", a.len());
    assert!(morph_changed > 0);
    // A cell only one frame has must weigh (almost) nothing there: nothing pops in or out.
    for (key, x) in a.iter().filter(|(k, _)| !b.contains_key(k)) {
        assert!(x.morph < 1e-5, "{key:?} leaves with morph {}", x.morph);
    }
    for (key, y) in b.iter().filter(|(k, _)| !a.contains_key(k)) {
        assert!(y.morph < 1e-5, "{key:?} arrives with morph {}", y.morph);
    }
}

#[test]
fn sizes_and_densities_change_smoothly_with_time() {
    let Some(ctx) = common::context() else { return };
    let at = |t: f32| {
        let s = scene(&[&format!("clouds.time_s={t}"), "clouds.wind_speed_mps=15", "clouds.evolution_speed=3"]);
        let p = params(&s, true);
        generate_gpu(&ctx, &s, &p).0
    };
    let base = at(500.0);
    // Largest change of any particle's density and (relative) size over dt, among the particles a
    // frame has (morph weight above 0: the others are slots outside their ring, which generation
    // drops, kept here by `keep_all`).
    let change = |dt: f32| {
        let later = at(500.0 + dt);
        base.iter().zip(&later).filter(|(x, _)| x.morph > 0.0).fold((0.0f32, 0.0f32), |(d, s), (x, y)| {
            assert_eq!(x.id, y.id);
            (d.max((x.density - y.density).abs()), s.max((x.semi_axes[0] - y.semi_axes[0]).abs() / x.semi_axes[0]))
        })
    };
    let (d_small, s_small) = change(0.02);
    let (d_large, s_large) = change(0.2);
    // Something moves, and a ten times shorter step moves things about ten times less: a bounded
    // derivative (a jump would show the same change at any step). At 15 m/s the edge of a cloud
    // crosses a particle in a few seconds, so 0.02 s changes it by a few thousandths.
    assert!(d_large > 0.0 && s_large > 0.0, "the clouds evolve");
    assert!(d_small < 0.02 && s_small < 0.02, "0.02 s changes density by {d_small}, size by {s_small}");
    assert!(
        d_small <= 0.2 * d_large + 1e-4 && s_small <= 0.2 * s_large + 1e-4,
        "0.02 s: {d_small}, {s_small}; 0.2 s: {d_large}, {s_large}"
    );
}

#[test]
fn culling_keeps_shadow_casters_above_the_view() {
    let Some(ctx) = common::context() else { return };
    // Looking down from below the clouds: the particles overhead are outside the frustum but
    // shadow the ground in view.
    let s = scene(&["camera.position_m=[0, 300, 0]", "camera.pitch_deg=3", "sun.elevation_deg=60"]);
    let p = params(&s, false);
    let (particles, visible) = generate_gpu(&ctx, &s, &p);
    let casters = particles.len() as u32 - visible;
    assert!(visible > 0 && casters > 0, "{visible} visible, {casters} shadow casters");
    for q in &particles {
        let c = Vec3::from(q.center);
        let v = p.frustum.meets_sphere(c, q.radius());
        assert_eq!(v, q.flags & 1 != 0);
        assert!(v || p.frustum.meets_swept_sphere(c, q.radius(), p.toward_sun, p.shadow_reach));
    }
}

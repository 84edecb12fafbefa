//! The tile rasterizer on hand-made particle sets.

mod common;

use cumulus::Renderer;
use cumulus::gpu::{GpuContext, Timer};
use cumulus_core::Scene;
use cumulus_core::field::Particle;
use glam::Vec3;

const SIZE: [u32; 2] = [96, 64];

fn scene(extra: &[&str]) -> Scene {
    let mut sets: Vec<String> = [
        "clouds.lut_quality=low",
        "render.cloud_scale=1",
        "clouds.rings=1",
        "clouds.cells_per_ring=16",
        "camera.position_m=[0, 300, 0]",
        "camera.pitch_deg=10",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    sets.extend(extra.iter().map(|s| (*s).to_owned()));
    Scene::parse("", "test", &sets).unwrap()
}

fn sphere(c: Vec3, r: f32, density: f32) -> Particle {
    Particle::sphere(c, r, density)
}

/// A 350 m sphere 2.5 km ahead of the test camera (moved by `offset`).
fn sphere_ahead(offset: Vec3, density: f32) -> Particle {
    let eye = Vec3::new(0.0, 300.0, 0.0);
    sphere(eye + scene(&[]).camera.forward() * 2500.0 + offset, 350.0, density)
}

/// Cloud radiance + transmittance per pixel.
fn render(ctx: &GpuContext, scene: &Scene, particles: &[Particle]) -> Vec<[f32; 4]> {
    let mut r = Renderer::new(&ctx.device);
    r.prepare_with_particles(&ctx.device, &ctx.queue, scene, SIZE, &mut common::luts(), particles).unwrap();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    r.render(&mut encoder, &mut Timer::disabled());
    ctx.queue.submit([encoder.finish()]);
    let (cloud, _) = r.cloud_targets().unwrap();
    cumulus::gpu::read_texture_rgba16f(&ctx.device, &ctx.queue, cloud).unwrap()
}

#[test]
fn one_particle_in_view_is_opaque_at_its_centre_and_lit() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&[]);
    // 3 km ahead, on the view axis.
    let forward = s.camera.forward();
    let eye = Vec3::new(0.0, 300.0, 0.0);
    let p = sphere(eye + forward * 3000.0, 300.0, 1.0);
    let img = render(&ctx, &s, &[p]);
    let centre = img[(SIZE[1] / 2 * SIZE[0] + SIZE[0] / 2) as usize];
    let corner = img[0];
    eprintln!("centre {centre:?}, corner {corner:?}");
    assert_eq!(corner, [0.0, 0.0, 0.0, 1.0], "nothing at the corner");
    assert!(centre[3] < 0.05, "a 600 m sphere of extinction 0.07/m is opaque: T = {}", centre[3]);
    assert!(centre[..3].iter().all(|c| c.is_finite() && *c > 0.0));
}

#[test]
fn one_isolated_particle_is_the_same_in_volume_and_alpha_modes() {
    let Some(ctx) = common::context() else { return };
    let p = sphere_ahead(Vec3::new(150.0, 80.0, 0.0), 0.7);
    let volume = render(&ctx, &scene(&["render.mode=\"volume\""]), &[p]);
    let alpha = render(&ctx, &scene(&["render.mode=\"alpha\""]), &[p]);
    let covered = volume.iter().filter(|v| v[3] < 1.0).count();
    assert!(covered > 100, "the particle covers {covered} pixels");
    for (v, a) in volume.iter().zip(&alpha) {
        for k in 0..4 {
            assert!((v[k] - a[k]).abs() <= 1e-4 * (1.0 + v[k].abs()), "volume {v:?} vs alpha {a:?}");
        }
    }
}

#[test]
fn a_camera_inside_a_cloud_sees_no_holes_nan_or_inf() {
    let Some(ctx) = common::context() else { return };
    // The eye inside a big particle, with more around it: every pixel looks through cloud.
    let eye = Vec3::new(0.0, 300.0, 0.0);
    let mut particles = vec![sphere(eye + Vec3::new(20.0, 10.0, -30.0), 400.0, 1.0)];
    for k in 0..8 {
        let a = k as f32 * std::f32::consts::TAU / 8.0;
        particles.push(sphere(eye + Vec3::new(500.0 * a.cos(), 100.0, 500.0 * a.sin()), 250.0, 0.8));
    }
    for mode in ["\"volume\"", "\"alpha\""] {
        let img = render(&ctx, &scene(&[&format!("render.mode={mode}")]), &particles);
        for px in &img {
            assert!(px.iter().all(|c| c.is_finite() && *c >= 0.0), "{mode}: {px:?}");
            assert!(px[3] < 0.5, "{mode}: a hole: transmittance {}", px[3]);
        }
    }
}

#[test]
fn the_ray_march_converges_to_the_lut_transmittance_of_a_particle() {
    let Some(ctx) = common::context() else { return };
    let p = sphere_ahead(Vec3::ZERO, 0.3);
    // The falloff model, which the LUT holds to 0.003 in mean density: this checks the march.
    // The billowed model's billows are finer than the LUT's texels (mean 0.049; 0.063 here).
    let model = "clouds.density_model=\"falloff_noise\"";
    let volume = render(&ctx, &scene(&["render.mode=\"volume\"", model]), &[p]);
    let error = |steps: u32| {
        let marched = render(
            &ctx,
            &scene(&[
                "render.mode=\"raymarch\"",
                &format!("render.raymarch_steps={steps}"),
                "render.shadow_steps=2",
                model,
            ]),
            &[p],
        );
        let (mut sum, mut n) = (0.0f64, 0);
        for (v, m) in volume.iter().zip(&marched) {
            if v[3] < 0.999 || m[3] < 0.999 {
                sum += f64::from((v[3] - m[3]).abs());
                n += 1;
            }
        }
        (sum / f64::from(n.max(1)), n)
    };
    let (coarse, n) = error(4);
    let (fine, _) = error(256);
    eprintln!("mean |T_volume - T_raymarch| over {n} pixels: {coarse:.4} at 4 steps, {fine:.4} at 256");
    assert!(n > 100);
    // The LUT's chord-mean density against midpoint integration of the same noisy particle.
    assert!(fine < 0.01, "{fine}");
    assert!(fine < coarse);
}

#[test]
fn ray_march_octaves_add_attenuated_scattering_and_keep_the_transmittance() {
    let Some(ctx) = common::context() else { return };
    let p = sphere_ahead(Vec3::ZERO, 0.6);
    let march = |octaves: u32| {
        let keys =
            ["render.mode=\"raymarch\"", "render.raymarch_steps=64", &format!("render.raymarch_octaves={octaves}")];
        render(&ctx, &scene(&keys), &[p])
    };
    let (single, three) = (march(1), march(3));
    let (mut gain, mut n) = (0.0f64, 0);
    for (a, b) in single.iter().zip(&three) {
        assert_eq!(a[3], b[3], "the octaves change what is scattered, not the extinction");
        if a[3] < 0.9 {
            assert!(b[1] >= a[1], "an octave added light: {} < {}", b[1], a[1]);
            gain += f64::from(b[1] / a[1].max(1e-6));
            n += 1;
        }
    }
    let gain = gain / f64::from(n.max(1));
    eprintln!("three octaves over single scattering: {gain:.3} on {n} pixels");
    assert!(n > 100);
    // Octaves 2 and 3 add at most 0.5 + 0.25 of a single-scattering term each, with flatter
    // lobes (so more where the droplets' peak points away), and the sky light is unchanged.
    assert!(gain > 1.05 && gain < 4.0, "{gain}");
}

/// A tile list longer than one slice of the tile pass (`raster::slice_particles`: 2,048 on the
/// software GPU) is walked slice after slice, each blending behind what the earlier ones left:
/// n identical faint particles in one place have n times one's optical depth, so 3,000 of them
/// (two slices here) have twice the optical depth of 1,500 (one slice). Skipping the second
/// slice would give 2,048 / 1,500 of it.
#[test]
fn a_tile_list_longer_than_a_slice_blends_every_particle() {
    let Some(ctx) = common::context() else { return };
    // A lattice with slots for 3,000 particles.
    let s = scene(&["clouds.cells_per_ring=32"]);
    let eye = Vec3::new(0.0, 300.0, 0.0);
    let p = sphere(eye + s.camera.forward() * 2500.0, 60.0, 2.5e-4);
    let half = render(&ctx, &s, &vec![p; 1500]);
    let full = render(&ctx, &s, &vec![p; 3000]);
    let (i, _) = half.iter().enumerate().min_by(|a, b| a.1[3].total_cmp(&b.1[3])).unwrap();
    let (t_half, t_full) = (half[i][3], full[i][3]);
    let ratio = t_full.ln() / t_half.ln();
    eprintln!("pixel {i}: T = {t_half} (1,500 particles), {t_full} (3,000): optical depth ratio {ratio}");
    assert!(t_half < 0.7 && t_full > 0.02, "the test's optical depths: T {t_half}, {t_full}");
    assert!((ratio - 2.0).abs() < 0.02, "3,000 particles have {ratio} times the optical depth of 1,500");
}

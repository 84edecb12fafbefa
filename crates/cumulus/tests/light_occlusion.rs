//! Light occlusion by light-space tiling against brute-force CPU ray casting through the same
//! particles (every particle, no tiles): per-particle optical depths along the sun's ray and the
//! light-space optical-depth map.

mod common;

use cumulus::field::CloudField;
use cumulus::gpu::{GpuContext, Timer};
use cumulus::light::{LightOcclusion, LightSettings, light_basis};
use cumulus_core::Scene;
use cumulus_core::field::occlusion::{
    MIN_TRANSMITTANCE, optical_depth_toward_sun, particle_sun_optical_depth, unpack_near,
};
use cumulus_core::field::{CoverageMaps, Particle};
use cumulus_core::rng::SplitMix64;
use glam::{Quat, Vec3};

/// Extinction per unit density of the tests' particles.
const SIGMA: f32 = 0.02;
/// Distance over which diffused light is exchanged along the sun's ray (the layer's thickness).
const DIFFUSION_LENGTH_M: f32 = 1000.0;
/// Mean cosine of the phase function (how far the walks go: diffused light outlasts the beam).
const MEAN_COSINE: f32 = 0.86;

/// `n` random ellipsoids in a 4 km x 1 km x 4 km box at cloud altitude.
fn random_field(n: usize, seed: u64) -> Vec<Particle> {
    let mut rng = SplitMix64(seed);
    (0..n)
        .map(|i| {
            let c = Vec3::new(
                4000.0 * rng.next_f32() - 2000.0,
                1500.0 + 1000.0 * rng.next_f32(),
                4000.0 * rng.next_f32() - 2000.0,
            );
            let a = 80.0 + 220.0 * rng.next_f32();
            Particle {
                center: c.to_array(),
                density: 0.3 + 0.7 * rng.next_f32(),
                semi_axes: [a, a * (0.5 + 0.5 * rng.next_f32()), a * (0.7 + 0.3 * rng.next_f32())],
                morph: 0.5 + 0.5 * rng.next_f32(),
                rotation: Quat::from_rotation_y(std::f32::consts::TAU * rng.next_f32()).to_array(),
                id: i as u32,
                flags: 1,
                sun_optical_depth: [0.0; 2],
            }
        })
        .collect()
}

/// A field with room for `particles`, loaded with them, and its light view, run once.
fn run(
    ctx: &GpuContext,
    particles: &[Particle],
    toward_sun: Vec3,
    settings: LightSettings,
) -> (CloudField, LightOcclusion) {
    let (field, light) = run_with_capacity(ctx, particles, toward_sun, settings, 1 << 16);
    assert!(light.bins.needed(&ctx.device, &ctx.queue).unwrap() <= light.bins.capacity);
    (field, light)
}

fn run_with_capacity(
    ctx: &GpuContext,
    particles: &[Particle],
    toward_sun: Vec3,
    settings: LightSettings,
    capacity: u32,
) -> (CloudField, LightOcclusion) {
    let scene = Scene::parse(
        "",
        "test",
        &["clouds.rings=1".into(), "clouds.cells_per_ring=32".into(), "clouds.layers=2".into()],
    )
    .unwrap();
    let maps = CoverageMaps::new(&scene.clouds).unwrap();
    let field = CloudField::new(&ctx.device, &ctx.queue, &scene.clouds, &maps).unwrap();
    field.load(&ctx.queue, particles).unwrap();
    let light = LightOcclusion::new(&ctx.device, &ctx.queue, &field, settings, capacity).unwrap();
    let max_radius = particles.iter().map(Particle::radius).fold(0.0, f32::max);
    light.prepare(&ctx.queue, toward_sun, SIGMA, max_radius, MEAN_COSINE, DIFFUSION_LENGTH_M, true);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    light.encode(&mut encoder, &mut Timer::disabled(), &field);
    ctx.queue.submit([encoder.finish()]);
    (field, light)
}

fn read_particles(ctx: &GpuContext, field: &CloudField) -> Vec<Particle> {
    field.read_particles(&ctx.device, &ctx.queue).unwrap().0
}

/// Whether the walk toward the sun measures `tau` in full: it stops once even diffused light
/// (1 / (1 + 3/4 (1 - g) tau)) is below the cutoff.
fn walked_in_full(tau: f32) -> bool {
    1.0 / (1.0 + 0.75 * (1.0 - MEAN_COSINE) * tau) >= MIN_TRANSMITTANCE
}

/// The walk away from the sun stops once (1 - g) tau is past this (light_occlusion.wgsl).
const DEEP_BELOW: f32 = 50.0;

#[test]
fn particle_optical_depths_match_brute_force_ray_casting() {
    let Some(ctx) = common::context() else { return };
    let (mut worst, mut sum, mut count, mut below_seen) = (0.0f32, 0.0f64, 0, 0);
    for (seed, sun) in [(1, Vec3::new(0.3, 0.8, 0.2)), (2, Vec3::new(-0.6, 0.35, 0.4)), (3, Vec3::Y)] {
        let toward_sun = sun.normalize();
        let particles = random_field(400, seed);
        let (field, _) = run(&ctx, &particles, toward_sun, LightSettings { tiles: 64, map_size: 64 });
        let gpu = read_particles(&ctx, &field);
        for (i, p) in particles.iter().enumerate() {
            let g = gpu.iter().find(|q| q.id == p.id).unwrap().sun_optical_depth;
            let [above_near, below_near] = unpack_near(g[1]);
            let [above, c_above_near, c_below_near] =
                particle_sun_optical_depth(&particles, i, toward_sun, SIGMA, DIFFUSION_LENGTH_M);
            // Relative to the depth, with a floor where it is small; the near depths are f16
            // (relative precision 2^-11) on the GPU.
            let error = |g: f32, c: f32| (g - c).abs() / c.max(1.0);
            if walked_in_full(above) {
                let e = error(g[0], above).max(error(above_near, c_above_near) - 1e-3);
                worst = worst.max(e);
                sum += f64::from(e);
                count += 1;
            } else {
                assert!(!walked_in_full(g[0] * 1.001), "particle {i}: GPU {g:?}, CPU {above}");
            }
            if (1.0 - MEAN_COSINE) * c_below_near <= DEEP_BELOW {
                worst = worst.max(error(below_near, c_below_near) - 1e-3);
                below_seen += usize::from(c_below_near > 0.0);
            } else {
                assert!(
                    (1.0 - MEAN_COSINE) * below_near > 0.99 * DEEP_BELOW,
                    "particle {i}: GPU {below_near}, CPU {c_below_near}"
                );
            }
        }
    }
    eprintln!(
        "optical depths vs brute force: mean relative error {:.2e}, max {:.2e} over {count} particles ({below_seen} with cloud below)",
        sum / f64::from(count),
        worst
    );
    assert!(count > 500 && below_seen > 300, "{count} {below_seen}");
    assert!(worst < 1e-3, "max relative error {worst}");
}

#[test]
fn an_unoccluded_particle_sees_the_sun_and_one_behind_a_dense_row_does_not() {
    let Some(ctx) = common::context() else { return };
    let sphere = |c: Vec3, r: f32, density: f32, id: u32| Particle { id, ..Particle::sphere(c, r, density) };
    // The sun straight up: a row of dense particles above particle 0, nothing above particle 1.
    let mut particles =
        vec![sphere(Vec3::new(0.0, 1500.0, 0.0), 100.0, 1.0, 0), sphere(Vec3::new(3000.0, 1500.0, 0.0), 100.0, 1.0, 1)];
    for k in 0..5 {
        particles.push(sphere(Vec3::new(0.0, 1800.0 + 250.0 * k as f32, 0.0), 120.0, 1.0, 2 + k));
    }
    let (field, _) = run(&ctx, &particles, Vec3::Y, LightSettings { tiles: 32, map_size: 32 });
    let gpu = read_particles(&ctx, &field);
    let tau = |id: u32| gpu.iter().find(|q| q.id == id).unwrap().sun_optical_depth;
    assert_eq!(tau(1), [0.0, 0.0], "nothing above or below particle 1");
    // 5 chords of 240 m at 0.02 per metre: optical depth 24 above particle 0, nothing below.
    assert!((tau(0)[0] - 24.0).abs() < 0.01 && unpack_near(tau(0)[1])[1] == 0.0, "{:?}", tau(0));
    assert_eq!(tau(6)[0], 0.0, "the top of the row sees the sun");
    // Under the top of the row: four chords of 240 m and particle 0's 200 m, nearness-weighted
    // over 1 km (the nearest chord counts almost whole, the farthest about half).
    let [above_near, below_near] = unpack_near(tau(6)[1]);
    assert!(
        above_near == 0.0 && below_near > 12.0 && below_near < 23.2,
        "the cloud under the top of the row: {:?}",
        tau(6)
    );
}

#[test]
fn the_map_matches_brute_force_ray_casting_at_random_texels() {
    let Some(ctx) = common::context() else { return };
    let toward_sun = Vec3::new(0.2, 0.9, -0.3).normalize();
    let particles = random_field(300, 9);
    let settings = LightSettings { tiles: 48, map_size: 96 };
    let (_, light) = run(&ctx, &particles, toward_sun, settings);
    let map: Vec<f32> = bytemuck::pod_collect_to_vec(
        &cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, &light.map).unwrap(),
    );
    let (lo, hi) = light.read_bounds(&ctx.device, &ctx.queue).unwrap();
    let (right, up) = light_basis(toward_sun);
    let mut rng = SplitMix64(5);
    let (mut worst, mut shadowed) = (0.0f32, 0);
    for _ in 0..300 {
        let (x, y) = ((rng.next_f32() * 96.0) as u32, (rng.next_f32() * 96.0) as u32);
        let uv = (glam::Vec2::new(x as f32, y as f32) + 0.5) / 96.0;
        let xy = lo.truncate() + (hi.truncate() - lo.truncate()) * uv;
        let origin = right * xy.x + up * xy.y + toward_sun * (hi.z + 1.0);
        let cpu = optical_depth_toward_sun(&particles, None, origin, -toward_sun, SIGMA);
        let gpu = map[(x + 96 * y) as usize];
        if cpu > 0.01 {
            shadowed += 1;
        }
        if walked_in_full(cpu) {
            worst = worst.max((gpu - cpu).abs() / cpu.max(1.0));
        } else {
            assert!(!walked_in_full(gpu * 1.001), "texel ({x}, {y}): GPU {gpu}, CPU {cpu}");
        }
    }
    eprintln!("optical-depth map vs brute force: max relative error {worst:.2e}; {shadowed} of 300 texels shadowed");
    assert!(shadowed > 30, "the field casts shadows: {shadowed}");
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn tile_ranges_hold_their_tiles_keys_sorted_from_the_sun() {
    let Some(ctx) = common::context() else { return };
    // With eight copies of one particle, their ids descending: keys that tie in every tile.
    let mut particles = random_field(200, 4);
    let copies: Vec<Particle> = (0..8).map(|k| Particle { id: 1100 - k, ..particles[0] }).collect();
    particles.extend(copies);
    let (_, light) =
        run(&ctx, &particles, Vec3::new(0.1, 0.7, 0.5).normalize(), LightSettings { tiles: 16, map_size: 16 });
    let bins = &light.bins;
    let n = bins.needed(&ctx.device, &ctx.queue).unwrap();
    let read = |b: &wgpu::Buffer, bytes: u64| -> Vec<u32> {
        bytemuck::pod_collect_to_vec(
            &cumulus::gpu::readback::read_buffer(&ctx.device, &ctx.queue, b, 0, bytes).unwrap(),
        )
    };
    let keys = read(&bins.keys, 4 * u64::from(n));
    let values = read(&bins.values, 4 * u64::from(n));
    let ranges = read(&bins.ranges, 8 * u64::from(bins.tiles));
    assert!(keys.windows(2).all(|w| w[0] <= w[1]), "keys sorted");
    let mut covered = 0;
    let mut particles_binned = vec![0; particles.len()];
    let mut ties = 0;
    for t in 0..bins.tiles {
        let (first, end) = (ranges[2 * t as usize], ranges[2 * t as usize + 1]);
        for k in first..end {
            assert_eq!(keys[k as usize] >> bins.depth_bits, t);
            particles_binned[values[k as usize] as usize] += 1;
        }
        // Equal keys (one tile, one depth) in the order of their particles' ids.
        for k in first..end.saturating_sub(1) {
            let (a, b) = (k as usize, k as usize + 1);
            if keys[a] == keys[b] {
                assert!(
                    particles[values[a] as usize].id < particles[values[b] as usize].id,
                    "tile {t}: a tie out of id order"
                );
            }
        }
        covered += end - first;
        ties += keys[first as usize..end as usize].windows(2).filter(|w| w[0] == w[1]).count();
    }
    assert!(ties >= 7, "the copies tie: {ties}");
    assert_eq!(covered, n, "every key is in its tile's range");
    assert!(particles_binned.iter().all(|&c| c > 0), "every particle is in some tile's list");
}

#[test]
fn an_overflowing_tile_list_is_reported_not_lost_silently() {
    let Some(ctx) = common::context() else { return };
    let particles = random_field(300, 6);
    let (_, light) = run_with_capacity(&ctx, &particles, Vec3::Y, LightSettings { tiles: 64, map_size: 16 }, 64);
    let needed = light.bins.needed(&ctx.device, &ctx.queue).unwrap();
    assert!(needed > 300 && needed > light.bins.capacity, "the count keeps what was needed: {needed}");
    // With that capacity, every key fits.
    let (_, grown) = run_with_capacity(&ctx, &particles, Vec3::Y, LightSettings { tiles: 64, map_size: 16 }, needed);
    assert_eq!(grown.bins.needed(&ctx.device, &ctx.queue).unwrap(), needed);
}

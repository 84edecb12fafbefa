//! The scattering LUTs of the homogeneous particle: energy balance and order convergence.

use cumulus::gpu::Timer;
use cumulus::lut::scattering::{ScatteringSettings, compute};
use cumulus_core::phase::PhaseFunction;
use cumulus_core::scene::LutQuality;

mod common;
use common::context;

/// Isotropic scattering at low resolution: every level whose series converged keeps its energy
/// within 2% (the design bar; measured 0.986..1.000 on lavapipe), thin levels converge within a
/// few orders, and levels cut at `max_orders` are closed by the tail to 1 exactly.
#[test]
fn isotropic_particle_conserves_energy() {
    let Some(ctx) = context() else { return };
    let settings = ScatteringSettings::for_quality(LutQuality::Low, PhaseFunction::henyey_greenstein(0.0));
    let mut timer = Timer::wall(&ctx.device, &ctx.queue);
    let lut = compute(&ctx.device, &ctx.queue, &settings, &mut timer, &mut |_, _| {}).unwrap();
    for l in &lut.levels {
        eprintln!(
            "tau {:7.3}: orders {:3} converged {} single {:.4} multiple {:.4} tail {:.4} transmitted {:.4} -> {:.4}",
            l.tau,
            l.orders,
            l.converged,
            l.single,
            l.multiple,
            l.tail,
            l.transmitted,
            l.energy_ratio()
        );
        assert!((l.energy_ratio() - 1.0).abs() < 0.02, "tau {}: energy ratio {}", l.tau, l.energy_ratio());
        if l.converged {
            assert_eq!(l.tail, 0.0);
        } else {
            assert!((l.energy_ratio() - 1.0).abs() < 1e-3, "the tail closes the balance");
        }
    }
    assert!(lut.levels[0].converged && lut.levels[0].orders < 16, "the thinnest level converges quickly");
    assert!(lut.data.iter().flatten().all(|v| v.is_finite() && *v >= 0.0));
}

/// The WebGPU-core fallback: without FLOAT32_FILTERABLE the volume tables are f16, whose rounding
/// compounds over the orders; it must still work and stay near the balance (measured within 1.5%
/// on lavapipe at low quality).
#[test]
fn core_features_fallback_still_conserves_energy() {
    let Some(ctx) = context() else { return };
    let (device, queue) = pollster::block_on(ctx.adapter.request_device(&wgpu::DeviceDescriptor::default()))
        .expect("a device with no optional features");
    assert!(!device.features().contains(wgpu::Features::FLOAT32_FILTERABLE));
    let settings = ScatteringSettings::for_quality(LutQuality::Low, PhaseFunction::henyey_greenstein(0.0));
    let lut = compute(&device, &queue, &settings, &mut Timer::disabled(), &mut |_, _| {}).unwrap();
    for l in &lut.levels {
        assert!((l.energy_ratio() - 1.0).abs() < 0.03, "tau {}: energy ratio {} (f16 tables)", l.tau, l.energy_ratio());
    }
}

/// The surface tables take the accumulated orders from the accumulator the last gather wrote:
/// with a single multiple-scattering order, "multiple" is that order, not an empty table.
#[test]
fn surface_tables_read_the_latest_orders() {
    let Some(ctx) = context() else { return };
    let mut settings = ScatteringSettings::for_quality(LutQuality::Low, PhaseFunction::henyey_greenstein(0.0));
    settings.max_orders = 2;
    let two = compute(&ctx.device, &ctx.queue, &settings, &mut Timer::disabled(), &mut |_, _| {}).unwrap();
    settings.max_orders = 3;
    let three = compute(&ctx.device, &ctx.queue, &settings, &mut Timer::disabled(), &mut |_, _| {}).unwrap();
    for (a, b) in two.levels.iter().zip(&three.levels) {
        assert!(a.multiple > 0.0, "tau {}: order 2 missing from the surface table", a.tau);
        assert!(b.multiple > a.multiple, "tau {}: order 3 adds to order 2 ({} vs {})", a.tau, b.multiple, a.multiple);
    }
}

#[test]
fn invalid_settings_name_the_setting() {
    let limits = wgpu::Limits::default();
    let phase = PhaseFunction::henyey_greenstein(0.5);
    let mut s = ScatteringSettings::for_quality(LutQuality::Default, phase);
    s.volume[0] = 0;
    let e = s.validate(&limits).unwrap_err().to_string();
    assert!(e.contains("scattering.volume") && e.contains("2..=256"), "{e}");
    let mut s = ScatteringSettings::for_quality(LutQuality::Default, phase);
    s.levels = 1000;
    let e = s.validate(&limits).unwrap_err().to_string();
    assert!(e.contains("scattering.levels") && e.contains("2048"), "{e}");
    let mut s = ScatteringSettings::for_quality(LutQuality::Default, phase);
    s.volume = [16, 17, 64, 16];
    let e = s.validate(&limits).unwrap_err().to_string();
    assert!(e.contains("scattering.volume"), "{e}");
}

/// The shipped default-quality tables are what this build's passes make: a fresh low-quality
/// build of the same droplets agrees with them to within the two grids' own difference (mean
/// absolute difference over the mean, at random points, views, lights and optical radii).
#[test]
fn the_shipped_tables_agree_with_a_fresh_low_quality_build() {
    let Some(ctx) = context() else { return };
    let phase = PhaseFunction::from_clouds(&cumulus_core::scene::Clouds::default());
    let shipped_settings = ScatteringSettings::for_quality(LutQuality::Default, phase);
    let shipped = cumulus::lut::shipped::load(&ctx.device, &ctx.queue, &shipped_settings)
        .expect("the shipped tables match (see the_shipped_scattering_tables_are_current)");
    let low_settings = ScatteringSettings::for_quality(LutQuality::Low, phase);
    let low = compute(&ctx.device, &ctx.queue, &low_settings, &mut Timer::disabled(), &mut |_, _| {}).unwrap();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let (mut sum_diff, mut sum, mut worst) = ([0.0f64; 2], [0.0f64; 2], 0.0f64);
    for _ in 0..4000 {
        let p = rng.unit() * 0.999;
        let mut v = rng.unit();
        if v.dot(p) > 0.0 {
            v = -v;
        }
        let light = rng.unit();
        let tau = 0.25 * 100.0f64.powf(rng.next());
        let (a, b) = (shipped.lookup(tau, p, v, light), low.lookup(tau, p, v, light));
        for k in 0..2 {
            sum_diff[k] += (a[k] - b[k]).abs();
            sum[k] += a[k];
        }
        worst = worst.max((a[1] - b[1]).abs() / a[1].max(1e-3));
    }
    let relative = [sum_diff[0] / sum[0], sum_diff[1] / sum[1]];
    eprintln!(
        "shipped vs low quality: mean relative difference single {:.4}, multiple {:.4}; worst multiple {worst:.3}",
        relative[0], relative[1]
    );
    // Measured on lavapipe: 0.036 (single) and 0.062 (multiple), the two grids' own difference.
    assert!(relative[0] < 0.055 && relative[1] < 0.09, "shipped and fresh tables differ: {relative:?}");
}

/// xorshift64: uniform numbers and directions for sampled comparisons.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn unit(&mut self) -> glam::DVec3 {
        let z = 2.0 * self.next() - 1.0;
        let phi = std::f64::consts::TAU * self.next();
        let r = (1.0 - z * z).sqrt();
        glam::DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

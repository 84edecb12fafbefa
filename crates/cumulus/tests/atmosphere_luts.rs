//! The atmosphere LUTs the GPU builds, read back and measured against the CPU reference of
//! `cumulus_core::atmosphere` (f64, many more samples, stable geometry). Each test prints its
//! worst error and where, so the figures can be quoted; each tolerance is justified where it is
//! set.
//!
//! The passes that read the multiple-scattering LUT (irradiance, sky view, aerial perspective)
//! are measured twice: end to end, against the reference, and "given the GPU's Psi_ms", against
//! the CPU integral fed the GPU's own multiple-scattering LUT, which isolates the pass from that
//! LUT's error.
//!
//! The LUTs store f16: relative precision 2^-11 (5e-4) for values above 6e-5, less below.

use std::sync::OnceLock;

use cumulus::atmosphere::FrameUniform;
use cumulus::gpu::readback::read_texture_rgba16f;
use cumulus::gpu::{GpuContext, Timer};
use cumulus_core::Scene;
use cumulus_core::atmosphere::{
    AERIAL_PERSPECTIVE_SIZE, AtmosphereModel, IRRADIANCE_LUT_SIZE, MULTISCATTERING_LUT_SIZE,
    REFERENCE_SCATTERING_STEPS, SKY_VIEW_LUT_SIZE, TRANSMITTANCE_LUT_SIZE, Table, aerial_perspective_slice_distance,
    local_direction,
};
use glam::{DVec2, DVec3};

mod common;
use common::context;

/// Image size given to `Renderer::prepare` (it sets the aspect ratio of the froxel frustum).
const IMAGE_SIZE: [u32; 2] = [160, 90];

/// The default scene (camera 300 m up, looking north and 8 degrees up) with the sun at
/// `sun_elevation_deg`.
fn scene(sun_elevation_deg: f32) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    // The atmosphere alone: no clouds.
    let overrides = [format!("sun.elevation_deg={sun_elevation_deg}"), "clouds.enabled=false".to_owned()];
    Scene::load(std::path::Path::new(path), &overrides).expect("default scene loads")
}

/// The CPU model of the default scene's atmosphere, shared by the tests of this binary: its
/// `Psi_ms` table takes a few seconds to build.
fn model() -> &'static AtmosphereModel {
    static MODEL: OnceLock<AtmosphereModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        let s = scene(40.0);
        AtmosphereModel::new(&s.atmosphere, &s.ground)
    })
}

/// One 2D or 3D LUT read back from the GPU.
struct Texels {
    size: [u32; 3],
    data: Vec<[f32; 4]>,
}

impl Texels {
    fn at(&self, x: u32, y: u32, z: u32) -> [f32; 4] {
        let [w, h, _] = self.size;
        self.data[((z * h + y) * w + x) as usize]
    }

    fn rgb(&self, x: u32, y: u32) -> DVec3 {
        let t = self.at(x, y, 0);
        DVec3::new(f64::from(t[0]), f64::from(t[1]), f64::from(t[2]))
    }
}

/// Every LUT after one frame of a scene, and the frame uniform that frame used.
struct Luts {
    transmittance: Texels,
    multiscattering: Texels,
    irradiance: Texels,
    sky_view: Texels,
    aerial_perspective: Texels,
    frame: FrameUniform,
}

impl Luts {
    fn all(&self) -> [(&'static str, &Texels); 5] {
        [
            ("transmittance", &self.transmittance),
            ("multiscattering", &self.multiscattering),
            ("irradiance", &self.irradiance),
            ("sky view", &self.sky_view),
            ("aerial perspective", &self.aerial_perspective),
        ]
    }
}

/// Renders one frame of each scene with one renderer (so later scenes reuse the precomputed
/// LUTs, as a running application does) and reads every LUT back after each.
fn render_luts(ctx: &GpuContext, scenes: &[Scene]) -> Vec<Luts> {
    let mut renderer = cumulus::Renderer::new(&ctx.device);
    scenes
        .iter()
        .map(|scene| {
            renderer.prepare(&ctx.device, &ctx.queue, scene, IMAGE_SIZE, &mut common::luts()).expect("prepare");
            let mut encoder =
                ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("test") });
            renderer.render(&mut encoder, &mut Timer::disabled());
            ctx.queue.submit([encoder.finish()]);
            let a = renderer.atmosphere();
            let read = |texture: &wgpu::Texture| {
                let s = texture.size();
                let depth = if texture.dimension() == wgpu::TextureDimension::D3 { s.depth_or_array_layers } else { 1 };
                let data = read_texture_rgba16f(&ctx.device, &ctx.queue, texture).expect("readback");
                Texels { size: [s.width, s.height, depth], data }
            };
            Luts {
                transmittance: read(&a.transmittance.texture),
                multiscattering: read(&a.multiscattering.texture),
                irradiance: read(&a.irradiance.texture),
                sky_view: read(&a.sky_view.texture),
                aerial_perspective: read(&a.aerial_perspective.texture),
                frame: FrameUniform::new(scene, IMAGE_SIZE),
            }
        })
        .collect()
}

/// The CPU model with the GPU's `Psi_ms` (its multiple-scattering LUT as read back): compared
/// with it, a pass that reads that LUT is measured apart from the LUT's own error.
fn model_with_gpu_multiscattering(luts: &Luts) -> AtmosphereModel {
    let [w, h, _] = luts.multiscattering.size;
    let texels = luts.multiscattering.data.iter().map(|&t| dvec3(t)).collect();
    model().clone().with_multiscattering_lut(Table::new([w, h], texels))
}

/// The centre of texel i of an n-texel axis, in [0, 1].
fn centre(i: u32, n: u32) -> f64 {
    (f64::from(i) + 0.5) / f64::from(n)
}

/// An RGB value with four significant digits per channel.
fn e3(v: DVec3) -> String {
    format!("[{:.4e}, {:.4e}, {:.4e}]", v.x, v.y, v.z)
}

fn dvec3(v: [f32; 4]) -> DVec3 {
    DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

/// The largest error seen so far and where.
#[derive(Default)]
struct Worst {
    error: f64,
    at: String,
}

impl Worst {
    fn update(&mut self, error: f64, at: impl FnOnce() -> String) {
        if error > self.error || self.at.is_empty() {
            self.error = error;
            self.at = at();
        }
    }
}

/// Per-channel relative error of `gpu` against `cpu`, where values below `floor` count as
/// `floor` (the error relative to the scale that matters, not to a near-zero value).
fn relative_error(gpu: DVec3, cpu: DVec3, floor: DVec3) -> f64 {
    ((gpu - cpu).abs() / cpu.max(floor)).max_element()
}

/// `f` over `items`, spread over the cores (the CPU references are the slow part of the tests).
fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = items.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let workers: Vec<_> = items.chunks(chunk).map(|c| s.spawn(|| c.iter().map(&f).collect::<Vec<_>>())).collect();
        workers.into_iter().flat_map(|w| w.join().expect("worker")).collect()
    })
}

#[test]
fn luts_are_finite_and_non_negative() {
    let Some(ctx) = context() else { return };
    for luts in render_luts(&ctx, &[scene(40.0), scene(5.0), scene(-5.0)]) {
        for (name, lut) in luts.all() {
            let bad = lut.data.iter().position(|t| t.iter().any(|v| !v.is_finite() || *v < 0.0));
            assert!(bad.is_none(), "{name} LUT texel {} is {:?}", bad.unwrap(), lut.data[bad.unwrap()]);
        }
    }
}

#[test]
fn transmittance_lut_matches_reference() {
    let Some(ctx) = context() else { return };
    let luts = render_luts(&ctx, &[scene(40.0)]);
    let lut = &luts[0].transmittance;
    let m = model();
    let bottom = m.params().bottom_radius;
    let [w, h] = TRANSMITTANCE_LUT_SIZE;
    // Tolerance 1% relative per channel; measured on lavapipe: 9.4e-4 on the rows up to 60 km
    // (f16 rounding, 2.4e-4, plus the pass's 256-sample midpoint rule). Values whose reference
    // is below 1e-4 are skipped: f16 holds them with few significant bits, and an error there is
    // invisible.
    const TOLERANCE: f64 = 0.01;
    const MIN_TRANSMITTANCE: f64 = 1e-4;
    let mut worst = Worst::default();
    let mut skipped = 0;
    // The rows nearest to these altitudes (the last is the top row), every column: from straight
    // up (column 0) to the horizon (column 255), which the parameterisation crowds texels toward.
    for altitude in [0.0, 1.0, 5.0, 20.0, 60.0, 100.0] {
        let v = m.transmittance_uv(bottom + altitude, 1.0).y;
        let y = ((v * f64::from(h) - 0.5).round() as u32).min(h - 1);
        let mut row = Worst::default();
        for x in 0..w {
            let (r, mu) = m.transmittance_params(DVec2::new(centre(x, w), centre(y, h)));
            let cpu = m.transmittance_to_top(r, mu);
            let gpu = lut.rgb(x, y);
            for c in 0..3 {
                if cpu[c] < MIN_TRANSMITTANCE {
                    skipped += 1;
                    continue;
                }
                let e = (gpu[c] - cpu[c]).abs() / cpu[c];
                row.update(e, || {
                    format!(
                        "texel ({x}, {y}) h = {:.3} km, mu = {mu:.5}, channel {c}: GPU {} CPU {}",
                        r - bottom,
                        gpu[c],
                        cpu[c]
                    )
                });
            }
        }
        eprintln!(
            "transmittance LUT, row {y} (near {altitude} km): worst relative error {:.3e} at {}",
            row.error, row.at
        );
        worst.update(row.error, || row.at);
    }
    eprintln!(
        "transmittance LUT: worst relative error {:.3e} at {} ({skipped} channel values below {MIN_TRANSMITTANCE} skipped)",
        worst.error, worst.at
    );
    assert!(worst.error <= TOLERANCE, "transmittance LUT off by {:.3e} at {}", worst.error, worst.at);
}

#[test]
fn multiscattering_lut_matches_reference() {
    let Some(ctx) = context() else { return };
    let luts = render_luts(&ctx, &[scene(40.0)]);
    let lut = &luts[0].multiscattering;
    let m = model();
    let reference = m.multiscattering_lut();
    let [w, h] = MULTISCATTERING_LUT_SIZE;
    let max =
        (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).fold(DVec3::ZERO, |a, (x, y)| a.max(reference.texel(x, y)));
    // Errors relative to the value, or to 1e-3 of the LUT's maximum where the value is smaller
    // (deep twilight, where Psi_ms falls to 0 and f16 keeps few bits).
    let floor = max * 1e-3;
    let mut worst = Worst::default();
    let mut worst_per_row = vec![0.0f64; h as usize];
    for y in 0..h {
        for x in 0..w {
            let (cpu, gpu) = (reference.texel(x, y), lut.rgb(x, y));
            let e = relative_error(gpu, cpu, floor);
            worst_per_row[y as usize] = worst_per_row[y as usize].max(e);
            worst.update(e, || {
                let (r, mu_s) = m.multiscattering_params(DVec2::new(centre(x, w), centre(y, h)));
                format!(
                    "texel ({x}, {y}) h = {:.2} km, mu_s = {mu_s:.3}: GPU {} CPU {}",
                    r - m.params().bottom_radius,
                    e3(gpu),
                    e3(cpu)
                )
            });
        }
    }
    eprintln!(
        "multiscattering LUT: worst per row {:?}",
        worst_per_row.iter().map(|e| format!("{e:.3}")).collect::<Vec<_>>()
    );
    eprintln!("multiscattering LUT: worst relative error {:.3e} at {}", worst.error, worst.at);
    // Tolerance 5%. The reference converges to 0.1% (0.2% in deep twilight). The same method with
    // 20 segments per ray and a 256-ray direction grid split at the horizon (16 zenith cells per
    // side x 8 over half a turn, as the reference does at 24 x 16) is within 2.5% of it
    // everywhere, measured on the CPU: 5% is what a sound 32 x 32 LUT should meet.
    const TOLERANCE: f64 = 0.05;
    assert!(worst.error <= TOLERANCE, "multiscattering LUT off by {:.3e} at {}", worst.error, worst.at);
}

/// Worst errors of a LUT against the reference (its end-to-end accuracy) and against the CPU
/// given the GPU's `Psi_ms` (the accuracy of its own pass).
#[derive(Default)]
struct Errors {
    reference: Worst,
    given_gpu_psi: Worst,
}

impl Errors {
    fn report(&self, name: &str) {
        eprintln!("{name}: worst relative error {:.3e} at {}", self.reference.error, self.reference.at);
        eprintln!(
            "{name}, given the GPU's Psi_ms: worst relative error {:.3e} at {}",
            self.given_gpu_psi.error, self.given_gpu_psi.at
        );
    }
}

#[test]
fn irradiance_lut_matches_reference() {
    let Some(ctx) = context() else { return };
    let luts = render_luts(&ctx, &[scene(40.0)]);
    let lut = &luts[0].irradiance;
    let (m, m_gpu_psi) = (model(), model_with_gpu_multiscattering(&luts[0]));
    let [w, h] = IRRADIANCE_LUT_SIZE;
    let bottom = m.params().bottom_radius;
    // Altitudes 0, 6.7, 33 km; suns from 14 degrees below the horizon to the zenith, crowded
    // around the horizon.
    let texels: Vec<(u32, u32)> =
        [0, 1, 5].iter().flat_map(|&y| [24, 28, 31, 32, 34, 40, 63].map(|x| (x, y))).collect();
    let cpu = par_map(&texels, |&(x, y)| {
        let (r, mu_s) = m.irradiance_params(DVec2::new(centre(x, w), centre(y, h)));
        (m.sky_irradiance(r, mu_s), m_gpu_psi.sky_irradiance(r, mu_s))
    });
    // Errors relative to the value or to 1e-3 of the largest one, whichever is larger.
    let max = cpu.iter().fold(DVec3::ZERO, |a, c| a.max(c.0));
    let floor = max * 1e-3;
    let mut errors = Errors::default();
    for (&(x, y), &(reference, given_gpu_psi)) in texels.iter().zip(&cpu) {
        let gpu = lut.rgb(x, y);
        let (r, mu_s) = m.irradiance_params(DVec2::new(centre(x, w), centre(y, h)));
        let at = |cpu| {
            move || {
                format!("texel ({x}, {y}) h = {:.2} km, mu_s = {mu_s:.3}: GPU {} CPU {}", r - bottom, e3(gpu), e3(cpu))
            }
        };
        errors.reference.update(relative_error(gpu, reference, floor), at(reference));
        errors.given_gpu_psi.update(relative_error(gpu, given_gpu_psi, floor), at(given_gpu_psi));
    }
    errors.report("irradiance LUT");
    // Tolerance 5%, for the pass alone and end to end. The reference's hemisphere and rays are
    // converged to 0.05%; the pass's own 64 directions and 16 segments are the budget: with its
    // segments and its Psi_ms but directions uniform in zenith angle (weighted by cos sin)
    // instead of Malley's uniform sin^2, the same 8 x 8 = 64 rays are within 3.3% wherever the
    // sun is up (5.5% at 6 degrees below the horizon), measured on the CPU.
    const TOLERANCE: f64 = 0.05;
    assert!(
        errors.given_gpu_psi.error <= TOLERANCE,
        "irradiance pass off by {:.3e} at {}",
        errors.given_gpu_psi.error,
        errors.given_gpu_psi.at
    );
    assert!(
        errors.reference.error <= TOLERANCE,
        "irradiance LUT off by {:.3e} at {}",
        errors.reference.error,
        errors.reference.at
    );
}

#[test]
fn sky_view_lut_matches_reference() {
    let Some(ctx) = context() else { return };
    let luts = render_luts(&ctx, &[scene(40.0), scene(5.0)]);
    let m = model();
    let [w, h] = SKY_VIEW_LUT_SIZE;
    let mut errors = Errors::default();
    for luts in &luts {
        let m_gpu_psi = model_with_gpu_multiscattering(luts);
        let f = &luts.frame;
        let camera = dvec3(f.camera_position);
        let r = m.clamp_radius(camera.length());
        let mu_s = camera.normalize().dot(dvec3(f.sun_direction));
        let origin = DVec3::new(0.0, r, 0.0);
        let sun = local_direction(mu_s, 0.0);
        // Rows from the zenith (0) to the nadir (107), crowded at the horizon (53.5); columns from
        // the sun's azimuth (0) to the opposite one (191).
        let rows = [0, 10, 25, 40, 48, 51, 52, 53, 54, 55, 56, 60, 70, 90, 107];
        let cols = [0, 3, 10, 25, 50, 80, 120, 160, 191];
        let texels: Vec<(u32, u32)> = rows.iter().flat_map(|&y| cols.map(|x| (x, y))).collect();
        let cpu = par_map(&texels, |&(x, y)| {
            let (cos_view_zenith, azimuth) = m.sky_view_params(DVec2::new(centre(x, w), centre(y, h)), r);
            let dir = local_direction(cos_view_zenith, azimuth);
            (m.sky_radiance(origin, dir, sun), m_gpu_psi.sky_radiance(origin, dir, sun))
        });
        let max = cpu.iter().fold(DVec3::ZERO, |a, c| a.max(c.0));
        let floor = max * 1e-3;
        for (&(x, y), &(reference, given_gpu_psi)) in texels.iter().zip(&cpu) {
            let gpu = luts.sky_view.rgb(x, y);
            let (cz, az) = m.sky_view_params(DVec2::new(centre(x, w), centre(y, h)), r);
            let at = |cpu| {
                move || {
                    format!(
                        "sun elevation {:.1} deg, texel ({x}, {y}) view zenith {:.2} deg, azimuth {:.1} deg: GPU {} CPU {}",
                        mu_s.asin().to_degrees(),
                        cz.acos().to_degrees(),
                        az.to_degrees(),
                        e3(gpu),
                        e3(cpu)
                    )
                }
            };
            errors.reference.update(relative_error(gpu, reference, floor), at(reference));
            errors.given_gpu_psi.update(relative_error(gpu, given_gpu_psi, floor), at(given_gpu_psi));
        }
    }
    errors.report("sky-view LUT");
    // The pass alone (given the GPU's Psi_ms): 1.5%; measured 0.47% on lavapipe, the cost of 40
    // segments against 1024 and of f16. End to end: 5%; the CPU run of this pass's 40 segments
    // with the CPU twin of the multiple-scattering pass (64 directions, 20 segments, its ground
    // test made robust) is within 2.7% of the reference at these texels.
    const PASS_TOLERANCE: f64 = 0.015;
    const TOLERANCE: f64 = 0.05;
    assert!(
        errors.given_gpu_psi.error <= PASS_TOLERANCE,
        "sky-view pass off by {:.3e} at {}",
        errors.given_gpu_psi.error,
        errors.given_gpu_psi.at
    );
    assert!(
        errors.reference.error <= TOLERANCE,
        "sky-view LUT off by {:.3e} at {}",
        errors.reference.error,
        errors.reference.at
    );
}

#[test]
fn aerial_perspective_matches_reference() {
    let Some(ctx) = context() else { return };
    let luts = render_luts(&ctx, &[scene(40.0), scene(5.0)]);
    let m = model();
    let [ax, ay, az] = AERIAL_PERSPECTIVE_SIZE;
    let mut errors = Errors::default();
    let mut transmittance = Worst::default();
    for luts in &luts {
        let m_gpu_psi = model_with_gpu_multiscattering(luts);
        let f = &luts.frame;
        let origin = dvec3(f.camera_position);
        let sun = dvec3(f.sun_direction);
        let (forward, right, up) = (dvec3(f.camera_forward), dvec3(f.camera_right), dvec3(f.camera_up));
        // Froxel columns: high in the view, at the centre, near the horizon on the left, and one
        // that meets the ground within the first slices (lower right).
        for (x, y) in [(16, 4), (16, 14), (3, 17), (28, 30)] {
            let ndc = DVec2::new(2.0 * centre(x, ax) - 1.0, 1.0 - 2.0 * centre(y, ay));
            let dir = (forward + ndc.x * right + ndc.y * up).normalize();
            let slices: Vec<u32> = (0..az).collect();
            let cpu = par_map(&slices, |&z| {
                let t = aerial_perspective_slice_distance(z);
                (
                    m.integrate_scattered_luminance(origin, dir, sun, REFERENCE_SCATTERING_STEPS, t),
                    m_gpu_psi.integrate_scattered_luminance(origin, dir, sun, REFERENCE_SCATTERING_STEPS, t),
                )
            });
            let max = cpu.iter().fold(DVec3::ZERO, |a, c| a.max(c.0.luminance));
            let floor = max * 1e-3;
            for (&z, (reference, given_gpu_psi)) in slices.iter().zip(&cpu) {
                let texel = luts.aerial_perspective.at(x, y, z);
                let gpu = dvec3(texel);
                let at = |cpu| {
                    move || {
                        format!(
                            "sun elevation {:.1} deg, froxel ({x}, {y}, {z}) at {:.3} km: GPU {} CPU {}",
                            sun.y.asin().to_degrees(),
                            aerial_perspective_slice_distance(z),
                            e3(gpu),
                            e3(cpu)
                        )
                    }
                };
                errors.reference.update(relative_error(gpu, reference.luminance, floor), at(reference.luminance));
                errors
                    .given_gpu_psi
                    .update(relative_error(gpu, given_gpu_psi.luminance, floor), at(given_gpu_psi.luminance));
                // Alpha: the mean of the three channels' transmittance.
                let t = reference.transmittance.dot(DVec3::splat(1.0 / 3.0));
                transmittance.update((f64::from(texel[3]) - t).abs(), || {
                    format!("froxel ({x}, {y}, {z}): GPU {} CPU {t:.5}", texel[3])
                });
            }
        }
    }
    errors.report("aerial perspective in-scatter");
    eprintln!(
        "aerial perspective mean transmittance: worst absolute error {:.3e} at {}",
        transmittance.error, transmittance.at
    );
    // The pass alone (given the GPU's Psi_ms): 1.5%; measured 0.47% on lavapipe (2 segments per
    // slice, f16). End to end: 5%, as for the sky view, which shares its Psi_ms. Mean
    // transmittance: 2e-3 absolute; measured 4.7e-4 (f16 spacing near 1 is 4.9e-4).
    const PASS_TOLERANCE: f64 = 0.015;
    const TOLERANCE: f64 = 0.05;
    assert!(
        errors.given_gpu_psi.error <= PASS_TOLERANCE,
        "aerial-perspective pass off by {:.3e} at {}",
        errors.given_gpu_psi.error,
        errors.given_gpu_psi.at
    );
    assert!(
        errors.reference.error <= TOLERANCE,
        "aerial perspective off by {:.3e} at {}",
        errors.reference.error,
        errors.reference.at
    );
    assert!(
        transmittance.error <= 2e-3,
        "aerial-perspective transmittance off by {:.3e} at {}",
        transmittance.error,
        transmittance.at
    );
}

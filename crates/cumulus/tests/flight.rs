//! Temporal behaviour: a scripted flight at 200 m/s under the default layer, 30 frames a second
//! with the clouds' time running. The field's cells are world-anchored and its rings cross-fade,
//! so the image must change smoothly, above all where the lattice moves: each ring re-centres on
//! the camera when the camera crosses one of its cell boundaries (every 150 · 2^r m on each
//! axis). The test renders the two frames around the first such crossing of every ring on both
//! axes, and ordinary pairs of frames between them, and holds the crossings' frame-to-frame change
//! to that of ordinary frames (a pop: a particle born or dying at full weight, a ring's cells
//! swapped, a tile gone black). It prints every pair's change and where its largest pixel is.

use cumulus::gpu::Timer;
use cumulus::{LutStore, Renderer};
use cumulus_core::Scene;
use glam::Vec2;

mod common;
use common::context;

const SIZE: [u32; 2] = [128, 72];
const FPS: f32 = 30.0;
const SPEED_MPS: f32 = 200.0;

fn luminance(p: &[f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

struct Flight {
    base: Scene,
    heading: Vec2,
    renderer: Renderer,
    luts: LutStore,
}

impl Flight {
    /// The frame at time `t`: the camera `SPEED_MPS · t` along the heading, the clouds at `t`.
    fn frame(&mut self, ctx: &cumulus::gpu::GpuContext, t: f32) -> Vec<f32> {
        let mut scene = self.base.clone();
        let offset = self.heading * SPEED_MPS * t;
        scene.camera.position_m[0] += offset.x;
        scene.camera.position_m[2] += offset.y;
        scene.clouds.time_s = t;
        self.renderer.prepare(&ctx.device, &ctx.queue, &scene, SIZE, &mut self.luts).unwrap();
        self.renderer.render_still(&ctx.device, &ctx.queue, &mut Timer::disabled()).unwrap();
        let hdr =
            cumulus::gpu::read_texture_rgba32f(&ctx.device, &ctx.queue, self.renderer.hdr_texture().unwrap()).unwrap();
        let lum: Vec<f32> = hdr.iter().map(luminance).collect();
        assert!(lum.iter().all(|v| v.is_finite() && *v >= 0.0), "t = {t}: NaN, Inf or negative radiance");
        lum
    }

    /// Mean change from frame `t0` to `t1` relative to the mean luminance, and the largest pixel
    /// change (relative) with its position.
    fn change(&mut self, ctx: &cumulus::gpu::GpuContext, t0: f32, t1: f32) -> (f32, f32, (u32, u32)) {
        let (a, b) = (self.frame(ctx, t0), self.frame(ctx, t1));
        let mean = a.iter().sum::<f32>() / a.len() as f32;
        let (mut sum, mut worst, mut at) = (0.0f32, 0.0f32, 0usize);
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let d = (x - y).abs();
            sum += d;
            if d > worst {
                (worst, at) = (d, i);
            }
        }
        (sum / a.len() as f32 / mean, worst / mean, (at as u32 % SIZE[0], at as u32 / SIZE[0]))
    }
}

#[test]
fn a_fast_flight_changes_the_image_smoothly_across_ring_boundaries() {
    let Some(ctx) = context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    // Low LUTs as the other frame tests; a steeper look at the clouds ahead.
    let overrides = ["clouds.lut_quality=low".to_string(), "camera.pitch_deg=20".to_string()];
    let base = Scene::load(std::path::Path::new(path), &overrides).expect("default scene loads");
    // Northward (−z) and a little east, so the camera crosses cell boundaries on both axes.
    let heading = Vec2::new(0.25, -1.0).normalize();
    let lattice = cumulus_core::field::generate::lattice_of(&base.clouds);
    let start = Vec2::new(base.camera.position_m[0], base.camera.position_m[2]);
    let mut renderer = Renderer::new(&ctx.device);
    renderer.set_hdr_output(true);
    let mut flight = Flight { base, heading, renderer, luts: common::luts() };
    let dt = 1.0 / FPS;

    // Ordinary pairs of consecutive frames, spread over the flight.
    let mut ordinary = Vec::new();
    for k in 0..8 {
        let t = 0.2 + 1.6 * k as f32;
        let (change, pixel_change, pixel) = flight.change(&ctx, t, t + dt);
        eprintln!(
            "ordinary frames at {t:5.2} s: mean change {change:.4}, largest pixel {pixel_change:.3} at {pixel:?}"
        );
        ordinary.push(change);
    }
    ordinary.sort_by(f32::total_cmp);
    let median = ordinary[ordinary.len() / 2];

    // The pair of frames around each ring's first re-centring on each axis: the camera's cell
    // index floor(x / s + 0.5) changes where x = (k + 1/2) s.
    let mut worst = (0.0f32, String::new());
    for ring in 0..lattice.rings {
        let s = lattice.step(ring);
        for axis in 0..2 {
            let (x0, v) = (start[axis], heading[axis] * SPEED_MPS);
            let cell = (x0 / s + 0.5).floor();
            let next = if v > 0.0 { (cell + 0.5) * s } else { (cell - 0.5) * s };
            let t = (next - x0) / v;
            let (change, pixel_change, pixel) = flight.change(&ctx, t - 0.5 * dt, t + 0.5 * dt);
            let what = format!("ring {ring} ({s} m cells) re-centring on {} at {t:.2} s", ["x", "z"][axis]);
            eprintln!("{what}: mean change {change:.4}, largest pixel {pixel_change:.3} at {pixel:?}");
            if change > worst.0 {
                worst = (change, what);
            }
        }
    }
    eprintln!("ordinary frames' median change {median:.4}; largest at a re-centring {:.4} ({})", worst.0, worst.1);
    // Moving 6.7 m a frame changes about half a percent of the image; a pop stands out of that.
    assert!(worst.0 <= 3.0 * median, "{}: change {} against ordinary frames' median {median}: a pop", worst.1, worst.0);
}

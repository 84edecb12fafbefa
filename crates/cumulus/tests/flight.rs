//! Temporal behaviour: a scripted flight at 200 m/s under the default layer, 30 frames a second
//! with the clouds' time running, rendered frame after frame by one renderer. The field's cells
//! are world-anchored and its rings cross-fade, so the image must change smoothly: no frame may
//! change much more than the frames around it (a pop: a particle born or dying at full weight, a
//! ring's cells swapped, a tile gone black). The test prints every frame's change and where the
//! largest one happens.

use cumulus::gpu::Timer;
use cumulus::{LutStore, Renderer};
use cumulus_core::Scene;

mod common;
use common::context;

const SIZE: [u32; 2] = [128, 72];
const FRAMES: usize = 60;
const FPS: f32 = 30.0;
const SPEED_MPS: f32 = 200.0;

fn luminance(p: &[f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

#[test]
fn a_fast_flight_changes_the_image_smoothly() {
    let Some(ctx) = context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    // Low LUTs as the other frame tests; a steeper look at the clouds ahead.
    let overrides = ["clouds.lut_quality=low".to_string(), "camera.pitch_deg=20".to_string()];
    let base = Scene::load(std::path::Path::new(path), &overrides).expect("default scene loads");
    let mut luts: LutStore = common::luts();
    let mut renderer = Renderer::new(&ctx.device);
    renderer.set_hdr_output(true);
    // Northward (−z) and a little east, so the camera crosses cell boundaries of every ring on
    // both axes at different frames.
    let heading = glam::Vec2::new(0.25, -1.0).normalize();
    let mut previous: Option<Vec<f32>> = None;
    let mut changes = Vec::new();
    for frame in 0..FRAMES {
        let t = frame as f32 / FPS;
        let mut scene = base.clone();
        let offset = heading * SPEED_MPS * t;
        scene.camera.position_m[0] += offset.x;
        scene.camera.position_m[2] += offset.y;
        scene.clouds.time_s = t;
        renderer.prepare(&ctx.device, &ctx.queue, &scene, SIZE, &mut luts).unwrap();
        renderer.render_still(&ctx.device, &ctx.queue, &mut Timer::disabled()).unwrap();
        let hdr = cumulus::gpu::read_texture_rgba32f(&ctx.device, &ctx.queue, renderer.hdr_texture().unwrap()).unwrap();
        let lum: Vec<f32> = hdr.iter().map(luminance).collect();
        assert!(lum.iter().all(|v| v.is_finite() && *v >= 0.0), "frame {frame}: NaN, Inf or negative radiance");
        if let Some(prev) = &previous {
            // Mean relative change of the frame, and its largest pixel.
            let mean = prev.iter().sum::<f32>() / prev.len() as f32;
            let (mut sum, mut worst, mut at) = (0.0f32, 0.0f32, 0usize);
            for (i, (a, b)) in prev.iter().zip(&lum).enumerate() {
                let d = (a - b).abs();
                sum += d;
                if d > worst {
                    (worst, at) = (d, i);
                }
            }
            let change = sum / lum.len() as f32 / mean;
            let pixel = (at as u32 % SIZE[0], at as u32 / SIZE[0]);
            eprintln!(
                "frame {frame:2} (camera x {:7.1} z {:7.1}): mean change {change:.4}, largest pixel {:.3} of the mean at {pixel:?}",
                scene.camera.position_m[0],
                scene.camera.position_m[2],
                worst / mean
            );
            changes.push((change, frame, pixel, worst / mean));
        }
        previous = Some(lum);
    }
    let mut sorted: Vec<f32> = changes.iter().map(|c| c.0).collect();
    sorted.sort_by(f32::total_cmp);
    let median = sorted[sorted.len() / 2];
    let &(largest, frame, pixel, pixel_change) = changes.iter().max_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
    eprintln!(
        "median frame change {median:.4}; largest {largest:.4} at frame {frame}, pixel {pixel:?} ({pixel_change:.3} of the mean)"
    );
    // Moving 6.7 m a frame changes about a percent of the image; a pop would stand out of that.
    assert!(largest <= 3.0 * median, "frame {frame} changes {largest} against a median of {median}: a pop");
    assert!(largest < 0.05, "frame {frame} changes {largest} of the mean luminance");
}

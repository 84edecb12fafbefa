//! A still view (nothing moved since the last frame) reuses the particles, the light view and
//! the camera's tile lists the GPU buffers hold instead of recording them again, and gives
//! exactly the image a fresh renderer gives; once the clouds' time moves, every pass runs
//! again. Two renders of one scene are the same image, bit for bit.

use cumulus::Renderer;
use cumulus::gpu::Timer;
use cumulus_core::Scene;

mod common;
use common::context;

const SIZE: [u32; 2] = [128, 72];

fn scene(overrides: &[&str]) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::load(std::path::Path::new(path), &overrides).expect("default scene loads")
}

/// Renders one frame of `scene` (uploading its uniforms first); the passes it recorded and
/// the display image.
fn frame(ctx: &cumulus::gpu::GpuContext, renderer: &mut Renderer, scene: &Scene) -> (Vec<&'static str>, Vec<u8>) {
    renderer.update(&ctx.queue, scene);
    let mut timer = Timer::wall(&ctx.device, &ctx.queue);
    timer.begin_frame();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    renderer.render(&mut encoder, &mut timer);
    ctx.queue.submit([encoder.finish()]);
    let passes = timer.read(&ctx.device).expect("timings").iter().map(|t| t.name).collect();
    let ldr = renderer.ldr_texture().expect("a frame");
    (passes, cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, ldr).expect("readback"))
}

/// A renderer that has rendered `scene` until its tile lists fit.
fn renderer(ctx: &cumulus::gpu::GpuContext, scene: &Scene) -> Renderer {
    let mut r = Renderer::new(&ctx.device);
    r.prepare(&ctx.device, &ctx.queue, scene, SIZE, &mut common::luts()).expect("prepare");
    r.render_still(&ctx.device, &ctx.queue, &mut Timer::disabled()).expect("still");
    r
}

/// Mean absolute difference of two 8-bit images, in codes.
fn mean_difference(a: &[u8], b: &[u8]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| f64::from(x.abs_diff(y))).sum::<f64>() / a.len() as f64
}

#[test]
fn a_still_view_reuses_its_field_and_light_view_and_a_moving_one_does_not() {
    let Some(ctx) = context() else { return };
    let still = scene(&[]);
    let mut r = renderer(&ctx, &still);
    // The field, the light view, and the camera's tile lists with their sorts (both views'
    // sorts are the sort_* passes).
    let field_passes = ["field_generate", "light_bin", "light_occlusion", "light_map", "camera_bin", "sort_scatter"];
    // Only the exposure changes: the field, the light view and the tile lists are the buffers'
    // already.
    let brighter = scene(&["render.exposure_ev100=13"]);
    let (passes, reused) = frame(&ctx, &mut r, &brighter);
    for name in field_passes {
        assert!(!passes.contains(&name), "{name} recorded for a still view: {passes:?}");
    }
    assert!(passes.contains(&"raster") && passes.contains(&"compose"), "{passes:?}");
    let (_, fresh) = frame(&ctx, &mut renderer(&ctx, &brighter), &brighter);
    let d = mean_difference(&reused, &fresh);
    assert!(reused == fresh, "the reused field gives another image than a fresh renderer: {d:.4} codes");
    // The clouds' time moves: everything is recorded again, and the image is that time's.
    let later = scene(&["render.exposure_ev100=13", "clouds.time_s=60"]);
    let (passes, moved) = frame(&ctx, &mut r, &later);
    for name in field_passes {
        assert!(passes.contains(&name), "{name} not recorded once the clouds moved: {passes:?}");
    }
    let (_, fresh_later) = frame(&ctx, &mut renderer(&ctx, &later), &later);
    let (changed, d) = (mean_difference(&moved, &reused), mean_difference(&moved, &fresh_later));
    eprintln!(
        "still vs fresh {:.4}, moved vs still {changed:.3}, moved vs fresh {d:.4} codes",
        mean_difference(&reused, &fresh)
    );
    assert!(changed > 0.5, "a minute of wind changed nothing: {changed:.3} codes");
    assert!(moved == fresh_later, "after moving, the image is not the fresh renderer's: {d:.4} codes");
}

/// Particles and tile keys are appended with GPU atomics, in the order the GPU's threads run;
/// the tile lists put equal keys in the order of their particles' ids (`bin_ties.wgsl`), so the
/// radiance does not depend on that order. Before, 5 of 8 renders of this scene differed from
/// the first (14 of 57,600 pixels, by one 8-bit level).
#[test]
fn renders_of_one_scene_are_identical() {
    let Some(ctx) = context() else { return };
    let scene = scene(&[
        "clouds.lut_quality=\"low\"",
        "sun.elevation_deg=20",
        "render.tonemapper=\"aces\"",
        "clouds.coverage=0.6",
        "clouds.time_s=0.37",
    ]);
    let size = [320, 180];
    let first = cumulus::render_image(&ctx, &scene, size, &mut common::luts()).expect("render");
    for run in 1..6 {
        let again = cumulus::render_image(&ctx, &scene, size, &mut common::luts()).expect("render");
        let differing = first.hdr.iter().zip(&again.hdr).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "render {run} differs from the first in {differing} pixels");
    }
}

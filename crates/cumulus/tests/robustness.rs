//! Frames the scene format allows but that stress the renderer's limits: many particles in one
//! screen tile, a very wide field of view, cameras high in (or at the top of) the atmosphere.
//! Each is rendered with light occlusion and, as the stand-in ground truth of "is anything
//! there", without it (`render.occlusion = "none"` shades the same particles unshadowed, so it
//! is never black where the sky or a cloud is): a frame must have no NaN or Inf and no exactly
//! black pixel where the unshadowed frame is not black.

use cumulus::model::Scene;

mod common;
use common::context;

/// Pixels whose radiance is exactly zero in every channel.
fn black(img: &cumulus::Image) -> Vec<bool> {
    img.hdr.iter().map(|p| p[..3].iter().all(|&v| v == 0.0)).collect()
}

fn non_finite(img: &cumulus::Image) -> usize {
    img.hdr.iter().filter(|p| p.iter().any(|v| !v.is_finite())).count()
}

/// Pixels whose view ray meets the ground well inside the limb (at least 0.2% of the planet's
/// radius below it): sunlit ground, never black, whatever the camera's altitude.
fn ground(scene: &Scene, size: [u32; 2]) -> Vec<bool> {
    let (forward, right, up) = scene.camera.basis();
    let tan_y = f64::from(scene.camera.tan_half_fov_y());
    let tan_x = tan_y * f64::from(size[0]) / f64::from(size[1]);
    let radius = f64::from(scene.atmosphere.planet_radius_m);
    let p = scene.camera.position_m;
    let eye = glam::DVec3::new(f64::from(p[0]), f64::from(p[1]) + radius, f64::from(p[2]));
    let mut out = Vec::new();
    for y in 0..size[1] {
        for x in 0..size[0] {
            let ndc = [2.0 * (f64::from(x) + 0.5) / f64::from(size[0]) - 1.0, 1.0 - 2.0 * (f64::from(y) + 0.5) / f64::from(size[1])];
            let dir = (forward.as_dvec3() + ndc[0] * tan_x * right.as_dvec3() + ndc[1] * tan_y * up.as_dvec3()).normalize();
            let t = -eye.dot(dir);
            out.push(t > 0.0 && (eye + dir * t).length() < radius * 0.998);
        }
    }
    out
}

fn scene(overrides: &[&str]) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let overrides: Vec<String> = std::iter::once("clouds.lut_quality=low").chain(overrides.iter().copied()).map(str::to_owned).collect();
    Scene::load(std::path::Path::new(path), &overrides).expect("scene loads")
}

/// Renders `overrides` at `size` with occlusion and without; asserts no NaN/Inf and no pixel
/// black with occlusion that is not black without it; with `lit`, no pixel black without it
/// either (the frame sees only sky, ground and clouds in daylight, no empty space above the
/// atmosphere). Returns the black counts (with occlusion only, without).
fn check(ctx: &cumulus::gpu::GpuContext, overrides: &[&str], size: [u32; 2], lit: bool) -> (usize, usize) {
    let shaded = cumulus::render_image(ctx, &scene(overrides), size).unwrap();
    let mut unshadowed = overrides.to_vec();
    unshadowed.push("render.occlusion=\"none\"");
    let plain = cumulus::render_image(ctx, &scene(&unshadowed), size).unwrap();
    let (a, b) = (black(&shaded), black(&plain));
    let on_ground = ground(&scene(overrides), size);
    let black_ground = a.iter().zip(&b).zip(&on_ground).filter(|((a, b), g)| **g && (**a || **b)).count();
    let black_shaded = a.iter().zip(&b).filter(|(a, b)| **a && !**b).count();
    let black_plain = b.iter().filter(|b| **b).count();
    let pixels = size[0] * size[1];
    eprintln!("{overrides:?} at {}x{}: {black_shaded} of {pixels} black with occlusion only, {black_plain} black without occlusion", size[0], size[1]);
    assert_eq!(non_finite(&shaded), 0, "{overrides:?}: NaN or Inf with occlusion");
    assert_eq!(non_finite(&plain), 0, "{overrides:?}: NaN or Inf without occlusion");
    assert_eq!(black_ground, 0, "{overrides:?}: {black_ground} pixels of sunlit ground exactly black");
    assert!(!lit || black_plain == 0, "{overrides:?}: {black_plain} of {pixels} pixels exactly black without occlusion");
    assert_eq!(black_shaded, 0, "{overrides:?}: {black_shaded} of {pixels} pixels exactly black with occlusion only");
    (black_shaded, black_plain)
}

#[test]
fn many_particles_per_tile_are_not_black() {
    let Some(ctx) = context() else { return };
    check(&ctx, &["clouds.rings=5", "clouds.coverage=1"], [64, 36], true);
    check(&ctx, &["render.cloud_scale=4", "clouds.rings=5", "clouds.coverage=1"], [128, 72], true);
}

#[test]
fn the_widest_field_of_view_is_not_black() {
    let Some(ctx) = context() else { return };
    check(&ctx, &["camera.fov_y_deg=170"], [256, 144], true);
}

#[test]
fn cameras_looking_down_from_high_up_are_not_black() {
    let Some(ctx) = context() else { return };
    for altitude in ["30000", "40000"] {
        let position = format!("camera.position_m=[0,{altitude},0]");
        check(&ctx, &[&position, "camera.pitch_deg=-89.9"], [64, 36], true);
    }
}

#[test]
fn every_documented_altitude_renders_up_and_down() {
    let Some(ctx) = context() else { return };
    for altitude in ["10000", "30000", "50000", "100000"] {
        let position = format!("camera.position_m=[0,{altitude},0]");
        // Looking down sees only the lit ground and clouds; up and across, from above most of
        // the air, space is black.
        check(&ctx, &[&position, "camera.pitch_deg=-89.9"], [64, 36], true);
        check(&ctx, &[&position, "camera.pitch_deg=-89.9", "clouds.coverage=0"], [64, 36], true);
        check(&ctx, &[&position, "camera.pitch_deg=8"], [64, 36], false);
        check(&ctx, &[&position, "camera.pitch_deg=89.9"], [64, 36], false);
    }
}

/// Without particles near the camera (coverage 0, from any altitude) the light view's bounds
/// stay empty; the frame must still show the sunlit ground, never black.
#[test]
fn an_empty_light_view_casts_no_black() {
    let Some(ctx) = context() else { return };
    for altitude in ["300", "10000", "50000", "100000"] {
        let position = format!("camera.position_m=[0,{altitude},0]");
        check(&ctx, &[&position, "camera.pitch_deg=-89.9", "clouds.coverage=0"], [64, 36], true);
    }
}

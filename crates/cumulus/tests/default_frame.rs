//! The default scene, rendered small on whatever adapter is present (the software GPU in CI), is
//! plausible by measurement: finite everywhere, zenith bluer than the horizon, the sun disk where
//! the camera should see it, the ground below the horizon.

use cumulus_core::Scene;
use cumulus_core::scene::LightTerm;
use glam::Vec3;

mod common;
use common::context;

const SIZE: [u32; 2] = [160, 90];

/// The default scene's sky, sun and ground: clouds off, so the atmosphere is what is checked.
fn default_scene(overrides: &[&str]) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let overrides: Vec<String> =
        std::iter::once("clouds.enabled=false").chain(overrides.iter().copied()).map(|s| s.to_string()).collect();
    Scene::load(std::path::Path::new(path), &overrides).expect("default scene loads")
}

fn pixel(img: &cumulus::Image, x: u32, y: u32) -> [f32; 4] {
    img.hdr[(y * img.size[0] + x) as usize]
}

/// Mean radiance of row y.
fn row_mean(img: &cumulus::Image, y: u32) -> Vec3 {
    let sum: Vec3 = (0..img.size[0]).map(|x| Vec3::from_slice(&pixel(img, x, y)[..3])).sum();
    sum / img.size[0] as f32
}

/// Where direction `dir` lands on the image of `scene`'s camera (pixel coordinates), if in front.
fn project(scene: &Scene, dir: Vec3) -> Option<(f32, f32)> {
    let (forward, right, up) = scene.camera.basis();
    let tan_half = scene.camera.tan_half_fov_y();
    let aspect = SIZE[0] as f32 / SIZE[1] as f32;
    let z = dir.dot(forward);
    if z <= 0.0 {
        return None;
    }
    let ndc_x = dir.dot(right) / z / (tan_half * aspect);
    let ndc_y = dir.dot(up) / z / tan_half;
    Some(((ndc_x + 1.0) * 0.5 * SIZE[0] as f32, (1.0 - ndc_y) * 0.5 * SIZE[1] as f32))
}

#[test]
fn default_scene_is_finite_and_sky_is_bluer_at_the_zenith() {
    let Some(ctx) = context() else { return };
    // Look up steeply so the top rows are near the zenith and the horizon is in view.
    let scene = default_scene(&["camera.pitch_deg=30", "camera.fov_y_deg=70"]);
    let img = cumulus::render_image(&ctx, &scene, SIZE, &mut common::luts()).unwrap();
    assert!(img.hdr.iter().flatten().all(|v| v.is_finite()), "NaN or Inf in the HDR image");
    assert!(img.hdr.iter().all(|p| p[..3].iter().all(|&v| v >= 0.0)), "negative radiance");
    let (_, horizon_y) = project(&scene, Vec3::new(0.0, 0.0, -1.0)).unwrap();
    let top = row_mean(&img, 0);
    let near_horizon = row_mean(&img, horizon_y as u32 - 2);
    let blueness = |c: Vec3| c.z / c.x;
    eprintln!(
        "zenith {top} (b/r {:.2}), near horizon {near_horizon} (b/r {:.2})",
        blueness(top),
        blueness(near_horizon)
    );
    assert!(
        blueness(top) > 1.3 * blueness(near_horizon),
        "zenith blue/red {:.2} should exceed the horizon's {:.2}",
        blueness(top),
        blueness(near_horizon)
    );
    // The sky is brighter toward the horizon than at the zenith (Rayleigh optical depth grows).
    assert!(near_horizon.length() > top.length());
}

#[test]
fn sun_disk_is_where_the_camera_sees_it() {
    let Some(ctx) = context() else { return };
    // Turn the camera toward the default sun (elevation 40, azimuth 150) and offset it in view.
    let scene = default_scene(&["camera.yaw_deg=140", "camera.pitch_deg=35"]);
    let img = cumulus::render_image(&ctx, &scene, SIZE, &mut common::luts()).unwrap();
    let (sx, sy) = project(&scene, scene.sun.direction()).expect("sun in front of the camera");
    let (mut best, mut best_at) = (0.0f32, (0, 0));
    for y in 0..SIZE[1] {
        for x in 0..SIZE[0] {
            let l = pixel(&img, x, y)[1];
            if l > best {
                best = l;
                best_at = (x, y);
            }
        }
    }
    let (bx, by) = (best_at.0 as f32 + 0.5, best_at.1 as f32 + 0.5);
    assert!(
        (bx - sx).abs() <= 1.0 && (by - sy).abs() <= 1.0,
        "brightest pixel at ({bx}, {by}); the sun projects to ({sx:.1}, {sy:.1})"
    );
    // The disk outshines the sky around it by orders of magnitude, and it keeps its energy when
    // smaller than a pixel: the pixels around it sum to about the sun's illuminance times the
    // transmittance (between 0.6 and 1 at 40 degrees), divided by the pixel solid angle.
    let sky = pixel(&img, (sx as u32).saturating_sub(6), sy as u32)[1];
    assert!(best > 1000.0 * sky, "sun {best} vs nearby sky {sky}");
    let pixel_angle = 2.0 * (scene.camera.fov_y_deg.to_radians() * 0.5).tan() / SIZE[1] as f32;
    let mut energy = 0.0;
    for y in by as u32 - 2..=by as u32 + 2 {
        for x in bx as u32 - 2..=bx as u32 + 2 {
            energy += (pixel(&img, x, y)[1] - sky) * pixel_angle * pixel_angle;
        }
    }
    let ratio = energy / scene.sun.illuminance_lux;
    eprintln!(
        "sun at ({bx}, {by}) vs projected ({sx:.1}, {sy:.1}); {best:.3e} vs sky {sky:.3e}; energy ratio {ratio:.3}"
    );
    assert!((0.6..1.0).contains(&ratio), "sun disk carries {ratio:.3} of the top-of-atmosphere illuminance");
}

#[test]
fn ground_lies_below_the_horizon() {
    let Some(ctx) = context() else { return };
    let scene = default_scene(&["camera.pitch_deg=0"]);
    let img = cumulus::render_image(&ctx, &scene, SIZE, &mut common::luts()).unwrap();
    // Pitch 0 puts the horizon at mid-height (dipped by a fraction of a pixel at 300 m).
    let (_, horizon_y) = project(&scene, Vec3::new(0.0, 0.0, -1.0)).unwrap();
    let ground = row_mean(&img, SIZE[1] - 1);
    let sky = row_mean(&img, horizon_y as u32 - 3);
    // Grey ground (albedo 0.3) lit by the yellowed sun is much redder than the blue sky,
    // and uniform across the row.
    assert!(ground.x / ground.z > 1.2 * sky.x / sky.z, "ground {ground} vs sky {sky}");
    for y in horizon_y as u32 + 2..SIZE[1] {
        let row = row_mean(&img, y);
        assert!(row.x / row.z > sky.x / sky.z, "row {y} below the horizon looks like sky: {row}");
    }
    for y in 0..horizon_y as u32 - 1 {
        let row = row_mean(&img, y);
        assert!(row.z > row.x, "row {y} above the horizon should be blue sky: {row}");
    }
}

#[test]
fn default_scene_with_clouds_is_finite_and_has_clouds() {
    let Some(ctx) = context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let cloudy =
        Scene::load(std::path::Path::new(path), &["clouds.lut_quality=low".to_owned()]).expect("default scene loads");
    let clear = default_scene(&[]);
    let with = cumulus::render_image(&ctx, &cloudy, SIZE, &mut common::luts()).unwrap();
    let without = cumulus::render_image(&ctx, &clear, SIZE, &mut common::luts()).unwrap();
    assert!(with.hdr.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)), "no NaN, Inf or negative radiance");
    // Clouds change a good part of the sky above the horizon.
    let changed = (0..SIZE[1] / 3)
        .flat_map(|y| (0..SIZE[0]).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (a, b) = (Vec3::from_slice(&pixel(&with, x, y)[..3]), Vec3::from_slice(&pixel(&without, x, y)[..3]));
            (a - b).length() > 0.05 * b.length()
        })
        .count();
    assert!(changed > (SIZE[0] * SIZE[1] / 3) as usize / 5, "{changed} sky pixels changed by clouds");
}

#[test]
fn half_resolution_clouds_upsample_close_to_full_resolution() {
    let Some(ctx) = context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let at = |scale: u32| {
        let s = Scene::load(
            std::path::Path::new(path),
            &["clouds.lut_quality=low".to_owned(), format!("render.cloud_scale={scale}")],
        )
        .unwrap();
        cumulus::render_image(&ctx, &s, SIZE, &mut common::luts()).unwrap()
    };
    let (full, half) = (at(1), at(2));
    let (mut diff, mut total) = (0.0f64, 0.0f64);
    for (a, b) in full.hdr.iter().zip(&half.hdr) {
        assert!(b.iter().all(|c| c.is_finite()));
        for k in 0..3 {
            diff += f64::from((a[k] - b[k]).abs());
            total += f64::from(a[k]);
        }
    }
    let relative = diff / total;
    eprintln!("half-resolution clouds: mean relative difference {relative:.4}");
    // Measured 0.068 on the billowed particles of 150 m cells (docs/clouds.md), whose billows at
    // 160x90 are finer than the half-resolution cloud targets' texels; under 0.05 on the smooth
    // particles of 200 m cells before.
    assert!(relative < 0.08, "{relative}");
}

#[test]
fn occlusion_none_removes_the_cloud_shadows() {
    let Some(ctx) = context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    // From above, looking down at the ground under the clouds.
    let at = |occlusion: &str| {
        let sets = [
            "clouds.lut_quality=low".to_owned(),
            "camera.position_m=[0, 6000, 0]".to_owned(),
            "camera.pitch_deg=-60".to_owned(),
            format!("render.occlusion=\"{occlusion}\""),
        ];
        let s = Scene::load(std::path::Path::new(path), &sets).unwrap();
        let img = cumulus::render_image(&ctx, &s, SIZE, &mut common::luts()).unwrap();
        // The darkest tenth of the view: the ground in the clouds' shadows. (The clouds
        // themselves are brighter with occlusion on: the cloud under a particle reflects light
        // back up to it, field::transport.)
        let mut sums: Vec<f64> = img.hdr.iter().map(|p| f64::from(p[0] + p[1] + p[2])).collect();
        sums.sort_by(f64::total_cmp);
        sums[sums.len() / 10]
    };
    let (tiling, none) = (at("tiling"), at("none"));
    eprintln!("darkest tenth from above: tiling {tiling:.1}, none {none:.1}");
    // Measured 1.10 (the shadows now hold the light the clouds transmit diffusely and the sky).
    assert!(none > 1.05 * tiling, "without occlusion the shadowed ground is lit: {none} vs {tiling}");
}

#[test]
fn light_shafts_darken_the_air_in_cloud_shadow_only() {
    let Some(ctx) = context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let mean = |sets: &[&str]| {
        let mut all = vec![
            "clouds.lut_quality=low".to_owned(),
            "sun.elevation_deg=12".to_owned(),
            "sun.azimuth_deg=20".to_owned(),
        ];
        all.extend(sets.iter().map(|s| (*s).to_owned()));
        let img = cumulus::render_image(
            &ctx,
            &Scene::load(std::path::Path::new(path), &all).unwrap(),
            SIZE,
            &mut common::luts(),
        )
        .unwrap();
        assert!(img.hdr.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)));
        img.hdr.iter().map(|p| f64::from(p[0] + p[1] + p[2])).sum::<f64>() / img.hdr.len() as f64
    };
    let (on, off) = (mean(&[]), mean(&["render.light_shafts=false"]));
    eprintln!("mean radiance with shafts {on:.1}, without {off:.1}");
    assert!(on < off, "shadowed air scatters less: {on} vs {off}");
    // Without occlusion there are no shadows, so shafts change nothing.
    let (on, off) =
        (mean(&["render.occlusion=\"none\""]), mean(&["render.occlusion=\"none\"", "render.light_shafts=false"]));
    assert!((on - off).abs() <= 1e-6 * off, "{on} vs {off}");
}

#[test]
fn the_light_terms_add_up_to_the_whole_frame() {
    let Some(ctx) = context() else { return };
    // From above the layer: sunlit tops, shadowed flanks and cloud over the ground, where every
    // term is large somewhere.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/above.toml");
    let render = |term: LightTerm| {
        let overrides = vec![format!("render.light_term={}", term.name())];
        let scene = Scene::load(std::path::Path::new(path), &overrides).expect("above scene loads");
        cumulus::render_image(&ctx, &scene, SIZE, &mut common::luts()).unwrap()
    };
    let frames: Vec<(LightTerm, cumulus::Image)> = LightTerm::ALL.iter().map(|&t| (t, render(t))).collect();
    let frame = |term: LightTerm| &frames.iter().find(|(t, _)| *t == term).unwrap().1;
    let (whole, none) = (frame(LightTerm::All), frame(LightTerm::None));
    // Each term alone is drawn with the clouds' whole opacity: what lies behind them and the
    // air in front are in every frame, so the three terms' frames less twice the frame without
    // the clouds' light are the whole frame (to the cloud target's half floats).
    let terms = [LightTerm::Beam, LightTerm::DiffusedSun, LightTerm::SkyGround];
    let mut cloud_light = [0.0f64; 3];
    let mut worst = 0.0f32;
    for (i, (w, n)) in whole.hdr.iter().zip(&none.hdr).enumerate() {
        for c in 0..3 {
            let sum: f32 = terms.iter().map(|&t| frame(t).hdr[i][c]).sum::<f32>() - 2.0 * n[c];
            worst = worst.max((sum - w[c]).abs() / w[c].max(1.0));
        }
        for (k, &t) in terms.iter().enumerate() {
            cloud_light[k] += f64::from(frame(t).hdr[i][1] - n[1]);
        }
    }
    assert!(worst < 0.005, "the terms' sum differs from the whole frame by {worst} of it");
    // And each term is some of the clouds' light (none is drawn as nothing or twice).
    let total: f64 = cloud_light.iter().sum();
    for (k, &t) in terms.iter().enumerate() {
        assert!(cloud_light[k] > 0.05 * total, "{} holds {:.3} of the clouds' light", t.name(), cloud_light[k] / total);
    }
}

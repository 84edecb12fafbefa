//! The plugin in a real Bevy app on the software GPU: a headless camera with `Clouds` renders the
//! default scene into an image. Without meshes it matches `cumulus render` of the same scene;
//! with the examples' meshes, the tower and the apron hide the sky and ground behind them and
//! leave the rest of the image as it was; no frame has black tiles.

#[path = "../examples/common/mod.rs"]
mod common;

use common::Extras;
use cumulus::gpu::GpuContext;
use cumulus_bevy::Clouds;
use std::time::Duration;

const SIZE: [u32; 2] = [320, 180];

/// Mean absolute difference (8-bit codes, RGB) between two images over the pixels `keep` picks.
fn mean_difference(a: &[u8], b: &[u8], keep: impl Fn(usize, usize) -> bool) -> f64 {
    let (mut sum, mut n) = (0u64, 0u64);
    for y in 0..SIZE[1] as usize {
        for x in 0..SIZE[0] as usize {
            if keep(x, y) {
                let i = 4 * (y * SIZE[0] as usize + x);
                sum += (0..3).map(|c| u64::from(a[i + c].abs_diff(b[i + c]))).sum::<u64>();
                n += 3;
            }
        }
    }
    sum as f64 / n.max(1) as f64
}

/// 8x8 tiles whose pixels are all black.
fn black_tiles(image: &[u8]) -> usize {
    let w = SIZE[0] as usize;
    let mut count = 0;
    for ty in 0..SIZE[1] as usize / 8 {
        for tx in 0..w / 8 {
            let black = (0..64).all(|k| {
                let i = 4 * ((ty * 8 + k / 8) * w + tx * 8 + k % 8);
                image[i..i + 3].iter().all(|&v| v == 0)
            });
            count += usize::from(black);
        }
    }
    count
}

/// Pixel of a world point seen by the scene's camera (`None` behind it).
fn pixel_of(scene: &cumulus_core::Scene, point: [f32; 3]) -> Option<(usize, usize)> {
    let f = scene.camera.forward();
    let right = f.cross(glam::Vec3::Y).normalize();
    let up = right.cross(f);
    let d = glam::Vec3::from(point) - glam::Vec3::from(scene.camera.position_m);
    let depth = d.dot(f);
    let tan = (scene.camera.fov_y_deg.to_radians() / 2.0).tan();
    let aspect = SIZE[0] as f32 / SIZE[1] as f32;
    let (u, v) = (d.dot(right) / (depth * tan * aspect), d.dot(up) / (depth * tan));
    (depth > 0.0).then(|| (((u + 1.0) / 2.0 * SIZE[0] as f32) as usize, ((1.0 - v) / 2.0 * SIZE[1] as f32) as usize))
}

#[test]
fn a_bevy_camera_draws_cumulus_clouds_behind_and_in_front_of_its_meshes() {
    let scene = common::scene_file("default", &["clouds.lut_quality=\"low\"".into(), "camera.size=[320,180]".into()]);
    let ctx = GpuContext::new().expect("a GPU adapter (the software GPU in CI)");
    let reference = cumulus::render_image(&ctx, &scene, SIZE, &mut cumulus_io::lut_cache::store()).unwrap();
    let reference: Vec<u8> = reference.ldr.iter().flatten().copied().collect();
    drop(ctx);

    let clouds = Clouds { scene: scene.clone(), time_scale: 0.0, ..Clouds::default() };
    let timeout = Duration::from_secs(900);
    let app = |extras| common::headless_app(scene.clone(), clouds.clone(), SIZE, extras);
    let plain = common::render(&mut app(Extras::default()), 3, timeout).expect("the plain frame").pixels;
    let meshes = common::render(&mut app(Extras { meshes: true, hdr: false }), 3, timeout)
        .expect("the frame with meshes")
        .pixels;
    assert_eq!(plain.len(), reference.len());

    // Bevy's camera, exposure and target against the renderer's own still of the scene: the same
    // image but for rounding in the camera's conversion (measured: 0.000 codes).
    let everywhere = mean_difference(&plain, &reference, |_, _| true);
    println!("Bevy (no meshes) vs cumulus render: mean difference {everywhere:.3} codes");
    assert!(everywhere < 0.25, "Bevy's frame differs from cumulus render by {everywhere:.3} codes on average");
    assert_eq!(black_tiles(&plain), 0, "black tiles in the plain frame");
    assert_eq!(black_tiles(&meshes), 0, "black tiles in the frame with meshes");

    // The tower (red, 3 km west and 9 km north, up to 4 km) at 700 m: below the cloud base
    // (1.5 km) and lower in the view than any cloud nearer than it, so its colour shows.
    let (tx, ty) = pixel_of(&scene, [-3000.0, 1000.0, -9000.0]).expect("the tower is ahead");
    let i = 4 * (ty * SIZE[0] as usize + tx);
    let (tower, behind) = (&meshes[i..i + 3], &plain[i..i + 3]);
    println!("tower pixel ({tx}, {ty}): {tower:?} with the mesh, {behind:?} without");
    assert!(tower[0] > tower[2] + 20, "the tower's red does not show at ({tx}, {ty}): {tower:?}");
    // Behind it lie the far clouds at the horizon and the sky: grey to blue, never red, so the
    // red is the tower's.
    assert!(behind[0] <= behind[2] + 5, "what lies behind the tower is red: {behind:?}");

    // Its top, 3.5 km up in the cloud layer, is behind the clouds between it and the camera:
    // the tower changes the image there much less than below the cloud base.
    let difference_at = |point: [f32; 3]| {
        let (x, y) = pixel_of(&scene, point).expect("ahead");
        mean_difference(&meshes, &plain, |px, py| px.abs_diff(x) <= 1 && py == y)
    };
    let (below, inside) = (difference_at([-3000.0, 1000.0, -9000.0]), difference_at([-3000.0, 3500.0, -9000.0]));
    println!("the tower changes the image by {below:.1} codes below the cloud base, {inside:.1} in the clouds");
    assert!(inside < below / 4.0, "the clouds do not hide the tower's top: {inside:.1} vs {below:.1} codes");

    // The apron (a 2.4 km square round the camera) covers the bottom rows; the sky above the
    // tower's top and the buildings is unchanged.
    let bottom = SIZE[1] as usize - 2;
    let apron = mean_difference(&meshes, &plain, |_, y| y == bottom);
    let (_, top_row) = pixel_of(&scene, [-3000.0, 4100.0, -9000.0]).expect("the tower's top is ahead");
    let sky_above = mean_difference(&meshes, &plain, |_, y| y + 4 < top_row.min(SIZE[1] as usize));
    println!("with meshes vs without: bottom row {apron:.1} codes, sky above the tower {sky_above:.2} codes");
    assert!(apron > 5.0, "the apron does not hide the ground: {apron:.1} codes of difference");
    assert!(sky_above < 1.0, "the meshes changed the sky above them by {sky_above:.2} codes");
}

/// An `Hdr` camera gets Cumulus's linear exposed radiance, which Bevy tonemaps: with no tone
/// curve on either side (Bevy's `Tonemapping::None`, Cumulus's `linear`) the images agree to
/// within the two dithers (Bevy's half a code, Cumulus's one).
#[test]
fn an_hdr_camera_gets_linear_radiance_that_bevy_tonemaps() {
    let overrides =
        ["clouds.lut_quality=\"low\"".into(), "camera.size=[320,180]".into(), "render.tonemapper=\"linear\"".into()];
    let scene = common::scene_file("default", &overrides);
    let ctx = GpuContext::new().expect("a GPU adapter (the software GPU in CI)");
    let reference = cumulus::render_image(&ctx, &scene, SIZE, &mut cumulus_io::lut_cache::store()).unwrap();
    let reference: Vec<u8> = reference.ldr.iter().flatten().copied().collect();
    drop(ctx);
    let clouds = Clouds { scene: scene.clone(), time_scale: 0.0, ..Clouds::default() };
    let mut app = common::headless_app(scene, clouds, SIZE, Extras { meshes: false, hdr: true });
    let hdr = common::render(&mut app, 3, Duration::from_secs(900)).expect("the HDR frame").pixels;
    assert_eq!(black_tiles(&hdr), 0, "black tiles in the HDR frame");
    if let Ok(dir) = std::env::var("CUMULUS_BEVY_TEST_IMAGES") {
        for (name, pixels) in [("hdr_bevy.png", &hdr), ("hdr_reference.png", &reference)] {
            image::save_buffer(format!("{dir}/{name}"), pixels, SIZE[0], SIZE[1], image::ExtendedColorType::Rgba8)
                .unwrap();
        }
    }
    let difference = mean_difference(&hdr, &reference, |_, _| true);
    println!("HDR camera, no tone curve, vs cumulus render (linear): mean difference {difference:.2} codes");
    assert!(difference < 1.0, "the HDR frame differs from cumulus render by {difference:.2} codes");
}

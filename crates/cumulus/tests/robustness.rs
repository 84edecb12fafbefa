//! Frames the scene format allows but that stress the renderer's limits: many particles in one
//! screen tile, a very wide field of view, cameras high in (or at the top of) the atmosphere.
//! Each is rendered with light occlusion and, as the stand-in ground truth of "is anything
//! there", without it (`render.occlusion = "none"` shades the same particles unshadowed, so it
//! is never black where the sky or a cloud is): a frame must have no NaN or Inf and no exactly
//! black pixel where the unshadowed frame is not black.

use cumulus_core::Scene;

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
            let ndc = [
                2.0 * (f64::from(x) + 0.5) / f64::from(size[0]) - 1.0,
                1.0 - 2.0 * (f64::from(y) + 0.5) / f64::from(size[1]),
            ];
            let dir =
                (forward.as_dvec3() + ndc[0] * tan_x * right.as_dvec3() + ndc[1] * tan_y * up.as_dvec3()).normalize();
            let t = -eye.dot(dir);
            out.push(t > 0.0 && (eye + dir * t).length() < radius * 0.998);
        }
    }
    out
}

fn scene(overrides: &[&str]) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let overrides: Vec<String> =
        std::iter::once("clouds.lut_quality=low").chain(overrides.iter().copied()).map(str::to_owned).collect();
    Scene::load(std::path::Path::new(path), &overrides).expect("scene loads")
}

/// Renders `overrides` at `size` with occlusion and without; asserts no NaN/Inf and no pixel
/// black with occlusion that is not black without it; with `lit`, no pixel black without it
/// either (the frame sees only sky, ground and clouds in daylight, no empty space above the
/// atmosphere). Returns the black counts (with occlusion only, without).
fn check(ctx: &cumulus::gpu::GpuContext, overrides: &[&str], size: [u32; 2], lit: bool) -> (usize, usize) {
    let shaded = cumulus::render_image(ctx, &scene(overrides), size, &mut common::luts()).unwrap();
    let mut unshadowed = overrides.to_vec();
    unshadowed.push("render.occlusion=\"none\"");
    let plain = cumulus::render_image(ctx, &scene(&unshadowed), size, &mut common::luts()).unwrap();
    let (a, b) = (black(&shaded), black(&plain));
    let on_ground = ground(&scene(overrides), size);
    let black_ground = a.iter().zip(&b).zip(&on_ground).filter(|((a, b), g)| **g && (**a || **b)).count();
    let black_shaded = a.iter().zip(&b).filter(|(a, b)| **a && !**b).count();
    let black_plain = b.iter().filter(|b| **b).count();
    let pixels = size[0] * size[1];
    eprintln!(
        "{overrides:?} at {}x{}: {black_shaded} of {pixels} black with occlusion only, {black_plain} black without occlusion",
        size[0], size[1]
    );
    assert_eq!(non_finite(&shaded), 0, "{overrides:?}: NaN or Inf with occlusion");
    assert_eq!(non_finite(&plain), 0, "{overrides:?}: NaN or Inf without occlusion");
    assert_eq!(black_ground, 0, "{overrides:?}: {black_ground} pixels of sunlit ground exactly black");
    assert!(
        !lit || black_plain == 0,
        "{overrides:?}: {black_plain} of {pixels} pixels exactly black without occlusion"
    );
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

/// One scene of the grid of extreme but valid inputs.
struct Case {
    altitude_m: f32,
    pitch_deg: f32,
    fov_deg: f32,
    sun_deg: f32,
    coverage: f32,
}

impl Case {
    fn overrides(&self) -> Vec<String> {
        vec![
            format!("camera.position_m=[0,{},0]", self.altitude_m),
            format!("camera.pitch_deg={}", self.pitch_deg),
            format!("camera.fov_y_deg={}", self.fov_deg),
            format!("sun.elevation_deg={}", self.sun_deg),
            format!("clouds.coverage={}", self.coverage),
        ]
    }
}

/// What the grid found.
#[derive(Default, Debug)]
struct Counts {
    scenes: usize,
    pixels: usize,
    non_finite: usize,
    black_with_occlusion_only: usize,
    black_sunlit_ground: usize,
    black_daylight: usize,
    errors: usize,
}

/// The grid's two renderers, one for the frames with occlusion and one for those without, each
/// kept from scene to scene as the viewer keeps its one (pipelines built once: a fresh renderer
/// per frame made the grid several minutes long on the software GPU), and the LUT store they
/// share (read from the cache once, not once a frame).
struct GridRenderers {
    shaded: cumulus::Renderer,
    plain: cumulus::Renderer,
    luts: cumulus::LutStore,
}

/// Renders one case with occlusion and without, adding what is wrong to `counts`: NaN or Inf
/// pixels, pixels black with occlusion that are not black without it, black sunlit ground
/// (sun above the horizon), and, in daylight from within the lower atmosphere (where every
/// view ray ends on lit sky, ground or cloud), any black pixel.
fn grid_case(
    ctx: &cumulus::gpu::GpuContext,
    renderers: &mut GridRenderers,
    overrides: &[String],
    size: [u32; 2],
    sun_deg: f32,
    altitude_m: f32,
    counts: &mut Counts,
) {
    let overrides: Vec<&str> = overrides.iter().map(String::as_str).collect();
    let mut unshadowed = overrides.clone();
    unshadowed.push("render.occlusion=\"none\"");
    let (shaded_scene, plain_scene) = (scene(&overrides), scene(&unshadowed));
    let (shaded, plain) = match (
        cumulus::render_image_with(&mut renderers.shaded, ctx, &shaded_scene, size, &mut renderers.luts),
        cumulus::render_image_with(&mut renderers.plain, ctx, &plain_scene, size, &mut renderers.luts),
    ) {
        (Ok(a), Ok(b)) => (a, b),
        (a, b) => {
            for e in [a.err(), b.err()].into_iter().flatten() {
                eprintln!("{overrides:?} at {size:?}: error: {e}");
            }
            counts.errors += 1;
            return;
        }
    };
    let (a, b) = (black(&shaded), black(&plain));
    let on_ground = ground(&shaded_scene, size);
    let before =
        (counts.non_finite, counts.black_with_occlusion_only, counts.black_sunlit_ground, counts.black_daylight);
    counts.scenes += 1;
    counts.pixels += a.len();
    counts.non_finite += non_finite(&shaded) + non_finite(&plain);
    counts.black_with_occlusion_only += a.iter().zip(&b).filter(|(a, b)| **a && !**b).count();
    if sun_deg > 0.0 {
        counts.black_sunlit_ground +=
            a.iter().zip(&b).zip(&on_ground).filter(|((a, b), g)| **g && (**a || **b)).count();
    }
    if sun_deg > 0.0 && altitude_m <= 10_000.0 {
        counts.black_daylight += b.iter().filter(|b| **b).count();
    }
    if before
        != (counts.non_finite, counts.black_with_occlusion_only, counts.black_sunlit_ground, counts.black_daylight)
    {
        eprintln!("{overrides:?} at {size:?}: {counts:?}");
    }
}

/// The grid of extreme but valid scenes (issue "no silent black frames"): camera altitude
/// 0.5 m to 100 km, pitch ±89.9°, field of view 1° to 170°, sun -10° to 90°, coverage 0 and 1,
/// the lattice up to its limits, sizes from 1 x 1 to the device's limit. CI renders every value
/// of every axis from a base scene, a fixed sample of combinations and the sizes;
/// `CUMULUS_GRID=full` renders the product of the axes' ends (scripts/extreme-grid.sh).
#[test]
fn extreme_scenes_grid() {
    let Some(ctx) = context() else { return };
    let full = std::env::var("CUMULUS_GRID").as_deref() == Ok("full");
    let altitudes = [0.5, 300.0, 1500.0, 10_000.0, 30_000.0, 100_000.0];
    let pitches = [-89.9, -30.0, 0.0, 8.0, 89.9];
    let fovs = [1.0, 60.0, 170.0];
    let suns = [-10.0, 0.0, 5.0, 90.0];
    let coverages = [0.0, 1.0];
    let base = Case { altitude_m: 300.0, pitch_deg: 8.0, fov_deg: 60.0, sun_deg: 20.0, coverage: 0.5 };
    let mut cases = Vec::new();
    if full {
        // The product of each axis's ends and one value between (the camera inside the layer,
        // level), 162 scenes.
        for altitude_m in [0.5, 1500.0, 100_000.0] {
            for pitch_deg in [-89.9, 0.0, 89.9] {
                for fov_deg in [1.0, 170.0] {
                    for sun_deg in [-10.0, 5.0, 90.0] {
                        for coverage in [0.0, 0.5, 1.0] {
                            cases.push(Case { altitude_m, pitch_deg, fov_deg, sun_deg, coverage });
                        }
                    }
                }
            }
        }
    } else {
        cases.extend(altitudes.iter().map(|&altitude_m| Case { altitude_m, ..base }));
        cases.extend(pitches.iter().map(|&pitch_deg| Case { pitch_deg, ..base }));
        cases.extend(fovs.iter().map(|&fov_deg| Case { fov_deg, ..base }));
        cases.extend(suns.iter().map(|&sun_deg| Case { sun_deg, ..base }));
        cases.extend(coverages.iter().map(|&coverage| Case { coverage, ..base }));
        // A fixed sample of combinations (a Weyl sequence over the axes' indices).
        for i in 0..12usize {
            let pick = |n: usize, k: usize| (i * k + i / 3) % n;
            cases.push(Case {
                altitude_m: altitudes[pick(altitudes.len(), 5)],
                pitch_deg: pitches[pick(pitches.len(), 3)],
                fov_deg: fovs[pick(fovs.len(), 7)],
                sun_deg: suns[pick(suns.len(), 1)],
                coverage: coverages[pick(coverages.len(), 1)],
            });
        }
    }
    let size = [32, 18];
    let mut counts = Counts::default();
    let mut renderers = GridRenderers {
        shaded: cumulus::Renderer::new(&ctx.device),
        plain: cumulus::Renderer::new(&ctx.device),
        luts: common::luts(),
    };
    for (i, case) in cases.iter().enumerate() {
        grid_case(&ctx, &mut renderers, &case.overrides(), size, case.sun_deg, case.altitude_m, &mut counts);
        if (i + 1) % 20 == 0 {
            eprintln!("{} of {} scenes: {counts:?}", i + 1, cases.len());
        }
    }
    // The lattice at its limits (the largest in CI is a quarter of the particle buffer's).
    let lattices: &[&str] = if full {
        &["clouds.rings=8", "clouds.cells_per_ring=256", "clouds.layers=4"]
    } else {
        &["clouds.rings=8", "clouds.cells_per_ring=64", "clouds.layers=8"]
    };
    let mut dense: Vec<String> = base.overrides();
    dense.extend(lattices.iter().map(|s| s.to_string()));
    dense.push("clouds.coverage=1".to_owned());
    grid_case(&ctx, &mut renderers, &dense, size, base.sun_deg, base.altitude_m, &mut counts);
    let smallest: Vec<String> = ["clouds.rings=1", "clouds.cells_per_ring=8", "clouds.layers=1"]
        .iter()
        .map(|s| s.to_string())
        .chain(base.overrides())
        .collect();
    grid_case(&ctx, &mut renderers, &smallest, size, base.sun_deg, base.altitude_m, &mut counts);
    // Sizes from one pixel to the device's limit (one row of it).
    let limit = ctx.device.limits().max_texture_dimension_2d;
    for size in [[1, 1], [7, 3], [17, 17], [1, 33], [limit, 1]] {
        grid_case(&ctx, &mut renderers, &base.overrides(), size, base.sun_deg, base.altitude_m, &mut counts);
    }
    // One pixel past it is refused with an error naming the limit, never a panic.
    let past = cumulus::render_image(&ctx, &scene(&[]), [limit + 1, 1], &mut common::luts());
    let message = past.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(message.contains("max_texture_dimension_2d"), "a size past the device limit gives: {message:?}");
    eprintln!("extreme scenes grid ({}): {counts:?}", if full { "full" } else { "CI sample" });
    assert_eq!(counts.errors, 0, "{counts:?}");
    assert_eq!(counts.non_finite, 0, "{counts:?}");
    assert_eq!(counts.black_with_occlusion_only, 0, "{counts:?}");
    assert_eq!(counts.black_sunlit_ground, 0, "{counts:?}");
    assert_eq!(counts.black_daylight, 0, "{counts:?}");
}

/// A size within the device's texture limit but beyond its memory (16384 x 16384 on the
/// software GPU) is an error naming the size and what to try, never a panic. A device that can
/// hold it renders it.
#[test]
fn a_frame_too_large_for_the_device_memory_is_an_error() {
    let Some(ctx) = context() else { return };
    let side = ctx.device.limits().max_texture_dimension_2d;
    match cumulus::render_image(&ctx, &scene(&[]), [side, side], &mut common::luts()) {
        Ok(image) => assert_eq!(image.ldr.len(), (side * side) as usize),
        Err(e) => {
            let message = e.to_string();
            assert!(matches!(e, cumulus::Error::OutOfMemory { .. }), "{message}");
            assert!(message.contains(&format!("{side}x{side}")) && message.contains("--size"), "{message}");
        }
    }
}

/// The sun's forward glow through thin, unshadowed cloud at a high sun passes the largest f16
/// of the cloud target (found by the grid: NaN where the compose pass weighed the infinity).
#[test]
fn the_brightest_cloud_glow_stays_finite() {
    let Some(ctx) = context() else { return };
    check(
        &ctx,
        &[
            "camera.position_m=[0,0.5,0]",
            "camera.pitch_deg=0",
            "camera.fov_y_deg=170",
            "sun.elevation_deg=90",
            "clouds.coverage=1",
        ],
        [32, 18],
        true,
    );
}

//! The `cumulus` command end to end, on whatever adapter is present (the software GPU in CI).

mod common;

use common::{cumulus, gpu_tests_skipped, scratch, stderr};

#[test]
fn render_writes_png_and_exr_and_nothing_else() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("render");
    let png = dir.join("sky.png");
    let exr = dir.join("sky.exr");
    let o = cumulus(&[
        "render",
        "--size",
        "64x36",
        "--set",
        "clouds.lut_quality=low",
        "-o",
        png.to_str().unwrap(),
        "--exr",
        exr.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png).expect("PNG decodes").to_rgba8();
    assert_eq!(img.dimensions(), (64, 36));
    let hdr = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| vec![[0f32; 3]; res.width() * res.height()],
        |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * 64 + pos.x()] = [r, g, b],
    )
    .expect("EXR decodes");
    let pixels = &hdr.layer_data.channel_data.pixels;
    assert_eq!(pixels.len(), 64 * 36);
    assert!(pixels.iter().flatten().all(|v| v.is_finite() && *v >= 0.0));
    // Linear radiance, not display values: the sky is thousands of cd/m^2.
    assert!(pixels[0][2] > 100.0, "EXR top-left blue {}", pixels[0][2]);
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 2, "only the two outputs, no temporary files: {names:?}");
}

#[test]
fn sunset_preset_renders() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("sunset");
    let png = dir.join("sunset.png");
    let o = cumulus(&[
        "render",
        "scenes/sunset.toml",
        "--size",
        "64x36",
        "--set",
        "clouds.lut_quality=low",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(png.exists());
}

#[test]
fn bad_scene_is_a_clear_error_and_writes_nothing() {
    let dir = scratch("bad_scene");
    let scene = dir.join("bad.toml");
    std::fs::write(&scene, "[camera]\nfov_y_deg = 500\n").unwrap();
    let png = dir.join("out.png");
    let o = cumulus(&["render", scene.to_str().unwrap(), "-o", png.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("bad.toml:2:13") && err.contains("camera.fov_y_deg") && err.contains("1..=170"), "{err}");
    assert!(!png.exists());
}

#[test]
fn bad_override_names_the_override() {
    let o = cumulus(&["render", "--set", "sun.elevation_deg=high", "-o", "/nonexistent/x.png"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--set sun.elevation_deg=high"), "{}", stderr(&o));
}

#[test]
fn bad_size_argument_is_rejected() {
    for size in ["0x10", "64", "axb", "64x-3"] {
        let o = cumulus(&["render", "--size", size]);
        assert!(!o.status.success(), "--size {size} accepted");
        assert!(stderr(&o).contains("WxH"), "--size {size}: {}", stderr(&o));
    }
}

#[test]
fn size_beyond_the_device_limit_is_an_error() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("too_big");
    let png = dir.join("big.png");
    let o = cumulus(&["render", "--size", "100000x10", "-o", png.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("100000x10") && err.contains("pixels per side"), "{err}");
    assert!(!png.exists());
}

#[test]
fn unwritable_output_is_a_clear_error() {
    if gpu_tests_skipped() {
        return;
    }
    let o = cumulus(&["render", "--size", "16x16", "-o", "/nonexistent-dir/x.png"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("/nonexistent-dir/x.png"), "{}", stderr(&o));
}

#[test]
fn bench_json_has_the_documented_keys() {
    if gpu_tests_skipped() {
        return;
    }
    let o = cumulus(&[
        "bench",
        "--size",
        "32x18",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--json",
        "--set",
        "clouds.lut_quality=low",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("bench --json prints JSON");
    for key in ["adapter", "backend", "size", "frames", "passes", "total_ms_median"] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["size"], serde_json::json!([32, 18]));
    assert_eq!(v["frames"], 3);
    let passes = v["passes"].as_array().unwrap();
    let names: Vec<&str> = passes.iter().map(|p| p["name"].as_str().unwrap()).collect();
    // The compose pass also exposes and tonemaps (one pass composes and tonemaps).
    for pass in ["transmittance_lut", "multiscattering_lut", "sky_view_lut", "aerial_perspective", "raster", "compose"]
    {
        assert!(names.contains(&pass), "pass {pass} not timed: {names:?}");
    }
    // Memory at 1080p after the tile lists have grown: every view's keys fit.
    let memory = &v["memory_1080p"];
    assert!(memory["total_bytes"].as_u64().unwrap() > 0, "{memory}");
    let keys = memory["tile_keys"].as_array().unwrap();
    assert_eq!(keys.len(), 2, "{memory}");
    for k in keys {
        assert!(k["needed"].as_u64().unwrap() <= k["capacity"].as_u64().unwrap(), "{k}");
    }
    for p in passes {
        let (min, med, max) =
            (p["ms_min"].as_f64().unwrap(), p["ms_median"].as_f64().unwrap(), p["ms_max"].as_f64().unwrap());
        assert!(min >= 0.0 && min <= med && med <= max, "{p}");
    }
}

#[test]
fn info_names_the_adapter() {
    if gpu_tests_skipped() {
        return;
    }
    let o = cumulus(&["info"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    for field in ["adapter:", "backend:", "device type:", "driver:", "features:", "max_texture_dimension_2d"] {
        assert!(out.contains(field), "info lacks {field}: {out}");
    }
}

#[test]
fn precompute_reports_stages_levels_and_previews() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("precompute");
    let o = cumulus(&["precompute", "--quality", "low", "--json", "--preview", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("precompute --json prints JSON");
    let stages: Vec<&str> = v["stages"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    for stage in
        ["optical_depth_lut", "scattering_single", "scattering_gather", "scattering_integrate", "scattering_surface"]
    {
        assert!(stages.contains(&stage), "stage {stage} missing: {stages:?}");
    }
    assert!(v["bytes"].as_u64().unwrap() > 0);
    let levels = v["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 12);
    // Two scattering slices per level and four optical-depth slices.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2 * levels.len() + 4);
}

/// `--verify` at default quality with the default (cloud-droplet) phase function meets both bars:
/// energy within 2% at every level (through the runtime lookup) and a mean relative radiance
/// error against Monte Carlo of at most 3% (measured 1.8% on lavapipe, Monte-Carlo noise 1.1%).
#[test]
fn precompute_verify_meets_the_energy_and_radiance_bars() {
    if gpu_tests_skipped() {
        return;
    }
    let o = cumulus(&["precompute", "--verify", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let energy = v["energy_ratio"].as_f64().unwrap();
    assert!((0.98..=1.02).contains(&energy), "energy ratio {energy}");
    let error = v["ms_mean_rel_error"].as_f64().unwrap();
    assert!(error <= 0.03, "mean relative error against Monte Carlo {error}");
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len() as u64, v["configurations"].as_u64().unwrap());
    for field in
        ["tau", "view_cosine", "light_cosine", "lut_single", "lut_multiple", "mc_single", "mc_multiple", "rel_error"]
    {
        assert!(samples[0][field].is_number(), "sample lacks {field}");
    }
    assert!(v["configurations"].as_u64().unwrap() >= 50);
    assert!(v["mc_mean_rel_stderr"].as_f64().unwrap() < 0.015, "Monte Carlo noise must be well under the error");
}

#[test]
fn export_writes_particles_volume_and_top_view() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("export");
    let (json, vol, top) = (dir.join("p.json"), dir.join("d.vol"), dir.join("top.png"));
    let small = ["--set", "clouds.rings=2", "--set", "clouds.cells_per_ring=16", "--set", "clouds.coverage=0.7"];
    let mut args = vec!["export", "--particles", json.to_str().unwrap(), "--volume", vol.to_str().unwrap()];
    args.extend([
        "--box=-3000,1400,-6000,3000,2600,0",
        "--res",
        "32",
        "--top-view",
        top.to_str().unwrap(),
        "--top-view-size",
        "64",
    ]);
    args.extend(small);
    let o = cumulus(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let particles = v["particles"].as_array().unwrap();
    assert!(!particles.is_empty());
    for key in ["center", "semi_axes", "rotation", "density", "morph"] {
        assert!(particles[0].get(key).is_some(), "particle has {key}");
    }
    assert_eq!(v["particles"][0]["rotation"].as_array().unwrap().len(), 4);
    assert!(
        v["scene"]["clouds"]["rings"] == 2 && v["camera"]["position"].is_array() && v["sun"]["direction"].is_array()
    );
    let rings = v["rings"].as_array().unwrap();
    let counted: u64 = rings.iter().map(|r| r["particles"].as_u64().unwrap()).sum();
    assert_eq!(counted, particles.len() as u64);
    let bytes = std::fs::read(&vol).unwrap();
    assert_eq!(&bytes[..4], b"VOL\x03");
    let res: Vec<i32> = (0..3).map(|k| i32::from_le_bytes(bytes[8 + 4 * k..12 + 4 * k].try_into().unwrap())).collect();
    assert_eq!(res, [32, 6, 32]);
    assert_eq!(bytes.len(), 48 + 4 * 32 * 6 * 32);
    let values: Vec<f32> = bytes[48..].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    assert!(values.iter().any(|&d| d > 0.0) && values.iter().all(|d| d.is_finite() && *d >= 0.0));
    assert_eq!(image::open(&top).unwrap().width(), 64);
}

#[test]
fn export_rejects_a_bad_box_and_writes_nothing() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("export_bad");
    let vol = dir.join("d.vol");
    let o = cumulus(&["export", "--volume", vol.to_str().unwrap(), "--box=0,0,0,1,-1,1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("each max must exceed its min"), "{}", stderr(&o));
    let o = cumulus(&["export", "--volume", vol.to_str().unwrap(), "--box=1,2,3"]);
    assert!(!o.status.success() && stderr(&o).contains("is not a box"), "{}", stderr(&o));
    let o = cumulus(&["export", "--volume", vol.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("--box"), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

/// `scripts/gpu-bench.sh`, the one-run benchmark for a real GPU, works here on the software GPU
/// at a small size: one JSON array with every run, one Markdown table with a row per run.
#[test]
fn the_gpu_benchmark_script_writes_its_json_and_table() {
    if gpu_tests_skipped() {
        return;
    }
    let out = scratch("gpu-bench");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let o = std::process::Command::new("bash")
        .arg(format!("{root}/scripts/gpu-bench.sh"))
        .env("CUMULUS", env!("CARGO_BIN_EXE_cumulus"))
        .env("OUT", &out)
        .env("PRESETS", "default above")
        .env("SIZES", "64x36")
        .env("FRAMES", "1")
        .env("WARMUP", "0")
        .env("TIMER", "auto")
        .output()
        .expect("bash runs");
    assert!(o.status.success(), "{}", stderr(&o));
    let runs: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("bench.json")).unwrap()).unwrap();
    let runs = runs.as_array().expect("an array of runs");
    assert_eq!(runs.len(), 2);
    for run in runs {
        assert!(run["total_ms_median"].as_f64().is_some_and(|ms| ms > 0.0), "{run}");
        assert_eq!(run["size"], serde_json::json!([64, 36]));
        assert!(!run["passes"].as_array().unwrap().is_empty());
    }
    let table = std::fs::read_to_string(out.join("bench.md")).unwrap();
    assert!(table.contains("| default | 64x36 |") && table.contains("| above | 64x36 |"), "{table}");
    assert!(table.starts_with("Adapter: "), "{table}");
}

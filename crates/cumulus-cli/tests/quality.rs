//! The renderer against the path-traced ground truth, and the comparison tools.
//!
//! `tests/data/reference/PRESET.exr` are references made by `scripts/make-test-references.sh`
//! (64x36, 128 spp, seed 1; the .json beside each records how). Each preset's `volume` frame
//! (low-quality LUTs, as the other CLI tests) must stay within the error measured for it when
//! the references were made: a regression of the renderer fails here.

mod common;

use common::{cumulus, gpu_tests_skipped, scratch, stderr};

fn reference(preset: &str) -> String {
    format!("{}/tests/data/reference/{preset}.exr", env!("CARGO_MANIFEST_DIR"))
}

/// What the quality bounds look at, from `cumulus compare --mask clouds --json`.
struct Measured {
    relmse: f64,
    flip: f64,
    block_relmse: f64,
    /// Median luminance of cloud pixels, test over reference.
    median_ratio: f64,
    /// Blue/red of cloud pixels, test over reference.
    blue_red_ratio: f64,
}

fn compare(test: &str, reference: &str) -> Measured {
    let o = cumulus(&["compare", test, reference, "--mask", "clouds", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let clouds = &v["lighting"]["clouds"];
    Measured {
        relmse: v["relmse"].as_f64().unwrap(),
        flip: v["flip_mean"].as_f64().unwrap(),
        block_relmse: v["block"]["relmse"].as_f64().unwrap(),
        median_ratio: clouds["median_luminance_ratio"].as_f64().unwrap(),
        blue_red_ratio: clouds["blue_red_ratio"].as_f64().unwrap(),
    }
}

/// The bounds each preset's volume frame must stay within against its reference (64x36,
/// low-quality LUTs, llvmpipe on Mesa 22.3): relMSE, mean FLIP and 4x4-block relMSE at most the
/// measured value plus about 10 % for other drivers, and the clouds' median luminance and
/// blue/red ratios to the reference within about 10 % of what was measured.
///
/// Measured with light between particles (docs/lighting.md), relMSE / FLIP / block relMSE /
/// median ratio / blue-red ratio: default 0.371 / 0.376 / 0.128 / 1.350 / 0.950; sunset 219 /
/// 0.395 / 28.4 / 0.972 / 0.149; overcast 0.349 / 0.353 / 0.137 / 1.377 / 0.951; flythrough
/// 0.274 / 0.351 / 0.169 / 0.885 / 1.022. Before it (no light between particles) FLIP was
/// 0.674 / 0.390 / 0.712 / 0.594. Per-pixel relMSE is mostly the references' own noise (single
/// pixels of sun paths at 128 spp), hence the block figure; on the sunset three pixels where the
/// sun disk shows through a cloud edge the reference finds opaque dominate relMSE, block relMSE
/// and blue/red (so its blue/red bound is loose), and medians run above means because the
/// references' noise is skewed.
/// Per preset: [max relMSE, max FLIP, max block relMSE], median-ratio range, blue/red range.
type Bounds = (&'static str, [f64; 3], [f64; 2], [f64; 2]);

const BOUNDS: &[Bounds] = &[
    ("default", [0.41, 0.42, 0.15], [1.2, 1.5], [0.85, 1.05]),
    ("sunset", [245.0, 0.44, 31.5], [0.87, 1.08], [0.1, 0.2]),
    ("overcast", [0.39, 0.39, 0.16], [1.24, 1.52], [0.85, 1.05]),
    ("flythrough", [0.31, 0.39, 0.19], [0.79, 0.98], [0.92, 1.13]),
];

#[test]
fn every_preset_stays_within_its_measured_error() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("quality");
    for &(preset, [max_relmse, max_flip, max_block], median, blue_red) in BOUNDS {
        let exr = dir.join(format!("{preset}.exr"));
        let png = dir.join(format!("{preset}.png"));
        let scene = format!("scenes/{preset}.toml");
        let o = cumulus(&[
            "render",
            &scene,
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
        let m = compare(exr.to_str().unwrap(), &reference(preset));
        eprintln!(
            "{preset}: relMSE {:.4} (bound {max_relmse}), FLIP {:.4} (bound {max_flip}), block relMSE {:.4} (bound {max_block}), median ratio {:.3} ({median:?}), blue/red ratio {:.3} ({blue_red:?})",
            m.relmse, m.flip, m.block_relmse, m.median_ratio, m.blue_red_ratio
        );
        assert!(m.relmse <= max_relmse, "{preset}: relMSE {} above its measured {max_relmse}", m.relmse);
        assert!(m.flip <= max_flip, "{preset}: FLIP {} above its measured {max_flip}", m.flip);
        assert!(
            m.block_relmse <= max_block,
            "{preset}: block relMSE {} above its measured {max_block}",
            m.block_relmse
        );
        assert!(
            (median[0]..=median[1]).contains(&m.median_ratio),
            "{preset}: cloud luminance ratio {} outside {median:?}",
            m.median_ratio
        );
        assert!(
            (blue_red[0]..=blue_red[1]).contains(&m.blue_red_ratio),
            "{preset}: cloud blue/red ratio {} outside {blue_red:?}",
            m.blue_red_ratio
        );
    }
}

#[test]
fn comparing_an_image_with_itself_gives_zero() {
    let r = reference("default");
    let o = cumulus(&["compare", &r, &r, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["relmse", "mape", "rmse", "flip_mean"] {
        assert_eq!(v[key].as_f64(), Some(0.0), "{key}: {v}");
    }
    assert_eq!(v["pixels"].as_u64(), Some(64 * 36));
    assert_eq!(v["block"]["relmse"].as_f64(), Some(0.0), "{v}");
    assert_eq!(v["block"]["blocks"].as_u64(), Some(16 * 9));
    assert!(v["noise_floor"].is_null(), "{v}");
    for mask in ["clouds", "opaque_clouds"] {
        let l = &v["lighting"][mask];
        assert_eq!(l["mean_luminance_ratio"].as_f64(), Some(1.0), "{mask}: {v}");
        assert_eq!(l["median_luminance_ratio"].as_f64(), Some(1.0), "{mask}: {v}");
        assert!(
            l["test"]["pixels"].as_u64().unwrap() > 0 && l["reference"]["blue_red"].as_f64().unwrap() > 0.0,
            "{mask}: {v}"
        );
    }
    let dir = scratch("compare_heatmap");
    let heat = dir.join("heat.png");
    let o = cumulus(&["compare", &r, &reference("sunset"), "--mask", "clouds", "--heatmap", heat.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&heat).expect("heat map decodes").to_rgba8();
    assert_eq!(img.dimensions(), (64, 36));
}

/// Two references of the same frame with different seeds: their own noise floor, far lower in
/// block averages than per pixel, and lighting statistics that agree to within the noise; the
/// ground mask comes from the reference's ground channel.
#[test]
fn a_second_reference_gives_the_noise_floor_and_the_ground_is_masked() {
    let dir = scratch("compare_noise_floor");
    let make = |seed: &str| {
        let out = dir.join(format!("ref{seed}.exr"));
        let o = cumulus(&[
            "reference",
            "--size",
            "32x18",
            "--spp",
            "8",
            "--seed",
            seed,
            "--set",
            "camera.pitch_deg=-5",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        out.to_str().unwrap().to_string()
    };
    let (a, b) = (make("1"), make("2"));
    let o = cumulus(&["compare", &a, &a, "--reference2", &b, "--block", "2", "--mask", "ground", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let floor = &v["noise_floor"];
    let (pixel, block) = (floor["relmse"].as_f64().unwrap(), floor["block"]["relmse"].as_f64().unwrap());
    assert!(pixel > 0.0 && block < pixel, "{v}");
    assert_eq!(floor["block"]["block"].as_u64(), Some(2));
    let ground = &v["lighting"]["ground"];
    assert!(ground["reference"]["pixels"].as_u64().unwrap() > 0, "the view shows ground: {v}");
    assert_eq!(v["pixels"], ground["reference"]["pixels"], "--mask ground keeps the ground pixels: {v}");
    // The human output names the floor.
    let o = cumulus(&["compare", &a, &a, "--reference2", &b]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("noise floor"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn bad_arguments_are_clear_errors() {
    let dir = scratch("compare_errors");
    // A file that is not an EXR.
    let junk = dir.join("junk.exr");
    std::fs::write(&junk, b"not an image").unwrap();
    let o = cumulus(&["compare", junk.to_str().unwrap(), &reference("default")]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("junk.exr"), "{}", stderr(&o));
    // Images of different sizes.
    let small = dir.join("small.exr");
    let o = cumulus(&[
        "reference",
        "--size",
        "8x4",
        "--spp",
        "1",
        "--set",
        "clouds.enabled=false",
        "-o",
        small.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = cumulus(&["compare", small.to_str().unwrap(), &reference("default")]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("same size"), "{}", stderr(&o));
    // A mask that needs an opacity channel neither image has.
    let o = cumulus(&[
        "render",
        "--size",
        "8x4",
        "--set",
        "clouds.enabled=false",
        "-o",
        dir.join("a.png").to_str().unwrap(),
        "--exr",
        dir.join("a.exr").to_str().unwrap(),
    ]);
    if o.status.success() {
        let a = dir.join("a.exr");
        let o = cumulus(&["compare", a.to_str().unwrap(), a.to_str().unwrap(), "--mask", "clouds"]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("opacity"), "{}", stderr(&o));
        let o = cumulus(&["compare", a.to_str().unwrap(), a.to_str().unwrap(), "--mask", "ground"]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("`ground` channel"), "{}", stderr(&o));
    }
    // No samples.
    let o = cumulus(&["reference", "--spp", "0", "-o", dir.join("zero.exr").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--spp 0"), "{}", stderr(&o));
    assert!(!dir.join("zero.exr").exists());
}

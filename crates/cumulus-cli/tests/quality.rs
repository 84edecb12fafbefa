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

/// relMSE and mean FLIP of `test` against `reference` over the clouds, from `cumulus compare --json`.
fn compare(test: &str, reference: &str) -> (f64, f64) {
    let o = cumulus(&["compare", test, reference, "--mask", "clouds", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    (v["relmse"].as_f64().unwrap(), v["flip_mean"].as_f64().unwrap())
}

/// The bounds each preset's volume frame must stay within: relMSE and mean FLIP measured
/// against its reference (64x36, low-quality LUTs, llvmpipe on Mesa 22.3), with a margin of
/// about 10 % for other drivers. Measured: default 0.286 / 0.674, sunset 219 / 0.390 (three
/// pixels where the sun disk shows through a cloud the reference finds opaque dominate its
/// relMSE), overcast 0.316 / 0.712, flythrough 0.295 / 0.594. The errors are large because the
/// method's clouds are about half as bright as the path-traced ones (light diffusing between
/// particles is missing); see the README's quality section.
const BOUNDS: &[(&str, f64, f64)] = &[
    ("default", 0.32, 0.71),
    ("sunset", 245.0, 0.43),
    ("overcast", 0.35, 0.75),
    ("flythrough", 0.33, 0.63),
];

#[test]
fn every_preset_stays_within_its_measured_error() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("quality");
    for &(preset, max_relmse, max_flip) in BOUNDS {
        let exr = dir.join(format!("{preset}.exr"));
        let png = dir.join(format!("{preset}.png"));
        let scene = format!("scenes/{preset}.toml");
        let o = cumulus(&["render", &scene, "--size", "64x36", "--set", "clouds.lut_quality=low", "-o", png.to_str().unwrap(), "--exr", exr.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let (relmse, flip) = compare(exr.to_str().unwrap(), &reference(preset));
        eprintln!("{preset}: relMSE {relmse:.4} (bound {max_relmse}), FLIP {flip:.4} (bound {max_flip})");
        assert!(relmse <= max_relmse, "{preset}: relMSE {relmse} above its measured {max_relmse}");
        assert!(flip <= max_flip, "{preset}: FLIP {flip} above its measured {max_flip}");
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
    let dir = scratch("compare_heatmap");
    let heat = dir.join("heat.png");
    let o = cumulus(&["compare", &r, &reference("sunset"), "--mask", "clouds", "--heatmap", heat.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&heat).expect("heat map decodes").to_rgba8();
    assert_eq!(img.dimensions(), (64, 36));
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
    let o = cumulus(&["reference", "--size", "8x4", "--spp", "1", "--set", "clouds.enabled=false", "-o", small.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = cumulus(&["compare", small.to_str().unwrap(), &reference("default")]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("same size"), "{}", stderr(&o));
    // A mask that needs an opacity channel neither image has.
    let o = cumulus(&["render", "--size", "8x4", "--set", "clouds.enabled=false", "-o", dir.join("a.png").to_str().unwrap(), "--exr", dir.join("a.exr").to_str().unwrap()]);
    if o.status.success() {
        let a = dir.join("a.exr");
        let o = cumulus(&["compare", a.to_str().unwrap(), a.to_str().unwrap(), "--mask", "clouds"]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("opacity"), "{}", stderr(&o));
    }
    // No samples.
    let o = cumulus(&["reference", "--spp", "0", "-o", dir.join("zero.exr").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--spp 0"), "{}", stderr(&o));
    assert!(!dir.join("zero.exr").exists());
}

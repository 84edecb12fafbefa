//! The renderer against the path-traced ground truth, and the comparison tools.
//!
//! `tests/data/reference/PRESET.exr` are references made by `scripts/make-test-references.sh`
//! (64x36, 256 spp, seed 1; the .json beside each records how). Each preset's `volume` frame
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
    /// Mean and median luminance of cloud pixels, test over reference.
    mean_ratio: f64,
    median_ratio: f64,
    /// Blue/red of cloud pixels, test over reference.
    blue_red_ratio: f64,
    /// Mean luminance of ground pixels, test over reference; `None` where the reference sees no
    /// ground (the view from inside the layer).
    ground_ratio: Option<f64>,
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
        mean_ratio: clouds["mean_luminance_ratio"].as_f64().unwrap(),
        median_ratio: clouds["median_luminance_ratio"].as_f64().unwrap(),
        blue_red_ratio: clouds["blue_red_ratio"].as_f64().unwrap(),
        ground_ratio: v["lighting"]["ground"]["mean_luminance_ratio"].as_f64(),
    }
}

/// The bounds one preset's volume frame must stay within against its reference.
struct Bounds {
    preset: &'static str,
    /// At most: relMSE, mean FLIP, 4x4-block relMSE.
    max_error: [f64; 3],
    /// Ranges: mean and median cloud luminance ratio, blue/red ratio, ground luminance ratio
    /// (`None`: no ground in view).
    mean: [f64; 2],
    median: [f64; 2],
    blue_red: [f64; 2],
    ground: Option<[f64; 2]>,
}

/// 64x36, low-quality LUTs, llvmpipe on Mesa 22.3, against references with the droplets'
/// forward peak truncated after the first scattering (scripts/make-test-references.sh, 256 spp;
/// against a second seed: relMSE 0.039–0.054, block relMSE 0.0018–0.0035, means within 0.7 %,
/// blue/red within 0.5 %). Before,
/// the references were 128-spp ones of the exact phase function, whose rare paths into the
/// peak toward the sun made the per-pixel relMSE mostly their noise and moved the means by
/// 5–9 % between seeds (the table of the last of those: default 0.264, 0.277, 0.042, 0.874,
/// 1.034, 1.012, 0.830; sunset 0.346, 0.394, 0.120, 0.856, 0.945, 1.019, 1.135; overcast 0.987,
/// 0.368, 0.099, 0.842, 1.149, 0.984, 0.973; flythrough 0.379, 0.323, 0.068, 0.801, 0.977,
/// 0.989, 0.944; above 0.413, 0.302, 0.066, 0.865, 1.041, 1.044, 0.934). The history of the
/// renderer's figures is in docs/lighting.md. Since then: the sun's diffused light that a sunlit
/// face sends back toward an eye on the sun's side (`transport::sun_diffuse_toward`; before:
/// default 0.090, 0.198, 0.035, 0.839, 0.847, 1.029; overcast 0.101, 0.231, 0.068, 0.765, 0.804,
/// 1.016; above 0.110, 0.234, 0.062, 0.826, 0.811, 1.063; the others unchanged). The errors'
/// bounds are the measured values plus
/// about 10 % for other drivers; the ratios' ranges about ±8 % around what was measured:
///
/// | preset | relMSE | FLIP | block relMSE | mean | median | blue/red | ground |
/// |---|---|---|---|---|---|---|---|
/// | default | 0.114 | 0.188 | 0.029 | 0.886 | 0.888 | 0.999 | 0.835 |
/// | sunset | 0.170 | 0.377 | 0.081 | 0.818 | 0.852 | 1.067 | 1.106 |
/// | overcast | 0.100 | 0.230 | 0.066 | 0.771 | 0.805 | 1.012 | 0.886 |
/// | flythrough | 0.085 | 0.212 | 0.030 | 0.825 | 0.944 | 0.989 | 0.901 |
/// | above | 0.109 | 0.209 | 0.052 | 0.885 | 0.843 | 1.030 | 0.953 |
const BOUNDS: &[Bounds] = &[
    Bounds {
        preset: "default",
        max_error: [0.126, 0.207, 0.032],
        mean: [0.82, 0.96],
        median: [0.82, 0.96],
        blue_red: [0.92, 1.08],
        ground: Some([0.77, 0.90]),
    },
    Bounds {
        preset: "sunset",
        max_error: [0.19, 0.415, 0.09],
        mean: [0.75, 0.89],
        median: [0.78, 0.92],
        blue_red: [0.98, 1.15],
        ground: Some([1.02, 1.19]),
    },
    Bounds {
        preset: "overcast",
        max_error: [0.11, 0.253, 0.073],
        mean: [0.71, 0.83],
        median: [0.74, 0.87],
        blue_red: [0.93, 1.10],
        ground: Some([0.82, 0.96]),
    },
    Bounds {
        preset: "flythrough",
        max_error: [0.094, 0.234, 0.033],
        mean: [0.76, 0.89],
        median: [0.87, 1.02],
        blue_red: [0.91, 1.07],
        ground: Some([0.83, 0.97]),
    },
    Bounds {
        preset: "above",
        max_error: [0.12, 0.23, 0.057],
        mean: [0.81, 0.96],
        median: [0.78, 0.91],
        blue_red: [0.95, 1.11],
        ground: Some([0.88, 1.03]),
    },
];

#[test]
fn every_preset_stays_within_its_measured_error() {
    if gpu_tests_skipped() {
        return;
    }
    let dir = scratch("quality");
    let within = |range: [f64; 2], v: f64| (range[0]..=range[1]).contains(&v);
    let mut failures = Vec::new();
    for b in BOUNDS {
        let preset = b.preset;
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
            "| {preset} | {:.4} | {:.4} | {:.4} | {:.3} | {:.3} | {:.3} | {} |",
            m.relmse,
            m.flip,
            m.block_relmse,
            m.mean_ratio,
            m.median_ratio,
            m.blue_red_ratio,
            m.ground_ratio.map_or("-".to_string(), |g| format!("{g:.3}"))
        );
        let [max_relmse, max_flip, max_block] = b.max_error;
        let checks = [
            (m.relmse <= max_relmse, format!("relMSE {} above {max_relmse}", m.relmse)),
            (m.flip <= max_flip, format!("FLIP {} above {max_flip}", m.flip)),
            (m.block_relmse <= max_block, format!("block relMSE {} above {max_block}", m.block_relmse)),
            (within(b.mean, m.mean_ratio), format!("mean cloud luminance ratio {} outside {:?}", m.mean_ratio, b.mean)),
            (
                within(b.median, m.median_ratio),
                format!("median cloud luminance ratio {} outside {:?}", m.median_ratio, b.median),
            ),
            (
                within(b.blue_red, m.blue_red_ratio),
                format!("blue/red ratio {} outside {:?}", m.blue_red_ratio, b.blue_red),
            ),
            (
                match (b.ground, m.ground_ratio) {
                    (Some(range), Some(g)) => within(range, g),
                    (None, None) => true,
                    _ => false,
                },
                format!("ground luminance ratio {:?} outside {:?}", m.ground_ratio, b.ground),
            ),
        ];
        failures.extend(checks.into_iter().filter(|(ok, _)| !ok).map(|(_, what)| format!("{preset}: {what}")));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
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

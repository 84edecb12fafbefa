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
/// forward peak truncated after the first scattering and the air below the clouds' top in their
/// shadows (`--air shadowed`: what the renderer's light shafts model; scripts/make-test-references.sh,
/// 256 spp; against a second seed: relMSE 0.042–0.059, sunset 0.193, whose shadowed air is one
/// point a sample; block relMSE 0.0019–0.0055, means within 0.7 %, blue/red within 0.6 %).
/// Before, the references' air was the clear sky's (`--air clear`), without the shadows the
/// renderer's shafts take out: against those the sunset, whose air toward the sun is mostly in
/// shadow, looked 0.82 as bright as the path tracer where it is 1.44 to 1.55 times (table of
/// the clear-air references, this renderer: default 0.114, 0.190, 0.030, 0.881, 0.880, 0.995,
/// 0.835; sunset 0.186, 0.420, 0.092, 0.758, 0.785, 1.151, 1.106; overcast 0.101, 0.235, 0.067,
/// 0.765, 0.801, 1.007, 0.886; flythrough 0.084, 0.212, 0.030, 0.824, 0.944, 0.988, 0.898; above
/// 0.108, 0.211, 0.052, 0.878, 0.839, 1.025, 0.951). Since then: the shafts composed as the air's
/// in-scatter is (compose.wgsl: the clouds' opacity of them in front of the clouds'
/// opacity-weighted depth, their transmittance behind; before, all in front of the nearest of
/// the pixel's texels: default 0.124, 0.187, 0.029, 0.925, 0.946, 1.049, 0.879; sunset 2.152,
/// 0.556, 0.559, 1.551, 1.636, 0.543, 1.279; overcast 0.106, 0.230, 0.060, 0.800, 0.827, 1.066,
/// 0.922; flythrough 0.089, 0.210, 0.031, 0.828, 0.951, 0.994, 0.933; above 0.114, 0.211, 0.052,
/// 0.887, 0.843, 1.033, 0.963). Then the diffused sunlight that cloud far along the sun's ray
/// lets through taken at the share `min(1, 2 sin e)` of a low sun's elevation, in the
/// particles' light and the ground's (`transport::far_diffuse_share`; the views with the sun
/// above 30° unchanged; before: default 0.122, 0.186, 0.029, 0.919, 0.938, 1.044, 0.879;
/// sunset 1.484, 0.517, 0.443, 1.438, 1.507, 0.586, 1.279; overcast 0.104, 0.227, 0.060, 0.794, 0.823, 1.060, 0.922;
/// flythrough 0.088, 0.210, 0.030, 0.827, 0.951, 0.993, 0.929; above 0.113, 0.211, 0.052, 0.881,
/// 0.839, 1.028, 0.961; after: default unchanged, sunset 0.597, 0.357, 0.147, 1.068, 0.880,
/// 0.876, 1.013). Then the light that bounces between the ground and the cloud bases in the
/// ground light the particles receive from below, as the ground pass has it (before: default
/// 0.122, 0.186, 0.029, 0.919, 0.938, 1.044, 0.879; sunset as just given; overcast 0.104, 0.227, 0.060, 0.794, 0.823, 1.060, 0.922; flythrough 0.088, 0.210, 0.030,
/// 0.827, 0.951, 0.993, 0.929; above 0.113, 0.211, 0.052, 0.881, 0.839, 1.028, 0.961). Then
/// the particles' LUTs read along their central chord for every pixel (before: default 0.126,
/// 0.182, 0.028, 0.938, 0.958, 1.035, 0.879; sunset 0.607, 0.353, 0.147, 1.083, 0.903, 0.877,
/// 1.013; overcast 0.103, 0.212, 0.051, 0.832, 0.866, 1.050, 0.922; flythrough 0.091, 0.210,
/// 0.030, 0.839, 0.967, 0.992, 0.930; above 0.119, 0.208, 0.053, 0.895, 0.859, 1.024, 0.961).
/// Then the diffused sunlight shared between neighbouring particles through a grid (before:
/// default 0.134, 0.181, 0.028, 0.974, 1.002, 1.011, 0.879; sunset 0.616, 0.354, 0.151, 1.086,
/// 0.903, 0.871, 1.013; overcast 0.101, 0.204, 0.045, 0.852, 0.885, 1.042, 0.922; flythrough
/// 0.088, 0.204, 0.025, 0.871, 0.995, 0.985, 0.931; above 0.119, 0.202, 0.049, 0.929, 0.892,
/// 1.006, 0.962). Then the shafts in front of the clouds taken out per cloud texel by the tile
/// passes instead of per pixel at the texels' opacity-weighted depth by the compose pass, and
/// the air's in-scatter behind the clouds read at the background pass's resolution (the others
/// within 0.001 but default's block relMSE 0.028 -> 0.028 and relMSE 0.143 -> 0.144; before:
/// sunset 0.614, 0.348, 0.147, 1.093, 0.940, 0.862, 1.013). Then the LUTs' light read once per
/// particle (overcast's block relMSE 0.036 -> 0.036, the others within 0.002) and the nearness
/// length three quarters of the layer's thickness instead of all of it (before: default 0.144,
/// 0.179, 0.028, 1.004, 1.028, 0.998, 0.879; sunset 0.682, 0.351, 0.152, 1.097, 0.927, 0.858,
/// 1.013; overcast 0.100, 0.182, 0.036, 0.900, 0.926, 1.026, 0.922; flythrough 0.089, 0.202,
/// 0.021, 0.906, 0.974, 0.979, 0.931; above 0.115, 0.186, 0.043, 0.957, 0.929, 0.998, 0.964).
/// Then the shared diffused sunlight read where each pixel sees a particle instead of at the
/// particle's two ends, in a grid 64 km across instead of 32, and the rims of particles wider
/// than its cells taking its beam (within 0.002 of without; before: default 0.129, 0.176,
/// 0.026, 0.981, 1.007, 1.009, 0.879; sunset 0.669, 0.351, 0.150, 1.082, 0.916, 0.885, 1.013;
/// overcast 0.095, 0.186, 0.036, 0.882, 0.905, 1.036, 0.922; flythrough 0.085, 0.198, 0.021,
/// 0.891, 0.948, 0.983, 0.930; above 0.108, 0.186, 0.041, 0.935, 0.908, 1.006, 0.964).
/// Then the particles near the eye taking the beam of a finer level of that grid across their
/// whole disc (docs/lighting.md, "The near grid"; flythrough's block relMSE 0.021 -> 0.020, the
/// others within 0.001; before: default 0.120, 0.176, 0.024, 0.954, 0.980, 1.023, 0.879;
/// overcast 0.092, 0.187, 0.039, 0.856, 0.883, 1.049, 0.922; flythrough 0.084, 0.199, 0.021,
/// 0.885, 0.937, 0.984, 0.929; above 0.105, 0.193, 0.044, 0.907, 0.879, 1.019, 0.963).
/// Then the cloud under each particle measured straight down as well as along the sun's ray,
/// and the diffused sunlight that escapes a shaded point sideways taken out (docs/lighting.md,
/// "The view from above: a shaded flank and the tops"; before: default 0.120, 0.177, 0.024,
/// 0.954, 0.981, 1.023, 0.879; sunset 0.668, 0.355, 0.152, 1.072, 0.902, 0.896, 1.013; overcast
/// 0.092, 0.188, 0.039, 0.857, 0.886, 1.048, 0.922; flythrough 0.083, 0.195, 0.020, 0.886,
/// 0.946, 0.985, 0.929; above 0.105, 0.194, 0.044, 0.907, 0.880, 1.019, 0.963).
/// Then a sunlit point's diffused sunlight raised toward the light of the cloud round it across
/// the sun's ray (docs/lighting.md, "The light a cloud's side lets out"; before: default 0.119,
/// 0.175, 0.022, 0.955, 0.978, 1.025, 0.879; sunset 0.661, 0.352, 0.150, 1.080, 0.895, 0.890,
/// 1.013; overcast 0.088, 0.182, 0.034, 0.866, 0.897, 1.053, 0.922; flythrough 0.073, 0.179,
/// 0.018, 0.867, 0.919, 0.994, 0.926; above 0.089, 0.181, 0.033, 0.919, 0.911, 1.020, 0.963).
/// Then the ground's light under a particle taken from the ground it sees below it instead of
/// its own shadow, and a shaded point's diffused sunlight dimmed toward an eye upstream of its
/// flow (docs/lighting.md, "The ground a particle sees, and the light a shaded side sends
/// toward the eye"; before: default 0.125, 0.172, 0.022, 0.982, 1.005, 1.012, 0.879; sunset
/// 0.661, 0.352, 0.150, 1.080, 0.895, 0.890, 1.013; overcast 0.085, 0.177, 0.030, 0.881, 0.907,
/// 1.047, 0.922; flythrough 0.073, 0.175, 0.017, 0.876, 0.926, 0.992, 0.926; above 0.088,
/// 0.169, 0.028, 0.951, 0.950, 1.006, 0.964).
/// Then the light shafts' froxel columns one per pixel at this size, as many across as at
/// 1920x1080, instead of eight pixels wide (docs/lighting.md, "Shaft columns of small images";
/// before: default 0.137, 0.159, 0.0177, 1.031, 1.089, 0.995, 0.879; sunset 0.644, 0.364, 0.153,
/// 1.055, 0.852, 0.922, 1.013; the others within 0.001 but above's block relMSE 0.0171 -> 0.0175).
/// Then the shafts through the layer's air up to its top, each point shadowed by the share of
/// its column above it (docs/lighting.md, "The air inside the layer"; before: default 0.136,
/// 0.157, 0.0160, 1.025, 1.077, 0.988, 0.879; sunset 0.551, 0.326, 0.103, 1.032, 0.850, 0.928,
/// 1.008; overcast 0.081, 0.166, 0.0239, 0.899, 0.920, 1.040, 0.922; flythrough 0.073, 0.164,
/// 0.0130, 0.899, 0.939, 0.991, 0.924; above 0.069, 0.156, 0.0175, 0.943, 0.920, 1.015, 0.965).
/// Then the light the cloud round a base returns to it, and a base's sky and ground light taken
/// with their flux toward an eye below (docs/lighting.md, "The light the cloud round a base
/// returns"; before: default 0.133, 0.156, 0.0152, 1.018, 1.070, 0.981, 0.879; sunset 0.332,
/// 0.336, 0.0925, 0.921, 0.773, 1.055, 1.008; overcast 0.080, 0.165, 0.0244, 0.895, 0.919, 1.036,
/// 0.922; flythrough 0.072, 0.166, 0.0132, 0.896, 0.935, 0.985, 0.922; above 0.069, 0.156,
/// 0.0176, 0.937, 0.912, 1.009, 0.964).
/// Then the sunlit faces' reflected light seen through the clouds' tops only (docs/lighting.md,
/// "The reflected light seen through the tops"; before: default 0.142, 0.164, 0.0185, 1.053,
/// 1.112, 0.979, 0.879; overcast 0.077, 0.172, 0.0218, 0.902, 0.919, 1.074, 0.922; above 0.073,
/// 0.148, 0.0147, 0.985, 0.972, 0.989, 0.967; the sunset and the view inside the layer unchanged).
/// Then the diffused light leaving a cloud's surface by the way it faces the eye (docs/lighting.md,
/// "The light leaving through the surface the eye sees"; before: default 0.107, 0.148, 0.0133,
/// 1.013, 1.081, 0.997, 0.879; sunset 0.335, 0.307, 0.0818, 0.977, 0.862, 1.097, 1.008; overcast
/// 0.076, 0.172, 0.0222, 0.897, 0.917, 1.077, 0.922; flythrough 0.074, 0.165, 0.0123, 0.908,
/// 0.957, 0.985, 0.923; above 0.068, 0.149, 0.0155, 0.949, 0.946, 1.005, 0.966).
/// The history of the renderer's figures is in docs/lighting.md.
/// The errors' bounds are the measured values plus about 10 % for other drivers; the ratios'
/// ranges about ±8 % around what was measured:
///
/// | preset | relMSE | FLIP | block relMSE | mean | median | blue/red | ground |
/// |---|---|---|---|---|---|---|---|
/// | default | 0.099 | 0.145 | 0.0128 | 1.009 | 1.075 | 0.999 | 0.879 |
/// | sunset | 0.334 | 0.307 | 0.0822 | 0.975 | 0.862 | 1.100 | 1.008 |
/// | overcast | 0.075 | 0.167 | 0.0203 | 0.910 | 0.932 | 1.073 | 0.922 |
/// | flythrough | 0.078 | 0.172 | 0.0132 | 0.916 | 0.998 | 0.983 | 0.923 |
/// | above | 0.068 | 0.146 | 0.0145 | 0.962 | 0.962 | 1.000 | 0.967 |
const BOUNDS: &[Bounds] = &[
    Bounds {
        preset: "default",
        max_error: [0.109, 0.160, 0.0141],
        mean: [0.93, 1.09],
        median: [0.99, 1.16],
        blue_red: [0.92, 1.08],
        ground: Some([0.80, 0.95]),
    },
    Bounds {
        preset: "sunset",
        max_error: [0.368, 0.338, 0.0904],
        mean: [0.90, 1.05],
        median: [0.79, 0.93],
        blue_red: [1.01, 1.19],
        ground: Some([0.92, 1.09]),
    },
    Bounds {
        preset: "overcast",
        max_error: [0.0825, 0.184, 0.0223],
        mean: [0.84, 0.98],
        median: [0.86, 1.01],
        blue_red: [0.99, 1.16],
        ground: Some([0.84, 1.00]),
    },
    Bounds {
        preset: "flythrough",
        max_error: [0.0853, 0.189, 0.0145],
        mean: [0.84, 0.99],
        median: [0.92, 1.08],
        blue_red: [0.90, 1.06],
        ground: Some([0.85, 1.00]),
    },
    Bounds {
        preset: "above",
        max_error: [0.0747, 0.160, 0.0160],
        mean: [0.89, 1.04],
        median: [0.89, 1.04],
        blue_red: [0.92, 1.08],
        ground: Some([0.88, 1.05]),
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

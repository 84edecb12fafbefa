//! Property tests over damaged inputs (the stable-toolchain stand-in for fuzz targets): the scene
//! parser with overrides, seeded from the presets in scenes/, and the weather-map loader, seeded
//! from PNGs of every colour type it reads. Nothing panics; every error is one bounded line;
//! what parses round-trips. `CUMULUS_FUZZ_CASES` sets the cases per target (a long run:
//! `CUMULUS_FUZZ_CASES=200000 cargo test -p cumulus-core --test fuzz --release`); the default
//! keeps the run to seconds.

use cumulus_core::Scene;
use cumulus_core::field::coverage::load_weather_map;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// Cases per target: `CUMULUS_FUZZ_CASES`, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("CUMULUS_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// The preset scene files, the corpus the mutations start from.
fn presets() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut texts: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    texts.sort();
    assert!(!texts.is_empty(), "no presets in {}", dir.display());
    texts
}

/// One edit of a byte string.
#[derive(Debug, Clone)]
enum Edit {
    /// XOR a byte at a position (a fraction of the length).
    Flip(f64, u8),
    /// Insert bytes.
    Insert(f64, Vec<u8>),
    /// Delete up to n bytes.
    Delete(f64, usize),
    /// Repeat a span n times.
    Repeat(f64, usize, usize),
    /// Cut the text there.
    Truncate(f64),
}

/// Fragments that make TOML and scene values interesting.
const FRAGMENTS: &[&str] = &[
    "=",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    ",",
    ".",
    "\"",
    "'",
    "\"\"\"",
    "\n",
    "#",
    "nan",
    "inf",
    "-inf",
    "+inf",
    "1e39",
    "-1e39",
    "1e-45",
    "0",
    "-0",
    "18446744073709551616",
    "-9223372036854775809",
    "true",
    "[camera]",
    "[clouds]",
    "[render]",
    "[sun]",
    "size = [0, 0]",
    "size = [16385, 1]",
    "weather_map = 5",
    "weather_map = []",
    "weather_map = \"\"",
    "rings = 9",
    "\u{0}",
    "\u{feff}",
    "é",
    "\\u0000",
    "1979-05-27T07:32:00Z",
];

fn edit() -> impl Strategy<Value = Edit> {
    let at = 0.0..1.0f64;
    prop_oneof![
        (at.clone(), any::<u8>()).prop_map(|(a, b)| Edit::Flip(a, b)),
        (at.clone(), prop::sample::select(FRAGMENTS)).prop_map(|(a, f)| Edit::Insert(a, f.as_bytes().to_vec())),
        (at.clone(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(a, b)| Edit::Insert(a, b)),
        (at.clone(), 1..64usize).prop_map(|(a, n)| Edit::Delete(a, n)),
        (at.clone(), 1..32usize, 1..4usize).prop_map(|(a, len, n)| Edit::Repeat(a, len, n)),
        at.prop_map(Edit::Truncate),
    ]
}

fn apply(bytes: &mut Vec<u8>, edit: &Edit) {
    let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len);
    match edit {
        Edit::Flip(f, b) if !bytes.is_empty() => {
            let i = at(*f, bytes.len() - 1);
            bytes[i] ^= b;
        }
        Edit::Flip(..) => {}
        Edit::Insert(f, b) => {
            let i = at(*f, bytes.len());
            bytes.splice(i..i, b.iter().copied());
        }
        Edit::Delete(f, n) => {
            let i = at(*f, bytes.len());
            let end = (i + n).min(bytes.len());
            bytes.drain(i..end);
        }
        Edit::Repeat(f, len, n) => {
            let i = at(*f, bytes.len());
            let end = (i + len).min(bytes.len());
            let span = bytes[i..end].to_vec();
            for _ in 0..*n {
                bytes.splice(end..end, span.iter().copied());
            }
        }
        Edit::Truncate(f) => {
            let i = at(*f, bytes.len());
            bytes.truncate(i);
        }
    }
}

/// Key paths for overrides: real ones, near misses and nonsense.
const KEYS: &[&str] = &[
    "camera.position_m",
    "camera.pitch_deg",
    "camera.fov_y_deg",
    "camera.size",
    "camera.look_at_m",
    "camera.yaw_deg",
    "sun.elevation_deg",
    "sun.illuminance_lux",
    "clouds.coverage",
    "clouds.rings",
    "clouds.cells_per_ring",
    "clouds.layers",
    "clouds.weather_map",
    "clouds.enabled",
    "clouds.seed",
    "render.cloud_scale",
    "render.tonemapper",
    "render.mode",
    "render.occlusion",
    "atmosphere.top_radius_m",
    "atmosphere.planet_radius_m",
    "ground.albedo",
    "camera",
    "clouds",
    "camera.size.x",
    "nope.key",
    "camera.nope",
    "",
    ".",
    "a..b",
    "camera. pitch_deg",
    "camera.pitch_deg.deeper",
];

/// Override values: valid, out of range, wrong types, malformed TOML.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1e9",
    "nan",
    "inf",
    "[0,100000,0]",
    "[1,2]",
    "[1,2,3,4]",
    "[0, 0.5, 0]",
    "\"agx\"",
    "agx",
    "filmic",
    "true",
    "{a=1}",
    "[[1]]",
    "[",
    "\"unterminated",
    "'x'",
    "1979-05-27",
    "170",
    "1",
    "89.9",
    "-89.9",
    "16384",
    "[16384,16384]",
    "[0,0]",
    "x=y",
    "== =",
    "\u{0}",
    "é",
];

fn override_text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (prop::sample::select(KEYS), prop::sample::select(VALUES)).prop_map(|(k, v)| format!("{k}={v}")),
        1 => "[ -~]{0,40}",
        1 => (prop::sample::select(KEYS), 2000..20000usize).prop_map(|(k, n)| format!("{k}=\"{}\"", "x".repeat(n))),
    ]
}

/// The checks every parse result passes: an error is one line of bounded length (long values
/// are cut); a scene parses back from its own TOML.
fn check_parse(text: &str, overrides: &[String]) -> Result<(), TestCaseError> {
    match Scene::parse(text, "fuzz.toml", overrides) {
        Ok(scene) => {
            let again = Scene::parse(&scene.to_toml_string(), "again", &[]);
            prop_assert_eq!(again.ok(), Some(scene), "a parsed scene must round-trip through its TOML");
        }
        Err(e) => {
            let message = e.to_string();
            prop_assert!(!message.is_empty());
            prop_assert!(
                message.chars().count() < 4000,
                "error of {} characters: {}...",
                message.len(),
                &message[..200]
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(3000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_presets_with_overrides_never_panic(seed in any::<prop::sample::Index>(), edits in prop::collection::vec(edit(), 0..6), overrides in prop::collection::vec(override_text(), 0..4)) {
        let corpus = presets();
        let mut bytes = corpus[seed.index(corpus.len())].clone().into_bytes();
        for e in &edits {
            apply(&mut bytes, e);
        }
        // The parser takes text; a file that is not UTF-8 is refused by the reader before it.
        let text = String::from_utf8_lossy(&bytes);
        check_parse(&text, &overrides)?;
    }
}

/// A PNG of `width` x `height` of colour type `kind` (grey, grey + alpha, RGB, RGBA; 8 or 16
/// bits) with pixels from `seed`.
fn png(kind: usize, width: u32, height: u32, seed: u32) -> Vec<u8> {
    use image::DynamicImage as D;
    let v = |x: u32, y: u32, c: u32| {
        (x.wrapping_mul(31) ^ y.wrapping_mul(17) ^ c.wrapping_mul(7) ^ seed).wrapping_mul(2654435761) >> 16
    };
    let image = match kind {
        0 => D::ImageLuma8(image::GrayImage::from_fn(width, height, |x, y| image::Luma([v(x, y, 0) as u8]))),
        1 => D::ImageLumaA8(image::GrayAlphaImage::from_fn(width, height, |x, y| {
            image::LumaA([v(x, y, 0) as u8, v(x, y, 1) as u8])
        })),
        2 => D::ImageRgb8(image::RgbImage::from_fn(width, height, |x, y| {
            image::Rgb([0, 1, 2].map(|c| v(x, y, c) as u8))
        })),
        3 => D::ImageRgba8(image::RgbaImage::from_fn(width, height, |x, y| {
            image::Rgba([0, 1, 2, 3].map(|c| v(x, y, c) as u8))
        })),
        4 => D::ImageLuma16(image::ImageBuffer::from_fn(width, height, |x, y| image::Luma([v(x, y, 0) as u16]))),
        _ => D::ImageRgba16(image::ImageBuffer::from_fn(width, height, |x, y| {
            image::Rgba([0, 1, 2, 3].map(|c| v(x, y, c) as u16))
        })),
    };
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn temp_file(bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cumulus-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(
        format!("{:?}.png", std::thread::current().id()).replace(|c: char| !c.is_ascii_alphanumeric() && c != '.', "_"),
    );
    std::fs::write(&path, bytes).unwrap();
    path
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(600), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn damaged_weather_maps_never_panic(kind in 0..6usize, width in 1..24u32, height in 1..24u32, seed in any::<u32>(), edits in prop::collection::vec(edit(), 0..4)) {
        let good = png(kind, width, height, seed);
        let mut bytes = good.clone();
        for e in &edits {
            apply(&mut bytes, e);
        }
        let path = temp_file(&bytes);
        match load_weather_map(&path) {
            Ok(map) => {
                prop_assert_eq!(map.data.len() as u64, u64::from(map.size[0]) * u64::from(map.size[1]));
                prop_assert!(map.data.iter().all(|v| (0.0..=1.0).contains(v)));
            }
            Err(e) => {
                prop_assert!(bytes != good, "an undamaged map failed: {}", e);
                prop_assert!(e.to_string().contains(&*path.to_string_lossy()), "the error names the file: {}", e);
            }
        }
    }
}

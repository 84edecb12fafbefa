//! Weather maps: good ones load and set the cover; bad ones are clear errors naming the file.

use cumulus_core::Scene;
use cumulus_core::field::CoverageMaps;
use cumulus_core::field::coverage::{WeatherMapError, load_weather_channels, load_weather_map};
use glam::Vec2;
use std::path::PathBuf;

fn temp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cumulus-weather-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn png(width: u32, height: u32, pixel: impl Fn(u32, u32) -> u8) -> Vec<u8> {
    let img = image::GrayImage::from_fn(width, height, |x, y| image::Luma([pixel(x, y)]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn a_grey_png_loads_as_cover() {
    let path = temp("ramp.png", &png(4, 2, |x, _| (x * 85) as u8));
    let map = load_weather_map(&path).unwrap();
    assert_eq!(map.size, [4, 2]);
    assert!((map.data[3] - 1.0).abs() < 1e-6 && map.data[0] == 0.0);
    assert!((map.sample(Vec2::new(0.625, 0.25)) - 2.0 / 3.0).abs() < 1e-5);
}

fn png_rgb(width: u32, height: u32, pixel: impl Fn(u32, u32) -> [u8; 3]) -> Vec<u8> {
    let img = image::RgbImage::from_fn(width, height, |x, y| image::Rgb(pixel(x, y)));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn an_rgb_map_carries_the_cloud_height_in_green() {
    let path = temp("height.png", &png_rgb(4, 1, |x, _| [200, (x * 85) as u8, 7]));
    let (cover, height) = load_weather_channels(&path, true).unwrap();
    let height = height.expect("a height map");
    assert!(cover.data.iter().all(|&c| (c - 200.0 / 255.0).abs() < 1e-6), "{:?}", cover.data);
    assert_eq!(height.size, [4, 1]);
    assert!(height.data[0] == 0.0 && (height.data[3] - 1.0).abs() < 1e-6, "{:?}", height.data);
    // Without the key the green channel is not read.
    assert!(load_weather_channels(&path, false).unwrap().1.is_none());
}

#[test]
fn a_grey_and_alpha_map_carries_the_cloud_height_in_alpha() {
    let img = image::GrayAlphaImage::from_fn(2, 1, |x, _| image::LumaA([100, if x == 0 { 0 } else { 255 }]));
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
    let path = temp("grey_alpha.png", &bytes.into_inner());
    let height = load_weather_channels(&path, true).unwrap().1.unwrap();
    assert_eq!(height.data, vec![0.0, 1.0]);
}

#[test]
fn a_grey_map_has_no_height_channel() {
    let path = temp("grey_height.png", &png(2, 2, |_, _| 100));
    let e = load_weather_channels(&path, true).unwrap_err();
    assert!(matches!(e, WeatherMapError::NoHeightChannel { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("grey_height.png") && text.contains("weather_map_height") && text.contains("green"),
        "{text}"
    );
}

#[test]
fn the_scene_resolves_the_map_beside_the_scene_file() {
    let map = temp("beside.png", &png(8, 8, |_, _| 200));
    let scene_path = map.with_file_name("beside.toml");
    std::fs::write(&scene_path, "[clouds]\nweather_map = \"beside.png\"\n").unwrap();
    let scene = Scene::load(&scene_path, &[]).unwrap();
    assert_eq!(scene.clouds.weather_map.as_deref(), Some(map.as_path()));
    let maps = CoverageMaps::new(&scene.clouds).unwrap();
    assert!(maps.user_weather && maps.weather.size == [8, 8]);
}

fn error_of(path: &std::path::Path) -> String {
    let e = load_weather_map(path).unwrap_err();
    let text = e.to_string();
    assert!(text.contains(&path.display().to_string()), "names the file: {text}");
    text
}

#[test]
fn a_missing_map_is_an_error() {
    let path = std::env::temp_dir().join("cumulus-no-such-weather-map.png");
    assert!(error_of(&path).contains("cannot read"));
}

#[test]
fn a_map_that_is_not_a_png_is_an_error() {
    let path = temp("notes.png", b"this is text, not an image");
    assert!(error_of(&path).contains("not a PNG"));
    let mut jpeg = vec![0xff, 0xd8, 0xff, 0xe0];
    jpeg.extend_from_slice(&[0; 64]);
    let text = error_of(&temp("photo.png", &jpeg));
    assert!(text.contains("not a PNG") && text.contains("Jpeg"), "{text}");
}

#[test]
fn a_truncated_png_is_an_error() {
    let bytes = png(16, 16, |x, y| (x * y) as u8);
    let path = temp("cut.png", &bytes[..bytes.len() / 2]);
    assert!(error_of(&path).contains("cannot decode"));
}

#[test]
fn a_zero_size_png_is_an_error() {
    // A valid PNG header whose IHDR says 0 x 5 pixels (the CRC covers the edited chunk).
    let mut bytes = png(1, 5, |_, _| 0);
    bytes[16..20].copy_from_slice(&0u32.to_be_bytes());
    let crc = crc(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    let path = temp("empty.png", &bytes);
    let e = load_weather_map(&path).unwrap_err();
    assert!(matches!(e, WeatherMapError::Size { .. } | WeatherMapError::Decode { .. }), "{e}");
    assert!(e.to_string().contains("empty.png"));
}

/// CRC-32 (ISO 3309) of a PNG chunk's type and data.
fn crc(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

//! Cloud cover on the ground plane: where the lattice puts cloud and how much.
//!
//! Two tileable 2D maps, both sampled bilinearly with wrapping (the GPU reads the same f32 texels
//! with `textureLoad` and filters them the same way):
//! - the **detail** map, fractal gradient noise equalised to a uniform distribution on [0, 1]: a
//!   point is cloudy where its detail value is below the local cover, so the cover is the
//!   fraction of ground under cloud;
//! - the **weather** map, the local cover: procedural large-scale noise around `coverage` by
//!   default, or the red (grey) channel of a user PNG.

use glam::Vec2;
use std::path::{Path, PathBuf};

/// Ground period of the detail map, metres.
pub const DETAIL_PERIOD_M: f32 = 16_000.0;
/// Texels per side of the detail map (62.5 m per texel).
pub const DETAIL_SIZE: u32 = 256;
/// Noise cells per detail period in the first octave: clusters of clouds about 5 km across.
const DETAIL_FREQUENCY: u32 = 3;
/// Octaves of the detail map, each of twice the frequency of the last and `DETAIL_GAIN` its
/// amplitude: from 5 km clusters to 80 m features, so the field has structure over the whole range
/// (a first octave of 1.6 km left the field white above that, a transect spectrum slope of
/// −1.0 at 1.5–6 km for sparse fields; see docs/clouds.md).
const DETAIL_OCTAVES: u32 = 6;
/// Amplitude ratio of successive detail octaves (0.6 gave more small clouds but area-perimeter
/// dimensions down to 1.24 and flatter large-scale spectra, docs/clouds.md).
const DETAIL_GAIN: f32 = 0.5;
/// Ground period of the procedural weather map, metres.
pub const WEATHER_PERIOD_M: f32 = 160_000.0;
/// Texels per side of the procedural weather map.
pub const WEATHER_SIZE: u32 = 64;
/// Noise cells per weather period in the first octave: cloud fields tens of km across.
const WEATHER_FREQUENCY: u32 = 4;
/// Swing of the procedural local cover around `coverage`.
pub const WEATHER_AMPLITUDE: f32 = 0.5;
/// Largest weather map side accepted, pixels.
pub const MAX_WEATHER_MAP_SIDE: u32 = 8192;

/// A tileable single-channel map, x fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct Map2 {
    pub size: [u32; 2],
    pub data: Vec<f32>,
}

impl Map2 {
    fn texel(&self, x: i32, y: i32) -> f32 {
        let (w, h) = (self.size[0] as i32, self.size[1] as i32);
        self.data[(x.rem_euclid(w) + w * y.rem_euclid(h)) as usize]
    }

    /// Bilinear, wrapped, at `uv` (one period per unit, texel centres at (i + 0.5)/n). Twin of
    /// `map_sample` in `field_generate.wgsl`.
    #[must_use]
    pub fn sample(&self, uv: Vec2) -> f32 {
        let t = uv * Vec2::new(self.size[0] as f32, self.size[1] as f32) - Vec2::splat(0.5);
        let base = t.floor();
        let f = t - base;
        let (x, y) = (base.x as i32, base.y as i32);
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let row = |y: i32| lerp(self.texel(x, y), self.texel(x + 1, y), f.x);
        lerp(row(y), row(y + 1), f.y)
    }
}

/// PCG hash (O'Neill 2014, the RXS-M-XS output of one LCG step): the field's only source of
/// randomness, the same in WGSL (`pcg_hash` in `field_generate.wgsl`).
#[must_use]
pub fn pcg_hash(v: u32) -> u32 {
    let state = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// Uniform in [0, 1) from a hash (its 24 high bits, exact in f32).
#[must_use]
pub fn unit(h: u32) -> f32 {
    (h >> 8) as f32 / 16_777_216.0
}

/// Tileable fractal gradient noise (Perlin 2002) on a `size`² grid: `octaves` octaves with
/// `frequency · 2^k` cells per period, random unit gradients at the lattice points, quintic
/// fades, amplitudes `gain^k`. Gradient rather than value noise: thresholded value noise shows
/// blocky, axis-aligned shapes.
fn fractal_gradient_noise(size: u32, frequency: u32, octaves: u32, gain: f32, seed: u32) -> Vec<f32> {
    let n = size as usize;
    let mut out = vec![0.0f32; n * n];
    let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    for octave in 0..octaves {
        let cells = frequency << octave;
        let key = pcg_hash(seed ^ pcg_hash(octave));
        let gradient = |x: u32, y: u32| {
            let angle = std::f32::consts::TAU * unit(pcg_hash(key ^ pcg_hash((x % cells) + cells * (y % cells))));
            Vec2::new(angle.cos(), angle.sin())
        };
        let amplitude = gain.powi(octave as i32);
        for y in 0..n {
            for x in 0..n {
                let p = (Vec2::new(x as f32, y as f32) + Vec2::splat(0.5)) / size as f32 * cells as f32;
                let (x0, y0) = (p.x.floor() as u32, p.y.floor() as u32);
                let f = p - p.floor();
                let corner = |dx: u32, dy: u32| gradient(x0 + dx, y0 + dy).dot(f - Vec2::new(dx as f32, dy as f32));
                let a = lerp(corner(0, 0), corner(1, 0), fade(f.x));
                let b = lerp(corner(0, 1), corner(1, 1), fade(f.x));
                out[x + n * y] += amplitude * lerp(a, b, fade(f.y));
            }
        }
    }
    out
}

/// Replaces every value by its rank, scaled to [0, 1] (ties by position): histogram equalisation,
/// so that the fraction of texels below `c` is `c`.
fn equalise(values: &mut [f32]) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
    let last = (values.len().max(2) - 1) as f32;
    for (rank, &i) in order.iter().enumerate() {
        values[i] = rank as f32 / last;
    }
}

/// The equalised detail map of `seed`.
#[must_use]
pub fn detail_map(seed: u32) -> Map2 {
    let mut data = fractal_gradient_noise(
        DETAIL_SIZE,
        DETAIL_FREQUENCY,
        DETAIL_OCTAVES,
        DETAIL_GAIN,
        pcg_hash(seed ^ 0x00de_7a11),
    );
    equalise(&mut data);
    Map2 { size: [DETAIL_SIZE; 2], data }
}

/// The procedural weather map of `seed`, equalised (the local cover is `coverage` plus
/// [`WEATHER_AMPLITUDE`] · (value − 0.5)).
#[must_use]
pub fn procedural_weather(seed: u32) -> Map2 {
    let mut data = fractal_gradient_noise(WEATHER_SIZE, WEATHER_FREQUENCY, 3, 0.5, pcg_hash(seed ^ 0x00ea_7e11));
    equalise(&mut data);
    Map2 { size: [WEATHER_SIZE; 2], data }
}

/// Why a weather map cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WeatherMapError {
    #[error("weather map {}: cannot read it: {error}", path.display())]
    Read { path: PathBuf, error: std::io::Error },
    #[error("weather map {}: not a PNG image ({found}); expected a PNG whose red or grey channel is the cloud cover", path.display())]
    NotPng { path: PathBuf, found: String },
    #[error("weather map {}: cannot decode the PNG: {message}", path.display())]
    Decode { path: PathBuf, message: String },
    #[error("weather map {}: {width}x{height} pixels; expected 1..={MAX_WEATHER_MAP_SIDE} pixels per side", path.display())]
    Size { path: PathBuf, width: u32, height: u32 },
    #[error("weather map {}: a grey PNG has no channel for the cloud height (clouds.weather_map_height = true); expected grey + alpha (alpha is the height), RGB or RGBA (green is the height)", path.display())]
    NoHeightChannel { path: PathBuf },
}

/// Reads a weather map: a PNG (grey, grey + alpha, RGB or RGBA, 8 or 16 bits) whose red (or grey)
/// channel, scaled to [0, 1], is the local cloud cover. Row 0 is the map's north edge (−z),
/// column 0 its west edge (−x).
///
/// # Errors
/// When the file is missing or unreadable, is not a PNG, does not decode, or has a side of 0 or
/// more than [`MAX_WEATHER_MAP_SIDE`] pixels.
pub fn load_weather_map(path: &Path) -> Result<Map2, WeatherMapError> {
    Ok(load_weather_channels(path, false)?.0)
}

/// Reads a weather map's cover (see [`load_weather_map`]) and, `with_height`, its second channel
/// scaled to [0, 1], the local cloud height: the green channel of an RGB or RGBA map, the alpha of
/// a grey + alpha one.
///
/// # Errors
/// As [`load_weather_map`]; `with_height`, also when the map is plain grey (no second channel).
pub fn load_weather_channels(path: &Path, with_height: bool) -> Result<(Map2, Option<Map2>), WeatherMapError> {
    let bytes = read_bytes_capped(path, MAX_WEATHER_MAP_BYTES)
        .map_err(|error| WeatherMapError::Read { path: path.to_path_buf(), error })?;
    let format = image::guess_format(&bytes)
        .map_err(|_| WeatherMapError::NotPng { path: path.to_path_buf(), found: "unrecognised data".into() })?;
    if format != image::ImageFormat::Png {
        return Err(WeatherMapError::NotPng { path: path.to_path_buf(), found: format!("{format:?} data") });
    }
    let decoder = image::codecs::png::PngDecoder::new(std::io::Cursor::new(&bytes))
        .map_err(|e| WeatherMapError::Decode { path: path.to_path_buf(), message: e.to_string() })?;
    let (width, height) = image::ImageDecoder::dimensions(&decoder);
    if !(1..=MAX_WEATHER_MAP_SIDE).contains(&width) || !(1..=MAX_WEATHER_MAP_SIDE).contains(&height) {
        return Err(WeatherMapError::Size { path: path.to_path_buf(), width, height });
    }
    let image = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| WeatherMapError::Decode { path: path.to_path_buf(), message: e.to_string() })?;
    let size = [width, height];
    let cover = Map2 { size, data: channel(&image, 0) };
    if !with_height {
        return Ok((cover, None));
    }
    if image.color().channel_count() < 2 {
        return Err(WeatherMapError::NoHeightChannel { path: path.to_path_buf() });
    }
    Ok((cover, Some(Map2 { size, data: channel(&image, 1) })))
}

/// Largest weather map file read, bytes (an 8192² 16-bit RGBA PNG of noise is about 512 MiB;
/// real maps are far smaller).
pub const MAX_WEATHER_MAP_BYTES: u64 = 512 << 20;

/// The bytes of the file at `path`, refused (`InvalidData`) beyond `cap` bytes: a path to a
/// device or a pipe that never ends is an error, not a growing buffer.
fn read_bytes_capped(path: &Path, cap: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {cap} bytes, more than a weather map holds"),
        ));
    }
    Ok(bytes)
}

/// Channel `k` (0: red or grey; 1: green, or the alpha of grey + alpha) scaled to [0, 1], read
/// from the decoded samples as they are: no RGBA f32 copy of the whole image (16 bytes a pixel,
/// a gigabyte for an 8192² map). `k` must be below the image's channel count.
fn channel(image: &image::DynamicImage, k: usize) -> Vec<f32> {
    use image::DynamicImage as D;
    fn every<T: Copy>(samples: &[T], channels: usize, k: usize, scale: impl Fn(T) -> f32) -> Vec<f32> {
        samples.chunks_exact(channels).map(|p| scale(p[k]).clamp(0.0, 1.0)).collect()
    }
    let byte = |v: u8| f32::from(v) / 255.0;
    let word = |v: u16| f32::from(v) / 65535.0;
    match image {
        D::ImageLuma8(i) => every(i.as_raw(), 1, k, byte),
        D::ImageLumaA8(i) => every(i.as_raw(), 2, k, byte),
        D::ImageRgb8(i) => every(i.as_raw(), 3, k, byte),
        D::ImageRgba8(i) => every(i.as_raw(), 4, k, byte),
        D::ImageLuma16(i) => every(i.as_raw(), 1, k, word),
        D::ImageLumaA16(i) => every(i.as_raw(), 2, k, word),
        D::ImageRgb16(i) => every(i.as_raw(), 3, k, word),
        D::ImageRgba16(i) => every(i.as_raw(), 4, k, word),
        // Float images: their first channels as RGBA (grey + alpha's alpha is RGBA's fourth).
        other => {
            let k = if other.color().channel_count() == 2 && k == 1 { 3 } else { k };
            other.to_rgba32f().pixels().map(|p| p.0[k].clamp(0.0, 1.0)).collect()
        }
    }
}

/// The maps of a cloud layer.
#[derive(Debug, Clone, PartialEq)]
pub struct CoverageMaps {
    pub detail: Map2,
    pub weather: Map2,
    /// Whether `weather` is a user map (its value times 2·coverage is the cover) rather than the
    /// procedural one (coverage + amplitude · (value − 0.5)).
    pub user_weather: bool,
    /// The user map's cloud height (`clouds.weather_map_height`), on the same ground as
    /// `weather`: the fraction of the layer a column may grow to (see
    /// `generate::FieldParams`). `None`: every column may grow to the whole layer.
    pub height: Option<Map2>,
}

impl CoverageMaps {
    /// The maps of a cloud layer: procedural, or with the user weather map when one is set.
    ///
    /// # Errors
    /// When the weather map cannot be used (see [`load_weather_map`]).
    pub fn new(clouds: &crate::scene::Clouds) -> Result<Self, WeatherMapError> {
        let (weather, height, user_weather) = match &clouds.weather_map {
            Some(path) => {
                let (cover, height) = load_weather_channels(path, clouds.weather_map_height)?;
                (cover, height, true)
            }
            None => (procedural_weather(clouds.seed), None, false),
        };
        Ok(Self { detail: detail_map(clouds.seed), weather, user_weather, height })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detail_map_is_uniform_and_tileable() {
        let m = detail_map(7);
        let below = m.data.iter().filter(|&&v| v < 0.3).count() as f32 / m.data.len() as f32;
        assert!((below - 0.3).abs() < 0.01, "{below}");
        // One period apart, the same value.
        let p = Vec2::new(0.123, 0.877);
        assert!((m.sample(p) - m.sample(p + Vec2::new(1.0, -2.0))).abs() < 1e-5);
        assert_eq!(m, detail_map(7));
        assert_ne!(m, detail_map(8));
    }

    #[test]
    fn bilinear_hits_texel_centres() {
        let m = Map2 { size: [2, 2], data: vec![0.0, 1.0, 2.0, 3.0] };
        assert_eq!(m.sample(Vec2::new(0.25, 0.25)), 0.0);
        assert_eq!(m.sample(Vec2::new(0.75, 0.75)), 3.0);
        assert!((m.sample(Vec2::new(0.5, 0.25)) - 0.5).abs() < 1e-6);
    }
}

//! The command line's own image files: the reference's RGBA EXR and the EXR reader, written
//! atomically with the writers the front ends share (`cumulus_io::files`).

use anyhow::Context;
use std::path::Path;

pub use cumulus_io::files::{
    ImageFormat, atomically, check_outputs, remove_temporaries, write_bytes, write_exr, write_png,
};

/// The channel of a reference EXR holding, per pixel, the fraction of its camera rays whose first
/// event was the ground (the clouds' fraction is A; the sky's is what remains).
pub const GROUND_CHANNEL: &str = "ground";

/// Writes a path-traced reference as a 32-bit float OpenEXR image: linear RGB radiance, the
/// clouds' opacity (A) and the ground's fraction ([`GROUND_CHANNEL`]), so masks are exact.
pub fn write_reference_exr(path: &Path, image: &cumulus_reference::tracer::Image) -> anyhow::Result<()> {
    use exr::prelude::*;
    atomically(path, |tmp| {
        let width = image.size[0] as usize;
        let channels = SpecificChannels::build()
            .with_channel("R")
            .with_channel("G")
            .with_channel("B")
            .with_channel("A")
            .with_channel(GROUND_CHANNEL)
            .with_pixel_fn(|at: Vec2<usize>| {
                let k = at.y() * width + at.x();
                let [r, g, b] = image.radiance[k];
                (r, g, b, image.cloud_opacity[k], image.ground_fraction[k])
            });
        Image::from_channels((width, image.size[1] as usize), channels)
            .write()
            .to_file(tmp)
            .with_context(|| format!("cannot write EXR {}", path.display()))
    })
}

/// An OpenEXR image read back: RGB and, when the file has them, its A channel and a reference's
/// ground fraction.
pub struct ExrImage {
    pub size: [u32; 2],
    pub rgb: Vec<[f32; 3]>,
    pub alpha: Option<Vec<f32>>,
    pub ground: Option<Vec<f32>>,
}

/// Reads the first layer's R, G, B (required), A and ground (optional) channels as f32.
pub fn read_exr(path: &Path) -> anyhow::Result<ExrImage> {
    use exr::prelude::*;
    struct Pixels {
        width: usize,
        rgb: Vec<[f32; 3]>,
        alpha: Vec<f32>,
        ground: Vec<f32>,
        has: [bool; 2],
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("R")
        .required("G")
        .required("B")
        .optional("A", 1.0f32)
        .optional(GROUND_CHANNEL, 0.0f32)
        .collect_pixels(
            |resolution: Vec2<usize>,
             channels: &(
                ChannelDescription,
                ChannelDescription,
                ChannelDescription,
                Option<ChannelDescription>,
                Option<ChannelDescription>,
            )| {
                let n = resolution.width() * resolution.height();
                let has = [channels.3.is_some(), channels.4.is_some()];
                Pixels {
                    width: resolution.width(),
                    rgb: vec![[0.0; 3]; n],
                    alpha: vec![1.0; n],
                    ground: vec![0.0; n],
                    has,
                }
            },
            |p: &mut Pixels, at: Vec2<usize>, (r, g, b, a, ground): (f32, f32, f32, f32, f32)| {
                let k = at.y() * p.width + at.x();
                p.rgb[k] = [r, g, b];
                p.alpha[k] = a;
                p.ground[k] = ground;
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .with_context(|| format!("cannot read {} as an OpenEXR image with R, G and B channels", path.display()))?;
    let size = image.layer_data.size;
    let pixels = image.layer_data.channel_data.pixels;
    Ok(ExrImage {
        size: [size.width() as u32, size.height() as u32],
        rgb: pixels.rgb,
        alpha: pixels.has[0].then_some(pixels.alpha),
        ground: pixels.has[1].then_some(pixels.ground),
    })
}

/// Property tests of the EXR reader over damaged files (the stable-toolchain stand-in for a
/// fuzz target): no panic, an error naming the file, or an image whose size matches its pixels.
/// `CUMULUS_FUZZ_CASES` sets the cases.
#[cfg(test)]
mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn cases(default: u32) -> u32 {
        std::env::var("CUMULUS_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("cumulus-exr-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    /// A small EXR as the CLI writes them: RGB, or a reference's RGBA with its ground channel.
    fn exr_bytes(size: [u32; 2], alpha: bool, seed: u32) -> Vec<u8> {
        let path = scratch(&format!("seed-{size:?}-{alpha}-{seed}.exr").replace([' ', ',', '[', ']'], "_"));
        let n = (size[0] * size[1]) as usize;
        let rgb: Vec<[f32; 3]> = (0..n).map(|k| [k as f32, seed as f32 * 0.5, 1e4]).collect();
        if alpha {
            let image = cumulus_reference::tracer::Image {
                size,
                radiance: rgb,
                cloud_opacity: vec![0.5; n],
                ground_fraction: vec![0.25; n],
                spp: 1,
            };
            write_reference_exr(&path, &image).unwrap();
        } else {
            let rgba: Vec<[f32; 4]> = rgb.iter().map(|p| [p[0], p[1], p[2], 1.0]).collect();
            write_exr(&path, size, &rgba).unwrap();
        }
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        bytes
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: cases(400), failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn damaged_exrs_never_panic(w in 1..12u32, h in 1..12u32, alpha in any::<bool>(), seed in 0..4u32,
                                    edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0..3u8), 1..6)) {
            let good = exr_bytes([w, h], alpha, seed);
            let mut bytes = good.clone();
            for (at, byte, kind) in &edits {
                let i = at.index(bytes.len().max(1));
                match kind {
                    0 if i < bytes.len() => bytes[i] ^= byte | 1,
                    1 => bytes.truncate(i),
                    _ => bytes.insert(i.min(bytes.len()), *byte),
                }
            }
            let path = scratch(&format!("case-{:?}.exr", std::thread::current().id()).replace(|c: char| !c.is_ascii_alphanumeric() && c != '.' && c != '-', "_"));
            std::fs::write(&path, &bytes).unwrap();
            match std::panic::catch_unwind(|| read_exr(&path)) {
                Ok(Ok(image)) => {
                    let n = (image.size[0] * image.size[1]) as usize;
                    prop_assert_eq!(image.rgb.len(), n);
                    prop_assert!(image.alpha.as_ref().is_none_or(|a| a.len() == n));
                }
                Ok(Err(e)) => prop_assert!(format!("{e:#}").contains(&*path.to_string_lossy()), "{e:#}"),
                Err(_) => prop_assert!(false, "read_exr panicked on {} damaged bytes (edits {:?})", bytes.len(), edits),
            }
        }
    }
}

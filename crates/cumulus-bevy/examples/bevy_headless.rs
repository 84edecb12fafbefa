//! Renders a Cumulus scene through Bevy without a window and writes the image as a PNG: a Bevy
//! camera with `Clouds` renders into an image, with a few meshes under and inside the cloud
//! layer, until the clouds' LUTs are built and some frames more.
//!
//! `cargo run --release -p cumulus-bevy --example bevy_headless -- [out.png] [scene] [WIDTHxHEIGHT] [frames]`
//! (defaults: `bevy_headless.png`, `default`, `640x360`, 4 frames after the clouds are ready,
//! whose mean wall-clock time it prints: the frame's cost through Bevy, clouds and meshes).

mod common;

use cumulus_bevy::Clouds;
use std::path::Path;
use std::time::Duration;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.first().map_or("bevy_headless.png", String::as_str);
    let name = args.get(1).map_or("default", String::as_str);
    let size = match args.get(2) {
        Some(text) => parse_size(text)?,
        None => [640, 360],
    };
    let frames = match args.get(3) {
        Some(text) => text
            .parse::<u32>()
            .ok()
            .filter(|n| (1..=10_000).contains(n))
            .ok_or_else(|| anyhow::anyhow!("frames {text:?}: expected a count in 1..=10000"))?,
        None => 4,
    };
    let out = cumulus_io::files::check_output(Path::new(out))?;
    let scene = common::scene_file(name, &[]);
    let clouds = Clouds { scene: scene.clone(), ..Clouds::default() };
    let mut app = common::headless_app(scene, clouds, size, common::Extras { meshes: true, hdr: false });
    let rendered = common::render(&mut app, frames, Duration::from_secs(600)).map_err(anyhow::Error::msg)?;
    let pixels: Vec<[u8; 4]> = rendered.pixels.chunks_exact(4).map(|p| [p[0], p[1], p[2], p[3]]).collect();
    cumulus_io::files::write_png(&out, size, &pixels)?;
    println!(
        "wrote {} ({}x{}); {:.1} ms a frame over {frames} frames",
        out.display(),
        size[0],
        size[1],
        rendered.frame_time.as_secs_f64() * 1e3
    );
    Ok(())
}

fn parse_size(text: &str) -> anyhow::Result<[u32; 2]> {
    let parsed = text.split_once('x').and_then(|(w, h)| Some([w.parse().ok()?, h.parse().ok()?]));
    match parsed {
        Some([w, h]) if w > 0 && h > 0 && w <= 8192 && h <= 8192 => Ok([w, h]),
        _ => anyhow::bail!("size {text:?}: expected WIDTHxHEIGHT, each 1..=8192 pixels"),
    }
}

//! Embedding the renderer in a plain wgpu program, headlessly: open a device, let the
//! `Renderer` record a frame into its encoder, read the tonemapped image back and write a PNG.
//!
//! `cargo run --release -p cumulus --example headless -- [out.png]`

use cumulus::gpu::{GpuContext, Timer};
use cumulus::{LutStore, Renderer};
use cumulus_core::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "headless.png".into());
    let ctx = GpuContext::new()?;
    // Any scene: the defaults, a little smaller, with quick LUTs.
    let scene = Scene::parse("", "example", &["camera.size=[480,270]".into(), "clouds.lut_quality=\"low\"".into()])?;
    let size = scene.camera.size;
    // The application says where particle LUTs are cached (here: in memory only).
    let mut luts = LutStore::new(None);
    let mut renderer = Renderer::new(&ctx.device);
    // Configuration (targets, cloud lattice, LUTs: may take long), then the frame's uniforms.
    renderer.configure(&ctx.device, &ctx.queue, &scene, size, &mut luts)?;
    renderer.update(&ctx.queue, &scene);
    // The application owns the encoder and the submission.
    let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("app frame") });
    renderer.render(&mut encoder, &mut Timer::disabled());
    ctx.queue.submit([encoder.finish()]);
    let ldr = renderer.ldr_texture().expect("prepared");
    let pixels = cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, ldr)?;
    image::save_buffer(&out, &pixels, size[0], size[1], image::ExtendedColorType::Rgba8)?;
    println!("wrote {out} ({}x{}) on {}", size[0], size[1], ctx.info.name);
    Ok(())
}

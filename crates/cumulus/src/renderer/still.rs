//! A still rendered headlessly and read back, for the command line, reports and tests.

use super::Renderer;
use crate::Result;
use crate::gpu::{GpuContext, Timer};
use crate::lut::LutStore;
use cumulus_core::Scene;

/// A rendered still: linear radiance and the tonemapped sRGB pixels, row-major, top row first.
pub struct Image {
    pub size: [u32; 2],
    pub hdr: Vec<[f32; 4]>,
    pub ldr: Vec<[u8; 4]>,
}

/// Renders one exact still of `scene` at `size` (particle LUTs from `luts`) and reads it back.
pub fn render_image(ctx: &GpuContext, scene: &Scene, size: [u32; 2], luts: &mut LutStore) -> Result<Image> {
    render_image_with(&mut Renderer::new(&ctx.device), ctx, scene, size, luts)
}

/// [`render_image`] with a renderer kept between stills: its pipelines are built once (most of
/// a small still's time on a software GPU), and what the scene does not change is reused.
pub fn render_image_with(
    renderer: &mut Renderer,
    ctx: &GpuContext,
    scene: &Scene,
    size: [u32; 2],
    luts: &mut LutStore,
) -> Result<Image> {
    renderer.set_hdr_output(true);
    renderer.prepare(&ctx.device, &ctx.queue, scene, size, luts)?;
    renderer.render_still(&ctx.device, &ctx.queue, &mut Timer::disabled())?;
    let what = || format!("reading back a {}x{} image", size[0], size[1]);
    let hdr = crate::gpu::scoped(&ctx.device, what, || {
        crate::gpu::read_texture_rgba32f(&ctx.device, &ctx.queue, renderer.hdr_texture().expect("prepared"))
    })?;
    let ldr_bytes = crate::gpu::scoped(&ctx.device, what, || {
        crate::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, renderer.ldr_texture().expect("prepared"))
    })?;
    Ok(Image { size, hdr, ldr: bytemuck::pod_collect_to_vec(&ldr_bytes) })
}

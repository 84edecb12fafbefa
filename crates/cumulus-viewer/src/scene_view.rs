//! The rendered scene as the window shows it: the renderer, its pass timer, and a copy of its
//! tonemapped image that egui draws. The renderer's LDR target holds sRGB-encoded values in a
//! Unorm texture, which is what egui-wgpu's shader expects of a texture (it blends in gamma
//! space), so the copy keeps that format; it is a copy so that the texture egui holds does not
//! change when the renderer recreates its targets.

use cumulus::Renderer;
use cumulus::gpu::{GpuContext, PassTiming, Timer, TimingMode};
use cumulus_core::Scene;
use std::time::Instant;

const DISPLAY_FORMAT: wgpu::TextureFormat = cumulus::renderer::LDR_FORMAT;

struct Display {
    texture: wgpu::Texture,
    id: egui::TextureId,
}

pub struct SceneView {
    pub renderer: Renderer,
    timer: Timer,
    display: Option<Display>,
    /// The scene and size of the image the renderer holds now.
    rendered: Option<(Scene, [u32; 2])>,
    /// Per-pass GPU times of the last frame (empty when timing is off).
    pub passes: Vec<PassTiming>,
    /// CPU milliseconds of the last scene frame, prepare to finished GPU work.
    pub frame_ms: f64,
    /// [kept, visible] particles of the last frame.
    pub particles: [u32; 2],
}

/// How the viewer times passes.
pub fn timer_for(ctx: &GpuContext, mode: TimingMode) -> Timer {
    match mode {
        TimingMode::Off => Timer::disabled(),
        TimingMode::Timestamps => Timer::timestamps(&ctx.device, &ctx.queue, cumulus::renderer::MAX_PASSES),
        TimingMode::Wall => Timer::wall(&ctx.device, &ctx.queue),
    }
}

/// Timestamps where they mean something; software adapters write them at record time, so
/// their per-pass numbers would be noise: those are timed by the wall clock.
pub fn default_timing(ctx: &GpuContext) -> TimingMode {
    if !ctx.has_timestamps() || ctx.info.device_type == wgpu::DeviceType::Cpu {
        TimingMode::Wall
    } else {
        TimingMode::Timestamps
    }
}

impl SceneView {
    pub fn new(ctx: &GpuContext, timing: TimingMode) -> Self {
        Self {
            renderer: Renderer::new(&ctx.device),
            timer: timer_for(ctx, timing),
            display: None,
            rendered: None,
            passes: Vec::new(),
            frame_ms: 0.0,
            particles: [0, 0],
        }
    }

    pub fn set_timing(&mut self, ctx: &GpuContext, mode: TimingMode) {
        if self.timer.mode() != mode {
            self.timer = timer_for(ctx, mode);
            self.passes.clear();
        }
    }

    pub fn timing(&self) -> TimingMode {
        self.timer.mode()
    }

    /// The scene of the image on screen.
    pub fn rendered(&self) -> Option<&(Scene, [u32; 2])> {
        self.rendered.as_ref()
    }

    /// Renders `scene` at `size` unless that is what the view already shows (or `force`), and
    /// updates the texture egui draws. Returns whether a frame was rendered.
    ///
    /// Like `cumulus render`, the frame is an exact still (`Renderer::render_still`), so the
    /// image is the same as the command line's.
    pub fn render(
        &mut self,
        ctx: &GpuContext,
        egui: &mut egui_wgpu::Renderer,
        scene: &Scene,
        size: [u32; 2],
        force: bool,
        luts: &mut cumulus::LutStore,
    ) -> cumulus::Result<bool> {
        if !force && self.rendered.as_ref().is_some_and(|(s, at)| s == scene && *at == size) {
            return Ok(false);
        }
        let (device, queue) = (&ctx.device, &ctx.queue);
        let start = Instant::now();
        // Forget the old image first: if this frame fails, nothing claims to show `scene`.
        self.rendered = None;
        self.renderer.prepare(device, queue, scene, size, luts)?;
        self.renderer.render_still(device, queue, &mut self.timer)?;
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cumulus.viewer.display") });
        self.copy_to_display(device, egui, &mut encoder, size);
        queue.submit([encoder.finish()]);
        self.passes = self.timer.read(device)?;
        self.particles = self.renderer.particle_counts();
        self.frame_ms = start.elapsed().as_secs_f64() * 1e3;
        self.rendered = Some((scene.clone(), size));
        Ok(true)
    }

    /// Records the copy of the LDR image into the display texture, (re)creating it and its
    /// egui registration when the size changes.
    fn copy_to_display(
        &mut self,
        device: &wgpu::Device,
        egui: &mut egui_wgpu::Renderer,
        encoder: &mut wgpu::CommandEncoder,
        size: [u32; 2],
    ) {
        let Some(ldr) = self.renderer.ldr_texture() else { return };
        let extent = wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 };
        if self.display.as_ref().is_none_or(|d| d.texture.size() != extent) {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("cumulus.viewer.display"),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DISPLAY_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            let id = match self.display.take() {
                Some(old) => {
                    egui.update_egui_texture_from_wgpu_texture(device, &view, wgpu::FilterMode::Linear, old.id);
                    old.id
                }
                None => egui.register_native_texture(device, &view, wgpu::FilterMode::Linear),
            };
            self.display = Some(Display { texture, id });
        }
        let display = self.display.as_ref().expect("created above");
        encoder.copy_texture_to_texture(ldr.as_image_copy(), display.texture.as_image_copy(), extent);
    }

    /// The egui texture of the scene image, once a frame has been rendered.
    pub fn texture_id(&self) -> Option<egui::TextureId> {
        self.display.as_ref().map(|d| d.id)
    }

    /// The tonemapped sRGB pixels of the image on screen, read back.
    pub fn read_ldr(&self, ctx: &GpuContext) -> anyhow::Result<([u32; 2], Vec<[u8; 4]>)> {
        let (Some((_, size)), Some(ldr)) = (&self.rendered, self.renderer.ldr_texture()) else {
            anyhow::bail!("no frame has been rendered yet")
        };
        let bytes = cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, ldr)?;
        Ok((*size, bytemuck::pod_collect_to_vec(&bytes)))
    }

    /// The linear radiance (cd/m^2) of the image on screen, read back. The renderer keeps it
    /// only on request (16 bytes a pixel), so the first call turns that on and renders the
    /// frame again.
    pub fn read_hdr(
        &mut self,
        ctx: &GpuContext,
        egui: &mut egui_wgpu::Renderer,
        luts: &mut cumulus::LutStore,
    ) -> anyhow::Result<([u32; 2], Vec<[f32; 4]>)> {
        let Some((scene, size)) = self.rendered.clone() else { anyhow::bail!("no frame has been rendered yet") };
        if self.renderer.hdr_texture().is_none() {
            self.renderer.set_hdr_output(true);
            self.render(ctx, egui, &scene, size, true, luts)?;
        }
        let hdr = self.renderer.hdr_texture().ok_or_else(|| anyhow::anyhow!("the renderer kept no radiance image"))?;
        Ok((size, cumulus::gpu::read_texture_rgba32f(&ctx.device, &ctx.queue, hdr)?))
    }
}

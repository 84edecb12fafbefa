//! The window's GPU: one instance, the window's surface, a device that can present to it (the
//! foundation's adapter choice and errors), and the surface's configuration across resizes,
//! minimising, surface loss and device loss.

use anyhow::Context;
use cumulus::gpu::GpuContext;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use winit::window::Window;

pub struct WindowGpu {
    pub instance: wgpu::Instance,
    pub surface: wgpu::Surface<'static>,
    pub ctx: GpuContext,
    pub config: wgpu::SurfaceConfiguration,
    /// Set by the device-lost callback; the owner then rebuilds every GPU object.
    lost: Arc<AtomicBool>,
}

/// What [`WindowGpu::acquire`] got.
pub enum Acquired {
    /// A texture to draw into; `true` when the surface no longer matches the window and should
    /// be reconfigured (with [`WindowGpu::resize`]) after presenting.
    Frame(wgpu::SurfaceTexture, bool),
    /// Nothing to draw into this time (minimised, occluded, timed out, just reconfigured).
    Skip,
}

impl WindowGpu {
    pub fn new(window: Arc<Window>, display: winit::event_loop::OwnedDisplayHandle) -> anyhow::Result<Self> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(display)));
        let surface =
            instance.create_surface(Arc::clone(&window)).context("cannot create a drawing surface for the window")?;
        let ctx = pollster::block_on(GpuContext::from_instance(&instance, Some(&surface)))?;
        let lost = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&lost);
        ctx.device.set_device_lost_callback(move |reason, message| {
            eprintln!("GPU device lost ({reason:?}): {message}");
            flag.store(true, Ordering::SeqCst);
        });
        // Validation errors outside an error scope would panic in wgpu's default handler; the
        // viewer reports them and goes on (after a device loss every call reports one until
        // the device is rebuilt, so only while the device is alive).
        let alive = Arc::clone(&lost);
        ctx.device.on_uncaptured_error(Arc::new(move |error| {
            if !alive.load(Ordering::SeqCst) {
                eprintln!("GPU error: {error}");
            }
        }));
        let size = window.inner_size();
        let caps = surface.get_capabilities(&ctx.adapter);
        // A non-sRGB format: egui-wgpu then writes its gamma-space colours (the scene image's
        // sRGB values among them) unchanged.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| matches!(f, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm))
            .or_else(|| caps.formats.first().copied())
            .context("the window's surface supports no format on this adapter")?;
        let present_mode = if caps.present_modes.contains(&wgpu::PresentMode::Fifo) {
            wgpu::PresentMode::Fifo
        } else {
            caps.present_modes[0]
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        let gpu = Self { instance, surface, ctx, config, lost };
        if size.width > 0 && size.height > 0 {
            gpu.surface.configure(&gpu.ctx.device, &gpu.config);
        }
        Ok(gpu)
    }

    /// Whether the device was lost (polls it first, which runs a pending lost callback).
    pub fn device_lost(&self) -> bool {
        let _ = self.ctx.device.poll(wgpu::PollType::Poll);
        self.lost.load(Ordering::SeqCst)
    }

    /// Follows the window's size; a zero size (minimised) leaves the surface as it is.
    pub fn resize(&mut self, size: [u32; 2]) {
        if size[0] == 0 || size[1] == 0 {
            return;
        }
        self.config.width = size[0];
        self.config.height = size[1];
        self.surface.configure(&self.ctx.device, &self.config);
    }

    /// The next surface texture, reconfiguring or recreating the surface when it is outdated
    /// or lost.
    pub fn acquire(&mut self, window: &Arc<Window>) -> anyhow::Result<Acquired> {
        use wgpu::CurrentSurfaceTexture as C;
        match self.surface.get_current_texture() {
            C::Success(frame) => Ok(Acquired::Frame(frame, false)),
            C::Suboptimal(frame) => Ok(Acquired::Frame(frame, true)),
            C::Timeout | C::Occluded => Ok(Acquired::Skip),
            C::Outdated => {
                let size = window.inner_size();
                self.resize([size.width, size.height]);
                Ok(Acquired::Skip)
            }
            C::Lost => {
                self.surface = self
                    .instance
                    .create_surface(Arc::clone(window))
                    .context("cannot recreate the lost window surface")?;
                self.surface.configure(&self.ctx.device, &self.config);
                Ok(Acquired::Skip)
            }
            // Reported through the error handler; also what a lost device gives. Skip the frame:
            // a loss is then picked up by `device_lost`.
            C::Validation => Ok(Acquired::Skip),
        }
    }
}

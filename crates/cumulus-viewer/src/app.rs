//! The event loop: window events to the camera and egui, and once per redraw: animate, render
//! the scene if it changed, draw the panel over it, present, carry out the panel's actions.

use crate::camera::FlyCamera;
use crate::controls::{self, Action, Status, ViewerSettings};
use crate::debug_views::{DebugView, DebugViews};
use crate::gpu::{Acquired, WindowGpu};
use crate::lut_builds::{self, LutBuilds, Readiness};
use crate::scene_view::{self, SceneView};
use crate::{Options, output};
use anyhow::Context;
use cumulus_core::Scene;
use cumulus_core::scene::{Camera, Clouds};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// Redraws at most this often while nothing else wakes the loop.
const FRAME_INTERVAL: Duration = Duration::from_millis(16);
/// Cloud seconds per recorded frame: a recording advances by a fixed step, not by how long a
/// frame took, so the sequence plays back at 30 frames per second.
const RECORD_STEP_S: f32 = 1.0 / 30.0;

pub fn run(options: Options) -> anyhow::Result<()> {
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow::anyhow!("cannot open a window: {e} (no display? set DISPLAY, or run under a virtual X server such as `xvfb-run cumulus view`)")
    })?;
    let mut app = App { options, running: None, result: Ok(()) };
    event_loop.run_app(&mut app).context("the window's event loop failed")?;
    app.result
}

struct App {
    options: Options,
    running: Option<Running>,
    result: anyhow::Result<()>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        if self.result.is_ok() {
            self.result = Err(error);
        }
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn new_events(&mut self, _: &ActiveEventLoop, cause: StartCause) {
        if matches!(cause, StartCause::ResumeTimeReached { .. } | StartCause::Poll)
            && let Some(r) = &self.running
        {
            r.window.request_redraw();
        }
    }

    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match Running::new(event_loop, &self.options) {
            Ok(r) => self.running = Some(r),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(r) = &mut self.running else { return };
        match r.window_event(event) {
            Ok(true) => {}
            Ok(false) => event_loop.exit(),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if let Some(r) = &self.running {
            event_loop.set_control_flow(ControlFlow::WaitUntil(r.last_redraw + FRAME_INTERVAL));
        }
    }
}

/// egui's state for the window; rebuilt with the GPU after a device loss (egui's textures
/// live on the device).
struct Ui {
    ctx: egui::Context,
    state: egui_winit::State,
    renderer: egui_wgpu::Renderer,
}

impl Ui {
    fn new(window: &Window, gpu: &WindowGpu) -> Self {
        let ctx = egui::Context::default();
        let max_side = gpu.ctx.device.limits().max_texture_dimension_2d as usize;
        let state = egui_winit::State::new(
            ctx.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            Some(max_side),
        );
        let renderer = egui_wgpu::Renderer::new(
            &gpu.ctx.device,
            gpu.config.format,
            egui_wgpu::RendererOptions { dithering: false, ..Default::default() },
        );
        Self { ctx, state, renderer }
    }
}

/// A frame sequence being written.
struct Recording {
    dir: PathBuf,
    next: u32,
}

struct Running {
    window: Arc<Window>,
    display: winit::event_loop::OwnedDisplayHandle,
    gpu: WindowGpu,
    ui: Ui,
    view: SceneView,
    /// The scene as edited: the panel and the camera write here.
    scene: Scene,
    /// The scene's own camera, for "reset".
    start_camera: Camera,
    camera: FlyCamera,
    settings: ViewerSettings,
    luts: LutBuilds,
    readiness: Readiness,
    /// The cloud settings of the last scene whose LUTs were ready: used while new ones build.
    ready_clouds: Option<Clouds>,
    /// The last scene that rendered without error, to fall back to.
    last_good: Option<Scene>,
    debug: DebugViews,
    message: String,
    recording: Option<Recording>,
    last_redraw: Instant,
    /// Smoothed time between redraws, ms.
    frame_interval_ms: f64,
    /// Scene frames rendered with the scene's own clouds (for `--frames`), and their CPU ms.
    frames_done: u32,
    frame_ms_total: f64,
    frames_timed: u32,
    /// The device-loss test hook has fired.
    device_loss_tested: bool,
    options: Options,
}

impl Running {
    fn new(event_loop: &ActiveEventLoop, options: &Options) -> anyhow::Result<Self> {
        let attributes = Window::default_attributes()
            .with_title("Cumulus")
            .with_inner_size(winit::dpi::PhysicalSize::new(options.size[0], options.size[1]));
        let window = Arc::new(event_loop.create_window(attributes).context("cannot create the window")?);
        let display = event_loop.owned_display_handle();
        let gpu = WindowGpu::new(Arc::clone(&window), display.clone())?;
        let ui = Ui::new(&window, &gpu);
        let timing = options.timing.unwrap_or_else(|| scene_view::default_timing(&gpu.ctx));
        let view = SceneView::new(&gpu.ctx, timing);
        let settings =
            ViewerSettings { timing, paused: options.paused, debug: options.debug_view, ..ViewerSettings::default() };
        let recording = options.record.as_ref().map(|dir| Recording { dir: dir.clone(), next: 0 });
        if let Some(r) = &recording {
            std::fs::create_dir_all(&r.dir)
                .with_context(|| format!("cannot create the recording folder {}", r.dir.display()))?;
        }
        Ok(Self {
            window,
            display,
            ui,
            view,
            camera: FlyCamera::from_scene(&options.scene.camera),
            start_camera: options.scene.camera.clone(),
            scene: options.scene.clone(),
            settings,
            luts: LutBuilds::default(),
            readiness: Readiness::Ready,
            ready_clouds: None,
            last_good: None,
            debug: DebugViews::default(),
            message: String::new(),
            recording,
            last_redraw: Instant::now(),
            frame_interval_ms: 0.0,
            frames_done: 0,
            frame_ms_total: 0.0,
            frames_timed: 0,
            device_loss_tested: false,
            options: options.clone(),
            gpu,
        })
    }

    /// Handles one window event; `Ok(false)` asks the loop to end.
    fn window_event(&mut self, event: WindowEvent) -> anyhow::Result<bool> {
        let response = self.ui.state.on_window_event(&self.window, &event);
        if response.repaint {
            self.window.request_redraw();
        }
        let wants_pointer = self.ui.ctx.egui_wants_pointer_input();
        let wants_keys = self.ui.ctx.egui_wants_keyboard_input();
        match event {
            WindowEvent::CloseRequested => return Ok(false),
            WindowEvent::Resized(size) => self.gpu.resize([size.width, size.height]),
            WindowEvent::Focused(false) => self.camera.release_all(),
            WindowEvent::KeyboardInput { event, .. } if !wants_keys || event.state == ElementState::Released => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    let pressed = event.state == ElementState::Pressed;
                    if code == KeyCode::Tab && pressed && !event.repeat {
                        self.settings.show_panel = !self.settings.show_panel;
                    }
                    self.camera.key(code, pressed);
                }
            }
            WindowEvent::MouseInput { state, button: MouseButton::Right, .. } => {
                self.camera.set_looking(state == ElementState::Pressed && !wants_pointer);
            }
            WindowEvent::CursorMoved { position, .. } => {
                let turned = self.camera.cursor(position.x, position.y);
                if turned {
                    self.camera.write_to(&mut self.scene.camera);
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !wants_pointer => {
                let notches = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.camera.wheel(notches);
            }
            WindowEvent::RedrawRequested => return self.redraw(),
            _ => {}
        }
        Ok(true)
    }

    /// Rebuilds every GPU object after the device was lost; the scene and settings stay.
    fn recover_device(&mut self) -> anyhow::Result<()> {
        eprintln!("recreating the GPU device and the renderer");
        self.gpu = WindowGpu::new(Arc::clone(&self.window), self.display.clone())
            .context("the GPU device was lost and could not be recreated")?;
        self.ui = Ui::new(&self.window, &self.gpu);
        self.view = SceneView::new(&self.gpu.ctx, self.settings.timing);
        self.debug = DebugViews::default();
        self.message = "the GPU device was lost; recreated it".into();
        Ok(())
    }

    /// The scene to render now: the edited one, except that while its particle LUTs are being
    /// built the clouds keep the settings of the LUTs they have (or are off at the start).
    fn effective_scene(&mut self, size: [u32; 2]) -> Scene {
        let mut effective = self.scene.clone();
        effective.camera.size = size;
        self.readiness =
            if self.scene.clouds.enabled { self.luts.ensure(&self.scene.clouds) } else { Readiness::Ready };
        if self.readiness == Readiness::Ready {
            self.ready_clouds = Some(self.scene.clouds.clone());
        } else {
            match &self.ready_clouds {
                Some(ready) => lut_builds::copy_lut_inputs(ready, &mut effective.clouds),
                None => effective.clouds.enabled = false,
            }
        }
        effective
    }

    /// Advances the clouds' time and the time of day by `dt` seconds.
    fn animate(&mut self, dt: f32) {
        if !self.settings.paused {
            let step = if self.recording.is_some() { RECORD_STEP_S } else { dt };
            self.scene.clouds.time_s = (self.scene.clouds.time_s + step * self.settings.time_speed).clamp(0.0, 1e7);
        }
        if self.settings.day_cycle {
            self.settings.time_of_day_h =
                (self.settings.time_of_day_h + dt * self.settings.day_hours_per_s).rem_euclid(24.0);
            let (elevation, azimuth) = controls::sun_at(self.settings.time_of_day_h);
            self.scene.sun.elevation_deg = elevation;
            self.scene.sun.azimuth_deg = azimuth;
        }
    }

    fn redraw(&mut self) -> anyhow::Result<bool> {
        if self.gpu.device_lost() {
            self.recover_device()?;
        }
        let now = Instant::now();
        let dt = (now - self.last_redraw).as_secs_f32().min(1.0);
        self.frame_interval_ms = if self.frame_interval_ms == 0.0 {
            f64::from(dt) * 1e3
        } else {
            0.9 * self.frame_interval_ms + 0.1 * f64::from(dt) * 1e3
        };
        self.last_redraw = now;
        let window_size = self.window.inner_size();
        if window_size.width == 0 || window_size.height == 0 {
            // Minimised: nothing to draw, and nothing the clouds need to catch up on.
            return Ok(true);
        }
        if self.camera.update(dt) {
            self.camera.write_to(&mut self.scene.camera);
        }
        self.animate(dt);
        self.view.set_timing(&self.gpu.ctx, self.settings.timing);

        let d = self.settings.render_divisor.max(1);
        let size = [window_size.width.div_ceil(d), window_size.height.div_ceil(d)];
        let effective = self.effective_scene(size);
        if let Readiness::Failed(why) = &self.readiness
            && self.options.frames.is_some()
        {
            anyhow::bail!("the particle LUTs could not be built: {why}");
        }
        // What is rendered must be a valid scene file (so "Save scene" always works): checked
        // as `cumulus render` reads it, whenever it changes.
        if self.view.rendered().is_none_or(|(s, _)| *s != effective)
            && let Err(e) = Scene::parse(&effective.to_toml_string(), "the viewer's settings", &[])
        {
            let Some(good) = self.last_good.clone() else {
                return Err(anyhow::Error::new(e).context("the scene is not valid"));
            };
            self.message = format!("{e}; reverted the change");
            let camera = self.scene.camera.clone();
            self.scene = good;
            self.scene.camera = camera;
            return Ok(true);
        }
        // A still scene is not rendered again (the panel stays responsive on slow GPUs), except
        // when counting frames for `--frames`, where every frame is a measured one.
        let force = self.options.frames.is_some();
        let rendered = match self.view.render(&self.gpu.ctx, &mut self.ui.renderer, &effective, size, force) {
            Ok(rendered) => rendered,
            // The device went away mid-frame: the next redraw rebuilds it.
            Err(_) if self.gpu.device_lost() => return Ok(true),
            Err(e) => {
                let Some(good) = self.last_good.clone() else {
                    return Err(anyhow::Error::new(e).context("rendering the scene failed"));
                };
                // A parameter the device cannot take (e.g. a lattice too large): back to the
                // last settings that rendered, keeping the camera where it is.
                self.message = format!("{e}; reverted the change");
                let camera = self.scene.camera.clone();
                self.scene = good;
                self.scene.camera = camera;
                false
            }
        };
        if rendered {
            self.last_good = Some(self.scene.clone());
            self.after_scene_frame()?;
            self.test_device_loss();
        }
        if self.gpu.device_lost() {
            return Ok(true);
        }
        let actions = self.draw_window()?;
        for action in actions {
            self.act(action);
        }
        if let Some(n) = self.options.frames
            && self.frames_done >= n
        {
            self.finish()?;
            return Ok(false);
        }
        Ok(true)
    }

    /// Test hook: `CUMULUS_VIEWER_TEST_DEVICE_LOSS=N` destroys the device after the N-th counted
    /// frame, once, so tests can check that the viewer recovers from a device loss.
    fn test_device_loss(&mut self) {
        let Some(at) = std::env::var("CUMULUS_VIEWER_TEST_DEVICE_LOSS").ok().and_then(|v| v.parse::<u32>().ok()) else {
            return;
        };
        if self.frames_done == at && !self.device_loss_tested {
            self.device_loss_tested = true;
            eprintln!("test hook: destroying the GPU device");
            self.gpu.ctx.device.destroy();
        }
    }

    /// After a new scene frame: debug read-backs, the recorded frame, the frame count.
    fn after_scene_frame(&mut self) -> anyhow::Result<()> {
        if self.settings.debug != DebugView::None {
            self.debug.update(self.settings.debug, &self.gpu.ctx, &self.view, &self.ui.ctx);
        }
        if let Some(rec) = &mut self.recording {
            let path = rec.dir.join(format!("frame_{:05}.png", rec.next));
            let (size, pixels) = self.view.read_ldr(&self.gpu.ctx)?;
            output::write_png(&path, size, &pixels)?;
            rec.next += 1;
        }
        // Frames count once the scene's own clouds show (not the stand-in while LUTs build).
        let own = self.view.rendered().is_some_and(|(s, _)| s.clouds == self.scene.clouds);
        if own {
            self.frames_done += 1;
            // The first frame loads LUTs and builds the field: not a steady-state frame.
            if self.frames_done > 1 {
                self.frame_ms_total += self.view.frame_ms;
                self.frames_timed += 1;
            }
        }
        Ok(())
    }

    /// Runs egui for the panel and overlays, paints the scene image and the UI into the window;
    /// returns the panel's actions. A window screenshot request is painted a second time into an
    /// offscreen target and written.
    fn draw_window(&mut self) -> anyhow::Result<Vec<Action>> {
        let raw = self.ui.state.take_egui_input(&self.window);
        let mut actions = Vec::new();
        let ctx = self.ui.ctx.clone();
        let full = ctx.run_ui(raw, |ui| {
            let rect = ui.ctx().content_rect();
            if let Some(id) = self.view.texture_id() {
                let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
                ui.ctx().layer_painter(egui::LayerId::background()).image(id, rect, uv, egui::Color32::WHITE);
            }
            if let Some((scene, _)) = self.view.rendered() {
                self.debug.draw(self.settings.debug, ui.ctx(), rect, scene);
            }
            if self.settings.show_panel {
                let status = Status {
                    luts: &self.readiness,
                    recording: self.recording.as_ref().and_then(|r| r.dir.to_str()),
                    message: &self.message,
                    adapter: &self.gpu.ctx.info.name,
                };
                egui::Panel::left("cumulus.panel").resizable(true).default_size(220.0).show(ui, |ui| {
                    actions = controls::panel(ui, &mut self.scene, &mut self.camera, &mut self.settings, &status);
                });
            }
            if self.settings.show_timings {
                self.timings_overlay(ui.ctx());
            }
        });
        self.ui.state.handle_platform_output(&self.window, full.platform_output);
        let ppp = full.pixels_per_point;
        let primitives = self.ui.ctx.tessellate(full.shapes, ppp);
        let (device, queue) = (&self.gpu.ctx.device, &self.gpu.ctx.queue);
        // egui insists that every delta is applied: uploads now, frees after painting.
        let mut textures = full.textures_delta;
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                self.ui.renderer.update_texture(device, queue, id, delta);
            }
        }
        let to_free: Vec<egui::TextureId> = textures.free.drain().collect();
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.gpu.config.width, self.gpu.config.height],
            pixels_per_point: ppp,
        };
        if let Acquired::Frame(frame, suboptimal) = self.gpu.acquire(&self.window)? {
            let target = frame.texture.create_view(&Default::default());
            self.paint(&target, &primitives, &screen);
            self.window.pre_present_notify();
            self.gpu.ctx.queue.present(frame);
            if suboptimal {
                let size = self.window.inner_size();
                self.gpu.resize([size.width, size.height]);
            }
        }
        let wants_window_shot = actions.contains(&Action::ScreenshotWindow);
        let exit_shot = self
            .options
            .frames
            .is_some_and(|n| self.frames_done >= n)
            .then(|| self.options.screenshot_window.clone())
            .flatten();
        if wants_window_shot || exit_shot.is_some() {
            let path = exit_shot.clone().unwrap_or_else(|| output::next_free("cumulus-window", "png"));
            match self.window_screenshot(&path, &primitives, &screen) {
                Ok(()) => self.message = format!("wrote {}", path.display()),
                Err(e) if exit_shot.is_some() => return Err(e),
                Err(e) => self.message = format!("{e:#}"),
            }
            actions.retain(|a| *a != Action::ScreenshotWindow);
        }
        for id in &to_free {
            self.ui.renderer.free_texture(id);
        }
        Ok(actions)
    }

    /// Paints egui's primitives (the scene image among them) into `target`.
    fn paint(
        &mut self,
        target: &wgpu::TextureView,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) {
        let (device, queue) = (&self.gpu.ctx.device, &self.gpu.ctx.queue);
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cumulus.viewer.ui") });
        let extra = self.ui.renderer.update_buffers(device, queue, &mut encoder, primitives, screen);
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cumulus.viewer.ui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            self.ui.renderer.render(&mut pass, primitives, screen);
        }
        queue.submit(extra.into_iter().chain([encoder.finish()]));
    }

    /// The whole window as the user sees it, painted offscreen by the same egui renderer, as PNG.
    fn window_screenshot(
        &mut self,
        path: &Path,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> anyhow::Result<()> {
        let format = self.gpu.config.format;
        let [width, height] = screen.size_in_pixels;
        let texture = self.gpu.ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("cumulus.viewer.window_shot"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        self.paint(&texture.create_view(&Default::default()), primitives, screen);
        let bytes = cumulus::gpu::readback::read_texture_bytes(&self.gpu.ctx.device, &self.gpu.ctx.queue, &texture)?;
        let mut pixels: Vec<[u8; 4]> = bytemuck::pod_collect_to_vec(&bytes);
        match format.remove_srgb_suffix() {
            wgpu::TextureFormat::Bgra8Unorm => pixels.iter_mut().for_each(|p| p.swap(0, 2)),
            wgpu::TextureFormat::Rgba8Unorm => {}
            other => anyhow::bail!("window screenshots of surface format {other:?} are not supported"),
        }
        // The window is opaque; the surface's alpha channel is not part of the picture.
        pixels.iter_mut().for_each(|p| p[3] = 255);
        output::write_png(path, [width, height], &pixels)
    }

    fn timings_overlay(&self, ctx: &egui::Context) {
        let area =
            egui::Area::new(egui::Id::unique("cumulus.timings")).anchor(egui::Align2::RIGHT_TOP, egui::vec2(-6.0, 6.0));
        area.show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.style_mut().override_text_style = Some(egui::TextStyle::Small);
                ui.label(format!(
                    "frame {:.1} ms  ({:.1} fps)",
                    self.frame_interval_ms,
                    1e3 / self.frame_interval_ms.max(1e-3)
                ));
                ui.label(format!("scene render {:.1} ms (CPU, to GPU done)", self.view.frame_ms));
                if let Some((_, size)) = self.view.rendered() {
                    ui.label(format!("image {}x{}", size[0], size[1]));
                }
                let [kept, visible] = self.view.particles;
                ui.label(format!("particles {kept} kept, {visible} visible"));
                if !self.view.passes.is_empty() {
                    egui::CollapsingHeader::new(format!("passes ({})", controls::timing_name(self.view.timing())))
                        .default_open(false)
                        .show(ui, |ui| self.pass_table(ui));
                }
            })
        });
    }

    /// Per-pass milliseconds of the last scene frame.
    fn pass_table(&self, ui: &mut egui::Ui) {
        // Passes run under repeated names (sort digits, LUT levels): summed per name.
        let mut sums: Vec<(&str, f64, u32)> = Vec::new();
        for p in &self.view.passes {
            match sums.iter_mut().find(|(n, _, _)| *n == p.name) {
                Some(s) => {
                    s.1 += p.ms;
                    s.2 += 1;
                }
                None => sums.push((p.name, p.ms, 1)),
            }
        }
        egui::Grid::new("cumulus.timings").striped(true).show(ui, |ui| {
            for (name, ms, n) in &sums {
                ui.label(if *n > 1 { format!("{name} ×{n}") } else { (*name).to_string() });
                ui.label(format!("{ms:.2} ms"));
                ui.end_row();
            }
            ui.label("total");
            ui.label(format!("{:.2} ms", sums.iter().map(|s| s.1).sum::<f64>()));
            ui.end_row();
        });
    }

    /// Carries out a panel action; failures become the panel's message.
    fn act(&mut self, action: Action) {
        let result = match action {
            Action::ScreenshotPng => self.screenshot_png(&output::next_free("cumulus", "png")),
            Action::ScreenshotExr => self.screenshot_exr(&output::next_free("cumulus", "exr")),
            Action::SaveScene => self.save_scene(&output::next_free("cumulus-scene", "toml")),
            Action::ScreenshotWindow => Ok(String::new()),
            Action::ResetCamera => {
                self.camera.reset_to(&self.start_camera);
                self.scene.camera = Camera { size: self.scene.camera.size, ..self.start_camera.clone() };
                Ok(String::new())
            }
            Action::ToggleRecording => match self.recording.take() {
                Some(r) => Ok(format!("recorded {} frames into {}", r.next, r.dir.display())),
                None => {
                    let dir = output::next_free("cumulus-frames", "");
                    std::fs::create_dir_all(&dir)
                        .map(|()| {
                            self.recording = Some(Recording { dir: dir.clone(), next: 0 });
                            String::new()
                        })
                        .with_context(|| format!("cannot create {}", dir.display()))
                }
            },
        };
        match result {
            Ok(m) if m.is_empty() => {}
            Ok(m) => self.message = m,
            Err(e) => self.message = format!("{e:#}"),
        }
    }

    /// Writes the scene image on screen (no panel) as PNG: the panel's button and `--screenshot`.
    fn screenshot_png(&self, path: &Path) -> anyhow::Result<String> {
        let (size, pixels) = self.view.read_ldr(&self.gpu.ctx)?;
        output::write_png(path, size, &pixels)?;
        Ok(format!("wrote {}", path.display()))
    }

    /// Writes the scene's linear radiance as EXR: the panel's button and `--exr`.
    fn screenshot_exr(&mut self, path: &Path) -> anyhow::Result<String> {
        let (size, pixels) = self.view.read_hdr(&self.gpu.ctx, &mut self.ui.renderer)?;
        output::write_exr(path, size, &pixels)?;
        Ok(format!("wrote {}", path.display()))
    }

    /// Writes the scene of the image on screen as a scene file; `cumulus render FILE` renders
    /// the same image (its camera.size is the image's size).
    fn save_scene(&self, path: &Path) -> anyhow::Result<String> {
        let (scene, _) = self.view.rendered().context("no frame has been rendered yet")?;
        let mut scene = scene.clone();
        // A weather map path is relative to where the viewer runs; the saved file may live
        // elsewhere, and relative paths in scene files mean relative to the file: save it whole.
        if let Some(map) = &mut scene.clouds.weather_map {
            *map = std::fs::canonicalize(&*map)
                .with_context(|| format!("cannot resolve the weather map path {}", map.display()))?;
        }
        let text = scene.to_toml_string();
        // Read it back as `cumulus render` will: it must parse, validate and be the same scene.
        let back =
            Scene::parse(&text, &path.display().to_string(), &[]).context("the saved scene does not read back")?;
        anyhow::ensure!(back == scene, "the saved scene reads back differently");
        let header = "# Saved by `cumulus view`; `cumulus render` reproduces the viewer's image.\n";
        output::write_text(path, &format!("{header}{text}"))?;
        Ok(format!("wrote {}", path.display()))
    }

    /// `--frames` done: the requested outputs, the frame-time summary.
    fn finish(&mut self) -> anyhow::Result<()> {
        if let Some(p) = self.options.screenshot.clone() {
            eprintln!("{}", self.screenshot_png(&p)?);
        }
        if let Some(p) = self.options.exr.clone() {
            eprintln!("{}", self.screenshot_exr(&p)?);
        }
        if let Some(p) = self.options.save_scene.clone() {
            eprintln!("{}", self.save_scene(&p)?);
        }
        if let Some(p) = &self.options.screenshot_window {
            eprintln!("wrote {}", p.display());
        }
        let size = self.view.rendered().map(|(_, s)| *s).unwrap_or_default();
        if self.frames_timed > 0 {
            eprintln!(
                "{} frames at {}x{} on {}: mean scene frame {:.1} ms (after the first)",
                self.frames_done,
                size[0],
                size[1],
                self.gpu.ctx.info.name,
                self.frame_ms_total / f64::from(self.frames_timed)
            );
        }
        Ok(())
    }
}

//! The event loop: window events to the camera and egui, and once per redraw: animate, render
//! the scene if it changed, draw the panel over it, present, carry out the panel's actions.

use crate::camera::FlyCamera;
use crate::controls::{self, Action, Status, ViewerSettings};
use crate::debug_views::{DebugView, DebugViews};
use crate::gpu::{Acquired, WindowGpu};
use crate::scene_view::{self, SceneView};
use crate::{Options, output};
use anyhow::Context;
use cumulus_core::Scene;
use cumulus_core::scene::{Camera, Clouds};
use cumulus_io::lut_builds::{self, LutBuilds, Readiness};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

mod outputs;
mod window;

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
        let timing = options.timing.mode().unwrap_or_else(|| scene_view::default_timing(&gpu.ctx));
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
        // LUTs in memory belong to the lost device.
        self.luts = LutBuilds::default();
        self.debug = DebugViews::default();
        self.message = "the GPU device was lost; recreated it".into();
        Ok(())
    }

    /// The scene to render now: the edited one, except that while its particle LUTs are being
    /// built the clouds keep the settings of the LUTs they have (or are off at the start).
    fn effective_scene(&mut self, size: [u32; 2]) -> Scene {
        let mut effective = self.scene.clone();
        effective.camera.size = size;
        self.readiness = if self.scene.clouds.enabled {
            self.luts.ensure(&self.gpu.ctx.device, &self.gpu.ctx.queue, &self.scene.clouds)
        } else {
            Readiness::Ready
        };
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
            let (elevation, azimuth) = cumulus_core::scene::Sun::at_solar_time(self.settings.time_of_day_h);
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
        let rendered =
            match self.view.render(&self.gpu.ctx, &mut self.ui.renderer, &effective, size, force, self.luts.store()) {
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
}

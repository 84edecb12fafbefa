//! The window's contents: egui's panel and overlays, the scene image and the UI painted into the
//! surface, window screenshots, and the panel's actions.

use super::*;

impl Running {
    /// Runs egui for the panel and overlays, paints the scene image and the UI into the window;
    /// returns the panel's actions. A window screenshot request is painted a second time into an
    /// offscreen target and written.
    pub(super) fn draw_window(&mut self) -> anyhow::Result<Vec<Action>> {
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
    pub(super) fn paint(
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
    pub(super) fn window_screenshot(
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

    pub(super) fn timings_overlay(&self, ctx: &egui::Context) {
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
    pub(super) fn pass_table(&self, ui: &mut egui::Ui) {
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
    pub(super) fn act(&mut self, action: Action) {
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
}

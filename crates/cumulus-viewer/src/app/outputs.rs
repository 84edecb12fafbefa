//! What the viewer writes and counts: screenshots, the EXR of the scene's radiance, the scene
//! file, recorded frames, and the `--frames` batch run's outputs and summary.

use super::*;

impl Running {
    /// Test hook: `CUMULUS_VIEWER_TEST_DEVICE_LOSS=N` destroys the device after the N-th counted
    /// frame, once, so tests can check that the viewer recovers from a device loss.
    pub(super) fn test_device_loss(&mut self) {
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
    pub(super) fn after_scene_frame(&mut self) -> anyhow::Result<()> {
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

    /// Writes the scene image on screen (no panel) as PNG: the panel's button and `--screenshot`.
    pub(super) fn screenshot_png(&self, path: &Path) -> anyhow::Result<String> {
        let (size, pixels) = self.view.read_ldr(&self.gpu.ctx)?;
        output::write_png(path, size, &pixels)?;
        Ok(format!("wrote {}", path.display()))
    }

    /// Writes the scene's linear radiance as EXR: the panel's button and `--exr`.
    pub(super) fn screenshot_exr(&mut self, path: &Path) -> anyhow::Result<String> {
        let (size, pixels) = self.view.read_hdr(&self.gpu.ctx, &mut self.ui.renderer, self.luts.store())?;
        output::write_exr(path, size, &pixels)?;
        Ok(format!("wrote {}", path.display()))
    }

    /// Writes the scene of the image on screen as a scene file; `cumulus render FILE` renders
    /// the same image (its camera.size is the image's size).
    pub(super) fn save_scene(&self, path: &Path) -> anyhow::Result<String> {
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
    pub(super) fn finish(&mut self) -> anyhow::Result<()> {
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

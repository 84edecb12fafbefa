//! Particle-LUT builds off the frame loop.
//!
//! Computing the LUTs takes from seconds to about a minute on a software GPU, so a frame loop
//! (the viewer's window, a Bevy app) never waits for it: a worker thread runs
//! `ParticleLuts::load_or_compute` on the loop's own device (which writes the cache file when it
//! can) and reports its progress. The renderer keeps
//! drawing the clouds with the LUTs it has; once the build is done its LUTs go into the
//! [`LutStore`] the renderer is configured from.

use cumulus::LutStore;
use cumulus::gpu::Timer;
use cumulus::lut::{LutSettings, ParticleLuts};
use cumulus_core::scene::Clouds;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Whether the LUTs for some cloud settings can be loaded now.
#[derive(Debug, Clone, PartialEq)]
pub enum Readiness {
    Ready,
    /// Being computed: the stage and its fraction done, in 0..=1.
    Building {
        stage: String,
        fraction: f32,
    },
    /// The build failed; the message says why.
    Failed(String),
}

struct Job {
    settings: LutSettings,
    progress: Arc<Mutex<(String, f32)>>,
    handle: JoinHandle<Result<ParticleLuts, String>>,
}

pub struct LutBuilds {
    /// The LUTs the renderer is configured from: in memory once built, else the cache files.
    store: LutStore,
    job: Option<Job>,
    /// Settings whose build failed, with the reason (not retried until they change).
    failed: Option<(LutSettings, String)>,
}

impl Default for LutBuilds {
    fn default() -> Self {
        Self { store: crate::lut_cache::store(), job: None, failed: None }
    }
}

/// The LUT settings a cloud layer needs.
pub fn settings_of(clouds: &Clouds) -> LutSettings {
    LutSettings::new(clouds, clouds.lut_quality)
}

/// Copies the cloud settings the LUTs are made from (`LutSettings::new`) from `from` to `to`.
pub fn copy_lut_inputs(from: &Clouds, to: &mut Clouds) {
    to.density_model = from.density_model;
    to.seed = from.seed;
    to.phase = from.phase;
    to.phase_g = from.phase_g;
    to.droplet_diameter_um = from.droplet_diameter_um;
    to.lut_quality = from.lut_quality;
}

impl LutBuilds {
    /// The store the renderer takes its LUTs from.
    pub fn store(&mut self) -> &mut LutStore {
        &mut self.store
    }

    /// Whether `clouds`' LUTs are ready to load; starts building them on `device` when they are
    /// not and no other build runs (one at a time: the builds share the GPU with the frame
    /// loop).
    pub fn ensure(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, clouds: &Clouds) -> Readiness {
        let settings = settings_of(clouds);
        self.reap();
        if let Some((failed, why)) = &self.failed
            && *failed == settings
        {
            return Readiness::Failed(why.clone());
        }
        if self.store.has(&settings) {
            return Readiness::Ready;
        }
        match &self.job {
            Some(job) if job.settings == settings => {
                let (stage, fraction) = job.progress.lock().map(|p| p.clone()).unwrap_or_default();
                Readiness::Building { stage, fraction }
            }
            Some(_) => Readiness::Building { stage: "waiting for the previous build".into(), fraction: 0.0 },
            None => {
                self.start(device, queue, settings);
                Readiness::Building { stage: "starting".into(), fraction: 0.0 }
            }
        }
    }

    /// Collects a finished job: its LUTs go into the store.
    fn reap(&mut self) {
        if !self.job.as_ref().is_some_and(|j| j.handle.is_finished()) {
            return;
        }
        let job = self.job.take().expect("checked above");
        match job.handle.join().unwrap_or_else(|_| Err("the LUT build thread panicked".into())) {
            Ok(luts) => self.store.insert(job.settings, Arc::new(luts)),
            Err(why) => self.failed = Some((job.settings, why)),
        }
    }

    fn start(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, settings: LutSettings) {
        let progress = Arc::new(Mutex::new(("starting".to_string(), 0.0)));
        let report = Arc::clone(&progress);
        let (device, queue) = (device.clone(), queue.clone());
        let path = self.store.cache_path(&settings);
        let handle = std::thread::Builder::new().name("cumulus-lut-build".into()).spawn(move || {
            let mut on_progress = |stage: &str, fraction: f32| {
                if let Ok(mut p) = report.lock() {
                    *p = (stage.to_string(), fraction);
                }
            };
            ParticleLuts::load_or_compute(
                &device,
                &queue,
                &settings,
                path.as_deref(),
                &mut Timer::disabled(),
                &mut on_progress,
            )
            .map(|(luts, _)| luts)
            .map_err(|e| e.to_string())
        });
        match handle {
            Ok(handle) => self.job = Some(Job { settings, progress, handle }),
            Err(e) => self.failed = Some((settings, format!("cannot start the LUT build thread: {e}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cumulus_core::scene::{DensityModel, LutQuality, PhaseModel};

    /// If `LutSettings::new` starts reading another cloud setting, `copy_lut_inputs` must copy
    /// it too, or the stand-in clouds shown during a build would ask for the new LUTs.
    #[test]
    fn copying_the_lut_inputs_gives_the_same_lut_settings() {
        let from = Clouds {
            density_model: DensityModel::Pyroclastic,
            seed: 7,
            phase: PhaseModel::Hg,
            phase_g: 0.5,
            droplet_diameter_um: 10.0,
            lut_quality: LutQuality::Low,
            ..Clouds::default()
        };
        let mut to = Clouds { coverage: 0.9, rings: 2, ..Clouds::default() };
        assert_ne!(settings_of(&from), settings_of(&to));
        copy_lut_inputs(&from, &mut to);
        assert_eq!(settings_of(&from), settings_of(&to));
        assert_eq!((to.coverage, to.rings), (0.9, 2), "only the LUT inputs are copied");
    }
}

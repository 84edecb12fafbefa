//! Where particle LUTs come from: the caller names the cache folder (or none) and who hears about
//! progress; the library reads no environment variables. A store keeps the last LUTs it handed
//! out, so a renderer reconfigured with the same cloud settings gets them again without I/O.

use super::{LutSettings, LutSource, ParticleLuts};
use crate::Result;
use crate::gpu::Timer;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a [`LutStore`] reports while it loads or builds particle LUTs (a build takes seconds to
/// minutes on a software GPU).
#[derive(Debug)]
pub enum LutEvent<'a> {
    /// Building: the stage and the fraction of it done, in 0..=1.
    Progress { stage: &'a str, fraction: f32 },
    /// Loaded or built: where they came from (a build that could not be cached says why).
    Ready(&'a LutSource),
}

/// A callback told about particle-LUT loads and builds.
pub type LutObserver = Box<dyn FnMut(LutEvent<'_>) + Send>;

/// Particle LUTs by settings: in memory, else from a cache file in `dir`, else computed on the
/// GPU (and written to `dir` when it can be).
pub struct LutStore {
    dir: Option<PathBuf>,
    observer: Option<LutObserver>,
    /// The LUTs handed out last, with their settings.
    last: Option<(LutSettings, Arc<ParticleLuts>)>,
}

impl LutStore {
    /// A store caching in `dir` (made when first written), or in memory only with `None`.
    pub fn new(dir: Option<PathBuf>) -> Self {
        Self { dir, observer: None, last: None }
    }

    /// Calls `observe` as LUTs are loaded or built (for a progress bar, and to tell the user when
    /// no cache file could be written).
    pub fn with_observer(mut self, observe: impl FnMut(LutEvent<'_>) + Send + 'static) -> Self {
        self.observer = Some(Box::new(observe));
        self
    }

    /// The cache folder, if caching is on.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// The cache file for `settings`: one per set of settings, named by their hash.
    pub fn cache_path(&self, settings: &LutSettings) -> Option<PathBuf> {
        let hash = crc32fast::hash(settings.params_text().as_bytes());
        self.dir.as_ref().map(|dir| dir.join(format!("particle_luts-{hash:08x}.bin")))
    }

    /// Whether [`LutStore::get`] would answer `settings` without computing: they are in memory,
    /// or their cache file exists (it is validated when read).
    pub fn has(&self, settings: &LutSettings) -> bool {
        self.last.as_ref().is_some_and(|(s, _)| s == settings)
            || self.cache_path(settings).is_some_and(|path| path.exists())
    }

    /// Keeps LUTs built elsewhere (e.g. on a worker thread with the same device), so the next
    /// [`LutStore::get`] of their settings returns them.
    pub fn insert(&mut self, settings: LutSettings, luts: Arc<ParticleLuts>) {
        self.last = Some((settings, luts));
    }

    /// The LUTs for `settings`: the ones in memory, else loaded from the cache, else computed
    /// (blocking; the observer hears the progress) and cached where possible.
    pub fn get(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &LutSettings,
    ) -> Result<Arc<ParticleLuts>> {
        if let Some((s, luts)) = &self.last
            && s == settings
        {
            return Ok(Arc::clone(luts));
        }
        let cache = self.cache_path(settings);
        let observer = &mut self.observer;
        let mut progress = |stage: &str, fraction: f32| {
            if let Some(observe) = observer.as_mut() {
                observe(LutEvent::Progress { stage, fraction });
            }
        };
        let (luts, source) = ParticleLuts::load_or_compute(
            device,
            queue,
            settings,
            cache.as_deref(),
            &mut Timer::disabled(),
            &mut progress,
        )?;
        if let Some(observe) = self.observer.as_mut() {
            observe(LutEvent::Ready(&source));
        }
        let luts = Arc::new(luts);
        self.last = Some((*settings, Arc::clone(&luts)));
        Ok(luts)
    }
}

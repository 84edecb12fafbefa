//! The reference particle's precomputed lighting (Yusov 2014, "Pre-computed lighting"): the
//! optical-depth LUT of the noisy particle and the single- and multiple-scattering LUTs of the
//! homogeneous sphere, computed by compute passes, cached on disk.

pub mod cache;
pub mod optical_depth;
pub mod scattering;
pub mod shipped;
pub mod store;

pub use store::{LutEvent, LutObserver, LutStore};

use crate::gpu::Timer;
use crate::{Error, Result};
use cache::{CacheMiss, Section};
use cumulus_core::phase::PhaseFunction;
use cumulus_core::scene::{Clouds, LutQuality};
use optical_depth::{OpticalDepthLut, OpticalDepthSettings};
use scattering::{LevelReport, ScatteringLut, ScatteringSettings};
use std::path::Path;

/// Everything the particle LUTs are generated from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LutSettings {
    pub optical_depth: OpticalDepthSettings,
    pub scattering: ScatteringSettings,
}

impl LutSettings {
    /// The LUTs a cloud layer needs at `quality`.
    pub fn new(clouds: &Clouds, quality: LutQuality) -> Self {
        Self {
            optical_depth: OpticalDepthSettings {
                density_model: clouds.density_model,
                seed: clouds.seed,
                ..OpticalDepthSettings::default()
            },
            scattering: ScatteringSettings::for_quality(quality, PhaseFunction::from_clouds(clouds)),
        }
    }

    /// The cache's identity: every generating parameter, one per line (Rust's debug format prints
    /// each float exactly), the crate version, the hash of the scattering tables' generating
    /// sources ([`shipped::algorithm_hash`]) and that of the optical-depth pass's flattened WGSL
    /// (the density models and their constants), so an edited model never reads a stale table.
    pub fn params_text(&self) -> String {
        format!(
            "cumulus {}\nalgorithm {:08x}\noptical depth {:08x}\n{:#?}\n{:#?}\n",
            env!("CARGO_PKG_VERSION"),
            shipped::algorithm_hash(),
            crc32fast::hash(crate::gpu::shaders::source("optical_depth_lut").as_bytes()),
            self.optical_depth,
            self.scattering
        )
    }
}

/// The particle LUTs on the GPU.
pub struct ParticleLuts {
    pub optical_depth: OpticalDepthLut,
    pub scattering: ScatteringLut,
}

/// Where a [`ParticleLuts`] came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LutSource {
    Cache,
    /// Computed, because the cache could not be used (why).
    Computed(CacheMiss),
    /// Computed and kept in memory only: no cache file could be written (why), so the next run
    /// computes them again.
    InMemory {
        miss: CacheMiss,
        why: String,
    },
}

const OPTICAL_DEPTH_SECTION: &str = "optical_depth";
const SCATTERING_SECTION: &str = "scattering";
const LEVELS_SECTION: &str = "levels";
/// f64 values per level in the levels section (see `level_values`).
const LEVEL_VALUES: usize = 7;

/// The optical-depth table, computed on the GPU (submitted, not waited for).
fn compute_optical_depth(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    settings: &OpticalDepthSettings,
    timer: &mut Timer,
) -> Result<OpticalDepthLut> {
    let optical_depth = OpticalDepthLut::new(device, queue, settings)?;
    let mut encoder = device.create_command_encoder(&Default::default());
    optical_depth.encode(&mut encoder, timer);
    queue.submit([encoder.finish()]);
    Ok(optical_depth)
}

fn level_values(l: &LevelReport) -> [f64; LEVEL_VALUES] {
    [
        f64::from(l.tau),
        f64::from(l.orders),
        f64::from(u8::from(l.converged)),
        l.single,
        l.multiple,
        l.tail,
        l.transmitted,
    ]
}

impl ParticleLuts {
    /// Computes every LUT on the GPU.
    pub fn compute(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &LutSettings,
        timer: &mut Timer,
        progress: scattering::Progress<'_>,
    ) -> Result<Self> {
        let optical_depth = compute_optical_depth(device, queue, &settings.optical_depth, timer)?;
        let scattering = scattering::compute(device, queue, &settings.scattering, timer, progress)?;
        Ok(Self { optical_depth, scattering })
    }

    /// [`ParticleLuts::compute`], but with the scattering tables shipped with the crate where
    /// they are the ones `settings` ask for ([`shipped`]): then only the optical-depth table is
    /// computed.
    pub fn build(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &LutSettings,
        timer: &mut Timer,
        progress: scattering::Progress<'_>,
    ) -> Result<Self> {
        let optical_depth = compute_optical_depth(device, queue, &settings.optical_depth, timer)?;
        let scattering = match shipped::load(device, queue, &settings.scattering) {
            Ok(lut) => {
                progress("scattering tables shipped with the library", 1.0);
                lut
            }
            Err(_) => scattering::compute(device, queue, &settings.scattering, timer, progress)?,
        };
        Ok(Self { optical_depth, scattering })
    }

    /// Writes the LUTs to a cache file (atomically).
    pub fn save(&self, device: &wgpu::Device, queue: &wgpu::Queue, settings: &LutSettings, path: &Path) -> Result<()> {
        let od = crate::gpu::readback::read_texture_bytes(device, queue, &self.optical_depth.texture)?;
        let r = settings.optical_depth.resolution;
        let [scattering, levels] = shipped::scattering_sections(&self.scattering);
        let sections = [Section { name: OPTICAL_DEPTH_SECTION.into(), dims: r, data: od }, scattering, levels];
        cache::write(path, &settings.params_text(), &sections)
            .map_err(|e| Error::Write { path: path.display().to_string(), message: e.to_string() })
    }

    /// Loads the LUTs from a cache file made for exactly these settings.
    pub fn load(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &LutSettings,
        path: &Path,
    ) -> std::result::Result<Self, CacheMiss> {
        let sections = cache::read(path, &settings.params_text())?;
        let od = sections.iter().find(|s| s.name == OPTICAL_DEPTH_SECTION).ok_or(CacheMiss::ChecksumMismatch)?;
        let optical_depth = OpticalDepthLut::new(device, queue, &settings.optical_depth)
            .map_err(|e| CacheMiss::Unreadable(e.to_string()))?;
        if od.data.len() as u64 != optical_depth.texel_bytes() {
            return Err(CacheMiss::ChecksumMismatch);
        }
        let scattering = shipped::scattering_from_sections(device, queue, &settings.scattering, &sections)?;
        optical_depth.upload(queue, &od.data);
        Ok(Self { optical_depth, scattering })
    }

    /// The LUTs from `cache` if it holds exactly these; otherwise computed and written there.
    /// Where no cache file can be written (`cache` is `None`: caching is off, or its folder
    /// cannot be made or written, found before the long computation), they are computed and kept
    /// in memory only: [`LutSource::InMemory`] says why.
    pub fn load_or_compute(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &LutSettings,
        cache: Option<&Path>,
        timer: &mut Timer,
        progress: scattering::Progress<'_>,
    ) -> Result<(Self, LutSource)> {
        let Some(cache) = cache else {
            let luts = Self::build(device, queue, settings, timer, progress)?;
            return Ok((
                luts,
                LutSource::InMemory { miss: CacheMiss::Missing, why: "caching is off (no cache folder)".into() },
            ));
        };
        match Self::load(device, queue, settings, cache) {
            Ok(luts) => Ok((luts, LutSource::Cache)),
            Err(miss) => {
                let writable = cache::writable(cache);
                let luts = Self::build(device, queue, settings, timer, progress)?;
                if let Err(why) = writable {
                    return Ok((luts, LutSource::InMemory { miss, why }));
                }
                match luts.save(device, queue, settings, cache) {
                    Ok(()) => Ok((luts, LutSource::Computed(miss))),
                    Err(Error::Write { path, message }) => {
                        Ok((luts, LutSource::InMemory { miss, why: format!("cannot write {path}: {message}") }))
                    }
                    Err(e) => Err(e),
                }
            }
        }
    }

    /// GPU memory of every LUT (and the noise volume), bytes.
    pub fn bytes(&self) -> u64 {
        self.optical_depth.bytes() + self.scattering.bytes()
    }
}

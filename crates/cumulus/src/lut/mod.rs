//! The reference particle's precomputed lighting (Yusov 2014, "Pre-computed lighting"): the
//! optical-depth LUT of the noisy particle and the single- and multiple-scattering LUTs of the
//! homogeneous sphere, computed by compute passes, cached on disk.

pub mod cache;
pub mod optical_depth;
pub mod scattering;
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
    /// each float exactly), plus the crate version whose algorithms made the tables.
    pub fn params_text(&self) -> String {
        format!("cumulus {}\n{:#?}\n{:#?}\n", env!("CARGO_PKG_VERSION"), self.optical_depth, self.scattering)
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
        let optical_depth = OpticalDepthLut::new(device, queue, &settings.optical_depth)?;
        let mut encoder = device.create_command_encoder(&Default::default());
        optical_depth.encode(&mut encoder, timer);
        queue.submit([encoder.finish()]);
        let scattering = scattering::compute(device, queue, &settings.scattering, timer, progress)?;
        Ok(Self { optical_depth, scattering })
    }

    /// Writes the LUTs to a cache file (atomically).
    pub fn save(&self, device: &wgpu::Device, queue: &wgpu::Queue, settings: &LutSettings, path: &Path) -> Result<()> {
        let od = crate::gpu::readback::read_texture_bytes(device, queue, &self.optical_depth.texture)?;
        let r = settings.optical_depth.resolution;
        let s = &settings.scattering;
        let levels: Vec<f64> = self.scattering.levels.iter().flat_map(level_values).collect();
        let sections = [
            Section { name: OPTICAL_DEPTH_SECTION.into(), dims: r, data: od },
            Section {
                name: SCATTERING_SECTION.into(),
                dims: [s.surface[0], s.surface[1], s.surface[2], s.levels],
                data: bytemuck::cast_slice(&self.scattering.data).to_vec(),
            },
            Section {
                name: LEVELS_SECTION.into(),
                dims: [s.levels, LEVEL_VALUES as u32, 1, 1],
                data: bytemuck::cast_slice(&levels).to_vec(),
            },
        ];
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
        let find = |name: &str| sections.iter().find(|s| s.name == name).ok_or(CacheMiss::ChecksumMismatch);
        let (od, sc, lv) = (find(OPTICAL_DEPTH_SECTION)?, find(SCATTERING_SECTION)?, find(LEVELS_SECTION)?);
        let optical_depth = OpticalDepthLut::new(device, queue, &settings.optical_depth)
            .map_err(|e| CacheMiss::Unreadable(e.to_string()))?;
        let s = &settings.scattering;
        let texels = (s.surface[0] * s.surface[1] * s.surface[2] * s.levels) as usize;
        // The parameters match, so a size mismatch means a damaged file whose checksum was forged
        // or a writer bug: either way, not usable.
        if od.data.len() as u64 != optical_depth.texel_bytes()
            || sc.data.len() != texels * 8
            || lv.data.len() != s.levels as usize * LEVEL_VALUES * 8
        {
            return Err(CacheMiss::ChecksumMismatch);
        }
        optical_depth.upload(queue, &od.data);
        let data: Vec<[f32; 2]> = bytemuck::pod_collect_to_vec(&sc.data);
        let values: Vec<f64> = bytemuck::pod_collect_to_vec(&lv.data);
        let levels = values
            .chunks_exact(LEVEL_VALUES)
            .map(|v| LevelReport {
                tau: v[0] as f32,
                orders: v[1] as u32,
                converged: v[2] != 0.0,
                single: v[3],
                multiple: v[4],
                tail: v[5],
                transmitted: v[6],
            })
            .collect();
        let scattering = ScatteringLut::from_data(device, queue, *s, data, levels);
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
            let luts = Self::compute(device, queue, settings, timer, progress)?;
            return Ok((
                luts,
                LutSource::InMemory { miss: CacheMiss::Missing, why: "caching is off (no cache folder)".into() },
            ));
        };
        match Self::load(device, queue, settings, cache) {
            Ok(luts) => Ok((luts, LutSource::Cache)),
            Err(miss) => {
                let writable = cache::writable(cache);
                let luts = Self::compute(device, queue, settings, timer, progress)?;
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

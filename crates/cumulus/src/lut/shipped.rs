//! The scattering tables shipped with the crate: the default quality for the default droplets
//! (`luts/scattering-default.bin`, written by `scripts/make-shipped-luts.sh`), so a first render
//! needs no multi-minute precompute. The optical-depth table depends on the scene's seed and is
//! always computed (it takes about a second).
//!
//! The tables are used only when their parameter text matches the settings asked for exactly,
//! and that text holds a hash of everything that generates them: the flattened WGSL of the
//! scattering passes and the Rust that sets them up (settings, quadrature, kernel, passes). Any
//! edit there changes the hash, so a stale table is never used; a test then fails until the
//! script regenerates the file.

use super::cache::{self, CacheMiss, Section};
use super::scattering::{LevelReport, ScatteringLut, ScatteringSettings};
use super::{LEVEL_VALUES, LEVELS_SECTION, SCATTERING_SECTION, level_values};

/// The shipped file (a LUT cache container holding the scattering and levels sections).
const SHIPPED: &[u8] = include_bytes!("../../luts/scattering-default.bin");

/// The passes whose WGSL generates the scattering tables.
const PASSES: [&str; 4] = ["scattering_single", "scattering_gather", "scattering_integrate", "scattering_surface"];

/// The Rust that generates them.
const RUST_SOURCES: [&str; 3] = [
    include_str!("scattering/mod.rs"),
    include_str!("scattering/quadrature.rs"),
    include_str!("scattering/precompute.rs"),
];

/// CRC-32 of every source the scattering tables are generated from (see the module doc).
pub fn algorithm_hash() -> u32 {
    let mut hasher = crc32fast::Hasher::new();
    for pass in PASSES {
        hasher.update(crate::gpu::shaders::source(pass).as_bytes());
    }
    for source in RUST_SOURCES {
        hasher.update(source.as_bytes());
    }
    hasher.finalize()
}

/// The identity of scattering tables made with `settings` by this build's algorithm.
pub fn params_text(settings: &ScatteringSettings) -> String {
    format!("cumulus scattering tables\nalgorithm {:08x}\n{settings:#?}\n", algorithm_hash())
}

/// The shipped tables as sections, if they were made with exactly `settings` by this build's
/// algorithm; otherwise why not.
pub fn sections(settings: &ScatteringSettings) -> Result<Vec<Section>, CacheMiss> {
    cache::decode(SHIPPED, &params_text(settings))
}

/// The shipped tables on the GPU, if they are the ones `settings` ask for.
pub fn load(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    settings: &ScatteringSettings,
) -> Result<ScatteringLut, CacheMiss> {
    scattering_from_sections(device, queue, settings, &sections(settings)?)
}

/// The file the script writes: `lut`'s scattering and levels sections under
/// [`params_text`].
pub fn encode(lut: &ScatteringLut) -> Vec<u8> {
    cache::encode(&params_text(&lut.settings), &scattering_sections(lut))
}

/// `lut`'s scattering table and level reports as cache sections.
pub(super) fn scattering_sections(lut: &ScatteringLut) -> [Section; 2] {
    let s = &lut.settings;
    let levels: Vec<f64> = lut.levels.iter().flat_map(level_values).collect();
    [
        Section {
            name: SCATTERING_SECTION.into(),
            dims: [s.surface[0], s.surface[1], s.surface[2], s.levels],
            data: bytemuck::cast_slice(&lut.data).to_vec(),
        },
        Section {
            name: LEVELS_SECTION.into(),
            dims: [s.levels, LEVEL_VALUES as u32, 1, 1],
            data: bytemuck::cast_slice(&levels).to_vec(),
        },
    ]
}

/// The scattering table of cache `sections` whose parameters matched `settings`.
pub(super) fn scattering_from_sections(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    settings: &ScatteringSettings,
    sections: &[Section],
) -> Result<ScatteringLut, CacheMiss> {
    let find = |name: &str| sections.iter().find(|s| s.name == name).ok_or(CacheMiss::ChecksumMismatch);
    let (sc, lv) = (find(SCATTERING_SECTION)?, find(LEVELS_SECTION)?);
    let s = settings;
    let texels = (s.surface[0] * s.surface[1] * s.surface[2] * s.levels) as usize;
    // The parameters match, so a size mismatch means a damaged file whose checksum was forged or
    // a writer bug: either way, not usable.
    if sc.data.len() != texels * 8 || lv.data.len() != s.levels as usize * LEVEL_VALUES * 8 {
        return Err(CacheMiss::ChecksumMismatch);
    }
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
    Ok(ScatteringLut::from_data(device, queue, *s, data, levels))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cumulus_core::phase::PhaseFunction;
    use cumulus_core::scene::{LutQuality, Scene};

    /// The default preset's scattering settings, which the shipped file must hold.
    fn default_settings() -> ScatteringSettings {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
        let scene = Scene::load(std::path::Path::new(path), &[]).expect("default preset loads");
        assert_eq!(scene.clouds.lut_quality, LutQuality::Default);
        ScatteringSettings::for_quality(LutQuality::Default, PhaseFunction::from_clouds(&scene.clouds))
    }

    #[test]
    fn the_shipped_scattering_tables_are_current() {
        if let Err(miss) = sections(&default_settings()) {
            panic!(
                "the shipped scattering tables (luts/scattering-default.bin) are not the ones this build makes: {miss}; \
                 run scripts/make-shipped-luts.sh"
            );
        }
    }

    #[test]
    fn other_settings_do_not_get_the_shipped_tables() {
        let low = ScatteringSettings { levels: default_settings().levels - 1, ..default_settings() };
        assert!(matches!(sections(&low), Err(CacheMiss::StaleParameters { .. })));
    }
}

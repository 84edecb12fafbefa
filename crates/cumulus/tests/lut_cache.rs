//! The particle LUT cache: a matching file is used; a missing, truncated, bit-flipped, wrong-version
//! or wrong-parameter file is detected, said why, and replaced by freshly computed tables.

use cumulus::gpu::{GpuContext, Timer};
use cumulus::lut::cache::CacheMiss;
use cumulus::lut::{LutSettings, LutSource, ParticleLuts};
use cumulus_core::scene::{Clouds, LutQuality};
use std::path::Path;

mod common;
use common::context;

fn load_or_compute(ctx: &GpuContext, settings: &LutSettings, path: &Path) -> (ParticleLuts, LutSource) {
    ParticleLuts::load_or_compute(&ctx.device, &ctx.queue, settings, Some(path), &mut Timer::disabled(), &mut |_, _| {})
        .unwrap()
}

/// A damaged cache file: what was done to it, its bytes, and the reason it must be refused for.
type DamagedCache = (&'static str, Vec<u8>, fn(&CacheMiss) -> bool);

#[test]
fn cache_is_used_only_when_it_matches() {
    let Some(ctx) = context() else { return };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("lut_cache");
    let _ = std::fs::remove_dir_all(&dir);
    let path = dir.join("particle_luts.bin");
    let settings = LutSettings::new(&Clouds::default(), LutQuality::Low);

    let (first, source) = load_or_compute(&ctx, &settings, &path);
    assert_eq!(source, LutSource::Computed(CacheMiss::Missing));
    let (again, source) = load_or_compute(&ctx, &settings, &path);
    assert_eq!(source, LutSource::Cache);
    assert_eq!(again.scattering.data, first.scattering.data, "the cache round-trips the tables exactly");
    assert_eq!(again.scattering.levels, first.scattering.levels);
    let od_first = first.optical_depth.read(&ctx.device, &ctx.queue).unwrap();
    assert_eq!(again.optical_depth.read(&ctx.device, &ctx.queue).unwrap(), od_first);

    let good = std::fs::read(&path).unwrap();
    let cases: [DamagedCache; 4] = [
        ("truncated", good[..good.len() / 3].to_vec(), |m| matches!(m, CacheMiss::Truncated)),
        (
            "bit flip",
            {
                let mut b = good.clone();
                b[good.len() / 2] ^= 4;
                b
            },
            |m| matches!(m, CacheMiss::ChecksumMismatch),
        ),
        (
            "wrong version",
            {
                let mut b = good.clone();
                b[8] = b[8].wrapping_add(1);
                b
            },
            |m| matches!(m, CacheMiss::WrongVersion { .. }),
        ),
        ("not a cache", b"PNG...".to_vec(), |m| matches!(m, CacheMiss::NotACache)),
    ];
    for (what, bytes, expected) in cases {
        std::fs::write(&path, bytes).unwrap();
        let (luts, source) = load_or_compute(&ctx, &settings, &path);
        match &source {
            LutSource::Computed(miss) => assert!(expected(miss), "{what}: wrong reason {miss}"),
            LutSource::Cache => panic!("{what}: a damaged cache was used"),
            LutSource::InMemory { why, .. } => panic!("{what}: the rebuilt tables were not cached: {why}"),
        }
        assert_eq!(luts.scattering.data, first.scattering.data, "{what}: recomputed tables");
        assert_eq!(std::fs::read(&path).unwrap(), good, "{what}: the cache was rewritten");
    }

    // Other parameters: other seed (optical depth) and other phase function (scattering).
    let mut clouds = Clouds { seed: 2, ..Clouds::default() };
    let other = LutSettings::new(&clouds, LutQuality::Low);
    let (_, source) = load_or_compute(&ctx, &other, &path);
    match source {
        LutSource::Computed(CacheMiss::StaleParameters { first_difference }) => {
            assert!(first_difference.contains("seed"), "{first_difference}")
        }
        s => panic!("stale parameters not detected: {s:?}"),
    }
    clouds.seed = 1;
    clouds.droplet_diameter_um = 10.0;
    let (_, source) = load_or_compute(&ctx, &LutSettings::new(&clouds, LutQuality::Low), &path);
    assert!(matches!(source, LutSource::Computed(CacheMiss::StaleParameters { .. })), "{source:?}");
}

/// A cache location that cannot be written (its folder is a file) is found before the build:
/// the LUTs are computed in memory, the reason is given, and nothing fails.
#[test]
fn an_unusable_cache_location_builds_in_memory() {
    let Some(ctx) = common::context() else { return };
    let dir = std::env::temp_dir().join(format!("cumulus-cache-unusable-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let not_a_folder = dir.join("file");
    std::fs::write(&not_a_folder, b"x").unwrap();
    let path = not_a_folder.join("particle_luts.bin");
    let settings = LutSettings::new(&Clouds::default(), LutQuality::Low);
    let (_, source) = load_or_compute(&ctx, &settings, &path);
    match source {
        LutSource::InMemory { why, .. } => assert!(why.contains(&*not_a_folder.to_string_lossy()), "{why}"),
        other => panic!("expected an in-memory build, got {other:?}"),
    }
    assert!(!path.exists());
}

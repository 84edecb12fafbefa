//! `cumulus export --stats` end to end on the presets of the four cloud types: the structure
//! statistics of each cloud field (vertical optical depth over the innermost ring, 12.3 m columns) are those of real
//! cumulus (docs/clouds.md): transect power-spectrum slopes between −2.2 and −1.3 at 50–400 m
//! and 1.5–6 km (Cahalan & Snider 1989: −5/3), area–perimeter dimension between 1.25 and 1.45
//! (Lovejoy 1982: 1.35). CPU only: it runs without a GPU.

mod common;

use common::{cumulus, scratch, stderr};

/// Measured (50-400 m slope, 1.5-6 km slope, D over clouds): humilis -2.08, -1.36, 1.29 (28);
/// mediocris (default) -2.09, -1.44, 1.30 (46); congestus -1.92, -1.80, 1.30 (28);
/// stratocumulus -1.99, -1.54, 1.38 (23).
const TYPE_PRESETS: [&str; 4] = ["humilis", "default", "congestus", "stratocumulus"];

#[test]
fn every_cloud_type_has_the_structure_of_real_cumulus() {
    let dir = scratch("field-statistics");
    let mut failures = Vec::new();
    for preset in TYPE_PRESETS {
        let json = dir.join(format!("{preset}.json"));
        let scene = format!("scenes/{preset}.toml");
        let o = cumulus(&["export", &scene, "--stats", json.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("50-400 m") && err.contains("area-perimeter dimension"), "{err}");
        let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
        let get = |key: &str| stats[key].as_f64().unwrap_or(f64::NAN);
        let (small, large, dimension, clouds) = (
            get("small_scale_slope"),
            get("large_scale_slope"),
            get("area_perimeter_dimension"),
            get("clouds_counted"),
        );
        eprintln!("{preset}: {small:.2}, {large:.2}, D {dimension:.2} over {clouds} clouds");
        if !(-2.2..=-1.3).contains(&small) {
            failures.push(format!("{preset}: 50-400 m slope {small}"));
        }
        if !(-2.2..=-1.3).contains(&large) {
            failures.push(format!("{preset}: 1.5-6 km slope {large}"));
        }
        if !(1.25..=1.45).contains(&dimension) || clouds < 15.0 {
            failures.push(format!("{preset}: area-perimeter dimension {dimension} over {clouds} clouds"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn stats_alone_is_an_export() {
    // --stats needs no other output, and a bad grid size is refused with the range.
    let o = cumulus(&["export", "--stats", "/tmp/never.json", "--stats-columns", "8"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("64..=4096"), "{}", stderr(&o));
    assert!(!std::path::Path::new("/tmp/never.json").exists());
}

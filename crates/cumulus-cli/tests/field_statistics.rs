//! `cumulus export --stats` end to end on the default scene: the structure statistics of its
//! cloud field (vertical optical depth over the innermost ring, 12.3 m columns) are those of real
//! cumulus (docs/clouds.md): transect power-spectrum slopes between −2.2 and −1.3 at 50–400 m
//! and 1.5–6 km (Cahalan & Snider 1989: −5/3), area–perimeter dimension between 1.25 and 1.45
//! (Lovejoy 1982: 1.35). CPU only: it runs without a GPU.

mod common;

use common::{cumulus, scratch, stderr};

#[test]
fn the_default_field_has_the_structure_of_real_cumulus() {
    let dir = scratch("field-statistics");
    let json = dir.join("stats.json");
    let o = cumulus(&["export", "scenes/default.toml", "--stats", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let get = |key: &str| stats[key].as_f64().unwrap_or_else(|| panic!("{key} missing: {stats}"));
    // Measured: -2.18, -1.61, 1.38 over 51 clouds.
    let (small, large, dimension) =
        (get("small_scale_slope"), get("large_scale_slope"), get("area_perimeter_dimension"));
    assert!((-2.2..=-1.3).contains(&small), "50-400 m slope {small}");
    assert!((-2.2..=-1.3).contains(&large), "1.5-6 km slope {large}");
    assert!((1.25..=1.45).contains(&dimension), "area-perimeter dimension {dimension}");
    assert!(get("clouds_counted") >= 20.0, "{stats}");
    // The printed summary names the figures.
    let err = stderr(&o);
    assert!(err.contains("50-400 m") && err.contains("area-perimeter dimension"), "{err}");
}

#[test]
fn stats_alone_is_an_export() {
    // --stats needs no other output, and a bad grid size is refused with the range.
    let o = cumulus(&["export", "--stats", "/tmp/never.json", "--stats-columns", "8"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("64..=4096"), "{}", stderr(&o));
    assert!(!std::path::Path::new("/tmp/never.json").exists());
}

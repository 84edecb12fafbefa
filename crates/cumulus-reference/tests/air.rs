//! The air along camera rays with clouds (`AirLight::Clouds`: their shadows and their light,
//! traced below the clouds' top; `AirLight::Shadowed`: their shadows alone) against the clear
//! sky's in-scatter (`AirLight::Clear`), on the sunset preset, where the air toward a sun 3
//! degrees high is the largest part of the light.

use cumulus_core::Scene;
use cumulus_reference::frame::from_scene;
use cumulus_reference::tracer::{AirLight, Render};

const SIZE: [u32; 2] = [24, 14];
const SPP: u32 = 12;

fn sunset(overrides: &[&str]) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/sunset.toml");
    let text = std::fs::read_to_string(path).expect("the sunset preset");
    let overrides: Vec<String> = overrides.iter().map(|s| (*s).to_string()).collect();
    Scene::parse(&text, path, &overrides).expect("a valid scene")
}

/// Mean luminance of the frame of `scene` with the clear air, the shadowed and the traced one,
/// the sun's pixels left out (those over ten times the median: the disk would outweigh
/// everything else).
fn mean_luminances(scene: &Scene) -> [f64; 3] {
    let mut frame = from_scene(scene, SIZE).expect("a field");
    [AirLight::Clear, AirLight::Shadowed, AirLight::Clouds].map(|air| {
        frame.air_light = air;
        let mut render = Render::new(&frame, 7);
        render.add_samples(SPP, &|_| {});
        let mut luminance: Vec<f64> = render
            .image()
            .radiance
            .iter()
            .map(|c| 0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2]))
            .collect();
        luminance.sort_by(f64::total_cmp);
        let median = luminance[luminance.len() / 2];
        let kept: Vec<f64> = luminance.into_iter().filter(|&l| l <= 10.0 * median).collect();
        kept.iter().sum::<f64>() / kept.len() as f64
    })
}

#[test]
fn without_clouds_the_traced_air_is_the_clear_sky() {
    let [clear, shadowed, traced] = mean_luminances(&sunset(&["clouds.enabled=false"]));
    // Nothing shadows the air: the same samples, the same image.
    assert_eq!(shadowed, clear, "shadowed air without clouds");
    // The traced in-scatter of the sky and ground light replaces the clear sky's Psi_ms, which
    // approximates the same light (isotropically): measured 1.016 of it.
    let ratio = traced / clear;
    eprintln!("no clouds: traced air / clear air {ratio:.3}");
    assert!((0.97..1.05).contains(&ratio), "traced air {traced:.1} against clear {clear:.1} cd/m2: ratio {ratio:.3}");
}

#[test]
fn the_clouds_shadow_the_air_toward_a_low_sun() {
    let [clear, shadowed, traced] = mean_luminances(&sunset(&[]));
    // At 3 degrees the sun's rays to the air under the layer cross tens of kilometres of it:
    // the air's forward glow toward the sun is mostly in shadow (measured 0.50 of the clear
    // air's frame at this size, 0.49 over the clouds at 96x54).
    let ratio = traced / clear;
    eprintln!("clouds: traced air / clear air {ratio:.3}");
    assert!(ratio < 0.85, "traced air {traced:.1} against clear {clear:.1} cd/m2: ratio {ratio:.3}");
    // Their shadows alone, the higher orders left the clear sky's: measured 0.516, so the traced
    // higher orders change the frame by 3 %.
    let ratio = shadowed / clear;
    eprintln!("clouds: shadowed air / clear air {ratio:.3}");
    assert!(ratio < 0.85, "shadowed air {shadowed:.1} against clear {clear:.1} cd/m2: ratio {ratio:.3}");
}

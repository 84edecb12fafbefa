use std::path::Path;

use glam::Vec3;

use super::*;

#[test]
fn empty_text_is_the_default_scene() {
    assert_eq!(Scene::parse("", "empty.toml", &[]).unwrap(), Scene::default());
}

#[test]
fn toml_round_trip() {
    let mut scene = Scene::default();
    assert_eq!(Scene::parse(&scene.to_toml_string(), "default", &[]).unwrap(), scene);
    scene.camera.look_at_m = Some([100.0, 250.0, -2000.0]);
    scene.render.tonemapper = Tonemapper::Reinhard;
    scene.clouds.seed = 42;
    scene.atmosphere.mie_g = -0.3;
    let text = scene.to_toml_string();
    assert_eq!(Scene::parse(&text, "changed", &[]).unwrap(), scene, "{text}");
}

#[test]
fn overrides_set_values() {
    let overrides = [
        "camera.fov_y_deg=45",
        "sun.elevation_deg=-2",
        "render.tonemapper=aces",
        "camera.size=[320,180]",
        "ground.albedo=[0.1,0.2,0.3]",
        "clouds.enabled = false",
        "camera.look_at_m=[0, 0, -1000]",
    ]
    .map(String::from);
    let scene = Scene::parse("[camera]\nfov_y_deg = 30\n", "o.toml", &overrides).unwrap();
    assert_eq!(scene.camera.fov_y_deg, 45.0);
    assert_eq!(scene.sun.elevation_deg, -2.0);
    assert_eq!(scene.render.tonemapper, Tonemapper::Aces);
    assert_eq!(scene.camera.size, [320, 180]);
    assert_eq!(scene.ground.albedo, [0.1, 0.2, 0.3]);
    assert!(!scene.clouds.enabled);
    assert_eq!(scene.camera.look_at_m, Some([0.0, 0.0, -1000.0]));
    // Later overrides win.
    let twice = ["camera.fov_y_deg=45", "camera.fov_y_deg=50"].map(String::from);
    assert_eq!(Scene::parse("", "o.toml", &twice).unwrap().camera.fov_y_deg, 50.0);
}

#[test]
fn directions_follow_the_compass() {
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
    let mut camera = Camera { pitch_deg: 0.0, ..Camera::default() };
    assert!(close(camera.forward(), Vec3::NEG_Z), "yaw 0 looks north");
    camera.yaw_deg = 90.0;
    assert!(close(camera.forward(), Vec3::X), "yaw 90 looks east");
    camera.look_at_m = Some([0.0, 300.0, 10.0]);
    assert!(close(camera.forward(), Vec3::Z), "look_at overrides yaw");
    let sun = Sun { elevation_deg: 90.0, ..Sun::default() };
    assert!(close(sun.direction(), Vec3::Y));
    let sun = Sun { elevation_deg: 0.0, azimuth_deg: 180.0, ..Sun::default() };
    assert!(close(sun.direction(), Vec3::Z), "azimuth 180 is south");
}

#[test]
fn tonemapper_names_match_the_file_format() {
    for tonemapper in Tonemapper::ALL {
        let text = format!("render.tonemapper = \"{}\"", tonemapper.name());
        assert_eq!(Scene::parse(&text, "t.toml", &[]).unwrap().render.tonemapper, tonemapper);
    }
}

#[test]
fn every_preset_parses() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Scene::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(count >= 2, "expected the presets in {}", dir.display());
}

#[test]
fn a_clamped_view_is_valid_and_keeps_what_was_allowed() {
    let mut scene = Scene::default();
    scene.camera.position_m = [2e6, -50.0, f32::NAN];
    scene.camera.yaw_deg = -725.0;
    scene.camera.pitch_deg = 90.0;
    scene.camera.fov_y_deg = 179.0;
    scene.sun.elevation_deg = -30.0;
    scene.sun.illuminance_lux = 0.0;
    scene.render.exposure_ev100 = 99.0;
    scene.clamp_view_to_allowed();
    assert!(scene.validate().is_ok(), "{:?}", scene.validate());
    assert_eq!(scene.camera.position_m, [1e6, 0.5, -1e6]);
    assert_eq!(scene.camera.yaw_deg, 355.0);
    assert_eq!((scene.camera.pitch_deg, scene.sun.elevation_deg), (89.9, -10.0));
    assert!(scene.sun.illuminance_lux > 0.0);

    let mut allowed = Scene::default();
    allowed.clamp_view_to_allowed();
    assert_eq!(allowed, Scene::default(), "values in range are kept");
}

#[test]
fn the_sun_rises_in_the_east_and_culminates_in_the_south() {
    let (noon_el, noon_az) = Sun::at_solar_time(12.0);
    assert!((noon_el - 60.0).abs() < 0.01, "{noon_el}");
    assert!((noon_az - 180.0).abs() < 0.01, "{noon_az}");
    let (_, morning_az) = Sun::at_solar_time(8.0);
    assert!(morning_az > 45.0 && morning_az < 135.0, "{morning_az}");
    assert_eq!(Sun::at_solar_time(0.0).0, -10.0);
}

//! Every kind of scene error names where the bad value is (`file:line:column` or the `--set`
//! override), the key path, the value and what is allowed.

use std::path::Path;

use cumulus_core::{Scene, SceneError};

const FILE: &str = "scenes/bad.toml";

/// The error message for scene `text` (named [`FILE`]) with `overrides`.
fn error(text: &str, overrides: &[&str]) -> String {
    let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
    match Scene::parse(text, FILE, &overrides) {
        Ok(scene) => panic!("expected an error, parsed {scene:?}"),
        Err(e) => e.to_string(),
    }
}

/// Asserts that `message` is one line containing every one of `parts`.
#[track_caller]
fn assert_mentions(message: &str, parts: &[&str]) {
    assert!(!message.contains('\n'), "not one line: {message}");
    for part in parts {
        assert!(message.contains(part), "{message:?} lacks {part:?}");
    }
}

#[test]
fn missing_file_names_the_path_and_the_os_error() {
    let path = Path::new("no/such/dir/missing.toml");
    let os_error = std::fs::read_to_string(path).unwrap_err().to_string();
    let e = Scene::load(path, &[]).unwrap_err();
    assert!(matches!(e, SceneError::Read { .. }));
    assert_mentions(&e.to_string(), &["no/such/dir/missing.toml", &os_error]);
}

#[test]
fn unreadable_file_names_the_path_and_the_os_error() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("not-utf8.toml");
    std::fs::write(&path, b"[camera]\nfov_y_deg = \xff\n").unwrap();
    let message = Scene::load(&path, &[]).unwrap_err().to_string();
    assert_mentions(&message, &[&path.display().to_string(), "valid UTF-8"]);
}

#[test]
fn syntax_error_names_file_line_column_and_toml_message() {
    let message = error("[camera]\nfov_y_deg = = 5\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:13: TOML syntax error", "extra `=`"]);
    let message = error("[sun]\nelevation_deg = 3\nelevation_deg = 4\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:3:1: TOML syntax error", "duplicate key"]);
}

#[test]
fn unknown_key_names_the_key_and_the_allowed_keys() {
    let camera_keys = "allowed keys: position_m, yaw_deg, pitch_deg, look_at_m, fov_y_deg, size";
    let message = error("[camera]\nfovv = 45\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:1: unknown key `fovv` in [camera]; ", camera_keys]);
    // A dotted key and an inline table point at the key itself.
    let message = error("\ncamera.fovv = 45\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:8: unknown key `fovv` in [camera]"]);
    let message = error("camera = { fov_y_deg = 45, fovv = 1 }\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:1:28: unknown key `fovv` in [camera]"]);
    let message = error("[clouds]\ncover = 0.2\n", &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:2:1: unknown key `cover` in [clouds]",
            "allowed keys: enabled, coverage, altitude_m, thickness_m, density, extinction_per_m, \
             seed",
        ],
    );
}

#[test]
fn unknown_top_level_table_lists_the_tables() {
    let message = error("[camera]\nfov_y_deg = 45\n\n[camra]\nsize = [1, 1]\n", &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:4:2: unknown key `camra` in the top level; ",
            "allowed keys: camera, sun, atmosphere, ground, render, clouds",
        ],
    );
}

#[test]
fn wrong_type_names_the_key_and_the_expected_type() {
    let message = error("[camera]\nfov_y_deg = \"wide\"\n", &[]);
    assert_eq!(message, "scenes/bad.toml:2:13: camera.fov_y_deg = \"wide\" has the wrong type: expected a number");
    let message = error("[camera]\nsize = [1, 2, 3]\n", &[]);
    assert_mentions(
        &message,
        &["scenes/bad.toml:2:8: camera.size = [1, 2, 3] has the wrong type: expected an array of \
           2 integers"],
    );
    let message = error("[camera]\nsize = [640, -480]\n", &[]);
    assert_mentions(
        &message,
        &["scenes/bad.toml:2:14: camera.size[1] = -480 has the wrong type: expected an \
           integer from 0 to 4294967295"],
    );
    let message = error("[render]\nexposure_ev100 = 12\ntonemapper = 3\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:3:14: render.tonemapper = 3 has the wrong type: expected a string"]);
    // An optional key absent from the defaults still names itself and its type.
    let message = error("[clouds]\nweather_map = 5\n", &[]);
    assert_eq!(message, "scenes/bad.toml:2:15: clouds.weather_map = 5 has the wrong type: expected a string");
    let message = error("", &["clouds.weather_map=5"]);
    assert_eq!(message, "--set clouds.weather_map=5: clouds.weather_map = 5 has the wrong type: expected a string");
    let message = error("[clouds]\nenabled = 1\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:11: clouds.enabled = 1", "expected a boolean"]);
    let message = error("sun = 5\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:1:7: sun = 5", "expected a table"]);
    let message = error("[[camera]]\nfov_y_deg = 45\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:1:1: camera = ", "expected a table"]);
}

#[test]
fn out_of_range_names_the_value_and_the_range_with_units() {
    let message = error("[camera]\nyaw_deg = 10\nfov_y_deg = 500\n", &[]);
    assert_eq!(message, "scenes/bad.toml:3:13: camera.fov_y_deg = 500 is out of range: allowed 1..=170 (degrees)");
    let message = error("[atmosphere]\nmie_g = 1.0\n", &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:2:9: atmosphere.mie_g = 1.0 is out of range",
            "allowed greater than -1 and less than 1 (unitless)",
        ],
    );
    let message = error("[camera]\nsize = [0, 100]\n", &[]);
    assert_mentions(
        &message,
        &["scenes/bad.toml:2:8: camera.size = [0, 100] is out of range: allowed 1..=16384 (pixels)"],
    );
    let message = error("[camera]\nposition_m = [0, -5, 0]\n", &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:2:14: camera.position_m = [0, -5, 0] is out of range",
            "y (altitude above ground) 0.5..=100000 (m)",
        ],
    );
    let message = error("[ground]\nalbedo = [0.5, 1.5, 0.5]\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:10: ground.albedo = [0.5, 1.5, 0.5]", "0..=1 (unitless)"]);
}

#[test]
fn top_radius_must_be_above_the_planet_radius() {
    let text = "[atmosphere]\nplanet_radius_m = 6360000\ntop_radius_m = 6000000\n";
    let message = error(text, &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:3:16: atmosphere.top_radius_m = 6000000 is out of range",
            "greater than 6360000 and at most 7360000 (m)",
        ],
    );
    // An unwritten default that the planet radius makes invalid is reported at the planet radius.
    let message = error("# Big planet\n[atmosphere]\nplanet_radius_m = 7e6\n", &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:3:19: atmosphere.top_radius_m = 6460000.0 (default) is out of range",
            "greater than 7000000 and at most 8000000 (m)",
        ],
    );
}

#[test]
fn look_at_must_be_away_from_the_camera_and_not_vertical() {
    let text = "[camera]\nposition_m = [10, 300, 20]\nlook_at_m = [10, 300, 20]\n";
    let message = error(text, &[]);
    assert_mentions(
        &message,
        &[
            "scenes/bad.toml:3:13: camera.look_at_m = [10, 300, 20] is out of range",
            "at least 1 m from camera.position_m",
        ],
    );
    let message = error("[camera]\nlook_at_m = [0, 1000, 0]\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:13: camera.look_at_m", "view pitch -89.9..=89.9 (degrees)"]);
}

#[test]
fn non_finite_numbers_are_out_of_range() {
    let message = error("[sun]\nelevation_deg = nan\n", &[]);
    assert_mentions(
        &message,
        &["scenes/bad.toml:2:17: sun.elevation_deg = nan is out of range: allowed -10..=90 (degrees)"],
    );
    let message = error("[render]\nexposure_ev100 = +inf\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:18: render.exposure_ev100 = inf", "-10..=30 (EV100)"]);
    let message = error("[camera]\nposition_m = [-inf, 300, 0]\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml:2:14: camera.position_m = [-inf, 300, 0]"]);
}

#[test]
fn bad_choice_lists_the_choices() {
    let message = error("[render]\ntonemapper = \"filmic\"\n", &[]);
    assert_eq!(
        message,
        "scenes/bad.toml:2:14: render.tonemapper = \"filmic\" is not a tonemapper; choices: agx, \
         aces, reinhard, linear"
    );
}

#[test]
fn malformed_override_names_the_override() {
    let message = error("", &["foo"]);
    assert_mentions(&message, &["--set foo: malformed override", "key.path=value"]);
    let message = error("", &["camera..fov_y_deg=4"]);
    assert_mentions(&message, &["--set camera..fov_y_deg=4: malformed override", "key path"]);
    let message = error("", &["camera.size="]);
    assert_mentions(&message, &["--set camera.size=: malformed override", "no value"]);
    let message = error("", &["camera.size=[320,"]);
    assert_mentions(&message, &["--set camera.size=[320,: malformed override", "not a TOML value"]);
    let message = error("[camera]\nfov_y_deg = 45\n", &["camera.fov_y_deg.x=1"]);
    assert_mentions(
        &message,
        &["--set camera.fov_y_deg.x=1: malformed override", "`camera.fov_y_deg` holds a value (integer), not a table"],
    );
}

#[test]
fn override_errors_name_the_override_instead_of_the_file() {
    // The file's value is fine; the override replaces it.
    let message = error("[camera]\nfov_y_deg = 45\n", &["camera.fov_y_deg=500"]);
    assert_eq!(
        message,
        "--set camera.fov_y_deg=500: camera.fov_y_deg = 500 is out of range: allowed 1..=170 \
         (degrees)"
    );
    let message = error("", &["render.tonemapper=filmic"]);
    assert_eq!(
        message,
        "--set render.tonemapper=filmic: render.tonemapper = \"filmic\" is not a tonemapper; \
         choices: agx, aces, reinhard, linear"
    );
    let message = error("", &["camera.fov_y_deg=wide"]);
    assert_mentions(
        &message,
        &["--set camera.fov_y_deg=wide: camera.fov_y_deg = \"wide\" has the wrong type: expected \
           a number"],
    );
    let message = error("[camera]\n", &["camera.fovv=45"]);
    assert_mentions(&message, &["--set camera.fovv=45: unknown key `fovv` in [camera]; allowed keys: position_m"]);
    let message = error("", &["camra.fov_y_deg=45"]);
    assert_mentions(
        &message,
        &["--set camra.fov_y_deg=45: unknown key `camra` in the top level; allowed keys: camera"],
    );
    let message = error("", &["camera={ size = [0, 10] }"]);
    assert_mentions(&message, &["--set camera={ size = [0, 10] }: camera.size = [0, 10]"]);
    // An error in the file is still reported in the file.
    let message = error("[sun]\nelevation_deg = 100\n", &["camera.fov_y_deg=50"]);
    assert_mentions(&message, &["scenes/bad.toml:2:17: sun.elevation_deg = 100 is out of range"]);
}

#[test]
fn override_that_invalidates_a_default_is_named() {
    let message = error("", &["atmosphere.planet_radius_m=7e6"]);
    assert_mentions(
        &message,
        &["--set atmosphere.planet_radius_m=7e6: atmosphere.top_radius_m = 6460000.0 (default) is \
           out of range: allowed greater than 7000000 and at most 8000000 (m)"],
    );
}

#[test]
fn a_weather_map_height_needs_a_weather_map() {
    let message = error("[clouds]\nweather_map_height = true\n", &[]);
    assert_mentions(&message, &["scenes/bad.toml", "clouds.weather_map_height", "true", "clouds.weather_map"]);
}

#[test]
fn a_light_term_alone_is_refused_in_raymarch_mode() {
    let e = error("[render]\nmode = \"raymarch\"\nlight_term = \"beam\"\n", &[]);
    assert_mentions(&e, &["render.light_term", "\"beam\"", "\"all\" in raymarch mode"]);
    let e = error("", &["render.light_term=sun"]);
    assert_mentions(&e, &["render.light_term", "\"sun\"", "all, beam, diffused_sun, sky_ground, none"]);
    assert!(Scene::parse("[render]\nlight_term = \"diffused_sun\"\n", FILE, &[]).is_ok());
}

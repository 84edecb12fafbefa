//! Range checks of a deserialized scene. Each allowed range is stated once, here: the checks
//! and their error messages use these constants, and the field docs name them.

use std::fmt;

use glam::Vec3;

use super::{Atmosphere, BlendMode, Camera, Clouds, Ground, LightTerm, Render, Scene, Sun};

/// Camera `x` and `z`.
const CAMERA_HORIZONTAL_M: Allowed = Allowed::closed(-1e6, 1e6, "m");
/// Camera `y`, the altitude above the ground.
const CAMERA_ALTITUDE_M: Allowed = Allowed::closed(0.5, 1e5, "m");
/// Every compass azimuth: camera yaw, sun azimuth, wind direction.
const COMPASS_DEG: Allowed = Allowed::closed(-360.0, 360.0, "degrees");
/// Camera pitch, and the pitch of the view toward `look_at_m`: never straight up or down, so
/// the view basis stays defined.
const CAMERA_PITCH_DEG: Allowed = Allowed::closed(-89.9, 89.9, "degrees");
/// Least distance of `look_at_m` from the camera, metres.
const LOOK_AT_MIN_DISTANCE_M: f32 = 1.0;
const CAMERA_FOV_Y_DEG: Allowed = Allowed::closed(1.0, 170.0, "degrees");
/// Image width and height.
const CAMERA_SIZE_PX: Count = Count::integer(1, 16384);

const SUN_ELEVATION_DEG: Allowed = Allowed::closed(-10.0, 90.0, "degrees");
const SUN_ILLUMINANCE_LUX: Allowed = Allowed::above(0.0, 1e6, "lux");

const PLANET_RADIUS_M: Allowed = Allowed::closed(1e5, 1e8, "m");
/// Greatest height of the top of the atmosphere above the ground, metres.
const ATMOSPHERE_MAX_DEPTH_M: f32 = 1e6;
/// Every scattering and absorption coefficient of the atmosphere, per component.
const COEFFICIENT_PER_M: Allowed = Allowed::closed(0.0, 1e-3, "1/m");
const RAYLEIGH_SCALE_HEIGHT_M: Allowed = Allowed::closed(100.0, 1e5, "m");
const MIE_SCALE_HEIGHT_M: Allowed = Allowed::closed(10.0, 1e5, "m");
/// Asymmetry g of a phase function: the atmosphere's Mie one and the clouds' `hg` one.
const ASYMMETRY: Allowed = Allowed::open(-1.0, 1.0, "unitless");
const OZONE_CENTER_M: Allowed = Allowed::closed(0.0, 1e5, "m");
const OZONE_HALF_WIDTH_M: Allowed = Allowed::closed(1.0, 1e5, "m");

/// Ground albedo, per component.
const ALBEDO: Allowed = Allowed::closed(0.0, 1.0, "unitless");

const EXPOSURE_EV100: Allowed = Allowed::closed(-10.0, 30.0, "EV100");
const BLEND_SEGMENTS: Count = Count::integer(1, 4);
const RAYMARCH_STEPS: Count = Count::integer(1, 4096);
const SHADOW_STEPS: Count = Count::integer(1, 1024);
const RAYMARCH_OCTAVES: Count = Count::integer(1, 8);
/// The allowed cloud resolution divisors, in the order they are listed to users.
const CLOUD_SCALES: [u32; 3] = [1, 2, 4];

const COVERAGE: Allowed = Allowed::closed(0.0, 1.0, "fraction of the sky");
const CLOUD_ALTITUDE_M: Allowed = Allowed::closed(0.0, 20_000.0, "m");
const CLOUD_THICKNESS_M: Allowed = Allowed::closed(10.0, 10_000.0, "m");
const CLOUD_DENSITY: Allowed = Allowed::closed(0.0, 10.0, "unitless");
const CLOUD_EXTINCTION_PER_M: Allowed = Allowed::above(0.0, 1.0, "1/m");
const DROPLET_DIAMETER_UM: Allowed = Allowed::closed(5.0, 50.0, "micrometres");
const CLOUD_RINGS: Count = Count::integer(1, 8);
const CELLS_PER_RING: Count = Count::multiple_of(4, 8, 256);
const CLOUD_LAYERS: Count = Count::integer(1, 16);
const CELL_SIZE_M: Allowed = Allowed::closed(20.0, 5000.0, "m");
const CLOUD_TIME_S: Allowed = Allowed::closed(0.0, 1e7, "s");
const WIND_SPEED_MPS: Allowed = Allowed::closed(0.0, 100.0, "m/s");
const EVOLUTION_SPEED: Allowed = Allowed::closed(0.0, 10.0, "unitless");
const WEATHER_MAP_EXTENT_M: Allowed = Allowed::closed(1000.0, 1e7, "m");

impl Scene {
    /// Checks every number against its allowed range, in field order; returns the first failure.
    pub(super) fn validate(&self) -> Result<(), Issue> {
        self.camera.validate()?;
        self.sun.validate()?;
        self.atmosphere.validate()?;
        self.ground.validate()?;
        self.render.validate()?;
        self.clouds.validate()
    }
}

impl Camera {
    fn validate(&self) -> Result<(), Issue> {
        let (horizontal, altitude) = (CAMERA_HORIZONTAL_M, CAMERA_ALTITUDE_M);
        let [x, y, z] = self.position_m;
        if !(horizontal.contains(x) && altitude.contains(y) && horizontal.contains(z)) {
            return Err(Issue {
                path: "camera.position_m",
                value: format!("{:?}", self.position_m),
                allowed: format!("x and z {horizontal}, y (altitude above ground) {altitude}"),
                limited_by: None,
            });
        }
        check("camera.yaw_deg", self.yaw_deg, COMPASS_DEG)?;
        let pitch = CAMERA_PITCH_DEG;
        check("camera.pitch_deg", self.pitch_deg, pitch)?;
        if let Some(target) = self.look_at_m {
            let offset = Vec3::from(target) - Vec3::from(self.position_m);
            let view_pitch = (offset.y / offset.length()).asin().to_degrees();
            let min_distance = LOOK_AT_MIN_DISTANCE_M;
            if !(offset.is_finite() && offset.length() >= min_distance && pitch.contains(view_pitch)) {
                return Err(Issue {
                    path: "camera.look_at_m",
                    value: format!("{target:?}"),
                    allowed: format!(
                        "a point at least {min_distance} m from camera.position_m and not straight above or \
                         below it: view pitch {pitch}"
                    ),
                    limited_by: None,
                });
            }
        }
        check("camera.fov_y_deg", self.fov_y_deg, CAMERA_FOV_Y_DEG)?;
        if !self.size.iter().all(|&side| CAMERA_SIZE_PX.contains(side)) {
            let Count { min, max, .. } = CAMERA_SIZE_PX;
            return Err(Issue {
                path: "camera.size",
                value: format!("{:?}", self.size),
                allowed: format!("{min}..={max} (pixels) for width and height"),
                limited_by: None,
            });
        }
        Ok(())
    }
}

impl Sun {
    fn validate(&self) -> Result<(), Issue> {
        check("sun.elevation_deg", self.elevation_deg, SUN_ELEVATION_DEG)?;
        check("sun.azimuth_deg", self.azimuth_deg, COMPASS_DEG)?;
        check("sun.illuminance_lux", self.illuminance_lux, SUN_ILLUMINANCE_LUX)
    }
}

impl Atmosphere {
    fn validate(&self) -> Result<(), Issue> {
        let planet = self.planet_radius_m;
        check("atmosphere.planet_radius_m", planet, PLANET_RADIUS_M)?;
        let depth = ATMOSPHERE_MAX_DEPTH_M;
        let top = Allowed::above(planet, planet + depth, "m");
        if !top.contains(self.top_radius_m) {
            return Err(Issue {
                path: "atmosphere.top_radius_m",
                value: format!("{:?}", self.top_radius_m),
                allowed: format!("{top}, i.e. above atmosphere.planet_radius_m ({planet} m) by at most {depth} m"),
                limited_by: Some("atmosphere.planet_radius_m"),
            });
        }
        check_each("atmosphere.rayleigh_scattering", &self.rayleigh_scattering, COEFFICIENT_PER_M)?;
        check("atmosphere.rayleigh_scale_height_m", self.rayleigh_scale_height_m, RAYLEIGH_SCALE_HEIGHT_M)?;
        check_each("atmosphere.mie_scattering", &self.mie_scattering, COEFFICIENT_PER_M)?;
        check_each("atmosphere.mie_absorption", &self.mie_absorption, COEFFICIENT_PER_M)?;
        check("atmosphere.mie_scale_height_m", self.mie_scale_height_m, MIE_SCALE_HEIGHT_M)?;
        check("atmosphere.mie_g", self.mie_g, ASYMMETRY)?;
        check_each("atmosphere.ozone_absorption", &self.ozone_absorption, COEFFICIENT_PER_M)?;
        check("atmosphere.ozone_center_m", self.ozone_center_m, OZONE_CENTER_M)?;
        check("atmosphere.ozone_half_width_m", self.ozone_half_width_m, OZONE_HALF_WIDTH_M)
    }
}

impl Ground {
    fn validate(&self) -> Result<(), Issue> {
        check_each("ground.albedo", &self.albedo, ALBEDO)
    }
}

impl Render {
    fn validate(&self) -> Result<(), Issue> {
        check("render.exposure_ev100", self.exposure_ev100, EXPOSURE_EV100)?;
        check_count("render.blend_segments", self.blend_segments, BLEND_SEGMENTS)?;
        check_count("render.raymarch_steps", self.raymarch_steps, RAYMARCH_STEPS)?;
        check_count("render.shadow_steps", self.shadow_steps, SHADOW_STEPS)?;
        check_count("render.raymarch_octaves", self.raymarch_octaves, RAYMARCH_OCTAVES)?;
        if self.mode == BlendMode::Raymarch && self.light_term != LightTerm::All {
            // The ray march's light is one sum per step, not the particles' terms.
            return Err(Issue {
                path: "render.light_term",
                value: format!("\"{}\"", self.light_term.name()),
                allowed: "\"all\" in raymarch mode (its terms are drawn by the volume and alpha modes)".into(),
                limited_by: Some("render.mode"),
            });
        }
        if !CLOUD_SCALES.contains(&self.cloud_scale) {
            let (last, others) = CLOUD_SCALES.split_last().expect("at least one cloud scale");
            let others: Vec<String> = others.iter().map(u32::to_string).collect();
            return Err(Issue {
                path: "render.cloud_scale",
                value: self.cloud_scale.to_string(),
                allowed: format!("{} or {last}", others.join(", ")),
                limited_by: None,
            });
        }
        Ok(())
    }
}

impl Clouds {
    fn validate(&self) -> Result<(), Issue> {
        check("clouds.coverage", self.coverage, COVERAGE)?;
        check("clouds.altitude_m", self.altitude_m, CLOUD_ALTITUDE_M)?;
        check("clouds.thickness_m", self.thickness_m, CLOUD_THICKNESS_M)?;
        check("clouds.density", self.density, CLOUD_DENSITY)?;
        check("clouds.extinction_per_m", self.extinction_per_m, CLOUD_EXTINCTION_PER_M)?;
        check("clouds.phase_g", self.phase_g, ASYMMETRY)?;
        check("clouds.droplet_diameter_um", self.droplet_diameter_um, DROPLET_DIAMETER_UM)?;
        check_count("clouds.rings", self.rings, CLOUD_RINGS)?;
        check_count("clouds.cells_per_ring", self.cells_per_ring, CELLS_PER_RING)?;
        check_count("clouds.layers", self.layers, CLOUD_LAYERS)?;
        check("clouds.cell_size_m", self.cell_size_m, CELL_SIZE_M)?;
        check("clouds.time_s", self.time_s, CLOUD_TIME_S)?;
        check("clouds.wind_speed_mps", self.wind_speed_mps, WIND_SPEED_MPS)?;
        check("clouds.wind_toward_deg", self.wind_toward_deg, COMPASS_DEG)?;
        check("clouds.evolution_speed", self.evolution_speed, EVOLUTION_SPEED)?;
        check("clouds.weather_map_extent_m", self.weather_map_extent_m, WEATHER_MAP_EXTENT_M)?;
        if self.weather_map_height && self.weather_map.is_none() {
            return Err(Issue {
                path: "clouds.weather_map_height",
                value: "true".into(),
                allowed: "true only with clouds.weather_map set (the map's second channel is the height)".into(),
                limited_by: None,
            });
        }
        Ok(())
    }
}

/// An allowed range of a number, with its unit. NaN is never inside.
#[derive(Debug, Clone, Copy)]
struct Allowed {
    /// Lower bound.
    min: f32,
    /// Upper bound.
    max: f32,
    /// Whether `min` itself is excluded.
    min_excluded: bool,
    /// Whether `max` itself is excluded.
    max_excluded: bool,
    /// Unit of the bounds, for messages.
    unit: &'static str,
}

impl Allowed {
    /// `min..=max`.
    const fn closed(min: f32, max: f32, unit: &'static str) -> Self {
        Self { min, max, min_excluded: false, max_excluded: false, unit }
    }

    /// Greater than `min`, at most `max`.
    const fn above(min: f32, max: f32, unit: &'static str) -> Self {
        Self { min_excluded: true, ..Self::closed(min, max, unit) }
    }

    /// Strictly between `min` and `max`.
    const fn open(min: f32, max: f32, unit: &'static str) -> Self {
        Self { min_excluded: true, max_excluded: true, ..Self::closed(min, max, unit) }
    }

    fn contains(&self, value: f32) -> bool {
        let above_min = if self.min_excluded { value > self.min } else { value >= self.min };
        let below_max = if self.max_excluded { value < self.max } else { value <= self.max };
        above_min && below_max
    }

    /// The allowed value nearest `value` (NaN becomes the lower end).
    fn clamp(&self, value: f32) -> f32 {
        let (min, max) = (
            if self.min_excluded { self.min.next_up() } else { self.min },
            if self.max_excluded { self.max.next_down() } else { self.max },
        );
        if value.is_nan() { min } else { value.clamp(min, max) }
    }
}

/// For front ends that follow a view they do not own (a game engine's camera, sun and exposure):
/// the nearest values a scene allows, so that a camera flown below the ground or straight up
/// stops at the edge of what the renderer takes instead of failing the frame.
impl Scene {
    /// Moves the camera's position, pitch and field of view, the sun's elevation and
    /// illuminance, the exposure and the clouds' time into their allowed ranges.
    pub fn clamp_view_to_allowed(&mut self) {
        let c = &mut self.camera;
        c.position_m[0] = CAMERA_HORIZONTAL_M.clamp(c.position_m[0]);
        c.position_m[1] = CAMERA_ALTITUDE_M.clamp(c.position_m[1]);
        c.position_m[2] = CAMERA_HORIZONTAL_M.clamp(c.position_m[2]);
        c.yaw_deg = c.yaw_deg.rem_euclid(360.0);
        c.pitch_deg = CAMERA_PITCH_DEG.clamp(c.pitch_deg);
        c.fov_y_deg = CAMERA_FOV_Y_DEG.clamp(c.fov_y_deg);
        self.sun.elevation_deg = SUN_ELEVATION_DEG.clamp(self.sun.elevation_deg);
        self.sun.azimuth_deg = self.sun.azimuth_deg.rem_euclid(360.0);
        self.sun.illuminance_lux = SUN_ILLUMINANCE_LUX.clamp(self.sun.illuminance_lux);
        self.render.exposure_ev100 = EXPOSURE_EV100.clamp(self.render.exposure_ev100);
        self.clouds.time_s = CLOUD_TIME_S.clamp(self.clouds.time_s);
    }
}

impl fmt::Display for Allowed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Self { min, max, unit, .. } = self;
        match (self.min_excluded, self.max_excluded) {
            (false, false) => write!(f, "{min}..={max} ({unit})"),
            (false, true) => write!(f, "{min}..{max} ({unit})"),
            (true, false) => write!(f, "greater than {min} and at most {max} ({unit})"),
            (true, true) => write!(f, "greater than {min} and less than {max} ({unit})"),
        }
    }
}

/// An allowed range of a count, with the step its values keep.
#[derive(Debug, Clone, Copy)]
struct Count {
    /// Least value.
    min: u32,
    /// Greatest value.
    max: u32,
    /// Every allowed value is a multiple of this (1 for any integer).
    multiple: u32,
}

impl Count {
    /// Any integer in `min..=max`.
    const fn integer(min: u32, max: u32) -> Self {
        Self { min, max, multiple: 1 }
    }

    /// A multiple of `multiple` in `min..=max`.
    const fn multiple_of(multiple: u32, min: u32, max: u32) -> Self {
        Self { min, max, multiple }
    }

    fn contains(&self, value: u32) -> bool {
        (self.min..=self.max).contains(&value) && value.is_multiple_of(self.multiple)
    }
}

impl fmt::Display for Count {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Self { min, max, multiple } = self;
        if *multiple > 1 {
            write!(f, "a multiple of {multiple} in {min}..={max}")
        } else {
            write!(f, "an integer in {min}..={max}")
        }
    }
}

/// A value that failed validation, before it is located in the file or the overrides.
#[derive(Debug)]
pub(super) struct Issue {
    /// Dotted key path (`camera.fov_y_deg`).
    pub(super) path: &'static str,
    /// The parsed value, for messages about a value that was not written (a default).
    pub(super) value: String,
    /// What is allowed, with units.
    pub(super) allowed: String,
    /// The key whose value sets the range, if another one: an error about an unwritten default
    /// is reported at that key.
    pub(super) limited_by: Option<&'static str>,
}

/// Checks one number.
fn check(path: &'static str, value: f32, allowed: Allowed) -> Result<(), Issue> {
    if allowed.contains(value) {
        return Ok(());
    }
    Err(Issue { path, value: format!("{value:?}"), allowed: allowed.to_string(), limited_by: None })
}

/// Checks a count.
fn check_count(path: &'static str, value: u32, allowed: Count) -> Result<(), Issue> {
    if allowed.contains(value) {
        return Ok(());
    }
    Err(Issue { path, value: value.to_string(), allowed: allowed.to_string(), limited_by: None })
}

/// Checks every component of a vector against the same range.
fn check_each(path: &'static str, values: &[f32], allowed: Allowed) -> Result<(), Issue> {
    if values.iter().all(|&value| allowed.contains(value)) {
        return Ok(());
    }
    Err(Issue {
        path,
        value: format!("{values:?}"),
        allowed: format!("{allowed} for each component"),
        limited_by: None,
    })
}

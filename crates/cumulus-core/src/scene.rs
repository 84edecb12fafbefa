//! Scene files: the TOML description of one rendered view (camera, sun, atmosphere, ground,
//! image output and, later, clouds).
//!
//! Every table and key is optional; a missing key takes the default documented on its field, so
//! an empty file is the default scene. The format is described for users in `docs/scene.md`.
//!
//! World frame: metres, `x` east, `y` up (altitude above the ground), `z` south (north is `-z`).
//! Directions are given as a compass azimuth (0 = north, 90 = east) and an elevation above the
//! horizon, both in degrees.
//!
//! Loading goes through [`Scene::load`] or [`Scene::parse`], which apply `--set key.path=value`
//! overrides on top of the file, then deserialize and validate. Every failure is a
//! [`SceneError`] whose one-line message names where the bad value came from (`file:line:column`
//! or the `--set` text), the key path, the value and what is allowed.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// One rendered view: everything a scene file describes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    /// Where the image is taken from and its size.
    pub camera: Camera,
    /// Position and brightness of the sun.
    pub sun: Sun,
    /// The planet and its atmosphere.
    pub atmosphere: Atmosphere,
    /// The ground below the camera.
    pub ground: Ground,
    /// Exposure and tone mapping of the output image.
    pub render: Render,
    /// The cloud layer.
    pub clouds: Clouds,
}

/// A pinhole camera in the world frame (x east, y up, z south).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Camera {
    /// Camera position, metres: `[x east, y altitude above ground, z south]`.
    /// `y` in 0.5..=100000, `|x|` and `|z|` at most 1e6.
    pub position_m: [f32; 3],
    /// Compass azimuth of the view direction, degrees (0 = north, 90 = east), in -360..=360.
    /// Ignored when `look_at_m` is set.
    pub yaw_deg: f32,
    /// Elevation of the view direction above the horizon, degrees, in -89.9..=89.9.
    /// Ignored when `look_at_m` is set.
    pub pitch_deg: f32,
    /// A world point to look at, metres; overrides `yaw_deg` and `pitch_deg` when set. It must be
    /// at least 1 m from `position_m` and not straight above or below it (view pitch within
    /// ±89.9 degrees).
    pub look_at_m: Option<[f32; 3]>,
    /// Vertical field of view, degrees, in 1..=170.
    pub fov_y_deg: f32,
    /// Image `[width, height]`, pixels, each in 1..=16384.
    pub size: [u32; 2],
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            position_m: [0.0, 300.0, 0.0],
            yaw_deg: 0.0,
            pitch_deg: 5.0,
            look_at_m: None,
            fov_y_deg: 60.0,
            size: [1280, 720],
        }
    }
}

impl Camera {
    /// Unit view direction in the world frame: toward `look_at_m` when it is set, otherwise from
    /// `yaw_deg` and `pitch_deg`. Meaningful for a validated camera (a `look_at_m` equal to the
    /// position gives NaNs).
    #[must_use]
    pub fn forward(&self) -> Vec3 {
        match self.look_at_m {
            Some(target) => (Vec3::from(target) - Vec3::from(self.position_m)).normalize(),
            None => direction(self.yaw_deg, self.pitch_deg),
        }
    }

    /// The unit view basis (forward, right, up). World up is +y, which the validated pitch
    /// (never straight up or down) keeps well defined.
    #[must_use]
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let forward = self.forward();
        let right = forward.cross(Vec3::Y).normalize();
        (forward, right, right.cross(forward))
    }

    /// Tangent of half the vertical field of view.
    #[must_use]
    pub fn tan_half_fov_y(&self) -> f32 {
        (self.fov_y_deg.to_radians() * 0.5).tan()
    }
}

/// The sun, a distant white light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sun {
    /// Elevation of the sun above the horizon, degrees, in -10..=90.
    pub elevation_deg: f32,
    /// Compass azimuth of the sun, degrees (0 = north, 90 = east), in -360..=360.
    pub azimuth_deg: f32,
    /// Illuminance at the top of the atmosphere on a surface facing the sun, lux, in (0, 1e6].
    pub illuminance_lux: f32,
}

impl Default for Sun {
    fn default() -> Self {
        Self { elevation_deg: 35.0, azimuth_deg: 180.0, illuminance_lux: 120_000.0 }
    }
}

impl Sun {
    /// Unit vector from the scene toward the sun, in the world frame.
    #[must_use]
    pub fn direction(&self) -> Vec3 {
        direction(self.azimuth_deg, self.elevation_deg)
    }
}

/// Planet and atmosphere, defaulting to the Earth of Hillaire 2020 / Bruneton. Coefficients are
/// per metre at ground level, in RGB; densities fall off with altitude as described per field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Atmosphere {
    /// Radius of the ground sphere, metres, in 1e5..=1e8.
    pub planet_radius_m: f32,
    /// Radius of the top of the atmosphere, metres; above `planet_radius_m` by at most 1e6.
    pub top_radius_m: f32,
    /// Rayleigh scattering coefficient at the ground, per metre (RGB), each in 0..=1e-3.
    pub rayleigh_scattering: [f32; 3],
    /// Altitude over which Rayleigh density falls by a factor e, metres, in 100..=1e5.
    pub rayleigh_scale_height_m: f32,
    /// Mie (aerosol) scattering coefficient at the ground, per metre (RGB), each in 0..=1e-3.
    pub mie_scattering: [f32; 3],
    /// Mie (aerosol) absorption coefficient at the ground, per metre (RGB), each in 0..=1e-3.
    pub mie_absorption: [f32; 3],
    /// Altitude over which Mie density falls by a factor e, metres, in 10..=1e5.
    pub mie_scale_height_m: f32,
    /// Asymmetry parameter g of the Mie phase function, unitless, in the open range (-1, 1).
    pub mie_g: f32,
    /// Ozone absorption coefficient at the peak of the ozone layer, per metre (RGB), each in
    /// 0..=1e-3.
    pub ozone_absorption: [f32; 3],
    /// Altitude of the peak of the ozone tent profile, metres, in 0..=1e5.
    pub ozone_center_m: f32,
    /// Half width of the ozone tent: density falls linearly to 0 at centre ± half width, metres,
    /// in 1..=1e5.
    pub ozone_half_width_m: f32,
}

impl Default for Atmosphere {
    fn default() -> Self {
        Self {
            planet_radius_m: 6_360_000.0,
            top_radius_m: 6_460_000.0,
            rayleigh_scattering: [5.802e-6, 13.558e-6, 33.1e-6],
            rayleigh_scale_height_m: 8000.0,
            mie_scattering: [3.996e-6; 3],
            mie_absorption: [4.40e-6; 3],
            mie_scale_height_m: 1200.0,
            mie_g: 0.8,
            ozone_absorption: [0.650e-6, 1.881e-6, 0.085e-6],
            ozone_center_m: 25_000.0,
            ozone_half_width_m: 15_000.0,
        }
    }
}

/// The ground: a Lambertian sphere of radius `atmosphere.planet_radius_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ground {
    /// Diffuse reflectance (RGB), unitless, each in 0..=1.
    pub albedo: [f32; 3],
}

impl Default for Ground {
    fn default() -> Self {
        Self { albedo: [0.3; 3] }
    }
}

/// How radiance becomes an output image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Render {
    /// Exposure value at ISO 100, EV100, in -10..=30 (about 15 for a sunny day).
    pub exposure_ev100: f32,
    /// Tone-mapping curve from exposed radiance to display values.
    pub tonemapper: Tonemapper,
    /// How overlapping cloud particles are merged: `volume` (volume-aware blending) or `alpha`
    /// (conventional alpha blending of the same shaded particles).
    pub mode: BlendMode,
    /// Open segments each pixel keeps in `volume` mode, in 1..=4: overlaps of up to this many
    /// particles are integrated exactly.
    pub blend_segments: u32,
    /// Steps along each view ray in `raymarch` mode, in 1..=4096.
    pub raymarch_steps: u32,
    /// Steps toward the sun at each view step in `raymarch` mode, in 1..=1024.
    pub shadow_steps: u32,
    /// Clouds are rendered at 1/this of the image's resolution per side and upsampled with
    /// their depth: 1, 2 or 4.
    pub cloud_scale: u32,
    /// Light occlusion between particles and cloud shadows: `tiling` (light-space tiles) or
    /// `none` (every particle fully sunlit, no cloud shadows; for comparison).
    pub occlusion: OcclusionMode,
    /// Light shafts: cloud shadows in the air below the clouds.
    pub light_shafts: bool,
}

/// How particles occlude the sun.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OcclusionMode {
    /// Light-space tiling: per-particle sun transmittance and the light-space map.
    #[default]
    Tiling,
    /// No occlusion: every particle sees the sun, the ground has no cloud shadows.
    None,
}

/// How overlapping cloud particles are merged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlendMode {
    /// Volume-aware blending: overlapping particles merged as volumes.
    #[default]
    Volume,
    /// Conventional alpha blending, nearest first.
    Alpha,
    /// A brute-force ray march through the same density field (single scattering and sky
    /// light): the baseline.
    Raymarch,
}

impl Default for Render {
    fn default() -> Self {
        Self {
            mode: BlendMode::Volume,
            blend_segments: 2,
            raymarch_steps: 128,
            shadow_steps: 16,
            cloud_scale: 2,
            occlusion: OcclusionMode::Tiling,
            light_shafts: true,
            exposure_ev100: 14.0,
            tonemapper: Tonemapper::Agx,
        }
    }
}

/// Tone-mapping curve, written in scene files by its lowercase [`name`](Tonemapper::name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tonemapper {
    /// The `AgX` view transform.
    #[default]
    Agx,
    /// The ACES filmic curve.
    Aces,
    /// Reinhard's curve `x / (1 + x)`.
    Reinhard,
    /// No tone curve.
    Linear,
}

impl Tonemapper {
    /// Every tonemapper, in the order they are listed to users.
    pub const ALL: [Tonemapper; 4] = [Tonemapper::Agx, Tonemapper::Aces, Tonemapper::Reinhard, Tonemapper::Linear];

    /// The name used in scene files and on the command line.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Tonemapper::Agx => "agx",
            Tonemapper::Aces => "aces",
            Tonemapper::Reinhard => "reinhard",
            Tonemapper::Linear => "linear",
        }
    }
}

/// The cloud layer: its particles (lattice, weather, animation) and their optics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Clouds {
    /// Whether the layer is rendered.
    pub enabled: bool,
    /// Fraction of the sky covered, unitless, in 0..=1.
    pub coverage: f32,
    /// Altitude of the layer's base above the ground, metres, in 0..=20000.
    pub altitude_m: f32,
    /// Vertical extent of the layer, metres, in 10..=10000.
    pub thickness_m: f32,
    /// Multiplier on `extinction_per_m`, unitless, in 0..=10.
    pub density: f32,
    /// Extinction coefficient of cloud at density 1, per metre, in (0, 1].
    pub extinction_per_m: f32,
    /// Seed of the cloud noise, any integer in 0..=4294967295.
    pub seed: u32,
    /// Density model of the reference particle: `falloff_noise`, `thresholded` or `pyroclastic`.
    pub density_model: DensityModel,
    /// Phase function of the cloud droplets: `hg_draine` (fitted to Mie) or `hg`.
    pub phase: PhaseModel,
    /// Asymmetry of the `hg` phase function, unitless, in (-1, 1).
    pub phase_g: f32,
    /// Effective droplet diameter of the `hg_draine` fit, micrometres, in 5..=50.
    pub droplet_diameter_um: f32,
    /// Resolution preset of the precomputed particle LUTs: `low`, `default` or `high`.
    pub lut_quality: LutQuality,
    /// Concentric rings of the camera-centred particle lattice, each with cells twice the size
    /// of the ring inside it, in 1..=8.
    pub rings: u32,
    /// Cells across the part of a ring the next ring does not cover, a multiple of 4 in 8..=256
    /// (each ring is this plus 8 cells across: 4 on each side overlap the next ring).
    pub cells_per_ring: u32,
    /// Particles stacked in each cell, in 1..=8.
    pub layers: u32,
    /// Cell size of the innermost ring, metres, in 20..=5000.
    pub cell_size_m: f32,
    /// Time of the frame, seconds, in 0..=10000000: the clouds drift with the wind and evolve.
    pub time_s: f32,
    /// Wind speed at cloud altitude, metres per second, in 0..=100.
    pub wind_speed_mps: f32,
    /// Compass azimuth the wind blows toward, degrees (0 = north, 90 = east), in -360..=360.
    pub wind_toward_deg: f32,
    /// How fast cloud shapes change, unitless, in 0..=10: at 1 they renew in about 10 minutes.
    pub evolution_speed: f32,
    /// Optional weather map: a PNG whose red (or grey) channel is the local cloud cover, tiled
    /// over the ground with `weather_map_extent_m` per repeat. A relative path is relative to
    /// the scene file's folder.
    pub weather_map: Option<PathBuf>,
    /// Ground extent of one repeat of the weather map, metres, in 1000..=10000000.
    pub weather_map_extent_m: f32,
}

impl Default for Clouds {
    fn default() -> Self {
        Self {
            enabled: true,
            coverage: 0.5,
            altitude_m: 1500.0,
            thickness_m: 1000.0,
            density: 1.0,
            extinction_per_m: 0.07,
            seed: 1,
            density_model: DensityModel::FalloffNoise,
            phase: PhaseModel::HgDraine,
            phase_g: 0.85,
            droplet_diameter_um: 20.0,
            lut_quality: LutQuality::Default,
            rings: 4,
            cells_per_ring: 64,
            layers: 3,
            cell_size_m: 200.0,
            time_s: 0.0,
            wind_speed_mps: 6.0,
            wind_toward_deg: 70.0,
            evolution_speed: 1.0,
            weather_map: None,
            weather_map_extent_m: 100_000.0,
        }
    }
}

/// Density of the reference particle (the three models of Yusov's samples).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityModel {
    /// Radial falloff plus fractal noise.
    #[default]
    FalloffNoise,
    /// The same, thresholded to 0 or 1.
    Thresholded,
    /// A sphere displaced radially by noise.
    Pyroclastic,
}

/// Phase function of scattering by cloud droplets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseModel {
    /// Henyey-Greenstein with asymmetry `phase_g`.
    Hg,
    /// The HG + Draine blend fitted to Mie scattering by droplets of `droplet_diameter_um`
    /// (Jendersie and d'Eon 2023).
    #[default]
    HgDraine,
}

/// Resolution preset of the precomputed particle LUTs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LutQuality {
    Low,
    #[default]
    Default,
    High,
}

/// Unit vector for a compass azimuth (0 = north = -z, 90 = east = +x) and an elevation above the
/// horizon, both in degrees.
fn direction(azimuth_deg: f32, elevation_deg: f32) -> Vec3 {
    let (azimuth, elevation) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    Vec3::new(azimuth.sin() * elevation.cos(), elevation.sin(), -azimuth.cos() * elevation.cos())
}

/// The last key of a dotted key path, in words: what its value names (`tonemapper`).
fn last_key(path: &str) -> String {
    path.rsplit('.').next().unwrap_or(path).replace('_', " ")
}

/// Where a bad value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A position in the scene file (1-based line and column, columns counted in characters).
    File {
        /// The file name given to [`Scene::parse`] (the path for [`Scene::load`]).
        origin: String,
        /// Line number, from 1.
        line: usize,
        /// Column number in characters, from 1.
        column: usize,
    },
    /// A `--set` override, by its text as given (`camera.fov_y_deg=500`).
    Override(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File { origin, line, column } => write!(f, "{origin}:{line}:{column}"),
            Location::Override(text) => write!(f, "--set {text}"),
        }
    }
}

/// Why a scene could not be loaded. The message is one line that starts with the [`Location`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The scene file could not be read.
    // The OS error is part of the message, not a `source`, so error chains print it once.
    #[error("{}: cannot read the scene file: {error}", path.display())]
    Read {
        /// The path as given.
        path: PathBuf,
        /// The operating system's error.
        error: io::Error,
    },
    /// The text is not valid TOML.
    #[error("{at}: TOML syntax error: {message}")]
    Syntax {
        /// Position of the error.
        at: Location,
        /// The TOML parser's message.
        message: String,
    },
    /// A `--set` override is not of the form `key.path=value`.
    #[error("--set {text}: malformed override: {reason}")]
    MalformedOverride {
        /// The override as given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A key that the scene format does not have.
    #[error("{at}: unknown key `{key}` in {table}; allowed keys: {}", allowed.join(", "))]
    UnknownKey {
        /// Position of the key.
        at: Location,
        /// The unknown key.
        key: String,
        /// The table holding it: `[camera]`, or `the top level`.
        table: String,
        /// The keys that table allows.
        allowed: Vec<String>,
    },
    /// A value of the wrong type (a string for a number, an array of the wrong length...).
    #[error("{at}: {path} = {value} has the wrong type: expected {expected}")]
    WrongType {
        /// Position of the value.
        at: Location,
        /// Key path of the value (`camera.size`, `camera.size[1]`).
        path: String,
        /// The value, in TOML syntax.
        value: String,
        /// What type the key takes.
        expected: String,
    },
    /// A number outside its allowed range (NaN and infinities are always outside).
    #[error("{at}: {path} = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Position of the value.
        at: Location,
        /// Key path of the value.
        path: String,
        /// The value, in TOML syntax (with `(default)` when it was not written).
        value: String,
        /// The allowed range, with units.
        allowed: String,
    },
    /// A name that is not one of the choices of the key (`tonemapper = "filmic"`).
    #[error("{at}: {path} = {value} is not a {}; choices: {}", last_key(path), choices.join(", "))]
    BadChoice {
        /// Position of the value.
        at: Location,
        /// Key path of the value.
        path: String,
        /// The value, in TOML syntax.
        value: String,
        /// The allowed names.
        choices: Vec<String>,
    },
}

impl Scene {
    /// Reads the scene file at `path`, applies `overrides` (`key.path=value`, in order) and
    /// validates the result.
    ///
    /// # Errors
    ///
    /// [`SceneError::Read`] if the file cannot be read, otherwise as [`Scene::parse`].
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, SceneError> {
        let text =
            read_capped(path, MAX_SCENE_BYTES).map_err(|error| SceneError::Read { path: path.to_path_buf(), error })?;
        let mut scene = Self::parse(&text, &path.display().to_string(), overrides)?;
        // Paths in a scene file are relative to the file's folder.
        if let (Some(map), Some(folder)) = (&scene.clouds.weather_map, path.parent())
            && map.is_relative()
        {
            scene.clouds.weather_map = Some(folder.join(map));
        }
        Ok(scene)
    }

    /// Parses scene `text`, applies `overrides` (`key.path=value`, in order) and validates the
    /// result. `origin` names the text in error messages (usually its file name).
    ///
    /// # Errors
    ///
    /// The first problem found, in this order: TOML syntax, a malformed override, an unknown
    /// key, a value of the wrong type or an unknown choice, a value out of range.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        let source = Source::parse(text, origin)?;
        // The same text again, as plain data to apply the overrides to. It parsed above, so an
        // error here cannot happen, but is reported the same way.
        let mut table: toml::Table =
            text.parse().map_err(|e: toml::de::Error| syntax_error(origin, text, e.span(), e.message()))?;
        let applied = overrides.iter().map(|text| Override::apply(&mut table, text)).collect::<Result<Vec<_>, _>>()?;
        let context = Context { source, overrides: applied, merged: toml::Value::Table(table) };

        let scene: Scene =
            serde_path_to_error::deserialize(context.merged.clone()).map_err(|e| context.deserialize_error(&e))?;
        scene.validate().map_err(|issue| context.range_error(issue))?;
        Ok(scene)
    }

    /// The scene as a TOML document that [`Scene::parse`] reads back to an equal scene.
    #[must_use]
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("every Scene field has a TOML representation")
    }

    /// Checks every number against its allowed range, in field order; returns the first failure.
    fn validate(&self) -> Result<(), Issue> {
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
        let horizontal = Allowed::closed(-1e6, 1e6, "m");
        let altitude = Allowed::closed(0.5, 1e5, "m");
        let [x, y, z] = self.position_m;
        if !(horizontal.contains(x) && altitude.contains(y) && horizontal.contains(z)) {
            return Err(Issue {
                path: "camera.position_m",
                value: format!("{:?}", self.position_m),
                allowed: format!("x and z {horizontal}, y (altitude above ground) {altitude}"),
                limited_by: None,
            });
        }
        check("camera.yaw_deg", self.yaw_deg, Allowed::closed(-360.0, 360.0, "degrees"))?;
        let pitch = Allowed::closed(-89.9, 89.9, "degrees");
        check("camera.pitch_deg", self.pitch_deg, pitch)?;
        if let Some(target) = self.look_at_m {
            let offset = Vec3::from(target) - Vec3::from(self.position_m);
            let view_pitch = (offset.y / offset.length()).asin().to_degrees();
            if !(offset.is_finite() && offset.length() >= 1.0 && pitch.contains(view_pitch)) {
                return Err(Issue {
                    path: "camera.look_at_m",
                    value: format!("{target:?}"),
                    allowed: format!(
                        "a point at least 1 m from camera.position_m and not straight above or \
                         below it: view pitch {pitch}"
                    ),
                    limited_by: None,
                });
            }
        }
        check("camera.fov_y_deg", self.fov_y_deg, Allowed::closed(1.0, 170.0, "degrees"))?;
        if !self.size.iter().all(|side| (1..=16384).contains(side)) {
            return Err(Issue {
                path: "camera.size",
                value: format!("{:?}", self.size),
                allowed: "1..=16384 (pixels) for width and height".to_owned(),
                limited_by: None,
            });
        }
        Ok(())
    }
}

impl Sun {
    fn validate(&self) -> Result<(), Issue> {
        check("sun.elevation_deg", self.elevation_deg, Allowed::closed(-10.0, 90.0, "degrees"))?;
        check("sun.azimuth_deg", self.azimuth_deg, Allowed::closed(-360.0, 360.0, "degrees"))?;
        check("sun.illuminance_lux", self.illuminance_lux, Allowed::above(0.0, 1e6, "lux"))
    }
}

impl Atmosphere {
    fn validate(&self) -> Result<(), Issue> {
        let planet = self.planet_radius_m;
        check("atmosphere.planet_radius_m", planet, Allowed::closed(1e5, 1e8, "m"))?;
        let top = Allowed::above(planet, planet + 1e6, "m");
        if !top.contains(self.top_radius_m) {
            return Err(Issue {
                path: "atmosphere.top_radius_m",
                value: format!("{:?}", self.top_radius_m),
                allowed: format!("{top}, i.e. above atmosphere.planet_radius_m ({planet} m) by at most 1000000 m"),
                limited_by: Some("atmosphere.planet_radius_m"),
            });
        }
        let coefficient = Allowed::closed(0.0, 1e-3, "1/m");
        check_each("atmosphere.rayleigh_scattering", &self.rayleigh_scattering, coefficient)?;
        let rayleigh_height = Allowed::closed(100.0, 1e5, "m");
        check("atmosphere.rayleigh_scale_height_m", self.rayleigh_scale_height_m, rayleigh_height)?;
        check_each("atmosphere.mie_scattering", &self.mie_scattering, coefficient)?;
        check_each("atmosphere.mie_absorption", &self.mie_absorption, coefficient)?;
        let mie_height = Allowed::closed(10.0, 1e5, "m");
        check("atmosphere.mie_scale_height_m", self.mie_scale_height_m, mie_height)?;
        check("atmosphere.mie_g", self.mie_g, Allowed::open(-1.0, 1.0, "unitless"))?;
        check_each("atmosphere.ozone_absorption", &self.ozone_absorption, coefficient)?;
        check("atmosphere.ozone_center_m", self.ozone_center_m, Allowed::closed(0.0, 1e5, "m"))?;
        let half_width = Allowed::closed(1.0, 1e5, "m");
        check("atmosphere.ozone_half_width_m", self.ozone_half_width_m, half_width)
    }
}

impl Ground {
    fn validate(&self) -> Result<(), Issue> {
        check_each("ground.albedo", &self.albedo, Allowed::closed(0.0, 1.0, "unitless"))
    }
}

impl Render {
    fn validate(&self) -> Result<(), Issue> {
        check("render.exposure_ev100", self.exposure_ev100, Allowed::closed(-10.0, 30.0, "EV100"))?;
        check_count("render.blend_segments", self.blend_segments, 1, 4, 1)?;
        check_count("render.raymarch_steps", self.raymarch_steps, 1, 4096, 1)?;
        check_count("render.shadow_steps", self.shadow_steps, 1, 1024, 1)?;
        if ![1, 2, 4].contains(&self.cloud_scale) {
            return Err(Issue {
                path: "render.cloud_scale",
                value: self.cloud_scale.to_string(),
                allowed: "1, 2 or 4".to_owned(),
                limited_by: None,
            });
        }
        Ok(())
    }
}

impl Clouds {
    fn validate(&self) -> Result<(), Issue> {
        check("clouds.coverage", self.coverage, Allowed::closed(0.0, 1.0, "fraction of the sky"))?;
        check("clouds.altitude_m", self.altitude_m, Allowed::closed(0.0, 20_000.0, "m"))?;
        check("clouds.thickness_m", self.thickness_m, Allowed::closed(10.0, 10_000.0, "m"))?;
        check("clouds.density", self.density, Allowed::closed(0.0, 10.0, "unitless"))?;
        check("clouds.extinction_per_m", self.extinction_per_m, Allowed::above(0.0, 1.0, "1/m"))?;
        check("clouds.phase_g", self.phase_g, Allowed::open(-1.0, 1.0, "unitless"))?;
        check("clouds.droplet_diameter_um", self.droplet_diameter_um, Allowed::closed(5.0, 50.0, "micrometres"))?;
        check_count("clouds.rings", self.rings, 1, 8, 1)?;
        check_count("clouds.cells_per_ring", self.cells_per_ring, 8, 256, 4)?;
        check_count("clouds.layers", self.layers, 1, 8, 1)?;
        check("clouds.cell_size_m", self.cell_size_m, Allowed::closed(20.0, 5000.0, "m"))?;
        check("clouds.time_s", self.time_s, Allowed::closed(0.0, 1e7, "s"))?;
        check("clouds.wind_speed_mps", self.wind_speed_mps, Allowed::closed(0.0, 100.0, "m/s"))?;
        check("clouds.wind_toward_deg", self.wind_toward_deg, Allowed::closed(-360.0, 360.0, "degrees"))?;
        check("clouds.evolution_speed", self.evolution_speed, Allowed::closed(0.0, 10.0, "unitless"))?;
        check("clouds.weather_map_extent_m", self.weather_map_extent_m, Allowed::closed(1000.0, 1e7, "m"))
    }

    /// Horizontal wind velocity `[x east, z south]`, metres per second.
    #[must_use]
    pub fn wind_velocity(&self) -> [f32; 2] {
        let d = direction(self.wind_toward_deg, 0.0) * self.wind_speed_mps;
        [d.x, d.z]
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
    fn closed(min: f32, max: f32, unit: &'static str) -> Self {
        Self { min, max, min_excluded: false, max_excluded: false, unit }
    }

    /// Greater than `min`, at most `max`.
    fn above(min: f32, max: f32, unit: &'static str) -> Self {
        Self { min_excluded: true, ..Self::closed(min, max, unit) }
    }

    /// Strictly between `min` and `max`.
    fn open(min: f32, max: f32, unit: &'static str) -> Self {
        Self { min_excluded: true, max_excluded: true, ..Self::closed(min, max, unit) }
    }

    fn contains(&self, value: f32) -> bool {
        let above_min = if self.min_excluded { value > self.min } else { value >= self.min };
        let below_max = if self.max_excluded { value < self.max } else { value <= self.max };
        above_min && below_max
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

/// A value that failed validation, before it is located in the file or the overrides.
#[derive(Debug)]
struct Issue {
    /// Dotted key path (`camera.fov_y_deg`).
    path: &'static str,
    /// The parsed value, for messages about a value that was not written (a default).
    value: String,
    /// What is allowed, with units.
    allowed: String,
    /// The key whose value sets the range, if another one: an error about an unwritten default
    /// is reported at that key.
    limited_by: Option<&'static str>,
}

/// Checks one number.
fn check(path: &'static str, value: f32, allowed: Allowed) -> Result<(), Issue> {
    if allowed.contains(value) {
        return Ok(());
    }
    Err(Issue { path, value: format!("{value:?}"), allowed: allowed.to_string(), limited_by: None })
}

/// Checks a count: `min..=max` and a multiple of `multiple`.
fn check_count(path: &'static str, value: u32, min: u32, max: u32, multiple: u32) -> Result<(), Issue> {
    if (min..=max).contains(&value) && value.is_multiple_of(multiple) {
        return Ok(());
    }
    let allowed = if multiple > 1 {
        format!("a multiple of {multiple} in {min}..={max}")
    } else {
        format!("an integer in {min}..={max}")
    };
    Err(Issue { path, value: value.to_string(), allowed, limited_by: None })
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

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq)]
enum Part {
    /// A key of a table (or the name of an enum variant written as a table).
    Key(String),
    /// A position in an array, from 0.
    Index(usize),
}

/// Writes a key path the way users write it: `camera.size[1]`.
fn dotted(path: &[Part]) -> String {
    let mut text = String::new();
    for part in path {
        match part {
            Part::Key(key) if text.is_empty() => text.push_str(key),
            Part::Key(key) => {
                text.push('.');
                text.push_str(key);
            }
            Part::Index(index) => {
                text.push('[');
                text.push_str(&index.to_string());
                text.push(']');
            }
        }
    }
    text
}

/// Steps into a TOML value.
fn child<'v>(value: &'v toml::Value, part: &Part) -> Option<&'v toml::Value> {
    match part {
        Part::Key(key) => value.get(key.as_str()),
        Part::Index(index) => value.get(*index),
    }
}

/// Whether the keys of an override path are a prefix of `path`, over their common length.
fn keys_match(keys: &[&str], path: &[Part]) -> bool {
    keys.iter().zip(path).all(|(key, part)| matches!(part, Part::Key(k) if k == key))
}

/// The names between backquotes in a serde message, in order
/// (``unknown field `fovv`, expected `a` or `b` `` gives `fovv`, `a`, `b`).
fn backquoted(message: &str) -> Vec<String> {
    message.split('`').skip(1).step_by(2).map(str::to_owned).collect()
}

/// What type a schema value stands for, in words. Every integer of the format is a `u32`.
fn describe(value: &toml::Value) -> String {
    fn plural(value: &toml::Value) -> &'static str {
        match value {
            toml::Value::Float(_) => "numbers",
            toml::Value::Integer(_) => "integers",
            _ => "values",
        }
    }
    match value {
        toml::Value::Float(_) => "a number".to_owned(),
        toml::Value::Integer(_) => "an integer from 0 to 4294967295".to_owned(),
        toml::Value::Array(items) => {
            format!("an array of {} {}", items.len(), items.first().map_or("values", plural))
        }
        other => format!("a {}", other.type_str()),
    }
}

/// A TOML syntax error at the start of `span` (or of the text).
fn syntax_error(origin: &str, text: &str, span: Option<std::ops::Range<usize>>, message: &str) -> SceneError {
    let offset = span.map_or(0, |span| span.start);
    SceneError::Syntax { at: position(origin, text, offset), message: message.to_owned() }
}

/// The location of a byte offset of `text`: 1-based line and column (in characters).
fn position(origin: &str, text: &str, offset: usize) -> Location {
    let (mut line, mut column) = (1, 1);
    for (_, c) in text.char_indices().take_while(|&(i, _)| i < offset) {
        if c == '\n' {
            (line, column) = (line + 1, 1);
        } else {
            column += 1;
        }
    }
    Location::File { origin: origin.to_owned(), line, column }
}

/// A scene file's text, kept to turn key paths and byte spans into `file:line:column`.
struct Source<'a> {
    /// Name of the file, for messages.
    origin: &'a str,
    /// The text, to count lines and columns in.
    text: &'a str,
    /// The parsed text, which keeps the span of every key and value.
    document: toml_edit::Document<&'a str>,
}

impl<'a> Source<'a> {
    fn parse(text: &'a str, origin: &'a str) -> Result<Self, SceneError> {
        let document =
            toml_edit::Document::parse(text).map_err(|e| syntax_error(origin, text, e.span(), e.message()))?;
        Ok(Self { origin, text, document })
    }

    fn position(&self, offset: usize) -> Location {
        position(self.origin, self.text, offset)
    }

    /// Follows `path` as far as the file has it. Returns whether all of it was found, and the
    /// byte span of the deepest part found: its key if `want_key` and the whole path was found,
    /// otherwise its value (for a table, its `[header]`).
    fn find(&self, path: &[Part], want_key: bool) -> (bool, Option<std::ops::Range<usize>>) {
        let mut item = self.document.as_item();
        let mut span = None;
        for (depth, part) in path.iter().enumerate() {
            let (key_span, next) = match part {
                Part::Key(key) => match item.as_table_like().and_then(|t| t.get_key_value(key)) {
                    Some((key, next)) => (key.span(), next),
                    None => return (false, span),
                },
                Part::Index(index) => match item.get(*index) {
                    Some(next) => (None, next),
                    None => return (false, span),
                },
            };
            let last = depth + 1 == path.len();
            span = if last && want_key { key_span } else { next.span().or(key_span) };
            item = next;
        }
        (true, span)
    }
}

/// One `--set key.path=value` override, as applied.
struct Override<'a> {
    /// The override as given, for messages.
    text: &'a str,
    /// The key path it sets.
    keys: Vec<&'a str>,
}

impl<'a> Override<'a> {
    /// Parses `text` and sets its value in `table`, creating tables along the key path as needed.
    fn apply(table: &mut toml::Table, text: &'a str) -> Result<Self, SceneError> {
        let malformed = |reason: String| SceneError::MalformedOverride { text: shorten(text), reason };
        let Some((path, value_text)) = text.split_once('=') else {
            return Err(malformed("expected key.path=value, e.g. camera.fov_y_deg=45".to_owned()));
        };
        let keys: Vec<&str> = path.split('.').map(str::trim).collect();
        if !keys.iter().all(|key| is_bare(key)) {
            return Err(malformed(format!(
                "`{}` is not a key path of dotted bare keys, e.g. camera.fov_y_deg",
                shorten(path.trim())
            )));
        }
        let value_text = value_text.trim();
        if value_text.is_empty() {
            return Err(malformed(format!("no value after `=` for `{}`", shorten(path.trim()))));
        }
        let value = match value_text.parse::<toml::Value>() {
            Ok(value) => value,
            Err(_) if is_bare(value_text) => toml::Value::String(value_text.to_owned()),
            Err(e) => {
                return Err(malformed(format!("`{}` is not a TOML value: {}", shorten(value_text), e.message())));
            }
        };
        let (last, parents) = keys.split_last().expect("split always yields one piece");
        let mut current = table;
        for (depth, key) in parents.iter().enumerate() {
            let entry = current.entry(*key).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            current = match entry {
                toml::Value::Table(inner) => inner,
                other => {
                    return Err(malformed(format!(
                        "`{}` holds a value ({}), not a table",
                        keys[..=depth].join("."),
                        other.type_str()
                    )));
                }
            };
        }
        current.insert((*last).to_owned(), value);
        Ok(Self { text, keys })
    }
}

/// Largest scene file read, bytes: far above any real scene (a few kilobytes), so a path to a
/// device or a huge file is refused instead of read without end.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// The UTF-8 text of the file at `path`, refused (`InvalidData`) beyond `cap` bytes.
pub fn read_capped(path: &Path, cap: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?.take(cap + 1).read_to_string(&mut text)?;
    if text.len() as u64 > cap {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {cap} bytes, more than a scene file holds"),
        ));
    }
    Ok(text)
}

/// Most characters of a value or an override that an error message repeats.
const MAX_ECHOED_CHARS: usize = 120;

/// `text`, cut to [`MAX_ECHOED_CHARS`] characters with a note of how long it was, so an error
/// about a huge value stays one readable line.
fn shorten(text: &str) -> String {
    let chars = text.chars().count();
    if chars <= MAX_ECHOED_CHARS {
        return text.to_owned();
    }
    let head: String = text.chars().take(MAX_ECHOED_CHARS).collect();
    format!("{head}… ({chars} characters)")
}

/// Whether `text` is a TOML bare key: non-empty ASCII letters, digits, `_` and `-`.
fn is_bare(text: &str) -> bool {
    !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// The file, the overrides applied on top, and the merged result: what errors are located in.
struct Context<'a> {
    /// The scene file.
    source: Source<'a>,
    /// The overrides, in the order they were applied.
    overrides: Vec<Override<'a>>,
    /// The file's table with the overrides applied, as deserialized.
    merged: toml::Value,
}

impl Context<'_> {
    /// Where the value (or with `want_key`, the key) at `path` came from: the last override that
    /// set it or a table above it, else its place in the file, else an override that created it
    /// (an unknown table), else the nearest table above it in the file (for a default value).
    fn locate(&self, path: &[Part], want_key: bool) -> Location {
        let overrides = || self.overrides.iter().rev();
        if let Some(set) = overrides().find(|o| o.keys.len() <= path.len() && keys_match(&o.keys, path)) {
            return Location::Override(shorten(set.text));
        }
        let (found, span) = self.source.find(path, want_key);
        if !found && let Some(set) = overrides().find(|o| o.keys.len() > path.len() && keys_match(&o.keys, path)) {
            return Location::Override(shorten(set.text));
        }
        self.source.position(span.map_or(0, |span| span.start))
    }

    /// The merged value at `path` in TOML syntax, if it is there.
    fn written(&self, path: &[Part]) -> Option<String> {
        path.iter().try_fold(&self.merged, child).map(|value| shorten(&value.to_string()))
    }

    fn deserialize_error(&self, error: &serde_path_to_error::Error<toml::de::Error>) -> SceneError {
        let path: Vec<Part> = error
            .path()
            .iter()
            .map_while(|segment| match segment {
                serde_path_to_error::Segment::Seq { index } => Some(Part::Index(*index)),
                serde_path_to_error::Segment::Map { key } => Some(Part::Key(key.clone())),
                serde_path_to_error::Segment::Enum { variant } => Some(Part::Key(variant.clone())),
                serde_path_to_error::Segment::Unknown => None,
            })
            .collect();
        let message = error.inner().message();
        // serde names the bad key or variant first, then the allowed ones, all in backquotes.
        let allowed: Vec<String> = backquoted(message).into_iter().skip(1).collect();
        if message.starts_with("unknown field")
            && let Some((Part::Key(key), parent)) = path.split_last()
        {
            let table = match parent {
                [] => "the top level".to_owned(),
                parent => format!("[{}]", dotted(parent)),
            };
            return SceneError::UnknownKey { at: self.locate(&path, true), key: shorten(key), table, allowed };
        }
        if message.starts_with("unknown variant") {
            return SceneError::BadChoice {
                at: self.locate(&path, false),
                path: dotted(&path),
                value: self.written(&path).unwrap_or_default(),
                choices: allowed,
            };
        }
        // Any other error is a value of the wrong shape. Describe what the format expects there:
        // follow the path in a scene that has every key, as deep as the format goes.
        let mut example = Scene::default();
        example.camera.look_at_m = Some([0.0; 3]);
        example.clouds.weather_map = Some(PathBuf::from("weather.png"));
        let schema = toml::Value::try_from(example).expect("a Scene converts to a TOML value");
        let mut expected = &schema;
        let mut depth = 0;
        while let Some(next) = path.get(depth).and_then(|part| child(expected, part)) {
            expected = next;
            depth += 1;
        }
        let path = &path[..depth];
        SceneError::WrongType {
            at: self.locate(path, false),
            path: dotted(path),
            value: self.written(path).unwrap_or_default(),
            expected: describe(expected),
        }
    }

    fn range_error(&self, issue: Issue) -> SceneError {
        let parts = |path: &str| -> Vec<Part> { path.split('.').map(|key| Part::Key(key.to_owned())).collect() };
        let path = parts(issue.path);
        let (at, value) = match (self.written(&path), issue.limited_by) {
            (Some(value), _) => (self.locate(&path, false), value),
            (None, Some(limit)) => (self.locate(&parts(limit), false), issue.value + " (default)"),
            (None, None) => (self.locate(&path, false), issue.value + " (default)"),
        };
        SceneError::OutOfRange { at, path: issue.path.to_owned(), value, allowed: issue.allowed }
    }
}

#[cfg(test)]
mod tests {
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
}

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
//!
//! The allowed range of each number is stated once, as a constant in `validate.rs` that the
//! checks and their error messages use; the doc comment of each field names that constant.
//!
//! The types are here; `validate` holds the range checks, `source` the TOML reading (file,
//! overrides, locating a bad value), `error` the errors.

mod error;
mod source;
#[cfg(test)]
mod tests;
mod validate;

use std::path::PathBuf;

use glam::Vec3;
use serde::{Deserialize, Serialize};

pub use error::{Location, SceneError};
pub use source::{MAX_SCENE_BYTES, read_capped};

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
    /// `y` in `CAMERA_ALTITUDE_M`, `x` and `z` in `CAMERA_HORIZONTAL_M`.
    pub position_m: [f32; 3],
    /// Compass azimuth of the view direction, degrees (0 = north, 90 = east), in `COMPASS_DEG`.
    /// Ignored when `look_at_m` is set.
    pub yaw_deg: f32,
    /// Elevation of the view direction above the horizon, degrees, in `CAMERA_PITCH_DEG`.
    /// Ignored when `look_at_m` is set.
    pub pitch_deg: f32,
    /// A world point to look at, metres; overrides `yaw_deg` and `pitch_deg` when set. It must be
    /// at least `LOOK_AT_MIN_DISTANCE_M` from `position_m` and not straight above or below it
    /// (view pitch in `CAMERA_PITCH_DEG`).
    pub look_at_m: Option<[f32; 3]>,
    /// Vertical field of view, degrees, in `CAMERA_FOV_Y_DEG`.
    pub fov_y_deg: f32,
    /// Image `[width, height]`, pixels, each in `CAMERA_SIZE_PX`.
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
    /// Elevation of the sun above the horizon, degrees, in `SUN_ELEVATION_DEG`.
    pub elevation_deg: f32,
    /// Compass azimuth of the sun, degrees (0 = north, 90 = east), in `COMPASS_DEG`.
    pub azimuth_deg: f32,
    /// Illuminance at the top of the atmosphere on a surface facing the sun, lux, in
    /// `SUN_ILLUMINANCE_LUX`.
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

    /// Sun elevation and compass azimuth (degrees) at local solar time `hours`, at latitude
    /// 45° N with the sun's declination at 15° (late spring): a full day's arc, from east through
    /// south to west, for time-of-day animations (elevation at least -10°, the allowed least).
    #[must_use]
    pub fn at_solar_time(hours: f32) -> (f32, f32) {
        let (lat, dec) = (45f32.to_radians(), 15f32.to_radians());
        let h = ((hours - 12.0) * 15.0).to_radians();
        // The sun in local east, north, up.
        let east = -dec.cos() * h.sin();
        let north = dec.sin() * lat.cos() - dec.cos() * lat.sin() * h.cos();
        let up = dec.sin() * lat.sin() + dec.cos() * lat.cos() * h.cos();
        let elevation = up.clamp(-1.0, 1.0).asin().to_degrees().max(-10.0);
        (elevation, east.atan2(north).to_degrees().rem_euclid(360.0))
    }
}

/// Planet and atmosphere, defaulting to the Earth of Hillaire 2020 / Bruneton. Coefficients are
/// per metre at ground level, in RGB; densities fall off with altitude as described per field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Atmosphere {
    /// Radius of the ground sphere, metres, in `PLANET_RADIUS_M`.
    pub planet_radius_m: f32,
    /// Radius of the top of the atmosphere, metres; above `planet_radius_m` by at most
    /// `ATMOSPHERE_MAX_DEPTH_M`.
    pub top_radius_m: f32,
    /// Rayleigh scattering coefficient at the ground, per metre (RGB), each in `COEFFICIENT_PER_M`.
    pub rayleigh_scattering: [f32; 3],
    /// Altitude over which Rayleigh density falls by a factor e, metres, in
    /// `RAYLEIGH_SCALE_HEIGHT_M`.
    pub rayleigh_scale_height_m: f32,
    /// Mie (aerosol) scattering coefficient at the ground, per metre (RGB), each in
    /// `COEFFICIENT_PER_M`.
    pub mie_scattering: [f32; 3],
    /// Mie (aerosol) absorption coefficient at the ground, per metre (RGB), each in
    /// `COEFFICIENT_PER_M`.
    pub mie_absorption: [f32; 3],
    /// Altitude over which Mie density falls by a factor e, metres, in `MIE_SCALE_HEIGHT_M`.
    pub mie_scale_height_m: f32,
    /// Asymmetry parameter g of the Mie phase function, unitless, in `ASYMMETRY`.
    pub mie_g: f32,
    /// Ozone absorption coefficient at the peak of the ozone layer, per metre (RGB), each in
    /// `COEFFICIENT_PER_M`.
    pub ozone_absorption: [f32; 3],
    /// Altitude of the peak of the ozone tent profile, metres, in `OZONE_CENTER_M`.
    pub ozone_center_m: f32,
    /// Half width of the ozone tent: density falls linearly to 0 at centre ± half width, metres,
    /// in `OZONE_HALF_WIDTH_M`.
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
    /// Diffuse reflectance (RGB), unitless, each in `ALBEDO`.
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
    /// Exposure value at ISO 100, EV100, in `EXPOSURE_EV100` (about 15 for a sunny day).
    pub exposure_ev100: f32,
    /// Tone-mapping curve from exposed radiance to display values.
    pub tonemapper: Tonemapper,
    /// How overlapping cloud particles are merged: `volume` (volume-aware blending) or `alpha`
    /// (conventional alpha blending of the same shaded particles).
    pub mode: BlendMode,
    /// Open segments each pixel keeps in `volume` mode, in `BLEND_SEGMENTS`: overlaps of up to
    /// this many particles are integrated exactly.
    pub blend_segments: u32,
    /// Steps along each view ray in `raymarch` mode, in `RAYMARCH_STEPS`.
    pub raymarch_steps: u32,
    /// Steps toward the sun at each view step in `raymarch` mode, in `SHADOW_STEPS`.
    pub shadow_steps: u32,
    /// Scattering octaves the `raymarch` mode sums (Wrenninge's approximation of multiple
    /// scattering), in `RAYMARCH_OCTAVES`; 1 is single scattering alone.
    pub raymarch_octaves: u32,
    /// Clouds are rendered at 1/this of the image's resolution per side and upsampled with
    /// their depth: one of `CLOUD_SCALES`.
    pub cloud_scale: u32,
    /// Light occlusion between particles and cloud shadows: `tiling` (light-space tiles) or
    /// `none` (every particle fully sunlit, no cloud shadows; for comparison).
    pub occlusion: OcclusionMode,
    /// Light shafts: cloud shadows in the air below the clouds.
    pub light_shafts: bool,
    /// Which of the clouds' own light the particle modes draw: `all`, or one term alone for
    /// diagnosis (`beam`, `diffused_sun`, `sky_ground`, `none`), each with the clouds' full
    /// opacity, so that the terms' frames add up to the whole (docs/lighting.md).
    pub light_term: LightTerm,
}

/// The terms of the light a cloud particle sends toward the eye (docs/lighting.md, "What is
/// computed"), as `render.light_term` selects them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightTerm {
    /// Every term: the frame as it is.
    #[default]
    All,
    /// The sun's beam: the particle LUTs' single and multiple scattering times the beam's
    /// transmittance to the particle.
    Beam,
    /// The sun's light diffused by the other particles (the shared grid's, or the particle's
    /// own column's).
    DiffusedSun,
    /// The sky's and the ground's diffuse light.
    SkyGround,
    /// No light of the clouds' own: they only dim what lies behind them.
    None,
}

impl LightTerm {
    /// Every value, in the order they are listed to users.
    pub const ALL: [LightTerm; 5] =
        [LightTerm::All, LightTerm::Beam, LightTerm::DiffusedSun, LightTerm::SkyGround, LightTerm::None];

    /// The name used in scene files and on the command line.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            LightTerm::All => "all",
            LightTerm::Beam => "beam",
            LightTerm::DiffusedSun => "diffused_sun",
            LightTerm::SkyGround => "sky_ground",
            LightTerm::None => "none",
        }
    }

    /// The weights of the beam, the diffused sunlight and the sky's and the ground's light
    /// (the tile pass's `term_*` uniforms, raster.wgsl).
    #[must_use]
    pub fn weights(&self) -> [f32; 3] {
        match self {
            LightTerm::All => [1.0, 1.0, 1.0],
            LightTerm::Beam => [1.0, 0.0, 0.0],
            LightTerm::DiffusedSun => [0.0, 1.0, 0.0],
            LightTerm::SkyGround => [0.0, 0.0, 1.0],
            LightTerm::None => [0.0, 0.0, 0.0],
        }
    }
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
            raymarch_octaves: 3,
            cloud_scale: 2,
            occlusion: OcclusionMode::Tiling,
            light_shafts: true,
            light_term: LightTerm::All,
            exposure_ev100: 14.0,
            tonemapper: Tonemapper::Agx,
        }
    }
}

impl Render {
    /// Linear exposure from [`Render::exposure_ev100`] (Lagarde and de Rousiers 2014, "Moving
    /// Frostbite to PBR", eq. 12): the multiplier that maps the scene's luminance to the
    /// display's unit range, as the compose pass applies it.
    pub fn exposure(&self) -> f32 {
        1.0 / (1.2 * 2f32.powf(self.exposure_ev100))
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
    /// Fraction of the sky covered, unitless, in `COVERAGE`.
    pub coverage: f32,
    /// Altitude of the layer's base above the ground, metres, in `CLOUD_ALTITUDE_M`.
    pub altitude_m: f32,
    /// Vertical extent of the layer, metres, in `CLOUD_THICKNESS_M`.
    pub thickness_m: f32,
    /// Multiplier on `extinction_per_m`, unitless, in `CLOUD_DENSITY`.
    pub density: f32,
    /// Extinction coefficient of cloud at density 1, per metre, in `CLOUD_EXTINCTION_PER_M`.
    pub extinction_per_m: f32,
    /// Seed of the cloud noise, any integer in 0..=4294967295.
    pub seed: u32,
    /// Cloud type, how the clouds fill the layer: `humilis`, `mediocris`, `congestus` or
    /// `stratocumulus` (see `field::generate::ShapeProfile`). Set `thickness_m` and `layers` to
    /// go with it (the presets in `scenes/` do).
    #[serde(rename = "type")]
    pub cloud_type: CloudType,
    /// Density model of the reference particle: `billowed`, `falloff_noise`, `thresholded` or
    /// `pyroclastic`.
    pub density_model: DensityModel,
    /// Phase function of the cloud droplets: `hg_draine` (fitted to Mie) or `hg`.
    pub phase: PhaseModel,
    /// Asymmetry of the `hg` phase function, unitless, in `ASYMMETRY`.
    pub phase_g: f32,
    /// Effective droplet diameter of the `hg_draine` fit, micrometres, in `DROPLET_DIAMETER_UM`.
    pub droplet_diameter_um: f32,
    /// Resolution preset of the precomputed particle LUTs: `low`, `default` or `high`.
    pub lut_quality: LutQuality,
    /// Concentric rings of the camera-centred particle lattice, each with cells twice the size
    /// of the ring inside it, in `CLOUD_RINGS`.
    pub rings: u32,
    /// Cells across the part of a ring the next ring does not cover, in `CELLS_PER_RING` (each
    /// ring is this plus 8 cells across: 4 on each side overlap the next ring).
    pub cells_per_ring: u32,
    /// Particles stacked in each cell, in `CLOUD_LAYERS`.
    pub layers: u32,
    /// Cell size of the innermost ring, metres, in `CELL_SIZE_M`.
    pub cell_size_m: f32,
    /// Time of the frame, seconds, in `CLOUD_TIME_S`: the clouds drift with the wind and evolve.
    pub time_s: f32,
    /// Wind speed at cloud altitude, metres per second, in `WIND_SPEED_MPS`.
    pub wind_speed_mps: f32,
    /// Compass azimuth the wind blows toward, degrees (0 = north, 90 = east), in `COMPASS_DEG`.
    pub wind_toward_deg: f32,
    /// How fast cloud shapes change, unitless, in `EVOLUTION_SPEED`: at 1 they renew in about
    /// 10 minutes.
    pub evolution_speed: f32,
    /// Optional weather map: a PNG whose red (or grey) channel is the local cloud cover, tiled
    /// over the ground with `weather_map_extent_m` per repeat. A relative path is relative to
    /// the scene file's folder.
    pub weather_map: Option<PathBuf>,
    /// Ground extent of one repeat of the weather map, metres, in `WEATHER_MAP_EXTENT_M`.
    pub weather_map_extent_m: f32,
    /// Whether the weather map also carries the local cloud height, in its green channel (the
    /// alpha of a grey + alpha map): the fraction of the layer's thickness the clouds there may
    /// grow to, from 0 (one layer: flat fair-weather cumulus) to 1 (the whole layer, as the
    /// type's profile builds it). Needs `weather_map`.
    pub weather_map_height: bool,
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
            cloud_type: CloudType::Mediocris,
            density_model: DensityModel::Billowed,
            phase: PhaseModel::HgDraine,
            phase_g: 0.85,
            droplet_diameter_um: 20.0,
            lut_quality: LutQuality::Default,
            rings: 4,
            cells_per_ring: 84,
            layers: 3,
            cell_size_m: 150.0,
            time_s: 0.0,
            wind_speed_mps: 6.0,
            wind_toward_deg: 70.0,
            evolution_speed: 1.0,
            weather_map: None,
            weather_map_extent_m: 100_000.0,
            weather_map_height: false,
        }
    }
}

impl Clouds {
    /// Horizontal wind velocity `[x east, z south]`, metres per second.
    #[must_use]
    pub fn wind_velocity(&self) -> [f32; 2] {
        let d = direction(self.wind_toward_deg, 0.0) * self.wind_speed_mps;
        [d.x, d.z]
    }
}

/// Cumulus species by vertical development and spread (WMO cloud atlas), each an anatomy of how
/// the particles of a cell stack into a cloud.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CloudType {
    /// Fair-weather cumulus: small, flattened, wider than deep.
    Humilis,
    /// Moderate development: flat bases, domed tops about as deep as wide.
    #[default]
    Mediocris,
    /// Towering cumulus: narrow, cauliflower towers from a flat base, deeper than wide.
    Congestus,
    /// A sheet of flat-topped, merging rolls and cells with small gaps.
    Stratocumulus,
}

impl CloudType {
    /// Every type, from least to most developed, then the sheet.
    pub const ALL: [CloudType; 4] =
        [CloudType::Humilis, CloudType::Mediocris, CloudType::Congestus, CloudType::Stratocumulus];
}

/// Density of the reference particle (the three models of Yusov's samples).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityModel {
    /// Radial falloff plus fractal noise.
    FalloffNoise,
    /// The same, thresholded to 0 or 1.
    Thresholded,
    /// A sphere displaced radially by noise.
    Pyroclastic,
    /// A ball whose surface is displaced in 3D by six octaves of noise, with a soft edge:
    /// billows, overhangs and wisps at every scale down to a twentieth of the particle.
    #[default]
    Billowed,
}

impl DensityModel {
    /// Every model, in the order they are listed to users.
    pub const ALL: [DensityModel; 4] =
        [DensityModel::FalloffNoise, DensityModel::Thresholded, DensityModel::Pyroclastic, DensityModel::Billowed];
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

//! CPU twin of the atmosphere model of `cumulus/src/atmosphere/*.wgsl`, in f64, and the accurate
//! reference integrators that the GPU LUTs are measured against.
//!
//! The model is Hillaire 2020, "A Scalable and Production Ready Sky and Atmosphere Rendering
//! Technique" (EGSR): a spherical planet with exponential Rayleigh and Mie layers and a tent of
//! ozone, single scattering plus all higher orders through the transfer function `Psi_ms`
//! (§5.5). The LUT parameterisations are those of Bruneton 2017, "Precomputed Atmospheric
//! Scattering: a New Implementation".
//!
//! Units as in the shaders: positions in kilometres from the planet centre, coefficients per
//! kilometre, every radiance and irradiance per unit of sun illuminance.
//!
//! Two kinds of function live here:
//! - twins of the shader maths, written like their WGSL namesakes (`medium_at`, `mie_phase`,
//!   `transmittance_uv`, ...), so a unit test of one tests the other: the free functions here
//!   and the methods of [`AtmosphereModel`] in `model.rs`;
//! - reference integrators (`transmittance_to_top`, `multiscattering`, `sky_radiance`, ...) in
//!   `integrate.rs`, that compute what the LUT passes compute, with many more samples and with
//!   ground intersections in the numerically stable `(r, mu)` form of Bruneton 2017.
//!
//! The integrators cache what they read often (optical depth, `Psi_ms`) in [`Table`]s.

mod integrate;
mod model;
mod table;
#[cfg(test)]
mod tests;

use std::f64::consts::PI;

use glam::DVec3;

pub use integrate::{REFERENCE_OPTICAL_DEPTH_STEPS, REFERENCE_SCATTERING_STEPS};
pub use model::AtmosphereModel;
pub use table::Table;

// LUT sizes and sample counts of the GPU passes, the same values as `common.wgsl` (a test in
// `tests.rs` parses that file and checks them).

/// Transmittance LUT, `[mu axis, r axis]`.
pub const TRANSMITTANCE_LUT_SIZE: [u32; 2] = [256, 64];
/// Multiple-scattering LUT, `[mu_s axis, r axis]`.
pub const MULTISCATTERING_LUT_SIZE: [u32; 2] = [32, 32];
/// Sky-irradiance LUT, `[mu_s axis, r axis]`.
pub const IRRADIANCE_LUT_SIZE: [u32; 2] = [64, 16];
/// Sky-view LUT, `[azimuth axis, view zenith axis]`.
pub const SKY_VIEW_LUT_SIZE: [u32; 2] = [192, 108];
/// Aerial-perspective volume, `[x, y, slice]`.
pub const AERIAL_PERSPECTIVE_SIZE: [u32; 3] = [32, 32, 32];
/// Far end of the aerial-perspective volume, km.
pub const AERIAL_PERSPECTIVE_MAX_KM: f64 = 64.0;
/// Samples per ray of the transmittance pass.
pub const TRANSMITTANCE_STEPS: u32 = 256;
/// Segments per ray of the multiple-scattering pass.
pub const MULTISCATTERING_STEPS: u32 = 40;
/// Zenith bands of the multiple-scattering pass on each side of the horizon.
pub const MULTISCATTERING_ZENITH_BANDS: u32 = 16;
/// Azimuths of the multiple-scattering pass over half a turn (mirrored).
pub const MULTISCATTERING_AZIMUTHS: u32 = 8;
/// Segments per ray of the sky-view pass.
pub const SKY_VIEW_STEPS: u32 = 40;
/// Segments per ray of the sky-irradiance pass.
pub const IRRADIANCE_STEPS: u32 = 16;
/// Zenith bands of the sky-irradiance pass (uniform in angle to the horizon).
pub const IRRADIANCE_ZENITH_BANDS: u32 = 16;
/// Azimuths of the sky-irradiance pass over half a turn (mirrored).
pub const IRRADIANCE_AZIMUTHS: u32 = 8;
/// Segments per slice of the aerial-perspective pass.
pub const AERIAL_PERSPECTIVE_STEPS_PER_SLICE: u32 = 2;

/// Mean apparent angular radius of the sun, radians (0.533 degrees across).
pub const SUN_ANGULAR_RADIUS: f32 = 0.004_653;

/// Linear limb-darkening coefficient of the solar disk in the visible (Allen's Astrophysical
/// Quantities, u near 0.6 at 550 nm).
pub const SUN_LIMB_DARKENING: f32 = 0.6;

/// Radiance of the sun disk toward a direction at `cos_angle` from the sun's centre, per unit
/// illuminance at the top of the atmosphere: the linear limb-darkening law I(μ) = 1 − u(1 − μ),
/// normalised so the disk integrates to 1 (twin of `sun_disk` in `compose.wgsl`).
#[must_use]
pub fn sun_disk(cos_angle: f64) -> f64 {
    let alpha = f64::from(SUN_ANGULAR_RADIUS);
    let cos_alpha = alpha.cos();
    if cos_angle < cos_alpha {
        return 0.0;
    }
    let x = cos_angle.min(1.0).acos() / alpha;
    let mu = (1.0 - x * x).max(0.0).sqrt();
    let u = f64::from(SUN_LIMB_DARKENING);
    (1.0 - u * (1.0 - mu)) / (2.0 * PI * (1.0 - cos_alpha) * (1.0 - u / 3.0))
}

/// Twin of WGSL struct `Atmosphere` (`types.wgsl`): the planet and its layers, km and 1/km.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtmosphereParams {
    /// Rayleigh scattering at the ground, 1/km.
    pub rayleigh_scattering: DVec3,
    /// Mie scattering at the ground, 1/km.
    pub mie_scattering: DVec3,
    /// Mie scattering plus absorption at the ground, 1/km.
    pub mie_extinction: DVec3,
    /// Ozone absorption at the tent's peak, 1/km.
    pub ozone_absorption: DVec3,
    /// Lambertian albedo of the ground.
    pub ground_albedo: DVec3,
    /// Radius of the ground sphere, km.
    pub bottom_radius: f64,
    /// Radius of the top of the atmosphere, km.
    pub top_radius: f64,
    /// Rayleigh scale height, km.
    pub rayleigh_scale_height: f64,
    /// Mie scale height, km.
    pub mie_scale_height: f64,
    /// Altitude of the ozone tent's peak, km.
    pub ozone_center: f64,
    /// Half width of the ozone tent, km.
    pub ozone_half_width: f64,
    /// Cornette-Shanks asymmetry parameter.
    pub mie_g: f64,
}

/// Scattering and extinction coefficients at one point, 1/km (WGSL `Medium`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Medium {
    pub rayleigh_scattering: DVec3,
    pub mie_scattering: DVec3,
    pub extinction: DVec3,
}

/// In-scattered radiance along a ray and the transmittance over it (WGSL `Scattered`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scattered {
    /// Per unit sun illuminance.
    pub luminance: DVec3,
    pub transmittance: DVec3,
}

/// Rayleigh phase function, per steradian.
pub fn rayleigh_phase(cos_theta: f64) -> f64 {
    3.0 / (16.0 * PI) * (1.0 + cos_theta * cos_theta)
}

/// Cornette-Shanks phase function for aerosols (Cornette and Shanks 1992, as Bruneton 2017
/// `MiePhaseFunction`), per steradian.
pub fn mie_phase(cos_theta: f64, g: f64) -> f64 {
    let k = 3.0 / (8.0 * PI) * (1.0 - g * g) / (2.0 + g * g);
    k * (1.0 + cos_theta * cos_theta) / (1.0 + g * g - 2.0 * g * cos_theta).powf(1.5)
}

/// Maps [0, 1] to the texel centres of an n-texel axis (Bruneton 2017, `GetTextureCoordFromUnitRange`).
pub fn unit_to_texel(x: f64, n: u32) -> f64 {
    0.5 / f64::from(n) + x * (1.0 - 1.0 / f64::from(n))
}

/// Inverse of [`unit_to_texel`] (Bruneton 2017, `GetUnitRangeFromTextureCoord`).
pub fn texel_to_unit(u: f64, n: u32) -> f64 {
    (u - 0.5 / f64::from(n)) / (1.0 - 1.0 / f64::from(n))
}

/// A direction in a local frame whose zenith is +y and where the sun lies in the x-y plane
/// (azimuth 0 toward the sun). Twin of WGSL `local_direction`.
pub fn local_direction(cos_zenith: f64, azimuth: f64) -> DVec3 {
    let sin_zenith = (1.0 - cos_zenith * cos_zenith).max(0.0).sqrt();
    DVec3::new(sin_zenith * azimuth.cos(), cos_zenith, sin_zenith * azimuth.sin())
}

/// Boundary k of n quadratically spaced segments of [0, t_max] (WGSL `segment_boundary`).
pub fn segment_boundary(k: u32, n: u32, t_max: f64) -> f64 {
    let x = f64::from(k) / f64::from(n);
    t_max * x * x
}

/// Distance from the camera to the centre of aerial-perspective slice z (as in
/// `aerial_perspective.wgsl`: quadratic in the slice index up to `AERIAL_PERSPECTIVE_MAX_KM`).
pub fn aerial_perspective_slice_distance(z: u32) -> f64 {
    let w = (f64::from(z) + 0.5) / f64::from(AERIAL_PERSPECTIVE_SIZE[2]);
    AERIAL_PERSPECTIVE_MAX_KM * w * w
}

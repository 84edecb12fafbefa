//! [`AtmosphereModel`]: the scene's atmosphere in the shaders' units, and the twins of the
//! shader maths (`common.wgsl`, `functions.wgsl`) that the LUT parameterisations and the
//! reference integrators share.

use std::f64::consts::PI;
use std::sync::OnceLock;

use glam::{DVec2, DVec3};

use super::{
    AtmosphereParams, IRRADIANCE_LUT_SIZE, MULTISCATTERING_LUT_SIZE, Medium, SKY_VIEW_LUT_SIZE, TRANSMITTANCE_LUT_SIZE,
    Table, texel_to_unit, unit_to_texel,
};
use crate::scene;

/// Metres per kilometre: the scene is in SI units, the model in kilometres.
const M_PER_KM: f32 = 1000.0;

/// The atmosphere of a scene on the CPU: the shader maths' twins and the reference integrators.
/// The tables that the scattering integrals read (optical depth, `Psi_ms`) are built on first use
/// and cached.
#[derive(Debug, Clone)]
pub struct AtmosphereModel {
    pub(super) atmosphere: AtmosphereParams,
    pub(super) optical_depth_table: OnceLock<Table>,
    pub(super) multiscattering_table: OnceLock<Table>,
}

fn per_km(c: [f32; 3]) -> DVec3 {
    DVec3::from(c.map(|x| f64::from(x * M_PER_KM)))
}

fn km(metres: f32) -> f64 {
    f64::from(metres / M_PER_KM)
}

impl AtmosphereModel {
    /// The scene's atmosphere in kilometre units, computed exactly as `AtmosphereUniform::new`
    /// does (in f32, then widened) so the CPU and GPU start from the same numbers.
    pub fn new(atmosphere: &scene::Atmosphere, ground: &scene::Ground) -> Self {
        let a = atmosphere;
        let mie_extinction = [0, 1, 2].map(|i| a.mie_scattering[i] + a.mie_absorption[i]);
        Self {
            atmosphere: AtmosphereParams {
                rayleigh_scattering: per_km(a.rayleigh_scattering),
                mie_scattering: per_km(a.mie_scattering),
                mie_extinction: per_km(mie_extinction),
                ozone_absorption: per_km(a.ozone_absorption),
                ground_albedo: DVec3::from(ground.albedo.map(f64::from)),
                bottom_radius: km(a.planet_radius_m),
                top_radius: km(a.top_radius_m),
                rayleigh_scale_height: km(a.rayleigh_scale_height_m),
                mie_scale_height: km(a.mie_scale_height_m),
                ozone_center: km(a.ozone_center_m),
                ozone_half_width: km(a.ozone_half_width_m),
                mie_g: f64::from(a.mie_g),
            },
            optical_depth_table: OnceLock::new(),
            multiscattering_table: OnceLock::new(),
        }
    }

    /// The same model with `Psi_ms` taken from `lut` instead of [`Self::multiscattering`]: given
    /// the GPU's multiple-scattering LUT, the CPU integrals see the same `Psi_ms` as the GPU
    /// passes that read it, so those passes can be tested apart from that LUT.
    ///
    /// # Panics
    /// If `lut` is not of the multiple-scattering LUT's size.
    #[must_use]
    pub fn with_multiscattering_lut(self, lut: Table) -> Self {
        assert_eq!(lut.size(), MULTISCATTERING_LUT_SIZE, "size of a multiple-scattering LUT");
        Self { multiscattering_table: OnceLock::from(lut), ..self }
    }

    /// The parameters, as the shaders' `atmosphere` uniform holds them.
    pub fn params(&self) -> &AtmosphereParams {
        &self.atmosphere
    }

    // ---- Twins of common.wgsl and functions.wgsl ------------------------------------------

    /// Coefficients at altitude h (km): exponential Rayleigh and Mie, tent-shaped ozone
    /// (Hillaire 2020 §4).
    pub fn medium_at(&self, h: f64) -> Medium {
        let a = &self.atmosphere;
        let rayleigh = (-h.max(0.0) / a.rayleigh_scale_height).exp();
        let mie = (-h.max(0.0) / a.mie_scale_height).exp();
        let ozone = (1.0 - (h - a.ozone_center).abs() / a.ozone_half_width).max(0.0);
        let rayleigh_scattering = a.rayleigh_scattering * rayleigh;
        Medium {
            rayleigh_scattering,
            mie_scattering: a.mie_scattering * mie,
            extinction: rayleigh_scattering + a.mie_extinction * mie + a.ozone_absorption * ozone,
        }
    }

    /// A radius clamped into the shell the LUTs cover (WGSL `clamp_radius`).
    pub fn clamp_radius(&self, r: f64) -> f64 {
        r.clamp(self.atmosphere.bottom_radius + 1e-4, self.atmosphere.top_radius - 1e-4)
    }

    /// 0 where the planet hides the sun (direction `sun`) from point p, else 1: the sun is below
    /// the geometric horizon of p (WGSL `planet_shadow`, the horizon-cosine form).
    pub fn planet_shadow(&self, p: DVec3, sun: DVec3) -> f64 {
        let r = p.length();
        if p.dot(sun) / r >= self.horizon_cosine(r) { 1.0 } else { 0.0 }
    }

    /// Cosine of the zenith angle of the geometric horizon at radius r (0 on the ground).
    pub(super) fn horizon_cosine(&self, r: f64) -> f64 {
        let s = self.atmosphere.bottom_radius / r;
        -(1.0 - s * s).max(0.0).sqrt()
    }

    /// Transmittance LUT axes in [0, 1] for (r, mu): the distance to the top, remapped between its
    /// extremes at r, and the distance to the horizon (Bruneton 2017,
    /// `GetTransmittanceTextureUvFromRMu` without the texel-centre mapping).
    pub(super) fn transmittance_unit(&self, r: f64, mu: f64) -> DVec2 {
        let a = &self.atmosphere;
        let top2 = a.top_radius * a.top_radius;
        let bottom2 = a.bottom_radius * a.bottom_radius;
        let h = (top2 - bottom2).sqrt();
        let rho = (r * r - bottom2).max(0.0).sqrt();
        let disc = r * r * (mu * mu - 1.0) + top2;
        let d = (-r * mu + disc.max(0.0).sqrt()).max(0.0);
        let d_min = a.top_radius - r;
        let d_max = rho + h;
        DVec2::new((d - d_min) / (d_max - d_min), rho / h)
    }

    /// Inverse of [`Self::transmittance_unit`]: (r, mu) (Bruneton 2017,
    /// `GetRMuFromTransmittanceTextureUv`).
    pub(super) fn transmittance_from_unit(&self, x: DVec2) -> (f64, f64) {
        let a = &self.atmosphere;
        let top2 = a.top_radius * a.top_radius;
        let bottom2 = a.bottom_radius * a.bottom_radius;
        let h = (top2 - bottom2).sqrt();
        let rho = h * x.y;
        let r = (rho * rho + bottom2).sqrt();
        let d_min = a.top_radius - r;
        let d_max = rho + h;
        let d = d_min + x.x * (d_max - d_min);
        let mu = if d > 0.0 { ((h * h - rho * rho - d * d) / (2.0 * r * d)).clamp(-1.0, 1.0) } else { 1.0 };
        (r, mu)
    }

    /// Transmittance LUT coordinates of (r, mu), mu the cosine of the view zenith at radius r.
    pub fn transmittance_uv(&self, r: f64, mu: f64) -> DVec2 {
        let x = self.transmittance_unit(r, mu);
        let [w, h] = TRANSMITTANCE_LUT_SIZE;
        DVec2::new(unit_to_texel(x.x, w), unit_to_texel(x.y, h))
    }

    /// Inverse of [`Self::transmittance_uv`]: (r, mu).
    pub fn transmittance_params(&self, uv: DVec2) -> (f64, f64) {
        let [w, h] = TRANSMITTANCE_LUT_SIZE;
        self.transmittance_from_unit(DVec2::new(texel_to_unit(uv.x, w), texel_to_unit(uv.y, h)))
    }

    /// Axes shared by the multiple-scattering and irradiance LUTs: sun zenith cosine and altitude
    /// fraction, each in [0, 1] (Hillaire 2020 §5.5.2).
    fn sun_altitude_unit(&self, r: f64, mu_s: f64) -> DVec2 {
        let a = &self.atmosphere;
        let x = (mu_s * 0.5 + 0.5).clamp(0.0, 1.0);
        let y = ((r - a.bottom_radius) / (a.top_radius - a.bottom_radius)).clamp(0.0, 1.0);
        DVec2::new(x, y)
    }

    /// Inverse of [`Self::sun_altitude_unit`]: (r, mu_s).
    fn sun_altitude_from_unit(&self, x: DVec2) -> (f64, f64) {
        let a = &self.atmosphere;
        (a.bottom_radius + x.y * (a.top_radius - a.bottom_radius), x.x * 2.0 - 1.0)
    }

    /// Multiple-scattering LUT coordinates of (r, mu_s).
    pub fn multiscattering_uv(&self, r: f64, mu_s: f64) -> DVec2 {
        let x = self.sun_altitude_unit(r, mu_s);
        let [w, h] = MULTISCATTERING_LUT_SIZE;
        DVec2::new(unit_to_texel(x.x, w), unit_to_texel(x.y, h))
    }

    /// Inverse of [`Self::multiscattering_uv`]: (r, mu_s).
    pub fn multiscattering_params(&self, uv: DVec2) -> (f64, f64) {
        let [w, h] = MULTISCATTERING_LUT_SIZE;
        self.sun_altitude_from_unit(DVec2::new(texel_to_unit(uv.x, w), texel_to_unit(uv.y, h)))
    }

    /// Sky-irradiance LUT coordinates of (r, mu_s).
    pub fn irradiance_uv(&self, r: f64, mu_s: f64) -> DVec2 {
        let x = self.sun_altitude_unit(r, mu_s);
        let [w, h] = IRRADIANCE_LUT_SIZE;
        DVec2::new(unit_to_texel(x.x, w), unit_to_texel(x.y, h))
    }

    /// Inverse of [`Self::irradiance_uv`]: (r, mu_s).
    pub fn irradiance_params(&self, uv: DVec2) -> (f64, f64) {
        let [w, h] = IRRADIANCE_LUT_SIZE;
        self.sun_altitude_from_unit(DVec2::new(texel_to_unit(uv.x, w), texel_to_unit(uv.y, h)))
    }

    /// Zenith angle of the horizon seen from radius r and the angle `beta` between the horizon
    /// and the nadir (Hillaire 2020 §5.3).
    fn sky_view_horizon(&self, r: f64) -> (f64, f64) {
        let cos_beta = (r * r - self.atmosphere.bottom_radius.powi(2)).max(0.0).sqrt() / r;
        let beta = cos_beta.clamp(-1.0, 1.0).acos();
        (PI - beta, beta)
    }

    /// Sky-view LUT at the camera's radius r: u is the square root of the azimuth from the sun
    /// over pi, v the view zenith with the horizon at v = 0.5 and quadratic crowding toward it
    /// (Hillaire 2020 §5.3). Returns (cos view zenith, azimuth from the sun in [0, pi]).
    pub fn sky_view_params(&self, uv: DVec2, r: f64) -> (f64, f64) {
        let [w, h] = SKY_VIEW_LUT_SIZE;
        let x = texel_to_unit(uv.x, w);
        let y = texel_to_unit(uv.y, h);
        let (zenith_horizon, beta) = self.sky_view_horizon(r);
        let view_zenith = if y < 0.5 {
            let c = 1.0 - 2.0 * y;
            zenith_horizon * (1.0 - c * c)
        } else {
            let c = 2.0 * y - 1.0;
            zenith_horizon + beta * c * c
        };
        (view_zenith.cos(), x * x * PI)
    }

    /// Inverse of [`Self::sky_view_params`].
    pub fn sky_view_uv(&self, r: f64, cos_view_zenith: f64, azimuth: f64) -> DVec2 {
        let (zenith_horizon, beta) = self.sky_view_horizon(r);
        let view_zenith = cos_view_zenith.clamp(-1.0, 1.0).acos();
        let y = if view_zenith < zenith_horizon {
            0.5 * (1.0 - (1.0 - view_zenith / zenith_horizon).max(0.0).sqrt())
        } else {
            0.5 * (1.0 + ((view_zenith - zenith_horizon) / beta).max(0.0).sqrt())
        };
        let x = (azimuth / PI).clamp(0.0, 1.0).sqrt();
        let [w, h] = SKY_VIEW_LUT_SIZE;
        DVec2::new(unit_to_texel(x, w), unit_to_texel(y, h))
    }

    // ---- Stable ray geometry (Bruneton 2017, functions.glsl) ------------------------------

    /// Whether the ray from radius r with zenith cosine mu meets the ground (`RayIntersectsGround`).
    fn ray_intersects_ground(&self, r: f64, mu: f64) -> bool {
        let bottom = self.atmosphere.bottom_radius;
        mu < 0.0 && r * r * (mu * mu - 1.0) + bottom * bottom >= 0.0
    }

    /// Distance to the top boundary (`DistanceToTopAtmosphereBoundary`), ignoring the ground.
    pub(super) fn distance_to_top(&self, r: f64, mu: f64) -> f64 {
        let top = self.atmosphere.top_radius;
        let disc = r * r * (mu * mu - 1.0) + top * top;
        (-r * mu + disc.max(0.0).sqrt()).max(0.0)
    }

    /// Distance to the ground (`DistanceToBottomAtmosphereBoundary`), for a ray that meets it.
    fn distance_to_bottom(&self, r: f64, mu: f64) -> f64 {
        let bottom = self.atmosphere.bottom_radius;
        let disc = r * r * (mu * mu - 1.0) + bottom * bottom;
        (-r * mu - disc.max(0.0).sqrt()).max(0.0)
    }

    /// Distance from `origin` along unit `dir` to where the ray leaves the atmosphere: the ground
    /// if it meets it, else the top. `origin` must lie inside the atmosphere.
    pub(super) fn distance_to_boundary(&self, origin: DVec3, dir: DVec3) -> (f64, bool) {
        let r = origin.length();
        let mu = origin.dot(dir) / r;
        if self.ray_intersects_ground(r, mu) {
            (self.distance_to_bottom(r, mu), true)
        } else {
            (self.distance_to_top(r, mu), false)
        }
    }
}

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
//!   `transmittance_uv`, ...), so a unit test of one tests the other;
//! - reference integrators (`transmittance_to_top`, `multiscattering`, `sky_radiance`, ...) that
//!   compute what the LUT passes compute, with many more samples and with ground intersections
//!   in the numerically stable `(r, mu)` form of Bruneton 2017.

use std::f64::consts::PI;
use std::sync::OnceLock;

use glam::{DVec2, DVec3};

use crate::scene;

/// Metres per kilometre: the scene is in SI units, the model in kilometres.
const M_PER_KM: f32 = 1000.0;

// LUT sizes and sample counts of the GPU passes, the same values as `common.wgsl` (a test below
// parses that file and checks them).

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

// Sample counts of the reference integrators (chosen by convergence: doubling each changes the
// result by less than the figure quoted).

/// Midpoint samples of the reference optical depth along one ray. The integrand is smooth but for
/// the ozone tent's corners (O(dt^2) each), so 4096 samples give the transmittance to 1e-6.
pub const REFERENCE_OPTICAL_DEPTH_STEPS: u32 = 4096;
/// Resolution of the cached optical-depth table from which the scattering integrals take the
/// sun's transmittance: the transmittance LUT's parameterisation at 4x its resolution per axis.
/// Interpolated in optical depth, its transmittance is within 1e-3 of direct integration (tested
/// below; 6e-4 at worst, for grazing rays whose lowest point sits near a corner of the ozone
/// tent, where the optical depth is not smooth in (r, mu)).
const OPTICAL_DEPTH_TABLE_SIZE: [u32; 2] = [1024, 256];
/// Midpoint samples per texel of the optical-depth table.
const OPTICAL_DEPTH_TABLE_STEPS: u32 = 1024;
/// Segments per ray of the reference `Psi_ms` (GPU: 20); within 1e-4 of 128.
const REFERENCE_MULTISCATTERING_STEPS: u32 = 64;
/// Cells of the reference `Psi_ms` direction grid: in zenith, on each side of the horizon (so no
/// cell straddles the ground's edge) and crowding quadratically toward it; in azimuth, over half
/// a turn (the integrand is mirror-symmetric about the sun's vertical plane). 2 x 24 x 16 = 768
/// directions over the half sphere, against 64 over the whole sphere on the GPU; within 0.1% of
/// a 64 x 64 grid wherever the sun is up.
const REFERENCE_MULTISCATTERING_ZENITH_CELLS: u32 = 24;
const REFERENCE_MULTISCATTERING_AZIMUTH_CELLS: u32 = 16;
/// Segments per ray of the reference scattering integral (GPU: 40 for the sky view); within 1e-5
/// of 4096.
pub const REFERENCE_SCATTERING_STEPS: u32 = 1024;
/// Segments per ray of the reference sky irradiance, which needs many rays; within 1e-4 of 4096.
const REFERENCE_IRRADIANCE_STEPS: u32 = 256;
/// Cells of the reference hemisphere of `sky_irradiance`, uniform in zenith angle and in azimuth
/// over half a turn (mirror symmetry as above); within 0.05% of 128 zenith cells.
const REFERENCE_IRRADIANCE_ZENITH_CELLS: u32 = 64;
const REFERENCE_IRRADIANCE_AZIMUTH_CELLS: u32 = 32;

/// Mean apparent angular radius of the sun, radians (0.533 degrees across).
pub const SUN_ANGULAR_RADIUS: f32 = 0.004_653;

/// Linear limb-darkening coefficient of the solar disk in the visible (Allen's Astrophysical
/// Quantities, u near 0.6 at 550 nm).
pub const SUN_LIMB_DARKENING: f32 = 0.6;

/// Radiance of the sun disk toward a direction at `cos_angle` from the sun's centre, per unit
/// illuminance at the top of the atmosphere: the linear limb-darkening law I(μ) = 1 − u(1 − μ),
/// normalised so the disk integrates to 1 (twin of `sun_disk` in `sky.wgsl`).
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

/// Phase function of isotropic scattering, 1 / (4 pi) per steradian.
const ISOTROPIC_PHASE: f64 = 1.0 / (4.0 * PI);
/// Extinction below which a segment is integrated as if transparent (as in the WGSL).
const MIN_EXTINCTION: f64 = 1e-9;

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

/// RGB values at the texel centres of a 2D grid, sampled like a GPU texture with a linear filter
/// and clamp-to-edge addressing. The model's caches are tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    size: [u32; 2],
    texels: Vec<DVec3>,
}

impl Table {
    /// A table of `size[0] * size[1]` texels, row by row from `v = 0` (as a GPU texture is read
    /// back).
    ///
    /// # Panics
    /// If the number of texels does not match the size.
    pub fn new(size: [u32; 2], texels: Vec<DVec3>) -> Self {
        assert_eq!(texels.len(), (size[0] * size[1]) as usize, "texel count of a {size:?} table");
        Self { size, texels }
    }

    /// Evaluates `f` at every texel centre, `uv` in (0, 1)^2, rows shared among the cores.
    fn build(size: [u32; 2], f: impl Fn(DVec2) -> DVec3 + Sync) -> Self {
        let [w, h] = size;
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(h as usize);
        let row = |y: u32| -> Vec<DVec3> {
            (0..w)
                .map(|x| f(DVec2::new((f64::from(x) + 0.5) / f64::from(w), (f64::from(y) + 0.5) / f64::from(h))))
                .collect()
        };
        let mut rows: Vec<(u32, Vec<DVec3>)> = std::thread::scope(|s| {
            let workers: Vec<_> = (0..threads)
                .map(|first| {
                    let row = &row;
                    s.spawn(move || (first as u32..h).step_by(threads).map(|y| (y, row(y))).collect::<Vec<_>>())
                })
                .collect();
            workers.into_iter().flat_map(|w| w.join().expect("table worker")).collect()
        });
        rows.sort_by_key(|(y, _)| *y);
        Self { size, texels: rows.into_iter().flat_map(|(_, r)| r).collect() }
    }

    /// `[width, height]` in texels.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    /// The value at texel `(x, y)`.
    pub fn texel(&self, x: u32, y: u32) -> DVec3 {
        self.texels[(y * self.size[0] + x) as usize]
    }

    /// Bilinear sample at `uv` (texel centres at `(i + 0.5) / n`), clamped to the edge texels.
    pub fn sample(&self, uv: DVec2) -> DVec3 {
        // Lower texel index and weight of the upper one along an axis of n texels.
        let axis = |u: f64, n: u32| -> (u32, f64) {
            let x = (u * f64::from(n) - 0.5).clamp(0.0, f64::from(n - 1));
            let i = (x.floor() as u32).min(n.saturating_sub(2));
            (i, x - f64::from(i))
        };
        let [w, h] = self.size;
        let (x0, fx) = axis(uv.x, w);
        let (y0, fy) = axis(uv.y, h);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let bottom = self.texel(x0, y0).lerp(self.texel(x1, y0), fx);
        let top = self.texel(x0, y1).lerp(self.texel(x1, y1), fx);
        bottom.lerp(top, fy)
    }
}

/// The atmosphere of a scene on the CPU: the shader maths' twins and the reference integrators.
/// The tables that the scattering integrals read (optical depth, `Psi_ms`) are built on first use
/// and cached.
#[derive(Debug, Clone)]
pub struct AtmosphereModel {
    atmosphere: AtmosphereParams,
    optical_depth_table: OnceLock<Table>,
    multiscattering_table: OnceLock<Table>,
}

fn per_km(c: [f32; 3]) -> DVec3 {
    DVec3::from(c.map(|x| f64::from(x * M_PER_KM)))
}

fn km(metres: f32) -> f64 {
    f64::from(metres / M_PER_KM)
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

/// The integral over one segment of length dt of `source * exp(-extinction * s) ds` for a
/// constant medium (the energy-conserving integration of Hillaire 2015, "Physically Based and
/// Unified Volumetric Rendering in Frostbite"), and the segment's transmittance.
fn segment_integral(source: DVec3, extinction: DVec3, dt: f64) -> (DVec3, DVec3) {
    let segment_t = (-extinction * dt).exp();
    let channel = |s: f64, e: f64, t: f64| if e > MIN_EXTINCTION { (s - s * t) / e } else { s * dt };
    let integral = DVec3::new(
        channel(source.x, extinction.x, segment_t.x),
        channel(source.y, extinction.y, segment_t.y),
        channel(source.z, extinction.z, segment_t.z),
    );
    (integral, segment_t)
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
        assert_eq!(lut.size, MULTISCATTERING_LUT_SIZE, "size of a multiple-scattering LUT");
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
    fn horizon_cosine(&self, r: f64) -> f64 {
        let s = self.atmosphere.bottom_radius / r;
        -(1.0 - s * s).max(0.0).sqrt()
    }

    /// Transmittance LUT axes in [0, 1] for (r, mu): the distance to the top, remapped between its
    /// extremes at r, and the distance to the horizon (Bruneton 2017,
    /// `GetTransmittanceTextureUvFromRMu` without the texel-centre mapping).
    fn transmittance_unit(&self, r: f64, mu: f64) -> DVec2 {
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
    fn transmittance_from_unit(&self, x: DVec2) -> (f64, f64) {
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
    fn distance_to_top(&self, r: f64, mu: f64) -> f64 {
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
    fn distance_to_boundary(&self, origin: DVec3, dir: DVec3) -> (f64, bool) {
        let r = origin.length();
        let mu = origin.dot(dir) / r;
        if self.ray_intersects_ground(r, mu) {
            (self.distance_to_bottom(r, mu), true)
        } else {
            (self.distance_to_top(r, mu), false)
        }
    }

    // ---- Reference integrators ------------------------------------------------------------

    /// Optical depth along `dir` from `origin` over [0, t_max], midpoint rule with `steps` samples.
    fn optical_depth(&self, origin: DVec3, dir: DVec3, t_max: f64, steps: u32) -> DVec3 {
        let dt = t_max / f64::from(steps);
        let bottom = self.atmosphere.bottom_radius;
        let sum: DVec3 = (0..steps)
            .map(|k| self.medium_at((origin + dir * ((f64::from(k) + 0.5) * dt)).length() - bottom).extinction)
            .sum();
        sum * dt
    }

    /// Optical depth from radius r along zenith cosine mu to the top, ignoring the planet (as the
    /// transmittance LUT defines it; the air below the ground is ground-level air).
    fn optical_depth_to_top(&self, r: f64, mu: f64, steps: u32) -> DVec3 {
        let origin = DVec3::new(0.0, r, 0.0);
        self.optical_depth(origin, local_direction(mu, 0.0), self.distance_to_top(r, mu), steps)
    }

    /// Transmittance from radius r along zenith cosine mu to the top of the atmosphere, ignoring
    /// the planet (the quantity of the transmittance LUT, Hillaire 2020 §5.1), by direct
    /// integration with [`REFERENCE_OPTICAL_DEPTH_STEPS`] samples.
    pub fn transmittance_to_top(&self, r: f64, mu: f64) -> DVec3 {
        (-self.optical_depth_to_top(r, mu, REFERENCE_OPTICAL_DEPTH_STEPS)).exp()
    }

    /// Transmittance of the straight segment between two points, by direct integration.
    pub fn transmittance_between(&self, p0: DVec3, p1: DVec3) -> DVec3 {
        let d = p1 - p0;
        let len = d.length();
        if len == 0.0 {
            return DVec3::ONE;
        }
        (-self.optical_depth(p0, d / len, len, REFERENCE_OPTICAL_DEPTH_STEPS)).exp()
    }

    /// The cached optical depth to the top, in the transmittance LUT's parameterisation at
    /// [`OPTICAL_DEPTH_TABLE_SIZE`], for the view directions from the horizon up.
    fn optical_depth_table(&self) -> &Table {
        self.optical_depth_table.get_or_init(|| {
            let size = OPTICAL_DEPTH_TABLE_SIZE;
            Table::build(size, |uv| {
                let x = DVec2::new(texel_to_unit(uv.x, size[0]), texel_to_unit(uv.y, size[1]));
                let (r, mu) = self.transmittance_from_unit(x);
                self.optical_depth_to_top(r, mu, OPTICAL_DEPTH_TABLE_STEPS)
            })
        })
    }

    /// Transmittance to the top from the optical-depth table (mu at or above the horizon).
    fn tabulated_transmittance_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let x = self.transmittance_unit(self.clamp_radius(r), mu);
        let [w, h] = OPTICAL_DEPTH_TABLE_SIZE;
        let uv = DVec2::new(unit_to_texel(x.x, w), unit_to_texel(x.y, h));
        (-self.optical_depth_table().sample(uv)).exp()
    }

    /// Transmittance of sunlight reaching point p (WGSL `sun_transmittance`), from the cached
    /// optical-depth table.
    pub fn sun_transmittance(&self, p: DVec3, sun: DVec3) -> DVec3 {
        if self.planet_shadow(p, sun) == 0.0 {
            return DVec3::ZERO;
        }
        let r = p.length();
        self.tabulated_transmittance_to_top(r, p.dot(sun) / r)
    }

    /// The two integrands of `Psi_ms` along one ray from `origin` (Hillaire 2020 §5.5.2): single
    /// scattering with an isotropic phase function plus the sunlight the ground reflects at the
    /// ray's end (`l`, toward `L_2`), and the scattering transfer for unit radiance (`l_f`).
    fn multiscattering_ray(&self, origin: DVec3, dir: DVec3, sun: DVec3) -> (DVec3, DVec3) {
        let (t_max, hits_ground) = self.distance_to_boundary(origin, dir);
        let steps = REFERENCE_MULTISCATTERING_STEPS;
        let (mut l, mut l_f, mut throughput) = (DVec3::ZERO, DVec3::ZERO, DVec3::ONE);
        for k in 0..steps {
            let t0 = segment_boundary(k, steps, t_max);
            let t1 = segment_boundary(k + 1, steps, t_max);
            let p = origin + dir * (0.5 * (t0 + t1));
            let m = self.medium_at(p.length() - self.atmosphere.bottom_radius);
            let scattering = m.rayleigh_scattering + m.mie_scattering;
            let sun_t = self.sun_transmittance(p, sun);
            let (weight, segment_t) = segment_integral(DVec3::ONE, m.extinction, t1 - t0);
            l += throughput * scattering * sun_t * ISOTROPIC_PHASE * weight;
            l_f += throughput * scattering * weight;
            throughput *= segment_t;
        }
        if hits_ground {
            let normal = (origin + dir * t_max).normalize();
            let mu_g = normal.dot(sun);
            if mu_g > 0.0 {
                let sun_g = self.tabulated_transmittance_to_top(self.atmosphere.bottom_radius, mu_g);
                l += throughput * sun_g * mu_g * self.atmosphere.ground_albedo / PI;
            }
        }
        (l, l_f)
    }

    /// Multiple-scattering transfer `Psi_ms` at radius r for a sun of zenith cosine mu_s
    /// (Hillaire 2020 §5.5.2, eq. 10): the second-order radiance `L_2` and the transfer `f_ms`
    /// averaged over the sphere with the isotropic phase function, then `Psi_ms = L_2 / (1 - f_ms)`.
    /// The same method as `multiscattering_lut.wgsl`, with a finer direction grid whose cells do
    /// not straddle the horizon, and more segments per ray.
    pub fn multiscattering(&self, r: f64, mu_s: f64) -> DVec3 {
        let origin = DVec3::new(0.0, r, 0.0);
        let sun = local_direction(mu_s, 0.0);
        let mu_horizon = self.horizon_cosine(r);
        let (nz, na) = (REFERENCE_MULTISCATTERING_ZENITH_CELLS, REFERENCE_MULTISCATTERING_AZIMUTH_CELLS);
        let (mut l2, mut f_ms) = (DVec3::ZERO, DVec3::ZERO);
        let d_azimuth = PI / f64::from(na);
        // On each side of the horizon, mu = mu_horizon + span * x^2 with x in (0, 1): the cells
        // crowd toward the horizon, where the radiance of the grazing rays changes fastest.
        for span in [-1.0 - mu_horizon, 1.0 - mu_horizon] {
            for i in 0..nz {
                let x = (f64::from(i) + 0.5) / f64::from(nz);
                let mu = mu_horizon + span * x * x;
                // The cell's share of the sphere, |d mu / dx| dx d_azimuth / (4 pi); the half
                // turn of azimuth counts twice.
                let weight = 2.0 * (2.0 * span.abs() * x / f64::from(nz)) * d_azimuth / (4.0 * PI);
                for j in 0..na {
                    let dir = local_direction(mu, (f64::from(j) + 0.5) * d_azimuth);
                    let (l, l_f) = self.multiscattering_ray(origin, dir, sun);
                    l2 += l * weight;
                    f_ms += l_f * weight;
                }
            }
        }
        l2 / (DVec3::ONE - f_ms)
    }

    /// `Psi_ms` tabulated at the texel centres of the GPU's multiple-scattering LUT, with
    /// [`Self::multiscattering`] (built on first use, a few seconds, and cached) or as given to
    /// [`Self::with_multiscattering_lut`].
    pub fn multiscattering_lut(&self) -> &Table {
        self.multiscattering_table.get_or_init(|| {
            // Built first so the workers below do not wait on it one by one.
            self.optical_depth_table();
            Table::build(MULTISCATTERING_LUT_SIZE, |uv| {
                let (r, mu_s) = self.multiscattering_params(uv);
                self.multiscattering(r, mu_s)
            })
        })
    }

    /// `Psi_ms` sampled from [`Self::multiscattering_lut`] as the GPU samples its LUT (WGSL
    /// `multiscattering`).
    fn tabulated_multiscattering(&self, r: f64, mu_s: f64) -> DVec3 {
        self.multiscattering_lut().sample(self.multiscattering_uv(self.clamp_radius(r), mu_s))
    }

    /// In-scattered radiance along a ray from `origin` (inside the atmosphere) in unit direction
    /// `dir`, up to `t_limit` km, the ground or the top, whichever comes first: single scattering
    /// plus all higher orders through `Psi_ms` (Hillaire 2020 eq. 11), per unit sun illuminance.
    /// Twin of WGSL `integrate_scattered_luminance` (`steps` quadratically spaced segments, each
    /// integrated analytically for its constant medium), except that the ground is found in the
    /// stable `(r, mu)` form and the tables replace the LUTs. With the GPU's step count it
    /// reproduces the GPU's discretisation; the references use [`REFERENCE_SCATTERING_STEPS`].
    pub fn integrate_scattered_luminance(
        &self,
        origin: DVec3,
        dir: DVec3,
        sun: DVec3,
        steps: u32,
        t_limit: f64,
    ) -> Scattered {
        let (t_boundary, _) = self.distance_to_boundary(origin, dir);
        let t_max = t_boundary.min(t_limit);
        let cos_theta = dir.dot(sun);
        let phase_r = rayleigh_phase(cos_theta);
        let phase_m = mie_phase(cos_theta, self.atmosphere.mie_g);
        let mut result = Scattered { luminance: DVec3::ZERO, transmittance: DVec3::ONE };
        for k in 0..steps {
            let t0 = segment_boundary(k, steps, t_max);
            let t1 = segment_boundary(k + 1, steps, t_max);
            let p = origin + dir * (0.5 * (t0 + t1));
            let r = p.length();
            let m = self.medium_at(r - self.atmosphere.bottom_radius);
            let sun_t = self.sun_transmittance(p, sun);
            let psi_ms = self.tabulated_multiscattering(r, p.dot(sun) / r);
            let scattering = m.rayleigh_scattering + m.mie_scattering;
            let source = (m.rayleigh_scattering * phase_r + m.mie_scattering * phase_m) * sun_t + scattering * psi_ms;
            let (integral, segment_t) = segment_integral(source, m.extinction, t1 - t0);
            result.luminance += result.transmittance * integral;
            result.transmittance *= segment_t;
        }
        result
    }

    /// In-scattered radiance along a whole ray, to the ground or the top of the atmosphere (what
    /// the sky-view LUT stores), per unit sun illuminance.
    pub fn sky_radiance(&self, origin: DVec3, dir: DVec3, sun: DVec3) -> DVec3 {
        self.integrate_scattered_luminance(origin, dir, sun, REFERENCE_SCATTERING_STEPS, f64::INFINITY).luminance
    }

    /// Irradiance on a horizontal surface at radius r from the whole sky, for a sun of zenith
    /// cosine mu_s, per unit sun illuminance (what the irradiance LUT stores): E = integral of
    /// L cos(zenith) over the upper hemisphere, L the in-scattered radiance of
    /// [`Self::integrate_scattered_luminance`] with 256 segments, by the
    /// midpoint rule in zenith angle and azimuth.
    pub fn sky_irradiance(&self, r: f64, mu_s: f64) -> DVec3 {
        let origin = DVec3::new(0.0, r, 0.0);
        let sun = local_direction(mu_s, 0.0);
        let (nz, na) = (REFERENCE_IRRADIANCE_ZENITH_CELLS, REFERENCE_IRRADIANCE_AZIMUTH_CELLS);
        let (d_zenith, d_azimuth) = (0.5 * PI / f64::from(nz), PI / f64::from(na));
        let mut sum = DVec3::ZERO;
        for i in 0..nz {
            let zenith = (f64::from(i) + 0.5) * d_zenith;
            for j in 0..na {
                let dir = local_direction(zenith.cos(), (f64::from(j) + 0.5) * d_azimuth);
                let radiance =
                    self.integrate_scattered_luminance(origin, dir, sun, REFERENCE_IRRADIANCE_STEPS, f64::INFINITY);
                sum += radiance.luminance * zenith.cos() * zenith.sin();
            }
        }
        // The half turn of azimuth counts twice.
        2.0 * sum * d_zenith * d_azimuth
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance along a ray (origin o, unit direction d) to the sphere of radius `radius` around the
    /// planet centre: the nearest intersection ahead, or -1 if none; inside the sphere, the exit.
    /// The textbook form, kept as an independent check of the `(r, mu)` forms of Bruneton 2017 that
    /// the model uses (at `|o| = radius` exactly this one cannot tell a grazing exit from a hit).
    fn ray_sphere(o: DVec3, d: DVec3, radius: f64) -> f64 {
        let b = o.dot(d);
        let c = o.dot(o) - radius * radius;
        let disc = b * b - c;
        if disc < 0.0 {
            return -1.0;
        }
        let s = disc.sqrt();
        let (t0, t1) = (-b - s, -b + s);
        if t0 >= 0.0 {
            t0
        } else if t1 >= 0.0 {
            t1
        } else {
            -1.0
        }
    }

    fn model() -> AtmosphereModel {
        AtmosphereModel::new(&scene::Atmosphere::default(), &scene::Ground::default())
    }

    fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
        assert!((a - b).abs() <= tol * b.abs().max(1e-300), "{what}: {a} vs {b} (relative tolerance {tol})");
    }

    /// The value of WGSL `const NAME: type = value;` in common.wgsl, as its list of numbers.
    fn wgsl_const(name: &str) -> Vec<f64> {
        let src = include_str!("../../cumulus/src/atmosphere/common.wgsl");
        let prefix = format!("const {name}:");
        let line = src.lines().find(|l| l.starts_with(&prefix)).unwrap_or_else(|| panic!("common.wgsl has no {name}"));
        let code = line.split("//").next().unwrap();
        let value = code.split('=').nth(1).unwrap().trim().trim_end_matches(';');
        let inner = value.find('(').map_or(value, |open| &value[open + 1..value.rfind(')').unwrap()]);
        inner.split(',').map(|v| v.trim().trim_end_matches('u').parse().unwrap()).collect()
    }

    #[test]
    fn constants_match_common_wgsl() {
        let sizes: [(&str, &[u32]); 5] = [
            ("TRANSMITTANCE_LUT_SIZE", &TRANSMITTANCE_LUT_SIZE),
            ("MULTISCATTERING_LUT_SIZE", &MULTISCATTERING_LUT_SIZE),
            ("IRRADIANCE_LUT_SIZE", &IRRADIANCE_LUT_SIZE),
            ("SKY_VIEW_LUT_SIZE", &SKY_VIEW_LUT_SIZE),
            ("AERIAL_PERSPECTIVE_SIZE", &AERIAL_PERSPECTIVE_SIZE),
        ];
        let steps = [
            ("TRANSMITTANCE_STEPS", TRANSMITTANCE_STEPS),
            ("MULTISCATTERING_STEPS", MULTISCATTERING_STEPS),
            ("MULTISCATTERING_ZENITH_BANDS", MULTISCATTERING_ZENITH_BANDS),
            ("MULTISCATTERING_AZIMUTHS", MULTISCATTERING_AZIMUTHS),
            ("SKY_VIEW_STEPS", SKY_VIEW_STEPS),
            ("IRRADIANCE_STEPS", IRRADIANCE_STEPS),
            ("IRRADIANCE_ZENITH_BANDS", IRRADIANCE_ZENITH_BANDS),
            ("IRRADIANCE_AZIMUTHS", IRRADIANCE_AZIMUTHS),
            ("AERIAL_PERSPECTIVE_STEPS_PER_SLICE", AERIAL_PERSPECTIVE_STEPS_PER_SLICE),
        ];
        for (name, size) in sizes {
            let rust: Vec<f64> = size.iter().map(|&n| f64::from(n)).collect();
            assert_eq!(wgsl_const(name), rust, "{name}");
        }
        for (name, n) in steps {
            assert_eq!(wgsl_const(name), vec![f64::from(n)], "{name}");
        }
        assert_eq!(wgsl_const("AERIAL_PERSPECTIVE_MAX_KM"), vec![AERIAL_PERSPECTIVE_MAX_KM]);
    }

    #[test]
    fn parameters_are_in_kilometres() {
        let a = *model().params();
        assert_close(a.bottom_radius, 6360.0, 1e-9, "bottom radius");
        assert_close(a.top_radius, 6460.0, 1e-9, "top radius");
        assert_close(a.rayleigh_scattering.z, 33.1e-3, 1e-6, "rayleigh blue");
        assert_close(a.mie_extinction.x, 8.396e-3, 1e-6, "mie extinction = scattering + absorption");
        assert_close(a.ozone_center, 25.0, 1e-9, "ozone centre");
    }

    #[test]
    fn texel_mapping_round_trips() {
        for n in [2, 8, 32, 256] {
            for x in [0.0, 0.1, 0.5, 0.99, 1.0] {
                assert_close(texel_to_unit(unit_to_texel(x, n), n), x, 1e-12, "texel round trip");
            }
        }
        assert_close(unit_to_texel(0.0, 64), 0.5 / 64.0, 1e-12, "first texel centre");
        assert_close(unit_to_texel(1.0, 64), 63.5 / 64.0, 1e-12, "last texel centre");
    }

    #[test]
    fn lut_parameterisations_round_trip() {
        let m = model();
        let a = *m.params();
        for h in [0.0, 0.3, 1.0, 5.0, 20.0, 60.0, 99.9] {
            let r = a.bottom_radius + h;
            let mu_h = m.horizon_cosine(r);
            // Transmittance: from the horizon up (below it the mapping clamps).
            for f in [0.0, 1e-4, 0.01, 0.1, 0.5, 0.9, 1.0] {
                let mu = mu_h + f * (1.0 - mu_h);
                let (r2, mu2) = m.transmittance_params(m.transmittance_uv(r, mu));
                assert!((r2 - r).abs() < 1e-9, "transmittance r: {r2} vs {r}");
                assert!((mu2 - mu).abs() < 1e-9, "transmittance mu at h={h}: {mu2} vs {mu}");
            }
            for mu_s in [-1.0, -0.3, 0.0, 0.2, 0.9, 1.0] {
                let (r2, mu2) = m.multiscattering_params(m.multiscattering_uv(r, mu_s));
                assert!((r2 - r).abs() < 1e-9 && (mu2 - mu_s).abs() < 1e-12, "multiscattering ({r}, {mu_s})");
                let (r3, mu3) = m.irradiance_params(m.irradiance_uv(r, mu_s));
                assert!((r3 - r).abs() < 1e-9 && (mu3 - mu_s).abs() < 1e-12, "irradiance ({r}, {mu_s})");
            }
            // Sky view: above and below the horizon, any azimuth.
            for mu in [-1.0, -0.5, mu_h - 1e-3, mu_h + 1e-3, 0.3, 0.99] {
                for azimuth in [0.0, 0.1, 1.0, 3.0, PI] {
                    let uv = m.sky_view_uv(r, mu, azimuth);
                    let (mu2, az2) = m.sky_view_params(uv, r);
                    assert!((mu2 - mu).abs() < 1e-9, "sky view mu at h={h}: {mu2} vs {mu}");
                    assert!((az2 - azimuth).abs() < 1e-9, "sky view azimuth: {az2} vs {azimuth}");
                }
            }
        }
        // The horizon sits on the sky-view LUT's middle line and on the transmittance LUT's last
        // column.
        let r = a.bottom_radius + 1.0;
        // (acos near the horizon and the square root of the mapping leave ~1e-8.)
        assert_close(m.sky_view_uv(r, m.horizon_cosine(r), 0.0).y, 0.5, 1e-6, "sky-view horizon");
        let last = 1.0 - 0.5 / f64::from(TRANSMITTANCE_LUT_SIZE[0]);
        assert_close(m.transmittance_uv(r, m.horizon_cosine(r)).x, last, 1e-9, "transmittance horizon");
        assert_close(m.transmittance_uv(r, 1.0).x, 0.5 / f64::from(TRANSMITTANCE_LUT_SIZE[0]), 1e-9, "zenith");
    }

    #[test]
    fn ray_sphere_distances() {
        let up = DVec3::Y;
        // From inside: the exit.
        assert_close(ray_sphere(DVec3::new(0.0, 6360.0, 0.0), up, 6460.0), 100.0, 1e-12, "inside, up");
        assert_close(ray_sphere(DVec3::new(0.0, 6360.0, 0.0), -up, 6460.0), 12820.0, 1e-12, "inside, down");
        // From outside: the nearest hit ahead, or none.
        assert_close(ray_sphere(DVec3::new(0.0, 7000.0, 0.0), -up, 6460.0), 540.0, 1e-12, "outside, toward");
        assert_eq!(ray_sphere(DVec3::new(0.0, 7000.0, 0.0), up, 6460.0), -1.0, "outside, away");
        assert_eq!(ray_sphere(DVec3::new(0.0, 7000.0, 0.0), DVec3::X, 6460.0), -1.0, "outside, miss");
        // A tangent-ish chord: the horizontal ray from the ground to the top.
        let t = ray_sphere(DVec3::new(0.0, 6360.0, 0.0), DVec3::X, 6460.0);
        assert_close(t, (6460.0f64.powi(2) - 6360.0f64.powi(2)).sqrt(), 1e-12, "horizontal chord");
        // The stable forms agree where ray_sphere is well conditioned.
        let m = model();
        let (o, d) = (DVec3::new(0.0, 6361.0, 0.0), local_direction(-0.3, 0.7));
        let (t_ground, hits) = m.distance_to_boundary(o, d);
        assert!(hits);
        assert_close(t_ground, ray_sphere(o, d, 6360.0), 1e-9, "ground distance");
        let d_up = local_direction(0.3, 0.7);
        assert_close(m.distance_to_boundary(o, d_up).0, ray_sphere(o, d_up, 6460.0), 1e-9, "top distance");
    }

    /// Integral over the sphere of a phase function of cos(theta), midpoint rule in cos(theta).
    fn sphere_integral(p: impl Fn(f64) -> f64) -> f64 {
        let n = 200_000;
        (0..n).map(|i| p(-1.0 + (f64::from(i) + 0.5) * 2.0 / f64::from(n))).sum::<f64>() * 2.0 / f64::from(n) * 2.0 * PI
    }

    #[test]
    fn phase_functions_are_normalised() {
        assert_close(sphere_integral(rayleigh_phase), 1.0, 1e-9, "rayleigh");
        for g in [0.0, 0.3, 0.8, -0.5] {
            assert_close(sphere_integral(|c| mie_phase(c, g)), 1.0, 1e-6, &format!("cornette-shanks g={g}"));
        }
        // Cornette-Shanks with g = 0 is the Rayleigh phase function.
        assert_close(mie_phase(0.4, 0.0), rayleigh_phase(0.4), 1e-12, "g = 0");
    }

    /// Vertical optical depth from altitude h0 to the top, in closed form: for a vertical ray the
    /// distance is the altitude, so the spherical ray is the flat-earth one. Exponential layers
    /// give beta * H * (exp(-h0/H) - exp(-top/H)); the ozone tent is integrated piecewise.
    fn vertical_optical_depth(a: &AtmosphereParams, h0: f64) -> DVec3 {
        let top = a.top_radius - a.bottom_radius;
        let exponential = |h: f64| h * ((-h0 / h).exp() - (-top / h).exp());
        // Integral of the tent max(0, 1 - |x - c| / w) from x = h0 to x = top (top beyond c + w).
        let (c, w) = (a.ozone_center, a.ozone_half_width);
        let tent_above = |x: f64| -> f64 {
            let x = x.clamp(c - w, c + w);
            if x <= c { w - (x - (c - w)).powi(2) / (2.0 * w) } else { (c + w - x).powi(2) / (2.0 * w) }
        };
        a.rayleigh_scattering * exponential(a.rayleigh_scale_height)
            + a.mie_extinction * exponential(a.mie_scale_height)
            + a.ozone_absorption * tent_above(h0)
    }

    #[test]
    fn vertical_transmittance_matches_closed_form() {
        let m = model();
        let a = *m.params();
        for h0 in [0.0, 1.0, 12.0, 30.0, 60.0] {
            let expected = (-vertical_optical_depth(&a, h0)).exp();
            let got = m.transmittance_to_top(a.bottom_radius + h0, 1.0);
            for i in 0..3 {
                assert_close(got[i], expected[i], 1e-6, &format!("vertical transmittance from {h0} km, channel {i}"));
            }
            // Straight up, the segment to the top is the same integral.
            let p0 = DVec3::new(0.0, a.bottom_radius + h0, 0.0);
            let between = m.transmittance_between(p0, DVec3::new(0.0, a.top_radius, 0.0));
            assert_close(between.z, expected.z, 1e-6, "transmittance_between, vertical");
        }
    }

    #[test]
    fn grazing_optical_depth_is_converged() {
        let m = model();
        let a = *m.params();
        // The horizon ray from the ground (the longest, densest one) and one just above it.
        for (h, mu) in [(0.0, 0.0), (0.0, 0.01), (5.0, m.horizon_cosine(a.bottom_radius + 5.0))] {
            let r = a.bottom_radius + h;
            let fine = m.optical_depth_to_top(r, mu, 4 * REFERENCE_OPTICAL_DEPTH_STEPS);
            let reference = m.optical_depth_to_top(r, mu, REFERENCE_OPTICAL_DEPTH_STEPS);
            assert!(
                (fine - reference).abs().max_element() < 1e-6,
                "optical depth ({h} km, {mu}): {reference} vs {fine}"
            );
        }
    }

    #[test]
    fn optical_depth_table_matches_direct_integration() {
        let m = model();
        let a = *m.params();
        let mut worst: f64 = 0.0;
        // Between the table's texels (at odd fractions of the axes), from the horizon up.
        for i in 0..40 {
            let h = 100.0 * (f64::from(i) + 0.37) / 40.0;
            let r = a.bottom_radius + h;
            let mu_h = m.horizon_cosine(r);
            for j in 0..40 {
                let f = ((f64::from(j) + 0.61) / 40.0).powi(3);
                let mu = mu_h + f * (1.0 - mu_h);
                let direct = m.transmittance_to_top(r, mu);
                let table = m.tabulated_transmittance_to_top(r, mu);
                worst = worst.max((table - direct).abs().max_element());
            }
        }
        eprintln!("optical-depth table: worst transmittance error {worst:.2e}");
        assert!(worst < 1e-3, "optical-depth table error {worst}");
    }

    #[test]
    fn planet_shadow_follows_the_horizon() {
        let m = model();
        let p = DVec3::new(0.0, 6370.0, 0.0);
        let mu_h = m.horizon_cosine(6370.0);
        assert_eq!(m.planet_shadow(p, local_direction(mu_h + 1e-6, 0.0)), 1.0);
        assert_eq!(m.planet_shadow(p, local_direction(mu_h - 1e-6, 0.0)), 0.0);
        // On the ground the horizon is the horizontal.
        let g = DVec3::new(0.0, 6360.0, 0.0);
        assert_eq!(m.planet_shadow(g, local_direction(1e-9, 0.0)), 1.0);
        assert_eq!(m.planet_shadow(g, local_direction(-1e-9, 0.0)), 0.0);
    }

    #[test]
    fn table_samples_like_a_linear_texture() {
        let t = Table { size: [2, 2], texels: vec![DVec3::ZERO, DVec3::ONE, DVec3::splat(2.0), DVec3::splat(3.0)] };
        assert_eq!(t.sample(DVec2::new(0.25, 0.25)), DVec3::ZERO, "texel centre");
        assert_eq!(t.sample(DVec2::new(0.5, 0.25)), DVec3::splat(0.5), "between centres");
        assert_eq!(t.sample(DVec2::new(0.0, 1.0)), DVec3::splat(2.0), "clamped to the edge");
        assert_eq!(t.sample(DVec2::new(0.5, 0.5)), DVec3::splat(1.5), "centre of four");
    }
}

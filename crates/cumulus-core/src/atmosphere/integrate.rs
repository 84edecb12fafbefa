//! The reference integrators of [`AtmosphereModel`]: transmittance, `Psi_ms`, sky radiance and
//! irradiance, by direct integration with many more samples than the GPU passes take.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use super::{
    AtmosphereModel, MULTISCATTERING_LUT_SIZE, Scattered, Table, local_direction, mie_phase, rayleigh_phase,
    segment_boundary, texel_to_unit, unit_to_texel,
};

// Sample counts of the reference integrators (chosen by convergence: doubling each changes the
// result by less than the figure quoted).

/// Midpoint samples of the reference optical depth along one ray. The integrand is smooth but for
/// the ozone tent's corners (O(dt^2) each), so 4096 samples give the transmittance to 1e-6.
pub const REFERENCE_OPTICAL_DEPTH_STEPS: u32 = 4096;
/// Resolution of the cached optical-depth table from which the scattering integrals take the
/// sun's transmittance: the transmittance LUT's parameterisation at 4x its resolution per axis.
/// Interpolated in optical depth, its transmittance is within 1e-3 of direct integration (tested
/// in `tests.rs`; 6e-4 at worst, for grazing rays whose lowest point sits near a corner of the
/// ozone tent, where the optical depth is not smooth in (r, mu)).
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

/// Phase function of isotropic scattering, 1 / (4 pi) per steradian.
const ISOTROPIC_PHASE: f64 = 1.0 / (4.0 * PI);
/// Extinction below which a segment is integrated as if transparent (as in the WGSL).
const MIN_EXTINCTION: f64 = 1e-9;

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
    pub(super) fn optical_depth_to_top(&self, r: f64, mu: f64, steps: u32) -> DVec3 {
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
    pub(super) fn tabulated_transmittance_to_top(&self, r: f64, mu: f64) -> DVec3 {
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
    pub fn tabulated_multiscattering(&self, r: f64, mu_s: f64) -> DVec3 {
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

//! What lights and surrounds the clouds in the path tracer: the sun (a directional light dimmed
//! by the air), the sky's radiance, a Lambertian ground sphere, and the air between the camera
//! and what it sees (aerial perspective). With the scene's atmosphere these come from the CPU
//! atmosphere model (`cumulus_core::atmosphere`, Hillaire 2020), which the renderer's LUTs twin.
//!
//! The air is a participating medium only along the camera ray and in the sun's path; between
//! scattering events inside and below the cloud layer it is taken as clear (a few km of air,
//! against the clouds' extinction of 1/14 m). Along the camera ray the air's in-scatter is the
//! clear sky's ([`AirPath`]); the tracer's `AirLight::Clouds` corrects it below the clouds' top
//! with their shadows and their light, from the air's coefficients at a point ([`AirPoint`]).

use cumulus_core::Scene;
use cumulus_core::atmosphere::{AtmosphereModel, mie_phase, rayleigh_phase};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// Segments of the air integrals (the renderer's aerial-perspective march uses as many).
const AIR_STEPS: u32 = 32;
/// Segments of the sky's integrals along whole rays (quadratically spaced; `sky_radiance` takes
/// 1024, eight times slower, for the sky that only lights the clouds and fills the background).
const SKY_STEPS: u32 = 128;
/// Distances per camera ray at which the aerial perspective is tabulated.
const AIR_CHECKPOINTS: usize = 32;
/// Farthest the aerial perspective is tabulated, km (beyond, the last value holds).
const AIR_MAX_KM: f64 = 300.0;
/// Sky table resolution: zenith angles (0..π) × azimuths.
const SKY_TABLE_SIZE: [usize; 2] = [48, 96];

/// The sky's radiance (cd/m² per channel) seen from inside the cloud layer.
pub enum Sky {
    Black,
    /// The same radiance from every direction (the "furnace" test's light).
    Uniform(DVec3),
    /// The atmosphere's in-scattered radiance, tabulated over directions at a few altitudes.
    Atmosphere(SkyTable),
}

/// Sky radiance over directions (world frame, y up) at a few altitudes above the camera's
/// ground point, interpolated linearly between them.
pub struct SkyTable {
    altitudes_m: Vec<f64>,
    /// Per altitude: zenith-major grid of radiance.
    grids: Vec<Vec<DVec3>>,
}

impl SkyTable {
    fn new(model: &AtmosphereModel, toward_sun: DVec3, illuminance: f64, altitudes_m: Vec<f64>) -> Self {
        use rayon::prelude::*;
        let [nz, na] = SKY_TABLE_SIZE;
        let bottom = model.params().bottom_radius;
        let grids = altitudes_m
            .iter()
            .map(|&h| {
                let origin = DVec3::new(0.0, bottom + h / 1000.0, 0.0);
                (0..nz * na)
                    .into_par_iter()
                    .map(|k| {
                        let dir = grid_direction(k / na, k % na);
                        model.integrate_scattered_luminance(origin, dir, toward_sun, SKY_STEPS, f64::INFINITY).luminance
                            * illuminance
                    })
                    .collect()
            })
            .collect();
        Self { altitudes_m, grids }
    }

    fn grid_sample(&self, grid: &[DVec3], dir: DVec3) -> DVec3 {
        let [nz, na] = SKY_TABLE_SIZE;
        let zenith = dir.y.clamp(-1.0, 1.0).acos() / PI * nz as f64 - 0.5;
        let azimuth = dir.z.atan2(dir.x).rem_euclid(2.0 * PI) / (2.0 * PI) * na as f64 - 0.5;
        let (z0, fz) = (zenith.floor(), zenith - zenith.floor());
        let (a0, fa) = (azimuth.floor(), azimuth - azimuth.floor());
        let at = |z: f64, a: f64| {
            let zi = (z as i64).clamp(0, nz as i64 - 1) as usize;
            let ai = (a as i64).rem_euclid(na as i64) as usize;
            grid[zi * na + ai]
        };
        let row = |z: f64| at(z, a0).lerp(at(z, a0 + 1.0), fa);
        row(z0).lerp(row(z0 + 1.0), fz)
    }

    fn sample(&self, altitude_m: f64, dir: DVec3) -> DVec3 {
        let h = &self.altitudes_m;
        let k = h.iter().position(|&a| a > altitude_m).unwrap_or(h.len());
        if k == 0 {
            return self.grid_sample(&self.grids[0], dir);
        }
        if k == h.len() {
            return self.grid_sample(&self.grids[k - 1], dir);
        }
        let w = (altitude_m - h[k - 1]) / (h[k] - h[k - 1]);
        self.grid_sample(&self.grids[k - 1], dir).lerp(self.grid_sample(&self.grids[k], dir), w)
    }
}

/// The direction at the centre of sky-table cell (zenith row, azimuth column).
fn grid_direction(row: usize, column: usize) -> DVec3 {
    let [nz, na] = SKY_TABLE_SIZE;
    let zenith = (row as f64 + 0.5) / nz as f64 * PI;
    let azimuth = (column as f64 + 0.5) / na as f64 * 2.0 * PI;
    DVec3::new(zenith.sin() * azimuth.cos(), zenith.cos(), zenith.sin() * azimuth.sin())
}

/// Aerial perspective along one camera ray: in-scattered radiance and transmittance of the air
/// from the camera to distance t, tabulated and interpolated linearly in t.
pub struct AirPath {
    t_m: Vec<f64>,
    inscatter: Vec<DVec3>,
    transmittance: Vec<DVec3>,
}

impl AirPath {
    /// No air: nothing added, nothing lost.
    #[must_use]
    pub fn clear() -> Self {
        Self { t_m: vec![0.0], inscatter: vec![DVec3::ZERO], transmittance: vec![DVec3::ONE] }
    }

    /// `radiance` arriving from distance `t_m` as seen through the air: T(t)·L + S(t).
    #[must_use]
    pub fn apply(&self, t_m: f64, radiance: DVec3) -> DVec3 {
        let (s, tr) = self.at(t_m);
        tr * radiance + s
    }

    /// The air's transmittance from the camera to distance `t_m`.
    #[must_use]
    pub fn transmittance_at(&self, t_m: f64) -> DVec3 {
        self.at(t_m).1
    }

    /// In-scatter and transmittance to distance `t_m`, interpolated between the checkpoints.
    fn at(&self, t_m: f64) -> (DVec3, DVec3) {
        let k = self.t_m.partition_point(|&t| t <= t_m);
        if k == 0 {
            (self.inscatter[0], self.transmittance[0])
        } else if k == self.t_m.len() {
            (self.inscatter[k - 1], self.transmittance[k - 1])
        } else {
            let w = (t_m - self.t_m[k - 1]) / (self.t_m[k] - self.t_m[k - 1]);
            (self.inscatter[k - 1].lerp(self.inscatter[k], w), self.transmittance[k - 1].lerp(self.transmittance[k], w))
        }
    }
}

/// The air of the scene: the atmosphere model and how world metres map onto it.
pub struct Air {
    model: AtmosphereModel,
    /// Highest altitude any cloud reaches, m: above it no point of the air is in a cloud's
    /// shadow (the sun is above the horizon wherever it lights the air).
    cloud_top_m: f64,
}

impl Air {
    fn km(&self, x: Vec3) -> DVec3 {
        DVec3::new(f64::from(x.x), f64::from(x.y), f64::from(x.z)) / 1000.0
            + DVec3::new(0.0, self.model.params().bottom_radius, 0.0)
    }
}

/// The air at one point of a camera ray, per metre of the ray (the medium's coefficients are per
/// km).
pub struct AirPoint<'a> {
    env: &'a Environment,
    air: &'a Air,
    /// Planet-centred position, km.
    p: DVec3,
    rayleigh: DVec3,
    mie: DVec3,
}

impl AirPoint<'_> {
    /// Scattering coefficient times phase function (per m and steradian) for light arriving
    /// from direction `from` scattered toward a camera looking along `dir`.
    #[must_use]
    pub fn scattering(&self, dir: Vec3, from: Vec3) -> DVec3 {
        let cos_theta = f64::from(dir.dot(from));
        (self.rayleigh * rayleigh_phase(cos_theta) + self.mie * mie_phase(cos_theta, self.air.model.params().mie_g))
            / 1000.0
    }

    /// The sunlight (before the clouds) this air scatters once toward a camera looking along
    /// `dir` (cd/m² per channel per m): the clear sky's single-scattering source.
    #[must_use]
    pub fn sun_scattering(&self, dir: Vec3) -> DVec3 {
        let sun = self.env.toward_sun;
        self.scattering(dir, sun) * self.air.model.sun_transmittance(self.p, sun.as_dvec3()) * self.env.sun_illuminance
    }

    /// The clear sky's source of light scattered more than once in the air (Hillaire 2020's
    /// `σ_s Ψ_ms`, isotropic; cd/m² per channel per m), which the sky and aerial perspective hold.
    #[must_use]
    pub fn multiple_scattering(&self) -> DVec3 {
        let r = self.p.length();
        let psi = self.air.model.tabulated_multiscattering(r, self.p.dot(self.env.toward_sun.as_dvec3()) / r);
        (self.rayleigh + self.mie) * psi * self.env.sun_illuminance / 1000.0
    }
}

/// Everything outside the clouds.
pub struct Environment {
    /// Unit vector toward the sun.
    pub toward_sun: Vec3,
    /// Sun illuminance at the top of the atmosphere (lux per channel), on a surface facing it.
    pub sun_illuminance: DVec3,
    pub sky: Sky,
    /// Lambertian albedo of the ground sphere; `None`: no ground.
    pub ground_albedo: Option<DVec3>,
    /// Radius of the ground sphere, m, centred at (0, −R, 0) so that the world origin is on it.
    pub planet_radius_m: f64,
    pub air: Option<Air>,
}

impl Environment {
    /// The scene's sun, sky, ground and air. The sky is tabulated at the ground, the cloud base
    /// and the cloud top, and interpolated between them.
    #[must_use]
    pub fn from_scene(scene: &Scene) -> Self {
        let model = AtmosphereModel::new(&scene.atmosphere, &scene.ground);
        let toward_sun = scene.sun.direction();
        let e = f64::from(scene.sun.illuminance_lux);
        let c = &scene.clouds;
        let altitudes = vec![0.0, f64::from(c.altitude_m), f64::from(c.altitude_m + c.thickness_m)];
        let sky = Sky::Atmosphere(SkyTable::new(&model, toward_sun.as_dvec3(), e, altitudes));
        Self {
            toward_sun,
            sun_illuminance: DVec3::splat(e),
            sky,
            ground_albedo: Some(DVec3::from_array(scene.ground.albedo.map(f64::from))),
            planet_radius_m: f64::from(scene.atmosphere.planet_radius_m),
            air: Some(Air { model, cloud_top_m: f64::from(c.altitude_m + c.thickness_m) }),
        }
    }

    /// Raises the altitude below which the air may lie in a cloud's shadow to `top_m` (the
    /// highest point of the field's particles) where that is above the layer's top.
    pub fn include_cloud_top(&mut self, top_m: f64) {
        if let Some(air) = &mut self.air {
            air.cloud_top_m = air.cloud_top_m.max(top_m);
        }
    }

    /// The air at `x` as a scatterer; `None` without air.
    #[must_use]
    pub fn air_at(&self, x: Vec3) -> Option<AirPoint<'_>> {
        let air = self.air.as_ref()?;
        let p = air.km(x);
        let m = air.model.medium_at(p.length() - air.model.params().bottom_radius);
        Some(AirPoint { env: self, air, p, rayleigh: m.rayleigh_scattering, mie: m.mie_scattering })
    }

    /// The part of the camera ray from `eye` along unit `dir`, up to `end_m`, that lies below
    /// the clouds' top (where the air may be in their shadow), as distances in m; `None` if it
    /// has none or there is no air.
    #[must_use]
    pub fn shadowable_span(&self, eye: Vec3, dir: Vec3, end_m: f64) -> Option<(f64, f64)> {
        let air = self.air.as_ref()?;
        let o = eye.as_dvec3() + DVec3::new(0.0, self.planet_radius_m, 0.0);
        let d = dir.as_dvec3();
        let (t0, t1) = ray_sphere(o, d, self.planet_radius_m + air.cloud_top_m)?;
        let (t0, t1) = (t0.max(0.0), t1.min(end_m).min(AIR_MAX_KM * 1000.0));
        (t1 > t0).then_some((t0, t1))
    }

    /// Sunlight arriving at `x` (lux per channel) before the clouds: the air's transmittance
    /// and the planet's shadow.
    #[must_use]
    pub fn sun_at(&self, x: Vec3) -> DVec3 {
        match &self.air {
            Some(air) => self.sun_illuminance * air.model.sun_transmittance(air.km(x), self.toward_sun.as_dvec3()),
            None => self.sun_illuminance,
        }
    }

    /// Sky radiance arriving at altitude `altitude_m` from direction `dir` (not the sun).
    #[must_use]
    pub fn sky(&self, altitude_m: f64, dir: Vec3) -> DVec3 {
        match &self.sky {
            Sky::Black => DVec3::ZERO,
            Sky::Uniform(l) => *l,
            Sky::Atmosphere(table) => table.sample(altitude_m, dir.as_dvec3()),
        }
    }

    /// Distance from `origin` along unit `dir` to the ground sphere, if the ray reaches it.
    #[must_use]
    pub fn ground_distance(&self, origin: Vec3, dir: Vec3) -> Option<f64> {
        self.ground_albedo?;
        let o = origin.as_dvec3() + DVec3::new(0.0, self.planet_radius_m, 0.0);
        let d = dir.as_dvec3();
        let (t0, t1) = ray_sphere(o, d, self.planet_radius_m)?;
        let t = if t0 > 0.0 { t0 } else { t1 };
        (t > 0.0).then_some(t)
    }

    /// The ground's outward normal at world point `x` on it.
    #[must_use]
    pub fn ground_normal(&self, x: Vec3) -> Vec3 {
        (x.as_dvec3() + DVec3::new(0.0, self.planet_radius_m, 0.0)).normalize().as_vec3()
    }

    /// Altitude of `x` above the ground sphere, m.
    #[must_use]
    pub fn altitude(&self, x: Vec3) -> f64 {
        (x.as_dvec3() + DVec3::new(0.0, self.planet_radius_m, 0.0)).length() - self.planet_radius_m
    }

    /// The air along a camera ray from `eye` in direction `dir`; clear without air.
    #[must_use]
    pub fn air_path(&self, eye: Vec3, dir: Vec3) -> AirPath {
        let Some(air) = &self.air else { return AirPath::clear() };
        let origin = air.km(eye);
        let d = dir.as_dvec3();
        let sun = self.toward_sun.as_dvec3();
        let n = AIR_CHECKPOINTS;
        let mut path = AirPath {
            t_m: Vec::with_capacity(n + 1),
            inscatter: Vec::with_capacity(n + 1),
            transmittance: Vec::with_capacity(n + 1),
        };
        for k in 0..=n {
            // Quadratic spacing: the clouds are mostly near.
            let t_km = AIR_MAX_KM * (k as f64 / n as f64).powi(2);
            let s = air.model.integrate_scattered_luminance(origin, d, sun, AIR_STEPS, t_km.max(1e-6));
            path.t_m.push(t_km * 1000.0);
            path.inscatter.push(s.luminance * self.sun_illuminance);
            path.transmittance.push(s.transmittance);
        }
        path
    }

    /// The sun disk seen from `eye` along `dir` (cd/m² per channel): its limb-darkened radiance
    /// dimmed by the air to the top; zero off the disk.
    #[must_use]
    pub fn sun_disk(&self, eye: Vec3, dir: Vec3) -> DVec3 {
        let disk = cumulus_core::atmosphere::sun_disk(f64::from(dir.dot(self.toward_sun)));
        if disk == 0.0 {
            return DVec3::ZERO;
        }
        let air = match &self.air {
            Some(air) => {
                let p = air.km(eye);
                let r = p.length();
                air.model.transmittance_to_top(r, p.dot(dir.as_dvec3()) / r)
            }
            None => DVec3::ONE,
        };
        self.sun_illuminance * air * disk
    }

    /// What a camera ray that meets neither clouds nor ground sees: the sky through the whole
    /// atmosphere (the sun disk apart: [`Self::sun_disk`]).
    #[must_use]
    pub fn sky_from_camera(&self, eye: Vec3, dir: Vec3) -> DVec3 {
        match &self.air {
            Some(air) => {
                let s = air.model.integrate_scattered_luminance(
                    air.km(eye),
                    dir.as_dvec3(),
                    self.toward_sun.as_dvec3(),
                    SKY_STEPS,
                    f64::INFINITY,
                );
                s.luminance * self.sun_illuminance
            }
            None => self.sky(self.altitude(eye), dir),
        }
    }
}

/// Where the line `o + t d` (unit `d`, `o` relative to the sphere's centre) crosses the sphere of
/// `radius`: the distances `(near, far)`, negative behind `o`, or `None` when it misses. Both
/// roots of `t² + 2bt + c = 0` without cancellation: `c = |o|² − R²` as `(|o| − R)(|o| + R)`
/// keeps the height's precision a few metres above a 6,360 km sphere, and the smaller root in
/// magnitude comes from `c / q` (the product of the roots), not from a difference of near-equal
/// terms.
fn ray_sphere(o: DVec3, d: DVec3, radius: f64) -> Option<(f64, f64)> {
    let b = o.dot(d);
    let c = (o.length() - radius) * (o.length() + radius);
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    if b > 0.0 {
        let near = -b - root;
        Some((near, c / near))
    } else {
        let far = -b + root;
        Some((if far > 0.0 { c / far } else { 0.0 }, far))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 6_360_000.0;

    #[test]
    fn a_ray_down_from_a_few_metres_meets_the_ground_at_that_height() {
        let o = DVec3::new(0.0, R + 3.0, 0.0);
        let (near, far) = ray_sphere(o, DVec3::NEG_Y, R).unwrap();
        assert!((near - 3.0).abs() < 1e-6, "near {near}");
        assert!((far - (2.0 * R + 3.0)).abs() < 1e-3, "far {far}");
        // Looking up, both crossings lie behind the eye.
        let (near, far) = ray_sphere(o, DVec3::Y, R).unwrap();
        assert!(near < 0.0 && far < 0.0 && (far + 3.0).abs() < 1e-6, "{near} {far}");
    }

    #[test]
    fn from_inside_the_sphere_the_far_crossing_is_ahead_and_the_near_behind() {
        let o = DVec3::new(0.0, R - 1_000.0, 0.0);
        for d in [DVec3::Y, DVec3::NEG_Y, DVec3::X, DVec3::new(0.6, 0.8, 0.0)] {
            let (near, far) = ray_sphere(o, d, R).unwrap();
            assert!(near < 0.0 && far > 0.0, "{d}: {near} {far}");
            for t in [near, far] {
                assert!(((o + t * d).length() - R).abs() < 1e-3, "{d}: {t}");
            }
        }
        let (_, far) = ray_sphere(o, DVec3::Y, R).unwrap();
        assert!((far - 1_000.0).abs() < 1e-6, "far {far}");
    }

    #[test]
    fn a_ray_that_passes_above_the_sphere_misses_it() {
        let o = DVec3::new(0.0, R + 100.0, 0.0);
        assert_eq!(ray_sphere(o, DVec3::X, R), None);
        // Slightly downward, it grazes the sphere twice, both crossings ahead.
        let d = DVec3::new(1.0, -0.01, 0.0).normalize();
        let (near, far) = ray_sphere(o, d, R).unwrap();
        assert!(0.0 < near && near < far, "{near} {far}");
    }
}

//! The cloud medium of the path tracer: the summed density field of a particle set, exactly the
//! field the renderer's particles stand for (`cumulus_core::field::density`): each particle adds
//! the reference particle's density (noise included) times its density and morph weight, and the
//! layer's extinction scales the sum. No voxels, no approximation.
//!
//! A ray is cut into intervals over which the set of particles it is inside does not change
//! (the sorted entry and exit distances of the ellipsoids it crosses). Over such an interval the
//! sum of the particles' peak densities bounds the extinction: a tight piecewise-constant
//! majorant for delta and ratio tracking, and the extinction is evaluated from the interval's
//! particles alone.

use crate::bvh::{Aabb, Bvh};
use cumulus_core::field::Particle;
use cumulus_core::noise::NoiseVolume;
use cumulus_core::particle;
use cumulus_core::scene::DensityModel;
use glam::{Mat3, Quat, Vec3};

/// The density of one particle in its unit-sphere space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// One of the reference particle's models (what the renderer draws).
    Model(DensityModel),
    /// Density 1 everywhere inside: for analytic checks.
    Homogeneous,
}

/// A particle as the tracer needs it: world → unit-sphere map and peak density.
#[derive(Debug, Clone, Copy)]
struct Ellipsoid {
    center: Vec3,
    /// World offsets to unit-sphere coordinates: diag(1/a)·Rᵀ.
    to_local: Mat3,
    /// Density scale times morph weight: the particle's largest density (the reference
    /// particle's density is at most 1).
    peak: f32,
}

impl Ellipsoid {
    /// Entry and exit distances along `origin + t·dir` (unclipped), if the ray meets it.
    fn chord(&self, origin: Vec3, dir: Vec3) -> Option<(f32, f32)> {
        let o = self.to_local * (origin - self.center);
        let d = self.to_local * dir;
        let a = d.length_squared();
        let b = o.dot(d);
        let c = o.length_squared() - 1.0;
        let disc = b * b - a * c;
        if disc <= 0.0 {
            return None;
        }
        let root = disc.sqrt();
        // Stable roots of a t² + 2b t + c.
        let q = -(b + root.copysign(b));
        let (t0, t1) = (q / a, c / q);
        Some((t0.min(t1), t0.max(t1)))
    }
}

/// The medium: particles, their hierarchy, the density model and the extinction scale.
#[derive(Clone)]
pub struct Medium {
    particles: Vec<Ellipsoid>,
    bvh: Bvh,
    shape: Shape,
    noise: NoiseVolume,
    /// Extinction (1/m) of density 1: the layer's `extinction_per_m × density`.
    sigma: f32,
}

/// An interval of a ray over which the particles it is inside do not change.
#[derive(Debug, Clone, Copy)]
struct Event {
    t: f32,
    /// Particle index; entering when `enter`.
    particle: u32,
    enter: bool,
}

/// A ray cut at every particle boundary, walked front to back: the tracker's view of the medium.
pub struct RaySegments<'a> {
    medium: &'a Medium,
    origin: Vec3,
    dir: Vec3,
    t_max: f32,
    events: Vec<Event>,
    next: usize,
    /// Particles the ray is inside over the current interval.
    active: Vec<u32>,
    /// The current interval `[start, end)` and its majorant (1/m).
    start: f32,
    end: f32,
    majorant: f32,
}

impl Medium {
    /// The medium of `particles` (world metres) with density `shape` and extinction `sigma`
    /// (1/m) at density 1. Particles with no density are left out.
    #[must_use]
    pub fn new(particles: &[Particle], shape: Shape, noise: NoiseVolume, sigma: f32) -> Self {
        let particles: Vec<Ellipsoid> = particles
            .iter()
            .filter(|p| p.density * p.morph > 0.0)
            .map(|p| {
                let rotation = Mat3::from_quat(Quat::from_array(p.rotation).normalize());
                let inverse_axes = Mat3::from_diagonal(Vec3::from(p.semi_axes).recip());
                Ellipsoid {
                    center: Vec3::from(p.center),
                    to_local: inverse_axes * rotation.transpose(),
                    peak: p.density * p.morph,
                }
            })
            .collect();
        let boxes: Vec<Aabb> = particles
            .iter()
            .map(|e| {
                // x = c + M q with M = R diag(a) = to_local⁻¹ and |q| ≤ 1: the half extent along
                // world axis i is the length of row i of M.
                let m = e.to_local.inverse();
                let half = Vec3::new(m.row(0).length(), m.row(1).length(), m.row(2).length());
                Aabb { min: e.center - half, max: e.center + half }
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        Self { particles, bvh, shape, noise, sigma }
    }

    /// The same particles with every extinction scaled by `factor`.
    #[must_use]
    pub fn with_extinction_scaled(&self, factor: f32) -> Self {
        Self { sigma: self.sigma * factor, ..self.clone() }
    }

    /// Particles with density.
    #[must_use]
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Extinction (1/m) at `x` from the particles `active` (the ones whose interval contains x).
    fn extinction(&self, x: Vec3, active: &[u32]) -> f32 {
        let mut sum = 0.0;
        for &i in active {
            let e = &self.particles[i as usize];
            let q = e.to_local * (x - e.center);
            if q.length_squared() < 1.0 {
                let density = match self.shape {
                    Shape::Model(model) => particle::density(model, q, &self.noise),
                    Shape::Homogeneous => 1.0,
                };
                sum += density * e.peak;
            }
        }
        sum * self.sigma
    }

    /// Extinction at `x` from every particle (slow: tests and tools).
    #[must_use]
    pub fn extinction_at(&self, x: Vec3) -> f32 {
        let all: Vec<u32> = (0..self.particles.len() as u32).collect();
        self.extinction(x, &all)
    }

    /// The ray `origin + t·dir` (unit `dir`), `0 ≤ t < t_max`, cut into constant-particle
    /// intervals.
    #[must_use]
    pub fn segments(&self, origin: Vec3, dir: Vec3, t_max: f32) -> RaySegments<'_> {
        let mut events = Vec::new();
        self.bvh.for_each_hit(origin, dir, t_max, |i| {
            if let Some((t0, t1)) = self.particles[i as usize].chord(origin, dir) {
                let (t0, t1) = (t0.max(0.0), t1.min(t_max));
                if t1 > t0 {
                    events.push(Event { t: t0, particle: i, enter: true });
                    events.push(Event { t: t1, particle: i, enter: false });
                }
            }
        });
        events.sort_unstable_by(|a, b| a.t.total_cmp(&b.t));
        RaySegments {
            medium: self,
            origin,
            dir,
            t_max,
            events,
            next: 0,
            active: Vec::new(),
            start: 0.0,
            end: 0.0,
            majorant: 0.0,
        }
    }

    /// Transmittance along the segment, by direct quadrature with `steps` midpoint samples per
    /// constant-particle interval (for tests; the tracker's estimates are unbiased).
    #[must_use]
    pub fn transmittance_quadrature(&self, origin: Vec3, dir: Vec3, t_max: f32, steps: u32) -> f64 {
        let mut segments = self.segments(origin, dir, t_max);
        let mut tau = 0.0f64;
        while segments.advance() {
            let dt = (segments.end - segments.start) / steps as f32;
            for k in 0..steps {
                let t = segments.start + (k as f32 + 0.5) * dt;
                tau += f64::from(self.extinction(origin + dir * t, &segments.active) * dt);
            }
        }
        (-tau).exp()
    }
}

/// What a tracker found along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Collision {
    /// A real collision (scattering: the clouds' albedo is 1) at this distance.
    At(f32),
    /// No collision before `t_max`.
    None,
}

impl RaySegments<'_> {
    /// Moves to the next non-empty interval; false past the last one.
    fn advance(&mut self) -> bool {
        loop {
            // Apply every event at the current end (the start of the next interval).
            self.start = self.end;
            while self.next < self.events.len() && self.events[self.next].t <= self.start {
                self.apply(self.next);
                self.next += 1;
            }
            if self.next >= self.events.len() && (self.active.is_empty() || self.start >= self.t_max) {
                return false;
            }
            if self.active.is_empty() {
                // Jump to the next entry.
                if self.next >= self.events.len() {
                    return false;
                }
                self.end = self.events[self.next].t;
                continue;
            }
            self.end = if self.next < self.events.len() { self.events[self.next].t } else { self.t_max };
            self.majorant =
                self.active.iter().map(|&i| self.medium.particles[i as usize].peak).sum::<f32>() * self.medium.sigma;
            if self.end > self.start {
                return true;
            }
        }
    }

    fn apply(&mut self, k: usize) {
        let e = self.events[k];
        if e.enter {
            self.active.push(e.particle);
        } else if let Some(at) = self.active.iter().position(|&i| i == e.particle) {
            self.active.swap_remove(at);
        }
    }

    /// The next tentative collision along the ray, sampled against the interval majorants:
    /// its distance, the extinction there and the majorant it was drawn with; `None` past the
    /// end. Both trackers below walk these (the memoryless exponential restarts at every
    /// interval boundary).
    fn next_tentative(&mut self, t: &mut Option<f32>, uniform: &mut impl FnMut() -> f64) -> Option<(f32, f32, f32)> {
        loop {
            let from = match *t {
                Some(at) => at,
                None => {
                    if !self.advance() {
                        return None;
                    }
                    self.start
                }
            };
            let next = from + (-(1.0 - uniform()).ln() / f64::from(self.majorant)) as f32;
            if next >= self.end {
                *t = None;
                continue;
            }
            *t = Some(next);
            let sigma = self.medium.extinction(self.origin + self.dir * next, &self.active);
            return Some((next, sigma, self.majorant));
        }
    }

    /// Delta (Woodcock) tracking: samples the first real collision with density
    /// σ(t)·exp(−∫σ), using the interval majorants. `uniform` draws numbers in [0, 1).
    pub fn delta_track(&mut self, uniform: &mut impl FnMut() -> f64) -> Collision {
        let mut t = None;
        while let Some((at, sigma, majorant)) = self.next_tentative(&mut t, uniform) {
            if uniform() * f64::from(majorant) < f64::from(sigma) {
                return Collision::At(at);
            }
        }
        Collision::None
    }

    /// Ratio tracking (Novák et al. 2014) with Russian roulette once the estimate falls below
    /// 0.1: an unbiased estimate of the transmittance to `t_max`.
    pub fn ratio_track(&mut self, uniform: &mut impl FnMut() -> f64) -> f64 {
        let mut transmittance = 1.0f64;
        let mut t = None;
        while let Some((_, sigma, majorant)) = self.next_tentative(&mut t, uniform) {
            transmittance *= 1.0 - f64::from(sigma / majorant).min(1.0);
            if transmittance < 0.1 {
                if uniform() >= transmittance / 0.1 {
                    return 0.0;
                }
                transmittance = 0.1;
            }
        }
        transmittance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(center: Vec3, radius: f32, density: f32) -> Particle {
        Particle::sphere(center, radius, density)
    }

    /// Ratio tracking through two overlapping homogeneous spheres matches exp(−∫σ) along the
    /// chord (computed from the analytic chord lengths).
    #[test]
    fn ratio_tracking_matches_analytic_transmittance() {
        let particles = [sphere(Vec3::ZERO, 10.0, 1.0), sphere(Vec3::new(5.0, 0.0, 0.0), 10.0, 0.5)];
        let medium = Medium::new(&particles, Shape::Homogeneous, NoiseVolume::new(1), 0.05);
        let origin = Vec3::new(-30.0, 3.0, 0.0);
        let dir = Vec3::X;
        // Chords at height 3: half-length √(100 − 9) for both.
        let half = (100.0f64 - 9.0).sqrt();
        let tau = 0.05 * (2.0 * half * 1.0 + 2.0 * half * 0.5);
        let mut rng = crate::rng::Pcg32::new(3, 4);
        let n = 20_000;
        let mut sum = 0.0;
        for _ in 0..n {
            sum += medium.segments(origin, dir, 100.0).ratio_track(&mut || rng.next_f64());
        }
        let estimate = sum / f64::from(n);
        assert!((estimate - (-tau).exp()).abs() < 0.01, "{estimate} vs {}", (-tau).exp());
        let quadrature = medium.transmittance_quadrature(origin, dir, 100.0, 64);
        assert!((quadrature - (-tau).exp()).abs() < 1e-4, "{quadrature}");
    }

    /// Delta tracking's collision distance follows σ exp(−σ t) in a homogeneous sphere: the
    /// probability of no collision is the transmittance.
    #[test]
    fn delta_tracking_escapes_with_the_transmittance() {
        let particles = [sphere(Vec3::ZERO, 10.0, 1.0)];
        let medium = Medium::new(&particles, Shape::Homogeneous, NoiseVolume::new(1), 0.1);
        let mut rng = crate::rng::Pcg32::new(5, 6);
        let n = 20_000;
        let escaped = (0..n)
            .filter(|_| {
                medium.segments(Vec3::new(0.0, 0.0, -20.0), Vec3::Z, 100.0).delta_track(&mut || rng.next_f64())
                    == Collision::None
            })
            .count();
        let expected = (-0.1f64 * 20.0).exp();
        assert!((escaped as f64 / f64::from(n) - expected).abs() < 0.01);
    }
}

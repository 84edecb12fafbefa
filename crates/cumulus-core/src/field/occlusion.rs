//! Light occlusion by the particle field, brute force on the CPU: the ground truth of the GPU's
//! light-space tiling (`light/` in the renderer), which must agree with it.
//!
//! Each particle is taken as a homogeneous ellipsoid of extinction
//! `extinction · density · morph · mean_fill`, where `mean_fill` is the reference particle's mean
//! density over its unit ball: the same optical depth on average as the noisy particle, without
//! its detail, which the scattering LUTs carry.

use super::generate::Particle;
use crate::noise::NoiseVolume;
use crate::particle;
use crate::scene::DensityModel;
use glam::{Quat, Vec3};

/// Transparency below which a walk toward the sun stops (the talk's 0.01).
pub const MIN_TRANSMITTANCE: f32 = 0.01;
/// The coefficient of the optical depth in the multiply-scattered sunlight's transmittance,
/// `1 / (1 + k τ)` with `k = ¾ (1 − g)` for the phase function's mean cosine `g`: the diffuse
/// transmission of a conservative slab of optical depth τ in the two-stream (Eddington)
/// approximation (e.g. Bohren, "Multiple scattering of light and some of its observable
/// consequences", 1987). Light that has scattered inside a cloud is not removed by a scattering
/// event, only redirected, so it falls off as 1/τ rather than exponentially. (The samples of the
/// method use exp(−c τ) with a fitted c: 0.25 in GP6, 0.5 in the HPG sample; the reference path
/// tracer put this form closer on every preset, see the README's quality section.)
#[must_use]
pub fn diffuse_scale(mean_cosine: f32) -> f32 {
    0.75 * (1.0 - mean_cosine)
}

/// The multiply-scattered sunlight's transmittance through occluders of optical depth `tau`
/// (see [`diffuse_scale`]).
#[must_use]
pub fn diffuse_transmittance(tau: f32, mean_cosine: f32) -> f32 {
    1.0 / (1.0 + diffuse_scale(mean_cosine) * tau)
}

/// Entry and exit distances of the ray `origin + t·dir` (unit `dir`) through the particle's
/// ellipsoid, or `None` if it misses.
#[must_use]
pub fn ray_ellipsoid(p: &Particle, origin: Vec3, dir: Vec3) -> Option<(f32, f32)> {
    let inverse = Quat::from_array(p.rotation).inverse();
    let axes = Vec3::from(p.semi_axes);
    let o = inverse * (origin - Vec3::from(p.center)) / axes;
    let d = inverse * dir / axes;
    let a = d.dot(d);
    let b = o.dot(d);
    let c = o.dot(o) - 1.0;
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return None;
    }
    let root = disc.sqrt();
    Some(((-b - root) / a, (-b + root) / a))
}

/// Mean density of the reference particle over its unit ball, by midpoint quadrature on an
/// `n`³ grid (the value `mean_fill` above).
#[must_use]
pub fn mean_fill(model: DensityModel, noise: &NoiseVolume, n: u32) -> f32 {
    let (mut sum, mut count) = (0.0f64, 0u32);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = (Vec3::new(i as f32, j as f32, k as f32) + 0.5) / n as f32 * 2.0 - Vec3::ONE;
                if p.length_squared() < 1.0 {
                    sum += f64::from(particle::density(model, p, noise));
                    count += 1;
                }
            }
        }
    }
    (sum / f64::from(count.max(1))) as f32
}

/// Optical depth toward the sun from `origin` through every particle but `skip`, counting only
/// the parts of chords on the sun's side (t > 0). `sigma` is extinction per unit density
/// (`extinction · mean_fill`).
#[must_use]
pub fn optical_depth_toward_sun(particles: &[Particle], skip: Option<usize>, origin: Vec3, toward_sun: Vec3, sigma: f32) -> f32 {
    particles
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .filter_map(|(_, p)| ray_ellipsoid(p, origin, toward_sun).map(|(t0, t1)| (t1 - t0.max(0.0)).max(0.0) * p.density * p.morph * sigma))
        .sum()
}

/// Where a particle's sunlight enters it: the point of its ellipsoid farthest toward the sun,
/// pulled in by [`SUN_POINT_DEPTH`]. The scattering LUTs light an isolated particle through its
/// whole sunlit side; what other particles take away is the light that reaches that side, so
/// occlusion is measured there rather than at the centre, which in a cloud of overlapping
/// particles lies deep inside its neighbours even at the sunlit top.
#[must_use]
pub fn sun_point(p: &Particle, toward_sun: Vec3) -> Vec3 {
    let local = Quat::from_array(p.rotation).inverse() * toward_sun;
    let reach = (Vec3::from(p.semi_axes) * local).length();
    Vec3::from(p.center) + toward_sun * reach * SUN_POINT_DEPTH
}

/// Fraction of the way from the centre to the sunward surface where occlusion is measured.
pub const SUN_POINT_DEPTH: f32 = 0.8;

/// Sun transmittance (single, multiple scattering) of particle `index` at its [`sun_point`], for
/// a phase function of mean cosine `mean_cosine`.
#[must_use]
pub fn particle_sun_transmittance(particles: &[Particle], index: usize, toward_sun: Vec3, sigma: f32, mean_cosine: f32) -> [f32; 2] {
    let tau = optical_depth_toward_sun(particles, Some(index), sun_point(&particles[index], toward_sun), toward_sun, sigma);
    [(-tau).exp(), diffuse_transmittance(tau, mean_cosine)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chord_through_a_sphere() {
        let p = Particle {
            center: [0.0, 10.0, 0.0],
            density: 1.0,
            semi_axes: [2.0, 1.0, 2.0],
            morph: 1.0,
            rotation: Quat::from_rotation_y(0.7).to_array(),
            id: 0,
            flags: 0,
            sun_transmittance: [1.0; 2],
        };
        let (t0, t1) = ray_ellipsoid(&p, Vec3::ZERO, Vec3::Y).unwrap();
        assert!((t0 - 9.0).abs() < 1e-5 && (t1 - 11.0).abs() < 1e-5);
        assert!(ray_ellipsoid(&p, Vec3::new(2.5, 0.0, 0.0), Vec3::Y).is_none());
        let tau = optical_depth_toward_sun(&[p], None, Vec3::new(0.0, 10.0, 0.0), Vec3::Y, 0.5);
        assert!((tau - 0.5).abs() < 1e-5, "half the chord from the centre: {tau}");
    }

    #[test]
    fn mean_fill_is_a_fraction() {
        let noise = NoiseVolume::new(1);
        for model in [DensityModel::FalloffNoise, DensityModel::Thresholded, DensityModel::Pyroclastic] {
            let f = mean_fill(model, &noise, 24);
            assert!(f > 0.1 && f < 0.9, "{model:?}: {f}");
        }
    }
}

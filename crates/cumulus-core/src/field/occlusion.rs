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
pub fn optical_depth_toward_sun(
    particles: &[Particle],
    skip: Option<usize>,
    origin: Vec3,
    toward_sun: Vec3,
    sigma: f32,
) -> f32 {
    weighted_optical_depth(particles, skip, origin, toward_sun, sigma, |t0, t1| (t1 - t0).max(0.0))
}

/// [`optical_depth_toward_sun`] with each chord `[t0, t1]` (clipped to `t ≥ 0`) measured by
/// `chord` instead of its length.
fn weighted_optical_depth(
    particles: &[Particle],
    skip: Option<usize>,
    origin: Vec3,
    dir: Vec3,
    sigma: f32,
    chord: impl Fn(f32, f32) -> f32,
) -> f32 {
    particles
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .filter_map(|(_, p)| {
            ray_ellipsoid(p, origin, dir).map(|(t0, t1)| chord(t0.max(0.0), t1.max(0.0)) * p.density * p.morph * sigma)
        })
        .sum()
}

/// Where a particle's sunlight enters it: the point of its ellipsoid farthest toward the sun,
/// pulled in by [`SUN_POINT_DEPTH`]. The scattering LUTs light an isolated particle through its
/// whole sunlit side; what other particles take away is the light that reaches that side, so
/// occlusion is measured there rather than at the centre, which in a cloud of overlapping
/// particles lies deep inside its neighbours even at the sunlit top.
#[must_use]
pub fn sun_point(p: &Particle, toward_sun: Vec3) -> Vec3 {
    Vec3::from(p.center) + toward_sun * reach(p, toward_sun) * SUN_POINT_DEPTH
}

/// How far the particle's ellipsoid reaches from its centre along unit `dir`: the distance to
/// its support point, `|S R⁻¹ dir|` (semi-axes `S`, rotation `R`).
#[must_use]
pub fn reach(p: &Particle, dir: Vec3) -> f32 {
    (Vec3::from(p.semi_axes) * (Quat::from_array(p.rotation).inverse() * dir)).length()
}

/// Fraction of the way from the centre to the sunward surface where occlusion is measured.
pub const SUN_POINT_DEPTH: f32 = 0.8;

/// The nearness length of [`particle_sun_optical_depth`] as a fraction of the layer's
/// thickness: the distance along the sun's ray over which a particle exchanges diffused light
/// with other cloud (docs/lighting.md, "Why nearness", where the fraction is measured).
pub const NEARNESS_OF_THICKNESS: f32 = 0.75;

/// The nearness length (metres) for a layer `thickness_m` thick.
#[must_use]
pub fn nearness_length(thickness_m: f32) -> f32 {
    NEARNESS_OF_THICKNESS * thickness_m
}

/// The other particles along the sun's ray through particle `index`: their optical depth toward
/// the sun from its [`sun_point`], and the same toward and away from the sun (from the mirror
/// point where sunlight leaves it) weighted by nearness over `diffusion_length` metres
/// ([`near_chord`]), as `[above, above_near, below_near]` (`field::transport` turns them into
/// the particle's light).
#[must_use]
pub fn particle_sun_optical_depth(
    particles: &[Particle],
    index: usize,
    toward_sun: Vec3,
    sigma: f32,
    diffusion_length: f32,
) -> [f32; 3] {
    let p = &particles[index];
    let (entry, exit) = (sun_point(p, toward_sun), sun_point(p, -toward_sun));
    let above = optical_depth_toward_sun(particles, Some(index), entry, toward_sun, sigma);
    let near = |origin: Vec3, dir: Vec3| {
        weighted_optical_depth(particles, Some(index), origin, dir, sigma, |t0, t1| {
            near_chord(t0, t1, diffusion_length)
        })
    };
    [above, near(entry, toward_sun), near(exit, -toward_sun)]
}

/// The chord `[t0, t1]` of a ray weighted by `1 / (1 + (t / l)²)` at distance `t`:
/// `l (atan(t1 / l) − atan(t0 / l))`. Diffused light is exchanged mostly with nearby cloud: a
/// cloud at distance `t` along the sun's ray sends back a share of it that falls off with the
/// solid angle it fills, and beyond about `l` (the layer's thickness) light escapes through the
/// layer's top and base instead.
#[must_use]
pub fn near_chord(t0: f32, t1: f32, l: f32) -> f32 {
    if t1 <= t0 { 0.0 } else { l * ((t1 / l).atan() - (t0 / l).atan()) }
}

/// The two nearness-weighted depths as `Particle::sun_optical_depth[1]` holds them: the bits of
/// two f16, as WGSL `pack2x16float` packs them.
#[must_use]
pub fn pack_near(above_near: f32, below_near: f32) -> f32 {
    let lo = u32::from(half::f16::from_f32(above_near).to_bits());
    let hi = u32::from(half::f16::from_f32(below_near).to_bits());
    f32::from_bits(lo | (hi << 16))
}

/// The inverse of [`pack_near`].
#[must_use]
pub fn unpack_near(bits: f32) -> [f32; 2] {
    let b = bits.to_bits();
    [half::f16::from_bits((b & 0xffff) as u16).to_f32(), half::f16::from_bits((b >> 16) as u16).to_f32()]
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
            sun_optical_depth: [0.0; 2],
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
        for model in DensityModel::ALL {
            let f = mean_fill(model, &noise, 24);
            assert!(f > 0.1 && f < 0.9, "{model:?}: {f}");
        }
    }
}

//! The reference particle (Yusov 2014, "Reference particle"; docs/method.md §1–2): its density
//! models, the coordinate maps of its optical-depth LUT, and direct integration of its density
//! along a chord. CPU twins of `crates/cumulus/src/lut/particle.wgsl` and of the precompute in
//! `optical_depth.wgsl`; the GPU tests hold the two against each other.
//!
//! All positions are in unit-sphere space: the particle is the unit ball, y is its up axis.

use crate::noise::NoiseVolume;
use crate::scene::DensityModel;
use glam::{Vec3, Vec4};
use std::f32::consts::PI;

/// Parameters of one fractal-noise sum N(p; f₀, K, a) (method.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FractalParams {
    /// Base frequency f₀, periods of the noise volume per unit-sphere unit.
    pub frequency: f32,
    /// Number of octaves K.
    pub octaves: u32,
    /// Amplitude ratio a of successive octaves.
    pub gain: f32,
}

/// Model 0, radial falloff + noise: N(p; 0.15, 4, 0.7) (method.md §1).
pub const FALLOFF_NOISE_FRACTAL: FractalParams = FractalParams { frequency: 0.15, octaves: 4, gain: 0.7 };
/// Model 1, thresholded: N(p; 0.10, 4, 0.8) (method.md §1).
pub const THRESHOLDED_FRACTAL: FractalParams = FractalParams { frequency: 0.10, octaves: 4, gain: 0.8 };
/// Model 1's threshold on M + √M·N (method.md §1).
pub const THRESHOLDED_LEVEL: f32 = 0.1;
/// Model 2, pyroclastic: N(p/|p|; 0.15, 4, 0.8) (method.md §1).
pub const PYROCLASTIC_FRACTAL: FractalParams = FractalParams { frequency: 0.15, octaves: 4, gain: 0.8 };
/// Model 2's radial displacement per unit of noise (method.md §1).
pub const PYROCLASTIC_AMPLITUDE: f32 = 0.35;
/// Model 2's undisplaced sphere radius (method.md §1).
pub const PYROCLASTIC_RADIUS: f32 = 0.8;
/// Model 3, billowed: N(p; 0.1, 6, 0.9) in 3D (not on the direction, as the pyroclastic model),
/// so the surface folds over itself: lobes of about the particle's radius down to billows of a
/// twentieth of it, their amplitudes falling slowly (gain 0.9) as in a rough, fractal surface.
pub const BILLOWED_FRACTAL: FractalParams = FractalParams { frequency: 0.1, octaves: 6, gain: 0.9 };
/// Model 3's displacement per unit of noise.
pub const BILLOWED_AMPLITUDE: f32 = 0.6;
/// Model 3's undisplaced radius.
pub const BILLOWED_RADIUS: f32 = 0.7;
/// Model 3's edge width: density ramps from 0 to 1 over this much displaced radius, so the
/// surface stays smooth at the optical-depth LUT's resolution.
pub const BILLOWED_EDGE: f32 = 0.08;
/// Density above which a chord sample counts as the first matter (CS `PrecomputeOpticalDepthPS`).
pub const FIRST_MATTER_DENSITY: f32 = 0.05;
/// Below this squared distance from the y axis an entry point is taken to be at a pole, where the
/// sample's frame (X = normalize(y × Z)) is undefined; also the squared length below which a
/// direction's projection on the local XY plane has no azimuth. Either way the substitute below
/// moves the represented ray by at most √ of it, 1e-6.
pub const POLE_EPSILON_SQ: f32 = 1e-12;

/// The metaball radial falloff M(r) = sat(−4/9 r⁶ + 17/9 r⁴ − 22/9 r² + 1) (method.md §1, GP6
/// `GetMetabolDensity`): M(0) = 1, M(1) = 0, smooth in between.
#[must_use]
pub fn metaball_falloff(r: f32) -> f32 {
    let r2 = r * r;
    let r4 = r2 * r2;
    (-4.0 / 9.0 * r4 * r2 + 17.0 / 9.0 * r4 - 22.0 / 9.0 * r2 + 1.0).clamp(0.0, 1.0)
}

/// Density of the reference particle at `p` (unit-sphere space), in [0, 1] (method.md §1):
/// - falloff + noise: sat(M + √M·N(p; 0.15, 4, 0.7));
/// - thresholded: [M + √M·N(p; 0.10, 4, 0.8) > 0.1];
/// - pyroclastic: [|p| + 0.35·N(p/|p|; 0.15, 4, 0.8) < 0.8];
/// - billowed (this project's): sat((0.7 − |p| − 0.6·N(p; 0.1, 6, 0.9)) / 0.08 + 0.5) inside the
///   unit ball.
///
/// The noise is sampled at p itself in every model, as in the CS sample's precompute (method.md
/// notes GP6 samples model 0 at p + 0.5: a fixed offset only picks another window of the same
/// noise). At p = 0 the pyroclastic direction is undefined; the centre is inside for any noise
/// (|0.35·N| ≤ 0.52 < 0.8), so its density is 1.
#[must_use]
pub fn density(model: DensityModel, p: Vec3, noise: &NoiseVolume) -> f32 {
    let fractal = |q: Vec3, f: FractalParams| noise.fractal(q, f.frequency, f.octaves, f.gain);
    let r = p.length();
    match model {
        DensityModel::FalloffNoise => {
            let m = metaball_falloff(r);
            (m + m.sqrt() * fractal(p, FALLOFF_NOISE_FRACTAL)).clamp(0.0, 1.0)
        }
        DensityModel::Thresholded => {
            let m = metaball_falloff(r);
            indicator(m + m.sqrt() * fractal(p, THRESHOLDED_FRACTAL) > THRESHOLDED_LEVEL)
        }
        DensityModel::Pyroclastic => {
            if r * r < POLE_EPSILON_SQ {
                return 1.0;
            }
            indicator(r + PYROCLASTIC_AMPLITUDE * fractal(p / r, PYROCLASTIC_FRACTAL) < PYROCLASTIC_RADIUS)
        }
        DensityModel::Billowed => {
            let surface = r + BILLOWED_AMPLITUDE * fractal(p, BILLOWED_FRACTAL);
            ((BILLOWED_RADIUS - surface) / BILLOWED_EDGE + 0.5).clamp(0.0, 1.0) * indicator(r < 1.0)
        }
    }
}

fn indicator(inside: bool) -> f32 {
    if inside { 1.0 } else { 0.0 }
}

/// Index of a density model in the shaders (`DENSITY_*` in `particle.wgsl`, the sample's
/// `DENSITY_GENERATION_METHOD`).
#[must_use]
pub fn density_model_index(model: DensityModel) -> u32 {
    match model {
        DensityModel::FalloffNoise => 0,
        DensityModel::Thresholded => 1,
        DensityModel::Pyroclastic => 2,
        DensityModel::Billowed => 3,
    }
}

/// The local frame of an entry point A on the unit sphere: Z = −A points inward, X is tangent
/// along the parallel (the sample's X = normalize(y × Z)), Y = Z × X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub x: Vec3,
    pub y: Vec3,
    pub z: Vec3,
}

impl LocalFrame {
    /// The frame at unit `entry`, whose azimuth φ_s about y has cosine and sine `cos_phi`,
    /// `sin_phi`: X = (−sin φ_s, 0, cos φ_s) = normalize(y × Z) wherever that is defined.
    fn on_meridian(entry: Vec3, cos_phi: f32, sin_phi: f32) -> Self {
        let z = -entry;
        let x = Vec3::new(-sin_phi, 0.0, cos_phi);
        Self { x, y: z.cross(x), z }
    }

    /// The frame at unit `entry` and its azimuth φ_s = atan2(A.z, A.x). At the poles (A = ±y,
    /// within `POLE_EPSILON_SQ`) y × Z vanishes; there the frame is the limit along the φ_s = 0
    /// meridian, X = +z with φ_s = 0, which is also what the inverse map gives at u = 0 or 1 and
    /// v = 0.5, so the lookup reads the LUT row that holds that very ray.
    #[must_use]
    pub fn at(entry: Vec3) -> (Self, f32) {
        let h2 = entry.x * entry.x + entry.z * entry.z;
        if h2 > POLE_EPSILON_SQ {
            let h = h2.sqrt();
            (Self::on_meridian(entry, entry.x / h, entry.z / h), entry.z.atan2(entry.x))
        } else {
            (Self::on_meridian(entry, 1.0, 0.0), 0.0)
        }
    }
}

/// Optical-depth LUT coordinates (u, v, w, q) ∈ [0, 1]⁴ of the ray entering the unit sphere at
/// `entry` in direction `dir` (method.md §2, `WorldParamsToOpticalDepthLUTCoords`): u = θ_s/π,
/// v = φ_s/2π + 0.5, w = θ_d/(π/2), q = φ_d/2π + 0.5, with θ_s = acos A.y, φ_s = atan2(A.z, A.x),
/// θ_d = acos sat(Z·d), φ_d = atan2(Y·d, X·d) in the frame of [`LocalFrame::at`]. Both vectors are
/// normalised first. The polar angles are computed as atan2(sin, cos), equal to the sample's acos
/// but accurate near 0 and π, where acos of an f32 loses half its digits. Unclamped: the lookup
/// clamps u and w to half a texel; v and q wrap. Where d ∥ Z (θ_d = 0) φ_d is taken as 0.
#[must_use]
pub fn optical_depth_coords(entry: Vec3, dir: Vec3) -> Vec4 {
    let a = entry.normalize();
    let d = dir.normalize();
    let theta_s = (a.x * a.x + a.z * a.z).sqrt().atan2(a.y);
    let (frame, phi_s) = LocalFrame::at(a);
    let (dx, dy, dz) = (frame.x.dot(d), frame.y.dot(d), frame.z.dot(d));
    let tangential2 = dx * dx + dy * dy;
    let theta_d = tangential2.sqrt().atan2(dz.max(0.0));
    let phi_d = if tangential2 > POLE_EPSILON_SQ { dy.atan2(dx) } else { 0.0 };
    Vec4::new(theta_s / PI, phi_s / (2.0 * PI) + 0.5, theta_d / (0.5 * PI), phi_d / (2.0 * PI) + 0.5)
}

/// The ray of LUT coordinates (u, v, w, q), the inverse of [`optical_depth_coords`]
/// (`OpticalDepthLUTCoordsToWorldParams`): entry point A on the unit sphere and unit direction d.
/// The frame comes from φ_s directly, so it is defined at the poles too.
#[must_use]
pub fn optical_depth_ray(coords: Vec4) -> (Vec3, Vec3) {
    let theta_s = coords.x * PI;
    let phi_s = (coords.y - 0.5) * 2.0 * PI;
    let theta_d = coords.z * 0.5 * PI;
    let phi_d = (coords.w - 0.5) * 2.0 * PI;
    let (sin_ts, cos_ts) = theta_s.sin_cos();
    let (sin_ps, cos_ps) = phi_s.sin_cos();
    let entry = Vec3::new(sin_ts * cos_ps, cos_ts, sin_ts * sin_ps);
    let frame = LocalFrame::on_meridian(entry, cos_ps, sin_ps);
    let (sin_td, cos_td) = theta_d.sin_cos();
    let (sin_pd, cos_pd) = phi_d.sin_cos();
    let dir = frame.z * cos_td + (frame.x * cos_pd + frame.y * sin_pd) * sin_td;
    (entry, dir)
}

/// The density of one chord through the particle, as the optical-depth LUT stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChordDensity {
    /// Chord-averaged density ρ̄ = (1/N)·Σ ρ(midpoint k): optical depth / (β · chord length).
    pub mean: f32,
    /// (k + 0.5)/N of the first sample with ρ > `FIRST_MATTER_DENSITY`, 1 if none (CS).
    pub first_matter: f32,
}

/// Direct integration of the density along the chord from `entry` in direction `dir` (unit
/// vectors) to the exit from the unit sphere, with `samples` midpoint samples, as the precompute
/// does (method.md §2, `PrecomputeOpticalDepthPS`). The exit comes from the exact ray–sphere
/// intersection from `entry` itself (the sample starts 10⁻⁴ inside to dodge precision issues with
/// a numerically computed hit; the closed form needs no bias). A direction that does not enter
/// gives a zero-length chord, whose samples all lie at `entry`.
#[must_use]
pub fn chord_mean_density(
    model: DensityModel,
    noise: &NoiseVolume,
    entry: Vec3,
    dir: Vec3,
    samples: u32,
) -> ChordDensity {
    let length = chord_length(entry, dir);
    let mut total = 0.0;
    let mut first_matter = None;
    for k in 0..samples {
        let t = (k as f32 + 0.5) / samples as f32;
        let rho = density(model, entry + dir * (t * length), noise);
        if rho > FIRST_MATTER_DENSITY && first_matter.is_none() {
            first_matter = Some(t);
        }
        total += rho;
    }
    ChordDensity { mean: total / samples as f32, first_matter: first_matter.unwrap_or(1.0) }
}

/// Distance from `origin` along unit `dir` to where the ray leaves the unit sphere (0 if it
/// misses or starts outside going away): the far root of |o + t·d|² = 1.
#[must_use]
pub fn chord_length(origin: Vec3, dir: Vec3) -> f32 {
    let b = origin.dot(dir);
    let c = origin.length_squared() - 1.0;
    (-b + (b * b - c).max(0.0).sqrt()).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODELS: [DensityModel; 4] = DensityModel::ALL;

    fn wrapped(a: f32, b: f32) -> f32 {
        let d = (a - b).rem_euclid(1.0);
        d.min(1.0 - d)
    }

    #[test]
    fn falloff_is_one_at_the_centre_and_zero_at_the_surface() {
        assert_eq!(metaball_falloff(0.0), 1.0);
        assert!(metaball_falloff(1.0).abs() < 1e-6);
        assert_eq!(metaball_falloff(1.5), 0.0);
        let mut previous = 1.0;
        for i in 1..=100 {
            let m = metaball_falloff(i as f32 / 100.0);
            assert!(m <= previous + 1e-6, "falloff rises at r = {}", i as f32 / 100.0);
            previous = m;
        }
    }

    #[test]
    fn densities_are_in_range_and_vanish_outside() {
        let noise = NoiseVolume::new(1);
        for model in MODELS {
            for i in 0..200 {
                let p = Vec3::new((i as f32 * 0.37).sin(), (i as f32 * 0.71).cos(), (i as f32 * 0.13).sin()) * 0.99;
                let rho = density(model, p, &noise);
                assert!((0.0..=1.0).contains(&rho), "{model:?} at {p}: {rho}");
            }
        }
        // M(1) = 0 empties the surface for the falloff models; the pyroclastic sphere may reach it.
        for model in [DensityModel::FalloffNoise, DensityModel::Thresholded] {
            assert_eq!(density(model, Vec3::new(0.0, 1.0, 0.0), &noise), 0.0, "{model:?} at the surface");
        }
        assert_eq!(density(DensityModel::Pyroclastic, Vec3::ZERO, &noise), 1.0);
    }

    /// Coordinates → ray → coordinates returns the input, v and q modulo 1, over a grid that
    /// includes the φ wrap (v, q = 0 and 1); the poles (u = 0, 1) only at v = 0.5 (the pole's
    /// one azimuth), and θ_d = 0 only at q = 0.5.
    #[test]
    fn coordinate_maps_round_trip() {
        for iu in 0..=8 {
            for iv in 0..=8 {
                for iw in 0..=8 {
                    for iq in 0..=8 {
                        let c = Vec4::new(iu as f32 / 8.0, iv as f32 / 8.0, iw as f32 / 8.0, iq as f32 / 8.0);
                        let pole = iu == 0 || iu == 8;
                        if (pole && iv != 4) || (iw == 0 && iq != 4) {
                            continue;
                        }
                        let (a, d) = optical_depth_ray(c);
                        assert!((a.length() - 1.0).abs() < 1e-5 && (d.length() - 1.0).abs() < 1e-5);
                        let back = optical_depth_coords(a, d);
                        assert!((back.x - c.x).abs() < 1e-4, "u of {c}: {back}");
                        assert!(wrapped(back.y, c.y) < 1e-4, "v of {c}: {back}");
                        assert!((back.z - c.z).abs() < 1e-4, "w of {c}: {back}");
                        assert!(wrapped(back.w, c.w) < 1e-4, "q of {c}: {back}");
                    }
                }
            }
        }
    }

    /// Ray → coordinates → ray returns the ray, including entry points at and next to the poles.
    #[test]
    fn rays_round_trip_and_the_pole_frame_is_consistent() {
        let entries = [
            Vec3::Y,
            -Vec3::Y,
            Vec3::new(1e-7, 1.0, 0.0),
            Vec3::new(0.0, -1.0, 3e-7),
            Vec3::new(1e-3, 1.0, -1e-3).normalize(),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(-1.0, 0.0, -0.0),
            Vec3::new(0.3, -0.4, 0.5).normalize(),
        ];
        let dirs = [Vec3::new(0.2, -0.9, 0.1), Vec3::new(-0.5, 0.1, 0.8), Vec3::new(0.0, 0.0, 1.0), Vec3::X];
        for a in entries {
            let (frame, _) = LocalFrame::at(a);
            assert!(frame.x.dot(frame.z).abs() < 1e-6 && (frame.y.length() - 1.0).abs() < 1e-6, "frame at {a}");
            for d in dirs {
                // Only directions into the sphere are in the LUT's domain.
                let d = if a.dot(d) < 0.0 { d.normalize() } else { (d - 2.0 * a.dot(d) * a).normalize() };
                if a.dot(d) > -1e-3 {
                    continue;
                }
                let (a2, d2) = optical_depth_ray(optical_depth_coords(a, d));
                assert!((a2 - a).length() < 1e-5, "entry {a} → {a2}");
                assert!((d2 - d).length() < 1e-4, "dir {d} at {a} → {d2}");
            }
        }
    }

    #[test]
    fn chord_length_is_twice_the_cosine_of_the_inward_angle() {
        let a = Vec3::new(0.6, 0.8, 0.0);
        let d = Vec3::new(-0.6, -0.8, 0.0);
        assert!((chord_length(a, d) - 2.0).abs() < 1e-6);
        let (a2, d2) = optical_depth_ray(Vec4::new(0.3, 0.7, 0.5, 0.2));
        assert!((chord_length(a2, d2) - 2.0 * (0.25 * PI).cos()).abs() < 1e-5);
        assert_eq!(chord_length(a, -d), 0.0);
    }

    #[test]
    fn chord_through_the_centre_sees_matter_early_for_every_model() {
        let noise = NoiseVolume::new(1);
        for model in MODELS {
            let chord = chord_mean_density(model, &noise, Vec3::Y, -Vec3::Y, 256);
            assert!(chord.mean > 0.05 && chord.mean <= 1.0, "{model:?}: {chord:?}");
            assert!(chord.first_matter < 0.5, "{model:?}: {chord:?}");
        }
        // A tangent chord has no length and no matter: the surface density is 0.
        let tangent = chord_mean_density(DensityModel::FalloffNoise, &noise, Vec3::Y, Vec3::X, 64);
        assert_eq!(tangent, ChordDensity { mean: 0.0, first_matter: 1.0 });
    }
}

//! How well a homogeneous ball stands in for each reference particle along chords: the mean
//! optical depth of the particle's chords (density × length in unit-sphere radii) by impact
//! parameter, over random directions, and the radius of the homogeneous ball of the same mass
//! (`mean_fill`, the light occlusion's stand-in at radius 1) that fits it best, by least squares
//! weighted by the ring area at each impact parameter (docs/clouds.md, "Against the path
//! tracer").
//!
//! `cargo run --release -p cumulus-core --example stand_in_fit`

use cumulus_core::field::occlusion::mean_fill;
use cumulus_core::noise::NoiseVolume;
use cumulus_core::particle;
use cumulus_core::rng::SplitMix64;
use cumulus_core::scene::DensityModel;
use glam::Vec3;
use std::f32::consts::TAU;

const IMPACT_BINS: usize = 20;
const DIRECTIONS: u32 = 400;
const STEPS: u32 = 200;

fn main() {
    let noise = NoiseVolume::new(1);
    for model in DensityModel::ALL {
        let profile = chord_profile(model, &noise);
        let fill = mean_fill(model, &noise, 24);
        let radius = best_radius(&profile, fill);
        let shown: Vec<String> = profile.iter().map(|t| format!("{t:.2}")).collect();
        println!(
            "{model:?}: mean fill {fill:.3}, best stand-in radius {radius:.2}, chord depth by impact parameter [{}]",
            shown.join(", ")
        );
    }
}

/// Mean chord depth of the particle at impact parameters (k + 0.5) / IMPACT_BINS.
fn chord_profile(model: DensityModel, noise: &NoiseVolume) -> Vec<f64> {
    let mut rng = SplitMix64(12345);
    let mut depth = [0.0f64; IMPACT_BINS];
    for _ in 0..DIRECTIONS {
        let z = rng.next_f32() * 2.0 - 1.0;
        let phi = rng.next_f32() * TAU;
        let r = (1.0 - z * z).sqrt();
        let dir = Vec3::new(r * phi.cos(), z, r * phi.sin());
        let u = dir.any_orthonormal_vector();
        let v = dir.cross(u);
        for (k, sum) in depth.iter_mut().enumerate() {
            let b = (k as f32 + 0.5) / IMPACT_BINS as f32;
            let a = rng.next_f32() * TAU;
            let origin = (u * a.cos() + v * a.sin()) * b;
            let half = (1.0 - b * b).sqrt();
            let total: f32 = (0..STEPS)
                .map(|i| {
                    let x = -half + (i as f32 + 0.5) / STEPS as f32 * 2.0 * half;
                    particle::density(model, origin + dir * x, noise)
                })
                .sum();
            *sum += f64::from(total * 2.0 * half / STEPS as f32);
        }
    }
    depth.iter().map(|d| d / f64::from(DIRECTIONS)).collect()
}

/// The radius r in [0.3, 1] of the homogeneous ball of density fill / r³ (the same mass) whose
/// chord depths 2 ρ √(r² − b²) fit `profile` best.
fn best_radius(profile: &[f64], fill: f32) -> f64 {
    let error = |r: f64| -> f64 {
        let rho = f64::from(fill) / (r * r * r);
        profile
            .iter()
            .enumerate()
            .map(|(k, t)| {
                let b = (k as f64 + 0.5) / IMPACT_BINS as f64;
                let ball = if b < r { 2.0 * rho * (r * r - b * b).sqrt() } else { 0.0 };
                b * (t - ball).powi(2)
            })
            .sum()
    };
    (30..=100).map(|i| f64::from(i) / 100.0).min_by(|a, b| error(*a).total_cmp(&error(*b))).unwrap_or(1.0)
}

//! `cumulus precompute --verify`: the scattering LUTs checked against ground truth.
//! - Energy: for a non-absorbing particle, scattered exitance plus transmission must equal the
//!   incident flux. Integrated here by sampling *through the runtime lookup* (interpolation
//!   included), so it checks the final tables independently of the precompute's quadrature; the
//!   balance is that of the problem the tables solve, the delta-truncated particle, whose light
//!   scattered into the droplets' forward peak counts as transmitted.
//! - Optical depth: stored chord-mean densities of the optical-depth LUT against direct
//!   integration through the noisy particle on the CPU, at random texels.
//! - Radiance: single + multiple scattering leaving one homogeneous particle, from the LUTs, against
//!   the Monte-Carlo path tracer of `cumulus-reference`, for random (point, view, light) and
//!   optical radii between the table's levels.

use cumulus::lut::optical_depth::OpticalDepthSettings;
use cumulus::lut::scattering::{ScatteringLut, single_scattering_flux, transmitted_fraction};
use cumulus_core::noise::NoiseVolume;
use cumulus_core::particle::{chord_mean_density, optical_depth_ray};
use cumulus_core::rng::SplitMix64;
use cumulus_reference::sphere::exit_radiance;
use glam::DVec3;
use glam::Vec4;
use serde::Serialize;
use std::f64::consts::PI;

#[derive(Serialize, Debug)]
pub struct Verification {
    /// Mean absolute error of the optical-depth LUT's chord-mean density at random texels.
    pub od_mean_abs_error: f64,
    pub od_max_abs_error: f64,
    /// The level's energy ratio farthest from 1.
    pub energy_ratio: f64,
    /// Energy ratio of every level, thinnest first.
    pub energy_ratios: Vec<f64>,
    /// Mean relative error of LUT radiance (single + multiple) against Monte Carlo.
    pub ms_mean_rel_error: f64,
    pub ms_max_rel_error: f64,
    /// Mean relative standard error of the Monte-Carlo estimates themselves.
    pub mc_mean_rel_stderr: f64,
    pub configurations: u32,
    /// Every configuration compared with Monte Carlo, in the order drawn.
    pub samples: Vec<Sample>,
}

/// One (point, view, optical radius) configuration: the LUT's radiance and the Monte Carlo's,
/// each split into single scattering and orders >= 2, per unit irradiance.
#[derive(Serialize, Debug)]
pub struct Sample {
    pub tau: f64,
    /// Cosine of the view direction to the inward normal at the point.
    pub view_cosine: f64,
    /// Cosine of the point's position to the light's direction of travel (-1: the lit pole).
    pub light_cosine: f64,
    /// Cosine of the scattering angle from the light to the camera (1: looking at the sun).
    pub scattering_cosine: f64,
    pub lut_single: f64,
    pub lut_multiple: f64,
    pub mc_single: f64,
    pub mc_multiple: f64,
    /// Relative standard error of the Monte-Carlo total.
    pub mc_rel_stderr: f64,
    /// |lut - mc| / mc of the totals.
    pub rel_error: f64,
}

/// Stratified samples per level for the energy integral.
const ENERGY_STRATA: u32 = 256;
/// Random (point, view, optical radius) configurations compared with Monte Carlo (the bar asks
/// for at least 50).
pub const CONFIGURATIONS: u32 = 60;
/// Optical radii of the configurations: log-uniform over this range, between the table's levels.
const TAU_RANGE: [f64; 2] = [0.25, 16.0];
/// Monte-Carlo paths per configuration: a mean relative standard error under 1% with the cloud
/// phase function (whose forward peak makes multiple scattering noisy), well under the 3% bar.
const MC_PATHS: u32 = 320_000;
/// Views no more grazing than this (cosine to the inward normal): the radiance of near-tangent
/// chords is tiny, and relative errors there say nothing.
const MIN_VIEW_COSINE: f64 = 0.2;

const LIGHT: DVec3 = DVec3::Z;

/// A point on the unit sphere and a cosine-distributed view direction into it.
fn point_and_view(u: [f64; 4]) -> (DVec3, DVec3) {
    let cos_s = 2.0 * u[0] - 1.0;
    let sin_s = (1.0 - cos_s * cos_s).max(0.0).sqrt();
    let azimuth = 2.0 * PI * u[1];
    let p = DVec3::new(sin_s * azimuth.cos(), sin_s * azimuth.sin(), cos_s);
    let inward = -p;
    let helper = if inward.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let t = inward.cross(helper).normalize();
    let b = inward.cross(t);
    let radius = u[2].sqrt();
    let phi = 2.0 * PI * u[3];
    let v = t * (radius * phi.cos()) + b * (radius * phi.sin()) + inward * (1.0 - u[2]).max(0.0).sqrt();
    (p, v)
}

/// Radiance toward a camera looking at p along v, per unit irradiance, from the LUT: (single
/// scattering, orders >= 2).
fn lut_radiance(lut: &ScatteringLut, tau: f64, p: DVec3, v: DVec3) -> [f64; 2] {
    let [single, multiple] = lut.lookup(tau, p, v, LIGHT);
    [lut.settings.phase.eval(-LIGHT.dot(v)) * single, multiple]
}

/// Random texels of the optical-depth LUT checked against direct integration.
const OD_TEXELS: u32 = 2000;
/// Midpoint samples of the reference chord integration (the LUT uses 64).
const OD_REFERENCE_SAMPLES: u32 = 1024;

/// Stored chord-mean densities against `chord_mean_density` at the texels' own rays: (mean, max)
/// absolute error.
fn optical_depth_errors(settings: &OpticalDepthSettings, texels: &[[f32; 4]], rng: &mut SplitMix64) -> (f64, f64) {
    let noise = NoiseVolume::new(settings.seed);
    let [ns, np, nd, nq] = settings.resolution;
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    for _ in 0..OD_TEXELS {
        let pick = |n: u32, rng: &mut SplitMix64| (rng.next_u64() % u64::from(n)) as u32;
        let (i, j, k, l) = (pick(ns, rng), pick(np, rng), pick(nd, rng), pick(nq, rng));
        let centre = |i: u32, n: u32| (i as f32 + 0.5) / n as f32;
        let coords = Vec4::new(centre(i, ns), centre(j, np), centre(k, nd), centre(l, nq));
        let (entry, dir) = optical_depth_ray(coords);
        let reference = chord_mean_density(settings.density_model, &noise, entry, dir, OD_REFERENCE_SAMPLES).mean;
        let stored = texels[(((k + nd * l) * np + j) * ns + i) as usize][0];
        let e = f64::from((stored - reference).abs());
        sum += e;
        max = max.max(e);
    }
    (sum / f64::from(OD_TEXELS), max)
}

pub fn verify(lut: &ScatteringLut, od: &OpticalDepthSettings, od_texels: &[[f32; 4]]) -> anyhow::Result<Verification> {
    let s = &lut.settings;
    let mut rng = SplitMix64(0x5eed);
    let (od_mean_abs_error, od_max_abs_error) = optical_depth_errors(od, od_texels, &mut SplitMix64(0x0d));
    let (smooth, truncated) = s.phase.delta_truncated();
    // Energy through the runtime lookup: single scattering by sampling the phase function
    // (scattering::single_scattering_flux), orders >= 2 by stratified cosine-weighted sampling,
    // flux / pi = 4 pi * mean radiance; plus the unscattered transmission.
    let energy_ratios: Vec<f64> = (0..s.levels)
        .map(|level| {
            let tau = f64::from(s.tau(level));
            // The balance of the delta-truncated particle the tables solve (scattering.rs).
            let single = single_scattering_flux(&smooth, |p, v| (1.0 - truncated) * lut.lookup(tau, p, v, LIGHT)[0]);
            let n = ENERGY_STRATA;
            let mut sum = 0.0;
            for a in 0..n {
                for b in 0..n {
                    let u = [
                        (f64::from(a) + rng.next_f64()) / f64::from(n),
                        rng.next_f64(),
                        (f64::from(b) + rng.next_f64()) / f64::from(n),
                        rng.next_f64(),
                    ];
                    let (p, v) = point_and_view(u);
                    sum += lut.lookup(tau, p, v, LIGHT)[1];
                }
            }
            single + 4.0 * PI * sum / f64::from(n * n) + transmitted_fraction(tau * (1.0 - truncated))
        })
        .collect();
    let energy_ratio =
        energy_ratios.iter().copied().max_by(|a, b| (a - 1.0).abs().total_cmp(&(b - 1.0).abs())).unwrap_or(1.0);

    let mut errors = Vec::new();
    let mut mc_stderr = Vec::new();
    let mut samples = Vec::new();
    while errors.len() < CONFIGURATIONS as usize {
        let u = [rng.next_f64(), rng.next_f64(), rng.next_f64(), rng.next_f64()];
        let (p, v) = point_and_view(u);
        if v.dot(-p) < MIN_VIEW_COSINE {
            continue;
        }
        let tau = TAU_RANGE[0] * (TAU_RANGE[1] / TAU_RANGE[0]).powf(rng.next_f64());
        let seed = rng.next_u64();
        let mc = exit_radiance(tau, s.phase, p, v, LIGHT, MC_PATHS, seed);
        let truth = mc.single + mc.multiple;
        let stderr = (mc.single_stderr.powi(2) + mc.multiple_stderr.powi(2)).sqrt();
        let [lut_single, lut_multiple] = lut_radiance(lut, tau, p, v);
        let rel_error = (lut_single + lut_multiple - truth).abs() / truth;
        errors.push(rel_error);
        mc_stderr.push(stderr / truth);
        samples.push(Sample {
            tau,
            view_cosine: v.dot(-p),
            light_cosine: p.dot(LIGHT),
            scattering_cosine: -LIGHT.dot(v),
            lut_single,
            lut_multiple,
            mc_single: mc.single,
            mc_multiple: mc.multiple,
            mc_rel_stderr: stderr / truth,
            rel_error,
        });
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    Ok(Verification {
        od_mean_abs_error,
        od_max_abs_error,
        energy_ratio,
        energy_ratios,
        ms_mean_rel_error: mean(&errors),
        ms_max_rel_error: errors.iter().copied().fold(0.0, f64::max),
        mc_mean_rel_stderr: mean(&mc_stderr),
        configurations: CONFIGURATIONS,
        samples,
    })
}

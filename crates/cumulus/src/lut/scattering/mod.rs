//! Single- and multiple-scattering LUTs of the homogeneous reference particle (Yusov 2014,
//! "Pre-computed lighting"; method.md §3), with the HPG version's density axis as the particle's
//! optical radius tau, so thin and thick particles are both right.
//!
//! Orders are computed one by one through 4D volume tables (gather J_n, integrate L_n) until the
//! orders still to come (estimated from the ratio of the last two) add less than `tolerance` of
//! the scattered energy. Orders >= 2 are solved for the delta-truncated particle (the droplets'
//! sub-degree forward peak counts as unscattered light, `PhaseFunction::delta_truncated`), single
//! scattering is TMS-corrected (Nakajima and Tanaka 1988). Where `max_orders` stops the series
//! first (thick particles need thousands of orders), the remaining tail is added with the shape of
//! the last order and the size that closes the energy balance: the scattered flux of a
//! non-absorbing particle is exactly the incident flux minus the transmission. The sample instead
//! stops at 18 orders and loses about 46% of the exiting energy.
//!
//! The runtime table (see [`ScatteringLut`]) is a 3D texture `n_theta_s x n_phi x (n_theta_v *
//! levels)`, `Rg16Float`: R = single scattering without the phase function (multiply by
//! `phase(-light . view)`), G = all orders >= 2, per unit sun irradiance, read with manual
//! filtering of the level axis: the levels are a factor 2 apart in tau, and radiance is
//! interpolated across four of them as a cubic in log radiance over log tau ([`mix_levels`]),
//! which is exact for the power laws of thin particles. Linear interpolation of two levels was
//! the largest error of the tables against Monte Carlo (radiance midway between levels 3.5-10%
//! off, against 0.05-0.75%, and 1.9% on the shadowed side at tau 11, for the cubic).

use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};
use cumulus_core::phase::PhaseFunction;
use cumulus_core::scene::LutQuality;
use std::f64::consts::PI;

/// Resolution and convergence settings of the scattering LUTs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScatteringSettings {
    /// Volume (iteration) tables: theta_s, phi, theta_v, r nodes.
    pub volume: [u32; 4],
    /// Runtime surface table: theta_s, phi, theta_v (inward hemisphere) nodes.
    pub surface: [u32; 3],
    /// Optical radii tau_min * 2^k, k = 0..levels.
    pub levels: u32,
    /// Optical radius of the thinnest level.
    pub tau_min: f32,
    /// Most orders summed before the energy-closing tail is added.
    pub max_orders: u32,
    /// An order adding less than this fraction of the scattered energy ends the series.
    pub tolerance: f32,
    /// Segments per chord in the volume passes (the surface pass uses twice as many).
    pub steps: u32,
    pub phase: PhaseFunction,
}

/// Level k has optical radius tau_min * 2^k: thin (0.125) to beyond any cloud particle (256).
const DEFAULT_TAU_MIN: f32 = 0.125;
const DEFAULT_LEVELS: u32 = 12;
/// An order carrying less than this fraction of `tolerance` has converged whatever its ratio to
/// the previous one (at such sizes the f16 tables' rounding dominates the ratio).
const NEGLIGIBLE_ORDER: f64 = 0.05;
/// Largest node count per axis: more buys nothing measurable and would only cost precompute time.
const MAX_NODES: u32 = 256;

impl ScatteringSettings {
    /// Resolution presets. Measured against Monte Carlo with the cloud phase function (HG-Draine,
    /// 20 um) on the 2-core software GPU: accuracy is bought mostly with theta_s resolution (the
    /// shadowed side of thick particles) and view-direction resolution (the forward-peaked
    /// remainder of the phase function), once the level axis is interpolated as a cubic in
    /// log-log (see the module doc); at default quality, mean radiance error 1.8% (max 8.4%,
    /// Monte-Carlo noise 1.1%); the gather runs in 0.6 of its former time under the same load
    /// (the whole set took 59 s before on an idle machine; see `cumulus precompute --json`).
    pub fn for_quality(quality: LutQuality, phase: PhaseFunction) -> Self {
        let (volume, surface, max_orders) = match quality {
            LutQuality::Low => ([12, 7, 12, 10], [16, 9, 8], 32),
            LutQuality::Default => ([40, 13, 24, 24], [32, 17, 16], 40),
            LutQuality::High => ([64, 13, 24, 32], [64, 33, 32], 96),
        };
        Self {
            volume,
            surface,
            levels: DEFAULT_LEVELS,
            tau_min: DEFAULT_TAU_MIN,
            max_orders,
            tolerance: 1e-3,
            steps: 32,
            phase,
        }
    }

    /// Optical radius of level k.
    pub fn tau(&self, level: u32) -> f32 {
        self.tau_min * 2f32.powi(level as i32)
    }

    /// Checks every setting against what the passes and the device allow.
    pub fn validate(&self, limits: &wgpu::Limits) -> Result<()> {
        let invalid = |name: &str, value: String, allowed: String| {
            Err(Error::InvalidParam { name: format!("scattering.{name}"), value, allowed })
        };
        for (name, nodes) in [("volume", &self.volume[..]), ("surface", &self.surface[..])] {
            if nodes.iter().any(|&n| !(2..=MAX_NODES).contains(&n)) {
                return invalid(name, format!("{nodes:?}"), format!("2..={MAX_NODES} nodes per axis"));
            }
        }
        let max3d = limits.max_texture_dimension_3d;
        let volume_depth = self.volume[2] * self.volume[3];
        if volume_depth > max3d {
            return invalid(
                "volume",
                format!("{:?} (packed depth {volume_depth})", self.volume),
                format!("n_theta_v * n_r <= {max3d} (the adapter's 3D texture limit)"),
            );
        }
        if self.volume[1] * self.volume[2] > MAX_POINT_DIRECTIONS {
            return invalid(
                "volume",
                format!("{:?}", self.volume),
                format!("n_phi * n_theta_v <= {MAX_POINT_DIRECTIONS} (directions staged per point)"),
            );
        }
        let weights = self.volume[2] * self.volume[2] * self.volume[1];
        if weights > MAX_KERNEL_WEIGHTS {
            return invalid(
                "volume",
                format!("{:?} ({weights} gather weights)", self.volume),
                format!("n_theta_v^2 * n_phi <= {MAX_KERNEL_WEIGHTS}"),
            );
        }
        let surface_depth = self.surface[2] * self.levels;
        if self.levels == 0 || surface_depth > max3d {
            return invalid(
                "levels",
                self.levels.to_string(),
                format!("at least 1, with n_theta_v * levels <= {max3d} (the adapter's 3D texture limit)"),
            );
        }
        if !(self.tau_min.is_finite() && self.tau_min > 0.0) {
            return invalid("tau_min", self.tau_min.to_string(), "a positive optical radius".into());
        }
        if self.max_orders < 2 {
            return invalid("max_orders", self.max_orders.to_string(), "at least 2".into());
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return invalid("tolerance", self.tolerance.to_string(), "a fraction in (0, 1)".into());
        }
        if !(4..=1024).contains(&self.steps) {
            return invalid("steps", self.steps.to_string(), "4..=1024 segments per chord".into());
        }
        Ok(())
    }
}

/// Mirror of WGSL `ScatteringParams` (scattering_common.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct ScatteringParams {
    volume_size: [u32; 4],
    surface_size: [u32; 4],
    tau: [f32; 4],
    tau_ms: [f32; 4],
    phase: [f32; 4],
    first_level: u32,
    steps: u32,
    order: u32,
    _pad: u32,
}

/// Energy balance of one level, each flux relative to the incident flux (pi for unit irradiance
/// on the unit disk), for the problem solved: the delta-truncated particle (optical radius
/// tau (1 - F), smooth phase function), whose light scattered into the forward peak counts as
/// transmitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelReport {
    pub tau: f32,
    /// Orders computed (1 = single scattering only).
    pub orders: u32,
    /// Whether the series ended by `tolerance` (else `max_orders` and a tail was added).
    pub converged: bool,
    pub single: f64,
    /// Orders 2..=orders.
    pub multiple: f64,
    /// The added tail (0 when converged).
    pub tail: f64,
    /// Transmission of the truncated particle (analytic), forward-peak scattering included.
    pub transmitted: f64,
}

impl LevelReport {
    /// Everything that leaves the particle over what enters it, without the tail.
    pub fn energy_ratio_orders(&self) -> f64 {
        self.single + self.multiple + self.transmitted
    }
    /// The same with the tail: the final tables' energy balance.
    pub fn energy_ratio(&self) -> f64 {
        self.energy_ratio_orders() + self.tail
    }
}

/// The scattering LUTs on the GPU, with a CPU copy and the energy report.
pub struct ScatteringLut {
    pub settings: ScatteringSettings,
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// The runtime table as uploaded, rounded to f16 as the texture holds it: (single,
    /// multiple) per texel, x fastest.
    pub data: Vec<[f32; 2]>,
    pub levels: Vec<LevelReport>,
}

mod lookup;
mod precompute;
mod quadrature;

pub use lookup::*;
pub use precompute::*;
pub use quadrature::*;

#[cfg(test)]
mod tests {
    #[test]
    fn params_match_wgsl() {
        use crate::gpu::shaders::assert_wgsl_layout;
        assert_wgsl_layout!(
            &crate::gpu::shaders::source("scattering_gather"),
            ScatteringParams,
            "ScatteringParams",
            [volume_size, surface_size, tau, tau_ms, phase, first_level, steps, order, _pad,]
        );
    }

    use super::*;

    #[test]
    fn level_stencil_holds_four_levels_around_the_interval() {
        assert_eq!(level_stencil(0.0, 12), (0, 4));
        assert_eq!(level_stencil(0.7, 12), (0, 4));
        assert_eq!(level_stencil(1.5, 12), (0, 4));
        assert_eq!(level_stencil(2.5, 12), (1, 4));
        assert_eq!(level_stencil(10.2, 12), (8, 4));
        assert_eq!(level_stencil(11.0, 12), (8, 4));
        assert_eq!(level_stencil(1.0, 3), (0, 3));
        assert_eq!(level_stencil(0.0, 1), (0, 1));
    }

    #[test]
    fn mix_levels_is_exact_for_power_laws_and_at_the_levels() {
        for power in [0.0, 1.0, 2.0, -0.7] {
            // Level l has tau = 2^l.
            let values: Vec<f64> = (3..7).map(|l| 2f64.powi(l).powf(power) * 0.3).collect();
            for x in [3.0, 3.25, 4.5, 5.9, 6.0] {
                let want = 2f64.powf(x).powf(power) * 0.3;
                let got = mix_levels(&values, 3, x);
                assert!((got - want).abs() < 1e-12 * want, "power {power} x {x}: {got} vs {want}");
            }
        }
        let bent = [0.5, 0.9, 0.2, 0.01];
        for (l, v) in bent.iter().enumerate() {
            assert!((mix_levels(&bent, 0, l as f64) - v).abs() < 1e-12);
        }
    }

    #[test]
    fn mix_levels_falls_back_where_values_are_not_positive() {
        // An outer level underflowed: geometric between the neighbours.
        assert!((mix_levels(&[0.0, 1e-2, 1e-4, 1e-6], 0, 1.5) - 1e-3).abs() < 1e-15);
        // A neighbour underflowed: linear.
        assert!((mix_levels(&[1e-2, 1e-4, 0.0, 0.0], 0, 1.5) - 0.5e-4).abs() < 1e-15);
        assert_eq!(mix_levels(&[0.25], 0, 0.0), 0.25);
        assert!((mix_levels(&[1.0, 4.0], 0, 0.5) - 2.0).abs() < 1e-12);
    }
}

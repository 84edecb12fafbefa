//! CPU ground truth for Cumulus: Monte-Carlo light transport in f64 for the quantities the GPU
//! precomputes, to measure the renderer's LUTs against.
//!
//! - [`sphere`]: one homogeneous sphere lit by a collimated beam, the reference particle of the
//!   scattering LUTs of Yusov 2014 (single and multiple scattering by order, forward energy
//!   balance, analytic transmission).

mod rng;
pub mod sphere;

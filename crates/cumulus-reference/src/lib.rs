//! CPU ground truth for Cumulus: Monte-Carlo light transport in f64 for the quantities the GPU
//! precomputes and for whole frames, to measure the renderer against.
//!
//! - [`sphere`]: one homogeneous sphere lit by a collimated beam, the reference particle of the
//!   scattering LUTs of Yusov 2014 (single and multiple scattering by order, forward energy
//!   balance, analytic transmission).
//! - [`tracer`]: an unbiased volumetric path tracer of a frame: the cloud field's summed
//!   particle density ([`medium`], over a [`bvh`]), all scattering orders, sun, sky, ground and
//!   air ([`environment`]); [`frame`] builds a scene's frame exactly as the renderer sees it.
//! - [`metrics`]: relMSE, MAPE, RMSE and HDR-FLIP between images.

pub mod bvh;
pub mod environment;
pub mod frame;
pub mod medium;
pub mod metrics;
pub mod rng;
pub mod sphere;
pub mod tracer;

pub use rng::Pcg32;

//! Plain data shared by the GPU renderer (`cumulus`) and the CPU ground truth: scene description
//! and CPU twins of the shader maths. No GPU dependency, so the reference path tracer and the tests
//! can use it without a device.

pub mod atmosphere;
pub mod display;
pub mod field;
pub mod noise;
pub mod particle;
pub mod phase;
pub mod rng;
pub mod scene;

pub use scene::{Scene, SceneError};

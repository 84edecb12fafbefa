//! GPU plumbing shared by every pass: device choice, WGSL assembly, timestamp timing, readback.

mod context;
pub mod readback;
pub mod shaders;
mod timer;

pub use context::{AdapterChoice, GpuContext};
pub use shaders::ComputeShader;
pub use readback::read_texture_rgba32f;
pub use readback::read_texture_rgba16f;
pub use timer::{PassTiming, Timer, TimingMode};

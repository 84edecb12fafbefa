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

/// Bytes of a texture's first mip level (every texture here has one).
pub fn texture_bytes(texture: &wgpu::Texture) -> u64 {
    let size = texture.size();
    let texel = u64::from(texture.format().block_copy_size(None).unwrap_or(4));
    texel * u64::from(size.width) * u64::from(size.height) * u64::from(size.depth_or_array_layers)
}

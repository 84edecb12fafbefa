//! GPU plumbing shared by every pass: device choice, WGSL assembly, timestamp timing, readback.

mod context;
pub mod readback;
pub mod shaders;
mod timer;

pub use context::{AdapterChoice, GpuContext};
pub use readback::read_texture_rgba16f;
pub use readback::read_texture_rgba32f;
pub use shaders::ComputeShader;
pub use timer::{PassTiming, Timer, TimingMode};

/// Runs `create` (resource creation, or work that uses what it created) inside out-of-memory
/// and validation error scopes, so a failed allocation is an [`crate::Error`] naming `what`
/// (with the image size the caller puts in it) instead of the device's uncaptured-error panic.
/// A validation error there (an allocation beyond a limit the checks did not foresee, or the
/// use of a resource that failed) is reported as [`crate::Error::Gpu`].
pub fn scoped<T>(
    device: &wgpu::Device,
    what: impl FnOnce() -> String,
    create: impl FnOnce() -> crate::Result<T>,
) -> crate::Result<T> {
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let out_of_memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let result = create();
    let oom = pollster::block_on(out_of_memory.pop());
    let invalid = pollster::block_on(validation.pop());
    if let Some(error) = oom {
        return Err(crate::Error::OutOfMemory { what: what(), message: error.to_string() });
    }
    if let Some(error) = invalid {
        return Err(crate::Error::Gpu { context: what(), message: error.to_string() });
    }
    result
}

/// Bytes of a texture's first mip level (every texture here has one).
pub fn texture_bytes(texture: &wgpu::Texture) -> u64 {
    let size = texture.size();
    let texel = u64::from(texture.format().block_copy_size(None).unwrap_or(4));
    texel * u64::from(size.width) * u64::from(size.height) * u64::from(size.depth_or_array_layers)
}

/// A 2D render target written by compute passes and read by later ones (and by readback):
/// one mip, storage + texture binding + copy source.
pub fn storage_texture_2d(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 2],
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    storage_texture(device, label, [size[0], size[1], 1], wgpu::TextureDimension::D2, format)
}

/// A 2D array storage texture of `size[2]` layers that passes also sample, of the same kind.
pub fn storage_texture_2d_array(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 3],
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    storage_texture(device, label, size, wgpu::TextureDimension::D2, format)
}

/// A 3D storage texture that passes also sample (a froxel volume), of the same kind.
pub fn storage_texture_3d(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 3],
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    storage_texture(device, label, size, wgpu::TextureDimension::D3, format)
}

fn storage_texture(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 3],
    dimension: wgpu::TextureDimension,
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
        mip_level_count: 1,
        sample_count: 1,
        dimension,
        format,
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

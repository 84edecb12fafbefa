//! Shared by the GPU integration tests.

use cumulus::gpu::GpuContext;

/// A device, or `None` when CUMULUS_SKIP_GPU_TESTS=1 and none exists (otherwise no adapter fails).
pub fn context() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) if std::env::var("CUMULUS_SKIP_GPU_TESTS").as_deref() == Ok("1") => {
            eprintln!("skipping GPU test: {e}");
            None
        }
        Err(e) => panic!("{e} (set CUMULUS_SKIP_GPU_TESTS=1 to skip GPU tests)"),
    }
}

/// A `size` texture of `format` for a test's targets. Not every test binary that shares this
/// module draws into its own targets.
#[allow(dead_code)]
pub fn texture(
    ctx: &GpuContext,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    size: [u32; 2],
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cumulus.test.target"),
        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// The particle LUTs' store the tests share with the command line (`cumulus_io::lut_cache`:
/// `CUMULUS_CACHE_DIR`, else the user's cache folder; building the LUTs takes minutes).
#[allow(dead_code)]
pub fn luts() -> cumulus::LutStore {
    cumulus_io::lut_cache::store()
}

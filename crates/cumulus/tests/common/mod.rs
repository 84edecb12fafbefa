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

/// A storage buffer of `contents` a WGSL harness reads.
#[allow(dead_code)]
pub fn storage(ctx: &GpuContext, contents: &[u8]) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("cumulus.test.input"),
        contents,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM,
    })
}

/// A storage buffer of `bytes` a WGSL harness writes and the test reads back.
#[allow(dead_code)]
pub fn output(ctx: &GpuContext, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cumulus.test.output"),
        size: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// Runs a test's WGSL harness (entry point `main`, `#import`s resolved, group 0 bound to
/// `resources` by binding index) over `workgroups` workgroups, then reads `output` back.
#[allow(dead_code)]
pub fn run_harness<T: bytemuck::Pod>(
    ctx: &GpuContext,
    src: &str,
    resources: &[(u32, wgpu::BindingResource<'_>)],
    workgroups: u32,
    output: &wgpu::Buffer,
) -> Vec<T> {
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("cumulus.test.harness"),
        source: wgpu::ShaderSource::Wgsl(cumulus::gpu::shaders::assemble(src).into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("cumulus.test.harness"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
        .iter()
        .map(|(binding, resource)| wgpu::BindGroupEntry { binding: *binding, resource: resource.clone() })
        .collect();
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("cumulus.test.harness"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, Some(&group), &[]);
        pass.dispatch_workgroups(workgroups, 1, 1);
    }
    ctx.queue.submit([encoder.finish()]);
    let bytes = cumulus::gpu::readback::read_buffer(device, &ctx.queue, output, 0, output.size()).expect("readback");
    bytemuck::pod_collect_to_vec(&bytes)
}

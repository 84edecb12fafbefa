//! 1 x 1 stand-ins for the resources a frame does not use: the compose pass writes an output only
//! when it has the image's size, reads the caller's depth only when the caller-depth uniform
//! enables it, and reads shadows and cloud targets meaning "no clouds" when there are none.

use crate::embed::CallerDepthUniform;
use crate::light::{LightUniform, ShadowInputs};
use wgpu::util::DeviceExt;

pub struct StandIns {
    pub ldr: wgpu::TextureView,
    pub hdr: wgpu::TextureView,
    pub linear: wgpu::TextureView,
    /// A caller depth buffer (`CallerDepthUniform::NONE` disables it).
    pub depth: wgpu::TextureView,
    /// `CallerDepthUniform::NONE`.
    pub no_caller: wgpu::Buffer,
    /// A light uniform with map size 0, zero bounds and a 1 x 1 transmittance map: no shadows.
    light_uniform: wgpu::Buffer,
    light_bounds: wgpu::Buffer,
    light_map: wgpu::TextureView,
    /// Cloud radiance + transmittance and depth targets of another size than the image: no clouds.
    pub no_cloud: wgpu::TextureView,
    pub no_cloud_depth: wgpu::TextureView,
    pub bytes: u64,
}

impl StandIns {
    pub fn new(device: &wgpu::Device) -> Self {
        let storage = |format| {
            crate::gpu::storage_texture_2d(device, "cumulus.stand_in", [1, 1], format).create_view(&Default::default())
        };
        let sampled = |label, format| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: 1 },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let uniform = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let no_caller = uniform(
            "cumulus.caller_depth.none",
            bytemuck::bytes_of(&CallerDepthUniform::NONE),
            wgpu::BufferUsages::UNIFORM,
        );
        let light_uniform = uniform(
            "cumulus.no_shadows.uniform",
            bytemuck::bytes_of(&<LightUniform as bytemuck::Zeroable>::zeroed()),
            wgpu::BufferUsages::UNIFORM,
        );
        let light_bounds = uniform("cumulus.no_shadows.bounds", &[0; 32], wgpu::BufferUsages::STORAGE);
        let bytes = 4 + 16 + 8 + 4 + no_caller.size();
        Self {
            ldr: storage(crate::renderer::LDR_FORMAT),
            hdr: storage(crate::renderer::HDR_FORMAT),
            linear: storage(crate::renderer::LINEAR_FORMAT),
            depth: sampled("cumulus.stand_in.depth", wgpu::TextureFormat::Depth32Float),
            no_caller,
            light_uniform,
            light_bounds,
            light_map: sampled("cumulus.no_shadows.map", wgpu::TextureFormat::R32Float),
            no_cloud: sampled("cumulus.no_clouds.radiance", crate::raster::CLOUD_FORMAT),
            no_cloud_depth: sampled("cumulus.no_clouds.depth", crate::raster::CLOUD_DEPTH_FORMAT),
            bytes,
        }
    }

    /// Shadow inputs meaning "no clouds".
    pub fn no_shadows(&self) -> ShadowInputs<'_> {
        ShadowInputs { uniform: &self.light_uniform, bounds: &self.light_bounds, map: &self.light_map }
    }
}

//! Compose pass: exposure and tonemapping of the HDR target into 8-bit sRGB.

use crate::atmosphere::AtmosphereResources;
use crate::gpu::{ComputeShader, Timer};

pub struct ComposePass {
    shader: ComputeShader,
    inputs: wgpu::BindGroup,
}

impl ComposePass {
    pub fn new(device: &wgpu::Device, atmosphere: &AtmosphereResources) -> Self {
        let shader = ComputeShader::new(device, "compose");
        let inputs = atmosphere.bind_group0(device, &shader);
        Self { shader, inputs }
    }

    /// Group 1: the HDR input and the `Rgba8Unorm` storage output.
    pub fn bind_targets(&self, device: &wgpu::Device, hdr: &wgpu::TextureView, ldr: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("compose"),
            layout: &self.shader.pipeline.get_bind_group_layout(1),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(hdr) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(ldr) },
            ],
        })
    }

    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer, targets: &wgpu::BindGroup, size: [u32; 2]) {
        self.shader.dispatch(encoder, timer, &[&self.inputs, targets], [size[0].div_ceil(8), size[1].div_ceil(8), 1]);
    }
}

//! Sky pass: sky, sun disk and sunlit ground into the linear HDR target.

use crate::atmosphere::{output_bind_group, AtmosphereResources};
use crate::gpu::{ComputeShader, Timer};

pub struct SkyPass {
    shader: ComputeShader,
    inputs: wgpu::BindGroup,
}

impl SkyPass {
    pub fn new(device: &wgpu::Device, atmosphere: &AtmosphereResources) -> Self {
        let shader = ComputeShader::new(device, "sky");
        let inputs = atmosphere.bind_group0(device, &shader);
        Self { shader, inputs }
    }

    /// Output bind group for an HDR target (`Rgba32Float` storage texture).
    pub fn bind_target(&self, device: &wgpu::Device, hdr: &wgpu::TextureView) -> wgpu::BindGroup {
        output_bind_group(device, &self.shader, hdr)
    }

    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer, target: &wgpu::BindGroup, size: [u32; 2]) {
        self.shader.dispatch(encoder, timer, &[&self.inputs, target], [size[0].div_ceil(8), size[1].div_ceil(8), 1]);
    }
}

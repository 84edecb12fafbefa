//! The compose pass: sky, sun disk and sunlit ground, the clouds, their shadows and light
//! shafts composed over them, exposed and tonemapped (`compose.wgsl`, with the tonemappers of
//! `tonemap.wgsl`) (or, where the caller's depth buffer has geometry, the clouds in front of it).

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

    /// Output bind group (compose.wgsl group 1): the display-encoded `Rgba8Unorm`, absolute
    /// `Rgba32Float` and exposed `Rgba16Float` targets (each written when it has the image's
    /// size), the caller-depth uniform and the caller's depth view.
    pub fn bind_outputs(
        &self,
        device: &wgpu::Device,
        outputs: [&wgpu::TextureView; 3],
        caller: &wgpu::Buffer,
        caller_depth: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        let [ldr, hdr, linear] = outputs;
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cumulus.sky.outputs"),
            layout: &self.shader.pipeline.get_bind_group_layout(1),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(ldr) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(hdr) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(linear) },
                wgpu::BindGroupEntry { binding: 3, resource: caller.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(caller_depth) },
            ],
        })
    }

    /// Cloud bind group: a light uniform, its bounds buffer and transmittance map (see
    /// `light::ShadowInputs`), and the clouds' radiance + transmittance and depth targets (any
    /// size other than the image's: no clouds).
    pub fn bind_clouds(
        &self,
        device: &wgpu::Device,
        shadows: &crate::light::ShadowInputs<'_>,
        clouds: (&wgpu::TextureView, &wgpu::TextureView),
        shafts: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cumulus.sky.shadows"),
            layout: &self.shader.pipeline.get_bind_group_layout(2),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: shadows.uniform.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: shadows.bounds.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(shadows.map) },
                wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(clouds.0) },
                wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(clouds.1) },
                wgpu::BindGroupEntry { binding: 5, resource: shafts.as_entire_binding() },
            ],
        })
    }

    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        target: &wgpu::BindGroup,
        shadows: &wgpu::BindGroup,
        size: [u32; 2],
    ) {
        self.shader.dispatch(
            encoder,
            timer,
            &[&self.inputs, target, shadows],
            [size[0].div_ceil(8), size[1].div_ceil(8), 1],
        );
    }
}

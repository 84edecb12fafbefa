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
        use wgpu::BindingResource::TextureView;
        self.shader.bind_group(
            device,
            1,
            &[
                (0, TextureView(ldr)),
                (1, TextureView(hdr)),
                (2, TextureView(linear)),
                (3, caller.as_entire_binding()),
                (4, TextureView(caller_depth)),
            ],
        )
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
        use wgpu::BindingResource::TextureView;
        self.shader.bind_group(
            device,
            2,
            &[
                (0, shadows.uniform.as_entire_binding()),
                (1, shadows.bounds.as_entire_binding()),
                (2, TextureView(shadows.map)),
                (3, TextureView(clouds.0)),
                (4, TextureView(clouds.1)),
                (5, shafts.as_entire_binding()),
            ],
        )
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

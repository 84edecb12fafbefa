//! The embedding pass: draws a finished frame into the caller's colour target, blended over the
//! caller's colour where the caller has geometry (`embed.wgsl`, a fullscreen render pass: the
//! portable way to write sRGB formats).

use crate::gpu::Timer;

/// Render pipelines of the embedding pass, one per colour-target format (built when a target of
/// that format is configured),
/// sharing one layout (from the pass's reflected bindings): the finished frame it draws.
pub struct EmbedPass {
    layout: crate::gpu::shaders::PassLayout,
    pipelines: Vec<(wgpu::TextureFormat, wgpu::RenderPipeline)>,
}

impl EmbedPass {
    pub fn new(device: &wgpu::Device) -> Self {
        // Both values of DECODE_SRGB_VALUE bind the same table.
        let layout = crate::gpu::shaders::PassLayout::new(device, "embed", &[]);
        Self { layout, pipelines: Vec::new() }
    }

    /// The pass's input group for `source` (the compose pass's output, the target's size): built
    /// with the image targets, whatever colour target it is drawn into.
    pub fn bind_source(&self, device: &wgpu::Device, source: &wgpu::TextureView) -> wgpu::BindGroup {
        self.layout.bind_group(device, 0, &[(0, wgpu::BindingResource::TextureView(source))])
    }

    /// Builds the pipeline drawing into `format` targets, unless it exists.
    pub fn add_format(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat) {
        if self.pipelines.iter().any(|(f, _)| *f == format) {
            return;
        }
        let decode = if format.is_srgb() { "true" } else { "false" };
        let src = crate::gpu::shaders::source_with("embed", &[("DECODE_SRGB_VALUE", decode)]);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("embed"),
            source: wgpu::ShaderSource::Wgsl(src.into()),
        });
        // Straight alpha: colour = src a + dst (1 - a); the target's alpha accumulates coverage.
        let blend = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::SrcAlpha,
                dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("embed"),
            layout: Some(&self.layout.pipeline),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: Some(blend),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        self.pipelines.push((format, pipeline));
    }

    /// Records the pass: the frame `source` binds ([`EmbedPass::bind_source`]) drawn into `color`.
    ///
    /// # Panics
    /// If no pipeline was built for `color`'s format ([`EmbedPass::add_format`]).
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        source: &wgpu::BindGroup,
        color: &wgpu::Texture,
    ) {
        let format = color.format();
        let (_, pipeline) =
            self.pipelines.iter().find(|(f, _)| *f == format).expect("EmbedPass::add_format before encode");
        let view = color.create_view(&Default::default());
        let timestamp_writes = timer.begin_render_pass("embed", encoder);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("embed"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, Some(source), &[]);
            pass.draw(0..3, 0..1);
        }
        timer.end_pass(encoder);
    }
}

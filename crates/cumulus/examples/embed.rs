//! Embedding the renderer in a plain wgpu program: the application owns its colour target
//! (`Rgba8UnormSrgb`) and depth buffer (`Depth32Float`), draws its own geometry (a tower
//! reaching into the cloud layer and a few buildings) with the scene's camera, then lets the
//! `Renderer` draw sky and clouds into the same target, hidden by the geometry where it is nearer
//! and over it where clouds are nearer. Headless: the frame is read back and written as a PNG.
//!
//! `cargo run --release -p cumulus --example embed -- [out.png]`

use cumulus::gpu::{GpuContext, Timer};
use cumulus::{CallerDepth, DepthProjection, FrameTarget, LutStore, Renderer};
use cumulus_core::Scene;
use wgpu::util::DeviceExt;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Flat-shaded boxes lit by the scene's sun: the application's own rendering.
const GEOMETRY_WGSL: &str = r"
struct Uniforms { view_proj: mat4x4f, sun: vec4f }
@group(0) @binding(0) var<uniform> u: Uniforms;
struct Out { @builtin(position) position: vec4f, @location(0) colour: vec3f }
@vertex
fn vs_main(@location(0) position: vec3f, @location(1) normal: vec3f, @location(2) albedo: vec3f) -> Out {
    let lambert = max(dot(normal, u.sun.xyz), 0.0);
    return Out(u.view_proj * vec4f(position, 1.0), albedo * (0.25 + 0.75 * lambert));
}
@fragment
fn fs_main(v: Out) -> @location(0) vec4f {
    return vec4f(v.colour, 1.0);
}
";

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    albedo: [f32; 3],
}

/// The 36 vertices of an axis-aligned box standing on the ground at (x, z), `size` metres.
fn cuboid(x: f32, z: f32, size: [f32; 3], albedo: [f32; 3], out: &mut Vec<Vertex>) {
    let (lo, hi) = ([x - size[0] / 2.0, 0.0, z - size[2] / 2.0], [x + size[0] / 2.0, size[1], z + size[2] / 2.0]);
    let corner = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    // Faces as corner indices (counter-clockwise seen from outside) and their normals.
    let faces: [([usize; 4], [f32; 3]); 6] = [
        ([0, 4, 6, 2], [-1.0, 0.0, 0.0]),
        ([1, 3, 7, 5], [1.0, 0.0, 0.0]),
        ([0, 1, 5, 4], [0.0, -1.0, 0.0]),
        ([2, 6, 7, 3], [0.0, 1.0, 0.0]),
        ([0, 2, 3, 1], [0.0, 0.0, -1.0]),
        ([4, 5, 7, 6], [0.0, 0.0, 1.0]),
    ];
    for (quad, normal) in faces {
        for i in [0, 1, 2, 0, 2, 3] {
            out.push(Vertex { position: corner(quad[i]), normal, albedo });
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "embed.png".into());
    let ctx = GpuContext::new()?;
    let (device, queue) = (&ctx.device, &ctx.queue);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let scene = Scene::load(
        std::path::Path::new(path),
        &["camera.size=[640,360]".into(), "clouds.lut_quality=\"low\"".into()],
    )?;
    let size = scene.camera.size;

    // The application's targets.
    let texture = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("app target"),
            size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    use wgpu::TextureUsages as U;
    let color = texture(COLOR_FORMAT, U::RENDER_ATTACHMENT | U::COPY_SRC);
    let depth = texture(DEPTH_FORMAT, U::RENDER_ATTACHMENT | U::TEXTURE_BINDING);

    // Its geometry, seen with the scene's camera: a 4 km tower 6 km ahead (the cloud base is at
    // 1.5 km), and buildings nearer by.
    let projection = DepthProjection { near_m: 1.0, far_m: 50_000.0, reversed_z: false };
    let view_proj = cumulus::embed::view_projection(&scene, size, &projection);
    let mut vertices = Vec::new();
    cuboid(300.0, -6000.0, [400.0, 4000.0, 400.0], [0.8, 0.35, 0.3], &mut vertices);
    cuboid(-700.0, -1500.0, [150.0, 250.0, 150.0], [0.5, 0.5, 0.55], &mut vertices);
    cuboid(-300.0, -1200.0, [120.0, 160.0, 120.0], [0.6, 0.55, 0.45], &mut vertices);
    cuboid(900.0, -2500.0, [250.0, 500.0, 250.0], [0.35, 0.45, 0.6], &mut vertices);
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("app vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let sun = scene.sun.direction();
    let mut uniforms = view_proj.to_cols_array().to_vec();
    uniforms.extend([sun.x, sun.y, sun.z, 0.0]);
    let uniform_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("app uniforms"),
        contents: bytemuck::cast_slice(&uniforms),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("app geometry"),
        source: wgpu::ShaderSource::Wgsl(GEOMETRY_WGSL.into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("app geometry"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
            })],
        },
        primitive: wgpu::PrimitiveState { cull_mode: Some(wgpu::Face::Back), ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(COLOR_FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("app uniforms"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniform_buffer.as_entire_binding() }],
    });

    let mut renderer = Renderer::new(device);
    renderer.prepare(device, queue, &scene, size, &mut LutStore::new(None))?;
    loop {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("app frame") });
        {
            let color_view = color.create_view(&Default::default());
            let depth_view = depth.create_view(&Default::default());
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("app geometry"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, Some(&bind_group), &[]);
            pass.set_vertex_buffer(0, vertex_buffer.slice(..));
            pass.draw(0..vertices.len() as u32, 0..1);
        }
        // Sky and clouds into the application's target, behind and in front of its geometry.
        let target = FrameTarget { color: &color, depth: Some(CallerDepth { texture: &depth, projection }) };
        renderer.configure_target(device, &target)?;
        renderer.render_to(&mut encoder, &mut Timer::disabled(), &target)?;
        queue.submit([encoder.finish()]);
        // The first frame may find the tile lists too small; for this one exact image they grow
        // and the frame is redrawn (a frame loop calls `configure` each frame instead, which
        // grows them from counts read back late, without waiting).
        if !renderer.grow_overflowed(device, queue)? {
            break;
        }
    }
    let pixels = cumulus::gpu::readback::read_texture_bytes(device, queue, &color)?;
    image::save_buffer(&out, &pixels, size[0], size[1], image::ExtendedColorType::Rgba8)?;
    println!("wrote {out} ({}x{}) on {}", size[0], size[1], ctx.info.name);
    Ok(())
}

//! No banding in the 8-bit display image: `dither_8bit` (src/compose/tonemap.wgsl) before the
//! quantisation, on a synthetic gradient through the same WGSL function and store, and on the
//! renderer's clear sky, both its own 8-bit image and through `render_to` into an sRGB target
//! (whose hardware re-encodes the dithered codes).

use cumulus::gpu::{GpuContext, Timer};
use cumulus::{FrameTarget, Renderer};
use cumulus_core::Scene;

mod common;

use common::texture;

/// A wide, short image: long rows of a smooth gradient.
const SIZE: [u32; 2] = [1920, 64];
/// Longest run of equal codes along a row that ±1-code triangular dither allows here: at a code's
/// centre a pixel keeps it with probability 3/4, so a run of 64 has probability 0.75^63 ≈ 1e-8
/// per start (about 1e-3 over the image). Without dither the gradient below holds each code for
/// about 250 pixels.
const MAX_RUN: usize = 64;

/// The test entry point, appended to tonemap.wgsl: a horizontal gradient of display-encoded
/// values from `LOW` over `SPAN`, dithered and stored as Rgba8Unorm like the compose pass's output.
const ENTRY_POINT: &str = r"
@group(0) @binding(0) var out: texture_storage_2d<rgba8unorm, write>;

const LOW: f32 = 0.30;
const SPAN: f32 = 0.03;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(out);
    if any(id.xy >= size) {
        return;
    }
    let v = LOW + SPAN * (f32(id.x) + 0.5) / f32(size.x);
    textureStore(out, id.xy, vec4<f32>(dither_8bit(vec3<f32>(v), id.xy), 1.0));
}
";
const LOW: f64 = 0.30;
const SPAN: f64 = 0.03;

/// The synthetic gradient through `dither_8bit`, RGBA8 bytes.
fn dithered_gradient(ctx: &GpuContext) -> Vec<u8> {
    let src = format!("{}\n{ENTRY_POINT}", include_str!("../src/compose/tonemap.wgsl"));
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("cumulus.test.dither"),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("cumulus.test.dither"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    use wgpu::TextureUsages as U;
    let out = texture(ctx, wgpu::TextureFormat::Rgba8Unorm, U::STORAGE_BINDING | U::COPY_SRC, SIZE);
    let view = out.create_view(&Default::default());
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("cumulus.test.dither"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) }],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, Some(&group), &[]);
        pass.dispatch_workgroups(SIZE[0].div_ceil(8), SIZE[1].div_ceil(8), 1);
    }
    ctx.queue.submit([encoder.finish()]);
    cumulus::gpu::readback::read_texture_bytes(device, &ctx.queue, &out).expect("readback")
}

/// The longest run of equal values of channel `c` along any row of RGBA8 `bytes`.
fn longest_row_run(bytes: &[u8], c: usize) -> usize {
    let w = SIZE[0] as usize;
    bytes
        .chunks_exact(4 * w)
        .map(|row| {
            let (mut best, mut run) = (1, 1);
            for x in 1..w {
                run = if row[4 * x + c] == row[4 * (x - 1) + c] { run + 1 } else { 1 };
                best = best.max(run);
            }
            best
        })
        .max()
        .unwrap_or(0)
}

#[test]
fn a_dithered_gradient_has_no_bands_and_keeps_its_mean() {
    let Some(ctx) = common::context() else { return };
    let bytes = dithered_gradient(&ctx);
    let run = longest_row_run(&bytes, 0);
    eprintln!(
        "longest run of equal codes: {run} pixels (undithered: about {:.0})",
        f64::from(SIZE[0]) / (SPAN * 255.0)
    );
    assert!(run <= MAX_RUN, "a run of {run} equal pixels: banding");
    // Unbiased: over each 64-column strip (4096 pixels, standard error ~0.008 code) the mean code
    // is the gradient's mean value.
    let (w, h) = (SIZE[0] as usize, SIZE[1] as usize);
    let mut worst: f64 = 0.0;
    for strip in 0..w / 64 {
        let (mut sum, mut truth) = (0.0, 0.0);
        for y in 0..h {
            for x in strip * 64..(strip + 1) * 64 {
                sum += f64::from(bytes[4 * (y * w + x)]);
                truth += (LOW + SPAN * (x as f64 + 0.5) / w as f64) * 255.0;
            }
        }
        worst = worst.max(((sum - truth) / (64 * h) as f64).abs());
    }
    eprintln!("largest strip bias: {worst:.4} codes");
    assert!(worst < 0.05, "dithered mean off by {worst} codes");
    // Stable per pixel: the same frame twice is the same bytes.
    assert_eq!(bytes, dithered_gradient(&ctx));
}

fn clear_sky() -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    // Looking up at the clear sky, whose radiance changes slowly across each row.
    let sets = ["clouds.enabled=false", "camera.pitch_deg=60", "camera.fov_y_deg=20"].map(str::to_owned);
    Scene::load(std::path::Path::new(path), &sets).expect("default scene loads")
}

#[test]
fn the_clear_sky_shows_no_bands_in_8_bit_outputs() {
    let Some(ctx) = common::context() else { return };
    let scene = clear_sky();
    let own = cumulus::render_image(&ctx, &scene, SIZE, &mut common::luts()).expect("renders");
    let own: Vec<u8> = own.ldr.iter().flatten().copied().collect();
    // Into a caller's sRGB target: decoded by the embedding pass, re-encoded by the hardware.
    let srgb = {
        use wgpu::TextureUsages as U;
        let color = texture(&ctx, wgpu::TextureFormat::Rgba8UnormSrgb, U::RENDER_ATTACHMENT | U::COPY_SRC, SIZE);
        let mut r = Renderer::new(&ctx.device);
        r.prepare(&ctx.device, &ctx.queue, &scene, SIZE, &mut common::luts()).unwrap();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        let target = FrameTarget { color: &color, depth: None };
        r.configure_target(&ctx.device, &target).unwrap();
        r.render_to(&mut encoder, &mut Timer::disabled(), &target).unwrap();
        ctx.queue.submit([encoder.finish()]);
        cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, &color).unwrap()
    };
    for (name, bytes) in [("render_image", &own), ("Rgba8UnormSrgb target", &srgb)] {
        for c in 0..3 {
            let run = longest_row_run(bytes, c);
            eprintln!("{name}, channel {c}: longest run {run}");
            assert!(run <= MAX_RUN, "{name}, channel {c}: a run of {run} equal pixels");
        }
    }
}

/// The CPU twin of the display transform (`cumulus_core::display`, which shows path-traced
/// references and contact sheets) gives the renderer's own 8-bit image from its radiance, under
/// every tonemapper: a default frame with sun, clouds, ground and sky, codes within one of each
/// other (f32 rounding next to a code's edge), most of them equal.
#[test]
fn the_cpu_display_transform_is_the_compose_pass_s() {
    let Some(ctx) = common::context() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let mut luts = common::luts();
    for tonemapper in cumulus_core::scene::Tonemapper::ALL {
        let sets = [format!("render.tonemapper=\"{}\"", tonemapper.name()), "clouds.lut_quality=\"low\"".into()];
        let scene = Scene::load(std::path::Path::new(path), &sets).expect("default scene loads");
        let size = [96, 54];
        let image = cumulus::render_image(&ctx, &scene, size, &mut luts).expect("renders");
        let rgb: Vec<[f32; 3]> = image.hdr.iter().map(|p| [p[0], p[1], p[2]]).collect();
        let cpu = cumulus_core::display::display_pixels(&rgb, size[0], &scene.render);
        let (mut worst, mut equal) = (0, 0);
        for (a, b) in cpu.iter().zip(&image.ldr) {
            let d = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
            worst = worst.max(d);
            equal += usize::from(d == 0);
        }
        let share = equal as f64 / cpu.len() as f64;
        eprintln!("{}: largest difference {worst} codes, {:.1} % of pixels equal", tonemapper.name(), 100.0 * share);
        assert!(worst <= 1, "{}: the CPU display differs by {worst} codes", tonemapper.name());
        assert!(share > 0.95, "{}: only {:.1} % of pixels equal", tonemapper.name(), 100.0 * share);
    }
}

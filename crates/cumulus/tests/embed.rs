//! The library API's embedding: `Renderer::render_to` into a caller's colour target, honouring
//! the caller's depth buffer (which hides what lies behind the caller's geometry, and keeps the
//! caller's colour there under the clouds in front of it).

use cumulus::gpu::{GpuContext, Timer};
use cumulus::{CallerDepth, DepthProjection, FrameTarget, Renderer};
use cumulus_core::Scene;
use cumulus_core::field::Particle;
use glam::Vec3;

mod common;

use common::texture;

const SIZE: [u32; 2] = [160, 90];
/// The caller's colour under its geometry (sRGB bytes).
const CALLER: [u8; 4] = [200, 40, 160, 255];

fn scene(extra: &[&str]) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    let mut sets = vec!["clouds.lut_quality=low".to_owned()];
    sets.extend(extra.iter().map(|s| (*s).to_owned()));
    Scene::load(std::path::Path::new(path), &sets).expect("default scene loads")
}

/// The caller's colour target, filled with `CALLER`.
fn caller_colour(ctx: &GpuContext) -> wgpu::Texture {
    use wgpu::TextureUsages as U;
    let t = texture(ctx, wgpu::TextureFormat::Rgba8UnormSrgb, U::RENDER_ATTACHMENT | U::COPY_SRC | U::COPY_DST, SIZE);
    let pixels: Vec<u8> = (0..SIZE[0] * SIZE[1]).flat_map(|_| CALLER).collect();
    write(ctx, &t, &pixels, 4);
    t
}

fn write(ctx: &GpuContext, t: &wgpu::Texture, bytes: &[u8], texel: u32) {
    ctx.queue.write_texture(
        t.as_image_copy(),
        bytes,
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(SIZE[0] * texel), rows_per_image: None },
        wgpu::Extent3d { width: SIZE[0], height: SIZE[1], depth_or_array_layers: 1 },
    );
}

/// Depth value (standard z, WebGPU range) of view-space distance `z` under `p`.
fn depth_of(p: &DepthProjection, z: f32) -> f32 {
    p.far_m * (z - p.near_m) / (z * (p.far_m - p.near_m))
}

/// A `Depth16Unorm` caller depth buffer (writable by copies, unlike `Depth32Float`) holding
/// `depth(x, y)`.
fn caller_depth(ctx: &GpuContext, depth: impl Fn(u32, u32) -> f32) -> wgpu::Texture {
    use wgpu::TextureUsages as U;
    let t = texture(ctx, wgpu::TextureFormat::Depth16Unorm, U::TEXTURE_BINDING | U::COPY_DST, SIZE);
    let values: Vec<u16> = (0..SIZE[1])
        .flat_map(|y| (0..SIZE[0]).map(move |x| (x, y)))
        .map(|(x, y)| (depth(x, y).clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect();
    write(ctx, &t, bytemuck::cast_slice(&values), 2);
    t
}

/// Renders `scene` (or `particles` in it) into a fresh caller target with `depth`; the bytes.
fn render_into(
    ctx: &GpuContext,
    scene: &Scene,
    particles: Option<&[Particle]>,
    depth: Option<(&wgpu::Texture, DepthProjection)>,
) -> Vec<u8> {
    let mut r = Renderer::new(&ctx.device);
    match particles {
        Some(p) => r.prepare_with_particles(&ctx.device, &ctx.queue, scene, SIZE, &mut common::luts(), p).unwrap(),
        None => r.prepare(&ctx.device, &ctx.queue, scene, SIZE, &mut common::luts()).unwrap(),
    }
    let color = caller_colour(ctx);
    loop {
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        let target = FrameTarget {
            color: &color,
            depth: depth.map(|(texture, projection)| CallerDepth { texture, projection }),
        };
        r.configure_target(&ctx.device, &target).unwrap();
        r.render_to(&mut encoder, &mut Timer::disabled(), &target).unwrap();
        ctx.queue.submit([encoder.finish()]);
        if particles.is_some() || !r.grow_overflowed(&ctx.device, &ctx.queue).unwrap() {
            break;
        }
    }
    cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, &color).unwrap()
}

fn px(img: &[u8], x: u32, y: u32) -> [u8; 4] {
    let i = 4 * (y * SIZE[0] + x) as usize;
    [img[i], img[i + 1], img[i + 2], img[i + 3]]
}

/// Largest per-channel difference (RGB) over the pixels `keep` selects.
fn max_diff(a: &[u8], b: &[u8], keep: impl Fn(u32, u32) -> bool) -> u8 {
    let mut worst = 0;
    for y in 0..SIZE[1] {
        for x in (0..SIZE[0]).filter(|&x| keep(x, y)) {
            let (p, q) = (px(a, x, y), px(b, x, y));
            worst = (0..3).map(|k| p[k].abs_diff(q[k])).fold(worst, u8::max);
        }
    }
    worst
}

#[test]
fn without_caller_geometry_the_frame_is_the_renderers_own() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&[]);
    // The renderer's own 8-bit image (render()), and render_to with no depth and with a depth
    // buffer cleared to the far plane (no geometry anywhere).
    let own = cumulus::render_image(&ctx, &s, SIZE, &mut common::luts()).unwrap();
    let own: Vec<u8> = own.ldr.iter().flatten().copied().collect();
    let plain = render_into(&ctx, &s, None, None);
    let projection = DepthProjection { near_m: 1.0, far_m: 1000.0, reversed_z: false };
    let far = caller_depth(&ctx, |_, _| 1.0);
    let cleared = render_into(&ctx, &s, None, Some((&far, projection)));
    let reversed = DepthProjection { reversed_z: true, ..projection };
    let far_reversed = caller_depth(&ctx, |_, _| 0.0);
    let cleared_reversed = render_into(&ctx, &s, None, Some((&far_reversed, reversed)));
    // sRGB decode in the shader and encode by the target round-trip 8-bit values.
    assert!(
        max_diff(&own, &plain, |_, _| true) <= 1,
        "render_to differs from render: {}",
        max_diff(&own, &plain, |_, _| true)
    );
    assert_eq!(max_diff(&plain, &cleared, |_, _| true), 0, "a cleared depth buffer changes the image");
    assert_eq!(
        max_diff(&plain, &cleared_reversed, |_, _| true),
        0,
        "a cleared reversed-z depth buffer changes the image"
    );
    // A BGRA surface format gets the same colours.
    let bgra = {
        let mut r = Renderer::new(&ctx.device);
        r.prepare(&ctx.device, &ctx.queue, &s, SIZE, &mut common::luts()).unwrap();
        use wgpu::TextureUsages as U;
        let color = texture(&ctx, wgpu::TextureFormat::Bgra8UnormSrgb, U::RENDER_ATTACHMENT | U::COPY_SRC, SIZE);
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        let target = FrameTarget { color: &color, depth: None };
        r.configure_target(&ctx.device, &target).unwrap();
        r.render_to(&mut encoder, &mut Timer::disabled(), &target).unwrap();
        ctx.queue.submit([encoder.finish()]);
        let mut bytes = cumulus::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, &color).unwrap();
        bytes.chunks_mut(4).for_each(|p| p.swap(0, 2));
        bytes
    };
    assert!(
        max_diff(&plain, &bgra, |_, _| true) <= 1,
        "Bgra8UnormSrgb differs by {}",
        max_diff(&plain, &bgra, |_, _| true)
    );
    // And the caller's colour is gone: sky and ground replace it.
    assert!((0..SIZE[0]).all(|x| px(&plain, x, SIZE[1] / 4) != CALLER));
}

#[test]
fn a_near_occluder_keeps_the_callers_colour_and_nothing_else_changes() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&[]);
    let projection = DepthProjection { near_m: 1.0, far_m: 1000.0, reversed_z: false };
    // A wall 5 m in front of the camera over the left half (nearer than any cloud or ground).
    let half = SIZE[0] / 2;
    let depth = caller_depth(&ctx, |x, _| if x < half { depth_of(&projection, 5.0) } else { 1.0 });
    let with = render_into(&ctx, &s, None, Some((&depth, projection)));
    let without = render_into(&ctx, &s, None, None);
    for y in 0..SIZE[1] {
        for x in 0..half {
            assert_eq!(px(&with, x, y), CALLER, "pixel ({x}, {y}) behind the wall");
        }
    }
    // The right half is the normal image, beyond the half-resolution clouds' 2-pixel upsample
    // footprint that reaches across the wall's edge.
    let right = max_diff(&with, &without, |x, _| x >= half + 2);
    assert!(right <= 1, "right half changed by {right}");
}

fn sphere(c: Vec3, r: f32) -> Particle {
    Particle::sphere(c, r, 1.0)
}

/// Where world point `p` lands in the image of `s`'s camera, pixels.
fn project(s: &Scene, p: Vec3) -> (u32, u32) {
    let (forward, right, up) = s.camera.basis();
    let d = p - Vec3::from(s.camera.position_m);
    let z = d.dot(forward);
    let tan_y = s.camera.tan_half_fov_y();
    let tan_x = tan_y * SIZE[0] as f32 / SIZE[1] as f32;
    let (nx, ny) = (d.dot(right) / z / tan_x, d.dot(up) / z / tan_y);
    (((nx + 1.0) * 0.5 * SIZE[0] as f32) as u32, ((1.0 - ny) * 0.5 * SIZE[1] as f32) as u32)
}

#[test]
fn geometry_between_two_clouds_hides_the_farther_only() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&["camera.pitch_deg=0", "render.light_shafts=false"]);
    let (forward, right, up) = s.camera.basis();
    let eye = Vec3::from(s.camera.position_m);
    // A cloud 2 km ahead on the left, one 6 km ahead on the right, both well above the ground.
    let near_c = eye + forward * 2000.0 - right * 500.0 + up * 100.0;
    let far_c = eye + forward * 6000.0 + right * 1500.0 + up * 300.0;
    let (near, far) = (sphere(near_c, 250.0), sphere(far_c, 700.0));
    // The caller's geometry: a wall 4 km ahead across the whole image.
    let projection = DepthProjection { near_m: 10.0, far_m: 100_000.0, reversed_z: false };
    let wall = caller_depth(&ctx, |_, _| depth_of(&projection, 4000.0));
    let both = render_into(&ctx, &s, Some(&[near, far]), Some((&wall, projection)));
    let near_only = render_into(&ctx, &s, Some(&[near]), Some((&wall, projection)));
    let free = render_into(&ctx, &s, Some(&[near, far]), None);
    let (nx, ny) = project(&s, near_c);
    let (fx, fy) = project(&s, far_c);
    eprintln!(
        "near cloud at ({nx}, {ny}): {:?}; far cloud at ({fx}, {fy}): {:?}, without the wall {:?}",
        px(&both, nx, ny),
        px(&both, fx, fy),
        px(&free, fx, fy)
    );
    // The nearer cloud stays in front of the wall: opaque at its centre, as without the wall.
    assert_ne!(px(&both, nx, ny), CALLER);
    let centre = px(&both, nx, ny);
    let centre_free = px(&free, nx, ny);
    assert!((0..3).all(|k| centre[k].abs_diff(centre_free[k]) <= 3), "{centre:?} vs {centre_free:?}");
    // The farther one is gone: the wall shows exactly where it was, and the frame is the one
    // without it, while without the wall it is there.
    assert_eq!(px(&both, fx, fy), CALLER);
    assert_eq!(max_diff(&both, &near_only, |_, _| true), 0, "the hidden cloud changed the frame");
    assert!(
        max_diff(&free, &both, |x, y| x.abs_diff(fx) < 3 && y.abs_diff(fy) < 3) > 20,
        "the far cloud should show without the wall"
    );
}

#[test]
fn geometry_inside_a_cloud_keeps_the_part_in_front() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&["camera.pitch_deg=0", "render.light_shafts=false"]);
    let (forward, _, up) = s.camera.basis();
    let eye = Vec3::from(s.camera.position_m);
    // A thin cloud (optical depth about 2 through its centre) 4 km ahead, and the caller's wall
    // through its centre or well behind it.
    let centre = eye + forward * 4000.0 + up * 200.0;
    let cloud = Particle { density: 0.02, ..sphere(centre, 700.0) };
    let projection = DepthProjection { near_m: 10.0, far_m: 100_000.0, reversed_z: false };
    let through = caller_depth(&ctx, |_, _| depth_of(&projection, 4000.0));
    let behind = caller_depth(&ctx, |_, _| depth_of(&projection, 10_000.0));
    let cut = render_into(&ctx, &s, Some(&[cloud]), Some((&through, projection)));
    let whole = render_into(&ctx, &s, Some(&[cloud]), Some((&behind, projection)));
    let (x, y) = project(&s, centre);
    let (c, w) = (px(&cut, x, y), px(&whole, x, y));
    // How far from the caller's colour: the cloud's opacity over it.
    let cover = |p: [u8; 4]| (0..3).map(|k| u32::from(p[k].abs_diff(CALLER[k]))).sum::<u32>();
    eprintln!("cloud centre ({x}, {y}): cut {c:?} (cover {}), whole {w:?} (cover {})", cover(c), cover(w));
    // The front half stays, less opaque than the whole cloud.
    assert!(cover(c) > 30, "the front half of the cloud vanished: {c:?}");
    assert!(cover(w) > cover(c) + 30, "cut {c:?} should be thinner than whole {w:?}");
}

#[test]
fn an_hdr_target_holds_exposed_linear_radiance() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&["render.tonemapper=\"linear\""]);
    let own = cumulus::render_image(&ctx, &s, SIZE, &mut common::luts()).unwrap();
    let mut r = Renderer::new(&ctx.device);
    r.prepare(&ctx.device, &ctx.queue, &s, SIZE, &mut common::luts()).unwrap();
    use wgpu::TextureUsages as U;
    let color = texture(&ctx, wgpu::TextureFormat::Rgba16Float, U::RENDER_ATTACHMENT | U::COPY_SRC, SIZE);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let target = FrameTarget { color: &color, depth: None };
    r.configure_target(&ctx.device, &target).unwrap();
    r.render_to(&mut encoder, &mut Timer::disabled(), &target).unwrap();
    ctx.queue.submit([encoder.finish()]);
    let got = cumulus::gpu::read_texture_rgba16f(&ctx.device, &ctx.queue, &color).unwrap();
    let exposure = s.render.exposure();
    let (mut diff, mut total) = (0.0f64, 0.0f64);
    for (g, h) in got.iter().zip(&own.hdr) {
        for k in 0..3 {
            let want = (h[k] * exposure).min(65504.0);
            diff += f64::from((g[k] - want).abs());
            total += f64::from(want);
        }
        assert_eq!(g[3], 1.0);
    }
    eprintln!("Rgba16Float target vs exposed f32 radiance: mean relative difference {:.2e}", diff / total);
    assert!(diff / total < 2e-3);
}

#[test]
fn bad_targets_are_named_errors() {
    let Some(ctx) = common::context() else { return };
    let s = scene(&["clouds.enabled=false"]);
    let mut r = Renderer::new(&ctx.device);
    let color = caller_colour(&ctx);
    let try_render =
        |r: &mut Renderer, target: &FrameTarget| r.configure_target(&ctx.device, target).unwrap_err().to_string();
    assert!(try_render(&mut r, &FrameTarget { color: &color, depth: None }).contains("before Renderer::configure"));
    r.prepare(&ctx.device, &ctx.queue, &s, [SIZE[0] / 2, SIZE[1]], &mut common::luts()).unwrap();
    let e = try_render(&mut r, &FrameTarget { color: &color, depth: None });
    assert!(e.contains("frame target colour size") && e.contains("160x90x1") && e.contains("80x90x1"), "{e}");
    r.prepare(&ctx.device, &ctx.queue, &s, SIZE, &mut common::luts()).unwrap();
    use wgpu::TextureUsages as U;
    let float = texture(&ctx, wgpu::TextureFormat::Rgba32Float, U::RENDER_ATTACHMENT, SIZE);
    let e = try_render(&mut r, &FrameTarget { color: &float, depth: None });
    assert!(e.contains("colour format") && e.contains("Rgba32Float") && e.contains("Rgba8UnormSrgb"), "{e}");
    let unbound = texture(&ctx, wgpu::TextureFormat::Depth32Float, U::RENDER_ATTACHMENT, SIZE);
    let projection = DepthProjection { near_m: 1.0, far_m: 100.0, reversed_z: false };
    let e =
        try_render(&mut r, &FrameTarget { color: &color, depth: Some(CallerDepth { texture: &unbound, projection }) });
    assert!(e.contains("caller depth usage") && e.contains("TEXTURE_BINDING"), "{e}");
    let depth = caller_depth(&ctx, |_, _| 1.0);
    let bad = DepthProjection { near_m: 0.0, ..projection };
    let e = try_render(
        &mut r,
        &FrameTarget { color: &color, depth: Some(CallerDepth { texture: &depth, projection: bad }) },
    );
    assert!(e.contains("caller depth projection"), "{e}");
    let e = try_render(&mut r, &FrameTarget { color: &depth, depth: None });
    assert!(e.contains("colour format") && e.contains("Depth16Unorm"), "{e}");
    // render_to records only: a target whose bindings were not built is an error, not a rebuild.
    let plain = FrameTarget { color: &color, depth: None };
    r.configure_target(&ctx.device, &plain).unwrap();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let with_depth = FrameTarget { color: &color, depth: Some(CallerDepth { texture: &depth, projection }) };
    let e = r.render_to(&mut encoder, &mut Timer::disabled(), &with_depth).unwrap_err().to_string();
    assert!(e.contains("not configured") && e.contains("configure_target"), "{e}");
    r.render_to(&mut encoder, &mut Timer::disabled(), &plain).unwrap();
}

//! The renderer's read-backs of its last frame (particles, tile lists, light map, segments per
//! pixel) and the late particle counts agree with each other and with the frame.

mod common;

use common::context;
use cumulus::Renderer;
use cumulus::gpu::Timer;
use cumulus_core::Scene;

const SIZE: [u32; 2] = [160, 90];

fn default_scene() -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/default.toml");
    Scene::load(std::path::Path::new(path), &["clouds.lut_quality=low".to_owned()]).expect("default scene loads")
}

#[test]
fn late_counts_and_read_backs_describe_the_same_frame() {
    let Some(ctx) = context() else { return };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = default_scene();
    let mut renderer = Renderer::new(device);
    renderer.prepare(device, queue, &scene, SIZE, &mut common::luts()).unwrap();
    renderer.render_still(device, queue, &mut Timer::disabled()).unwrap();

    // The still waited for its counts: the late counts are this frame's.
    let counts = renderer.read_particle_counts(device, queue).unwrap();
    assert!(counts[0] > 0 && counts[1] > 0 && counts[1] <= counts[0], "kept, visible: {counts:?}");
    assert_eq!(renderer.particle_counts(), counts);
    let particles = renderer.read_particles(device, queue).unwrap();
    assert_eq!(particles.len(), counts[0] as usize);

    let lists = renderer.read_tile_lists(device, queue).unwrap().expect("clouds have tile lists");
    let scale = scene.render.cloud_scale;
    assert_eq!(lists.size, [SIZE[0].div_ceil(scale), SIZE[1].div_ceil(scale)]);
    assert_eq!(lists.tiles, [lists.size[0].div_ceil(lists.tile_size), lists.size[1].div_ceil(lists.tile_size)]);
    let mut binned = 0;
    for y in 0..lists.tiles[1] {
        for x in 0..lists.tiles[0] {
            let list = lists.particles(x, y);
            assert_eq!(list.len() as u32, lists.count(x, y), "the bins had room for tile {x},{y}");
            assert!(list.iter().all(|&i| (i as usize) < particles.len()), "tile {x},{y} names kept particles");
            binned += list.len();
        }
    }
    assert!(binned > 0, "some tile lists particles");

    let segments = renderer.segments_per_pixel(device, queue).unwrap().expect("clouds have segments");
    assert_eq!(segments.size, lists.size);
    let covered = segments.counts.iter().filter(|&&n| n > 0).count();
    assert!(covered > segments.counts.len() / 10, "{covered} of {} pixels cross a particle", segments.counts.len());
    // A pixel crosses at most the particles its tile lists.
    for (i, &n) in segments.counts.iter().enumerate() {
        let (x, y) = (i as u32 % segments.size[0], i as u32 / segments.size[0]);
        assert!(n <= lists.count(x / lists.tile_size, y / lists.tile_size));
    }

    let map = renderer.read_light_map(device, queue).unwrap().expect("clouds have a light map");
    assert_eq!(map.optical_depth.len(), (map.size * map.size) as usize);
    assert!(map.optical_depth.iter().all(|t| t.is_finite() && *t >= 0.0));
    assert!(map.optical_depth.iter().any(|t| *t > 0.1), "the field shades part of its light view");
}

#[test]
fn counts_of_plain_frames_arrive_by_the_next_configure() {
    let Some(ctx) = context() else { return };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = default_scene();
    let mut luts = common::luts();
    let mut renderer = Renderer::new(device);
    renderer.prepare(device, queue, &scene, SIZE, &mut luts).unwrap();
    assert_eq!(renderer.particle_counts(), [0, 0], "nothing read back before a frame");
    let mut encoder = device.create_command_encoder(&Default::default());
    renderer.render(&mut encoder, &mut Timer::disabled());
    queue.submit([encoder.finish()]);
    let exact = renderer.read_particle_counts(device, queue).unwrap();
    // The frame's copy is mapped by the next configure; the read above waited for the GPU, so the
    // mapping completes within a few polls.
    for _ in 0..100 {
        renderer.configure(device, queue, &scene, SIZE, &mut luts).unwrap();
        if renderer.particle_counts() == exact {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert_eq!(renderer.particle_counts(), exact);
}

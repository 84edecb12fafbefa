//! What the examples (and the plugin's test) share: a Cumulus scene turned into a Bevy camera and
//! sun, a few meshes under and inside the cloud layer, and a headless app that renders into an
//! image and reads it back.

#![allow(dead_code)] // Each example uses part of it.

use bevy::app::ScheduleRunnerPlugin;
use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use bevy::render::pipelined_rendering::PipelinedRenderingPlugin;
use bevy::render::render_resource::{PipelineCache, TextureFormat, TextureUsages};
use bevy::render::{RenderApp, RenderPlugin};
use bevy::window::ExitCondition;
use bevy::winit::WinitPlugin;
use cumulus_bevy::{Clouds, CloudsPlugin, CloudsStatus};
use cumulus_core::Scene;
use std::sync::{Arc, Mutex};

/// The repository's scene file `name` (e.g. `default`), with overrides.
pub fn scene_file(name: &str, overrides: &[String]) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenes/{name}.toml"));
    Scene::load(&path, overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// The Bevy camera of a Cumulus scene's camera: transform and projection.
pub fn camera_of(scene: &Scene, ground_y: f32) -> (Transform, Projection) {
    let [x, y, z] = scene.camera.position_m;
    let f = scene.camera.forward();
    let transform = Transform::from_xyz(x, y + ground_y, z).looking_to(Vec3::new(f.x, f.y, f.z), Vec3::Y);
    let projection = Projection::Perspective(PerspectiveProjection {
        fov: scene.camera.fov_y_deg.to_radians(),
        near: 0.5,
        ..default()
    });
    (transform, projection)
}

/// The sun of a Cumulus scene as a directional light (it shines away from the sun).
pub fn sun_of(scene: &Scene) -> (DirectionalLight, Transform) {
    let d = scene.sun.direction();
    let light = DirectionalLight { illuminance: scene.sun.illuminance_lux, shadow_maps_enabled: true, ..default() };
    (light, Transform::default().looking_to(-Vec3::new(d.x, d.y, d.z), Vec3::Y))
}

/// Sky and ground light on the meshes, which Bevy's ambient term takes as uniform (Cumulus's own
/// sky, clouds and ground do not light Bevy's meshes): a face in the sun's shadow sees the clear
/// sky above it (about 6,000 cd/m^2, bluish) and the sunlit ground below (about 7,000 in the
/// default scene), and Bevy's diffuse ambient term at full roughness passes about 0.45 of the
/// light it is given (its `EnvBRDFApprox`), hence 29,000. With the sky's 6,000 alone, faces the
/// sun does not reach came out near black.
pub fn sky_ambient() -> GlobalAmbientLight {
    GlobalAmbientLight { color: Color::srgb(0.85, 0.9, 1.0), brightness: 29000.0, ..default() }
}

/// A concrete apron (2.4 km square) round the camera's start, a tower 9 km north and 3 km west rising through
/// the cloud base (1.5 km) to 4 km, and a few buildings: meshes under and inside the cloud layer.
pub fn spawn_meshes(commands: &mut Commands, meshes: &mut Assets<Mesh>, materials: &mut Assets<StandardMaterial>) {
    let mut material = |r: f32, g: f32, b: f32| {
        materials.add(StandardMaterial { base_color: Color::srgb(r, g, b), perceptual_roughness: 0.9, ..default() })
    };
    let apron = material(0.35, 0.35, 0.33);
    let tower = material(0.75, 0.3, 0.25);
    let building = material(0.55, 0.55, 0.6);
    commands.spawn((Mesh3d(meshes.add(Plane3d::default().mesh().size(2400.0, 2400.0))), MeshMaterial3d(apron)));
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(400.0, 4000.0, 400.0))),
        MeshMaterial3d(tower),
        Transform::from_xyz(-3000.0, 2000.0, -9000.0),
    ));
    for (x, z, h) in [(-400.0, -900.0, 120.0), (-150.0, -700.0, 60.0), (350.0, -1300.0, 200.0)] {
        commands.spawn((
            Mesh3d(meshes.add(Cuboid::new(80.0, h, 80.0))),
            MeshMaterial3d(building.clone()),
            Transform::from_xyz(x, h / 2.0, z),
        ));
    }
}

/// The last image a headless app read back (RGBA8, sRGB, rows without padding).
#[derive(Resource, Clone, Default)]
pub struct Captured(pub Arc<Mutex<Option<Vec<u8>>>>);

/// The target image of a headless app's camera.
#[derive(Resource, Clone)]
pub struct Target(pub Handle<Image>);

/// What a headless app's world holds besides its camera.
#[derive(Clone, Copy, Default)]
pub struct Extras {
    /// [`spawn_meshes`] and a directional light (the scene's sun).
    pub meshes: bool,
    /// The camera is `Hdr` with no tone curve: Cumulus writes linear exposed radiance, which
    /// Bevy clamps and sRGB-encodes into the target.
    pub hdr: bool,
}

/// A windowless app whose one camera (`scene`'s, with `clouds`) renders into a `size` image.
pub fn headless_app(scene: Scene, clouds: Clouds, size: [u32; 2], extras: Extras) -> App {
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins
            .set(WindowPlugin { primary_window: None, exit_condition: ExitCondition::DontExit, ..default() })
            .disable::<WinitPlugin>()
            // Frames in step with `App::update`, for a loop that waits on them.
            .disable::<PipelinedRenderingPlugin>()
            // A pipeline is compiled in the frame that asks for it, so a mesh is drawn from its
            // first frame, however loaded the machine.
            .set(RenderPlugin { synchronous_pipeline_compilation: true, ..default() }),
        ScheduleRunnerPlugin::default(),
        CloudsPlugin,
    ))
    .insert_resource(Captured::default())
    .insert_resource(sky_ambient());
    let startup = move |mut commands: Commands,
                        mut images: ResMut<Assets<Image>>,
                        mut mesh_assets: ResMut<Assets<Mesh>>,
                        mut materials: ResMut<Assets<StandardMaterial>>| {
        let mut image = Image::new_target_texture(size[0], size[1], TextureFormat::Rgba8UnormSrgb, None);
        // Read back after the frame.
        image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
        let handle = images.add(image);
        let (transform, projection) = camera_of(&scene, clouds.ground_y);
        let camera = commands
            .spawn((
                Camera3d::default(),
                RenderTarget::Image(handle.clone().into()),
                transform,
                projection,
                bevy::camera::Exposure { ev100: scene.render.exposure_ev100 },
                // Meshes tonemapped without a LUT (Bevy's default needs the tonemapping_luts feature);
                // the clouds of this LDR target are tonemapped by Cumulus.
                Tonemapping::AcesFitted,
                clouds.clone(),
            ))
            .id();
        commands.insert_resource(Target(handle));
        if extras.hdr {
            commands.entity(camera).insert((bevy::camera::Hdr, Tonemapping::None));
        }
        if extras.meshes {
            spawn_meshes(&mut commands, &mut mesh_assets, &mut materials);
            commands.spawn(sun_of(&scene));
        }
    };
    app.add_systems(Startup, startup);
    app
}

/// A headless app's image (RGBA8, sRGB, top row first) and the wall-clock time of its frames
/// once the clouds were ready.
pub struct Rendered {
    pub pixels: Vec<u8>,
    pub frame_time: std::time::Duration,
}

/// Runs a headless app until its clouds are ready and no render pipeline is still waiting for
/// its shaders (at most `timeout`), `frames` frames more, then reads its image back. Errors: the
/// clouds failed, or the clouds or pipelines were not ready in time.
pub fn render(app: &mut App, frames: u32, timeout: std::time::Duration) -> Result<Rendered, String> {
    app.finish();
    app.cleanup();
    let start = std::time::Instant::now();
    loop {
        app.update();
        match app.world().resource::<CloudsStatus>() {
            CloudsStatus::Ready => break,
            CloudsStatus::Failed(why) => return Err(why.clone()),
            _ if start.elapsed() > timeout => return Err(format!("clouds not ready after {timeout:?}")),
            _ => std::thread::sleep(std::time::Duration::from_millis(20)),
        }
    }
    // Meshes' pipelines are specialised in their first frames and may wait for shader assets:
    // three frames in a row with none waiting.
    let mut settled = 0;
    while settled < 3 {
        app.update();
        let waiting = app.sub_app(RenderApp).world().resource::<PipelineCache>().waiting_pipelines().count();
        settled = if waiting == 0 { settled + 1 } else { 0 };
        if start.elapsed() > timeout {
            return Err(format!("{waiting} render pipelines still waiting after {timeout:?}"));
        }
    }
    let timed = std::time::Instant::now();
    for _ in 0..frames {
        app.update();
    }
    let frame_time = timed.elapsed() / frames.max(1);
    let target = app.world().resource::<Target>().0.clone();
    // A standing readback (a one-shot one spawned outside the schedule is cleaned up in the
    // next update's `First`, before it is extracted), despawned once it delivered.
    let reader = app
        .world_mut()
        .spawn(Readback::texture(target.clone()))
        .observe(|done: On<ReadbackComplete>, captured: Res<Captured>| {
            if let Ok(mut c) = captured.0.lock() {
                *c = Some(done.data.clone());
            }
        })
        .id();
    let captured = app.world().resource::<Captured>().clone();
    for _ in 0..100 {
        app.update();
        if let Some(bytes) = captured.0.lock().ok().and_then(|mut c| c.take()) {
            app.world_mut().despawn(reader);
            let image = app.world().resource::<Assets<Image>>().get(&target).ok_or("no target image")?;
            let [w, h] = [image.width() as usize, image.height() as usize];
            let row = bytes.len() / h;
            let pixels = (0..h).flat_map(|y| bytes[y * row..y * row + 4 * w].to_vec()).collect();
            return Ok(Rendered { pixels, frame_time });
        }
    }
    Err("the image was not read back".into())
}

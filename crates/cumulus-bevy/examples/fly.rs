//! Fly through Cumulus clouds in Bevy: a camera with `Clouds` over a concrete apron, a tower
//! rising into the cloud base and a few buildings, lit by a directional light that is Cumulus's
//! sun, with a panel for coverage, time of day and wind (keys 1 to 8).
//!
//! `cargo run --release -p cumulus-bevy --example fly -- [scene] [--screenshot out.png]` (a file
//! name in `scenes/`, default `default`). With `--screenshot`, the window's image is written
//! once the clouds are ready, and the app exits.
//!
//! Keys: W A S D to fly, Q / E down and up, Shift ten times faster; drag with the left mouse
//! button to look around; Space pauses the clouds (Bevy's virtual time).

mod common;

use bevy::input::mouse::AccumulatedMouseMotion;
use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::text::FontSize;
use cumulus_bevy::{Clouds, CloudsPlugin, CloudsStatus};
use cumulus_core::scene::Sun;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (mut name, mut screenshot) = ("default".to_string(), None);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--screenshot" => {
                let path = args.next().ok_or_else(|| anyhow::anyhow!("--screenshot needs a PNG path"))?;
                screenshot = Some(cumulus_io::files::check_output(std::path::Path::new(&path))?);
            }
            _ => name = arg,
        }
    }
    let scene = common::scene_file(&name, &[]);
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window { title: "Cumulus in Bevy".into(), ..default() }),
                ..default()
            }),
            CloudsPlugin,
        ))
        .insert_resource(Panel { time_of_day_h: 10.5 })
        .insert_resource(common::sky_ambient())
        .insert_resource(StartScene(scene))
        .add_systems(Startup, setup)
        .insert_resource(ScreenshotPlan { path: screenshot, frames_ready: 0 })
        .add_systems(Update, (fly, pause, press_keys, show_panel, place_sun, take_screenshot))
        .run();
    Ok(())
}

/// Where to write the window's image once the clouds are ready (`--screenshot`).
#[derive(Resource)]
struct ScreenshotPlan {
    path: Option<std::path::PathBuf>,
    /// Frames drawn since the clouds were ready.
    frames_ready: u32,
}

/// Takes the `--screenshot` a few frames after the clouds are ready (the tile lists have grown
/// to what the view needs by then), writes it and exits.
fn take_screenshot(mut commands: Commands, status: Res<CloudsStatus>, mut plan: ResMut<ScreenshotPlan>) {
    if plan.path.is_none() || *status != CloudsStatus::Ready {
        return;
    }
    plan.frames_ready += 1;
    if plan.frames_ready != 8 {
        return;
    }
    let path = plan.path.clone().expect("checked above");
    commands.spawn(Screenshot::primary_window()).observe(
        move |captured: On<ScreenshotCaptured>, mut exit: MessageWriter<AppExit>| {
            let written = captured
                .image
                .clone()
                .try_into_dynamic()
                .map_err(|e| anyhow::anyhow!("the screenshot cannot be converted: {e}"))
                .and_then(|image| {
                    let rgba = image.to_rgba8();
                    let pixels: Vec<[u8; 4]> = rgba.pixels().map(|p| p.0).collect();
                    cumulus_io::files::write_png(&path, [rgba.width(), rgba.height()], &pixels)
                });
            match written {
                Ok(()) => {
                    println!("wrote {}", path.display());
                    exit.write(AppExit::Success);
                }
                Err(e) => {
                    eprintln!("{e:#}");
                    exit.write(AppExit::error());
                }
            }
        },
    );
}

#[derive(Resource)]
struct StartScene(cumulus_core::Scene);

/// What the panel sets that is not a cloud setting.
#[derive(Resource)]
struct Panel {
    time_of_day_h: f32,
}

/// A setting the panel's keys change.
#[derive(Clone, Copy, PartialEq)]
enum Setting {
    Coverage,
    TimeOfDay,
    WindSpeed,
    WindDirection,
}

/// The keys that lower and raise each setting, and by how much.
const KEYS: [(KeyCode, KeyCode, Setting, f32); 4] = [
    (KeyCode::Digit1, KeyCode::Digit2, Setting::Coverage, 0.05),
    (KeyCode::Digit3, KeyCode::Digit4, Setting::TimeOfDay, 0.5),
    (KeyCode::Digit5, KeyCode::Digit6, Setting::WindSpeed, 2.0),
    (KeyCode::Digit7, KeyCode::Digit8, Setting::WindDirection, 30.0),
];

/// The text that shows the settings' values.
#[derive(Component)]
struct Values;

fn setup(
    mut commands: Commands,
    start: Res<StartScene>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let scene = &start.0;
    let (transform, projection) = common::camera_of(scene, 0.0);
    commands.spawn((
        Camera3d::default(),
        bevy::camera::Hdr,
        transform,
        projection,
        bevy::camera::Exposure { ev100: scene.render.exposure_ev100 },
        // ACES needs no LUT (Bevy's default tonemapper needs the tonemapping_luts feature).
        bevy::core_pipeline::tonemapping::Tonemapping::AcesFitted,
        Clouds { scene: scene.clone(), time_scale: 20.0, ..default() },
    ));
    commands.spawn(common::sun_of(scene));
    common::spawn_meshes(&mut commands, &mut meshes, &mut materials);
    spawn_panel(&mut commands);
}

/// The panel: the settings, the keys that change them, and the clouds' status.
fn spawn_panel(commands: &mut Commands) {
    commands
        .spawn((
            Node {
                position_type: PositionType::Absolute,
                top: px(10),
                left: px(10),
                padding: UiRect::all(px(8)),
                ..default()
            },
            BackgroundColor(Color::srgba(0.0, 0.0, 0.0, 0.6)),
        ))
        .with_child((Text::new(""), TextFont { font_size: FontSize::Px(14.0), ..default() }, Values));
}

/// W A S D / Q E flight and mouse look, like the Cumulus viewer's camera.
fn fly(
    time: Res<Time<Real>>,
    keys: Res<ButtonInput<KeyCode>>,
    mouse: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    mut camera: Query<&mut Transform, With<Camera3d>>,
) {
    let Ok(mut transform) = camera.single_mut() else { return };
    if mouse.pressed(MouseButton::Left) && motion.delta != Vec2::ZERO {
        let (yaw, pitch, _) = transform.rotation.to_euler(EulerRot::YXZ);
        let yaw = yaw - motion.delta.x * 0.003;
        let pitch = (pitch - motion.delta.y * 0.003).clamp(-1.5, 1.5);
        transform.rotation = Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0.0);
    }
    let mut step = Vec3::ZERO;
    for (key, direction) in [
        (KeyCode::KeyW, transform.forward().as_vec3()),
        (KeyCode::KeyS, transform.back().as_vec3()),
        (KeyCode::KeyA, transform.left().as_vec3()),
        (KeyCode::KeyD, transform.right().as_vec3()),
        (KeyCode::KeyE, Vec3::Y),
        (KeyCode::KeyQ, Vec3::NEG_Y),
    ] {
        if keys.pressed(key) {
            step += direction;
        }
    }
    let speed = if keys.pressed(KeyCode::ShiftLeft) { 1000.0 } else { 100.0 };
    transform.translation += step.normalize_or_zero() * speed * time.delta_secs();
    // Cumulus's camera stays above its ground.
    transform.translation.y = transform.translation.y.max(2.0);
}

/// Space pauses Bevy's virtual time, and with it the clouds.
fn pause(keys: Res<ButtonInput<KeyCode>>, mut time: ResMut<Time<Virtual>>) {
    if keys.just_pressed(KeyCode::Space) {
        if time.is_paused() { time.unpause() } else { time.pause() }
    }
}

/// The panel's keys: 1 / 2 coverage, 3 / 4 time of day, 5 / 6 wind speed, 7 / 8 wind direction.
fn press_keys(keys: Res<ButtonInput<KeyCode>>, mut clouds: Query<&mut Clouds>, mut panel: ResMut<Panel>) {
    let Ok(mut clouds) = clouds.single_mut() else { return };
    for (lower, raise, setting, step) in KEYS {
        let step = match (keys.just_pressed(lower), keys.just_pressed(raise)) {
            (true, false) => -step,
            (false, true) => step,
            _ => continue,
        };
        let c = &mut clouds.scene.clouds;
        match setting {
            Setting::Coverage => c.coverage = (c.coverage + step).clamp(0.0, 1.0),
            Setting::TimeOfDay => panel.time_of_day_h = (panel.time_of_day_h + step).rem_euclid(24.0),
            Setting::WindSpeed => c.wind_speed_mps = (c.wind_speed_mps + step).clamp(0.0, 50.0),
            Setting::WindDirection => c.wind_toward_deg = (c.wind_toward_deg + step).rem_euclid(360.0),
        }
    }
}

/// The directional light (Cumulus's sun) at the panel's time of day.
fn place_sun(panel: Res<Panel>, mut light: Query<&mut Transform, With<DirectionalLight>>) {
    if !panel.is_changed() {
        return;
    }
    let (elevation, azimuth) = Sun::at_solar_time(panel.time_of_day_h);
    let sun = Sun { elevation_deg: elevation, azimuth_deg: azimuth, ..Sun::default() }.direction();
    for mut transform in &mut light {
        *transform = Transform::default().looking_to(-Vec3::new(sun.x, sun.y, sun.z), Vec3::Y);
    }
}

fn show_panel(
    status: Res<CloudsStatus>,
    panel: Res<Panel>,
    time: Res<Time<Virtual>>,
    clouds: Query<&Clouds>,
    mut text: Query<&mut Text, With<Values>>,
) {
    let (Ok(clouds), Ok(mut text)) = (clouds.single(), text.single_mut()) else { return };
    let c = &clouds.scene.clouds;
    let state = match &*status {
        CloudsStatus::Waiting => "starting".to_string(),
        CloudsStatus::BuildingLuts { stage, fraction } => format!("building LUTs: {stage} {:.0} %", fraction * 100.0),
        CloudsStatus::Ready if time.is_paused() => "clouds paused (Space)".into(),
        CloudsStatus::Ready => "clouds ready".into(),
        CloudsStatus::Failed(why) => format!("no clouds: {why}"),
    };
    let hours = panel.time_of_day_h;
    **text = format!(
        "{state}\n[1 2] coverage {:.2}\n[3 4] time of day {:02}:{:02}\n[5 6] wind {:.0} m/s\n[7 8] wind toward {:.0} deg\n\
         W A S D Q E fly (Shift: faster), drag to look, Space pauses the clouds",
        c.coverage,
        hours.floor() as u32,
        ((hours.fract()) * 60.0).round() as u32,
        c.wind_speed_mps,
        c.wind_toward_deg,
    );
}

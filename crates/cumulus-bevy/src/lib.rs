//! Cumulus clouds in Bevy 0.20.
//!
//! Add [`CloudsPlugin`] to the app and a [`Clouds`] component to a `Camera3d`: the camera's
//! image gets Cumulus's sky, atmosphere, ground and clouds, drawn after Bevy's opaque pass into
//! the view's main texture and depth-tested against the view's depth buffer, so meshes hide the
//! clouds behind them and clouds hide the meshes behind them. Transparent meshes, drawn later,
//! go over the clouds wherever nothing opaque is nearer (the clouds write no depth).
//!
//! ```no_run
//! use bevy::prelude::*;
//! use cumulus_bevy::{Clouds, CloudsPlugin};
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, CloudsPlugin))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         commands.spawn((
//!             Camera3d::default(),
//!             Transform::from_xyz(0.0, 300.0, 0.0).looking_to(Vec3::new(0.0, 0.15, -1.0), Vec3::Y),
//!             Clouds::default(),
//!         ));
//!         commands.spawn((
//!             DirectionalLight { illuminance: 120_000.0, ..default() },
//!             Transform::default().looking_to(Vec3::new(0.0, -0.6, -0.8), Vec3::Y),
//!         ));
//!     })
//!     .run();
//! ```
//!
//! Conventions: Bevy's world and Cumulus's agree (right-handed, `y` up, metres, `-z` north);
//! Cumulus's ground lies at [`Clouds::ground_y`]. The camera's `Transform` and
//! `PerspectiveProjection` are Cumulus's camera (no roll: Cumulus cameras stay level), its
//! `Exposure` is Cumulus's exposure, and the brightest `DirectionalLight` is the sun (direction
//! and illuminance at the top of the atmosphere, lux). The clouds' time advances with Bevy's
//! `Time` (so pausing or slowing virtual time pauses or slows them) times
//! [`Clouds::time_scale`].
//!
//! Targets: an `Hdr` camera's main texture (`Rgba16Float`) gets linear, exposed radiance that
//! Bevy's tonemapping then maps like its meshes; an LDR camera's (`Rgba8UnormSrgb`) gets the
//! display-referred image, tonemapped by Cumulus's `render.tonemapper`. The plugin turns MSAA off
//! on cameras with clouds (Cumulus reads single-sampled depth) and adds `TEXTURE_BINDING` to
//! their depth texture's usages.
//!
//! The particle LUTs build on a worker thread: until they are ready the camera shows sky and
//! ground without clouds, and [`CloudsStatus`] says how far the build is. Errors (a setting out
//! of range, a projection Cumulus cannot follow) are logged once and shown in [`CloudsStatus`];
//! the camera then shows Bevy's own image.

mod render;
pub mod view;

use bevy::camera::{Camera3d, Camera3dDepthTextureUsage};
use bevy::core_pipeline::Core3d;
use bevy::core_pipeline::core_3d::{main_opaque_pass_3d, main_transparent_pass_3d};
use bevy::prelude::*;
use bevy::render::render_resource::TextureUsages;
use bevy::render::sync_component::{SyncComponent, SyncComponentPlugin};
use bevy::render::view::Msaa;
use bevy::render::{ExtractSchedule, RenderApp};
use cumulus_core::Scene;

pub use cumulus_core;

/// Draws Cumulus clouds into every camera that has [`Clouds`].
pub struct CloudsPlugin;

/// A camera's cloudscape: the cloud layer, atmosphere, ground and render settings of a Cumulus
/// scene (as `docs/scene.md` describes them), with Bevy's camera in place of the scene's.
#[derive(Component, Clone, Debug)]
pub struct Clouds {
    /// The Cumulus scene. Its `camera` is ignored (the Bevy camera is used); its `sun` is used
    /// when no directional light is (see `sun_from_directional_light`); `render.exposure_ev100`
    /// follows the camera's `Exposure`; `clouds.time_s` advances with Bevy's `Time`.
    pub scene: Scene,
    /// World `y` of Cumulus's ground (altitude 0), metres.
    pub ground_y: f32,
    /// Seconds of cloud time per second of Bevy's (virtual) time: 0 freezes the clouds, 60 plays
    /// a minute of cloud evolution and drift each second.
    pub time_scale: f32,
    /// Take the sun's direction and illuminance from the brightest `DirectionalLight` when there
    /// is one (else from `scene.sun`).
    pub sun_from_directional_light: bool,
}

impl Default for Clouds {
    fn default() -> Self {
        Self { scene: Scene::default(), ground_y: 0.0, time_scale: 1.0, sun_from_directional_light: true }
    }
}

impl Clouds {
    /// The settings of a Cumulus scene file (see `scenes/`), with `--set`-style overrides.
    ///
    /// # Errors
    /// The file cannot be read or is not a valid scene; the message names the key and value.
    pub fn from_scene_file(
        path: &std::path::Path,
        overrides: &[String],
    ) -> Result<Self, cumulus_core::scene::SceneError> {
        Ok(Self { scene: Scene::load(path, overrides)?, ..Self::default() })
    }
}

/// Where the clouds stand: read it to show a progress bar while the particle LUTs build, or an
/// error. One value for the whole app (the cameras share the LUT builds).
#[derive(Resource, Debug, Clone, PartialEq, Default)]
pub enum CloudsStatus {
    /// No camera with clouds has been drawn yet.
    #[default]
    Waiting,
    /// The particle LUTs are being built; the clouds appear when they are done.
    BuildingLuts {
        /// The build's stage.
        stage: String,
        /// Fraction of the stage done, 0..=1.
        fraction: f32,
    },
    /// Clouds are drawn.
    Ready,
    /// Nothing is drawn by Cumulus; the message says why.
    Failed(String),
}

impl SyncComponent<RenderApp, CloudsPlugin> for Clouds {
    type Target = render::ExtractedClouds;
}

impl Plugin for CloudsPlugin {
    fn build(&self, app: &mut App) {
        let shared = render::SharedStatus::default();
        app.add_plugins(SyncComponentPlugin::<Clouds, CloudsPlugin>::default())
            .init_resource::<CloudsStatus>()
            .insert_resource(shared.clone())
            .add_systems(First, publish_status)
            .add_systems(Update, advance_cloud_time)
            .add_systems(PostUpdate, prepare_cameras);
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .insert_resource(shared)
            .init_resource::<render::CloudsRenderState>()
            .add_systems(ExtractSchedule, render::extract_clouds)
            .add_systems(Core3d, render::draw_clouds.after(main_opaque_pass_3d).before(main_transparent_pass_3d));
    }
}

/// Copies the render world's status into [`CloudsStatus`] when it changed.
fn publish_status(shared: Res<render::SharedStatus>, mut status: ResMut<CloudsStatus>) {
    if let Ok(now) = shared.0.lock()
        && *status != *now
    {
        *status = now.clone();
    }
}

/// Advances each camera's cloud time with Bevy's time.
fn advance_cloud_time(time: Res<Time>, mut clouds: Query<&mut Clouds>) {
    let dt = time.delta_secs();
    for mut c in &mut clouds {
        if dt > 0.0 && c.time_scale != 0.0 {
            // The render world clamps it into the range a scene allows.
            c.scene.clouds.time_s += dt * c.time_scale;
        }
    }
}

/// What Cumulus needs of a camera: single-sampled depth it can bind as a texture.
fn prepare_cameras(mut cameras: Query<(&mut Camera3d, &mut Msaa), With<Clouds>>) {
    let needed = TextureUsages::RENDER_ATTACHMENT | TextureUsages::TEXTURE_BINDING;
    for (mut camera, mut msaa) in &mut cameras {
        let usage = TextureUsages::from_bits_truncate(camera.depth_texture_usages.0);
        if !usage.contains(needed) {
            camera.depth_texture_usages = Camera3dDepthTextureUsage::from(usage | needed);
        }
        if *msaa != Msaa::Off {
            info!("Cumulus clouds: MSAA turned off on a camera with clouds (they read its single-sampled depth)");
            *msaa = Msaa::Off;
        }
    }
}

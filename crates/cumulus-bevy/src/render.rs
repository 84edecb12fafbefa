//! The render world's side: each camera with [`Clouds`] gets a Cumulus [`Renderer`] on Bevy's own
//! device, configured from the extracted settings and the view's camera, and one system in the
//! camera's `Core3d` schedule, between the opaque and the transparent pass, that draws sky,
//! ground and clouds into the view's main texture with `Renderer::render_to`, hidden by the
//! view's depth buffer where meshes are nearer and over them where clouds are.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};

use bevy::camera::Viewport;
use bevy::ecs::entity::Entity;
use bevy::light::DirectionalLight;
use bevy::log::{error, warn};
use bevy::prelude::*;
use bevy::render::Extract;
use bevy::render::camera::ExtractedCamera;
use bevy::render::renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery};
use bevy::render::sync_world::{MainEntity, RenderEntity};
use bevy::render::view::{ExtractedView, ViewDepthStencilTexture, ViewTarget};
use cumulus::gpu::Timer;
use cumulus::{CallerDepth, FrameTarget, Renderer};
use cumulus_core::Scene;
use cumulus_io::lut_builds::{self, LutBuilds, Readiness};

use crate::view::{azimuth_elevation, camera_view, ev100_of};
use crate::{Clouds, CloudsStatus};

/// A camera's cloud settings in the render world, with the sun already taken from the
/// scene's directional light.
#[derive(Component, Clone)]
pub struct ExtractedClouds {
    scene: Scene,
    ground_y: f32,
}

/// The status the render world last reported, shared with the main world's [`CloudsStatus`].
#[derive(Resource, Clone, Default)]
pub struct SharedStatus(pub Arc<Mutex<CloudsStatus>>);

/// Every camera's renderer and the particle-LUT builds they share (behind a mutex: the LUT
/// store's observer is `Send` but not `Sync`).
#[derive(Resource, Default)]
pub struct CloudsRenderState(Mutex<State>);

#[derive(Default)]
struct State {
    luts: LutBuilds,
    views: HashMap<Entity, ViewClouds>,
}

/// One camera's renderer.
struct ViewClouds {
    renderer: Renderer,
    /// The cloud settings of the last frame whose LUTs were ready: while new LUTs build, the
    /// clouds keep these LUT inputs (or are off before the first build is done).
    ready_clouds: Option<cumulus_core::scene::Clouds>,
    /// The settings last checked as a scene file would be (camera, sun, time and exposure left
    /// out: they are clamped each frame), with the result.
    checked: Option<(Scene, Result<(), String>)>,
    /// The last problem reported, so that each is logged once.
    reported: Option<String>,
    /// Whether a rolled camera was warned about (once per camera).
    warned_roll: bool,
}

/// Copies each camera's [`Clouds`] into the render world, the sun from the brightest
/// directional light when the settings ask for it; forgets renderers of cameras that are gone.
pub fn extract_clouds(
    mut commands: Commands,
    cameras: Extract<Query<(RenderEntity, Entity, &Clouds)>>,
    lights: Extract<Query<(&DirectionalLight, &GlobalTransform)>>,
    state: Res<CloudsRenderState>,
) {
    let sun = lights.iter().max_by(|a, b| a.0.illuminance.total_cmp(&b.0.illuminance));
    let mut live = HashSet::new();
    for (render_entity, main_entity, clouds) in &cameras {
        live.insert(main_entity);
        let mut scene = clouds.scene.clone();
        if clouds.sun_from_directional_light
            && let Some((light, transform)) = sun
        {
            // The light shines along its forward axis; the sun lies the other way.
            let (azimuth, elevation) = azimuth_elevation(-transform.forward().as_vec3());
            scene.sun.azimuth_deg = azimuth;
            scene.sun.elevation_deg = elevation;
            scene.sun.illuminance_lux = light.illuminance;
        }
        commands.entity(render_entity).insert(ExtractedClouds { scene, ground_y: clouds.ground_y });
    }
    if let Ok(mut state) = state.0.lock() {
        state.views.retain(|entity, _| live.contains(entity));
    }
}

/// The `Core3d` system: draws the clouds of the current view into its main texture.
pub fn draw_clouds(
    view: ViewQuery<(
        &MainEntity,
        &ExtractedView,
        &ExtractedCamera,
        &ViewTarget,
        &ViewDepthStencilTexture,
        &ExtractedClouds,
    )>,
    state: Res<CloudsRenderState>,
    status: Res<SharedStatus>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    mut ctx: RenderContext,
) {
    let (main_entity, extracted_view, camera, target, depth, clouds) = view.into_inner();
    let Ok(mut state) = state.0.lock() else { return };
    let State { luts, views } = &mut *state;
    let (device, queue) = (device.wgpu_device(), &**queue);
    let camera_clouds = views.entry(main_entity.id()).or_insert_with(|| ViewClouds {
        renderer: Renderer::new(device),
        ready_clouds: None,
        checked: None,
        reported: None,
        warned_roll: false,
    });
    let frame = Frame { extracted_view, camera, target, depth, clouds };
    let result = camera_clouds.draw(&frame, luts, device, queue, ctx.command_encoder());
    let next = match result {
        Ok(readiness) => {
            camera_clouds.reported = None;
            match readiness {
                Readiness::Ready => CloudsStatus::Ready,
                Readiness::Building { stage, fraction } => CloudsStatus::BuildingLuts { stage, fraction },
                Readiness::Failed(why) => CloudsStatus::Failed(format!("the particle LUTs could not be built: {why}")),
            }
        }
        Err(why) => {
            if camera_clouds.reported.as_ref() != Some(&why) {
                error!("Cumulus clouds not drawn: {why}");
                camera_clouds.reported = Some(why.clone());
            }
            CloudsStatus::Failed(why)
        }
    };
    if let Ok(mut shared) = status.0.lock()
        && *shared != next
    {
        *shared = next;
    }
}

/// What one view's frame is drawn from.
struct Frame<'a> {
    extracted_view: &'a ExtractedView,
    camera: &'a ExtractedCamera,
    target: &'a ViewTarget,
    depth: &'a ViewDepthStencilTexture,
    clouds: &'a ExtractedClouds,
}

impl ViewClouds {
    /// Configures the renderer for this frame and records it; returns the LUTs' readiness, or
    /// why nothing was drawn.
    fn draw(
        &mut self,
        frame: &Frame<'_>,
        luts: &mut LutBuilds,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<Readiness, String> {
        let color = frame.target.main_texture();
        let depth_texture = frame.depth.texture();
        let size = [color.width(), color.height()];
        if frame.camera.viewport.as_ref().is_some_and(|v: &Viewport| v.physical_size.to_array() != size) {
            return Err("the camera has a viewport smaller than its target; Cumulus draws whole targets".into());
        }
        if depth_texture.sample_count() != 1 {
            return Err("the camera is multisampled; clouds need Msaa::Off on it".into());
        }
        let world_from_view = frame.extracted_view.world_from_view.to_matrix();
        let view = camera_view(&world_from_view, &frame.extracted_view.clip_from_view, frame.clouds.ground_y)?;
        if view.roll_deg > 0.5 && !self.warned_roll {
            self.warned_roll = true;
            warn!(
                "the camera rolls {:.1} degrees; Cumulus cameras do not roll, so clouds and meshes disagree",
                view.roll_deg
            );
        }

        let mut scene = frame.clouds.scene.clone();
        scene.camera.position_m = view.position_m;
        scene.camera.yaw_deg = view.yaw_deg;
        scene.camera.pitch_deg = view.pitch_deg;
        scene.camera.look_at_m = None;
        scene.camera.fov_y_deg = view.fov_y_deg;
        scene.camera.size = size;
        scene.render.exposure_ev100 = ev100_of(frame.camera.exposure);
        scene.clamp_view_to_allowed();
        self.check(&scene)?;

        let readiness = if scene.clouds.enabled { luts.ensure(device, queue, &scene.clouds) } else { Readiness::Ready };
        if readiness == Readiness::Ready {
            self.ready_clouds = Some(scene.clouds.clone());
        } else {
            match &self.ready_clouds {
                Some(ready) => lut_builds::copy_lut_inputs(ready, &mut scene.clouds),
                None => scene.clouds.enabled = false,
            }
        }
        self.renderer.configure(device, queue, &scene, size, luts.store()).map_err(|e| e.to_string())?;
        self.renderer.update(queue, &scene);
        let target = FrameTarget { color, depth: Some(CallerDepth { texture: depth_texture, projection: view.depth }) };
        self.renderer.configure_target(device, &target).map_err(|e| e.to_string())?;
        self.renderer.render_to(encoder, &mut Timer::disabled(), &target).map_err(|e| e.to_string())?;
        Ok(readiness)
    }

    /// Checks the settings as `cumulus render` checks a scene file, whenever they change (the
    /// per-frame camera, sun, exposure and time are clamped into range instead).
    fn check(&mut self, scene: &Scene) -> Result<(), String> {
        let mut settings = scene.clone();
        let defaults = Scene::default();
        settings.camera = defaults.camera;
        settings.sun = defaults.sun;
        settings.render.exposure_ev100 = defaults.render.exposure_ev100;
        settings.clouds.time_s = 0.0;
        if let Some((checked, result)) = &self.checked
            && *checked == settings
        {
            return result.clone();
        }
        let result =
            Scene::parse(&scene.to_toml_string(), "the Clouds component", &[]).map(|_| ()).map_err(|e| e.to_string());
        self.checked = Some((settings, result.clone()));
        result
    }
}

//! The frame of a scene as the path tracer sees it: the cloud field the renderer generates
//! (the same CPU twin of `field_generate.wgsl`, so the same particles), the scene's sun, sky,
//! ground and air, and the renderer's camera.

use crate::environment::Environment;
use crate::medium::{Medium, Shape};
use crate::tracer::{AirLight, Camera, Frame, SunSampling};
use cumulus_core::Scene;
use cumulus_core::field::{CoverageMaps, FieldParams, Frustum, WeatherMapError};
use cumulus_core::noise::NoiseVolume;
use cumulus_core::phase::PhaseFunction;

/// The camera of `scene` at image size `size` (the renderer's: the field's curved-Earth eye in
/// `params`, the scene's orientation and field of view).
#[must_use]
pub fn camera(scene: &Scene, params: &FieldParams, size: [u32; 2]) -> Camera {
    let (forward, right, up) = scene.camera.basis();
    let tan_y = scene.camera.tan_half_fov_y();
    Camera { eye: params.eye, forward, right, up, tan_half: [tan_y * size[0] as f32 / size[1] as f32, tan_y], size }
}

/// The frame of `scene` at `size`. The field keeps every particle of the lattice, not only
/// those the renderer's culling keeps for the view: light scattered by clouds outside the view
/// reaches what is in it.
pub fn from_scene(scene: &Scene, size: [u32; 2]) -> Result<Frame, WeatherMapError> {
    let clouds = &scene.clouds;
    let noise = NoiseVolume::new(clouds.seed);
    let params = FieldParams::new(scene, size[0] as f32 / size[1] as f32);
    let particles = if clouds.enabled {
        let maps = CoverageMaps::new(clouds)?;
        FieldParams { frustum: Frustum::everything(), ..params.clone() }.generate(&maps, &noise)
    } else {
        Vec::new()
    };
    let sigma = clouds.extinction_per_m * clouds.density;
    let mut environment = Environment::from_scene(scene);
    let top = particles.iter().map(|p| {
        let radius = p.semi_axes.into_iter().fold(0.0f32, f32::max);
        environment.altitude(glam::Vec3::from_array(p.center)) + f64::from(radius)
    });
    environment.include_cloud_top(top.fold(0.0, f64::max));
    Ok(Frame {
        medium: Medium::new(&particles, Shape::Model(clouds.density_model), noise, sigma),
        environment,
        phase: PhaseFunction::from_clouds(clouds),
        camera: camera(scene, &params, size),
        sun_sampling: SunSampling::Aureole,
        air_light: AirLight::Clear,
        scattered: None,
    })
}

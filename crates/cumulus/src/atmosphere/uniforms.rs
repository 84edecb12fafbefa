//! Rust mirrors of the uniform structs in `atmosphere/types.wgsl` (same names, same layout; the
//! layout test below holds them together).

use bytemuck::{Pod, Zeroable};
use cumulus_core::scene::{self, Scene};
use glam::Vec3;

use crate::compose::sun_rect::{SunRect, sun_rect};

/// Metres per kilometre: the shaders work in km so planet-scale positions keep f32 precision.
const M_PER_KM: f32 = 1000.0;

pub use cumulus_core::atmosphere::{SUN_ANGULAR_RADIUS, SUN_LIMB_DARKENING};

/// Mirror of WGSL `Atmosphere`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct AtmosphereUniform {
    pub rayleigh_scattering: [f32; 4],
    pub mie_scattering: [f32; 4],
    pub mie_extinction: [f32; 4],
    pub ozone_absorption: [f32; 4],
    pub ground_albedo: [f32; 4],
    pub bottom_radius: f32,
    pub top_radius: f32,
    pub rayleigh_scale_height: f32,
    pub mie_scale_height: f32,
    pub ozone_center: f32,
    pub ozone_half_width: f32,
    pub mie_g: f32,
    pub _pad: f32,
}

fn per_km(c: [f32; 3]) -> [f32; 4] {
    [c[0] * M_PER_KM, c[1] * M_PER_KM, c[2] * M_PER_KM, 0.0]
}

impl AtmosphereUniform {
    /// The scene's atmosphere (SI units) in the shaders' kilometre units.
    pub fn new(atmosphere: &scene::Atmosphere, ground: &scene::Ground) -> Self {
        let a = atmosphere;
        let mie_extinction = [0, 1, 2].map(|i| a.mie_scattering[i] + a.mie_absorption[i]);
        let albedo = ground.albedo;
        Self {
            rayleigh_scattering: per_km(a.rayleigh_scattering),
            mie_scattering: per_km(a.mie_scattering),
            mie_extinction: per_km(mie_extinction),
            ozone_absorption: per_km(a.ozone_absorption),
            ground_albedo: [albedo[0], albedo[1], albedo[2], 0.0],
            bottom_radius: a.planet_radius_m / M_PER_KM,
            top_radius: a.top_radius_m / M_PER_KM,
            rayleigh_scale_height: a.rayleigh_scale_height_m / M_PER_KM,
            mie_scale_height: a.mie_scale_height_m / M_PER_KM,
            ozone_center: a.ozone_center_m / M_PER_KM,
            ozone_half_width: a.ozone_half_width_m / M_PER_KM,
            mie_g: a.mie_g,
            _pad: 0.0,
        }
    }
}

/// Mirror of WGSL `Frame`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct FrameUniform {
    pub camera_position: [f32; 4],
    pub camera_forward: [f32; 4],
    pub camera_right: [f32; 4],
    pub camera_up: [f32; 4],
    pub sun_direction: [f32; 4],
    pub sun_illuminance: [f32; 4],
    pub size: [u32; 2],
    pub exposure: f32,
    pub sun_angular_radius: f32,
    pub sun_limb_darkening: f32,
    /// The square of pixels the sun disk may touch ([`sun_rect`]): its side (0: no pixel sees
    /// the sun) and top-left pixel.
    pub sun_rect_size: u32,
    pub sun_rect_origin: [i32; 2],
}

fn vec4(v: Vec3) -> [f32; 4] {
    [v.x, v.y, v.z, 0.0]
}

/// Camera position in the shaders' planet-centred kilometre frame. The scene's (x, z) are
/// distances along the ground from the origin, wrapped onto the sphere, and y is the altitude
/// above it: the world axes are the planet frame at the origin, whose up is +y.
pub fn planet_position_km(position_m: [f32; 3], planet_radius_m: f32) -> Vec3 {
    let [x, y, z] = position_m;
    let radius_km = (planet_radius_m + y) / M_PER_KM;
    Vec3::new(x, planet_radius_m, z).normalize() * radius_km
}

impl FrameUniform {
    /// Camera, sun and output settings of `scene` for an image of `size` pixels.
    pub fn new(scene: &Scene, size: [u32; 2]) -> Self {
        let cam = &scene.camera;
        let (forward, right, up) = cam.basis();
        let tan_half = cam.tan_half_fov_y();
        let aspect = size[0] as f32 / size[1] as f32;
        let e = scene.sun.illuminance_lux;
        let (right, up) = (right * tan_half * aspect, up * tan_half);
        let sun = scene.sun.direction();
        let rect = sun_rect(forward, right, up, sun, SUN_ANGULAR_RADIUS, size);
        Self {
            camera_position: vec4(planet_position_km(cam.position_m, scene.atmosphere.planet_radius_m)),
            camera_forward: vec4(forward),
            camera_right: vec4(right),
            camera_up: vec4(up),
            sun_direction: vec4(sun),
            sun_illuminance: [e, e, e, 0.0],
            size,
            exposure: scene.render.exposure(),
            sun_angular_radius: SUN_ANGULAR_RADIUS,
            sun_limb_darkening: SUN_LIMB_DARKENING,
            sun_rect_size: rect.map_or(0, |r| r.size),
            sun_rect_origin: rect.map_or([0; 2], |r| r.origin),
        }
    }

    /// The square the compose pass's sun dispatch covers, if any pixel sees the sun.
    pub fn sun_rect(&self) -> Option<SunRect> {
        (self.sun_rect_size > 0).then_some(SunRect { origin: self.sun_rect_origin, size: self.sun_rect_size })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    macro_rules! assert_layout {
        ($ty:ty, $name:literal, [$($field:ident),* $(,)?]) => {
            crate::gpu::shaders::assert_wgsl_layout!(include_str!("types.wgsl"), $ty, $name, [$($field),*])
        };
    }

    #[test]
    fn atmosphere_layout_matches_wgsl() {
        assert_layout!(
            AtmosphereUniform,
            "Atmosphere",
            [
                rayleigh_scattering,
                mie_scattering,
                mie_extinction,
                ozone_absorption,
                ground_albedo,
                bottom_radius,
                top_radius,
                rayleigh_scale_height,
                mie_scale_height,
                ozone_center,
                ozone_half_width,
                mie_g,
                _pad,
            ]
        );
    }

    #[test]
    fn frame_layout_matches_wgsl() {
        assert_layout!(
            FrameUniform,
            "Frame",
            [
                camera_position,
                camera_forward,
                camera_right,
                camera_up,
                sun_direction,
                sun_illuminance,
                size,
                exposure,
                sun_angular_radius,
                sun_limb_darkening,
                sun_rect_size,
                sun_rect_origin,
            ]
        );
    }

    #[test]
    fn camera_above_origin_is_radial() {
        let p = planet_position_km([0.0, 300.0, 0.0], 6_360_000.0);
        assert!((p - Vec3::new(0.0, 6360.3, 0.0)).length() < 1e-3);
        // Off the origin the altitude is still measured along the local vertical.
        let q = planet_position_km([500_000.0, 1000.0, 0.0], 6_360_000.0);
        assert!((q.length() - 6361.0).abs() < 1e-3);
    }
}

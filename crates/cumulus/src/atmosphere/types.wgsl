// Uniform structs of the atmosphere and compose passes. Rust mirrors: atmosphere/uniforms.rs
// (`AtmosphereUniform`, `FrameUniform`); a unit test checks their layouts against this file.

struct Atmosphere {
    rayleigh_scattering: vec4<f32>, // xyz: 1/km at the ground
    mie_scattering: vec4<f32>,      // xyz: 1/km at the ground
    mie_extinction: vec4<f32>,      // xyz: scattering + absorption, 1/km at the ground
    ozone_absorption: vec4<f32>,    // xyz: 1/km at the tent's peak
    ground_albedo: vec4<f32>,       // xyz: Lambertian albedo of the planet surface
    bottom_radius: f32,             // km
    top_radius: f32,                // km
    rayleigh_scale_height: f32,     // km
    mie_scale_height: f32,          // km
    ozone_center: f32,              // km above the ground
    ozone_half_width: f32,          // km
    mie_g: f32,                     // Cornette-Shanks asymmetry
    _pad: f32,
}

struct Frame {
    camera_position: vec4<f32>, // xyz: km from the planet centre
    camera_forward: vec4<f32>,  // xyz: unit view direction
    camera_right: vec4<f32>,    // xyz: right, scaled by tan(fov_y / 2) * aspect
    camera_up: vec4<f32>,       // xyz: up, scaled by tan(fov_y / 2)
    sun_direction: vec4<f32>,   // xyz: unit vector toward the sun
    sun_illuminance: vec4<f32>, // xyz: illuminance at the top of the atmosphere, lux per channel
    size: vec2<u32>,            // output image, pixels
    exposure: f32,              // linear multiplier on radiance, from EV100
    sun_angular_radius: f32,    // radians
    sun_limb_darkening: f32,    // linear limb-darkening coefficient u
    sun_rect_size: u32,         // the compose pass's sun square (compose/sun_rect.rs): side, px; 0: none
    sun_rect_origin: vec2<i32>, // its top-left pixel
}

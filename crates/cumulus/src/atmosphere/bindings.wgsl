// Group 0 of every atmosphere and compose pass: one fixed index per resource. Each pass uses the
// subset it reads; its pipeline layout is derived from the shader, so unused entries drop out.

#import atmosphere_types

@group(0) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(0) @binding(1) var<uniform> frame: Frame;
@group(0) @binding(2) var lut_sampler: sampler;
@group(0) @binding(3) var transmittance_lut: texture_2d<f32>;
@group(0) @binding(4) var multiscattering_lut: texture_2d<f32>;
@group(0) @binding(5) var irradiance_lut: texture_2d<f32>;
@group(0) @binding(6) var sky_view_lut: texture_2d<f32>;
@group(0) @binding(7) var aerial_perspective_lut: texture_3d<f32>;

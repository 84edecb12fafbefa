// The tile rasterizer's shared declarations: the camera view and its screen tiles.

#import particle_geometry

struct RasterUniform {
    eye: vec3f,
    tile_size: u32,
    right: vec3f,
    tiles_x: u32,
    up: vec3f,
    tiles_y: u32,
    forward: vec3f,
    depth_bits: u32,
    tan_half: vec2f,
    size: vec2u,
    // Depth keys: log2(1 + d / DEPTH_SCALE_M) / log2(1 + far / DEPTH_SCALE_M).
    far: f32,
    capacity: u32,
    // Extinction per unit particle density (clouds.extinction_per_m x clouds.density).
    extinction: f32,
    // Pending segments per pixel in volume mode (0: alpha blending).
    pending: u32,
    // The cloud layer's base altitude (world metres), where the shading pass's smoothing
    // grid starts (particle_shading.wgsl).
    layer_base_m: f32,
    // The weights of the particles' light terms the tile pass draws (render.light_term: 1 for
    // every term but in a diagnosis): the sun's beam, the diffused sunlight, the sky's and the
    // ground's light.
    term_beam: f32,
    term_diffused_sun: f32,
    term_sky_ground: f32,
    // The light pass's nearness length, with which the shading pass weights the cloud under
    // each particle (particle_shading.wgsl's depth_below); 0 without occlusion.
    diffusion_length_m: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

const DEPTH_SCALE_M: f32 = 10.0;

// Unit view ray through pixel centre `pixel` (y down).
fn camera_ray(r: RasterUniform, pixel: vec2f) -> vec3f {
    let ndc = vec2f(2.0 * pixel.x / f32(r.size.x) - 1.0, 1.0 - 2.0 * pixel.y / f32(r.size.y));
    return normalize(r.forward + ndc.x * r.tan_half.x * r.right + ndc.y * r.tan_half.y * r.up);
}

// Light occlusion's shared declarations: the light view (an orthographic view along the sun,
// fitted on the GPU to the particles), its bounds, and ray-ellipsoid chords (cumulus-core
// field::occlusion is the CPU twin).

#import field_types
#import particle_geometry

struct LightUniform {
    // Light-space basis: x = right, y = up, depth = toward_sun (larger is nearer the sun).
    right: vec3f,
    tiles: u32,
    up: vec3f,
    depth_bits: u32,
    toward_sun: vec3f,
    // Largest semi-axis any particle can have: how far behind a particle's centre (from the sun)
    // an occluder's centre may lie and still reach in front of it.
    max_radius: f32,
    // Extinction per unit particle density (extinction x the reference particle's mean fill).
    sigma: f32,
    // Mean cosine g of the phase function: light diffuses with the scaled depth (1 - g) tau
    // (field::transport).
    mean_cosine: f32,
    map_size: u32,
    capacity: u32,
    // Distance (m) over which diffused light is exchanged along the sun's ray: clouds farther
    // along it than this send back little of their light (field::transport::diffusion_weight).
    diffusion_length: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

const MIN_TRANSMITTANCE: f32 = 0.01;

struct LightBounds {
    lo: vec3f,
    hi: vec3f,
}

// Bounds as stored by light_bounds: atomicMax of ordered(-min) in [0..3], of ordered(max) in [3..6].
fn decode_bounds(b: array<u32, 8>) -> LightBounds {
    return LightBounds(
        -vec3f(unordered(b[0]), unordered(b[1]), unordered(b[2])),
        vec3f(unordered(b[3]), unordered(b[4]), unordered(b[5])),
    );
}

fn light_space(light: LightUniform, p: vec3f) -> vec3f {
    return vec3f(dot(p, light.right), dot(p, light.up), dot(p, light.toward_sun));
}

// Half-extents of the particle's ellipsoid along the light's x and y axes (exact for an
// orthographic view).
fn light_extent(light: LightUniform, p: Particle) -> vec2f {
    return vec2f(ellipsoid_reach(p, light.right), ellipsoid_reach(p, light.up));
}

// Tile of light-space point (x, y) in the N x N grid over the bounds.
fn light_tile(light: LightUniform, bounds: LightBounds, xy: vec2f) -> vec2i {
    let uv = (xy - bounds.lo.xy) / max(bounds.hi.xy - bounds.lo.xy, vec2f(1e-3));
    return clamp(vec2i(floor(uv * f32(light.tiles))), vec2i(0), vec2i(i32(light.tiles) - 1));
}

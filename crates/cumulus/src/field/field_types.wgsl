// The cloud field's shared types: the particle record every cloud pass reads (cumulus-core
// field::Particle) and the generation uniform (field::FieldUniform).

struct Particle {
    center: vec3f,
    density: f32,
    semi_axes: vec3f,
    morph: f32,
    // Particle space to world, (x, y, z, w).
    rotation: vec4f,
    id: u32,
    flags: u32,
    // Optical depth of the other particles along the sun's ray through this one: toward the
    // sun, away from it (light occlusion; field::transport turns them into its light).
    sun_optical_depth: vec2f,
}

const FLAG_VISIBLE: u32 = 1u;

// Whether the camera draws particle p: in the view and not faded out. The camera's tile lists
// hold these (camera_bin.wgsl), and the particle shading pass lights these.
fn drawn(p: Particle) -> bool {
    return (p.flags & FLAG_VISIBLE) != 0u && p.density * p.morph > 0.0;
}

struct FieldUniform {
    camera_ground: vec2f,
    planet_radius: f32,
    altitude: f32,
    thickness: f32,
    coverage: f32,
    seed: u32,
    weather_extent: f32,
    detail_offset: vec2f,
    weather_offset: vec2f,
    shape_offset: vec3f,
    shadow_reach: f32,
    toward_sun: vec3f,
    cell_size: f32,
    rings: u32,
    inner: u32,
    layers: u32,
    // FIELD_KEEP_ALL | FIELD_USER_WEATHER | FIELD_USER_HEIGHT
    flags: u32,
    // ShapeProfile: dome depth, horizontal spread, base flatness, top taper.
    shape: vec4f,
    planes: array<vec4f, 6>,
}

const FIELD_KEEP_ALL: u32 = 1u;
const FIELD_USER_WEATHER: u32 = 2u;
const FIELD_USER_HEIGHT: u32 = 4u;

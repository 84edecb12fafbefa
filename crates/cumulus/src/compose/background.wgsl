// Background pass: what lies behind the clouds, per unit sun illuminance, at up to an eighth of
// the image's resolution across and all of it down (BACKGROUND_COLUMNS in mod.rs), in two
// layers the compose pass filters bilinearly: layer 0 for pixels whose ray meets the ground,
// the air's in-scatter up to the ground and the ground's radiance through the air
// (ground.wgsl); layer 1 for the others, the in-scatter into space. From each the light shafts'
// removal is taken (light_shafts.wgsl: what the cloud shadows take out of the air's single
// scattering), up to the ground or to SHAFT_MAX_KM; the tile passes take out the part in front
// of the clouds.
// Neither clamps at zero: the two removal estimates (the shaft volume's march and the LUTs'
// in-scatter) need not agree where shadows cover most of the air, and the compose pass clamps
// the sum, as it did when it took the whole removal out at once.
//
// The sky-view LUT's in-scatter is smooth across the screen but for the horizon, the shaft
// volume has a column per up to 16 pixels, and the ground's own light is at half these rows;
// what changes fast is the distance to the ground next to the horizon, down the screen, hence
// all the rows. On a software GPU the sky-view and shaft lookups per pixel were a third of the
// compose pass; here, two layers for an eighth of the pixels, they cost a quarter of that.
//
// The horizon stays as sharp as the image: a layer-0 texel whose ray misses the ground holds the
// ground at the horizon (toward_ground), a layer-1 texel whose ray meets it the sky just above
// the horizon (toward_sky), so each pixel filters only values of its own side.

#import functions
#import compose_inputs

@group(1) @binding(0) var background_out: texture_storage_2d_array<rgba16float, write>;
@group(1) @binding(1) var shaft_volume: texture_3d<f32>;
@group(1) @binding(2) var ground_radiance: texture_2d<f32>;

// `dir`, or where it comes nearer the ground, the direction of the same azimuth at the centre
// of the sky-view LUT's last row above the horizon (sky_view_uv: y = (1 - sqrt(1 - z / z_h)) / 2
// for zenith angles z < z_h, that row's centre at y = (n/2 - 1) / (n - 1) of n rows). The LUT's
// rows on either side of the horizon meet there; a ray nearer it reads the in-scatter toward the
// ground half blended in.
fn toward_sky(origin: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let rows = f32(SKY_VIEW_LUT_SIZE.y - 1u);
    let raised = cos(acos(horizon_cosine(origin)) * (1.0 - 1.0 / (rows * rows)));
    return select(at_zenith_cosine(origin, dir, raised), dir, dot(dir, normalize(origin)) >= raised);
}

// The air's in-scatter along `dir` from the camera, to the ground or into space (the sky-view
// LUT), per unit sun illuminance.
fn sky_inscatter(camera: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let angles = zenith_and_sun_azimuth(camera, dir, frame.sun_direction.xyz);
    let uv = sky_view_uv(clamp_radius(length(camera)), angles.x, angles.y);
    return textureSampleLevel(sky_view_lut, lut_sampler, uv, 0.0).rgb;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(background_out);
    if any(id.xy >= dims) {
        return;
    }
    let camera = frame.camera_position.xyz;
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(dims);
    let view = view_direction_uv(uv);
    let down = toward_ground(camera, view);
    let extent = ray_extent_from(camera, down);
    let ground = textureSampleLevel(ground_radiance, lut_sampler, uv, 0.0).rgb;
    let to_ground = sky_inscatter(camera, down) + ground - shadowed_inscatter(shaft_volume, uv, min(extent.length, SHAFT_MAX_KM));
    textureStore(background_out, id.xy, 0, vec4<f32>(to_ground, 1.0));
    let to_space = sky_inscatter(camera, toward_sky(camera, view)) - shadowed_inscatter(shaft_volume, uv, SHAFT_MAX_KM);
    textureStore(background_out, id.xy, 1, vec4<f32>(to_space, 1.0));
}

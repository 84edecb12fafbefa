// Ground pass: the radiance the ground sends to the camera (Lambertian, in cloud shadow, seen
// through the atmosphere), per unit sun illuminance, at an eighth of the image's resolution
// across and half of it down (GROUND_SCALE in mod.rs); the background pass (background.wgsl)
// adds it, filtered bilinearly, to the air's light toward the ground. Each texel's ground is
// seen through its own air: next to the horizon the ground points of neighbouring texels lie
// kilometres apart. The ground's light changes at the scale of
// the cloud shadows' map texels (tens of metres and more) and the ground has no texture; only
// near the horizon do shadows shrink to a few pixels, and there they are foreshortened into
// horizontal bands, so the vertical axis keeps more resolution (docs/lighting.md has the FLIP
// of each choice). The sky light through the clouds (seven map lookups) and the shadow are then
// evaluated for a sixteenth of the pixels.
//
// A texel whose ray misses the ground holds the ground at the horizon instead (its ray lowered
// to just below it, toward_ground): a pixel that meets the ground next to the horizon then
// filters only ground values, and the horizon stays as sharp as the image.

#import functions
#import particle_light
#import compose_inputs
#import ground_light

@group(1) @binding(0) var ground_out: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(ground_out);
    if any(id.xy >= dims) {
        return;
    }
    let camera = frame.camera_position.xyz;
    let sun = frame.sun_direction.xyz;
    let dir = toward_ground(camera, view_direction_uv((vec2<f32>(id.xy) + 0.5) / vec2<f32>(dims)));
    let extent = ray_extent_from(camera, dir);
    // Lambertian ground lit by the attenuated sun and the sky, under the clouds: the direct sun
    // through them (sharp shadows), the sunlight they transmit diffusely, and the sky light
    // that diffuses through them (field::transport).
    let pg = camera + dir * extent.length;
    let normal = normalize(pg);
    let cos_sun = dot(normal, sun);
    let world = world_from_planet_km(pg);
    let bounds = decode_bounds(light_bounds);
    let column = cloud_column(light, bounds, shadow_map, world);
    let middle_m = 0.5 * (shafts.cloud_base_m + shafts.cloud_top_m);
    let from_clouds = light_from_clouds(light, bounds, shadow_map, world, cos_sun, middle_m);
    let sun_ground = column.x * max(cos_sun, 0.0) + from_clouds.y;
    // The light that bounces between the ground and the cloud bases adds to it.
    let bounce = ground_bounce(atmosphere.ground_albedo.xyz, from_clouds.z);
    let irradiance = (sun_transmittance(pg, sun) * sun_ground + sky_irradiance(pg, sun) * from_clouds.x) * bounce;
    let ground = atmosphere.ground_albedo.xyz / PI * irradiance * transmittance_between(camera, pg);
    textureStore(ground_out, id.xy, vec4<f32>(ground, 1.0));
}

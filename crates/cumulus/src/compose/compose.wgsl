// Compose pass: per pixel, the radiance that reaches the camera from the sky, the sun disk and the
// ground (in cloud shadow), in absolute units (cd/m^2 per channel), with the rasterizer's clouds
// composed over it; then exposed and tonemapped. One pass from radiance to display values, so no
// full-resolution HDR image has to be kept between passes (16 bytes a pixel).
//
// Where the caller's depth buffer (library API) has geometry, the result is only what lies in
// front of it: the clouds nearer than the geometry with their aerial perspective, as a colour and
// an alpha (1 - cloud transmittance) to blend over the caller's colour; elsewhere alpha is 1.
// Colours are straight (not premultiplied by alpha).

#import functions
#import cloud_shadow
#import particle_light
#import tonemap
#import caller_depth

// Outputs, each written when it has the image's size (1 x 1 stand-ins otherwise): display-encoded
// 8-bit (ldr_texture, the caller's 8-bit targets), absolute radiance in f32 (hdr_texture, for
// export), exposed linear radiance in f16 (the caller's Rgba16Float targets).
@group(1) @binding(0) var ldr_out: texture_storage_2d<rgba8unorm, write>;
@group(1) @binding(1) var hdr_out: texture_storage_2d<rgba32float, write>;
@group(1) @binding(2) var linear_out: texture_storage_2d<rgba16float, write>;
@group(1) @binding(3) var<uniform> caller: CallerDepth;
@group(1) @binding(4) var caller_depth: texture_depth_2d;

// Cloud shadows (light/): the light view, its bounds and its optical-depth map.
@group(2) @binding(0) var<uniform> light: LightUniform;
@group(2) @binding(1) var<storage, read> light_bounds: array<u32, 8>;
@group(2) @binding(2) var shadow_map: texture_2d<f32>;
// Clouds (raster/): radiance and transmittance, and their representative depth in metres, at
// the image's size or a fraction of it; 1 x 1 means no clouds.
@group(2) @binding(3) var cloud_radiance: texture_2d<f32>;
@group(2) @binding(4) var cloud_depth: texture_2d<f32>;
// Light shafts: the clouds' base altitude (m) and whether shafts are drawn; the layer's top (m)
// for the sky light under it.
struct Shafts {
    cloud_base_m: f32,
    enabled: u32,
    steps: u32,
    cloud_top_m: f32,
}
@group(2) @binding(5) var<uniform> shafts: Shafts;

// Light shafts: the single-scattered sunlight that the clouds' shadows take out of the air
// between the camera and `t_end_km` along `dir`, below the cloud base (where the light-space
// map holds the whole field's transmittance toward the sun). Subtracted from the in-scatter
// the sky-view and aerial-perspective LUTs give, which assumes no clouds.
// The steps cover only the part of [0, t_end_km] below the cloud base, where shadows are.
fn shadowed_inscatter(camera: vec3<f32>, dir: vec3<f32>, t_end_km: f32) -> vec3<f32> {
    if shafts.enabled == 0u || light.map_size == 0u || t_end_km <= 0.0 {
        return vec3<f32>(0.0);
    }
    let below = ball_interval(camera, dir, atmosphere.bottom_radius + shafts.cloud_base_m / 1000.0);
    let t0 = max(below.x, 0.0);
    let t1 = min(below.y, t_end_km);
    if t1 <= t0 {
        return vec3<f32>(0.0);
    }
    let bounds = decode_bounds(light_bounds);
    let sun = frame.sun_direction.xyz;
    let cos_theta = dot(dir, sun);
    let phase_r = rayleigh_phase(cos_theta);
    let phase_m = mie_phase(cos_theta, atmosphere.mie_g);
    let dt = (t1 - t0) / f32(shafts.steps);
    var transmittance = transmittance_between(camera, camera + dir * t0);
    var removed = vec3<f32>(0.0);
    for (var k = 0u; k < shafts.steps; k++) {
        let p = camera + dir * (t0 + (f32(k) + 0.5) * dt);
        let r = length(p);
        let h_km = r - atmosphere.bottom_radius;
        let m = medium_at(h_km);
        if h_km * 1000.0 < shafts.cloud_base_m {
            let world = world_from_planet_km(p);
            let shadow = 1.0 - cloud_shadow(light, bounds, shadow_map, world);
            if shadow > 0.0 {
                let sun_t = transmittance_to_top(r, dot(p, sun) / r) * planet_shadow(p, sun);
                let single = (m.rayleigh_scattering * phase_r + m.mie_scattering * phase_m) * sun_t;
                removed += transmittance * single * shadow * segment_weight(m.extinction, dt);
            }
        }
        transmittance *= exp(-m.extinction * dt);
    }
    return removed * frame.sun_illuminance.xyz;
}

// Farthest light shafts are marched, km.
const SHAFT_MAX_KM: f32 = 60.0;

// Sub-pixel samples per axis where the sun disk may cover part of a pixel.
const SUN_SUBSAMPLES: u32 = 8u;

fn view_direction(pixel: vec2<f32>) -> vec3<f32> {
    let uv = pixel / vec2<f32>(frame.size);
    let ndc = vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    return normalize(frame.camera_forward.xyz + ndc.x * frame.camera_right.xyz + ndc.y * frame.camera_up.xyz);
}

// Radiance of the sun disk in direction dir, per unit illuminance at the top of the atmosphere:
// the linear limb-darkening law I(mu) = 1 - u (1 - mu), normalised so the disk integrates to 1
// (mean intensity over the disk is 1 - u/3).
fn sun_disk(dir: vec3<f32>) -> f32 {
    let alpha = frame.sun_angular_radius;
    let cos_angle = dot(dir, frame.sun_direction.xyz);
    let cos_alpha = cos(alpha);
    if cos_angle < cos_alpha {
        return 0.0;
    }
    let angle = acos(min(cos_angle, 1.0));
    let x = angle / alpha;
    let mu = sqrt(max(0.0, 1.0 - x * x));
    let u = frame.sun_limb_darkening;
    let solid_angle = 2.0 * PI * (1.0 - cos_alpha);
    return (1.0 - u * (1.0 - mu)) / (solid_angle * (1.0 - u / 3.0));
}

// The sun disk averaged over the pixel, so a disk smaller than a pixel keeps its energy.
fn sun_disk_pixel(pixel: vec2<f32>, center_dir: vec3<f32>) -> f32 {
    let pixel_angle = 2.0 * length(frame.camera_up.xyz) / f32(frame.size.y);
    let angle = acos(clamp(dot(center_dir, frame.sun_direction.xyz), -1.0, 1.0));
    if angle > frame.sun_angular_radius + 1.5 * pixel_angle {
        return 0.0;
    }
    var sum = 0.0;
    for (var j = 0u; j < SUN_SUBSAMPLES; j++) {
        for (var i = 0u; i < SUN_SUBSAMPLES; i++) {
            let offset = (vec2<f32>(f32(i), f32(j)) + 0.5) / f32(SUN_SUBSAMPLES) - 0.5;
            sum += sun_disk(view_direction(pixel + offset));
        }
    }
    return sum / f32(SUN_SUBSAMPLES * SUN_SUBSAMPLES);
}

struct CloudSample {
    radiance: vec4<f32>,
    depth_m: f32,
}

// The clouds at full-resolution pixel centre `pixel`. The cloud targets may be smaller than the
// image (render.cloud_scale): then a depth-aware bilinear upsample of the 2 x 2 texels around
// it, each weighted by its bilinear weight and dropped where its cloud lies behind this pixel's
// ground (or is the 1 x 1 "no clouds" target).
fn clouds_at(pixel: vec2<f32>, scene_depth_m: f32) -> CloudSample {
    let dims = textureDimensions(cloud_radiance);
    var none: CloudSample;
    none.radiance = vec4<f32>(0.0, 0.0, 0.0, 1.0);
    none.depth_m = 3.0e38;
    if all(dims == vec2<u32>(1u)) && any(frame.size != vec2<u32>(1u)) {
        return none;
    }
    let q = pixel * vec2<f32>(dims) / vec2<f32>(frame.size) - 0.5;
    let base = floor(q);
    let f = q - base;
    var sum = vec4<f32>(0.0);
    var weight = 0.0;
    var depth = 3.0e38;
    for (var j = 0; j < 2; j++) {
        for (var i = 0; i < 2; i++) {
            let texel = clamp(vec2<i32>(base) + vec2<i32>(i, j), vec2<i32>(0), vec2<i32>(dims) - 1);
            let w = select(1.0 - f.x, f.x, i == 1) * select(1.0 - f.y, f.y, j == 1);
            let c = textureLoad(cloud_radiance, texel, 0);
            let d = textureLoad(cloud_depth, texel, 0).r;
            if c.a < 1.0 && d > scene_depth_m {
                continue;
            }
            sum += w * c;
            weight += w;
            if c.a < 1.0 {
                depth = min(depth, d);
            }
        }
    }
    if weight < 0.01 {
        return none;
    }
    var s: CloudSample;
    s.radiance = sum / weight;
    s.depth_m = depth;
    return s;
}

// The least cloud transmittance among the texels clouds_at blends for this pixel (what lies
// behind every cloud there, such as the sun, is hidden by the most opaque of them).
fn cloud_transmittance_toward_infinity(pixel: vec2<f32>) -> f32 {
    let dims = textureDimensions(cloud_radiance);
    if all(dims == vec2<u32>(1u)) && any(frame.size != vec2<u32>(1u)) {
        return 1.0;
    }
    let base = vec2<i32>(floor(pixel * vec2<f32>(dims) / vec2<f32>(frame.size) - 0.5));
    var t = 1.0;
    for (var j = 0; j < 2; j++) {
        for (var i = 0; i < 2; i++) {
            let texel = clamp(base + vec2<i32>(i, j), vec2<i32>(0), vec2<i32>(dims) - 1);
            t = min(t, textureLoad(cloud_radiance, texel, 0).a);
        }
    }
    return t;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= frame.size) {
        return;
    }
    let pixel = vec2<f32>(id.xy) + 0.5;
    let dir = view_direction(pixel);
    let camera = frame.camera_position.xyz;
    let forward = normalize(frame.camera_forward.xyz);
    let caller_m = caller_ray_distance_m(caller, caller_depth, frame.size, id.xy, dir, forward);
    var radiance = vec3<f32>(0.0);
    var alpha = 1.0;
    if caller_m < NO_GEOMETRY_M {
        // The caller's geometry hides sky, ground and what clouds lie behind it: what is left
        // is the clouds in front, L = T_air(d) C + (1 - T) inscatter(0, d), over the caller's
        // colour with alpha 1 - T (the caller's geometry gets no aerial perspective here).
        let scene_depth_m = min(ground_distance_m(camera, dir, 3.0e38), caller_m);
        let cloud = clouds_at(pixel, scene_depth_m);
        alpha = 1.0 - cloud.radiance.a;
        if alpha > 0.0 {
            let ap = aerial_perspective(pixel / vec2<f32>(frame.size), dir, min(cloud.depth_m / 1000.0, 1e4));
            radiance = (ap.transmittance * cloud.radiance.rgb + alpha * ap.inscatter) / alpha;
        }
    } else {
        radiance = sky_and_clouds(pixel, dir);
    }
    if all(textureDimensions(ldr_out) == frame.size) {
        textureStore(ldr_out, id.xy, vec4<f32>(dither_8bit(tonemap(radiance * frame.exposure, frame.tonemapper), id.xy), alpha));
    }
    if all(textureDimensions(hdr_out) == frame.size) {
        textureStore(hdr_out, id.xy, vec4<f32>(radiance, alpha));
    }
    if all(textureDimensions(linear_out) == frame.size) {
        // The f16 range (the sun disk exceeds it even exposed).
        textureStore(linear_out, id.xy, vec4<f32>(min(radiance * frame.exposure, vec3<f32>(65504.0)), alpha));
    }
}

// The fraction of the clear sky's irradiance that reaches the ground at world point p through
// the clouds: the diffuse transmittance of the cloud column (field::transport, the column along
// the sun turned vertical), averaged over the column above p and six columns where rays 45
// degrees from the zenith cross the middle of the layer, so a gap next to a cloud lets its sky
// through.
fn sky_through_clouds(p: vec3<f32>, cos_sun: f32) -> f32 {
    if light.map_size == 0u {
        return 1.0;
    }
    let bounds = decode_bounds(light_bounds);
    let k = 0.75 * (1.0 - light.mean_cosine) * max(cos_sun, MIN_SUN_SINE);
    let h = max(0.5 * (shafts.cloud_base_m + shafts.cloud_top_m) - p.y, 0.0);
    var sum = 0.0;
    for (var i = 0; i < 7; i++) {
        let angle = f32(i) * (2.0 * PI / 6.0);
        let offset = select(vec3<f32>(cos(angle) * h, 0.0, sin(angle) * h), vec3<f32>(0.0), i == 6);
        let q = p + offset + vec3<f32>(0.0, h, 0.0);
        let weight = select(2.0 / 18.0, 1.0 / 3.0, i == 6);
        sum += weight / (1.0 + k * cloud_column(light, bounds, shadow_map, q).y);
    }
    return sum;
}

// Sky, sun or ground with the clouds over them, where the caller has no geometry.
fn sky_and_clouds(pixel: vec2<f32>, dir: vec3<f32>) -> vec3<f32> {
    let camera = frame.camera_position.xyz;
    let sun = frame.sun_direction.xyz;
    let e_sun = frame.sun_illuminance.xyz;
    let r = clamp_radius(length(camera));
    let angles = zenith_and_sun_azimuth(camera, dir, sun);
    // In-scatter along the view ray up to the ground or into space.
    let inscatter = textureSampleLevel(sky_view_lut, lut_sampler, sky_view_uv(r, angles.x, angles.y), 0.0).rgb;
    var radiance = inscatter * e_sun;
    let extent = ray_extent_from(camera, dir);
    if extent.hits_ground {
        // Lambertian ground lit by the attenuated sun and the sky, seen through the atmosphere,
        // under the clouds: the direct sun through them (sharp shadows), the sunlight they
        // transmit diffusely, and the sky light that diffuses through them (field::transport).
        let pg = camera + dir * extent.length;
        let normal = normalize(pg);
        let cos_sun = dot(normal, sun);
        let world = world_from_planet_km(pg);
        let column = cloud_column(light, decode_bounds(light_bounds), shadow_map, world);
        let through = ground_irradiance(column.y, light.mean_cosine, cos_sun);
        let sun_ground = column.x * max(cos_sun, 0.0) + max(through.x - exp(-column.y) * max(cos_sun, 0.0), 0.0);
        let irradiance = sun_transmittance(pg, sun) * sun_ground + sky_irradiance(pg, sun) * sky_through_clouds(world, cos_sun);
        let ground = atmosphere.ground_albedo.xyz / PI * irradiance * e_sun;
        radiance += ground * transmittance_between(camera, pg);
    }
    // The sun disk, added after the clouds: it is 10^5 to 10^6 times brighter than the clouds
    // round it, so the bilinear upsampling of the clouds' transmittance would leak it through
    // the fringe of every cloud edge it sits behind; it takes the least transmittance of the
    // texels the pixel reads instead (sub-texel exactness is lost for the disk alone).
    var disk = 0.0;
    if !extent.hits_ground {
        disk = sun_disk_pixel(pixel, dir);
    }
    // Clouds in front: L = L_behind T + T_air(d) C + (1 - T) inscatter(0, d), the sky's
    // in-scatter in front of the cloud not being hidden by it.
    let scene_depth_m = ground_distance_m(camera, dir, 3.0e38);
    let cloud = clouds_at(pixel, scene_depth_m);
    if cloud.radiance.a < 1.0 {
        let ap = aerial_perspective(pixel / vec2<f32>(frame.size), dir, min(cloud.depth_m / 1000.0, 1e4));
        radiance = radiance * cloud.radiance.a + ap.transmittance * cloud.radiance.rgb + (1.0 - cloud.radiance.a) * ap.inscatter;
    }
    // Shafts: in-scatter in front of the ground and the clouds (whichever is nearer) loses what
    // the cloud shadows take out of it.
    let shaft_end_km = min(min(scene_depth_m, cloud.depth_m) / 1000.0, SHAFT_MAX_KM);
    radiance = max(radiance - shadowed_inscatter(camera, dir, shaft_end_km), vec3<f32>(0.0));
    if disk > 0.0 {
        let air = transmittance_to_top(length(camera), dot(normalize(camera), dir));
        radiance += disk * e_sun * air * cloud_transmittance_toward_infinity(pixel);
    }
    return radiance;
}

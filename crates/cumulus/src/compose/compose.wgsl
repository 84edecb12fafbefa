// Compose pass: per pixel, the radiance that reaches the camera, in absolute units (cd/m^2 per
// channel): what lies behind the clouds (the air's in-scatter and the ground in cloud shadow,
// less the light shafts: background.wgsl, at lower resolution) with the rasterizer's clouds
// composed over it, and the sun disk; then exposed and tonemapped. One pass from radiance to display values, so no
// full-resolution HDR image has to be kept between passes (16 bytes a pixel).
//
// Where the caller's depth buffer (library API) has geometry, the result is only what lies in
// front of it: the clouds nearer than the geometry with their aerial perspective, as a colour and
// an alpha (1 - cloud transmittance) to blend over the caller's colour; elsewhere alpha is 1.
// Colours are straight (not premultiplied by alpha).

#import functions
#import compose_inputs
#import tonemap
#import caller_depth
#import cloud_depth

// The scene's tonemapper (a TONEMAP_* of tonemap.wgsl): a constant of the pipeline, which is
// built for it (ComposePass::set_tonemapper), so the pass runs one curve and not all four (a
// software GPU evaluates every case of a switch for its SIMD lanes).
const TONEMAPPER: u32 = TONEMAPPER_VALUE;

// Whether this pipeline is the sun's (compose/sun_rect.rs): the pass runs as two dispatches, the
// main one over the image without the sun-disk path, skipping the square of pixels the sun may
// touch (frame.sun_rect_*), and this one over that square alone, with it. The path costs about a
// quarter of the pass on a software GPU even where no pixel takes it.
const SUN_PASS: bool = SUN_PASS_VALUE;

// What the pipeline writes and reads (compose::ComposeOutputs), constants of it: a software GPU
// runs every check and store of an output it does not write, and the caller-depth lookup
// where there is none, for every pixel. The display output is the exposed linear radiance in
// f16 (a caller's Rgba16Float target) if WRITE_LINEAR, else display-encoded 8-bit (ldr_texture,
// a caller's 8-bit target); with WRITE_HDR also absolute radiance in f32 (hdr_texture, for
// export). CALLER_DEPTH: the caller's depth buffer hides part of the image.
const WRITE_LINEAR: bool = OUTPUT_LINEAR_VALUE;
const WRITE_HDR: bool = OUTPUT_HDR_VALUE;
const CALLER_DEPTH: bool = CALLER_DEPTH_VALUE;

// Outputs, each a 1 x 1 stand-in where the pipeline does not write it.
@group(1) @binding(0) var ldr_out: texture_storage_2d<rgba8unorm, write>;
@group(1) @binding(1) var hdr_out: texture_storage_2d<rgba32float, write>;
@group(1) @binding(2) var linear_out: texture_storage_2d<rgba16float, write>;
@group(1) @binding(3) var<uniform> caller: CallerDepth;
@group(1) @binding(4) var caller_depth: texture_depth_2d;

// Cloud shadows and the layer's altitudes (compose_inputs); the clouds (raster/): radiance
// with the air in front of them, transmittance, and their representative depth in metres, at
// the image's size or a fraction of it; 1 x 1 means no clouds.
@group(2) @binding(3) var cloud_radiance: texture_2d<f32>;
@group(2) @binding(4) var cloud_depth: texture_2d<f32>;
// What lies behind the clouds at lower resolution, per unit sun illuminance, in two layers:
// toward the ground and toward space (background.wgsl).
@group(1) @binding(5) var background: texture_2d_array<f32>;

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

// Whether a pixel whose centre looks along `dir` may see part of the sun disk: within the
// disk's angular radius and a pixel and a half (an image's pixels subtend at most about this
// much anywhere in its field of view).
fn near_sun(dir: vec3<f32>) -> bool {
    let pixel_angle = 2.0 * length(frame.camera_up.xyz) / f32(frame.size.y);
    return dot(dir, frame.sun_direction.xyz) >= cos(frame.sun_angular_radius + 1.5 * pixel_angle);
}

// The sun disk averaged over the pixel, so a disk smaller than a pixel keeps its energy. The
// compose pass calls it only near the sun (sky_and_clouds); the subsample count is still 0
// elsewhere rather than a constant, since a loop bound that is not a constant keeps compilers
// from unrolling the loops (unrolled, they were half the cost of the pass on a software GPU).
fn sun_disk_pixel(pixel: vec2<f32>, center_dir: vec3<f32>) -> f32 {
    let n = select(0u, SUN_SUBSAMPLES, near_sun(center_dir));
    var sum = 0.0;
    for (var j = 0u; j < n; j++) {
        for (var i = 0u; i < n; i++) {
            let offset = (vec2<f32>(f32(i), f32(j)) + 0.5) / f32(n) - 0.5;
            sum += sun_disk(view_direction(pixel + offset));
        }
    }
    return sum / f32(max(n * n, 1u));
}

// The clouds at full-resolution pixel centre `pixel`: their radiance with the air in front of
// them (the tile passes add it, with the shafts' part of it; raster/tile_bindings.wgsl) and
// their transmittance. The cloud targets may be smaller than the image (render.cloud_scale):
// then a depth-aware bilinear upsample of the 2 x 2 texels around the pixel, a texel dropped
// where its cloud lies behind this pixel's ground or the caller's geometry (`scene_depth_m`):
// next to the horizon a texel may hold clouds beyond the ground of the pixel below it, and next
// to the caller's geometry clouds behind it. One gather of the four texels' depths and one
// filtered lookup at a position moved so the dropped texels get no weight: exact where a row or
// a column of the four is dropped (the horizon, the edges of geometry), and where two diagonal
// texels are, the nearest kept texel alone (eight loads, the four texels' radiance and depth,
// were a quarter of this pass on a software GPU). A 1 x 1 target is "no clouds".
fn clouds_at(pixel: vec2<f32>, scene_depth_m: f32) -> vec4<f32> {
    let dims = vec2<f32>(textureDimensions(cloud_radiance));
    let none = vec4<f32>(0.0, 0.0, 0.0, 1.0);
    if all(dims == vec2<f32>(1.0)) && any(frame.size != vec2<u32>(1u)) {
        return none;
    }
    // The sample position in texels (texel centres at integers), its footprint's first texel
    // and the bilinear fractions.
    let q = pixel * dims / vec2<f32>(frame.size) - 0.5;
    let base = floor(q);
    var f = q - base;
    // The footprint's depths at the corner the four texels share, in textureGather's order:
    // (0, 1), (1, 1), (1, 0), (0, 0).
    let depth_km = textureGather(0, cloud_depth, lut_sampler, (base + 1.0) / dims);
    let behind = depth_km * 1000.0 > vec4<f32>(scene_depth_m * 1.001) & depth_km < vec4<f32>(NO_CLOUD_KM);
    let top = behind.w || behind.z;
    let bottom = behind.x || behind.y;
    let left = behind.w || behind.x;
    let right = behind.z || behind.y;
    f.y = select(select(f.y, 0.0, bottom && !top), 1.0, top && !bottom);
    f.x = select(select(f.x, 0.0, right && !left), 1.0, left && !right);
    // A dropped texel still weighted (two diagonal ones, or all four): the kept texel of most
    // weight, if any.
    let weights = vec4<f32>((1.0 - f.x) * f.y, f.x * f.y, f.x * (1.0 - f.y), (1.0 - f.x) * (1.0 - f.y));
    let kept = select(weights, vec4<f32>(-1.0), behind);
    if any(behind & weights > vec4<f32>(0.0)) {
        let best = max(max(kept.x, kept.y), max(kept.z, kept.w));
        if best < 0.0 {
            return none;
        }
        f = select(select(select(vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), kept.z == best), vec2<f32>(1.0, 1.0), kept.y == best), vec2<f32>(0.0, 1.0), kept.x == best);
    }
    return textureSampleLevel(cloud_radiance, lut_sampler, (base + 0.5 + f) / dims, 0.0);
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

// Whether pixel p lies in the sun's square.
fn in_sun_rect(p: vec2<i32>) -> bool {
    let lo = frame.sun_rect_origin;
    return frame.sun_rect_size > 0u && all(p >= lo) && all(p < lo + i32(frame.sun_rect_size));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) invocation: vec3<u32>) {
    // The sun's dispatch covers the square from its origin; the main one the image but it.
    let p = select(vec2<i32>(invocation.xy), vec2<i32>(invocation.xy) + frame.sun_rect_origin, SUN_PASS);
    if any(p < vec2<i32>(0)) || any(vec2<u32>(p) >= frame.size) || in_sun_rect(p) != SUN_PASS {
        return;
    }
    let id = vec2<u32>(p);
    let pixel = vec2<f32>(id) + 0.5;
    let uv = pixel / vec2<f32>(frame.size);
    let dir = view_direction(pixel);
    let camera = frame.camera_position.xyz;
    let forward = normalize(frame.camera_forward.xyz);
    var caller_m = NO_GEOMETRY_M;
    if CALLER_DEPTH {
        caller_m = caller_ray_distance_m(caller, caller_depth, frame.size, id, dir, forward);
    }
    let ground_m = ground_distance_m(camera, dir, 3.0e38);
    let cloud = clouds_at(pixel, min(ground_m, caller_m));
    // The clouds in front, with the air between them and the camera.
    let opacity = 1.0 - cloud.a;
    let clouds = cloud.rgb;
    var radiance = vec3<f32>(0.0);
    var alpha = 1.0;
    if caller_m < NO_GEOMETRY_M {
        // The caller's geometry hides sky, ground and what clouds lie behind it: what is left
        // is the clouds in front, over the caller's colour with alpha 1 - T (the caller's
        // geometry gets no aerial perspective here). The shafts the tile passes take out of the
        // air in front of the clouds may exceed its in-scatter there (the two estimates need not
        // agree where shadows cover most of the air): no negative light.
        alpha = opacity;
        radiance = select(vec3<f32>(0.0), max(clouds, vec3<f32>(0.0)) / max(opacity, 1e-30), opacity > 0.0);
    } else {
        radiance = sky_and_clouds(pixel, uv, dir, ground_m, cloud);
    }
    if WRITE_LINEAR {
        // The f16 range (the sun disk exceeds it even exposed).
        textureStore(linear_out, id, vec4<f32>(min(radiance * frame.exposure, vec3<f32>(65504.0)), alpha));
    } else {
        textureStore(ldr_out, id, vec4<f32>(dither_8bit(tonemap(radiance * frame.exposure, TONEMAPPER), id), alpha));
    }
    if WRITE_HDR {
        textureStore(hdr_out, id, vec4<f32>(radiance, alpha));
    }
}

// Sky, sun or ground with the clouds (`cloud` at the pixel: their light with the air in front,
// and their transmittance) over them, where the caller has no geometry; `ground_m` is the
// distance to the ground along `dir` (3e38 where the ray misses it).
fn sky_and_clouds(pixel: vec2<f32>, uv: vec2<f32>, dir: vec3<f32>, ground_m: f32, cloud: vec4<f32>) -> vec3<f32> {
    let camera = frame.camera_position.xyz;
    let e_sun = frame.sun_illuminance.xyz;
    // The air's in-scatter to the ground or into space, the ground seen through the air, less
    // what the cloud shadows take out of the air (background.wgsl), from the layer of this
    // pixel's side of the horizon.
    let hits_ground = ground_m < 3.0e38;
    let behind = textureSampleLevel(background, lut_sampler, uv, select(1, 0, hits_ground), 0.0).rgb;
    var radiance = max(behind * e_sun * cloud.a + cloud.rgb, vec3<f32>(0.0));
    // The sun disk, added after the clouds: it is 10^5 to 10^6 times brighter than the clouds
    // round it, so the bilinear upsampling of the clouds' transmittance would leak it through
    // the fringe of every cloud edge it sits behind; it takes the least transmittance of the
    // texels the pixel reads instead (sub-texel exactness is lost for the disk alone). Only
    // the sun's pipeline has this code (SUN_PASS).
    if SUN_PASS && !hits_ground && near_sun(dir) {
        let air = transmittance_to_top(length(camera), dot(normalize(camera), dir));
        radiance += sun_disk_pixel(pixel, dir) * e_sun * air * cloud_transmittance_toward_infinity(pixel);
    }
    return radiance;
}

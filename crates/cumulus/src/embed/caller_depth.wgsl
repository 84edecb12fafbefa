// The caller's depth buffer (library API, Renderer::render_to): its depth values turned into
// view-space distance, so the rasterizer stops integrating clouds at the caller's geometry and
// the compose pass keeps the caller's colour there. Depth is WebGPU's [0, 1] range of a perspective
// projection; the clear value (1, or 0 with reversed z) means no geometry.

struct CallerDepth {
    enabled: u32,
    reversed: u32,
    infinite: u32,
    _pad: u32,
    near_m: f32,
    far_m: f32,
    _pad2: vec2f,
}

// "No geometry": farther than anything the renderer draws.
const NO_GEOMETRY_M: f32 = 3.0e38;

// View-space z (metres along the camera's forward axis) of depth value d.
fn caller_view_z(c: CallerDepth, d: f32) -> f32 {
    // Reversed z is the standard mapping with near and far swapped: d_reversed = 1 - d.
    let standard = select(d, 1.0 - d, c.reversed != 0u);
    if standard >= 1.0 {
        return NO_GEOMETRY_M;
    }
    if c.infinite != 0u {
        return c.near_m / max(1.0 - standard, 1e-30);
    }
    return c.near_m * c.far_m / (c.far_m - standard * (c.far_m - c.near_m));
}

// The farthest view z over the image pixels [lo, hi) of the caller's depth texture: what a
// coarser pixel covering them integrates up to (the compose pass then drops, per image pixel, cloud
// texels lying behind that pixel's own depth).
fn caller_view_z_max(c: CallerDepth, tex: texture_depth_2d, lo: vec2u, hi: vec2u) -> f32 {
    if c.enabled == 0u {
        return NO_GEOMETRY_M;
    }
    let dims = textureDimensions(tex);
    let end = min(hi, dims);
    var z = 0.0;
    for (var y = lo.y; y < end.y; y++) {
        for (var x = lo.x; x < end.x; x++) {
            z = max(z, caller_view_z(c, textureLoad(tex, vec2u(x, y), 0)));
        }
    }
    return select(NO_GEOMETRY_M, z, z > 0.0);
}

// Distance along the unit ray `dir` (camera axis `forward`) to the caller's farthest geometry
// under pixel `pixel` of an image of `coarse` pixels (the caller's depth texture is the full
// image; coarser images, the half-resolution clouds, cover several of its pixels each).
fn caller_ray_distance_m(c: CallerDepth, tex: texture_depth_2d, coarse: vec2u, pixel: vec2u, dir: vec3f, forward: vec3f) -> f32 {
    if c.enabled == 0u {
        return NO_GEOMETRY_M;
    }
    let dims = textureDimensions(tex);
    let s = (dims + coarse - 1u) / coarse;
    let z = caller_view_z_max(c, tex, pixel * s, pixel * s + s);
    return select(z / max(dot(dir, forward), 1e-6), NO_GEOMETRY_M, z >= NO_GEOMETRY_M);
}

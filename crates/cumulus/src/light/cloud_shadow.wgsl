// Cloud shadows from the light-space optical-depth map: the particles' optical depth toward the
// sun at a world point below the clouds (ground, air under the layer), and its direct-sun
// transmittance. Bilinear by hand, since R32Float is not filterable on every adapter. A light
// uniform with map_size 0 means no clouds.

#import light_common

// (direct-sun transmittance, optical depth) of the clouds above p along the sun: the
// transmittance is interpolated as such, so shadow edges stay as sharp as the map.
fn cloud_column(light: LightUniform, bounds: LightBounds, map: texture_2d<f32>, p: vec3f) -> vec2f {
    if light.map_size == 0u {
        return vec2f(1.0, 0.0);
    }
    let xy = vec2f(dot(p, light.right), dot(p, light.up));
    let uv = (xy - bounds.lo.xy) / max(bounds.hi.xy - bounds.lo.xy, vec2f(1e-3));
    if any(uv < vec2f(0.0)) || any(uv > vec2f(1.0)) {
        return vec2f(1.0, 0.0);
    }
    let n = i32(light.map_size);
    let t = uv * f32(n) - 0.5;
    let base = floor(t);
    let f = t - base;
    let b = vec2i(base);
    let x0 = clamp(b.x, 0, n - 1);
    let x1 = clamp(b.x + 1, 0, n - 1);
    let y0 = clamp(b.y, 0, n - 1);
    let y1 = clamp(b.y + 1, 0, n - 1);
    let t00 = textureLoad(map, vec2i(x0, y0), 0).r;
    let t10 = textureLoad(map, vec2i(x1, y0), 0).r;
    let t01 = textureLoad(map, vec2i(x0, y1), 0).r;
    let t11 = textureLoad(map, vec2i(x1, y1), 0).r;
    let direct = mix(mix(exp(-t00), exp(-t10), f.x), mix(exp(-t01), exp(-t11), f.x), f.y);
    let tau = mix(mix(t00, t10, f.x), mix(t01, t11, f.x), f.y);
    return vec2f(direct, tau);
}

// The direct-sun transmittance of the clouds above p.
fn cloud_shadow(light: LightUniform, bounds: LightBounds, map: texture_2d<f32>, p: vec3f) -> f32 {
    return cloud_column(light, bounds, map, p).x;
}

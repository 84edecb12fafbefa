// Cloud shadows from the light-space transmittance map: the particles' transmittance toward the
// sun at a world point below the clouds (ground, air under the layer). Bilinear by hand, since
// R32Float is not filterable on every adapter. A light uniform with map_size 0 means no clouds.

#import light_common

fn cloud_shadow(light: LightUniform, bounds: LightBounds, map: texture_2d<f32>, p: vec3f) -> f32 {
    if light.map_size == 0u {
        return 1.0;
    }
    let xy = vec2f(dot(p, light.right), dot(p, light.up));
    let uv = (xy - bounds.lo.xy) / max(bounds.hi.xy - bounds.lo.xy, vec2f(1e-3));
    if any(uv < vec2f(0.0)) || any(uv > vec2f(1.0)) {
        return 1.0;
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
    let row0 = mix(textureLoad(map, vec2i(x0, y0), 0).r, textureLoad(map, vec2i(x1, y0), 0).r, f.x);
    let row1 = mix(textureLoad(map, vec2i(x0, y1), 0).r, textureLoad(map, vec2i(x1, y1), 0).r, f.x);
    return mix(row0, row1, f.y);
}

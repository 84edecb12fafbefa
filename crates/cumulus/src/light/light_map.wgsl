// The light-space optical-depth map: per texel, the optical depth toward the sun of the whole
// particle field along the light ray through the texel centre (the same tile lists, walked
// whole). Ground shadows, the diffuse light under the clouds and light shafts sample it, so
// they follow the actual particles.

#import light_common

@group(0) @binding(0) var<uniform> light: LightUniform;
@group(0) @binding(1) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read> values: array<u32>;
@group(0) @binding(6) var<storage, read> bounds_raw: array<u32, 8>;
@group(0) @binding(7) var<storage, read> ranges: array<vec2u>;
@group(0) @binding(8) var map: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if any(gid.xy >= vec2u(light.map_size)) {
        return;
    }
    let bounds = decode_bounds(bounds_raw);
    let uv = (vec2f(gid.xy) + 0.5) / f32(light.map_size);
    let xy = mix(bounds.lo.xy, bounds.hi.xy, uv);
    // From above every particle, away from the sun.
    let origin = light.right * xy.x + light.up * xy.y + light.toward_sun * (bounds.hi.z + 1.0);
    let dir = -light.toward_sun;
    let tile = light_tile(light, bounds, xy);
    let range = ranges[u32(tile.x) + light.tiles * u32(tile.y)];
    var tau = 0.0;
    for (var k = range.x; k < range.y; k++) {
        let q = particles[values[k]];
        let t = ray_ellipsoid(q, origin, dir);
        tau += max(t.y - max(t.x, 0.0), 0.0) * q.density * q.morph * light.sigma;
        // Diffused light outlasts the direct beam: walk until that is gone too.
        if 1.0 / (1.0 + 0.75 * (1.0 - light.mean_cosine) * tau) < MIN_TRANSMITTANCE {
            break;
        }
    }
    textureStore(map, gid.xy, vec4f(tau, 0.0, 0.0, 1.0));
}

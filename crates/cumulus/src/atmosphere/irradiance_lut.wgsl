// Sky-irradiance LUT: irradiance on a horizontal surface at radius r from the whole sky (all
// scattering orders), for a sun of zenith cosine mu_s, per unit sun illuminance. It is the sky
// ambient that lights the ground (and, later, the clouds).

#import functions

@group(1) @binding(0) var output: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= IRRADIANCE_LUT_SIZE) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(IRRADIANCE_LUT_SIZE);
    let params = irradiance_params(uv);
    let r = params.x;
    let mu_s = params.y;
    let origin = vec3<f32>(0.0, r, 0.0);
    let sun = vec3<f32>(sqrt(max(0.0, 1.0 - mu_s * mu_s)), mu_s, 0.0);
    let n = IRRADIANCE_DIRECTIONS_SQRT;
    var radiance_sum = vec3<f32>(0.0);
    for (var i = 0u; i < n * n; i++) {
        let dir = cosine_hemisphere_direction(i, n);
        radiance_sum += integrate_scattered_luminance(origin, dir, sun, IRRADIANCE_STEPS, 1e9).luminance;
    }
    // Cosine-distributed directions: E = pi * mean radiance.
    textureStore(output, id.xy, vec4<f32>(PI * radiance_sum / f32(n * n), 1.0));
}

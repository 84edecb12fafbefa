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
    // Zenith bands uniform in angle down to the horizon (the sky is brightest near it), azimuth
    // over half a turn mirrored: E = sum of L cos(theta) d omega, the cosine integrated exactly
    // over each band.
    let n_z = IRRADIANCE_ZENITH_BANDS;
    let n_a = IRRADIANCE_AZIMUTHS;
    var irradiance = vec3<f32>(0.0);
    for (var b = 0u; b < n_z; b++) {
        let theta0 = f32(b) / f32(n_z) * 0.5 * PI;
        let theta1 = f32(b + 1u) / f32(n_z) * 0.5 * PI;
        let theta = 0.5 * (theta0 + theta1);
        let s0 = sin(theta0);
        let s1 = sin(theta1);
        let weight = 0.5 * (s1 * s1 - s0 * s0) * (PI / f32(n_a)) * 2.0;
        for (var a = 0u; a < n_a; a++) {
            let phi = (f32(a) + 0.5) / f32(n_a) * PI;
            let dir = vec3<f32>(sin(theta) * cos(phi), cos(theta), sin(theta) * sin(phi));
            irradiance += weight * integrate_scattered_luminance(origin, dir, sun, IRRADIANCE_STEPS, 1e9).luminance;
        }
    }
    textureStore(output, id.xy, vec4<f32>(irradiance, 1.0));
}

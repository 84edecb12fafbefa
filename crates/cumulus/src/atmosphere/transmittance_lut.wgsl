// Transmittance LUT: optical depth from (r, mu) to the top of the atmosphere (Hillaire §5.1).

#import common

@group(1) @binding(0) var output: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= TRANSMITTANCE_LUT_SIZE) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(TRANSMITTANCE_LUT_SIZE);
    let params = transmittance_params(uv);
    let r = params.x;
    let mu = params.y;
    let origin = vec3<f32>(0.0, r, 0.0);
    let dir = vec3<f32>(sqrt(max(0.0, 1.0 - mu * mu)), mu, 0.0);
    // The LUT's rays all reach the top: its parameterisation stops at the horizon.
    let t_max = distance_to_top(r, mu);
    var optical_depth = vec3<f32>(0.0);
    for (var k = 0u; k < TRANSMITTANCE_STEPS; k++) {
        // Uniform midpoint rule: the parameterisation already concentrates texels at the horizon.
        let t = (f32(k) + 0.5) / f32(TRANSMITTANCE_STEPS) * t_max;
        let p = origin + dir * t;
        optical_depth += medium_at(length(p) - atmosphere.bottom_radius).extinction;
    }
    optical_depth *= t_max / f32(TRANSMITTANCE_STEPS);
    textureStore(output, id.xy, vec4<f32>(exp(-optical_depth), 1.0));
}

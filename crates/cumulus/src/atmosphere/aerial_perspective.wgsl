// Aerial-perspective volume (Hillaire §5.4): in-scattered radiance from the camera to each froxel
// of a 32^3 grid over the view frustum, slices spaced quadratically to AERIAL_PERSPECTIVE_MAX_KM,
// per unit sun illuminance. One thread marches one froxel column, writing each slice it passes,
// so every slice continues the same integral. Alpha holds the mean transmittance.

#import functions

@group(1) @binding(0) var output: texture_storage_3d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= AERIAL_PERSPECTIVE_SIZE.xy) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(AERIAL_PERSPECTIVE_SIZE.xy);
    let ndc = vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    let dir = normalize(frame.camera_forward.xyz + ndc.x * frame.camera_right.xyz + ndc.y * frame.camera_up.xyz);
    let origin = frame.camera_position.xyz;
    let sun = frame.sun_direction.xyz;
    let t_end = ray_extent_from(origin, dir).length;
    let cos_theta = dot(dir, sun);
    let phase_r = rayleigh_phase(cos_theta);
    let phase_m = mie_phase(cos_theta, atmosphere.mie_g);
    var luminance = vec3<f32>(0.0);
    var throughput = vec3<f32>(1.0);
    var t_prev = 0.0;
    let slices = AERIAL_PERSPECTIVE_SIZE.z;
    for (var z = 0u; z < slices; z++) {
        let w = (f32(z) + 0.5) / f32(slices);
        let t_slice = min(AERIAL_PERSPECTIVE_MAX_KM * w * w, t_end);
        let dt = (t_slice - t_prev) / f32(AERIAL_PERSPECTIVE_STEPS_PER_SLICE);
        for (var k = 0u; k < AERIAL_PERSPECTIVE_STEPS_PER_SLICE; k++) {
            let p = origin + dir * (t_prev + (f32(k) + 0.5) * dt);
            let m = medium_at(length(p) - atmosphere.bottom_radius);
            luminance += throughput * inscatter_source(p, sun, m, phase_r, phase_m) * segment_weight(m.extinction, dt);
            throughput *= exp(-m.extinction * dt);
        }
        t_prev = t_slice;
        textureStore(output, vec3<u32>(id.xy, z), vec4<f32>(luminance, dot(throughput, vec3<f32>(1.0 / 3.0))));
    }
}

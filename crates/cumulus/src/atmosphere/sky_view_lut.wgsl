// Sky-view LUT (Hillaire §5.3): in-scattered radiance seen from the camera's altitude, by view
// zenith and azimuth from the sun, per unit sun illuminance. Rays that meet the ground stop there:
// the ground's own radiance is added by the compose pass.

#import functions

@group(1) @binding(0) var output: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= SKY_VIEW_LUT_SIZE) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(SKY_VIEW_LUT_SIZE);
    let camera = frame.camera_position.xyz;
    let r = clamp_radius(length(camera));
    let params = sky_view_params(uv, r);
    let mu_s = dot(normalize(camera), frame.sun_direction.xyz);
    let origin = vec3<f32>(0.0, r, 0.0);
    let sun = vec3<f32>(sqrt(max(0.0, 1.0 - mu_s * mu_s)), mu_s, 0.0);
    let dir = local_direction(params.x, params.y);
    let scattered = integrate_scattered_luminance(origin, dir, sun, SKY_VIEW_STEPS, 1e9);
    textureStore(output, id.xy, vec4<f32>(scattered.luminance, 1.0));
}

// Multiple-scattering LUT Psi_ms(r, mu_s) (Hillaire §5.5.2): second-order radiance L_2 and the
// transfer f_ms from an isotropic phase function averaged over the sphere of directions, then the
// geometric series of all higher orders, Psi_ms = L_2 / (1 - f_ms) (eq. 8-10). Includes the light
// the ground reflects (Lambertian albedo).

#import functions

@group(1) @binding(0) var output: texture_storage_2d<rgba16float, write>;

const ISOTROPIC_PHASE: f32 = 0.0795774715; // 1 / (4 pi)

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= MULTISCATTERING_LUT_SIZE) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(MULTISCATTERING_LUT_SIZE);
    let params = multiscattering_params(uv);
    let r = params.x;
    let mu_s = params.y;
    let origin = vec3<f32>(0.0, r, 0.0);
    let sun = vec3<f32>(sqrt(max(0.0, 1.0 - mu_s * mu_s)), mu_s, 0.0);
    let n = MULTISCATTERING_DIRECTIONS_SQRT;
    var l2 = vec3<f32>(0.0);
    var f_ms = vec3<f32>(0.0);
    for (var i = 0u; i < n * n; i++) {
        let dir = sphere_direction(i, n);
        let t_top = ray_sphere(origin, dir, atmosphere.top_radius);
        let t_ground = ray_sphere(origin, dir, atmosphere.bottom_radius);
        let t_max = select(t_top, t_ground, t_ground > 0.0);
        var l = vec3<f32>(0.0);
        var l_f = vec3<f32>(0.0);
        var throughput = vec3<f32>(1.0);
        for (var k = 0u; k < MULTISCATTERING_STEPS; k++) {
            let t0 = segment_boundary(k, MULTISCATTERING_STEPS, t_max);
            let t1 = segment_boundary(k + 1u, MULTISCATTERING_STEPS, t_max);
            let dt = t1 - t0;
            let p = origin + dir * (0.5 * (t0 + t1));
            let rp = length(p);
            let m = medium_at(rp - atmosphere.bottom_radius);
            let sun_t = transmittance_to_top(rp, dot(p, sun) / rp) * planet_shadow(p, sun);
            let scattering = m.rayleigh_scattering + m.mie_scattering;
            let segment_t = exp(-m.extinction * dt);
            let weight = select(vec3<f32>(dt), (1.0 - segment_t) / m.extinction, m.extinction > vec3<f32>(1e-9));
            l += throughput * scattering * sun_t * ISOTROPIC_PHASE * weight;
            l_f += throughput * scattering * weight;
            throughput *= segment_t;
        }
        if t_ground > 0.0 {
            let pg = origin + dir * t_ground;
            let normal = normalize(pg);
            let mu_g = dot(normal, sun);
            let sun_g = transmittance_to_top(atmosphere.bottom_radius, mu_g);
            l += throughput * sun_g * max(mu_g, 0.0) * atmosphere.ground_albedo.xyz / PI;
        }
        // Uniform sphere samples: the integral with the isotropic phase is the sample mean.
        l2 += l / f32(n * n);
        f_ms += l_f * ISOTROPIC_PHASE * (4.0 * PI) / f32(n * n);
    }
    let psi_ms = l2 / (1.0 - f_ms);
    textureStore(output, id.xy, vec4<f32>(psi_ms, 1.0));
}

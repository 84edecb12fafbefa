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
    // Directions: on each side of this radius's horizon, mu = mu_h + span x^2 at cell centres x,
    // crowding toward the horizon, where grazing rays' radiance changes fastest; azimuth over half
    // a turn mirrored (the sun lies in the x-y plane). Each ray weighs its solid angle over 4 pi.
    let mu_h = -sqrt(max(0.0, 1.0 - (atmosphere.bottom_radius / r) * (atmosphere.bottom_radius / r)));
    let n_z = MULTISCATTERING_ZENITH_BANDS;
    let n_a = MULTISCATTERING_AZIMUTHS;
    var l2 = vec3<f32>(0.0);
    var f_ms = vec3<f32>(0.0);
    for (var b = 0u; b < 2u * n_z; b++) {
        let span = select(1.0 - mu_h, -1.0 - mu_h, b < n_z);
        let x = (f32(b % n_z) + 0.5) / f32(n_z);
        let mu = mu_h + span * x * x;
        // |d mu / dx| dx * (pi / n_a) / (4 pi), per azimuth cell of the half turn.
        let band_weight = 2.0 * abs(span) * x / f32(n_z) / (4.0 * f32(n_a));
        let sin_theta = sqrt(max(0.0, 1.0 - mu * mu));
        for (var a = 0u; a < n_a; a++) {
            let phi = (f32(a) + 0.5) / f32(n_a) * PI;
            let dir = vec3<f32>(sin_theta * cos(phi), mu, sin_theta * sin(phi));
            let extent = ray_extent(r, mu);
            let t_max = extent.length;
            var l = vec3<f32>(0.0);
            var l_f = vec3<f32>(0.0);
            var throughput = vec3<f32>(1.0);
            for (var s = 0u; s < MULTISCATTERING_STEPS; s++) {
                let t0 = segment_boundary(s, MULTISCATTERING_STEPS, t_max);
                let t1 = segment_boundary(s + 1u, MULTISCATTERING_STEPS, t_max);
                let dt = t1 - t0;
                let p = origin + dir * (0.5 * (t0 + t1));
                let rp = length(p);
                let m = medium_at(rp - atmosphere.bottom_radius);
                let sun_t = transmittance_to_top(rp, dot(p, sun) / rp) * planet_shadow(p, sun);
                let scattering = m.rayleigh_scattering + m.mie_scattering;
                let weight = segment_weight(m.extinction, dt);
                l += throughput * scattering * sun_t * ISOTROPIC_PHASE * weight;
                l_f += throughput * scattering * weight;
                throughput *= exp(-m.extinction * dt);
            }
            if extent.hits_ground {
                let pg = origin + dir * t_max;
                let normal = normalize(pg);
                let mu_g = dot(normal, sun);
                let sun_g = transmittance_to_top(atmosphere.bottom_radius, mu_g);
                l += throughput * sun_g * max(mu_g, 0.0) * atmosphere.ground_albedo.xyz / PI;
            }
            // Both mirrored azimuths: twice the weight.
            l2 += 2.0 * band_weight * l;
            f_ms += 2.0 * band_weight * l_f;
        }
    }
    let psi_ms = l2 / (1.0 - f_ms);
    textureStore(output, id.xy, vec4<f32>(psi_ms, 1.0));
}

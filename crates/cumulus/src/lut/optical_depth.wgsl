// Precompute of the optical-depth LUT of the reference particle (Yusov 2014, "Pre-computed
// lighting"; docs/method.md §2, `PrecomputeOpticalDepthPS`): one thread per texel of the packed 3D
// texture (N_theta_s x N_phi_s x N_theta_d·N_phi_d, slice = i_theta_d + N_theta_d·i_phi_d), the
// ray (A, d) from the texel centre, the chord marched with midpoint samples.
//
// Texel: r = chord-averaged density rho_bar (optical depth / (beta · chord length)), g = first-
// matter fraction (CS), b = a = 0. Format rgba16float (see `LUT_FORMAT` in optical_depth.rs).

#import particle

/// Mirror of `OpticalDepthParams` in optical_depth.rs.
struct OpticalDepthParams {
    /// (N_theta_s, N_phi_s, N_theta_d, N_phi_d).
    dim: vec4<u32>,
    /// Index of the density model (DENSITY_* in particle.wgsl).
    density_model: u32,
    /// Midpoint samples per chord.
    samples: u32,
    _pad0: u32,
    _pad1: u32,
}

/// Density above which a sample is the first matter (`FIRST_MATTER_DENSITY` in particle.rs).
const FIRST_MATTER_DENSITY: f32 = 0.05;

@group(0) @binding(0) var<uniform> params: OpticalDepthParams;
@group(0) @binding(1) var particle_noise: texture_3d<f32>;
@group(0) @binding(2) var particle_noise_sampler: sampler;
@group(1) @binding(0) var optical_depth_output: texture_storage_3d<rgba16float, write>;

/// Distance from `origin` along unit `dir` to the exit from the unit sphere (`chord_length` in
/// particle.rs).
fn chord_length(origin: vec3f, dir: vec3f) -> f32 {
    let b = dot(origin, dir);
    let c = dot(origin, origin) - 1.0;
    return max(-b + sqrt(max(b * b - c, 0.0)), 0.0);
}

/// (rho_bar, first-matter fraction) by direct integration, twin of `chord_mean_density` in
/// particle.rs: midpoint samples from the entry point to the exact exit from the unit sphere.
fn chord_mean_density(ray: ParticleRay) -> vec2f {
    let chord = chord_length(ray.entry, ray.dir);
    let samples = f32(params.samples);
    var total = 0.0;
    var first_matter = 1.0;
    var found = false;
    for (var k = 0u; k < params.samples; k++) {
        let t = (f32(k) + 0.5) / samples;
        let p = ray.entry + ray.dir * (t * chord);
        let rho = particle_density(particle_noise, particle_noise_sampler, params.density_model, p);
        if rho > FIRST_MATTER_DENSITY && !found {
            first_matter = t;
            found = true;
        }
        total += rho;
    }
    return vec2f(total / samples, first_matter);
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if any(id >= textureDimensions(optical_depth_output)) {
        return;
    }
    let index = vec4u(id.x, id.y, id.z % params.dim.z, id.z / params.dim.z);
    let coords = (vec4f(index) + 0.5) / vec4f(params.dim);
    let density = chord_mean_density(optical_depth_ray(coords));
    textureStore(optical_depth_output, id, vec4f(density, 0.0, 0.0));
}

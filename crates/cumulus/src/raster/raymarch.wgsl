// The brute-force baseline (render.mode = "raymarch"): per pixel, a ray march through the same
// summed density field the particles stand for (each particle's reference density, noise
// included, times its density, morph and the layer's extinction), with a shadow march toward
// the sun at every step, lit by the same sun and sky light, with the same phase function: what
// precomputation must beat in speed. Multiple scattering is what real-time ray marchers use
// instead of it: Wrenninge's octaves (Wrenninge et al. 2013, "Oz: The Great and Volumetric";
// Hillaire 2016, "Physically Based Sky, Atmosphere and Cloud Rendering in Frostbite", 5.3),
// a sum over octaves i of b^i times single scattering with the sun's optical depth scaled by
// a^i and the phase function's eccentricity by c^i (a = b = c = 1/2, which conserves energy);
// one octave is single scattering alone. The sky light is a diffuse source (ambient). Steps
// start at a per-pixel offset (interleaved gradient noise), so too few steps give noise
// rather than bands, the same every frame. The view ray's particles come from the camera
// tile's list; a shadow ray's from its light-space tile (the orthographic light view makes it
// one tile).

#import bindings
#import functions
#import tile_bindings
#import light_common
#import particle
#import phase
#import caller_depth

struct RaymarchParams {
    view_steps: u32,
    shadow_steps: u32,
    density_model: u32,
    // Octaves summed (1: single scattering).
    octaves: u32,
    phase: PhaseParams,
    // Altitudes (m) of the shell every particle lies in.
    shell_m: vec2f,
    // The phase function's mean cosine: the octaves past the first are Henyey-Greenstein lobes.
    mean_cosine: f32,
    _pad: u32,
}

// Wrenninge's octave factors: optical depth toward the sun, contribution, eccentricity.
const OCTAVE_ATTENUATION: f32 = 0.5;
const OCTAVE_CONTRIBUTION: f32 = 0.5;
const OCTAVE_ECCENTRICITY: f32 = 0.5;

// Sunlight scattered toward the eye per unit sun illuminance at optical depth tau toward the
// sun, for the scattering-angle cosine cos_theta (phase_value: the phase function there).
fn octave_scattering(tau: f32, cos_theta: f32, phase_value: f32) -> f32 {
    var sum = exp(-tau) * phase_value;
    var a = 1.0;
    var b = 1.0;
    var g = params.mean_cosine;
    for (var i = 1u; i < params.octaves; i++) {
        a *= OCTAVE_ATTENUATION;
        b *= OCTAVE_CONTRIBUTION;
        g *= OCTAVE_ECCENTRICITY;
        sum += b * exp(-a * tau) * phase_henyey_greenstein(cos_theta, g);
    }
    return sum;
}

// Interleaved gradient noise (Jimenez 2014): a per-pixel offset in [0, 1).
fn pixel_jitter(pixel: vec2u) -> f32 {
    let p = vec2f(pixel);
    return fract(52.9829189 * fract(dot(p, vec2f(0.06711056, 0.00583715))));
}

@group(1) @binding(15) var<uniform> light: LightUniform;
@group(1) @binding(16) var<storage, read> light_bounds: array<u32, 8>;
@group(1) @binding(17) var<storage, read> light_values: array<u32>;
@group(1) @binding(18) var<storage, read> light_ranges: array<vec2u>;
@group(1) @binding(19) var noise: texture_3d<f32>;
@group(1) @binding(20) var noise_sampler: sampler;
@group(1) @binding(21) var<uniform> params: RaymarchParams;

// Extinction of particle q at world point x (0 outside it).
fn particle_extinction(q: Particle, x: vec3f) -> f32 {
    let local = quat_rotate(quat_conjugate(q.rotation), x - q.center) / q.semi_axes;
    if dot(local, local) >= 1.0 {
        return 0.0;
    }
    return raster.extinction * q.density * q.morph * particle_density(noise, noise_sampler, params.density_model, local);
}

// Optical depth from x toward the sun, by the shadow march over x's light-space tile.
fn sun_optical_depth(x: vec3f, bounds: LightBounds) -> f32 {
    let xy = vec2f(dot(x, light.right), dot(x, light.up));
    let tile = light_tile(light, bounds, xy);
    let range = light_ranges[u32(tile.x) + light.tiles * u32(tile.y)];
    // Farthest any occluder reaches toward the sun from x.
    var t_max = 0.0;
    for (var k = range.x; k < range.y; k++) {
        let t = ray_ellipsoid(particles[light_values[k]], x, light.toward_sun);
        t_max = max(t_max, t.y);
    }
    if t_max <= 0.0 {
        return 0.0;
    }
    let dt = t_max / f32(params.shadow_steps);
    // Deep enough that the last octave's sunlight, exp(-a^(n-1) tau), is gone.
    let tau_max = 10.0 / pow(OCTAVE_ATTENUATION, f32(params.octaves - 1u));
    var tau = 0.0;
    for (var s = 0u; s < params.shadow_steps; s++) {
        let p = x + light.toward_sun * (f32(s) + 0.5) * dt;
        for (var k = range.x; k < range.y; k++) {
            tau += particle_extinction(particles[light_values[k]], p) * dt;
        }
        if tau > tau_max {
            break;
        }
    }
    return tau;
}

// Where the ray from `eye` (world m) along `dir` is inside the ball of altitude `h` (m) over
// the planet: [near, far], empty when near > far.
fn altitude_interval(eye: vec3f, dir: vec3f, h: f32) -> vec2f {
    let bottom_m = atmosphere.bottom_radius * 1000.0;
    return ball_interval(eye + vec3f(0.0, bottom_m, 0.0), dir, bottom_m + h);
}

@compute @workgroup_size(TILE_SIZE, TILE_SIZE)
fn main(@builtin(workgroup_id) wg: vec3u, @builtin(local_invocation_id) lid: vec3u) {
    let pixel = wg.xy * TILE_SIZE + lid.xy;
    if any(pixel >= raster.size) {
        return;
    }
    let range = ranges[wg.x + raster.tiles_x * wg.y];
    let dir = camera_ray(raster, vec2f(pixel) + 0.5);
    let scene_depth = min(ground_distance_m(frame.camera_position.xyz, dir, 1e9), caller_ray_distance_m(caller, caller_depth, raster.size, pixel, dir, raster.forward));
    // The view ray's extent through the tile's particles.
    var t0 = 3.0e38;
    var t1 = 0.0;
    for (var k = range.x; k < range.y; k++) {
        let t = ray_ellipsoid(particles[values[k]], raster.eye, dir);
        if t.y > max(t.x, 0.0) {
            t0 = min(t0, max(t.x, 0.0));
            t1 = max(t1, t.y);
        }
    }
    t1 = min(t1, scene_depth);
    var colour = vec3f(0.0);
    var transmittance = 1.0;
    var depth_sum = 0.0;
    var weight_sum = 0.0;
    // The march covers the ray's part inside the particles' shell (at most two intervals: the
    // outer ball less the inner one), within the tile's particles, at one step length.
    let outer = altitude_interval(raster.eye, dir, params.shell_m.y);
    let inner = altitude_interval(raster.eye, dir, params.shell_m.x);
    var spans = array<vec2f, 2>(vec2f(outer.x, outer.y), vec2f(1.0, -1.0));
    if inner.x <= inner.y {
        spans = array<vec2f, 2>(vec2f(outer.x, min(outer.y, inner.x)), vec2f(max(outer.x, inner.y), outer.y));
    }
    var total = 0.0;
    for (var i = 0; i < 2; i++) {
        spans[i] = vec2f(max(spans[i].x, max(t0, 0.0)), min(spans[i].y, t1));
        total += max(spans[i].y - spans[i].x, 0.0);
    }
    if total > 0.0 {
        let bounds = decode_bounds(light_bounds);
        let step = total / f32(params.view_steps);
        let toward_sun = frame.sun_direction.xyz;
        let cos_theta = dot(dir, toward_sun);
        let phase_value = phase(cos_theta, params.phase);
        let jitter = pixel_jitter(pixel);
        for (var i = 0; i < 2; i++) {
            let span = spans[i];
            if span.y <= span.x {
                continue;
            }
            let n = max(u32(ceil((span.y - span.x) / step)), 1u);
            let dt = (span.y - span.x) / f32(n);
            for (var s = 0u; s < n && transmittance > 1e-4; s++) {
                let t = span.x + (f32(s) + jitter) * dt;
                let x = raster.eye + dir * t;
                var sigma = 0.0;
                for (var k = range.x; k < range.y; k++) {
                    sigma += particle_extinction(particles[values[k]], x);
                }
                if sigma <= 0.0 {
                    continue;
                }
                let km = planet_km_from_world(x);
                let scattered = octave_scattering(sun_optical_depth(x, bounds), cos_theta, phase_value);
                // Scattered sunlight (albedo 1) plus the sky's light as a diffuse source.
                let source = sun_illuminance_at(km) * scattered + sky_ambient_at(km) / PI;
                let opacity = 1.0 - exp(-sigma * dt);
                let w = transmittance * opacity;
                colour += w * source;
                depth_sum += w * t;
                weight_sum += w;
                transmittance *= 1.0 - opacity;
            }
        }
    }
    write_clouds(pixel, dir, colour, transmittance, select(3.0e38, depth_sum / weight_sum, weight_sum > 1e-6));
}

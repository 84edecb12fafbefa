// What the LUTs give the rest of the renderer: sun radiance, sky ambient and aerial perspective
// at any point of the atmosphere, and the ray march that fills the per-frame LUTs.

#import common

// Transmittance from radius r along a ray of zenith cosine mu to the top of the atmosphere,
// ignoring the planet (callers that need it apply `planet_shadow`).
fn transmittance_to_top(r: f32, mu: f32) -> vec3<f32> {
    return textureSampleLevel(transmittance_lut, lut_sampler, transmittance_uv(clamp_radius(r), mu), 0.0).rgb;
}

// 0 where the planet hides the sun (direction `sun`) from point p, else 1: the sun is below the
// geometric horizon of p. Written with the horizon cosine rather than a ray-sphere test, which
// loses all precision for points near the surface (|p|^2 - R^2 cancels in f32).
fn planet_shadow(p: vec3<f32>, sun: vec3<f32>) -> f32 {
    let r = length(p);
    let s = atmosphere.bottom_radius / r;
    let mu_horizon = -sqrt(max(0.0, 1.0 - s * s));
    return select(0.0, 1.0, dot(p, sun) / r >= mu_horizon);
}

// Transmittance of sunlight reaching point p (km, planet-centred), per channel.
fn sun_transmittance(p: vec3<f32>, sun: vec3<f32>) -> vec3<f32> {
    let r = length(p);
    return transmittance_to_top(r, dot(p, sun) / r) * planet_shadow(p, sun);
}

// Transmittance between two points inside the atmosphere, from the LUT by the ratio of the
// transmittances to the top along the same line (Bruneton 2017, GetTransmittance). The LUT holds
// only rays that miss the ground, so when the ray from p0 toward p1 would meet the ground (it
// descends toward it, e.g. camera to ground), the ratio is taken along the reverse direction,
// from p1 back through p0, which climbs.
fn transmittance_between(p0: vec3<f32>, p1: vec3<f32>) -> vec3<f32> {
    let d = p1 - p0;
    let len = length(d);
    if len < 1e-6 {
        return vec3<f32>(1.0);
    }
    let dir = d / len;
    let r0 = length(p0);
    let r1 = length(p1);
    let mu0 = dot(p0, dir) / r0;
    let mu1 = dot(p1, dir) / r1;
    if ray_extent(r0, mu0).hits_ground {
        let t1 = transmittance_to_top(r1, -mu1);
        let t0 = transmittance_to_top(r0, -mu0);
        return min(t1 / max(t0, vec3<f32>(1e-30)), vec3<f32>(1.0));
    }
    let t0 = transmittance_to_top(r0, mu0);
    let t1 = transmittance_to_top(r1, mu1);
    return min(t0 / max(t1, vec3<f32>(1e-30)), vec3<f32>(1.0));
}

// Multiple-scattering transfer Psi_ms at radius r for a sun of zenith cosine mu_s (Hillaire eq. 10).
fn multiscattering(r: f32, mu_s: f32) -> vec3<f32> {
    return textureSampleLevel(multiscattering_lut, lut_sampler, multiscattering_uv(clamp_radius(r), mu_s), 0.0).rgb;
}

// Sky irradiance on a horizontal surface at point p, per unit sun illuminance.
fn sky_irradiance(p: vec3<f32>, sun: vec3<f32>) -> vec3<f32> {
    let r = length(p);
    return textureSampleLevel(irradiance_lut, lut_sampler, irradiance_uv(clamp_radius(r), dot(p, sun) / r), 0.0).rgb;
}

// The clouds' world frame (metres, the planet's centre at (0, -R, 0)) and the atmosphere's
// (km, planet-centred), both ways.
fn planet_km_from_world(world_m: vec3<f32>) -> vec3<f32> {
    return world_m / 1000.0 + vec3<f32>(0.0, atmosphere.bottom_radius, 0.0);
}

fn world_from_planet_km(p_km: vec3<f32>) -> vec3<f32> {
    return (p_km - vec3<f32>(0.0, atmosphere.bottom_radius, 0.0)) * 1000.0;
}

// Where the ray from `origin` (relative to the planet's centre, any unit) along unit `dir` is
// inside the sphere of `radius` about the centre (the same unit): [near, far], empty when
// near > far. The stable roots of t^2 + 2bt + c, with c formed as a product of the height
// difference so that it keeps its precision at the planet's radius.
fn ball_interval(origin: vec3<f32>, dir: vec3<f32>, radius: f32) -> vec2<f32> {
    let r = length(origin);
    let b = dot(origin, dir);
    let c = (r - radius) * (r + radius);
    let disc = b * b - c;
    if disc <= 0.0 {
        return vec2<f32>(1.0, -1.0);
    }
    let q = -(b + select(-1.0, 1.0, b >= 0.0) * sqrt(disc));
    let roots = vec2<f32>(q, c / q);
    return vec2<f32>(min(roots.x, roots.y), max(roots.x, roots.y));
}

// Distance to the ground along a ray from `origin` (km, planet-centred), metres; `miss` when
// the ray does not reach it.
fn ground_distance_m(origin: vec3<f32>, dir: vec3<f32>, miss: f32) -> f32 {
    let extent = ray_extent_from(origin, dir);
    return select(miss, extent.length * 1000.0, extent.hits_ground);
}

// Sun radiance arriving at p: illuminance at the top times the transmittance to p (lux, per channel).
fn sun_illuminance_at(p: vec3<f32>) -> vec3<f32> {
    return frame.sun_illuminance.xyz * sun_transmittance(p, frame.sun_direction.xyz);
}

// Sky ambient irradiance on a horizontal surface at p (lux, per channel).
fn sky_ambient_at(p: vec3<f32>) -> vec3<f32> {
    return frame.sun_illuminance.xyz * sky_irradiance(p, frame.sun_direction.xyz);
}

struct AerialPerspective {
    inscatter: vec3<f32>,     // radiance added along the segment, lux-scaled (absolute units)
    transmittance: vec3<f32>, // per channel
}

// Aerial perspective from the camera to a point at `distance` km along the view ray through
// screen position uv: in-scatter from the froxel volume, transmittance from the LUT ratio.
fn aerial_perspective(uv: vec2<f32>, view_dir: vec3<f32>, distance: f32) -> AerialPerspective {
    let w = sqrt(clamp(distance / AERIAL_PERSPECTIVE_MAX_KM, 0.0, 1.0));
    let first = 0.5 / f32(AERIAL_PERSPECTIVE_SIZE.z);
    var inscatter = textureSampleLevel(aerial_perspective_lut, lut_sampler, vec3<f32>(uv, max(w, first)), 0.0).rgb;
    // Before the first slice centre, fade to zero in-scatter at the camera.
    inscatter *= clamp(w / first, 0.0, 1.0);
    var ap: AerialPerspective;
    ap.inscatter = inscatter * frame.sun_illuminance.xyz;
    let p0 = frame.camera_position.xyz;
    ap.transmittance = transmittance_between(p0, p0 + view_dir * distance);
    return ap;
}

struct Scattered {
    luminance: vec3<f32>,     // per unit sun illuminance
    transmittance: vec3<f32>,
}

// Integral over a segment of length dt of exp(-extinction s) ds, for a constant medium: the
// weight of a constant source across the segment (Hillaire §5.4, energy-conserving integration).
fn segment_weight(extinction: vec3<f32>, dt: f32) -> vec3<f32> {
    return select(vec3<f32>(dt), (1.0 - exp(-extinction * dt)) / extinction, extinction > vec3<f32>(1e-9));
}

// Radiance scattered toward the viewer per unit length at p, per unit sun illuminance: single
// scattering of the sun (phase values for the view ray given) plus all higher orders through
// Psi_ms (Hillaire eq. 11). `m` is the medium at p.
fn inscatter_source(p: vec3<f32>, sun: vec3<f32>, m: Medium, phase_r: f32, phase_m: f32) -> vec3<f32> {
    let r = length(p);
    let mu_s = dot(p, sun) / r;
    let sun_t = transmittance_to_top(r, mu_s) * planet_shadow(p, sun);
    let scattering = m.rayleigh_scattering + m.mie_scattering;
    return (m.rayleigh_scattering * phase_r + m.mie_scattering * phase_m) * sun_t + scattering * multiscattering(r, mu_s);
}

// In-scattered radiance along a ray from `origin` (km) in direction `dir`, up to `t_limit` km,
// the ground or the top of the atmosphere, whichever comes first: single scattering with the
// Rayleigh and Cornette-Shanks phase functions plus all higher orders through Psi_ms (Hillaire
// eq. 11), each segment integrated analytically for its constant medium (Hillaire §5.4).
fn integrate_scattered_luminance(origin: vec3<f32>, dir: vec3<f32>, sun: vec3<f32>, steps: u32, t_limit: f32) -> Scattered {
    var result: Scattered;
    result.luminance = vec3<f32>(0.0);
    result.transmittance = vec3<f32>(1.0);
    let t_max = min(ray_extent_from(origin, dir).length, t_limit);
    let cos_theta = dot(dir, sun);
    let phase_r = rayleigh_phase(cos_theta);
    let phase_m = mie_phase(cos_theta, atmosphere.mie_g);
    for (var k = 0u; k < steps; k++) {
        let t0 = segment_boundary(k, steps, t_max);
        let t1 = segment_boundary(k + 1u, steps, t_max);
        let dt = t1 - t0;
        let p = origin + dir * (0.5 * (t0 + t1));
        let r = length(p);
        let m = medium_at(r - atmosphere.bottom_radius);
        result.luminance += result.transmittance * inscatter_source(p, sun, m, phase_r, phase_m) * segment_weight(m.extinction, dt);
        result.transmittance *= exp(-m.extinction * dt);
    }
    return result;
}

// A ray direction in a local frame where the zenith is +y and the sun lies in the x-y plane.
fn local_direction(cos_zenith: f32, azimuth: f32) -> vec3<f32> {
    let sin_zenith = sqrt(max(0.0, 1.0 - cos_zenith * cos_zenith));
    return vec3<f32>(sin_zenith * cos(azimuth), cos_zenith, sin_zenith * sin(azimuth));
}

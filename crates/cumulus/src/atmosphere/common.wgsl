// Atmosphere model shared by every atmosphere pass: a spherical planet with Rayleigh, Mie and
// ozone layers (Hillaire 2020, "A Scalable and Production Ready Sky and Atmosphere Rendering
// Technique", §4), LUT parameterisations after Bruneton 2017 ("Precomputed Atmospheric
// Scattering: a New Implementation").
//
// Units: positions in kilometres from the planet centre, coefficients per kilometre. Every LUT
// stores radiance (or irradiance) per unit of sun illuminance: callers multiply by the sun's
// illuminance, so the sun can change without rebuilding anything.
// CPU twin: cumulus-core/src/atmosphere.rs (same names, same sample counts).

#import bindings
#import math



// LUT sizes (Hillaire 2020 Table 1, transmittance and sky-view raised for accuracy).
const TRANSMITTANCE_LUT_SIZE: vec2<u32> = vec2<u32>(256u, 64u);
const MULTISCATTERING_LUT_SIZE: vec2<u32> = vec2<u32>(32u, 32u);
const IRRADIANCE_LUT_SIZE: vec2<u32> = vec2<u32>(64u, 16u);
const SKY_VIEW_LUT_SIZE: vec2<u32> = vec2<u32>(192u, 108u);
const AERIAL_PERSPECTIVE_SIZE: vec3<u32> = vec3<u32>(32u, 32u, 32u);
// Far end of the aerial-perspective volume; slices are spaced quadratically up to it.
const AERIAL_PERSPECTIVE_MAX_KM: f32 = 64.0;

// Integration sample counts (per ray), shared with the CPU twin.
const TRANSMITTANCE_STEPS: u32 = 256u;
const MULTISCATTERING_STEPS: u32 = 40u;
const MULTISCATTERING_ZENITH_BANDS: u32 = 16u; // per side of the horizon
const MULTISCATTERING_AZIMUTHS: u32 = 8u;       // over half a turn, mirrored
const SKY_VIEW_STEPS: u32 = 40u;
const IRRADIANCE_STEPS: u32 = 16u;
const IRRADIANCE_ZENITH_BANDS: u32 = 16u;
const IRRADIANCE_AZIMUTHS: u32 = 8u; // over half a turn, mirrored
const AERIAL_PERSPECTIVE_STEPS_PER_SLICE: u32 = 2u;

// Where a ray from radius r with zenith cosine mu leaves the atmosphere: at the ground (if it
// meets it) or at the top. After Bruneton 2017 (DistanceToTopAtmosphereBoundary,
// RayIntersectsGround), with the discriminants written as (R - r)(R + r) + r^2 mu^2: the textbook
// r^2 (mu^2 - 1) + R^2 cancels catastrophically in f32 at planet scale, so a ray starting on the
// ground or at the top would "hit" its own origin.
struct RayExtent {
    length: f32,
    hits_ground: bool,
}

fn ray_extent(r: f32, mu: f32) -> RayExtent {
    let r2mu2 = r * r * mu * mu;
    let bottom = atmosphere.bottom_radius;
    let disc_ground = (bottom - r) * (bottom + r) + r2mu2;
    if mu < 0.0 && disc_ground >= 0.0 {
        // (r^2 - R^2) / (-r mu + sqrt(disc)): the root without cancellation.
        let length = max((r - bottom) * (r + bottom), 0.0) / max(-r * mu + sqrt(disc_ground), 1e-20);
        return RayExtent(length, true);
    }
    return RayExtent(distance_to_top(r, mu), false);
}

// Distance from radius r along zenith cosine mu to the top of the atmosphere, through the planet
// if the ray meets it (callers that care use `ray_extent`).
fn distance_to_top(r: f32, mu: f32) -> f32 {
    let top = atmosphere.top_radius;
    let disc = (top - r) * (top + r) + r * r * mu * mu;
    return max(0.0, -r * mu + sqrt(max(disc, 0.0)));
}

// The same for a ray from point `origin` (km, planet-centred) in unit direction `dir`.
fn ray_extent_from(origin: vec3<f32>, dir: vec3<f32>) -> RayExtent {
    let r = length(origin);
    return ray_extent(r, dot(origin, dir) / r);
}

struct Medium {
    rayleigh_scattering: vec3<f32>,
    mie_scattering: vec3<f32>,
    extinction: vec3<f32>,
}

// Coefficients at altitude h (km): exponential Rayleigh and Mie, tent-shaped ozone (§4, eq. 1-3).
fn medium_at(h: f32) -> Medium {
    let rayleigh = exp(-max(h, 0.0) / atmosphere.rayleigh_scale_height);
    let mie = exp(-max(h, 0.0) / atmosphere.mie_scale_height);
    let ozone = max(0.0, 1.0 - abs(h - atmosphere.ozone_center) / atmosphere.ozone_half_width);
    var m: Medium;
    m.rayleigh_scattering = atmosphere.rayleigh_scattering.xyz * rayleigh;
    m.mie_scattering = atmosphere.mie_scattering.xyz * mie;
    m.extinction = m.rayleigh_scattering + atmosphere.mie_extinction.xyz * mie
        + atmosphere.ozone_absorption.xyz * ozone;
    return m;
}

fn rayleigh_phase(cos_theta: f32) -> f32 {
    return 3.0 / (16.0 * PI) * (1.0 + cos_theta * cos_theta);
}

// Cornette-Shanks phase function for aerosols (Bruneton 2017, eq. 4).
fn mie_phase(cos_theta: f32, g: f32) -> f32 {
    let k = 3.0 / (8.0 * PI) * (1.0 - g * g) / (2.0 + g * g);
    return k * (1.0 + cos_theta * cos_theta) / pow(1.0 + g * g - 2.0 * g * cos_theta, 1.5);
}

// Maps [0,1] to texel centres of an n-texel axis and back (Bruneton 2017, §"texture coordinates").
fn unit_to_texel(x: f32, n: u32) -> f32 {
    return 0.5 / f32(n) + x * (1.0 - 1.0 / f32(n));
}
fn texel_to_unit(u: f32, n: u32) -> f32 {
    return (u - 0.5 / f32(n)) / (1.0 - 1.0 / f32(n));
}

// Transmittance LUT: (r, mu) <-> uv, with mu the cosine of the view zenith at radius r.
// The horizontal axis is the distance to the top boundary, remapped so the horizon is resolved.
fn transmittance_uv(r: f32, mu: f32) -> vec2<f32> {
    let top2 = atmosphere.top_radius * atmosphere.top_radius;
    let bottom2 = atmosphere.bottom_radius * atmosphere.bottom_radius;
    let h = sqrt(top2 - bottom2);
    let rho = sqrt(max(0.0, r * r - bottom2));
    let disc = r * r * (mu * mu - 1.0) + top2;
    let d = max(0.0, -r * mu + sqrt(max(disc, 0.0)));
    let d_min = atmosphere.top_radius - r;
    let d_max = rho + h;
    let x_mu = (d - d_min) / (d_max - d_min);
    let x_r = rho / h;
    return vec2<f32>(unit_to_texel(x_mu, TRANSMITTANCE_LUT_SIZE.x), unit_to_texel(x_r, TRANSMITTANCE_LUT_SIZE.y));
}

// Inverse of transmittance_uv: returns (r, mu).
fn transmittance_params(uv: vec2<f32>) -> vec2<f32> {
    let x_mu = texel_to_unit(uv.x, TRANSMITTANCE_LUT_SIZE.x);
    let x_r = texel_to_unit(uv.y, TRANSMITTANCE_LUT_SIZE.y);
    let top2 = atmosphere.top_radius * atmosphere.top_radius;
    let bottom2 = atmosphere.bottom_radius * atmosphere.bottom_radius;
    let h = sqrt(top2 - bottom2);
    let rho = h * x_r;
    let r = sqrt(rho * rho + bottom2);
    let d_min = atmosphere.top_radius - r;
    let d_max = rho + h;
    let d = d_min + x_mu * (d_max - d_min);
    var mu = 1.0;
    if d > 0.0 {
        mu = clamp((h * h - rho * rho - d * d) / (2.0 * r * d), -1.0, 1.0);
    }
    return vec2<f32>(r, mu);
}

// Multiple-scattering LUT: u = cosine of the sun zenith, v = altitude fraction (Hillaire §5.5.2).
fn multiscattering_uv(r: f32, mu_s: f32) -> vec2<f32> {
    let x = clamp(mu_s * 0.5 + 0.5, 0.0, 1.0);
    let y = clamp((r - atmosphere.bottom_radius) / (atmosphere.top_radius - atmosphere.bottom_radius), 0.0, 1.0);
    return vec2<f32>(unit_to_texel(x, MULTISCATTERING_LUT_SIZE.x), unit_to_texel(y, MULTISCATTERING_LUT_SIZE.y));
}
fn multiscattering_params(uv: vec2<f32>) -> vec2<f32> {
    let mu_s = texel_to_unit(uv.x, MULTISCATTERING_LUT_SIZE.x) * 2.0 - 1.0;
    let r = atmosphere.bottom_radius
        + texel_to_unit(uv.y, MULTISCATTERING_LUT_SIZE.y) * (atmosphere.top_radius - atmosphere.bottom_radius);
    return vec2<f32>(r, mu_s);
}

// Sky-irradiance LUT: same axes as the multiple-scattering LUT, its own resolution.
fn irradiance_uv(r: f32, mu_s: f32) -> vec2<f32> {
    let x = clamp(mu_s * 0.5 + 0.5, 0.0, 1.0);
    let y = clamp((r - atmosphere.bottom_radius) / (atmosphere.top_radius - atmosphere.bottom_radius), 0.0, 1.0);
    return vec2<f32>(unit_to_texel(x, IRRADIANCE_LUT_SIZE.x), unit_to_texel(y, IRRADIANCE_LUT_SIZE.y));
}
fn irradiance_params(uv: vec2<f32>) -> vec2<f32> {
    let mu_s = texel_to_unit(uv.x, IRRADIANCE_LUT_SIZE.x) * 2.0 - 1.0;
    let r = atmosphere.bottom_radius
        + texel_to_unit(uv.y, IRRADIANCE_LUT_SIZE.y) * (atmosphere.top_radius - atmosphere.bottom_radius);
    return vec2<f32>(r, mu_s);
}

// Sky-view LUT at the camera's radius r: u = sqrt of the azimuth from the sun over pi (more texels
// near the sun), v = view zenith with the horizon at v = 0.5 and quadratic crowding toward it
// (Hillaire §5.3). Returns (cos view zenith, azimuth from the sun in [0, pi]).
fn sky_view_params(uv: vec2<f32>, r: f32) -> vec2<f32> {
    let x = texel_to_unit(uv.x, SKY_VIEW_LUT_SIZE.x);
    let y = texel_to_unit(uv.y, SKY_VIEW_LUT_SIZE.y);
    let cos_beta = sqrt(max(0.0, r * r - atmosphere.bottom_radius * atmosphere.bottom_radius)) / r;
    let beta = acos(clamp(cos_beta, -1.0, 1.0));
    let zenith_horizon = PI - beta;
    var view_zenith: f32;
    if y < 0.5 {
        let c = 1.0 - 2.0 * y;
        view_zenith = zenith_horizon * (1.0 - c * c);
    } else {
        let c = 2.0 * y - 1.0;
        view_zenith = zenith_horizon + beta * c * c;
    }
    return vec2<f32>(cos(view_zenith), x * x * PI);
}
fn sky_view_uv(r: f32, cos_view_zenith: f32, azimuth: f32) -> vec2<f32> {
    let cos_beta = sqrt(max(0.0, r * r - atmosphere.bottom_radius * atmosphere.bottom_radius)) / r;
    let beta = acos(clamp(cos_beta, -1.0, 1.0));
    let zenith_horizon = PI - beta;
    let view_zenith = acos(clamp(cos_view_zenith, -1.0, 1.0));
    var y: f32;
    if view_zenith < zenith_horizon {
        y = 0.5 * (1.0 - sqrt(max(0.0, 1.0 - view_zenith / zenith_horizon)));
    } else {
        y = 0.5 * (1.0 + sqrt(max(0.0, (view_zenith - zenith_horizon) / beta)));
    }
    let x = sqrt(clamp(azimuth / PI, 0.0, 1.0));
    return vec2<f32>(unit_to_texel(x, SKY_VIEW_LUT_SIZE.x), unit_to_texel(y, SKY_VIEW_LUT_SIZE.y));
}

// A local frame at position p with zenith p/|p|: cosine of the view zenith and azimuth of the
// view direction from the sun's direction (in [0, pi], by the atmosphere's symmetry).
fn zenith_and_sun_azimuth(p: vec3<f32>, view: vec3<f32>, sun: vec3<f32>) -> vec2<f32> {
    let up = normalize(p);
    let cos_zenith = dot(view, up);
    let view_h = view - up * cos_zenith;
    let sun_h = sun - up * dot(sun, up);
    let lv = length(view_h);
    let ls = length(sun_h);
    var azimuth = 0.0;
    if lv > 1e-6 && ls > 1e-6 {
        azimuth = acos(clamp(dot(view_h, sun_h) / (lv * ls), -1.0, 1.0));
    }
    return vec2<f32>(cos_zenith, azimuth);
}

// A point clamped into the shell the LUTs cover, so altitude 0 and the top stay inside.
fn clamp_radius(r: f32) -> f32 {
    return clamp(r, atmosphere.bottom_radius + 1e-4, atmosphere.top_radius - 1e-4);
}

// Quadratically spaced ray segments: boundary k of n along [0, t_max]. Crowds samples near the
// origin, where the view ray meets the densest air.
fn segment_boundary(k: u32, n: u32, t_max: f32) -> f32 {
    let x = f32(k) / f32(n);
    return t_max * x * x;
}

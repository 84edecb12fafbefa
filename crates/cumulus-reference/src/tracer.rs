//! The path tracer: Monte-Carlo transport of sunlight and skylight through the cloud
//! medium, with all scattering orders.
//!
//! Per camera sample: delta tracking finds the first real collision; every collision
//! scatters (the droplets' albedo is 1) with the clouds' phase function; at each scattering
//! vertex and each ground hit the sun is sampled directly (next-event estimation toward a point
//! of its disk, its transmittance by ratio tracking through the clouds); a path that leaves the
//! clouds picks up the sky's radiance, one that hits the ground reflects diffusely
//! (cosine-sampled). Paths end only by leaving or by Russian roulette on their albedo (which
//! only the ground lowers): no cut on the number of bounces, so thick clouds are not darkened.
//! The camera ray's first event is then seen through the air (aerial perspective to its
//! distance).
//!
//! The sun is a disk of the scene's angular radius with limb darkening
//! (`cumulus_core::atmosphere::sun_disk`, the renderer's). [`SunSampling::Mis`] gathers each
//! vertex's sunlight by multiple importance sampling (Veach 1997, ch. 9, balance heuristic),
//! unbiased: a point of the disk drawn in proportion to its radiance (next-event estimation),
//! and the path's continuation (phase function, or the ground's cosine) when it leaves through
//! the disk, each weighted by its density over the sum of both. With the droplets' forward
//! peak (~2700 per steradian, about as wide as the sun) this removes only part of the variance:
//! most fireflies come from a path direction that happens to point at the sun before the next
//! vertex (the sun's aureole). [`SunSampling::Aureole`], the default, samples that too: each
//! continuation is drawn, with probability [`AUREOLE_SHARE`], from the phase function about the
//! sun instead of the vertex's own lobe (one-sample MIS over the mixture, the throughput
//! weighted by the lobe over the mixture's density), so a path that heads into the forward peak
//! toward the sun is found often and carries a small weight rather than rarely with a huge one.
//!
//! That still leaves the heaviest tail: a path deep in a cloud whose direction, after many
//! scatterings, comes within a degree of the sun's gathers a thousand times a pixel's mean at
//! once. [`Frame::truncate_forward_peak`] (what `cumulus reference` does by default) removes it
//! by the similarity principle: after the first scattering, most of the peak is taken as
//! unscattered light, with the extinction scaled to match, which leaves the transport the same
//! outside a few degrees of the sun.

use crate::environment::{AirPath, Environment};
use crate::medium::{Collision, Medium};
use crate::rng::Pcg32;
use cumulus_core::atmosphere::{SUN_ANGULAR_RADIUS, sun_disk};
use cumulus_core::phase::PhaseFunction;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Bounces before Russian roulette may end a path.
const ROULETTE_AFTER: u32 = 3;
/// Offset off the ground along its normal for the next ray, m.
const GROUND_OFFSET_M: f32 = 0.05;
/// Farthest any ray is followed, m (beyond the field and any ground in view).
const FAR_M: f32 = 2.0e6;
/// Mean cosine of the Henyey-Greenstein lobe about the view direction from which half of the
/// air's in-scatter directions are drawn (the Mie phase's forward peak; the scene's is 0.8).
const AIR_LOBE_G: f64 = 0.8;
/// Share of the continuations [`SunSampling::Aureole`] draws about the sun.
pub const AUREOLE_SHARE: f64 = 0.1;
/// How sunlight is gathered at scattering vertices and ground hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SunSampling {
    /// Next-event estimation only: a point of the disk at every vertex, paths continued from the
    /// phase function (or the ground's cosine) and not counting the sun when they leave.
    /// Unbiased; kept to measure the other against.
    NextEvent,
    /// Multiple importance sampling of the disk and the continuation: see the module
    /// documentation.
    Mis,
    /// [`SunSampling::Mis`] with continuations also drawn about the sun (the aureole): see the
    /// module documentation. The default.
    Aureole,
}

/// A pinhole camera: the renderer's (`raster_common.wgsl` `camera_ray`).
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    pub eye: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// tan of the half field of view, horizontally and vertically.
    pub tan_half: [f32; 2],
    pub size: [u32; 2],
}

impl Camera {
    /// The ray through image point `pixel` (pixel units, top-left origin).
    #[must_use]
    pub fn ray(&self, pixel: [f32; 2]) -> Vec3 {
        let ndc = [2.0 * pixel[0] / self.size[0] as f32 - 1.0, 1.0 - 2.0 * pixel[1] / self.size[1] as f32];
        (self.forward + ndc[0] * self.tan_half[0] * self.right + ndc[1] * self.tan_half[1] * self.up).normalize()
    }
}

/// Everything a frame is made of.
pub struct Frame {
    pub medium: Medium,
    pub environment: Environment,
    pub phase: PhaseFunction,
    pub camera: Camera,
    pub sun_sampling: SunSampling,
    pub air_light: AirLight,
    /// Where set, the transport after a path's first scattering, with the droplets' forward
    /// peak truncated: see [`Frame::truncate_forward_peak`].
    pub scattered: Option<Scattered>,
}

/// The medium and phase function of a path after its first scattering, with the forward peak
/// truncated ([`Frame::truncate_forward_peak`]).
pub struct Scattered {
    pub medium: Medium,
    pub phase: PhaseFunction,
}

/// The share of the droplets' HG lobe that [`Frame::truncate_forward_peak`] takes as unscattered
/// light by default: for the default droplets' HG(0.9946) it leaves HG(0.946), whose peak is a
/// hundredth of the lobe's and whose shape beyond 7° is the lobe's within 10 %
/// ([`PhaseFunction::peak_truncated`]). Half the clouds' scattering is then smooth.
pub const FORWARD_PEAK_SHARE: f64 = 0.9;

/// What light the air along the camera ray scatters toward the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AirLight {
    /// The clear sky's in-scatter (single scattering of unshadowed sunlight and the sky's `Ψ_ms`),
    /// as the atmosphere model gives it without clouds.
    Clear,
    /// Below the clouds' top, the clear sky's in-scatter less the single scattering of the
    /// sunlight the clouds' shadows take out of it (light shafts); its higher orders stay the
    /// clear sky's `Ψ_ms`. What the renderer's light shafts model; it converges as fast as the
    /// clear air, where `Clouds` needs many more samples.
    Shadowed,
    /// Below the clouds' top, the sunlight the clouds leave (their shadows: light shafts) and
    /// the in-scatter of the light that is there (the clouds', the ground's, the sky's through
    /// the gaps), traced: see `Frame::air_correction`. Above it, the clear sky's.
    Clouds,
}

/// One path's result.
#[derive(Debug, Clone, Copy)]
pub struct PathSample {
    /// Radiance arriving at the path's origin (cd/m² per channel), before any aerial perspective.
    pub radiance: DVec3,
    /// Distance to the first event (cloud scattering or ground), m; `None` if the ray escaped.
    pub first_event_m: Option<f64>,
    /// The first event was a scattering in the clouds.
    pub cloud: bool,
}

/// The finished (or partial) image.
#[derive(Debug, Clone)]
pub struct Image {
    pub size: [u32; 2],
    /// Linear radiance (cd/m² per channel), row-major, top row first.
    pub radiance: Vec<[f32; 3]>,
    /// The fraction of a pixel's samples whose first event was in the clouds: an estimate of the
    /// clouds' opacity along the pixel (the cloud mask of `cumulus compare`).
    pub cloud_opacity: Vec<f32>,
    /// The fraction of a pixel's samples whose first event was the ground (not the clouds, not
    /// the sky): the ground mask of `cumulus compare`. The sky's fraction is what remains.
    pub ground_fraction: Vec<f32>,
    /// Samples per pixel accumulated.
    pub spp: u32,
}

/// A direction about `axis` at angle cosine `cos_theta` and azimuth `phi`.
fn around(axis: Vec3, cos_theta: f64, phi: f64) -> Vec3 {
    let a = axis.as_dvec3();
    // Orthonormal basis (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
    let sign = 1.0f64.copysign(a.z);
    let p = -1.0 / (sign + a.z);
    let q = a.x * a.y * p;
    let b1 = DVec3::new(1.0 + sign * a.x * a.x * p, sign * q, -sign * a.x);
    let b2 = DVec3::new(q, sign + a.y * a.y * p, -a.y);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    (b1 * (sin_theta * phi.cos()) + b2 * (sin_theta * phi.sin()) + a * cos_theta).normalize().as_vec3()
}

/// The angle between unit vectors `a` and `b`, radians, accurate for small angles (from the
/// cross product, insensitive to the f32 vectors' rounding of their length).
fn angle(a: Vec3, b: Vec3) -> f64 {
    let (a, b) = (a.as_dvec3(), b.as_dvec3());
    a.cross(b).length().atan2(a.dot(b))
}

/// A direction over the sun disk about `toward_sun`, drawn in proportion to its limb-darkened
/// radiance (uniform over the cone, kept with probability I(μ)/I(1)): its density per steradian
/// is [`sun_density`].
fn sample_sun_disk(toward_sun: Vec3, rng: &mut Pcg32) -> Vec3 {
    let cos_max = f64::from(SUN_ANGULAR_RADIUS).cos();
    let peak = sun_disk(1.0);
    loop {
        let cos_theta = 1.0 - rng.next_f64() * (1.0 - cos_max);
        let phi = 2.0 * PI * rng.next_f64();
        if rng.next_f64() * peak <= sun_disk(cos_theta) {
            return around(toward_sun, cos_theta, phi);
        }
    }
}

/// Density per steradian of [`sample_sun_disk`] at `dir`: the normalised disk profile (0 off
/// the disk), which is also the disk's radiance per unit illuminance.
fn sun_density(toward_sun: Vec3, dir: Vec3) -> f64 {
    sun_disk(angle(toward_sun, dir).cos())
}

/// The balance heuristic's weight of a technique of density `p` against one of density `other`.
fn balance(p: f64, other: f64) -> f64 {
    if p > 0.0 { p / (p + other) } else { 0.0 }
}

/// How the last direction of a path was drawn, for the weight of the sun it may hit.
#[derive(Clone, Copy)]
enum Drawn {
    /// The camera ray: the image's jittered rays see the disk ([`Render`] adds it).
    Camera,
    /// From a vertex, with this density per steradian.
    Density(f64),
}

impl Frame {
    /// Treats the share `f` of the phase function's HG lobe (in `[0, g)`) that lies in its
    /// forward peak as unscattered light after a path's first scattering: the lobe becomes `f`
    /// δ(forward) + (1 − f) HG((g − f)/(1 − f)), with the same mean cosine, and the extinction is
    /// scaled by one less the truncated fraction of all scattering (the similarity principle;
    /// Wiscombe 1977's δ-M method for radiances outside the peak). The camera ray and its first
    /// scattering keep the exact phase function, so what the camera sees of the peak (the glow
    /// round the sun through thin cloud) stays exact but for the sunlight reaching that first
    /// vertex: its beam then includes the light the truncated peak scattered by a few degrees.
    ///
    /// Why: with the droplets' peak of ~2700 per steradian, a path deep in a cloud whose
    /// direction happens to come within a degree of the sun's after many scatterings gathers a
    /// thousand times a pixel's mean at once. At 4,096 paths a pixel of 19 cloud pixels of the
    /// default view (96x54), a tenth of a percent of the paths carried 7–72 % of the light (a
    /// fifth in the median pixel); with `f = 0.9` they carry 2–7 %, and in two pixels of
    /// 262,144 paths the per-path variance is 45–70 times lower, the means 1.002 and 1.079 of
    /// the exact ones (0.05 and 2.5 of the exact's standard errors, which its tail
    /// understates).
    pub fn truncate_forward_peak(&mut self, f: f64) {
        let (phase, fraction) = self.phase.peak_truncated(f);
        let medium = self.medium.with_extinction_scaled((1.0 - fraction) as f32);
        self.scattered = Some(Scattered { medium, phase });
    }

    /// Unbiased estimate of the clouds' transmittance from `x` along `dir` (toward the sun), in
    /// the medium after the first scattering (its beam feeds every vertex).
    fn sun_transmittance(&self, x: Vec3, dir: Vec3, rng: &mut Pcg32) -> f64 {
        let medium = self.scattered.as_ref().map_or(&self.medium, |s| &s.medium);
        medium.segments(x, dir, FAR_M).ratio_track(&mut || rng.next_f64())
    }

    /// The sunlight gathered at a cloud vertex `x` reached along `d` by next-event estimation
    /// toward a point of the disk (its radiance over its density is the illuminance), scattered
    /// by `lobe`, weighted against the continuation's escape through the disk when `mis`; per
    /// unit throughput.
    fn sun_at_vertex(&self, x: Vec3, d: Vec3, mis: bool, aureole: f64, lobe: &PhaseFunction, rng: &mut Pcg32) -> DVec3 {
        let sun = self.environment.toward_sun;
        let toward = sample_sun_disk(sun, rng);
        let phase = lobe.eval(angle(d, toward).cos());
        let continuation = self.continuation_density(phase, aureole, toward);
        let weight = if mis { balance(sun_density(sun, toward), continuation) } else { 1.0 };
        self.environment.sun_at(x) * (phase * self.sun_transmittance(x, toward, rng) * weight)
    }

    /// Density per steradian of a continuation toward `next` drawn from a vertex's own lobe
    /// (its density `lobe` there) or, with probability `aureole`, from the phase function about
    /// the sun.
    fn continuation_density(&self, lobe: f64, aureole: f64, next: Vec3) -> f64 {
        if aureole > 0.0 {
            (1.0 - aureole) * lobe + aureole * self.phase.eval(angle(self.environment.toward_sun, next).cos())
        } else {
            lobe
        }
    }

    /// With probability `aureole`, a direction drawn from the phase function about the sun
    /// (toward it lies the forward peak of a vertex the path reaches next).
    fn draw_aureole(&self, aureole: f64, rng: &mut Pcg32) -> Option<Vec3> {
        (aureole > 0.0 && rng.next_f64() < aureole).then(|| {
            let cos_theta = self.phase.sample(rng.next_f64(), rng.next_f64());
            around(self.environment.toward_sun, cos_theta, 2.0 * PI * rng.next_f64())
        })
    }

    /// What the clouds change in the light the air sends into the camera ray from `eye` along
    /// `dir` before its first event at `end_m` (`None`: it escapes), as an unbiased estimate to
    /// add to the clear air's in-scatter the image takes from [`AirPath`] and the sky: below the
    /// clouds' top the air's single scattering of sunlight is shadowed by them (light shafts),
    /// and its higher orders are not the clear sky's `Ψ_ms` but the in-scatter of the light
    /// that is there (the clouds' scattered light, the ground, the sky through the gaps). One
    /// point drawn uniformly over the ray's part below the clouds' top; there, the clouds'
    /// transmittance toward a point of the sun disk by ratio tracking, and one path traced from
    /// a direction drawn half uniformly, half from a Henyey-Greenstein lobe about the view
    /// direction (the Mie forward peak), weighted by the air's phase functions over that
    /// mixture. Above the top the air stays clear. With [`AirLight::Shadowed`], the shadowed
    /// single scattering alone.
    fn air_correction(&self, eye: Vec3, dir: Vec3, end_m: Option<f64>, air: &AirPath, rng: &mut Pcg32) -> DVec3 {
        let env = &self.environment;
        let Some((t0, t1)) = env.shadowable_span(eye, dir, end_m.unwrap_or(f64::INFINITY)) else {
            return DVec3::ZERO;
        };
        let t = t0 + (t1 - t0) * rng.next_f64();
        let x = (eye.as_dvec3() + dir.as_dvec3() * t).as_vec3();
        let Some(point) = env.air_at(x) else { return DVec3::ZERO };
        let mut change = DVec3::ZERO;
        let sun = point.sun_scattering(dir);
        if sun != DVec3::ZERO {
            let toward = sample_sun_disk(env.toward_sun, rng);
            change -= sun * (1.0 - self.sun_transmittance(x, toward, rng));
        }
        if self.air_light != AirLight::Clouds {
            return air.transmittance_at(t) * change * (t1 - t0);
        }
        change -= point.multiple_scattering();
        let lobe = PhaseFunction::henyey_greenstein(AIR_LOBE_G);
        let from = if rng.next_f64() < 0.5 {
            around(dir, 2.0 * rng.next_f64() - 1.0, 2.0 * PI * rng.next_f64())
        } else {
            around(dir, lobe.sample(rng.next_f64(), rng.next_f64()), 2.0 * PI * rng.next_f64())
        };
        let density = 0.5 / (4.0 * PI) + 0.5 * lobe.eval(f64::from(dir.dot(from)));
        let path = self.trace(x, from, rng);
        let arriving = match path.first_event_m {
            Some(_) => path.radiance,
            None => env.sky(env.altitude(x), from),
        };
        change += point.scattering(dir, from) * arriving / density;
        air.transmittance_at(t) * change * (t1 - t0)
    }

    /// One path from `origin` along unit `dir`.
    pub fn trace(&self, origin: Vec3, dir: Vec3, rng: &mut Pcg32) -> PathSample {
        let env = &self.environment;
        let sun = env.toward_sun;
        let has_sun = env.sun_illuminance != DVec3::ZERO;
        let mis = self.sun_sampling != SunSampling::NextEvent;
        // Without the peak after the first scattering there is no aureole to draw toward.
        let aureole = if has_sun && self.sun_sampling == SunSampling::Aureole && self.scattered.is_none() {
            AUREOLE_SHARE
        } else {
            0.0
        };
        let (mut o, mut d) = (origin, dir);
        let mut throughput = DVec3::ONE;
        let mut radiance = DVec3::ZERO;
        let mut first_event_m = None;
        let mut cloud = false;
        let mut drawn = Drawn::Camera;
        // The product of the aureole mixture's weights (lobe over the draw's density) in the
        // throughput: Russian roulette leaves it out, since turning a path's small weight into
        // a rare survival at full weight would bring back the fireflies the aureole removes.
        let mut mixture_weight = 1.0f64;
        for bounce in 0u32.. {
            // After the first scattering, the truncated transport where the frame has one.
            let (medium, phase) = match (&self.scattered, bounce) {
                (Some(s), 1..) => (&s.medium, &s.phase),
                _ => (&self.medium, &self.phase),
            };
            let ground = env.ground_distance(o, d);
            let t_max = ground.map_or(FAR_M, |t| t as f32);
            let collision = medium.segments(o, d, t_max).delta_track(&mut || rng.next_f64());
            match (collision, ground) {
                (Collision::At(t), _) => {
                    let x = o + d * t;
                    if bounce == 0 {
                        first_event_m = Some(f64::from(t));
                        cloud = true;
                    }
                    if has_sun {
                        radiance += throughput * self.sun_at_vertex(x, d, mis, aureole, phase, rng);
                    }
                    let next = self.draw_aureole(aureole, rng).unwrap_or_else(|| {
                        around(d, phase.sample(rng.next_f64(), rng.next_f64()), 2.0 * PI * rng.next_f64())
                    });
                    // The droplets' albedo is 1: the phase function over the draw's density.
                    let lobe = phase.eval(angle(d, next).cos());
                    let density = self.continuation_density(lobe, aureole, next);
                    throughput *= lobe / density;
                    mixture_weight *= lobe / density;
                    drawn = Drawn::Density(density);
                    d = next;
                    o = x;
                }
                (Collision::None, Some(t)) => {
                    let albedo = env.ground_albedo.expect("a ground distance implies a ground");
                    let x = (o.as_dvec3() + d.as_dvec3() * t).as_vec3();
                    if bounce == 0 {
                        first_event_m = Some(t);
                    }
                    let n = env.ground_normal(x);
                    let lifted = x + n * GROUND_OFFSET_M;
                    if has_sun {
                        let toward = sample_sun_disk(sun, rng);
                        let cos_sun = f64::from(n.dot(toward));
                        if cos_sun > 0.0 {
                            let transmittance = self.sun_transmittance(lifted, toward, rng);
                            let continuation = self.continuation_density(cos_sun / PI, aureole, toward);
                            let weight = if mis { balance(sun_density(sun, toward), continuation) } else { 1.0 };
                            radiance += throughput * albedo * env.sun_at(x) * (cos_sun / PI * transmittance * weight);
                        }
                    }
                    // Cosine-weighted hemisphere (or the aureole): the Lambertian BRDF albedo·cos/π
                    // over the draw's density.
                    let next = self.draw_aureole(aureole, rng).unwrap_or_else(|| {
                        let cos_theta = rng.next_f64().sqrt();
                        around(n, cos_theta, 2.0 * PI * rng.next_f64())
                    });
                    let lobe = f64::from(n.dot(next)).max(0.0) / PI;
                    if lobe <= 0.0 {
                        // An aureole draw into the ground: the path carries nothing further.
                        break;
                    }
                    let density = self.continuation_density(lobe, aureole, next);
                    throughput *= albedo * (lobe / density);
                    mixture_weight *= lobe / density;
                    d = next;
                    drawn = Drawn::Density(density);
                    o = lifted;
                }
                (Collision::None, None) => {
                    if bounce > 0 {
                        radiance += throughput * env.sky(env.altitude(o), d);
                    }
                    if let (true, Drawn::Density(density)) = (mis && has_sun, drawn) {
                        // The continuation left through the sun disk: its share of the sunlight.
                        let disk = sun_density(sun, d);
                        if disk > 0.0 {
                            radiance += throughput * env.sun_at(o) * (disk * balance(density, disk));
                        }
                    }
                    break;
                }
            }
            if bounce >= ROULETTE_AFTER {
                let survive = (throughput.max_element() / mixture_weight.max(f64::MIN_POSITIVE)).min(1.0);
                if survive <= 0.0 || rng.next_f64() >= survive {
                    break;
                }
                throughput /= survive;
            }
        }
        PathSample { radiance, first_event_m, cloud }
    }
}

/// Per-pixel data computed once: the camera ray through the pixel centre, its air and the sky it
/// sees when it escapes.
struct PixelAir {
    air: AirPath,
    sky: DVec3,
}

/// The progressive renderer of a frame: accumulates passes of samples per pixel.
pub struct Render<'a> {
    frame: &'a Frame,
    seed: u64,
    pixels: Vec<PixelAir>,
    sum: Vec<DVec3>,
    cloud_hits: Vec<u32>,
    ground_hits: Vec<u32>,
    spp: u32,
}

impl<'a> Render<'a> {
    /// Sets up the frame's per-pixel air (a second or two at small sizes).
    #[must_use]
    pub fn new(frame: &'a Frame, seed: u64) -> Self {
        let cam = &frame.camera;
        let [w, h] = cam.size;
        let pixels = (0..w * h)
            .into_par_iter()
            .map(|k| {
                let dir = cam.ray([(k % w) as f32 + 0.5, (k / w) as f32 + 0.5]);
                PixelAir {
                    air: frame.environment.air_path(cam.eye, dir),
                    sky: frame.environment.sky_from_camera(cam.eye, dir),
                }
            })
            .collect();
        let n = (w * h) as usize;
        Self { frame, seed, pixels, sum: vec![DVec3::ZERO; n], cloud_hits: vec![0; n], ground_hits: vec![0; n], spp: 0 }
    }

    /// Adds `spp` samples to every pixel; `progress(rows_done)` is called as rows finish.
    /// Deterministic for the seed and the sequence of pass sizes, whatever the thread count.
    pub fn add_samples(&mut self, spp: u32, progress: &(dyn Fn(u32) + Sync)) {
        let cam = self.frame.camera;
        let w = cam.size[0] as usize;
        let first = self.spp;
        let (seed, frame, pixels) = (self.seed, self.frame, &self.pixels);
        self.sum
            .par_chunks_mut(w)
            .zip(self.cloud_hits.par_chunks_mut(w))
            .zip(self.ground_hits.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((sums, hits), ground_hits))| {
                for x in 0..w {
                    let k = y * w + x;
                    let pixel = &pixels[k];
                    for s in first..first + spp {
                        let mut rng = Pcg32::for_batch(seed, (u64::from(s) << 32) | k as u64);
                        let jitter = [rng.next_f64() as f32, rng.next_f64() as f32];
                        let dir = cam.ray([x as f32 + jitter[0], y as f32 + jitter[1]]);
                        let sample = frame.trace(cam.eye, dir, &mut rng);
                        let seen = match sample.first_event_m {
                            Some(t) => pixel.air.apply(t, sample.radiance),
                            // The sun disk is sampled by the jittered rays, averaging it over the pixel.
                            None => pixel.sky + frame.environment.sun_disk(cam.eye, dir),
                        };
                        sums[x] += match frame.air_light {
                            AirLight::Clear => seen,
                            AirLight::Shadowed | AirLight::Clouds => {
                                seen + frame.air_correction(cam.eye, dir, sample.first_event_m, &pixel.air, &mut rng)
                            }
                        };
                        hits[x] += u32::from(sample.cloud);
                        ground_hits[x] += u32::from(sample.first_event_m.is_some() && !sample.cloud);
                    }
                }
                progress(1);
            });
        self.spp += spp;
    }

    /// The mean of the samples so far.
    #[must_use]
    pub fn image(&self) -> Image {
        let n = f64::from(self.spp.max(1));
        Image {
            size: self.frame.camera.size,
            radiance: self.sum.iter().map(|s| (*s / n).as_vec3().to_array()).collect(),
            cloud_opacity: self.cloud_hits.iter().map(|&c| (f64::from(c) / n) as f32).collect(),
            ground_fraction: self.ground_hits.iter().map(|&c| (f64::from(c) / n) as f32).collect(),
            spp: self.spp,
        }
    }
}

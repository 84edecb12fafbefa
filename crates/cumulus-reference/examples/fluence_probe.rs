//! The light at particles: the path tracer's against the renderer's column model
//! (`field::transport`), particle by particle, so that where the model is wrong can be read off
//! the particles' geometry rather than off pixels (docs/lighting.md, "The light at the
//! particles").
//!
//! `cargo run --release -p cumulus-reference --example fluence_probe -- SCENE PARTICLES PATHS
//! [KEY=VALUE ...]` probes up to PARTICLES solid particles within 8 km of the eye that it sees
//! through less than `MAX_DEPTH_TO_EYE` of other cloud, and prints one CSV row each: its height
//! in the layer, the column the renderer measures for it (`above`, `above_near`, `below_near`,
//! its own optical diameter, the beam), the model's mean radiance of scattered sunlight at its
//! centre (`model`: its own slab lit by its beam, which its LUTs hold as the model counts it,
//! plus the diffused light of its neighbours), and the path tracer's, per unit sun illuminance
//! (1/sr) with standard errors:
//! - `reference`: the radiance arriving at the centre from directions drawn uniformly over the
//!   sphere (`Frame::trace`, every order of scattered light, no unscattered sun);
//! - `off_peak`: the same without the cone of `OFF_PEAK_DEG` round the sun's direction, where
//!   the droplets' forward peak sends light that the model counts as beam;
//! - `toward_eye`: the radiance travelling toward the eye at the centre (a cone of
//!   `EYE_CONE_DEG`), and `face`: the same at the particle's side facing the eye, with the
//!   model's mean radiance there (`model_face`, at its `along`): what a pixel that sees the
//!   particle takes, against what the renderer gives it;
//! - `traced_above`: the path tracer's optical depth from the centre toward the sun through the
//!   field's own density (the particle's half chord included), to set beside the column's
//!   `above + own / 2`.
//!
//! Run it with the sky and the ground off (zero atmosphere coefficients, ground albedo 0) to see
//! the clouds' transport of sunlight alone.

use std::path::Path;

use cumulus_core::Scene;
use cumulus_core::field::occlusion::{
    SUN_POINT_DEPTH, mean_fill, nearness_length, optical_depth_toward_sun, particle_sun_optical_depth, reach,
};
use cumulus_core::field::transport::{Column, TransportParams, particle_light, slab_mean_radiance_collimated};
use cumulus_core::field::{CoverageMaps, FieldParams, Frustum};
use cumulus_core::noise::NoiseVolume;
use cumulus_reference::Pcg32;
use cumulus_reference::frame::from_scene;
use glam::Vec3;
use rayon::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene_path, count, paths, overrides @ ..] = args.as_slice() else {
        return Err("usage: fluence_probe SCENE PARTICLES PATHS [KEY=VALUE ...]".into());
    };
    let count: usize = count.parse()?;
    let paths: u32 = paths.parse()?;
    let scene = Scene::load(Path::new(scene_path), overrides)?;
    let frame = from_scene(&scene, [64, 36])?;
    let clouds = &scene.clouds;
    let noise = NoiseVolume::new(clouds.seed);
    let params = FieldParams::new(&scene, 64.0 / 36.0);
    let maps = CoverageMaps::new(clouds)?;
    let particles = FieldParams { frustum: Frustum::everything(), ..params.clone() }.generate(&maps, &noise);
    let extinction = clouds.extinction_per_m * clouds.density;
    let fill = mean_fill(clouds.density_model, &noise, 24);
    let sigma = extinction * fill;
    let toward_sun = params.toward_sun;
    let mean_cosine = frame.phase.mean_cosine() as f32;
    let eye = params.eye;
    // The optical depth between a particle's centre and the eye, through the other particles.
    let to_eye = |i: usize| {
        let c = Vec3::from(particles[i].center);
        let dir = (eye - c).normalize();
        let t = optical_depth_toward_sun(&particles, Some(i), c, dir, sigma);
        // Only what lies before the eye (the walk counts the whole ray beyond the centre).
        t - optical_depth_toward_sun(&particles, Some(i), eye, dir, sigma)
    };
    // Probe solid particles within 8 km of the eye that it sees through less than
    // MAX_DEPTH_TO_EYE of other cloud, spread evenly through the list: (index, that depth).
    let candidates: Vec<(usize, f32)> = (0..particles.len())
        .into_par_iter()
        .filter(|&i| {
            let p = &particles[i];
            p.density * p.morph > 0.5 && (Vec3::from(p.center) - eye).length() < 8000.0
        })
        .map(|i| (i, to_eye(i)))
        .filter(|&(_, front)| front < MAX_DEPTH_TO_EYE)
        .collect();
    let stride = (candidates.len() / count.max(1)).max(1);
    let probes: Vec<(usize, f32)> = candidates.iter().step_by(stride).take(count).copied().collect();
    println!(
        "index,height,radius,own,above,above_near,below_near,beam,model,reference,stderr,off_peak,off_peak_err,toward_eye,toward_eye_err,to_eye,mu_eye,along,model_face,face,face_err,traced_above"
    );
    let rows: Vec<String> = probes
        .par_iter()
        .map(|&(i, front)| {
            let p = &particles[i];
            let center = Vec3::from(p.center);
            let [above, above_near, below_near] =
                particle_sun_optical_depth(&particles, i, toward_sun, sigma, nearness_length(clouds.thickness_m));
            let radius = (p.semi_axes[0] * p.semi_axes[1] * p.semi_axes[2]).cbrt();
            let own = 2.0 * extinction * p.density * p.morph * fill * radius;
            let column = Column { above, above_near, below_near, own };
            let params = TransportParams::new(mean_cosine, center.normalize().dot(toward_sun));
            // The model's mean radiance at `along` (and the beam): the particle's own slab, split
            // there, lit by its beam, plus its neighbours' diffused light.
            let model_at = |along: f32| {
                let light = particle_light(column, params, along);
                let k = 1.0 - mean_cosine;
                let own_slab = slab_mean_radiance_collimated(0.5 * k * own * (1.0 - along), 0.5 * k * own * (1.0 + along));
                (light.beam * own_slab / std::f32::consts::PI + light.sun_diffuse, light.beam)
            };
            let (model, beam) = model_at(0.0);
            let mut rng = Pcg32::new(0x5eed, i as u64);
            let sun_at = frame.environment.sun_at(center).y;
            let radiance_at = |origin: Vec3, dir: Vec3, rng: &mut Pcg32| {
                let l = frame.trace(origin, dir, rng).radiance;
                (0.2126 * l.x + 0.7152 * l.y + 0.0722 * l.z) / sun_at
            };
            // Over the sphere (all of it, and without the cone of OFF_PEAK_DEG round the sun's
            // direction, where the droplets' forward peak sends the light the model counts as
            // beam), and over a cone of EYE_CONE_DEG round the light travelling toward the eye.
            let off_peak = OFF_PEAK_DEG.to_radians().cos();
            let mut all = Mean::default();
            let mut off = Mean::default();
            for _ in 0..paths {
                let dir = cone(Vec3::Y, -1.0, &mut rng);
                // `dir` looks toward where the light comes from.
                let y = radiance_at(center, dir, &mut rng);
                all.add(y);
                if f64::from(dir.dot(toward_sun)) < off_peak {
                    off.add(y);
                }
            }
            let away_from_eye = (center - eye).normalize();
            let mut toward_eye_at = |origin: Vec3| {
                let mut seen = Mean::default();
                for _ in 0..paths / 2 {
                    let dir = cone(away_from_eye, EYE_CONE_DEG.to_radians().cos(), &mut rng);
                    seen.add(radiance_at(origin, dir, &mut rng));
                }
                seen.get()
            };
            let (seen_mean, seen_err) = toward_eye_at(center);
            // The same at the particle's side facing the eye (as deep inside it as light
            // occlusion's sun point), where the pixels that see it look, against the model there.
            let toward_eye = -away_from_eye;
            let face = center + toward_eye * reach(p, toward_eye) * SUN_POINT_DEPTH;
            let along = ((face - center).dot(toward_sun) / reach(p, toward_sun)).clamp(-1.0, 1.0);
            let (model_face, _) = model_at(along);
            let (face_mean, face_err) = toward_eye_at(face);
            let (mean, stderr) = all.get();
            let (off_mean, off_err) = off.get();
            let mu_eye = f64::from((eye - center).normalize().dot(toward_sun));
            let height = frame.environment.altitude(center) - f64::from(clouds.altitude_m);
            // The path tracer's own optical depth from the centre toward the sun (the particle's
            // half chord included), against the column's `above + own / 2`.
            let traced_above = -frame.medium.transmittance_quadrature(center, toward_sun, 30_000.0, 8).max(1e-300).ln();
            format!(
                "{i},{height:.1},{radius:.1},{own:.3},{above:.3},{above_near:.3},{below_near:.3},{:.4},{model:.5},{mean:.5},{stderr:.5},{off_mean:.5},{off_err:.5},{seen_mean:.5},{seen_err:.5},{front:.3},{mu_eye:.3},{along:.3},{model_face:.5},{face_mean:.5},{face_err:.5},{traced_above:.3}",
                beam
            )
        })
        .collect();
    for row in rows {
        println!("{row}");
    }
    Ok(())
}

/// Most optical depth of other cloud between a probed particle and the eye.
const MAX_DEPTH_TO_EYE: f32 = 3.0;

/// Half-angle of the cone round the sun's direction left out of the off-peak mean, degrees.
const OFF_PEAK_DEG: f64 = 30.0;

/// Half-angle of the cone round the direction away from the eye, degrees.
const EYE_CONE_DEG: f32 = 25.0;

/// A running mean and its standard error.
#[derive(Default)]
struct Mean {
    n: f64,
    sum: f64,
    sum2: f64,
}

impl Mean {
    fn add(&mut self, y: f64) {
        self.n += 1.0;
        self.sum += y;
        self.sum2 += y * y;
    }

    fn get(&self) -> (f64, f64) {
        let n = self.n.max(1.0);
        let mean = self.sum / n;
        (mean, ((self.sum2 / n - mean * mean).max(0.0) / n).sqrt())
    }
}

/// A direction drawn uniformly from the cone of directions within `acos(cos_max)` of `axis`
/// (the whole sphere for `cos_max = -1`).
fn cone(axis: Vec3, cos_max: f32, rng: &mut Pcg32) -> Vec3 {
    let z = 1.0 - (1.0 - cos_max) * rng.next_f64() as f32;
    let phi = 2.0 * std::f32::consts::PI * rng.next_f64() as f32;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let (t, b) = axis.any_orthonormal_pair();
    (t * (s * phi.cos()) + b * (s * phi.sin()) + axis * z).normalize()
}

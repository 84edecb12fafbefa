//! The frame path tracer against analytic answers: transmittance through a homogeneous sphere,
//! single scattering of an optically thin one, energy conservation of a non-absorbing one, the
//! error's fall with the sample count, determinism, and the multiple importance sampling of the
//! sun disk against plain next-event estimation.

use cumulus_core::field::Particle;
use cumulus_core::noise::NoiseVolume;
use cumulus_core::phase::PhaseFunction;
use cumulus_reference::Pcg32;
use cumulus_reference::environment::{Environment, Sky};
use cumulus_reference::medium::{Medium, Shape};
use cumulus_reference::tracer::{AirLight, Camera, FORWARD_PEAK_SHARE, Frame, Render, SunSampling};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

const RADIUS: f32 = 100.0;

fn sphere(density: f32) -> Particle {
    Particle::sphere(Vec3::ZERO, RADIUS, density)
}

/// One homogeneous sphere of extinction `sigma` in a black world lit by a unit sun from
/// `toward_sun`, seen by a camera on the −z axis.
fn frame(sigma: f32, toward_sun: Vec3, sky: Sky, phase: PhaseFunction) -> Frame {
    Frame {
        medium: Medium::new(&[sphere(1.0)], Shape::Homogeneous, NoiseVolume::new(1), sigma),
        environment: Environment {
            toward_sun: toward_sun.normalize(),
            sun_illuminance: DVec3::ONE,
            sky,
            ground_albedo: None,
            planet_radius_m: 6.36e6,
            air: None,
        },
        phase,
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, -400.0),
            forward: Vec3::Z,
            right: Vec3::X,
            up: Vec3::Y,
            tan_half: [0.3, 0.3],
            size: [16, 16],
        },
        sun_sampling: SunSampling::Mis,
        scattered: None,
        air_light: AirLight::Clear,
    }
}

#[test]
fn the_unscattered_fraction_is_the_homogeneous_sphere_transmittance() {
    let sigma = 0.01;
    let f = frame(sigma, Vec3::Y, Sky::Black, PhaseFunction::henyey_greenstein(0.5));
    let mut rng = Pcg32::new(1, 2);
    for b in [0.0f32, 40.0, 80.0] {
        let n = 40_000;
        let escaped =
            (0..n).filter(|_| f.trace(Vec3::new(b, 0.0, -400.0), Vec3::Z, &mut rng).first_event_m.is_none()).count();
        let chord = 2.0 * f64::from(RADIUS * RADIUS - b * b).sqrt();
        let expected = (-f64::from(sigma) * chord).exp();
        let measured = escaped as f64 / f64::from(n);
        // Binomial standard error below 0.0025; 4 of them.
        assert!((measured - expected).abs() < 0.01, "offset {b}: {measured} vs exp(-σ·chord) = {expected}");
    }
}

/// Single scattering along the chord through the centre, by quadrature: σ p(θ) exp(−σ s_in)
/// exp(−σ s_sun) with the analytic in and sun path lengths in the sphere.
fn single_scattering(sigma: f64, toward_sun: Vec3, phase: &PhaseFunction) -> f64 {
    let r = f64::from(RADIUS);
    let s = toward_sun.normalize().as_dvec3();
    let cos_theta = DVec3::Z.dot(s);
    let steps = 20_000;
    let dt = 2.0 * r / f64::from(steps);
    let mut sum = 0.0;
    for k in 0..steps {
        let z = -r + (f64::from(k) + 0.5) * dt;
        let x = DVec3::new(0.0, 0.0, z);
        // Distance from x to the sphere's surface toward the sun.
        let b = x.dot(s);
        let to_sun = -b + (b * b - (x.length_squared() - r * r)).sqrt();
        sum += sigma * phase.eval(cos_theta) * (-sigma * (z + r)).exp() * (-sigma * to_sun).exp() * dt;
    }
    sum
}

#[test]
fn an_optically_thin_sphere_gives_its_single_scattering() {
    // τ across the sphere 0.02: multiple scattering adds about 1 % of the single scattering.
    let sigma = 1e-4;
    let toward_sun = Vec3::new(0.0, 1.0, -1.0);
    let phase = PhaseFunction::henyey_greenstein(0.6);
    let f = frame(sigma, toward_sun, Sky::Black, phase);
    let mut rng = Pcg32::new(3, 4);
    let n = 600_000;
    let sum: f64 = (0..n).map(|_| f.trace(Vec3::new(0.0, 0.0, -400.0), Vec3::Z, &mut rng).radiance.x).sum();
    let measured = sum / f64::from(n);
    let expected = single_scattering(f64::from(sigma), toward_sun, &phase);
    let rel = measured / expected - 1.0;
    eprintln!("single scattering: traced {measured:.4e}, quadrature {expected:.4e} ({:+.2} %)", 100.0 * rel);
    // Standard error about 1.3 %; multiple scattering adds a bias of about +1 %.
    assert!(rel.abs() < 0.05, "{rel}");
}

#[test]
fn a_non_absorbing_sphere_scatters_all_the_light_it_does_not_transmit() {
    // Outgoing scattered flux, by radiance sampled over every direction and the sphere's
    // projected disk, equals the incident flux less the directly transmitted part.
    let sigma = 0.02; // τ = 2 along the radius
    let toward_sun = Vec3::new(0.3, 1.0, 0.2);
    let f = frame(sigma, toward_sun, Sky::Black, PhaseFunction::henyey_greenstein(0.7));
    let mut rng = Pcg32::new(5, 6);
    let r = f64::from(RADIUS) * 1.001;
    let n = 200_000;
    let mut sum = 0.0;
    for _ in 0..n {
        // A uniform direction ω and a uniform point of the disk of radius r across it.
        let z = 1.0 - 2.0 * rng.next_f64();
        let phi = 2.0 * PI * rng.next_f64();
        let w = DVec3::new((1.0 - z * z).sqrt() * phi.cos(), (1.0 - z * z).sqrt() * phi.sin(), z);
        let a = if w.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let (u, v) = (w.cross(a).normalize(), w.cross(w.cross(a)).normalize());
        let (rho, psi) = (r * rng.next_f64().sqrt(), 2.0 * PI * rng.next_f64());
        let origin = (u * rho * psi.cos() + v * rho * psi.sin() + w * 3.0 * r).as_vec3();
        sum += f.trace(origin, (-w).as_vec3(), &mut rng).radiance.x;
    }
    let flux_out = sum / f64::from(n) * 4.0 * PI * PI * r * r;
    let tau = f64::from(sigma * RADIUS);
    // Mean of exp(−2σ√(R² − b²)) over the disk: (1 − e^{−2τ}(1 + 2τ)) / (2τ²).
    let transmitted = (1.0 - (-2.0 * tau).exp() * (1.0 + 2.0 * tau)) / (2.0 * tau * tau);
    let flux_in = PI * f64::from(RADIUS).powi(2);
    let expected = flux_in * (1.0 - transmitted);
    let rel = flux_out / expected - 1.0;
    eprintln!("scattered flux {flux_out:.1} vs {expected:.1} ({:+.2} %)", 100.0 * rel);
    assert!(rel.abs() < 0.03, "{rel}");
}

#[test]
fn a_uniform_sky_around_a_non_absorbing_cloud_is_seen_unchanged() {
    // The "furnace": albedo 1 in uniform light, every path escapes into the same radiance.
    let f = frame(0.05, Vec3::Y, Sky::Uniform(DVec3::splat(2.0)), PhaseFunction::hg_draine(20.0));
    let mut f = f;
    f.environment.sun_illuminance = DVec3::ZERO;
    let mut rng = Pcg32::new(7, 8);
    for _ in 0..2000 {
        let s = f.trace(Vec3::new(10.0, 20.0, -400.0), Vec3::Z, &mut rng);
        if s.cloud {
            assert!((s.radiance - DVec3::splat(2.0)).abs().max_element() < 1e-9, "{:?}", s.radiance);
        }
    }
}

fn rms_difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let sum: f64 =
        a.iter().zip(b).map(|(x, y)| (0..3).map(|c| (f64::from(x[c]) - f64::from(y[c])).powi(2)).sum::<f64>()).sum();
    (sum / (3 * a.len()) as f64).sqrt()
}

#[test]
fn the_error_falls_as_one_over_the_square_root_of_the_samples() {
    let f =
        frame(0.02, Vec3::new(0.4, 1.0, -0.3), Sky::Uniform(DVec3::splat(0.05)), PhaseFunction::henyey_greenstein(0.6));
    let image = |spp: u32, seed: u64| {
        let mut r = Render::new(&f, seed);
        r.add_samples(spp, &|_| {});
        r.image().radiance
    };
    let truth = image(2048, 99);
    let errors: Vec<f64> = [8, 32, 128].iter().map(|&spp| rms_difference(&image(spp, 1), &truth)).collect();
    eprintln!("RMS error at 8, 32, 128 spp: {errors:?}");
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        // 4x the samples: half the error (the reference's own noise lowers the ratio a little).
        assert!((1.6..2.6).contains(&ratio), "error ratio {ratio} for 4x the samples");
    }
}

#[test]
fn an_image_is_deterministic_for_its_seed_whatever_the_threads_and_passes() {
    let f =
        frame(0.02, Vec3::new(0.4, 1.0, -0.3), Sky::Uniform(DVec3::splat(0.05)), PhaseFunction::henyey_greenstein(0.6));
    let one_pass = {
        let mut r = Render::new(&f, 5);
        r.add_samples(4, &|_| {});
        r.image()
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two_passes = pool.install(|| {
        let mut r = Render::new(&f, 5);
        r.add_samples(1, &|_| {});
        r.add_samples(3, &|_| {});
        r.image()
    });
    assert_eq!(one_pass.radiance, two_passes.radiance);
    assert_eq!(one_pass.cloud_opacity, two_passes.cloud_opacity);
    let other_seed = {
        let mut r = Render::new(&f, 6);
        r.add_samples(4, &|_| {});
        r.image()
    };
    assert_ne!(one_pass.radiance, other_seed.radiance);
}

/// Per-pixel statistics of `seeds` independent renders of `frame` at `spp`: the mean image's
/// average over pixels with its standard error, the mean over pixels of the per-pixel variance
/// between seeds, the brightest pixel of any render, and the seconds per sample per pixel.
fn seed_statistics(frame: &Frame, spp: u32, seeds: u64) -> (f64, f64, f64, f64, f64) {
    let start = std::time::Instant::now();
    let images: Vec<Vec<f64>> = (1..=seeds)
        .map(|seed| {
            let mut r = Render::new(frame, seed);
            r.add_samples(spp, &|_| {});
            r.image().radiance.iter().map(|p| f64::from(p[0])).collect()
        })
        .collect();
    let seconds = start.elapsed().as_secs_f64() / (seeds as f64 * f64::from(spp));
    let n = seeds as f64;
    let pixels = images[0].len();
    let per_seed: Vec<f64> = images.iter().map(|im| im.iter().sum::<f64>() / pixels as f64).collect();
    let mean = per_seed.iter().sum::<f64>() / n;
    let stderr = (per_seed.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    let variance = (0..pixels)
        .map(|k| {
            let m = images.iter().map(|im| im[k]).sum::<f64>() / n;
            images.iter().map(|im| (im[k] - m).powi(2)).sum::<f64>() / (n - 1.0)
        })
        .sum::<f64>()
        / pixels as f64;
    let max = images.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
    (mean, stderr, variance, max, seconds)
}

/// A dense cloud against a sun just behind it (the droplets' phase function, the sun disk).
fn backlit(sun_sampling: SunSampling) -> Frame {
    Frame { sun_sampling, ..frame(0.05, Vec3::new(0.05, 0.03, 1.0), Sky::Black, PhaseFunction::hg_draine(20.0)) }
}

/// The backlit cloud, where plain next-event estimation has a heavy tail: multiple importance
/// sampling of the disk and the continuation gives the same mean and no more variance (measured
/// 4.6 against 5.3: the aureole, which neither samples, holds most of it).
#[test]
fn sun_mis_agrees_with_next_event_estimation_in_mean_with_no_more_variance() {
    let (spp, seeds) = (16, 8);
    let (nee_mean, nee_err, nee_var, nee_max, nee_s) = seed_statistics(&backlit(SunSampling::NextEvent), spp, seeds);
    let (mis_mean, mis_err, mis_var, mis_max, mis_s) = seed_statistics(&backlit(SunSampling::Mis), spp, seeds);
    eprintln!(
        "next-event: mean {nee_mean:.4} ± {nee_err:.4}, pixel variance {nee_var:.4e}, max {nee_max:.2}, {:.1} µs/spp/pixel",
        nee_s * 1e6 / 256.0
    );
    eprintln!(
        "MIS:        mean {mis_mean:.4} ± {mis_err:.4}, pixel variance {mis_var:.4e}, max {mis_max:.2}, {:.1} µs/spp/pixel",
        mis_s * 1e6 / 256.0
    );
    assert!(
        (nee_mean - mis_mean).abs() < 4.0 * nee_err.hypot(mis_err),
        "means differ: {nee_mean} ± {nee_err} vs {mis_mean} ± {mis_err}"
    );
    assert!(mis_var <= nee_var, "variance {mis_var} with MIS, {nee_var} without");
}

/// The backlit cloud: drawing a tenth of the continuations about the sun (the aureole)
/// gives the same mean as MIS of the disk alone, with less variance between seeds.
#[test]
fn aureole_sampling_agrees_with_sun_mis_in_mean_with_less_variance() {
    let (spp, seeds) = (64, 8);
    let (mis_mean, mis_err, mis_var, mis_max, _) = seed_statistics(&backlit(SunSampling::Mis), spp, seeds);
    let (aur_mean, aur_err, aur_var, aur_max, _) = seed_statistics(&backlit(SunSampling::Aureole), spp, seeds);
    eprintln!("MIS:     mean {mis_mean:.4} ± {mis_err:.4}, pixel variance {mis_var:.4e}, max {mis_max:.2}");
    eprintln!("aureole: mean {aur_mean:.4} ± {aur_err:.4}, pixel variance {aur_var:.4e}, max {aur_max:.2}");
    assert!(
        (mis_mean - aur_mean).abs() < 4.0 * mis_err.hypot(aur_err),
        "means differ: {mis_mean} ± {mis_err} vs {aur_mean} ± {aur_err}"
    );
    assert!(aur_var < mis_var, "variance {aur_var} with the aureole, {mis_var} without");
}

/// A dense cloud of the droplets' phase function lit from `toward_sun`, its forward peak exact
/// or truncated after the first scattering ([`Frame::truncate_forward_peak`]).
fn droplet_cloud(toward_sun: Vec3, truncated: bool) -> Frame {
    let mut f = Frame {
        sun_sampling: SunSampling::Aureole,
        ..frame(0.05, toward_sun, Sky::Black, PhaseFunction::hg_draine(20.0))
    };
    if truncated {
        f.truncate_forward_peak(FORWARD_PEAK_SHARE);
    }
    f
}

/// Lit from the side and from behind the camera (the camera far from the sun's direction), the
/// truncated forward peak gives the exact phase function's mean with several times less
/// variance between seeds. (At 2,048 spp: 0.02117 ± 0.00006 against 0.02150 ± 0.00017 from the
/// side, 0.02244 ± 0.00006 against 0.02252 ± 0.00004 from behind; variance 6 and 2.4 times
/// lower.)
#[test]
fn the_truncated_forward_peak_agrees_with_the_exact_one_away_from_the_sun() {
    let (spp, seeds) = (64, 8);
    for toward_sun in [Vec3::X, Vec3::new(0.3, 0.5, -1.0)] {
        let (exact_mean, exact_err, exact_var, exact_max, _) =
            seed_statistics(&droplet_cloud(toward_sun, false), spp, seeds);
        let (peak_mean, peak_err, peak_var, peak_max, _) =
            seed_statistics(&droplet_cloud(toward_sun, true), spp, seeds);
        eprintln!(
            "sun {toward_sun}: exact mean {exact_mean:.5} ± {exact_err:.5}, pixel variance {exact_var:.4e}, max {exact_max:.3}"
        );
        eprintln!(
            "sun {toward_sun}: truncated mean {peak_mean:.5} ± {peak_err:.5}, pixel variance {peak_var:.4e}, max {peak_max:.3}"
        );
        assert!(
            (exact_mean - peak_mean).abs() < 4.0 * exact_err.hypot(peak_err),
            "means differ: {exact_mean} ± {exact_err} exact, {peak_mean} ± {peak_err} truncated"
        );
        assert!(peak_var < 0.5 * exact_var, "variance {peak_var} truncated, {exact_var} exact");
    }
}

use glam::{DVec2, DVec3};

use crate::scene;

use super::*;

/// Distance along a ray (origin o, unit direction d) to the sphere of radius `radius` around the
/// planet centre: the nearest intersection ahead, or -1 if none; inside the sphere, the exit.
/// The textbook form, kept as an independent check of the `(r, mu)` forms of Bruneton 2017 that
/// the model uses (at `|o| = radius` exactly this one cannot tell a grazing exit from a hit).
fn ray_sphere(o: DVec3, d: DVec3, radius: f64) -> f64 {
    let b = o.dot(d);
    let c = o.dot(o) - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return -1.0;
    }
    let s = disc.sqrt();
    let (t0, t1) = (-b - s, -b + s);
    if t0 >= 0.0 {
        t0
    } else if t1 >= 0.0 {
        t1
    } else {
        -1.0
    }
}

fn model() -> AtmosphereModel {
    AtmosphereModel::new(&scene::Atmosphere::default(), &scene::Ground::default())
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * b.abs().max(1e-300), "{what}: {a} vs {b} (relative tolerance {tol})");
}

/// The value of WGSL `const NAME: type = value;` in common.wgsl, as its list of numbers.
fn wgsl_const(name: &str) -> Vec<f64> {
    let src = include_str!("../../../cumulus/src/atmosphere/common.wgsl");
    let prefix = format!("const {name}:");
    let line = src.lines().find(|l| l.starts_with(&prefix)).unwrap_or_else(|| panic!("common.wgsl has no {name}"));
    let code = line.split("//").next().unwrap();
    let value = code.split('=').nth(1).unwrap().trim().trim_end_matches(';');
    let inner = value.find('(').map_or(value, |open| &value[open + 1..value.rfind(')').unwrap()]);
    inner.split(',').map(|v| v.trim().trim_end_matches('u').parse().unwrap()).collect()
}

#[test]
fn constants_match_common_wgsl() {
    let sizes: [(&str, &[u32]); 5] = [
        ("TRANSMITTANCE_LUT_SIZE", &TRANSMITTANCE_LUT_SIZE),
        ("MULTISCATTERING_LUT_SIZE", &MULTISCATTERING_LUT_SIZE),
        ("IRRADIANCE_LUT_SIZE", &IRRADIANCE_LUT_SIZE),
        ("SKY_VIEW_LUT_SIZE", &SKY_VIEW_LUT_SIZE),
        ("AERIAL_PERSPECTIVE_SIZE", &AERIAL_PERSPECTIVE_SIZE),
    ];
    let steps = [
        ("TRANSMITTANCE_STEPS", TRANSMITTANCE_STEPS),
        ("MULTISCATTERING_STEPS", MULTISCATTERING_STEPS),
        ("MULTISCATTERING_ZENITH_BANDS", MULTISCATTERING_ZENITH_BANDS),
        ("MULTISCATTERING_AZIMUTHS", MULTISCATTERING_AZIMUTHS),
        ("SKY_VIEW_STEPS", SKY_VIEW_STEPS),
        ("IRRADIANCE_STEPS", IRRADIANCE_STEPS),
        ("IRRADIANCE_ZENITH_BANDS", IRRADIANCE_ZENITH_BANDS),
        ("IRRADIANCE_AZIMUTHS", IRRADIANCE_AZIMUTHS),
        ("AERIAL_PERSPECTIVE_STEPS_PER_SLICE", AERIAL_PERSPECTIVE_STEPS_PER_SLICE),
    ];
    for (name, size) in sizes {
        let rust: Vec<f64> = size.iter().map(|&n| f64::from(n)).collect();
        assert_eq!(wgsl_const(name), rust, "{name}");
    }
    for (name, n) in steps {
        assert_eq!(wgsl_const(name), vec![f64::from(n)], "{name}");
    }
    assert_eq!(wgsl_const("AERIAL_PERSPECTIVE_MAX_KM"), vec![AERIAL_PERSPECTIVE_MAX_KM]);
}

#[test]
fn parameters_are_in_kilometres() {
    let a = *model().params();
    assert_close(a.bottom_radius, 6360.0, 1e-9, "bottom radius");
    assert_close(a.top_radius, 6460.0, 1e-9, "top radius");
    assert_close(a.rayleigh_scattering.z, 33.1e-3, 1e-6, "rayleigh blue");
    assert_close(a.mie_extinction.x, 8.396e-3, 1e-6, "mie extinction = scattering + absorption");
    assert_close(a.ozone_center, 25.0, 1e-9, "ozone centre");
}

#[test]
fn texel_mapping_round_trips() {
    for n in [2, 8, 32, 256] {
        for x in [0.0, 0.1, 0.5, 0.99, 1.0] {
            assert_close(texel_to_unit(unit_to_texel(x, n), n), x, 1e-12, "texel round trip");
        }
    }
    assert_close(unit_to_texel(0.0, 64), 0.5 / 64.0, 1e-12, "first texel centre");
    assert_close(unit_to_texel(1.0, 64), 63.5 / 64.0, 1e-12, "last texel centre");
}

#[test]
fn lut_parameterisations_round_trip() {
    let m = model();
    let a = *m.params();
    for h in [0.0, 0.3, 1.0, 5.0, 20.0, 60.0, 99.9] {
        let r = a.bottom_radius + h;
        let mu_h = m.horizon_cosine(r);
        // Transmittance: from the horizon up (below it the mapping clamps).
        for f in [0.0, 1e-4, 0.01, 0.1, 0.5, 0.9, 1.0] {
            let mu = mu_h + f * (1.0 - mu_h);
            let (r2, mu2) = m.transmittance_params(m.transmittance_uv(r, mu));
            assert!((r2 - r).abs() < 1e-9, "transmittance r: {r2} vs {r}");
            assert!((mu2 - mu).abs() < 1e-9, "transmittance mu at h={h}: {mu2} vs {mu}");
        }
        for mu_s in [-1.0, -0.3, 0.0, 0.2, 0.9, 1.0] {
            let (r2, mu2) = m.multiscattering_params(m.multiscattering_uv(r, mu_s));
            assert!((r2 - r).abs() < 1e-9 && (mu2 - mu_s).abs() < 1e-12, "multiscattering ({r}, {mu_s})");
            let (r3, mu3) = m.irradiance_params(m.irradiance_uv(r, mu_s));
            assert!((r3 - r).abs() < 1e-9 && (mu3 - mu_s).abs() < 1e-12, "irradiance ({r}, {mu_s})");
        }
        // Sky view: above and below the horizon, any azimuth.
        for mu in [-1.0, -0.5, mu_h - 1e-3, mu_h + 1e-3, 0.3, 0.99] {
            for azimuth in [0.0, 0.1, 1.0, 3.0, PI] {
                let uv = m.sky_view_uv(r, mu, azimuth);
                let (mu2, az2) = m.sky_view_params(uv, r);
                assert!((mu2 - mu).abs() < 1e-9, "sky view mu at h={h}: {mu2} vs {mu}");
                assert!((az2 - azimuth).abs() < 1e-9, "sky view azimuth: {az2} vs {azimuth}");
            }
        }
    }
    // The horizon sits on the sky-view LUT's middle line and on the transmittance LUT's last
    // column.
    let r = a.bottom_radius + 1.0;
    // (acos near the horizon and the square root of the mapping leave ~1e-8.)
    assert_close(m.sky_view_uv(r, m.horizon_cosine(r), 0.0).y, 0.5, 1e-6, "sky-view horizon");
    let last = 1.0 - 0.5 / f64::from(TRANSMITTANCE_LUT_SIZE[0]);
    assert_close(m.transmittance_uv(r, m.horizon_cosine(r)).x, last, 1e-9, "transmittance horizon");
    assert_close(m.transmittance_uv(r, 1.0).x, 0.5 / f64::from(TRANSMITTANCE_LUT_SIZE[0]), 1e-9, "zenith");
}

#[test]
fn ray_sphere_distances() {
    let up = DVec3::Y;
    // From inside: the exit.
    assert_close(ray_sphere(DVec3::new(0.0, 6360.0, 0.0), up, 6460.0), 100.0, 1e-12, "inside, up");
    assert_close(ray_sphere(DVec3::new(0.0, 6360.0, 0.0), -up, 6460.0), 12820.0, 1e-12, "inside, down");
    // From outside: the nearest hit ahead, or none.
    assert_close(ray_sphere(DVec3::new(0.0, 7000.0, 0.0), -up, 6460.0), 540.0, 1e-12, "outside, toward");
    assert_eq!(ray_sphere(DVec3::new(0.0, 7000.0, 0.0), up, 6460.0), -1.0, "outside, away");
    assert_eq!(ray_sphere(DVec3::new(0.0, 7000.0, 0.0), DVec3::X, 6460.0), -1.0, "outside, miss");
    // A tangent-ish chord: the horizontal ray from the ground to the top.
    let t = ray_sphere(DVec3::new(0.0, 6360.0, 0.0), DVec3::X, 6460.0);
    assert_close(t, (6460.0f64.powi(2) - 6360.0f64.powi(2)).sqrt(), 1e-12, "horizontal chord");
    // The stable forms agree where ray_sphere is well conditioned.
    let m = model();
    let (o, d) = (DVec3::new(0.0, 6361.0, 0.0), local_direction(-0.3, 0.7));
    let (t_ground, hits) = m.distance_to_boundary(o, d);
    assert!(hits);
    assert_close(t_ground, ray_sphere(o, d, 6360.0), 1e-9, "ground distance");
    let d_up = local_direction(0.3, 0.7);
    assert_close(m.distance_to_boundary(o, d_up).0, ray_sphere(o, d_up, 6460.0), 1e-9, "top distance");
}

/// Integral over the sphere of a phase function of cos(theta), midpoint rule in cos(theta).
fn sphere_integral(p: impl Fn(f64) -> f64) -> f64 {
    let n = 200_000;
    (0..n).map(|i| p(-1.0 + (f64::from(i) + 0.5) * 2.0 / f64::from(n))).sum::<f64>() * 2.0 / f64::from(n) * 2.0 * PI
}

#[test]
fn phase_functions_are_normalised() {
    assert_close(sphere_integral(rayleigh_phase), 1.0, 1e-9, "rayleigh");
    for g in [0.0, 0.3, 0.8, -0.5] {
        assert_close(sphere_integral(|c| mie_phase(c, g)), 1.0, 1e-6, &format!("cornette-shanks g={g}"));
    }
    // Cornette-Shanks with g = 0 is the Rayleigh phase function.
    assert_close(mie_phase(0.4, 0.0), rayleigh_phase(0.4), 1e-12, "g = 0");
}

/// Vertical optical depth from altitude h0 to the top, in closed form: for a vertical ray the
/// distance is the altitude, so the spherical ray is the flat-earth one. Exponential layers
/// give beta * H * (exp(-h0/H) - exp(-top/H)); the ozone tent is integrated piecewise.
fn vertical_optical_depth(a: &AtmosphereParams, h0: f64) -> DVec3 {
    let top = a.top_radius - a.bottom_radius;
    let exponential = |h: f64| h * ((-h0 / h).exp() - (-top / h).exp());
    // Integral of the tent max(0, 1 - |x - c| / w) from x = h0 to x = top (top beyond c + w).
    let (c, w) = (a.ozone_center, a.ozone_half_width);
    let tent_above = |x: f64| -> f64 {
        let x = x.clamp(c - w, c + w);
        if x <= c { w - (x - (c - w)).powi(2) / (2.0 * w) } else { (c + w - x).powi(2) / (2.0 * w) }
    };
    a.rayleigh_scattering * exponential(a.rayleigh_scale_height)
        + a.mie_extinction * exponential(a.mie_scale_height)
        + a.ozone_absorption * tent_above(h0)
}

#[test]
fn vertical_transmittance_matches_closed_form() {
    let m = model();
    let a = *m.params();
    for h0 in [0.0, 1.0, 12.0, 30.0, 60.0] {
        let expected = (-vertical_optical_depth(&a, h0)).exp();
        let got = m.transmittance_to_top(a.bottom_radius + h0, 1.0);
        for i in 0..3 {
            assert_close(got[i], expected[i], 1e-6, &format!("vertical transmittance from {h0} km, channel {i}"));
        }
        // Straight up, the segment to the top is the same integral.
        let p0 = DVec3::new(0.0, a.bottom_radius + h0, 0.0);
        let between = m.transmittance_between(p0, DVec3::new(0.0, a.top_radius, 0.0));
        assert_close(between.z, expected.z, 1e-6, "transmittance_between, vertical");
    }
}

#[test]
fn grazing_optical_depth_is_converged() {
    let m = model();
    let a = *m.params();
    // The horizon ray from the ground (the longest, densest one) and one just above it.
    for (h, mu) in [(0.0, 0.0), (0.0, 0.01), (5.0, m.horizon_cosine(a.bottom_radius + 5.0))] {
        let r = a.bottom_radius + h;
        let fine = m.optical_depth_to_top(r, mu, 4 * REFERENCE_OPTICAL_DEPTH_STEPS);
        let reference = m.optical_depth_to_top(r, mu, REFERENCE_OPTICAL_DEPTH_STEPS);
        assert!((fine - reference).abs().max_element() < 1e-6, "optical depth ({h} km, {mu}): {reference} vs {fine}");
    }
}

#[test]
fn optical_depth_table_matches_direct_integration() {
    let m = model();
    let a = *m.params();
    let mut worst: f64 = 0.0;
    // Between the table's texels (at odd fractions of the axes), from the horizon up.
    for i in 0..40 {
        let h = 100.0 * (f64::from(i) + 0.37) / 40.0;
        let r = a.bottom_radius + h;
        let mu_h = m.horizon_cosine(r);
        for j in 0..40 {
            let f = ((f64::from(j) + 0.61) / 40.0).powi(3);
            let mu = mu_h + f * (1.0 - mu_h);
            let direct = m.transmittance_to_top(r, mu);
            let table = m.tabulated_transmittance_to_top(r, mu);
            worst = worst.max((table - direct).abs().max_element());
        }
    }
    eprintln!("optical-depth table: worst transmittance error {worst:.2e}");
    assert!(worst < 1e-3, "optical-depth table error {worst}");
}

#[test]
fn planet_shadow_follows_the_horizon() {
    let m = model();
    let p = DVec3::new(0.0, 6370.0, 0.0);
    let mu_h = m.horizon_cosine(6370.0);
    assert_eq!(m.planet_shadow(p, local_direction(mu_h + 1e-6, 0.0)), 1.0);
    assert_eq!(m.planet_shadow(p, local_direction(mu_h - 1e-6, 0.0)), 0.0);
    // On the ground the horizon is the horizontal.
    let g = DVec3::new(0.0, 6360.0, 0.0);
    assert_eq!(m.planet_shadow(g, local_direction(1e-9, 0.0)), 1.0);
    assert_eq!(m.planet_shadow(g, local_direction(-1e-9, 0.0)), 0.0);
}

#[test]
fn table_samples_like_a_linear_texture() {
    let t = Table { size: [2, 2], texels: vec![DVec3::ZERO, DVec3::ONE, DVec3::splat(2.0), DVec3::splat(3.0)] };
    assert_eq!(t.sample(DVec2::new(0.25, 0.25)), DVec3::ZERO, "texel centre");
    assert_eq!(t.sample(DVec2::new(0.5, 0.25)), DVec3::splat(0.5), "between centres");
    assert_eq!(t.sample(DVec2::new(0.0, 1.0)), DVec3::splat(2.0), "clamped to the edge");
    assert_eq!(t.sample(DVec2::new(0.5, 0.5)), DVec3::splat(1.5), "centre of four");
}

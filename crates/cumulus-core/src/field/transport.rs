//! Light between particles: what reaches a particle of the field after scattering in other
//! particles, from the optical depths of the other particles along the sun's ray through it
//! (light occlusion measures both halves of that ray). `light/particle_light.wgsl` in the
//! renderer is the GPU twin; `docs/lighting.md` gives the derivation and the measurements.
//!
//! The per-particle LUTs hold the light a particle scatters of a beam that reaches it, single
//! and multiple scattering inside that particle alone. Inside a cloud most of the light has
//! scattered in neighbours first and arrives from every side, including from below: a particle
//! on top of a thick cloud is lit by the sun *and* by the light the cloud under it reflects. The
//! model takes the column of cloud along the sun's ray through the particle as a conservative,
//! horizontally infinite slab and uses the two-stream (Eddington) solution for it:
//!
//! - the scaled optical depths `s = (1 − g) τ` (similarity / delta-Eddington scaling, `g` the
//!   phase function's mean cosine) carry the diffusion;
//! - in a conservative slab of scaled depth `S` lit by a flux `F` at its top, the mean radiance
//!   at scaled depth `s_a` (with `s_b = S − s_a` below) is
//!   `J = (F / π) (s_b + 2/3) / (S + 4/3)` (Eddington, with Marshak boundary conditions:
//!   the net flux `F / (1 + ¾ S)` is constant and `J` falls linearly with depth);
//! - the beam that reaches a particle and feeds its LUT terms is the sun attenuated with the
//!   forward-peak fraction `f` of the phase function taken out of the extinction
//!   (delta-Eddington, `f = g²`): light scattered by a few degrees in the droplets' diffraction
//!   peak still arrives as sunlight;
//! - sunlight enters the column as a beam, so the slab's diffuse `J` is that of a collimated
//!   beam decaying as `e^{−s}` ([`slab_mean_radiance_collimated`]: half the diffuse-light form's
//!   at a thick slab's top, 5/4 of it deep inside), and the diffuse-light form for what far
//!   cloud toward the sun lets through scattered;
//! - the environment's diffuse radiance at a point of the particle is the slab's `J` there less
//!   what the particle's own LUT already holds (its own slab `J`, lit by that beam), so an
//!   isolated particle is exactly the LUTs and nothing is counted twice;
//! - sky light from above and light reflected by the ground from below diffuse through the same
//!   column, turned vertical (`τ_v = τ μ₀` for a slab under a sun of elevation sine `μ₀`);
//! - diffused light is exchanged with *nearby* cloud: the column's depths are weighted by
//!   `1 / (1 + (t / L)²)` along the ray (`L` three quarters of the layer's thickness,
//!   `occlusion::nearness_length`), since a cloud kilometres away along the ray fills little
//!   of the particle's sky and light escapes through the layer's top and base long before;
//!   farther cloud toward the sun only screens the near column, which its slab transmittance
//!   then lights.

/// Optical depths of the other particles along the sun's ray through a particle, and the
/// particle's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    /// Toward the sun, from where sunlight enters the particle: what dims its sunlight.
    pub above: f32,
    /// The same weighted by nearness ([`super::occlusion::near_chord`]): the cloud above the
    /// particle that it exchanges diffused light with.
    pub above_near: f32,
    /// Away from the sun, from where it leaves the particle, weighted by nearness: the cloud
    /// below it that reflects light back.
    pub below_near: f32,
    /// The particle's own optical diameter (its homogeneous stand-in's).
    pub own: f32,
}

impl Column {
    /// A particle alone: nothing around it.
    #[must_use]
    pub fn alone(own: f32) -> Self {
        Self { above: 0.0, above_near: 0.0, below_near: 0.0, own }
    }
}

/// What lights one particle, per unit of the light it stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleLight {
    /// Transmittance of the sun's beam to the particle, which its LUT terms (single and multiple
    /// scattering) scale.
    pub beam: f32,
    /// Diffuse radiance from the sun's light scattered in other particles, per unit sun
    /// illuminance (1/sr).
    pub sun_diffuse: f32,
    /// The first moment of that light along the sun's rays, `I₁` of `I(ω) = I₀ + (ω · ŝ) I₁`
    /// (`ŝ` the direction the sunlight travels), per unit sun illuminance (1/sr): negative where
    /// the column sends more of it back toward the sun than on (a sunlit face reflecting).
    pub sun_flux: f32,
    /// Mean radiance of sky light at the particle, per unit horizontal sky irradiance (1/sr).
    pub sky: f32,
    /// Mean radiance of light from the ground at the particle, per unit of the ground's
    /// upward exitance (1/sr).
    pub ground: f32,
}

/// Parameters of the phase function and the sun that the model needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransportParams {
    /// Mean cosine `g` of the phase function.
    pub mean_cosine: f32,
    /// Fraction `f` of scattering into the forward peak, counted as unscattered (`g²`).
    pub forward_fraction: f32,
    /// Sine of the sun's elevation at the particle (clamped away from 0 where used).
    pub sun_sine: f32,
}

impl TransportParams {
    /// The delta-Eddington choice `f = g²` for a phase function of mean cosine `g`.
    #[must_use]
    pub fn new(mean_cosine: f32, sun_sine: f32) -> Self {
        Self { mean_cosine, forward_fraction: mean_cosine * mean_cosine, sun_sine }
    }
}

/// Mean radiance at scaled depth `s_above` of a conservative slab with `s_below` beneath, per
/// unit flux incident on its top, times π: `(s_b + 2/3) / (s_a + s_b + 4/3)`. It is 1 at the top
/// of a semi-infinite slab (a white Lambertian surface), ½ in an empty one, and falls to
/// `(2/3) / (S + 4/3)` at the bottom, the transmitted radiance.
#[must_use]
pub fn slab_mean_radiance(s_above: f32, s_below: f32) -> f32 {
    (s_below + 2.0 / 3.0) / (s_above + s_below + 4.0 / 3.0)
}

/// [`slab_mean_radiance`] for a collimated beam of flux `F` along the slab's axis instead of
/// diffuse light, the beam decaying as `e^{−s}` in the scaled depth (the similarity scaling's
/// isotropic equivalent): the diffuse part of the mean radiance (the beam itself not counted),
/// per unit flux, times π. With `I = I₀ + μ I₁`, `dI₁/ds = (3F/4π) e^{−s}`, `dI₀/ds = −I₁` and
/// Marshak's conditions (no diffuse light entering at the top or the bottom):
/// `(5 − (5 − e^{−S}) (s_a + 2/3) / (S + 4/3) − 3 e^{−s_a}) / 4`. It is 0 in an empty slab, ½
/// at the top of a thick one (where the diffuse-light form gives 1: light entering as a beam
/// has not yet scattered back out), and `5/4` of the diffuse-light form deep inside.
#[must_use]
pub fn slab_mean_radiance_collimated(s_above: f32, s_below: f32) -> f32 {
    let s = s_above + s_below;
    0.25 * (5.0 - (5.0 - (-s).exp()) * (s_above + 2.0 / 3.0) / (s + 4.0 / 3.0) - 3.0 * (-s_above).exp())
}

/// The first moment `I₁` of [`slab_mean_radiance`]'s radiance field (`I = I₀ + μ I₁`, `μ` the
/// cosine from the slab's axis into it), per unit incident flux, times π: `1 / (S + 4/3)`,
/// constant through the slab (its net flux `(4π/3) I₁` is the slab's transmitted flux).
#[must_use]
pub fn slab_first_moment(s_above: f32, s_below: f32) -> f32 {
    1.0 / (s_above + s_below + 4.0 / 3.0)
}

/// The first moment `I₁ = −dI₀/ds` of [`slab_mean_radiance_collimated`]'s diffuse field, per
/// unit flux, times π: `((5 − e^{−S}) / (S + 4/3) − 3 e^{−s_a}) / 4`. At the top of a thick slab
/// it is `−3/4`: the diffuse light there flows back out toward the beam's source, and the
/// radiance it sends back along the beam is `I₀ − I₁`, two and a half times the mean.
#[must_use]
pub fn slab_first_moment_collimated(s_above: f32, s_below: f32) -> f32 {
    let s = s_above + s_below;
    0.25 * ((5.0 - (-s).exp()) / (s + 4.0 / 3.0) - 3.0 * (-s_above).exp())
}

/// The diffuse radiance of the sun's light from other particles travelling along `mu`, the
/// cosine between the direction it travels and the sunlight's (`−1`: straight back toward the
/// sun), toward an eye at vertical cosine `up` from the particle (1: straight above it): the
/// mean plus the first moment where the light flows back toward the sun, the direction is on
/// the sun's side and the eye above, `I₀ + max(−μ, 0) max(up, 0) max(−I₁, 0)`. That half of the
/// moment is the light a sunlit face reflects, which the column along the sun's ray gets right;
/// the other half, the light flowing on along the rays, leaves a finite cloud through its sides
/// and base as much as along the rays, and is left out. A layer's sunlit faces are its clouds'
/// tops: an eye sees them in proportion to their area projected toward it, the sine of its
/// elevation above the particle, and none of them from below, where it looks at bases and
/// lower flanks (docs/lighting.md, "The reflected light seen through the tops").
#[must_use]
pub fn sun_diffuse_toward(light: &ParticleLight, mu: f32, up: f32) -> f32 {
    light.sun_diffuse + (-mu).max(0.0) * up.max(0.0) * (-light.sun_flux).max(0.0)
}

/// Total (direct + diffuse) transmittance of a conservative slab of scaled vertical optical
/// depth `s` for a collimated beam at incidence cosine `mu` (Eddington):
/// `((2/3 + μ) + (2/3 − μ) e^{−s/μ}) / (4/3 + s)`; 1 at `s = 0`.
#[must_use]
pub fn slab_transmittance(s: f32, mu: f32) -> f32 {
    let mu = mu.max(0.02);
    ((2.0 / 3.0 + mu) + (2.0 / 3.0 - mu) * (-s / mu).exp()) / (4.0 / 3.0 + s)
}

/// Lowest sun elevation sine the vertical column uses: below it the slab's vertical depth would
/// vanish with the sun's.
pub const MIN_SUN_SINE: f32 = 0.1;

/// The light that reaches a particle through `column` (see the module docs), at `along`: where
/// in the particle along the sun's ray, from −1 at its side away from the sun to +1 at its
/// sunward side (0 at its centre). The particle's own depth splits there between the column
/// above and the column below, so the diffuse light of a stack of particles runs on from one
/// particle to the next (the top of the lower one sees what the bottom of the upper one sees)
/// instead of stepping at each particle's outline.
#[must_use]
pub fn particle_light(column: Column, params: TransportParams, along: f32) -> ParticleLight {
    let k = 1.0 - params.mean_cosine;
    let beam = (-(1.0 - params.forward_fraction) * column.above).exp();
    // The near column, scaled, measured to the point `along`; farther cloud toward the sun
    // screens it, and what that lets through (direct or diffuse) lights it.
    let own_above = 0.5 * k * column.own * (1.0 - along);
    let own_below = 0.5 * k * column.own * (1.0 + along);
    let far = k * (column.above - column.above_near).max(0.0);
    // Sunlight reaches the near column collimated where the far cloud lets it through
    // unscattered, diffuse for the rest of what it transmits: of that, the share
    // `far_diffuse_share` gives.
    let collimated = (-far).exp();
    let diffused = (slab_transmittance(far, 1.0) - collimated) * far_diffuse_share(params.sun_sine);
    let (s_above, s_below) = (k * column.above_near + own_above, k * column.below_near + own_below);
    let environment =
        collimated * slab_mean_radiance_collimated(s_above, s_below) + diffused * slab_mean_radiance(s_above, s_below);
    let own = slab_mean_radiance_collimated(own_above, own_below);
    let sun_diffuse = (environment - beam * own).max(0.0) / std::f32::consts::PI;
    // Its first moment, the same way (the particle's own share out).
    let sun_flux = (collimated * slab_first_moment_collimated(s_above, s_below)
        + diffused * slab_first_moment(s_above, s_below)
        - beam * slab_first_moment_collimated(own_above, own_below))
        / std::f32::consts::PI;
    // The same column turned vertical, for the sky above and the ground below.
    let mu = params.sun_sine.max(MIN_SUN_SINE);
    let (up, down) = (k * column.above_near * mu + own_above, k * column.below_near * mu + own_below);
    let sky = slab_mean_radiance(up, down) / std::f32::consts::PI;
    let ground = slab_mean_radiance(down, up) / std::f32::consts::PI;
    ParticleLight { beam, sun_diffuse, sun_flux, sky, ground }
}

/// The share of the diffused sunlight that cloud far along the sun's ray lets through which
/// reaches what lies under it (the near cloud of a particle, the ground): `min(1, 2 sin e)` of
/// the sun's elevation `e`. Diffused light spreads about the sun's direction and leaves the
/// layer through its top and base within about twice its thickness (a constant of order one;
/// 2 measured better than 1, docs/lighting.md), while the sun's ray crosses `1 / sin e` times
/// that thickness in it: above 30° of elevation the far cloud lies over what it lights and all
/// of its light comes down; under a sun a few degrees high it lies kilometres away across the
/// clouds' gaps, and a slab along the ray would hand its light on as if the gaps were cloud
/// (the sunset's clouds 1.44 times the path tracer's and orange, its ground 1.28 times).
#[must_use]
pub fn far_diffuse_share(sun_sine: f32) -> f32 {
    (2.0 * sun_sine).clamp(0.0, 1.0)
}

/// Irradiance on the ground under a column of cloud of optical depth `tau` along the sun, per
/// unit sun illuminance and per unit sky irradiance: (sun, sky). The sun term is the slab's total
/// transmittance times the sun's elevation sine; the direct part of it (`e^{−τ} μ₀`) is what
/// casts sharp shadows, the rest arrives diffuse. Sky light diffuses through the column turned
/// vertical.
#[must_use]
pub fn ground_irradiance(tau: f32, mean_cosine: f32, sun_sine: f32) -> [f32; 2] {
    let k = 1.0 - mean_cosine;
    let mu = sun_sine.max(MIN_SUN_SINE);
    let s_vertical = k * tau * mu;
    let sun = slab_transmittance(s_vertical, mu).max((-tau).exp()) * sun_sine.max(0.0);
    let sky = 1.0 / (1.0 + 0.75 * s_vertical);
    [sun, sky]
}

/// The factor by which light bouncing between the ground and the cloud bases above it raises
/// the ground's irradiance: the ground (albedo `albedo`) sends up `albedo E`, the clouds above
/// reflect `reflectance` of that back down (for a conservative slab lit diffusely from below,
/// one less its diffuse transmittance `1 / (1 + ¾ s)`), and so on: `1 / (1 − albedo ·
/// reflectance)`, the sum of the bounces.
#[must_use]
pub fn ground_bounce(albedo: f32, reflectance: f32) -> f32 {
    1.0 / (1.0 - (albedo * reflectance).clamp(0.0, 0.99))
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f32 = 0.85;

    #[test]
    fn an_isolated_particle_is_its_luts() {
        for own in [0.0, 1.0, 10.0, 100.0] {
            for along in [-1.0, -0.3, 0.0, 0.5, 1.0] {
                let light = particle_light(Column::alone(own), TransportParams::new(G, 0.6), along);
                assert_eq!(light.beam, 1.0);
                assert!(light.sun_diffuse.abs() < 1e-6, "own {own} at {along}: {light:?}");
            }
        }
    }

    #[test]
    fn cloud_below_brightens_and_cloud_above_darkens() {
        let p = TransportParams::new(G, 0.6);
        let alone = particle_light(Column::alone(5.0), p, 0.0);
        let on_top = particle_light(Column { below_near: 50.0, ..Column::alone(5.0) }, p, 0.0);
        let under = particle_light(Column { above: 50.0, above_near: 50.0, ..Column::alone(5.0) }, p, 0.0);
        assert!(on_top.sun_diffuse > 0.1 / std::f32::consts::PI, "{on_top:?}");
        assert!(on_top.sky > alone.sky && under.sky < alone.sky);
        assert!(under.beam < 1e-5 && under.sun_diffuse < on_top.sun_diffuse);
        // Deep under a thick cloud the diffuse light is the transmitted radiance, ~1/S: 5/4 of
        // what diffuse light on the slab's top would leave there.
        let deep = particle_light(Column { above: 500.0, above_near: 500.0, ..Column::alone(5.0) }, p, 0.0);
        let s = (1.0 - G) * 505.0;
        assert!(
            (deep.sun_diffuse * std::f32::consts::PI * (s + 4.0 / 3.0) - 1.25 * (2.0 / 3.0 + 0.375)).abs() < 0.05,
            "{deep:?}"
        );
        // The same cloud far toward the sun only screens the particle: its diffuse transmittance
        // lights the particle's own (empty) surroundings, and the sky above it stays open.
        let screened = particle_light(Column { above: 500.0, ..Column::alone(5.0) }, p, 0.0);
        assert!(screened.sun_diffuse < 0.05 && screened.sky > under.sky, "{screened:?}");
    }

    #[test]
    fn a_far_cloud_under_a_low_sun_hands_on_less_diffused_light() {
        // Cloud far along the sun's ray (its depth beyond the near window) and a little near it.
        let far = Column { above: 60.0, above_near: 2.0, ..Column::alone(5.0) };
        let high = particle_light(far, TransportParams::new(G, 1.0), 0.0);
        let low = particle_light(far, TransportParams::new(G, 0.05), 0.0);
        assert!(low.sun_diffuse < 0.2 * high.sun_diffuse, "{low:?} against {high:?}");
        assert!(low.sun_diffuse > 0.0);
        // Above 30° of elevation all of it comes down.
        let thirty = particle_light(far, TransportParams::new(G, 0.5), 0.0);
        assert!((thirty.sun_diffuse - high.sun_diffuse).abs() < 1e-6, "{thirty:?} against {high:?}");
        // Without far cloud the sun's elevation changes nothing along the ray.
        let near = Column { above: 2.0, above_near: 2.0, ..Column::alone(5.0) };
        let (high, low) = (
            particle_light(near, TransportParams::new(G, 1.0), 0.0),
            particle_light(near, TransportParams::new(G, 0.05), 0.0),
        );
        assert!((high.sun_diffuse - low.sun_diffuse).abs() < 1e-6, "{low:?} against {high:?}");
    }

    #[test]
    fn a_stack_of_two_particles_meets_in_the_same_light() {
        // The sun straight up; the upper particle's side away from the sun touches the lower
        // one's sunward side: both points have the same cloud above and below them.
        let p = TransportParams::new(G, 1.0);
        let (upper_own, lower_own) = (6.0, 10.0);
        let upper = Column { below_near: lower_own, ..Column::alone(upper_own) };
        let lower = Column { above: upper_own, above_near: upper_own, ..Column::alone(lower_own) };
        let (k, pi) = (1.0 - G, std::f32::consts::PI);
        // The light at each point with the particle's own scattering of its beam added back: the
        // whole slab's mean radiance there.
        let total = |light: ParticleLight, own_above: f32, own_below: f32| {
            light.sun_diffuse * pi + light.beam * slab_mean_radiance_collimated(k * own_above, k * own_below)
        };
        let top = particle_light(upper, p, -1.0);
        let bottom = particle_light(lower, p, 1.0);
        let (a, b) = (total(top, upper_own, 0.0), total(bottom, 0.0, lower_own));
        let slab = slab_mean_radiance_collimated(k * upper_own, k * lower_own);
        assert!((a - slab).abs() < 1e-5, "upper particle's far side {a}, slab {slab}");
        assert!((b - slab).abs() < 1e-5, "lower particle's sunward side {b}, slab {slab}");
        assert!((top.sky - bottom.sky).abs() < 1e-6 && (top.ground - bottom.ground).abs() < 1e-6);
        // Through one particle the diffuse light falls from its sunward side to its far side.
        let column = Column { above: 20.0, above_near: 20.0, below_near: 30.0, own: 8.0 };
        let (sunward, far) = (particle_light(column, p, 1.0), particle_light(column, p, -1.0));
        assert!(sunward.sun_diffuse > far.sun_diffuse && sunward.sky > far.sky && sunward.ground < far.ground);
    }

    #[test]
    fn a_collimated_beam_diffuses_into_the_slab() {
        // Empty slab: nothing scattered. Thick slab: half the diffuse form at the top, 5/4 of it
        // deep inside, and no diffuse light entering at the top (Marshak: I0 + 2/3 I1 = 0).
        assert!(slab_mean_radiance_collimated(0.0, 0.0).abs() < 1e-6);
        assert!((slab_mean_radiance_collimated(0.0, 1e4) - 0.5).abs() < 1e-3);
        let (s_a, s_b) = (30.0, 40.0);
        let ratio = slab_mean_radiance_collimated(s_a, s_b) / slab_mean_radiance(s_a, s_b);
        assert!((ratio - 1.25).abs() < 1e-3, "{ratio}");
        // The closed form solves the two-stream equations (dI0/ds = -I1, checked by a central
        // difference, with dI1/ds = 3 e^-s in I1's form) under both boundary conditions.
        let s_total = 3.0f32;
        for s_a in [0.0, 0.5, 1.5, 3.0] {
            let m = slab_mean_radiance_collimated(s_a, s_total - s_a);
            // Per unit F/4π: I0 = 5 − C (s + 2/3) − 3 e^-s, I1 = C − 3 e^-s.
            let c = (5.0 - (-s_total).exp()) / (s_total + 4.0 / 3.0);
            let i1 = |s: f32| c - 3.0 * (-s).exp();
            let i0 = |s: f32| 5.0 - c * (s + 2.0 / 3.0) - 3.0 * (-s).exp();
            assert!((m - 0.25 * i0(s_a)).abs() < 1e-5);
            assert!((i0(0.0) + 2.0 / 3.0 * i1(0.0)).abs() < 1e-5);
            assert!((i0(s_total) - 2.0 / 3.0 * i1(s_total)).abs() < 1e-5);
            let h = 1e-2;
            let slope = (i0(s_a + h) - i0(s_a - h)) / (2.0 * h);
            assert!((slope + i1(s_a)).abs() < 1e-2, "dI0/ds {slope}, -I1 {}", -i1(s_a));
            // Its first moment is that I1, and the diffuse-light form's is minus its slope.
            assert!((slab_first_moment_collimated(s_a, s_total - s_a) - 0.25 * i1(s_a)).abs() < 1e-5);
            let diffuse_slope = (slab_mean_radiance(s_a + h, s_total - s_a - h)
                - slab_mean_radiance(s_a - h, s_total - s_a + h))
                / (2.0 * h);
            assert!((slab_first_moment(s_a, s_total - s_a) + diffuse_slope).abs() < 1e-4);
        }
        // At a thick slab's top the diffuse light flows back out: I1 = −3/4, I0 = 1/2.
        assert!((slab_first_moment_collimated(0.0, 1e4) + 0.75).abs() < 1e-3);
    }

    #[test]
    fn a_sunlit_face_seen_from_the_sun_sends_back_more_than_the_mean() {
        let p = TransportParams::new(G, 0.6);
        // Alone: no light of other particles, no moment.
        let alone = particle_light(Column::alone(5.0), p, 1.0);
        assert!(alone.sun_flux.abs() < 1e-6 && sun_diffuse_toward(&alone, -1.0, 1.0).abs() < 1e-6, "{alone:?}");
        // On top of a thick cloud, at its sunward side: the cloud below reflects the light back
        // toward the sun.
        let on_top = particle_light(Column { below_near: 200.0, ..Column::alone(5.0) }, p, 1.0);
        assert!(on_top.sun_flux < 0.0, "{on_top:?}");
        let back = sun_diffuse_toward(&on_top, -1.0, 1.0);
        assert!((back - (on_top.sun_diffuse - on_top.sun_flux)).abs() < 1e-6 && back > 1.5 * on_top.sun_diffuse);
        // From above at 30 degrees of elevation, the tops' projected area: half the moment.
        let low = sun_diffuse_toward(&on_top, -1.0, 0.5);
        assert!((low - (on_top.sun_diffuse - 0.5 * on_top.sun_flux)).abs() < 1e-6);
        // Seen across the rays, from the far side or from below: the mean.
        assert_eq!(sun_diffuse_toward(&on_top, 0.0, 1.0), on_top.sun_diffuse);
        assert_eq!(sun_diffuse_toward(&on_top, 0.7, 1.0), on_top.sun_diffuse);
        assert_eq!(sun_diffuse_toward(&on_top, -1.0, -0.3), on_top.sun_diffuse);
        // Deep under a thick cloud the light flows on along the rays: the mean from either side.
        let under = particle_light(Column { above: 500.0, above_near: 500.0, ..Column::alone(5.0) }, p, 0.0);
        assert!(under.sun_flux > 0.0 && sun_diffuse_toward(&under, -1.0, 1.0) == under.sun_diffuse, "{under:?}");
    }

    #[test]
    fn light_bounces_between_the_ground_and_the_cloud_bases() {
        // Clear sky: nothing comes back; black ground: nothing goes up.
        assert_eq!(ground_bounce(0.3, 0.0), 1.0);
        assert_eq!(ground_bounce(0.0, 0.9), 1.0);
        // The closed form is the sum of the bounces.
        let (a, r) = (0.3f32, 0.8f32);
        let series: f32 = (0..60).map(|n| (a * r).powi(n)).sum();
        assert!((ground_bounce(a, r) - series).abs() < 1e-5);
        // Under a thick cloud layer (scaled depth 15) the reflectance is the slab's, one less its
        // transmittance 1 / (1 + 11.25): a ground of albedo 0.3 gets 38 % more light.
        let [_, sky] = ground_irradiance(100.0, G, 1.0);
        let bounce = ground_bounce(0.3, 1.0 - sky);
        assert!((bounce - 1.0 / (1.0 - 0.3 * 11.25 / 12.25)).abs() < 1e-4, "{bounce}");
    }

    #[test]
    fn slab_limits() {
        assert!((slab_transmittance(0.0, 0.5) - 1.0).abs() < 1e-6);
        assert!((slab_mean_radiance(0.0, 1e6) - 1.0).abs() < 1e-5);
        assert!((slab_mean_radiance(0.0, 0.0) - 0.5).abs() < 1e-6);
        // A thick slab transmits ~ (2/3 + μ) / S.
        let t = slab_transmittance(100.0, 1.0);
        assert!((t * 101.333 - 5.0 / 3.0).abs() < 1e-3, "{t}");
        let [sun, sky] = ground_irradiance(0.0, G, 0.7);
        assert!((sun - 0.7).abs() < 1e-6 && (sky - 1.0).abs() < 1e-6);
        let [sun, sky] = ground_irradiance(60.0, G, 0.7);
        assert!(sun > 0.1 && sun < 0.5 && sky > 0.1 && sky < 0.5, "{sun} {sky}");
    }
}

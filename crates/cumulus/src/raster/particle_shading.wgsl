// Particle shading pass: once a frame, per visible particle, the light that reaches it (the
// sun's beam through the cloud toward the sun, and the diffuse light of other particles, the sky
// and the ground: field::transport, light/particle_light.wgsl) and the light its LUTs send toward
// the eye, for the tile pass to read.
// Every tile whose list holds a particle shades its pixels with the same values; computed there,
// they were computed once per tile and particle (8 tiles a particle on average in the default
// view, and on small targets, where tiles have few pixels, more time than the pixels took).

#import bindings
#import functions
#import raster_common
#import particle_light
#import raster_luts
#import shared_light
#import ground_light

@group(1) @binding(0) var<uniform> raster: RasterUniform;
@group(1) @binding(1) var<storage, read> particles: array<Particle>;
@group(1) @binding(2) var<storage, read> field_args: array<u32, 4>;
@group(1) @binding(24) var<storage, read_write> shading: array<ParticleShading>;
// The particles' diffused sunlight and beam splatted into a camera-centred grid (weight times
// light, weight, weight times beam: fixed point, three words a cell, shared_light.wgsl): the
// first two dispatches write it (STEP), the third reads it back at each particle's two ends
// for the particle's own light, and the tile pass reads it (as shared_light_resolve.wgsl's
// volume) where each pixel sees the particle, so that particles at one place share one light
// instead of each its own column's, and no particle's outline is a step in it
// (docs/lighting.md, "Light shared between neighbours"). Particles outside the grid keep
// their own.
@group(1) @binding(25) var<storage, read_write> smooth_grid: array<atomic<u32>>;
// The scattering LUTs (the tile pass's, read here once per particle).
@group(1) @binding(13) var scattering_lut: texture_3d<f32>;
@group(1) @binding(14) var scattering_sampler: sampler;
// The light view and its optical-depth map (light/): the ground a particle sees under it.
@group(1) @binding(15) var<uniform> light: LightUniform;
@group(1) @binding(16) var<storage, read> light_bounds: array<u32, 8>;
@group(1) @binding(29) var shadow_map: texture_2d<f32>;

// The pass's three dispatches, in order (Rasterizer::record): the particles' weights and beams
// splatted into both grid levels; their diffused sunlight, which reads the weights for the
// cloud under each particle (depth_below), splatted into the coarse level; their shading, with
// the coarse level's light read back at their two ends.
const STEP: u32 = SHADING_STEP_VALUE;
const STEP_WEIGHTS: u32 = 0u;
const STEP_LIGHT: u32 = 1u;
const STEP_SHADE: u32 = 2u;
// How far out along its horizontal semi-axes a particle is splatted into the near grid.
const NEAR_SPREAD: f32 = 0.6;
// depth_below's samples: every half coarse cell, down through the layer (at most 4 km, the
// coarse level's height).
const BELOW_STEP: f32 = 0.5;
const BELOW_SAMPLES: i32 = 32;
// Where under the particle depth_below starts: its base pulled in, as the light pass pulls in
// the points it measures from (light_occlusion.wgsl's SUN_POINT_DEPTH).
const BASE_DEPTH: f32 = 0.8;

// Adds `weight` of beam transmittance `beam` at world point x to the grid's `level`,
// trilinearly over the eight cells round it.
fn splat_beam(level: GridLevel, x: vec3f, weight: f32, beam: f32) {
    let origin = grid_origin(level, raster.eye, raster.layer_base_m);
    for (var k = 0; k < 8; k++) {
        let c = grid_corner(level, x, k, origin);
        if c.index < 0 {
            continue;
        }
        let w = weight * c.weight;
        atomicAdd(&smooth_grid[grid_word(c.index, WORD_WEIGHT)], u32(w * GRID_FIXED + 0.5));
        atomicAdd(&smooth_grid[grid_word(c.index, WORD_BEAM)], u32(w * clamp(beam, 0.0, 1.0) * GRID_FIXED + 0.5));
    }
}

// Adds `weight` of diffused light `value` at world point x to the coarse level, whose weights
// splat_beam has added. (The near level holds the beam only: its diffused light, read by the
// tile pass, made four of quality.rs's five views worse; docs/lighting.md, "The near grid".)
fn splat_light(x: vec3f, weight: f32, value: f32) {
    let level = coarse_grid();
    let origin = grid_origin(level, raster.eye, raster.layer_base_m);
    for (var k = 0; k < 8; k++) {
        let c = grid_corner(level, x, k, origin);
        if c.index >= 0 {
            atomicAdd(&smooth_grid[grid_word(c.index, WORD_LIGHT)], u32(weight * c.weight * max(value, 0.0) * GRID_FIXED + 0.5));
        }
    }
}

// Along one axis, in cell units (grid_corner's q), the overlap of the trilinear footprints of
// two points: the sum over grid points c of hat(u - c) hat(v - c). The coarse level's weight
// that a particle splatted at v leaves at u is the product of the three axes' overlaps.
fn footprint_overlap(u: f32, v: f32) -> f32 {
    let c = floor(u);
    let hat = max(vec2f(0.0), 1.0 - abs(vec2f(u - c, u - c - 1.0)));
    let other = max(vec2f(0.0), 1.0 - abs(vec2f(v - c, v - c - 1.0)));
    return dot(hat, other);
}

// The optical depth of the other particles straight down from world point x, each metre at
// distance t weighted by nearness 1 / (1 + (t / L)^2) as the light pass weights its chords
// (light_occlusion.wgsl), from the coarse level's weights: a cell's weight is its particles'
// density times their semi-axes' product per cell volume, so times 4/3 pi the homogeneous
// ellipsoids' mean density in it. The particle's own weight (`own`, half at each of its ends
// `end_a` and `end_b`) is taken out. The light pass measures the cloud under a particle along the sun's
// ray only; a particle on a cloud's top whose ray away from the sun leaves the cloud through
// its side has the cloud under it all the same, which reflects its diffused light back up.
fn depth_below(x: vec3f, own: f32, end_a: vec3f, end_b: vec3f) -> f32 {
    if raster.diffusion_length_m <= 0.0 {
        return 0.0;
    }
    let level = coarse_grid();
    let origin = grid_origin(level, raster.eye, raster.layer_base_m);
    let step = BELOW_STEP * GRID_CELL_M;
    let qa = (end_a - origin) / GRID_CELL_M - 0.5;
    let qb = (end_b - origin) / GRID_CELL_M - 0.5;
    var depth = 0.0;
    for (var n = 0; n < BELOW_SAMPLES; n++) {
        let t = (f32(n) + 0.5) * step;
        let at = x - vec3f(0.0, t, 0.0);
        if at.y < origin.y {
            break;
        }
        let weight = coarse_sum(at, origin, WORD_WEIGHT);
        let q = (at - origin) / GRID_CELL_M - 0.5;
        let own_a = footprint_overlap(q.x, qa.x) * footprint_overlap(q.y, qa.y) * footprint_overlap(q.z, qa.z);
        let own_b = footprint_overlap(q.x, qb.x) * footprint_overlap(q.y, qb.y) * footprint_overlap(q.z, qb.z);
        let others = max(weight / GRID_FIXED - 0.5 * own * (own_a + own_b), 0.0);
        let near = 1.0 / (1.0 + (t / raster.diffusion_length_m) * (t / raster.diffusion_length_m));
        depth += others * near;
    }
    return raster.extinction * luts.mean_fill * (4.0 / 3.0 * PI) * depth * step;
}

// Word `word` of the coarse level's sums at world point x, trilinear over the eight cells round
// it (fixed point; `origin` the level's corner).
fn coarse_sum(x: vec3f, origin: vec3f, word: i32) -> f32 {
    let level = coarse_grid();
    var sum = 0.0;
    for (var k = 0; k < 8; k++) {
        let c = grid_corner(level, x, k, origin);
        if c.index >= 0 {
            sum += c.weight * f32(atomicLoad(&smooth_grid[grid_word(c.index, word)]));
        }
    }
    return sum;
}

// The coarse grid's light at world point x (trilinear), or `own` where it holds too little
// weight.
fn gather(x: vec3f, own: f32) -> f32 {
    let origin = grid_origin(coarse_grid(), raster.eye, raster.layer_base_m);
    let sum = coarse_sum(x, origin, WORD_LIGHT);
    let weight = coarse_sum(x, origin, WORD_WEIGHT);
    return select(own, sum / weight, weight > GRID_MIN_WEIGHT * GRID_FIXED);
}

// The share of a particle's own slab light (own_slab_radiance) that the cloud round it returns to
// it (docs/lighting.md, "The light the cloud round a base returns"). particle_light takes the
// particle's own slab out of the column's light because its LUTs hold its own light, a lone
// sphere's; a particle in a sheet of cloud holds more, from the neighbours beside it across
// the sun's ray that the column does not see (the path tracer's sunlit bases hold about twice
// the column's light). Given back where the plane round it is cloud (lateral_fill) and nothing
// under it holds that light in the column already (e^-s of the scaled depth below, s = (1 - g)
// times `below`, the optical depth under it).
fn returned_share(x: vec3f, toward_sun: vec3f, below: f32, g: f32) -> f32 {
    return lateral_fill(x, toward_sun) * exp(-(1.0 - g) * below);
}

// How much of the plane across the sun's ray round world point x is cloud (plane_fill), from the
// coarse level's weights one cell from x in that plane, as the tile pass's lateral_exchange reads
// them from the level's volume.
fn lateral_fill(x: vec3f, toward_sun: vec3f) -> f32 {
    let origin = grid_origin(coarse_grid(), raster.eye, raster.layer_base_m);
    let centre = coarse_sum(x, origin, WORD_WEIGHT);
    if centre <= 0.0 {
        return 0.0;
    }
    let step = across_sun(toward_sun) * GRID_CELL_M;
    let around = vec4f(
        coarse_sum(x + step[0], origin, WORD_WEIGHT),
        coarse_sum(x - step[0], origin, WORD_WEIGHT),
        coarse_sum(x + step[1], origin, WORD_WEIGHT),
        coarse_sum(x - step[1], origin, WORD_WEIGHT),
    );
    return plane_fill(around, centre);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if i >= field_args[3] {
        return;
    }
    let p = particles[i];
    // The particles camera_bin lists (no other is read).
    if !drawn(p) {
        return;
    }
    let toward_sun = frame.sun_direction.xyz;
    let km = planet_km_from_world(p.center);
    let radius = pow(p.semi_axes.x * p.semi_axes.y * p.semi_axes.z, 1.0 / 3.0);
    // Extinction per metre, and the optical radius of the particle's homogeneous stand-in.
    let density = raster.extinction * p.density * p.morph;
    let tau_radius = density * luts.mean_fill * radius;
    let sun_sine = dot(normalize(km), toward_sun);
    let own = 2.0 * tau_radius;
    let above = p.sun_optical_depth.x;
    let near = unpack2x16float(bitcast<u32>(p.sun_optical_depth.y));
    let g = luts.mean_cosine;
    let f = luts.forward_fraction;
    let reach = ellipsoid_reach(p, toward_sun);
    let end_sunward = p.center + reach * toward_sun;
    let end_far = p.center - reach * toward_sun;
    // The particle's weight in the grid: its optical mass, its density times its volume in
    // cells (its half at each end on the sun's ray).
    let volume = p.semi_axes.x * p.semi_axes.y * p.semi_axes.z;
    let mass = min(p.density * p.morph * volume / (GRID_CELL_M * GRID_CELL_M * GRID_CELL_M), MAX_MASS);
    if STEP == STEP_WEIGHTS {
        // The beam alone: the diffused light is the next steps'.
        let beam = sun_beam(above, f);
        splat_beam(coarse_grid(), end_sunward, 0.5 * mass, beam);
        splat_beam(coarse_grid(), end_far, 0.5 * mass, beam);
        // The near grid's cells are finer than the particles: each is splatted across its
        // body (its centre, its two ends on the sun's ray and 0.6 of the way out along its
        // two horizontal axes), so that the cells inside it hold its own beam, not only its
        // neighbours' (splatted at its ends alone, the rims of the particles below a cloud's
        // upper ones took those ones' beam: bright arcs along their outlines).
        let near_mass = min(p.density * p.morph * volume / (NEAR_CELL_M * NEAR_CELL_M * NEAR_CELL_M), MAX_MASS);
        let near_level = near_grid();
        let across_x = quat_rotate(p.rotation, vec3f(NEAR_SPREAD * p.semi_axes.x, 0.0, 0.0));
        let across_z = quat_rotate(p.rotation, vec3f(0.0, 0.0, NEAR_SPREAD * p.semi_axes.z));
        splat_beam(near_level, p.center, 0.2 * near_mass, beam);
        splat_beam(near_level, end_sunward, 0.1 * near_mass, beam);
        splat_beam(near_level, end_far, 0.1 * near_mass, beam);
        splat_beam(near_level, p.center + across_x, 0.15 * near_mass, beam);
        splat_beam(near_level, p.center - across_x, 0.15 * near_mass, beam);
        splat_beam(near_level, p.center + across_z, 0.15 * near_mass, beam);
        splat_beam(near_level, p.center - across_z, 0.15 * near_mass, beam);
        return;
    }
    // The cloud under the particle that reflects its diffused light: along the sun's ray (the
    // light pass's) or straight down from its base, whichever holds more (once the weights are
    // in: depth_below, walked once in the light step, which leaves it in the particle's
    // shading record for the shade step). With it, the share of its own slab's light the cloud
    // round it returns (below: none in the weights' step, which splats the beam alone).
    var below = near.y;
    var returned = 0.0;
    if STEP == STEP_LIGHT {
        let base = p.center - vec3f(0.0, BASE_DEPTH * ellipsoid_reach(p, vec3f(0.0, 1.0, 0.0)), 0.0);
        below = max(below, depth_below(base, mass, end_sunward, end_far));
        returned = returned_share(p.center, toward_sun, below, g);
        shading[i].below = pack2x16float(vec2f(below, returned));
    } else if STEP == STEP_SHADE {
        let kept = unpack2x16float(shading[i].below);
        below = kept.x;
        returned = kept.y;
    }
    // The light at the particle's sunward side and at its far side: the tile pass runs the
    // diffuse part linearly between them (particle_light is linear in `along` for diffuse light
    // and close to it for the collimated beam's e^-s over one particle), so that it runs on from
    // one particle of a stack to the next.
    var sunward = particle_light(above, vec2f(near.x, below), own, g, f, sun_sine, 1.0);
    var far = particle_light(above, vec2f(near.x, below), own, g, f, sun_sine, -1.0);
    // What the cloud round a base returns to it (returned_share).
    sunward.sun_diffuse += returned * sunward.beam * own_slab_radiance(own, g, 1.0) * INV_PI;
    far.sun_diffuse += returned * far.beam * own_slab_radiance(own, g, -1.0) * INV_PI;
    // The sun's diffused light toward the eye: a sunlit top seen from the sun's side and above
    // sends back more than the mean (sun_diffuse_toward).
    let to_eye = normalize(raster.eye - p.center);
    let mu = -dot(to_eye, toward_sun);
    var sun_sunward = sun_diffuse_toward(sunward, mu, to_eye.y);
    var sun_far = sun_diffuse_toward(far, mu, to_eye.y);
    if STEP == STEP_LIGHT {
        // The coarse level's light, weighted by the particle's optical mass.
        splat_light(end_sunward, 0.5 * mass, sun_sunward);
        splat_light(end_far, 0.5 * mass, sun_far);
        return;
    }
    sun_sunward = gather(end_sunward, sun_sunward);
    sun_far = gather(end_far, sun_far);
    // The LUTs' single and multiple scattering toward the eye along the particle's central chord
    // (entry point -d, d toward its centre) at its optical radius, per unit of that chord's
    // homogeneous stand-in opacity (the unit sphere's diameter, 2 / |scaled| in metres): the
    // tile pass reads them for every pixel of the particle, and the pixel's own chord's opacity
    // then scales them, so thin rims do not glow. Read along the central chord because the LUTs
    // hold an isolated sphere's light, bright sunward and dark at its far side and rims, and
    // inside a cloud those rims outlined every particle against its neighbours (docs/lighting.md,
    // "The LUTs along the central chord"); read once here, not per pixel there.
    let to_center = p.center - raster.eye;
    let d = select(raster.forward, normalize(to_center), dot(to_center, to_center) > 1e-6);
    let inverse = quat_conjugate(p.rotation);
    let scaled = quat_rotate(inverse, d) / p.semi_axes;
    let local_dir = normalize(scaled);
    let light_local = normalize(quat_rotate(inverse, -toward_sun) / p.semi_axes);
    let ss_ms = scattering_lookup(scattering_lut, scattering_sampler, luts.scattering, tau_radius, -local_dir, local_dir, light_local);
    let opacity_h = max(1.0 - exp(-density * luts.mean_fill * 2.0 / length(scaled)), 1e-6);
    let sun = sun_illuminance_at(km);
    let sky = sky_ambient_at(km);
    // The ground the particle sees under it reflects light up.
    let ground_point = world_from_planet_km(normalize(km) * atmosphere.bottom_radius);
    let ground_e = ground_seen_from_above(light, decode_bounds(light_bounds), shadow_map, ground_point, max(p.center.y - ground_point.y, 0.0), sun_sine);
    // With the light that bounces between the ground and the cloud bases, as the ground pass
    // has it (transport::ground_bounce).
    let bounce = ground_bounce(atmosphere.ground_albedo.xyz, ground_e.z);
    let ground_exitance = atmosphere.ground_albedo.xyz * (sun * ground_e.x + sky * ground_e.y) * bounce;
    // The sky's and the ground's diffuse light; the sun's diffused light is kept apart, per unit
    // of the sun's illuminance, since the tile pass takes it from the grid where it can.
    // Toward an eye below, a base's diffuse light is not its mean (Eddington, I = I0 + mu I1):
    // the sky's flows down and out through the base toward the eye, the ground's up into it,
    // away from the eye; I1 is the vertical column's first moment (slab_first_moment of its
    // depths above and below at the particle's centre, as particle_light turns them vertical).
    // Only below: the vertical flux is the outward one at the flat bases, not at the domed tops
    // and billowed flanks.
    let eye_below = min(to_eye.y, 0.0);
    let mu_v = max(sun_sine, MIN_SUN_SINE);
    let k = 1.0 - g;
    let moment = slab_first_moment(k * near.x * mu_v + 0.5 * k * own, k * below * mu_v + 0.5 * k * own) * INV_PI;
    let rest_sunward = sky * (sunward.sky - eye_below * moment) + ground_exitance * max(sunward.ground + eye_below * moment, 0.0);
    let rest_far = sky * (far.sky - eye_below * moment) + ground_exitance * max(far.ground + eye_below * moment, 0.0);
    // Per metre toward the sun from the centre, over the particle's reach along the sun's ray.
    let to_metres = 1.0 / (2.0 * max(reach, 1e-3));
    let rest_change = (rest_sunward - rest_far) * to_metres;
    // Halves: kept below the largest (a sun far brighter than Earth's could pass it).
    let rest = min(0.5 * (rest_sunward + rest_far), vec3f(MAX_HALF));
    let sun_own = vec2f(0.5 * (sun_sunward + sun_far), (sun_sunward - sun_far) * to_metres);
    let sun_fraction = sun / max(frame.sun_illuminance.xyz, vec3f(1e-30));
    shading[i] = ParticleShading(
        vec3u(pack2x16float(rest.rg), pack2x16float(vec2f(rest.b, rest_change.r)), pack2x16float(rest_change.gb)),
        pack2x16float(min(ss_ms / opacity_h, vec2f(MAX_HALF))),
        vec2u(pack2x16float(sun_fraction.rg), pack2x16float(vec2f(sun_fraction.b, sunward.beam))),
        pack2x16float(sun_own),
        bitcast<u32>(below),
    );
}

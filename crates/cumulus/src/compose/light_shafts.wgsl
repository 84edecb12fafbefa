// Light-shaft volume: per froxel of a grid over the view frustum (about 120 columns across the
// image, at most 16 pixels each; SHAFT_SLICES slices spaced quadratically to SHAFT_MAX_KM), the
// single-scattered sunlight that the clouds' shadows take out of the air between the camera and
// the froxel, per unit sun illuminance. The compose pass subtracts it, at each pixel's depth,
// from the in-scatter the sky-view and aerial-perspective LUTs give (which assume no clouds).
//
// Shafts change along a view ray at the scale of the cloud shadows (hundreds of metres) and
// across the screen at the scale of the gaps between clouds, so a froxel column per 8 x 8 to
// 16 x 16 pixels holds them (FLIP against a per-pixel march in docs/lighting.md): one thread
// marches a column, 64 steps in all, where a march per pixel took 12 steps for each pixel. Only
// the part of the ray below the layer's top is marched, where shadows are: below the cloud base
// the light-space map holds the whole field's transmittance toward the sun; inside the layer a
// point takes the share of its column that lies above it (sunward_share).

// The share of the optical depth on the light-space map's column through a point at altitude
// `h` that lies between it and the sun: all of it at the cloud base and below, none at the
// layer's top, linearly between (the particles fill the layer's height about evenly). Under a
// low sun a view ray toward it crosses tens of kilometres of the layer's air before it meets a
// cloud: taken as clear, the air in front of the clouds toward the sunset was as bright as the
// path tracer's whole frame there (docs/lighting.md, "The air inside the layer").
fn sunward_share(h_m: f32) -> f32 {
    return clamp((shafts.cloud_top_m - h_m) / max(shafts.cloud_top_m - shafts.cloud_base_m, 1.0), 0.0, 1.0);
}

#import functions
#import compose_inputs

@group(1) @binding(0) var shaft_out: texture_storage_3d<rgba16float, write>;

// Steps per slice, within the slice's part below the cloud base.
const STEPS_PER_SLICE: u32 = 2u;

// p, or where it lies under the ground, the point of the ground above it.
fn above_ground(p: vec3<f32>) -> vec3<f32> {
    return p * max(1.0, atmosphere.bottom_radius / length(p));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(shaft_out);
    if any(id.xy >= dims.xy) {
        return;
    }
    let camera = frame.camera_position.xyz;
    let dir = view_direction_uv((vec2<f32>(id.xy) + 0.5) / vec2<f32>(dims.xy));
    let sun = frame.sun_direction.xyz;
    let cos_theta = dot(dir, sun);
    let phase_r = rayleigh_phase(cos_theta);
    let phase_m = mie_phase(cos_theta, atmosphere.mie_g);
    let bounds = decode_bounds(light_bounds);
    let on = shafts.enabled != 0u && light.map_size != 0u;
    // The view ray's part below the layer's top, up to SHAFT_MAX_KM. Not cut at the ground: a
    // pixel near the horizon, whose own ray meets the ground farther than the froxel column's,
    // reads the column's integral at its own depth, so past the ground the column goes on
    // through the air just above it (the points are lifted onto the ground).
    let below = ball_interval(camera, dir, atmosphere.bottom_radius + shafts.cloud_top_m / 1000.0);
    let lo = max(below.x, 0.0);
    let hi = min(below.y, SHAFT_MAX_KM);
    // The slices that part crosses (slice z ends at SHAFT_MAX_KM ((z + 1/2) / SHAFT_SLICES)^2,
    // give or take one at each end): only they are marched, in a loop whose length differs by
    // column, so a software GPU's SIMD lanes stop when their columns are done (with a fixed count
    // it marched every slice of every column: rays that climb out of the shadowed air within a
    // few kilometres, all the sky above the horizon from the ground, cost as much as the rest).
    // Before them the volume holds nothing removed, after them all of it.
    let n = f32(SHAFT_SLICES);
    let first = u32(clamp(floor(n * sqrt(lo / SHAFT_MAX_KM) - 0.5), 0.0, n));
    let end = select(0u, u32(clamp(ceil(n * sqrt(max(hi, 0.0) / SHAFT_MAX_KM) + 0.5), 0.0, n)), on && hi > lo);
    for (var z = 0u; z < first; z++) {
        textureStore(shaft_out, vec3<u32>(id.xy, z), vec4<f32>(0.0));
    }
    var removed = vec3<f32>(0.0);
    let w_prev = (f32(first) - 0.5) / n;
    var t_prev = select(0.0, SHAFT_MAX_KM * w_prev * w_prev, first > 0u);
    for (var z = first; z < end; z++) {
        let w = (f32(z) + 0.5) / n;
        let t_slice = SHAFT_MAX_KM * w * w;
        let t0 = max(t_prev, lo);
        let t1 = min(t_slice, hi);
        if t1 > t0 {
            let dt = (t1 - t0) / f32(STEPS_PER_SLICE);
            var transmittance = transmittance_between(camera, above_ground(camera + dir * t0));
            for (var k = 0u; k < STEPS_PER_SLICE; k++) {
                let p = above_ground(camera + dir * (t0 + (f32(k) + 0.5) * dt));
                let r = length(p);
                let altitude_km = r - atmosphere.bottom_radius;
                let m = medium_at(altitude_km);
                let column = max(cloud_shadow(light, bounds, shadow_map, world_from_planet_km(p)), 1e-30);
                let shadow = 1.0 - pow(column, sunward_share(1000.0 * altitude_km));
                let sun_t = transmittance_to_top(r, dot(p, sun) / r) * planet_shadow(p, sun);
                let single = (m.rayleigh_scattering * phase_r + m.mie_scattering * phase_m) * sun_t;
                removed += transmittance * single * shadow * segment_weight(m.extinction, dt);
                transmittance *= exp(-m.extinction * dt);
            }
        }
        t_prev = t_slice;
        textureStore(shaft_out, vec3<u32>(id.xy, z), vec4<f32>(removed, 0.0));
    }
    for (var z = max(first, end); z < SHAFT_SLICES; z++) {
        textureStore(shaft_out, vec3<u32>(id.xy, z), vec4<f32>(removed, 0.0));
    }
}

// The screen tile rasterizer (the talk's "Volume-aware blending", method.md §5), in compute:
// each screen tile (8 x 8 pixels, 4 x 4 on small targets, four to a workgroup) walks the tile's
// particles nearest first, loading them into workgroup memory in chunks; each pixel shades
// each particle it sees from the precomputed LUTs and merges it as a volume. Each pixel keeps up to `pending` open segments, all starting
// at its committed front f (particles arrive by nearest possible entry, so nothing later starts
// before the newest entry): a new segment commits the nested segments exactly up to its entry
// (piecewise-homogeneous integration: on each piece sigma is the sum and the source the
// sigma-weighted mean), then joins them; beyond `pending` the two farthest-reaching merge with
// their optical depth kept. pending = 0 is conventional alpha blending of the same particles.
// A pixel ends once its transparency is below 0.01, a tile once all its pixels have.

#import bindings
#import functions
#import tile_bindings
#import particle
#import phase
#import raster_blend
#import caller_depth
#import raster_luts
#import shared_light

@group(1) @binding(11) var od_lut: texture_3d<f32>;
@group(1) @binding(12) var od_sampler: sampler;
// What a pixel carries from one slice of its tile's list to the next (Rasterizer::encode):
// its radiance and transmittance as four halves, and its representative depth.
@group(1) @binding(22) var<storage, read_write> carry: array<u32>;
// The slice of every tile's list this dispatch walks.
@group(1) @binding(23) var<uniform> slice: RasterSlice;
// The light each particle receives (particle_shading.wgsl).
@group(1) @binding(24) var<storage, read> shading: array<ParticleShading>;
// The particles' diffused sunlight and beam shared in a camera-centred grid
// (particle_shading.wgsl, shared_light_resolve.wgsl): weight times light, weight and weight
// times beam per cell.
@group(1) @binding(26) var shared_volume: texture_3d<f32>;
@group(1) @binding(27) var shared_sampler: sampler;
// The near grid's volume (finer cells round the eye: weight and weight times beam; its first
// channel is unused).
@group(1) @binding(28) var near_volume: texture_3d<f32>;

// A tile's list is walked in slices of at most `count` particles, one dispatch each, so that no
// invocation runs unboundedly long (the software GPU cuts an invocation off after 65,535 loop
// iterations; real GPUs reset a device whose dispatch runs for seconds). Within a slice
// particles blend as volumes; at a slice's end the open segments are committed and the pixel's
// radiance, transmittance and depth carry over to the next, which blends behind them.
struct RasterSlice {
    // Offset into each tile's list, and the particles walked from there.
    first: u32,
    count: u32,
    // Whether a slice came before (read the carry) and whether one follows (write it).
    carry_in: u32,
    carry_out: u32,
}

// A workgroup is GROUP_PIXELS x GROUP_PIXELS pixels (raster::raster_groups): one 8 x 8 tile, or
// 2 x 2 tiles of 4 x 4 pixels (GROUP_TILES per side), each walking its own list. On small
// targets small tiles keep the lists short, and a workgroup of four of them keeps the
// workgroups as few as on 8 x 8 tiles: every workgroup has a fixed cost (its barriers, and on
// the software GPU its launch: about 9 us, measured).
const GROUP_PIXELS: u32 = 8u;
const GROUP_TILES: u32 = GROUP_PIXELS / TILE_SIZE;
const CHUNK: u32 = 128u;
// The part of a chunk each tile of the workgroup loads and walks.
const PART: u32 = CHUNK / (GROUP_TILES * GROUP_TILES);
// Particles whose ray tests are written out in a row (`meets`, eight calls).
const GROUP: u32 = 8u;
const MIN_T: f32 = 0.01;
// Where across a particle (the view ray's closest approach to its centre, in its unit sphere)
// its rim begins to take the coarse grid's beam (shared_sunlight).
const RIM_START: f32 = 0.5;
// lateral_exchange's share of the shaded, clear-sided light it takes out (0.8: measured
// against quality.rs's references and the view from above's zoom; docs/lighting.md, "The view
// from above: a shaded flank and the tops"; its four points measured as six did, at two thirds
// of their cost), and the share of the difference to the light round it that a sunlit point
// below it gains, times its beam.
const LATERAL_ESCAPE: f32 = 0.8;
const LATERAL_GAIN: f32 = 1.0;
// The light a cloud's surface sends toward the eye (surface_emergence): the outward cosine at
// which the factor is one, and how much of the factor a point on the surface takes (measured
// against `cumulus report`'s and quality.rs's references of both fields; docs/lighting.md, "The
// light leaving through the surface the eye sees").
const SURFACE_MEAN_COSINE: f32 = 1.0 / 3.0;
const SURFACE_SHARE: f32 = 0.3;
// Shade below which a point is taken as sunlit and nothing escapes from it.
const MIN_SHADE: f32 = 0.02;
// The emergent radiance of a diffusion field toward cosine mu from its flux, 1 + 3/2 mu
// (Eddington), and the least of it taken (toward_eye).
const EMERGENT_SLOPE: f32 = 1.5;
const MIN_EMERGENT: f32 = 0.2;

// The sun's light at world point x, shared between neighbours (shared_light.wgsl): (the
// diffused sunlight per unit of the sun's illuminance, the beam's transmittance). The diffused
// light is the coarse grid's weighted mean where it holds enough of the particles' weight, the
// particle's own (`own.x`) where it holds none, and between them in between, so that no
// particle's outline is a step in it; with what the cloud round x across the sun's ray gives it
// or takes from it (lateral_exchange). The beam is the particle's own column's (`own.y`), the
// coarse grid's toward the rim of a particle wider than its cells (`rim.x`, 0-1), and the near
// grid's, where it reaches, across the whole of a particle wider than its cells (`rim.y`): no
// beam taken per pixel came closer to the path tracer than the particles' columns
// (docs/lighting.md, "Read where each pixel sees the particle"), and the grids' beams are means
// of those columns, in which a particle that keeps its own beam is no disc of its own. The
// diffused light is what leaves x toward the eye (toward_eye: `flux_cosine` is the cosine from
// the direction to the eye to the diffused light's flow; surface_emergence: `to_eye` the
// direction to the eye).
fn shared_sunlight(x: vec3f, own: vec2f, rim: vec2f, plane: SunPlane, flux_cosine: f32, to_eye: vec3f) -> vec2f {
    let coarse = level_sums(shared_volume, coarse_grid(), x);
    let coarse_light = coarse.xz / max(coarse.y, 1e-30);
    let coarse_held = clamp(coarse.y / GRID_MIN_WEIGHT, 0.0, 1.0) * coarse.w;
    let near = level_sums(near_volume, near_grid(), x);
    let near_beam = near.z / max(near.y, 1e-30);
    let near_held = clamp(near.y / GRID_MIN_WEIGHT, 0.0, 1.0) * near.w;
    let beam = mix(mix(own.y, coarse_light.y, coarse_held * rim.x), near_beam, near_held * rim.y);
    let diffused = mix(own.x, coarse_light.x, coarse_held);
    let lateral = lateral_exchange(x, coarse.y, coarse_light.y, plane);
    let gain = LATERAL_GAIN * clamp(coarse_light.y, 0.0, 1.0) * max(lateral.around - diffused, 0.0);
    let escaped = (diffused + coarse_held * gain) * (1.0 - coarse_held * lateral.escape);
    let emergence = mix(1.0, surface_emergence(lateral.gradient, coarse.y, plane, to_eye), coarse_held);
    return vec2f(escaped * toward_eye(flux_cosine, 1.0 - clamp(beam, 0.0, 1.0)) * emergence, beam);
}

// The share of the diffused light at a point near a cloud's surface that leaves toward the eye, from
// the way the surface faces it.
//
// In a diffusion field the radiance leaving a free surface at cosine mu from its outward normal
// is J (1 + 3/2 mu) (Marshak's condition: no diffuse light enters from outside), so a face
// turned toward the eye sends it more of its light than one seen edge-on. The column along the
// sun's ray gives one J toward every eye, at the level measured against the path tracer; the
// factor shares it out by the way the surface faces the eye, one where it is seen at
// SURFACE_MEAN_COSINE, and no less than at cosine -1/2 where it faces away (seen through thin
// cloud). The outward normal is the coarse grid's weight gradient as lateral_exchange reads it
// (per cell, along the plane's axes and toward the sun), and how much the point lies on a
// surface the gradient's size against the weight there (one cell of falloff to clear air is one).
fn surface_emergence(gradient: vec3f, weight: f32, plane: SunPlane, to_eye: vec3f) -> f32 {
    let size = length(gradient);
    if size <= 0.0 {
        return 1.0;
    }
    let eye = vec3f(dot(plane.axis_u, to_eye), dot(plane.axis_v, to_eye), dot(plane.toward_sun, to_eye));
    let outward_cosine = -dot(gradient, eye) / size;
    let facing = (1.0 + EMERGENT_SLOPE * max(outward_cosine, -0.5)) / (1.0 + EMERGENT_SLOPE * SURFACE_MEAN_COSINE);
    return mix(1.0, facing, SURFACE_SHARE * clamp(size / weight, 0.0, 1.0));
}

// The share of a point's diffused sunlight that leaves it toward the eye, at cosine
// `flux_cosine` from the light's flow, where the sun's beam leaves `shade` of it in shadow.
//
// The slab along the sun's ray gives the mean radiance J, the same in every direction. In a
// diffusion field the radiance toward cosine mu from the flux is J (1 + 3/2 mu) (Eddington),
// and in a shaded part of a cloud the diffused sunlight flows away from the sun and down, out
// of its far side and its base (`against_flow` in main): an eye upstream of that flow, on the
// sun's side and above, sees less of it. Without the ground's light (ground albedo 0 here and
// in the path tracer) the shaded flank of a cloud seen from above was about twice the path
// tracer, the far bases seen from the ground with the sun behind the eye 1.1-1.85 times
// (docs/lighting.md, "The ground a particle sees, and the light a shaded side sends toward the
// eye"). Only the dimming half is taken: the brightening half (an eye downstream, looking
// toward the sun or up at a base) measured worse, the sunset and the views inside the layer
// too bright.
fn toward_eye(flux_cosine: f32, shade: f32) -> f32 {
    return max(1.0 + EMERGENT_SLOPE * min(flux_cosine, 0.0) * shade, MIN_EMERGENT);
}

// The plane across the sun's ray in the coarse grid's texture coordinates: the grid's corner and
// its scale (world to texture), and two steps of one cell across the ray. The same for every
// pixel of a frame: built once per invocation.
struct SunPlane {
    origin: vec3f,
    to_texture: vec3f,
    u: vec3f,
    v: vec3f,
    // A cell toward the sun, in texture coordinates; the plane's world axes and the sun's.
    s: vec3f,
    axis_u: vec3f,
    axis_v: vec3f,
    toward_sun: vec3f,
}

fn sun_plane(toward_sun: vec3f) -> SunPlane {
    let level = coarse_grid();
    let to_texture = 1.0 / (level.cell_m * vec3f(level.dim));
    let axes = across_sun(toward_sun);
    let step = level.cell_m * to_texture;
    let origin = grid_origin(level, raster.eye, raster.layer_base_m);
    return SunPlane(origin, to_texture, step * axes[0], step * axes[1], step * toward_sun, axes[0], axes[1], toward_sun);
}

// What the cloud round world point x, across the sun's ray, does to its diffused sunlight, from
// the coarse grid read at the four points one cell from x in that plane (its weight at x is
// `weight`, its beam there `beam`), and the weight's gradient there, from those points and two
// more a cell toward and away from the sun (Lateral).
//
// The column along the sun's ray is a laterally infinite slab, which keeps every bit of the light
// it diffuses; a cloud's side lets it out. Where x is shaded its diffused light came from
// elsewhere in the cloud, and the more of the plane round x is clear air, the less of it arrived
// (docs/lighting.md, "The view from above: a shaded flank and the tops": the flank of a cloud
// seen from above was 2-2.5 times the path tracer, nearly all of it diffused sunlight): the
// plane's fill is the four points' weights, each relative to x's and at most 1, and the escape
// LATERAL_ESCAPE times the shade (1 - beam) times the clear share (1 - fill); none where x is
// sunlit. The light a cloud's side lets out goes into what stands beside it: a sunlit puff
// beside a dense cloud, whose own column holds little, is lit by the cloud (docs/clouds.md, "The
// particles' outlines"); the points' weighted mean light is what the caller raises a sunlit
// point's light toward (LATERAL_GAIN).
fn lateral_exchange(x: vec3f, weight: f32, beam: f32, plane: SunPlane) -> Lateral {
    if weight <= 0.0 {
        return Lateral(0.0, 0.0, vec3f(0.0));
    }
    let at = (x - plane.origin) * plane.to_texture;
    let a = textureSampleLevel(shared_volume, shared_sampler, at + plane.u, 0.0).xy;
    let b = textureSampleLevel(shared_volume, shared_sampler, at - plane.u, 0.0).xy;
    let c = textureSampleLevel(shared_volume, shared_sampler, at + plane.v, 0.0).xy;
    let d = textureSampleLevel(shared_volume, shared_sampler, at - plane.v, 0.0).xy;
    let fill = plane_fill(vec4f(a.y, b.y, c.y, d.y), weight);
    let shade = select(1.0 - clamp(beam, 0.0, 1.0), 0.0, beam >= 1.0 - MIN_SHADE);
    let around = (a.x + b.x + c.x + d.x) / max(a.y + b.y + c.y + d.y, 1e-30);
    let toward = textureSampleLevel(shared_volume, shared_sampler, at + plane.s, 0.0).y;
    let away = textureSampleLevel(shared_volume, shared_sampler, at - plane.s, 0.0).y;
    let gradient = 0.5 * vec3f(a.y - b.y, c.y - d.y, toward - away);
    return Lateral(LATERAL_ESCAPE * shade * (1.0 - fill), around, gradient);
}

// What lateral_exchange reads round a point: the share of its diffused light that escapes, the
// diffused light round it, and the weight's gradient (per cell, along the plane's two axes and
// toward the sun; surface_emergence).
struct Lateral {
    escape: f32,
    around: f32,
    gradient: vec3f,
}

// The level's sums at world point x (weight times light, weight, weight times beam: one
// trilinear sample of its volume) and how far x lies inside it (w): 1 from two cells inside its
// sides and top, down to 0 at the outermost cells' centres, so that its edge is no step. Its
// bottom lies a cell below the layer's base, under every particle.
fn level_sums(volume: texture_3d<f32>, level: GridLevel, x: vec3f) -> vec4f {
    let cells = (x - grid_origin(level, raster.eye, raster.layer_base_m)) / level.cell_m;
    let dim = vec3f(level.dim);
    let from_edge = min(min(cells.x, dim.x - cells.x), min(cells.z, dim.z - cells.z));
    let inside = clamp((min(from_edge, dim.y - cells.y) - 0.5) / 2.0, 0.0, 1.0);
    if inside <= 0.0 || cells.y < 0.0 {
        return vec4f(0.0);
    }
    let sums = textureSampleLevel(volume, shared_sampler, cells / dim, 0.0).xyz;
    return vec4f(sums, inside);
}

// A loaded particle with the light every pixel of it shares.
struct Shared {
    p: Particle,
    light: ParticleShading,
}

var<workgroup> chunk: array<Shared, CHUNK>;
var<workgroup> active_pixels: atomic<u32>;
var<workgroup> remaining: u32;

// 1 if the ray from the eye along `dir` meets loaded particle k (before `end`) before
// scene_depth.
fn meets(k: u32, end: u32, dir: vec3f, scene_depth: f32) -> u32 {
    if k >= end {
        return 0u;
    }
    let t = ray_ellipsoid(chunk[k].p, raster.eye, dir);
    return u32(min(t.y, scene_depth) > max(t.x, 0.0));
}

// The part of tile (x, y)'s list this slice walks; empty past the target's tiles.
fn slice_range(xy: vec2u) -> vec2u {
    if any(xy >= vec2u(raster.tiles_x, raster.tiles_y)) {
        return vec2u(0u);
    }
    let whole = ranges[xy.x + raster.tiles_x * xy.y];
    return vec2u(min(whole.x + slice.first, whole.y), min(whole.x + slice.first + slice.count, whole.y));
}

@compute @workgroup_size(GROUP_PIXELS, GROUP_PIXELS)
fn main(@builtin(workgroup_id) wg: vec3u, @builtin(local_invocation_index) local: u32, @builtin(local_invocation_id) lid: vec3u) {
    let pixel = wg.xy * GROUP_PIXELS + lid.xy;
    let inside = all(pixel < raster.size);
    let dir = camera_ray(raster, vec2f(pixel) + 0.5);
    let scene_depth = min(ground_distance_m(frame.camera_position.xyz, dir, 1e9), caller_ray_distance_m(caller, caller_depth, raster.size, pixel, dir, raster.forward));
    let toward_sun = frame.sun_direction.xyz;
    let plane = sun_plane(toward_sun);
    // Where the sun's diffused light comes from at shaded points (it flows away from the sun and
    // down, toward_eye), and the cosine from the direction to the eye (-dir) to its flow; none
    // for a sun straight below (which scenes do not allow, the library's callers might).
    let axis = toward_sun + vec3f(0.0, 1.0, 0.0);
    let against_flow = axis * inverseSqrt(max(dot(axis, axis), 1e-12));
    let flux_cosine = dot(dir, against_flow);
    // The scattering angle depends on the pixel alone.
    let phase_value = phase(dot(dir, toward_sun), luts.phase);
    var px = empty_pixel();
    var done = !inside;
    // This pixel's tile (which of the group's tiles: `part`) and the longest list among them.
    let in_group = lid.xy / TILE_SIZE;
    let part = in_group.x + GROUP_TILES * in_group.y;
    let range = slice_range(wg.xy * GROUP_TILES + in_group);
    var longest = 0u;
    for (var j = 0u; j < GROUP_TILES; j++) {
        for (var i = 0u; i < GROUP_TILES; i++) {
            let r = slice_range(wg.xy * GROUP_TILES + vec2u(i, j));
            longest = max(longest, r.y - r.x);
        }
    }
    if slice.first > 0u && longest == 0u {
        // The lists ended in an earlier slice, whose output stands.
        return;
    }
    let pixel_index = pixel.x + raster.size.x * pixel.y;
    if inside && slice.carry_in != 0u {
        let c = unpack2x16float(carry[3u * pixel_index]);
        let t = unpack2x16float(carry[3u * pixel_index + 1u]);
        px.colour = vec3f(c, t.x);
        px.transmittance = t.y;
        // The depth average's weights sum to 1 - T (each weight is T times an opacity).
        px.weight_sum = 1.0 - px.transmittance;
        px.depth_sum = bitcast<f32>(carry[3u * pixel_index + 2u]) * px.weight_sum;
        done = px.transmittance < MIN_T;
    }
    if local == 0u {
        atomicStore(&active_pixels, 0u);
    }
    workgroupBarrier();
    if !done {
        atomicAdd(&active_pixels, 1u);
    }
    // Within its tile, the pixel's invocation index.
    let local_in_tile = (lid.x % TILE_SIZE) + TILE_SIZE * (lid.y % TILE_SIZE);
    let first = part * PART;
    for (var offset = 0u; offset < longest; offset += PART) {
        // Load a chunk, each tile its part of it, with the light every pixel shares
        // (particle_shading.wgsl).
        workgroupBarrier();
        let base = range.x + offset;
        // Each invocation loads every TILE_SIZE^2-th particle of its tile's part (two on 8 x 8
        // tiles and on 4 x 4).
        for (var slot = local_in_tile; slot < PART && base + slot < range.y; slot += TILE_SIZE * TILE_SIZE) {
            let v = values[base + slot];
            let p = particles[v];
            chunk[first + slot] = Shared(p, shading[v]);
        }
        workgroupBarrier();
        if local == 0u {
            remaining = atomicLoad(&active_pixels);
        }
        if workgroupUniformLoad(&remaining) == 0u {
            break;
        }
        let end = first + min(PART, max(range.y, base) - base);
        for (var g = first; g < end && !done; g += GROUP) {
            // Which of the next GROUP particles the pixel's ray meets, written out rather than
            // looped (compilers may not unroll a loop this size): most of a long tile list
            // misses most pixels, and on the software GPU (Mesa llvmpipe) every loop iteration
            // of an invocation counts against one budget of 65,535 (raster_blend.wgsl), so a
            // miss costs a GROUP-th of one; a slice of a tile's list then costs at most 17
            // iterations per 128 particles on 8 x 8 tiles (20 on 4 x 4, whose parts of a chunk
            // are 32), plus the loads' and one per particle the pixel shades.
            let hits = meets(g, end, dir, scene_depth) | (meets(g + 1u, end, dir, scene_depth) << 1u)
                | (meets(g + 2u, end, dir, scene_depth) << 2u) | (meets(g + 3u, end, dir, scene_depth) << 3u)
                | (meets(g + 4u, end, dir, scene_depth) << 4u) | (meets(g + 5u, end, dir, scene_depth) << 5u)
                | (meets(g + 6u, end, dir, scene_depth) << 6u) | (meets(g + 7u, end, dir, scene_depth) << 7u);
            var left = hits;
            while left != 0u && !done {
                let k = g + firstTrailingBit(left);
                left &= left - 1u;
                let q = chunk[k].p;
                let t = ray_ellipsoid(q, raster.eye, dir);
                let t0 = max(t.x, 0.0);
                let t1 = min(t.y, scene_depth);
                // The particle's unit-sphere frame: entry point, direction and chord length there.
                let inverse = quat_conjugate(q.rotation);
                let local_dir = normalize(quat_rotate(inverse, dir) / q.semi_axes);
                let entry = quat_rotate(inverse, raster.eye + dir * t.x - q.center) / q.semi_axes;
                let mean_density = optical_depth_lookup(od_lut, od_sampler, luts.od_dim, entry, local_dir, 0.0).x;
                let density = raster.extinction * q.density * q.morph;
                let tau = density * mean_density * (t1 - t0);
                // Light leaving the particle toward the camera: the LUTs' single scattering (times
                // this pixel's phase) and multiple scattering along the particle's central chord,
                // per unit of that chord's stand-in opacity (particle_shading.wgsl), the same for
                // every pixel of it; the pixel's own chord's opacity then scales it.
                let scattered = unpack2x16float(chunk[k].light.scattered);
                // How far toward the particle's outline the pixel's ray passes (0 through its
                // centre, 1 grazing it), and so how much of the coarse grid's beam it takes;
                // how much of the near grid's beam the whole particle takes. None for particles
                // no wider than a grid's cell (semi-axes x and z: the horizontal ones of the
                // field's particles), which the grid does not resolve.
                let miss = sqrt(max(dot(entry, entry) - dot(entry, local_dir) * dot(entry, local_dir), 0.0));
                let wide = clamp(max(q.semi_axes.x, q.semi_axes.z) / vec2f(GRID_CELL_M, NEAR_CELL_M) - 0.5, vec2f(0.0), vec2f(1.0));
                let rim = wide * vec2f(smoothstep(RIM_START, 1.0, miss), 1.0);
                // Where this pixel sees the particle (within the first unit of optical depth
                // along its chord): its diffuse light and its rim's beam are taken there, not
                // one value for the whole particle.
                let seen = t0 + 0.5 * min(t1 - t0, 1.0 / max(density * luts.mean_fill, 1e-9));
                let at = raster.eye + dir * seen;
                let own = vec2f(own_sunlight_at(chunk[k].light, q.center, toward_sun, at), own_beam(chunk[k].light));
                let shared_here = shared_sunlight(at, own, rim, plane, flux_cosine, -dir);
                let sun = sun_at_particle(chunk[k].light);
                let lit = sun * shared_here.y * (phase_value * scattered.x + scattered.y);
                let diffused_sun = sun * shared_here.x;
                let sky_ground = diffuse_at(chunk[k].light, q.center, toward_sun, at);
                let source = raster.term_beam * lit + raster.term_diffused_sun * diffused_sun + raster.term_sky_ground * sky_ground;
                add_segment(&px, raster.pending, t0, t1, tau / (t1 - t0), source);
                if px.transmittance < MIN_T {
                    done = true;
                    atomicSub(&active_pixels, 1u);
                }
            }
        }
    }
    finish(&px, raster.pending);
    // The cloud target and the carry hold halves: radiance past the largest one (the sun's
    // forward glow through thin cloud at a high sun can pass 65,504 cd/m^2) would become
    // infinite there, and NaN where the compose pass weighs it.
    px.colour = min(px.colour, vec3f(MAX_HALF));
    if inside && slice.carry_out != 0u {
        carry[3u * pixel_index] = pack2x16float(px.colour.rg);
        carry[3u * pixel_index + 1u] = pack2x16float(vec2f(px.colour.b, px.transmittance));
        carry[3u * pixel_index + 2u] = bitcast<u32>(px.depth_sum / max(px.weight_sum, 1e-30));
    }
    if inside {
        write_clouds(pixel, dir, px.colour, px.transmittance, select(3.0e38, px.depth_sum / px.weight_sum, px.weight_sum > 1e-6));
    }
}

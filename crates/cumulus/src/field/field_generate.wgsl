// Particle generation (method.md §4): one thread per lattice cell (x: cell of the ring, y: ring),
// looping over the cell's layers, which share its cover; kept particles are appended to the
// particle buffer. The twin of cumulus-core field::generate, line by line: see there for the
// model.

#import field_types
#import math

@group(0) @binding(0) var<uniform> field: FieldUniform;
@group(0) @binding(1) var detail_map: texture_2d<f32>;
@group(0) @binding(2) var weather_map: texture_2d<f32>;
@group(0) @binding(3) var noise: texture_3d<f32>;
@group(0) @binding(4) var<storage, read_write> particles: array<Particle>;
// [0] particles kept, [1] of them visible.
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>, 2>;
// The user weather map's cloud height (FIELD_USER_HEIGHT; a 1x1 stand-in otherwise).
@group(0) @binding(6) var height_map: texture_2d<f32>;

const EXTENSION: u32 = 4u;
const DETAIL_PERIOD_M: f32 = 16000.0;
const WEATHER_PERIOD_M: f32 = 160000.0;
const WEATHER_AMPLITUDE: f32 = 0.5;
const SHAPE_PERIOD_M: f32 = 8000.0;
const COVER_SOFTNESS: f32 = 0.15;
const EVOLUTION_AMPLITUDE: f32 = 0.3;
const VERTICAL_SPREAD: f32 = 0.75;
const JITTER: f32 = 0.5;
const MIN_DENSITY: f32 = 1e-3;
const MIN_AREA: f32 = 0.1;
const AREA_PEAK_FLOOR: f32 = 0.05;

fn pcg_hash(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn unit(h: u32) -> f32 {
    return f32(h >> 8u) / 16777216.0;
}

fn wrap(i: i32, n: i32) -> i32 {
    return ((i % n) + n) % n;
}

// Bilinear, wrapped (coverage::Map2::sample).
fn map_sample(map: texture_2d<f32>, uv: vec2f) -> f32 {
    let size = vec2i(textureDimensions(map));
    let t = uv * vec2f(size) - 0.5;
    let base = floor(t);
    let f = t - base;
    let b = vec2i(base);
    let x0 = wrap(b.x, size.x);
    let x1 = wrap(b.x + 1, size.x);
    let y0 = wrap(b.y, size.y);
    let y1 = wrap(b.y + 1, size.y);
    let row0 = mix(textureLoad(map, vec2i(x0, y0), 0).r, textureLoad(map, vec2i(x1, y0), 0).r, f.x);
    let row1 = mix(textureLoad(map, vec2i(x0, y1), 0).r, textureLoad(map, vec2i(x1, y1), 0).r, f.x);
    return mix(row0, row1, f.y);
}

fn noise_texel(x: i32, y: i32, z: i32, n: i32) -> f32 {
    return textureLoad(noise, vec3i(wrap(x, n), wrap(y, n), wrap(z, n)), 0).r;
}

// Trilinear, wrapped (NoiseVolume::sample_trilinear), with exact weights on every adapter.
fn noise_sample(p: vec3f) -> f32 {
    let n = i32(textureDimensions(noise).x);
    let t = p * f32(n) - 0.5;
    let base = floor(t);
    let f = t - base;
    let b = vec3i(base);
    var plane: array<f32, 2>;
    for (var k = 0; k < 2; k++) {
        let row0 = mix(noise_texel(b.x, b.y, b.z + k, n), noise_texel(b.x + 1, b.y, b.z + k, n), f.x);
        let row1 = mix(noise_texel(b.x, b.y + 1, b.z + k, n), noise_texel(b.x + 1, b.y + 1, b.z + k, n), f.x);
        plane[k] = mix(row0, row1, f.y);
    }
    return mix(plane[0], plane[1], f.z);
}

fn step_of(ring: u32) -> f32 {
    return field.cell_size * f32(1u << ring);
}

fn outer_weight(ring: u32, d: f32) -> f32 {
    let s = step_of(ring);
    let edge = f32(field.inner / 2u + EXTENSION - 1u) * s;
    return saturate((edge - d) / (f32(EXTENSION - 1u) * s));
}

fn morph_weight(ring: u32, centre: vec2f) -> f32 {
    let offset = abs(centre - field.camera_ground);
    let d = max(offset.x, offset.y);
    var inner = 1.0;
    if ring > 0u {
        inner = 1.0 - outer_weight(ring - 1u, d);
    }
    return outer_weight(ring, d) * inner;
}

// Cover excess: local cover minus the detail value, cloud where positive (ShapeProfile).
fn excess(p: vec2f) -> f32 {
    var local: f32;
    if (field.flags & FIELD_USER_WEATHER) != 0u {
        local = saturate(map_sample(weather_map, p / field.weather_extent - field.weather_offset) * 2.0 * field.coverage);
    } else {
        local = saturate(field.coverage + WEATHER_AMPLITUDE * (map_sample(weather_map, p / WEATHER_PERIOD_M - field.weather_offset) - 0.5));
    }
    let q = p / SHAPE_PERIOD_M;
    let evolving = noise_sample(vec3f(q.x, 0.0, q.y) - field.shape_offset);
    let detail = map_sample(detail_map, p / DETAIL_PERIOD_M - field.detail_offset) + EVOLUTION_AMPLITUDE * (evolving - 0.5);
    return local - detail;
}

// field::curved_position.
fn curved_position(ground: vec2f, h: f32) -> vec3f {
    let r = field.planet_radius;
    let rho2 = dot(ground, ground);
    let len = sqrt(rho2 + r * r);
    let scale = (r + h) / len;
    let y = h * r / len - r * rho2 / (len * (len + r));
    return vec3f(ground.x * scale, y, ground.y * scale);
}

fn meets_sphere(c: vec3f, r: f32) -> bool {
    for (var k = 0; k < 6; k++) {
        let p = field.planes[k];
        if dot(p.xyz, c) + p.w < -r {
            return false;
        }
    }
    return true;
}

fn meets_swept_sphere(c: vec3f, r: f32) -> bool {
    let e = c - field.toward_sun * field.shadow_reach;
    for (var k = 0; k < 6; k++) {
        let p = field.planes[k];
        if max(dot(p.xyz, c) + p.w, dot(p.xyz, e) + p.w) < -r {
            return false;
        }
    }
    return true;
}

// A sphere (centre, radius) holding every particle cell `centre` (ring step s) can emit: their
// ground positions lie within 0.625 s of the cell's centre per axis (centroid and jitter), their
// centres within the layer, their radii at most 1.38 spread s (emit's size, spread and jitter);
// the margin covers the planet's curvature across the cell (under 0.01 s at 60 km).
fn column_bound(centre: vec2f, s: f32) -> vec4f {
    let c = curved_position(centre, field.altitude + 0.5 * field.thickness);
    let reach = length(vec2f(0.625 * sqrt(2.0) * s, 0.5 * field.thickness));
    return vec4f(c, reach + 1.38 * field.shape.y * s + 0.05 * s + 50.0);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let dim = field.inner + 2u * EXTENSION;
    let ring = gid.y;
    if gid.x >= dim * dim || ring >= field.rings {
        return;
    }
    let i = gid.x % dim;
    let j = gid.x / dim;
    let hole_lo = EXTENSION + field.inner / 4u;
    let hole_hi = EXTENSION + 3u * field.inner / 4u;
    if ring > 0u && i >= hole_lo && i < hole_hi && j >= hole_lo && j < hole_hi {
        return;
    }
    let keep_all = (field.flags & FIELD_KEEP_ALL) != 0u;
    let s = step_of(ring);
    let snapped = vec2i(floor(field.camera_ground / s + 0.5));
    let cell = snapped + vec2i(i32(i), i32(j)) - i32(dim / 2u);
    let centre = (vec2f(cell) + 0.5) * s;
    let morph = morph_weight(ring, centre);
    if morph <= 0.0 && !keep_all {
        return;
    }
    // Most of the lattice is out of the view and casts no shadow into it: a sphere round
    // everything the cell's layers could emit (column_bound) is tested before the cover's
    // samples are taken. It holds each particle's own sphere, so it culls none that `emit`
    // would keep.
    if !keep_all {
        let bound = column_bound(centre, s);
        if !(meets_sphere(bound.xyz, bound.w) || meets_swept_sphere(bound.xyz, bound.w)) {
            return;
        }
    }
    let n = min(1u << ring, 4u);
    var sum = 0.0;
    var peak = 0.0;
    var centroid = vec2f(0.0);
    var top = -3.4e38;
    for (var a = 0u; a < n; a++) {
        for (var b = 0u; b < n; b++) {
            let offset = (vec2f(f32(a), f32(b)) + 0.5) / f32(n) - 0.5;
            let e = excess(centre + offset * s);
            let c = saturate(e / COVER_SOFTNESS);
            sum += c;
            peak = max(peak, c);
            centroid += c * offset;
            top = max(top, e);
        }
    }
    if sum > 0.0 {
        centroid /= sum;
    }
    let area = clamp(sum / f32(n * n) / max(peak, AREA_PEAK_FLOOR), MIN_AREA, 1.0);
    var height = 1.0;
    if (field.flags & FIELD_USER_HEIGHT) != 0u {
        height = saturate(map_sample(height_map, centre / field.weather_extent - field.weather_offset));
    }
    let column = max(peak, f32(field.layers) * height * saturate(top / field.shape.x));
    // The cell's cover is shared by its layers.
    for (var layer = 0u; layer < field.layers; layer++) {
        emit(Cell(ring, i, j, layer, cell, centre, morph, column, area, centroid, keep_all));
    }
}

struct Cell {
    ring: u32,
    i: u32,
    j: u32,
    layer: u32,
    cell: vec2i,
    centre: vec2f,
    morph: f32,
    column: f32,
    area: f32,
    centroid: vec2f,
    keep_all: bool,
}

// The particle of one layer of a cell, appended unless too light or culled.
fn emit(c: Cell) {
    let ring = c.ring;
    let layer = c.layer;
    let cell = c.cell;
    let centre = c.centre;
    let morph = c.morph;
    let centroid = c.centroid;
    let keep_all = c.keep_all;
    let i = c.i;
    let j = c.j;
    let s = step_of(ring);
    let layers = f32(field.layers);
    let presence = saturate(c.column - f32(layer));
    if presence <= 0.0 && !keep_all {
        return;
    }
    let key = pcg_hash(field.seed ^ pcg_hash(u32(cell.x) ^ pcg_hash(u32(cell.y) ^ pcg_hash(ring | (layer << 8u)))));
    let u0 = unit(pcg_hash(key));
    let u1 = unit(pcg_hash(key ^ 1u));
    let u2 = unit(pcg_hash(key ^ 2u));
    let u3 = unit(pcg_hash(key ^ 3u));
    let u4 = unit(pcg_hash(key ^ 4u));
    let layer_height = field.thickness / layers;
    let mid = (f32(layer) + 0.5) * layer_height + (u1 - 0.5) * 0.25 * layer_height;
    let q = centre / SHAPE_PERIOD_M;
    let shape = noise_sample(vec3f(q.x, mid / SHAPE_PERIOD_M, q.y) - field.shape_offset);
    let density = presence * mix(0.5, 1.0, shape);
    let footprint = sqrt(c.area);
    let size = mix(0.4, 1.0, saturate(presence / 0.5)) * mix(0.8, 1.2, shape);
    let taper = mix(1.0, field.shape.w, f32(layer) / max(layers - 1.0, 1.0));
    let horizontal = field.shape.y * s * mix(0.85, 1.15, u0) * size * footprint * taper;
    // Base particles are flattened and rest on the base; the others stack above.
    var vertical = min(VERTICAL_SPREAD * layer_height * size, horizontal);
    var height = mid;
    if layer == 0u {
        vertical = min(field.shape.z * layer_height * size, horizontal);
        height = vertical;
    }
    let ground = centre + (centroid + (vec2f(u2, u3) - 0.5) * JITTER * footprint) * s;
    let center = curved_position(ground, field.altitude + height);
    let up = normalize(vec3f(ground.x, field.planet_radius, ground.y));
    let arc = normalize(vec4f(up.z, 0.0, -up.x, 1.0 + up.y));
    let half_turn = 0.5 * TAU * u4;
    let rotation = quat_mul(arc, vec4f(0.0, sin(half_turn), 0.0, cos(half_turn)));
    let radius = max(horizontal, vertical);
    let visible = meets_sphere(center, radius);
    if !keep_all && (density * morph < MIN_DENSITY || !(visible || meets_swept_sphere(center, radius))) {
        return;
    }
    let slot = atomicAdd(&counts[0], 1u);
    if visible {
        atomicAdd(&counts[1], 1u);
    }
    var p: Particle;
    p.center = center;
    p.density = density;
    p.semi_axes = vec3f(horizontal, vertical, horizontal);
    p.morph = morph;
    p.rotation = rotation;
    p.id = i | (j << 12u) | (ring << 24u) | (layer << 28u);
    p.flags = select(0u, FLAG_VISIBLE, visible);
    p.sun_optical_depth = vec2f(0.0);
    particles[slot] = p;
}

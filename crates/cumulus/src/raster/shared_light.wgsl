// The camera-centred grids in which the particle shading pass shares the particles' diffused
// sunlight and their beams' transmittance (particle_shading.wgsl splats them, and reads the
// coarse one at each particle's two ends; the tile pass, raster.wgsl, reads them where each
// pixel sees a particle): their placement and trilinear corners. shared_light_resolve.wgsl
// turns their sums into the volumes the tile pass samples.
//
// Two levels share one buffer of sums, the coarse one first: the coarse grid's 250 m cells are
// the scale the diffused light is shared over (docs/lighting.md, "Light shared between
// neighbours"); the near grid's 62.5 m cells, round the eye only, are fine enough for the
// particles seen close up to take their neighbours' beam (raster.wgsl's shared_sunlight).

// 250 m cells, 64 km across and 4 km up from a cell below the layer's base (Rasterizer's
// SMOOTH_GRID_DIM, held to it by a test).
const GRID_CELL_M: f32 = 250.0;
const GRID_DIM: vec3i = vec3i(256, 16, 256);
// 62.5 m cells, 8 km across and 3 km up from a cell below the layer's base (Rasterizer's
// NEAR_GRID_DIM, held to it by the same test).
const NEAR_CELL_M: f32 = 62.5;
const NEAR_DIM: vec3i = vec3i(128, 48, 128);
// Fixed point of the sums: 2^20 per unit of weight. A particle's weight is at most MAX_MASS and
// its light (per unit sun illuminance) about 1, so a cell holds some 250 of the heaviest before
// a u32 overflows.
const GRID_FIXED: f32 = 1048576.0;
const MAX_MASS: f32 = 16.0;
// Summed weight (particle mass in cells, trilinearly spread) below which a point takes its own
// particle's light rather than the grid's, and fades between them up to it.
const GRID_MIN_WEIGHT: f32 = 0.01;
// Words a cell holds (Rasterizer's SMOOTH_GRID_WORDS), in this order: weight times diffused
// light, weight, weight times beam transmittance.
const GRID_WORDS: i32 = 3;
const WORD_LIGHT: i32 = 0;
const WORD_WEIGHT: i32 = 1;
const WORD_BEAM: i32 = 2;

// One level of the grid: its cell size, its cells along each axis, and where its first cell
// lies among the sums.
struct GridLevel {
    cell_m: f32,
    dim: vec3i,
    first: i32,
}

fn coarse_grid() -> GridLevel {
    return GridLevel(GRID_CELL_M, GRID_DIM, 0);
}

fn near_grid() -> GridLevel {
    return GridLevel(NEAR_CELL_M, NEAR_DIM, GRID_DIM.x * GRID_DIM.y * GRID_DIM.z);
}

// Two unit axes across the sun's ray (columns of the matrix): the plane in which the cloud round
// a point is read, by the tile pass (raster.wgsl's lateral_exchange) and the shading pass
// (particle_shading.wgsl's lateral_fill) alike.
fn across_sun(toward_sun: vec3f) -> mat2x3f {
    let other = select(vec3f(0.0, 1.0, 0.0), vec3f(1.0, 0.0, 0.0), abs(toward_sun.y) > 0.9);
    let u = normalize(cross(toward_sun, other));
    return mat2x3f(u, cross(toward_sun, u));
}

// How much of that plane round a point is cloud, from the grid's weight at four points one cell
// out in it (`around`) and at the point (`centre`): each relative to the point's, at most 1.
fn plane_fill(around: vec4f, centre: f32) -> f32 {
    return 0.25 * dot(min(around / centre, vec4f(1.0)), vec4f(1.0));
}

// The level's corner (world metres) for the eye at `eye` and the layer's base at `base_m`:
// centred on the eye across, snapped to its cells so that a moving eye does not move them.
fn grid_origin(level: GridLevel, eye: vec3f, base_m: f32) -> vec3f {
    let c = floor(eye / level.cell_m) * level.cell_m;
    let half = 0.5 * vec3f(level.dim) * level.cell_m;
    return vec3f(c.x - half.x, base_m - level.cell_m, c.z - half.z);
}

// Where word `word` of cell `index` lies in the sums.
fn grid_word(index: i32, word: i32) -> i32 {
    return GRID_WORDS * index + word;
}

// Cell c of the level, as an index into the sums; -1 outside the level.
fn grid_index(level: GridLevel, c: vec3i) -> i32 {
    if any(c < vec3i(0)) || any(c >= level.dim) {
        return -1;
    }
    return level.first + c.x + level.dim.x * (c.y + level.dim.y * c.z);
}

// Corner k (0-7) of the eight cells round world point x, in the level whose corner is at
// `origin`: its index (-1 outside the level) and its trilinear weight.
struct GridCorner {
    index: i32,
    weight: f32,
}

fn grid_corner(level: GridLevel, x: vec3f, k: i32, origin: vec3f) -> GridCorner {
    let q = (x - origin) / level.cell_m - 0.5;
    let o = vec3i(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    let f = q - floor(q);
    let t = select(1.0 - f, f, o == vec3i(1));
    return GridCorner(grid_index(level, vec3i(floor(q)) + o), t.x * t.y * t.z);
}

//! Particle generation, the CPU twin of `field_generate.wgsl` (one thread per lattice slot there,
//! one call of [`particle`] here). Every quantity is a continuous function of the world cell,
//! the time and the camera position, so clouds drift and evolve smoothly and the camera moving
//! changes particles only through the LOD morph weights (method.md §4, "Animation").
//!
//! Per slot (ring r, cell (i, j), layer l):
//! - cover c = sat((local cover − detail) / softness), the detail map evolving with 3D noise,
//!   at up to 4×4 sub-samples of the cell, so coarse rings see their cells' cloudy fraction
//!   rather than one aliased sample: the peak sets the column, the mean/peak ratio the
//!   particle's footprint (area-preserving), the centroid its position;
//! - the column's height in layers rises from the cloud's edge to its middle as the type's
//!   [`ShapeProfile`] says, up to the weather map's local height where it carries one; layer l
//!   is present by sat(column − l), which sets the particle's density (times 3D shape noise)
//!   and size; base particles rest, flattened, on the base;
//! - size, jitter and rotation about the local vertical (the random azimuth of the
//!   optical-depth lookup) come from a hash of the world cell, layer and seed.

use super::coverage::{CoverageMaps, DETAIL_PERIOD_M, WEATHER_AMPLITUDE, WEATHER_PERIOD_M, pcg_hash, unit};
use super::lattice::Lattice;
use crate::noise::NoiseVolume;
use crate::scene::{CloudType, Clouds, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{IVec2, Quat, Vec2, Vec3, Vec4};

/// Ground period of the 3D shape and evolution noise, metres (the noise volume tiles).
pub const SHAPE_PERIOD_M: f32 = 8_000.0;
/// Width of the cover ramp: cover rises from 0 to 1 as the detail value falls this far below the
/// local cover.
pub const COVER_SOFTNESS: f32 = 0.15;
/// Swing of the evolving 3D noise added to the detail map.
pub const EVOLUTION_AMPLITUDE: f32 = 0.3;
/// Seconds for the evolution noise to move one lattice cell (a new pattern) at speed 1.
pub const EVOLUTION_PERIOD_S: f64 = 600.0;
/// Vertical semi-axis of a full-size particle above the base layer, in layer heights.
pub const VERTICAL_SPREAD: f32 = 0.75;
/// Horizontal jitter of particle centres, in cell sizes.
pub const JITTER: f32 = 0.5;
/// Smallest cloudy fraction of a cell a particle's footprint shrinks to.
pub const MIN_AREA: f32 = 0.1;
/// Least peak cover the cloudy area is measured against: below it a cell's footprint shrinks with
/// its cover instead of jumping to the whole cell. At a cloud's very edge the cover is the small
/// difference of two larger numbers; with a floor of 1e-3 a footprint went from a tenth to the
/// whole cell as the cover passed 1e-4 to 1e-3 (in a fiftieth of a second at 15 m/s wind), and
/// rounding differences of the GPU and CPU were amplified a thousandfold there.
pub const AREA_PEAK_FLOOR: f32 = 0.05;
/// Particles lighter than this (density × morph) are dropped.
pub const MIN_DENSITY: f32 = 1e-3;
/// Flag bit: the particle's bounding sphere meets the camera frustum.
pub const FLAG_VISIBLE: u32 = 1;

/// The anatomy of one cloud type (`clouds.type`): how a cell's particles stack into a cumulus.
///
/// A cell's cover comes from its excess e = local cover − detail value (see [`FieldParams`]):
/// cloud where e > 0, cover c = sat(e / `COVER_SOFTNESS`). The column then rises to
/// max(c, L·sat(e / `dome_depth`)) of the L layers, so it is one layer at the cloud's edge and
/// full height where the excess exceeds `dome_depth`: a small depth gives flat tops, a large one
/// domes and towers over the cloud's middle. Every base particle sits on the layer's base (its
/// lowest point at the base altitude) and is flattened to `base_flatness` layer heights: flat
/// bases at the condensation level. Particles shrink toward the layer's top by `top_taper`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeProfile {
    /// Cover excess over which a column grows to the layer's full height.
    pub dome_depth: f32,
    /// Horizontal semi-axis of a full-size particle, in cell sizes: neighbours overlap.
    pub horizontal_spread: f32,
    /// Vertical semi-axis of a full-size base particle, in layer heights.
    pub base_flatness: f32,
    /// Horizontal size of a particle in the layer's top layer relative to one in its base.
    pub top_taper: f32,
}

impl ShapeProfile {
    #[must_use]
    pub fn of(cloud_type: CloudType) -> Self {
        match cloud_type {
            CloudType::Humilis => Self { dome_depth: 0.25, horizontal_spread: 0.8, base_flatness: 0.4, top_taper: 0.8 },
            CloudType::Mediocris => {
                Self { dome_depth: 0.35, horizontal_spread: 0.75, base_flatness: 0.5, top_taper: 0.75 }
            }
            CloudType::Congestus => {
                Self { dome_depth: 0.6, horizontal_spread: 0.75, base_flatness: 0.5, top_taper: 0.4 }
            }
            CloudType::Stratocumulus => {
                Self { dome_depth: 0.5, horizontal_spread: 0.85, base_flatness: 0.45, top_taper: 1.0 }
            }
        }
    }

    /// As the GPU's uniform holds it.
    #[must_use]
    pub fn to_array(&self) -> [f32; 4] {
        [self.dome_depth, self.horizontal_spread, self.base_flatness, self.top_taper]
    }
}

/// One particle as the GPU stores it (64 bytes, the WGSL `Particle` of `field_types.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Particle {
    /// Centre, world metres (x east, y up, z south; the planet's centre at (0, −R, 0)).
    pub center: [f32; 3],
    /// Density scale in [0, 1] (times the layer's extinction in shading).
    pub density: f32,
    /// Semi-axes along the particle's local (tangent east, vertical, tangent south), metres.
    pub semi_axes: [f32; 3],
    /// LOD morph weight in [0, 1]: multiplies the density.
    pub morph: f32,
    /// Rotation from particle space to world (x, y, z, w): the local vertical frame turned by a
    /// random azimuth.
    pub rotation: [f32; 4],
    /// `Lattice::id` of the slot.
    pub id: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// The other particles along the sun's ray through this one (written by light occlusion; 0
    /// here: an isolated particle): their optical depth toward the sun, and the bits of two f16
    /// (WGSL `pack2x16float`) holding the same toward and away from the sun weighted by
    /// nearness, the cloud the particle exchanges diffused light with
    /// ([`super::occlusion::particle_sun_optical_depth`], [`super::transport`]).
    pub sun_optical_depth: [f32; 2],
}

impl Particle {
    /// A visible, unrotated, fully grown sphere of `radius` metres at `center` with `density`
    /// (id 0, no optical depth yet): the particle hand-made test scenes and
    /// `Renderer::prepare_with_particles` callers start from.
    #[must_use]
    pub fn sphere(center: Vec3, radius: f32, density: f32) -> Self {
        Self {
            center: center.to_array(),
            density,
            semi_axes: [radius; 3],
            morph: 1.0,
            rotation: Quat::IDENTITY.to_array(),
            id: 0,
            flags: FLAG_VISIBLE,
            sun_optical_depth: [0.0; 2],
        }
    }

    /// Largest semi-axis: the bounding sphere's radius.
    #[must_use]
    pub fn radius(&self) -> f32 {
        self.semi_axes[0].max(self.semi_axes[1]).max(self.semi_axes[2])
    }
}

/// Six planes `n·p + w >= 0` inside (world metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frustum {
    pub planes: [Vec4; 6],
}

impl Frustum {
    /// The camera frustum: apex `eye`, orthonormal `forward`, `right`, `up`, tangents of the half
    /// angles, far plane at `far`.
    #[must_use]
    pub fn perspective(eye: Vec3, forward: Vec3, right: Vec3, up: Vec3, tan_half: Vec2, far: f32) -> Self {
        let plane = |n: Vec3| {
            let n = n.normalize();
            n.extend(-n.dot(eye))
        };
        Self {
            planes: [
                plane(forward * tan_half.x + right),
                plane(forward * tan_half.x - right),
                plane(forward * tan_half.y + up),
                plane(forward * tan_half.y - up),
                plane(forward),
                (-forward).extend(forward.dot(eye) + far),
            ],
        }
    }

    /// Everything passes.
    #[must_use]
    pub fn everything() -> Self {
        Self { planes: [Vec4::new(0.0, 0.0, 0.0, 1.0); 6] }
    }

    /// Whether a sphere meets the frustum (conservative near the corners).
    #[must_use]
    pub fn meets_sphere(&self, c: Vec3, r: f32) -> bool {
        self.planes.iter().all(|p| p.truncate().dot(c) + p.w >= -r)
    }

    /// Whether a sphere swept from `c` along `-toward_sun · length` meets the frustum: the
    /// particle can shadow something inside it (conservative, plane by plane).
    #[must_use]
    pub fn meets_swept_sphere(&self, c: Vec3, r: f32, toward_sun: Vec3, length: f32) -> bool {
        let e = c - toward_sun * length;
        self.planes.iter().all(|p| (p.truncate().dot(c) + p.w).max(p.truncate().dot(e) + p.w) >= -r)
    }
}

/// A cell's cover, shared by the particles of its column.
struct CellCover {
    ring: u32,
    /// World cell index and centre (x, z), metres.
    cell: IVec2,
    centre: Vec2,
    morph: f32,
    /// Cloudy fraction of the cell over its peak cover, and the cloud's centroid in cells.
    area: f32,
    centroid: Vec2,
    /// Height of the column in layers (see [`ShapeProfile`]).
    column: f32,
}

/// One particle before it is placed on the curved world: ground point (x, z), height above the
/// base, semi-axes and density (metres), and its turn about the local vertical in turns.
#[derive(Debug, Clone, Copy)]
struct Shape {
    ground: Vec2,
    height: f32,
    horizontal: f32,
    vertical: f32,
    density: f32,
    azimuth: f32,
}

/// Everything generation reads (the GPU pass gets the same values as a uniform).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldParams {
    pub lattice: Lattice,
    /// Camera (x, z) on the ground plane, metres: the lattice's centre.
    pub camera_ground: Vec2,
    pub planet_radius: f32,
    pub altitude: f32,
    pub thickness: f32,
    pub coverage: f32,
    pub seed: u32,
    pub profile: ShapeProfile,
    /// World extent of one user weather-map repeat (unused for the procedural one).
    pub weather_extent: f32,
    /// Drift of each map by the wind, in its own periods, wrapped to [0, 1) (computed in f64 so
    /// long times keep their precision): detail, weather.
    pub detail_offset: Vec2,
    pub weather_offset: Vec2,
    /// Shape-noise texture-space offset: the wind's drift (x, z) and the evolution phase (y).
    pub shape_offset: Vec3,
    /// The camera on the curved world, metres, and the farthest distance a particle can be.
    pub eye: Vec3,
    pub far: f32,
    pub frustum: Frustum,
    pub toward_sun: Vec3,
    /// How far toward the sun a particle may be from what it shadows, metres.
    pub shadow_reach: f32,
    /// Keep every slot (no density or frustum culling): for tests and lattice views.
    pub keep_all: bool,
}

/// Position on a spherical planet of the ground point (x, z) raised to altitude `h`, in world
/// metres: the point (x, R, z) projected radially onto the sphere of radius R + h (the mapping
/// of the atmosphere's camera), in a form free of cancellation near the origin.
#[must_use]
pub fn curved_position(ground: Vec2, h: f32, planet_radius: f32) -> Vec3 {
    let rho2 = ground.length_squared();
    let len = (rho2 + planet_radius * planet_radius).sqrt();
    let scale = (planet_radius + h) / len;
    // y = (R + h)·R/len − R = h·R/len − R·ρ²/(len·(len + R)).
    let y = h * planet_radius / len - planet_radius * rho2 / (len * (len + planet_radius));
    Vec3::new(ground.x * scale, y, ground.y * scale)
}

/// The local vertical at ground point (x, z).
#[must_use]
pub fn local_up(ground: Vec2, planet_radius: f32) -> Vec3 {
    Vec3::new(ground.x, planet_radius, ground.y).normalize()
}

/// Rotation taking +y to the unit vector `up` (the shortest arc), as written in WGSL.
#[must_use]
pub fn arc_from_y(up: Vec3) -> Quat {
    // q = normalize(1 + y·up, y × up), y × up = (up.z, 0, −up.x).
    let q = Vec4::new(up.z, 0.0, -up.x, 1.0 + up.y).normalize();
    Quat::from_xyzw(q.x, q.y, q.z, q.w)
}

fn saturate(x: f32) -> f32 {
    x.clamp(0.0, 1.0)
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

impl FieldParams {
    /// The field of `scene`'s cloud layer seen by its camera. `aspect` is the image's
    /// width / height.
    #[must_use]
    pub fn new(scene: &Scene, aspect: f32) -> Self {
        let clouds = &scene.clouds;
        let lattice = lattice_of(clouds);
        let cam = &scene.camera;
        let planet_radius = scene.atmosphere.planet_radius_m;
        let camera_ground = Vec2::new(cam.position_m[0], cam.position_m[2]);
        let eye = curved_position(camera_ground, cam.position_m[1], planet_radius);
        let (forward, right, up) = cam.basis();
        let tan_y = cam.tan_half_fov_y();
        let reach = lattice.reach();
        let far = reach * std::f32::consts::SQRT_2 + clouds.altitude_m + clouds.thickness_m;
        let frustum = Frustum::perspective(eye, forward, right, up, Vec2::new(tan_y * aspect, tan_y), far);
        let toward_sun = scene.sun.direction();
        let top = clouds.altitude_m + clouds.thickness_m;
        let shadow_reach = (top / toward_sun.y.max(0.05)).min(2.0 * reach);
        let t = f64::from(clouds.time_s);
        let [wx, wz] = clouds.wind_velocity();
        let drift = |period: f64| {
            let wrap = |v: f64| (v / period).rem_euclid(1.0) as f32;
            Vec2::new(wrap(f64::from(wx) * t), wrap(f64::from(wz) * t))
        };
        let shape = drift(f64::from(SHAPE_PERIOD_M));
        let cells = f64::from(crate::noise::NOISE_SIZE / crate::noise::LATTICE_STEP);
        let phase = (f64::from(clouds.evolution_speed) * t / EVOLUTION_PERIOD_S / cells).rem_euclid(1.0) as f32;
        Self {
            lattice,
            camera_ground,
            planet_radius,
            altitude: clouds.altitude_m,
            thickness: clouds.thickness_m,
            coverage: clouds.coverage,
            seed: clouds.seed,
            profile: ShapeProfile::of(clouds.cloud_type),
            weather_extent: clouds.weather_map_extent_m,
            detail_offset: drift(f64::from(DETAIL_PERIOD_M)),
            weather_offset: drift(f64::from(if clouds.weather_map.is_some() {
                clouds.weather_map_extent_m
            } else {
                WEATHER_PERIOD_M
            })),
            shape_offset: Vec3::new(shape.x, phase, shape.y),
            eye,
            far,
            frustum,
            toward_sun,
            shadow_reach,
            keep_all: false,
        }
    }

    /// Cover excess at ground point `p` (x, z): local cover minus the detail value, cloud where
    /// positive (see [`ShapeProfile`]).
    fn excess(&self, maps: &CoverageMaps, noise: &NoiseVolume, p: Vec2) -> f32 {
        let local = if maps.user_weather {
            saturate(maps.weather.sample(p / self.weather_extent - self.weather_offset) * 2.0 * self.coverage)
        } else {
            saturate(
                self.coverage
                    + WEATHER_AMPLITUDE * (maps.weather.sample(p / WEATHER_PERIOD_M - self.weather_offset) - 0.5),
            )
        };
        let q = p / SHAPE_PERIOD_M;
        let evolving = noise.sample_trilinear(Vec3::new(q.x, 0.0, q.y) - self.shape_offset);
        let detail =
            maps.detail.sample(p / DETAIL_PERIOD_M - self.detail_offset) + EVOLUTION_AMPLITUDE * (evolving - 0.5);
        local - detail
    }

    /// The user map's cloud height at ground point `p`, the fraction of the layers a column may
    /// grow to (1 without one; see `CoverageMaps::height`).
    fn height(&self, maps: &CoverageMaps, p: Vec2) -> f32 {
        maps.height.as_ref().map_or(1.0, |m| saturate(m.sample(p / self.weather_extent - self.weather_offset)))
    }

    /// The particle of slot (ring, i, j, layer), or `None` where there is none (in the ring's
    /// hole, too light, or culled).
    #[must_use]
    pub fn particle(
        &self,
        maps: &CoverageMaps,
        noise: &NoiseVolume,
        ring: u32,
        i: u32,
        j: u32,
        layer: u32,
    ) -> Option<Particle> {
        let l = &self.lattice;
        if l.in_hole(ring, i, j) {
            return None;
        }
        let cell = self.cell_cover(maps, noise, ring, i, j)?;
        let shape = self.body(noise, &cell, layer)?;
        self.place(&cell, &shape, Lattice::id(ring, i, j, layer))
    }

    /// The cover of cell (i, j) of `ring`, or `None` where its morph weight is 0.
    fn cell_cover(&self, maps: &CoverageMaps, noise: &NoiseVolume, ring: u32, i: u32, j: u32) -> Option<CellCover> {
        let l = &self.lattice;
        let s = l.step(ring);
        let cell = l.cell(ring, i, j, self.camera_ground);
        let centre = l.centre(ring, cell);
        let morph = l.morph(ring, centre, self.camera_ground);
        if morph <= 0.0 && !self.keep_all {
            return None;
        }
        // Most of the lattice is out of the view and casts no shadow into it: tested before the
        // cover's samples are taken.
        if !self.keep_all && !self.column_may_be_kept(centre, s) {
            return None;
        }
        // Cover over n × n sub-samples of the cell: its mean (the cloudy area), its peak and
        // its centroid; and the peak excess (the tallest column).
        let n = (1u32 << ring).min(4);
        let (mut sum, mut peak, mut centroid, mut top) = (0.0f32, 0.0f32, Vec2::ZERO, f32::MIN);
        for a in 0..n {
            for b in 0..n {
                let offset = (Vec2::new(a as f32, b as f32) + Vec2::splat(0.5)) / n as f32 - Vec2::splat(0.5);
                let e = self.excess(maps, noise, centre + offset * s);
                let c = saturate(e / COVER_SOFTNESS);
                sum += c;
                peak = peak.max(c);
                centroid += c * offset;
                top = top.max(e);
            }
        }
        let centroid = if sum > 0.0 { centroid / sum } else { Vec2::ZERO };
        let area = (sum / (n * n) as f32 / peak.max(AREA_PEAK_FLOOR)).clamp(MIN_AREA, 1.0);
        let column = peak.max(l.layers as f32 * self.height(maps, centre) * saturate(top / self.profile.dome_depth));
        Some(CellCover { ring, cell, centre, morph, area, centroid, column })
    }

    /// A sphere (centre, radius) round every particle the cell at `centre` (ring step `s`) can
    /// emit: their ground positions lie within 0.625 s of the cell's centre per axis (the cover's
    /// centroid, within 0.375 s, and the jitter), their centres within the layer, their radii at
    /// most 1.38 spread s ([`Self::body`]'s size, spread and random scale); the margin covers
    /// the planet's curvature across the cell (under 0.01 s at 60 km).
    fn column_bound(&self, centre: Vec2, s: f32) -> (Vec3, f32) {
        let c = curved_position(centre, self.altitude + 0.5 * self.thickness, self.planet_radius);
        let reach = Vec2::new(0.625 * std::f32::consts::SQRT_2 * s, 0.5 * self.thickness).length();
        (c, reach + 1.38 * self.profile.horizontal_spread * s + 0.05 * s + 50.0)
    }

    /// Whether any particle of the cell at `centre` can be kept: its column's bound meets the
    /// view or casts a shadow into it. Holding every particle's own sphere, it culls none that
    /// [`Self::place`] would keep.
    fn column_may_be_kept(&self, centre: Vec2, s: f32) -> bool {
        let (c, r) = self.column_bound(centre, s);
        self.frustum.meets_sphere(c, r) || self.frustum.meets_swept_sphere(c, r, self.toward_sun, self.shadow_reach)
    }

    /// Per-slot random numbers from the world cell, ring, layer and seed.
    fn slot_random(&self, cell: &CellCover, layer: u32) -> [f32; 5] {
        let key = pcg_hash(
            self.seed ^ pcg_hash(cell.cell.x as u32 ^ pcg_hash(cell.cell.y as u32 ^ pcg_hash(cell.ring | layer << 8))),
        );
        [0, 1, 2, 3, 4].map(|k| unit(pcg_hash(key ^ k)))
    }

    /// Particle `layer` of a cell's column (before culling), `None` above the column's top.
    fn body(&self, noise: &NoiseVolume, cell: &CellCover, layer: u32) -> Option<Shape> {
        let presence = saturate(cell.column - layer as f32);
        if presence <= 0.0 && !self.keep_all {
            return None;
        }
        let u = self.slot_random(cell, layer);
        let s = self.lattice.step(cell.ring);
        let layers = self.lattice.layers as f32;
        let layer_height = self.thickness / layers;
        let mid = (layer as f32 + 0.5) * layer_height + (u[1] - 0.5) * 0.25 * layer_height;
        let q = cell.centre / SHAPE_PERIOD_M;
        let shape = noise.sample_trilinear(Vec3::new(q.x, mid / SHAPE_PERIOD_M, q.y) - self.shape_offset);
        let density = presence * lerp(0.5, 1.0, shape);
        // A coarse cell partly under cloud gets a smaller particle over its cloudy part, not a
        // thinner one over all of it: opaque clouds covering a fraction of the cell let the
        // rest of the light through, a thin veil over the whole cell would not.
        let footprint = cell.area.sqrt();
        let size = lerp(0.4, 1.0, saturate(presence / 0.5)) * lerp(0.8, 1.2, shape);
        let profile = &self.profile;
        let taper = lerp(1.0, profile.top_taper, layer as f32 / (layers - 1.0).max(1.0));
        let horizontal = profile.horizontal_spread * s * lerp(0.85, 1.15, u[0]) * size * footprint * taper;
        // Base particles are flattened and rest on the base; the others stack above.
        let (vertical, height) = if layer == 0 {
            let vertical = (profile.base_flatness * layer_height * size).min(horizontal);
            (vertical, vertical)
        } else {
            ((VERTICAL_SPREAD * layer_height * size).min(horizontal), mid)
        };
        let ground =
            cell.centre + (cell.centroid + (Vec2::new(u[2], u[3]) - Vec2::splat(0.5)) * JITTER * footprint) * s;
        Some(Shape { ground, height, horizontal, vertical, density, azimuth: u[4] })
    }

    /// The particle of `shape` in the world, `None` where too light or culled.
    fn place(&self, cell: &CellCover, shape: &Shape, id: u32) -> Option<Particle> {
        let center = curved_position(shape.ground, self.altitude + shape.height, self.planet_radius);
        let up = local_up(shape.ground, self.planet_radius);
        let rotation = arc_from_y(up) * Quat::from_rotation_y(std::f32::consts::TAU * shape.azimuth);
        let radius = shape.horizontal.max(shape.vertical);
        let visible = self.frustum.meets_sphere(center, radius);
        if !self.keep_all
            && (shape.density * cell.morph < MIN_DENSITY
                || !(visible || self.frustum.meets_swept_sphere(center, radius, self.toward_sun, self.shadow_reach)))
        {
            return None;
        }
        Some(Particle {
            center: center.to_array(),
            density: shape.density,
            semi_axes: [shape.horizontal, shape.vertical, shape.horizontal],
            morph: cell.morph,
            rotation: rotation.to_array(),
            id,
            flags: if visible { FLAG_VISIBLE } else { 0 },
            sun_optical_depth: [0.0; 2],
        })
    }

    /// Every particle of the frame, by id.
    #[must_use]
    pub fn generate(&self, maps: &CoverageMaps, noise: &NoiseVolume) -> Vec<Particle> {
        let l = &self.lattice;
        let mut out = Vec::new();
        for layer in 0..l.layers {
            for ring in 0..l.rings {
                for j in 0..l.dim() {
                    for i in 0..l.dim() {
                        out.extend(self.particle(maps, noise, ring, i, j, layer));
                    }
                }
            }
        }
        out.sort_by_key(|p| p.id);
        out
    }
}

/// Altitudes (m) between which every particle of `clouds` lies: from the base, on which the base
/// particles rest, to the top layer's highest centre (its middle + an eighth of its height, see
/// [`FieldParams::particle`]) plus the largest vertical semi-axis. The ray-march baseline
/// marches this shell.
#[must_use]
pub fn layer_shell(clouds: &Clouds) -> [f32; 2] {
    let layer_height = clouds.thickness_m / clouds.layers as f32;
    let vertical = VERTICAL_SPREAD * layer_height * 1.2;
    let highest = clouds.thickness_m - 0.375 * layer_height;
    [clouds.altitude_m, clouds.altitude_m + highest + vertical]
}

/// The largest semi-axis any particle of `lattice` can have: the outer ring's full-size
/// horizontal axis at the widest spread of any cloud type and the largest random and noise
/// scales (see [`FieldParams::particle`]).
#[must_use]
pub fn max_semi_axis(lattice: &Lattice) -> f32 {
    let widest = CloudType::ALL.iter().map(|&t| ShapeProfile::of(t).horizontal_spread).fold(0.0, f32::max);
    widest * lattice.step(lattice.rings - 1) * 1.15 * 1.2
}

/// The lattice of a cloud layer.
#[must_use]
pub fn lattice_of(clouds: &Clouds) -> Lattice {
    Lattice { rings: clouds.rings, inner: clouds.cells_per_ring, layers: clouds.layers, cell_size: clouds.cell_size_m }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curved_position_is_on_the_sphere() {
        let r = 6_360_000.0;
        for (g, h) in [(Vec2::ZERO, 1500.0), (Vec2::new(40_000.0, -25_000.0), 2000.0), (Vec2::new(1e6, 0.0), 10.0)] {
            let p = curved_position(g, h, r);
            let from_centre = (p.as_dvec3() + glam::DVec3::new(0.0, f64::from(r), 0.0)).length();
            assert!((from_centre - f64::from(r + h)).abs() < 1.0, "{g} {h}: {from_centre}");
        }
        // Near the origin the world is flat.
        assert!((curved_position(Vec2::new(100.0, 50.0), 1000.0, r) - Vec3::new(100.0, 1000.0, 50.0)).length() < 0.05);
    }

    #[test]
    fn every_particle_lies_in_its_column_bound() {
        // The cull before the cover's samples (column_may_be_kept) may drop a cell only if none
        // of its particles could be kept: each particle's sphere lies in its cell's bound, for
        // every cloud type, ring and layer.
        for cloud_type in CloudType::ALL {
            let mut scene = Scene::default();
            scene.clouds.cloud_type = cloud_type;
            scene.clouds.coverage = 0.9;
            let maps = CoverageMaps::new(&scene.clouds).unwrap();
            let noise = NoiseVolume::new(scene.clouds.seed);
            let mut params = FieldParams::new(&scene, 1.0);
            params.keep_all = true;
            let l = params.lattice;
            let mut checked = 0;
            for ring in 0..l.rings {
                for j in (0..l.dim()).step_by(3) {
                    for i in (0..l.dim()).step_by(3) {
                        let centre = l.centre(ring, l.cell(ring, i, j, params.camera_ground));
                        let (c, r) = params.column_bound(centre, l.step(ring));
                        for layer in 0..l.layers {
                            let Some(p) = params.particle(&maps, &noise, ring, i, j, layer) else { continue };
                            let radius = p.semi_axes.iter().copied().fold(0.0, f32::max);
                            let out = (Vec3::from(p.center) - c).length() + radius - r;
                            assert!(out <= 0.0, "{cloud_type:?} ring {ring} ({i}, {j}) layer {layer}: {out} m outside");
                            checked += 1;
                        }
                    }
                }
            }
            assert!(checked > 1000, "{checked}");
        }
    }

    #[test]
    fn arc_turns_y_to_up() {
        let up = Vec3::new(0.1, 0.99, -0.05).normalize();
        assert!((arc_from_y(up) * Vec3::Y - up).length() < 1e-6);
    }

    #[test]
    fn frustum_contains_what_is_ahead() {
        let f = Frustum::perspective(Vec3::ZERO, Vec3::NEG_Z, Vec3::X, Vec3::Y, Vec2::new(1.0, 0.5), 1000.0);
        assert!(f.meets_sphere(Vec3::new(0.0, 0.0, -10.0), 0.1));
        assert!(!f.meets_sphere(Vec3::new(0.0, 0.0, 10.0), 0.1));
        assert!(!f.meets_sphere(Vec3::new(0.0, 100.0, -10.0), 1.0));
        // Above the view, but its shadow falls into it.
        assert!(f.meets_swept_sphere(Vec3::new(0.0, 100.0, -50.0), 1.0, Vec3::Y, 200.0));
        assert!(!f.meets_sphere(Vec3::new(0.0, 0.0, -1100.0), 1.0));
    }
}

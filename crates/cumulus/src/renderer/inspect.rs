//! What the last frame left in the renderer, read back for debug views and tests: the cloud
//! field's particles, the camera's tile lists, the light-space map, and (a CPU twin of the tile
//! pass's ray setup) the particle segments each cloud pixel's ray crosses. Every call blocks on
//! the GPU: none belongs on the frame path.

use super::Renderer;
use super::cloud_layer::camera_view;
use crate::Result;
use crate::gpu::readback::{read_buffer, read_texture_bytes};
use cumulus_core::field::{FieldParams, Particle};
use glam::Vec3;

/// The camera view's per-tile particle lists of the last frame.
pub struct TileLists {
    /// Pixels per tile side.
    pub tile_size: u32,
    /// Tiles across and down.
    pub tiles: [u32; 2],
    /// The cloud image size the tiles cover (the image size times `render.cloud_scale`).
    pub size: [u32; 2],
    /// Per tile, row-major: (first, end) into `particles`.
    ranges: Vec<[u32; 2]>,
    /// Indices into [`Renderer::read_particles`], per tile front to back.
    particles: Vec<u32>,
}

impl TileLists {
    /// Particles binned to tile (`x`, `y`), including any the bins had no room for.
    pub fn count(&self, x: u32, y: u32) -> u32 {
        let [first, end] = self.ranges[(y * self.tiles[0] + x) as usize];
        end.saturating_sub(first)
    }

    /// The particle indices of tile (`x`, `y`) the bins hold, front to back.
    pub fn particles(&self, x: u32, y: u32) -> &[u32] {
        let [first, end] = self.ranges[(y * self.tiles[0] + x) as usize];
        let end = (end as usize).min(self.particles.len());
        &self.particles[(first as usize).min(end)..end]
    }
}

/// The light view's map of optical depth toward the sun over the particles' light-space bounds.
pub struct LightMap {
    /// Texels per side.
    pub size: u32,
    /// Row-major optical depth (`exp(-tau)` is the direct sun's transmittance).
    pub optical_depth: Vec<f32>,
}

/// Particle segments per pixel of the cloud image.
pub struct SegmentCounts {
    pub size: [u32; 2],
    /// Row-major.
    pub counts: Vec<u32>,
}

impl Renderer {
    /// The cloud field's [kept, visible] particles of the last frame, read now (`[0, 0]` without
    /// clouds); [`Renderer::particle_counts`] gives them a frame or two late without blocking.
    pub fn read_particle_counts(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<[u32; 2]> {
        let Some(clouds) = &self.clouds else { return Ok([0, 0]) };
        let counts: Vec<u32> = bytemuck::pod_collect_to_vec(&read_buffer(device, queue, &clouds.field.counts, 0, 8)?);
        Ok([counts[0], counts[1]])
    }

    /// The cloud field's kept particles in buffer order (the order [`TileLists`] index); empty
    /// without clouds.
    pub fn read_particles(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<Particle>> {
        let Some(clouds) = &self.clouds else { return Ok(Vec::new()) };
        let kept = u64::from(self.read_particle_counts(device, queue)?[0]);
        if kept == 0 {
            return Ok(Vec::new());
        }
        let bytes = read_buffer(device, queue, &clouds.field.particles, 0, kept * crate::field::PARTICLE_BYTES)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    /// The camera's tile lists (`None` without clouds or before the first configured frame).
    pub fn read_tile_lists(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Option<TileLists>> {
        let Some((raster, size)) =
            self.clouds.as_ref().and_then(|c| c.raster.as_ref()).map(|r| (&r.rasterizer, r.size))
        else {
            return Ok(None);
        };
        let Some(bins) = raster.bins() else { return Ok(None) };
        let ranges: Vec<[u32; 2]> =
            bytemuck::pod_collect_to_vec(&read_buffer(device, queue, &bins.ranges, 0, 8 * u64::from(bins.tiles))?);
        let keys = ranges.iter().map(|r| r[1]).max().unwrap_or(0).min(bins.capacity);
        let particles = if keys == 0 {
            Vec::new()
        } else {
            bytemuck::pod_collect_to_vec(&read_buffer(device, queue, &bins.values, 0, 4 * u64::from(keys))?)
        };
        let tiles = crate::raster::tile_counts(size);
        Ok(Some(TileLists { tile_size: crate::raster::tile_size(size), tiles, size, ranges, particles }))
    }

    /// The light view's map (`None` without clouds).
    pub fn read_light_map(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Option<LightMap>> {
        let Some(clouds) = &self.clouds else { return Ok(None) };
        let map = &clouds.light.map;
        let optical_depth = bytemuck::pod_collect_to_vec(&read_texture_bytes(device, queue, map)?);
        Ok(Some(LightMap { size: map.size().width, optical_depth }))
    }

    /// Per pixel of the cloud image, the particle segments its ray crosses: the particles of its
    /// tile (as the tile pass reads them) whose ellipsoid the ray enters in front of the camera
    /// and before the ground. The tile pass also stops early behind opaque cloud, which this
    /// count does not: it is what a pixel would blend without the early stop. `None` without
    /// clouds or a frame.
    pub fn segments_per_pixel(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Option<SegmentCounts>> {
        let (Some(frame), Some(targets)) = (&self.frame, &self.targets) else { return Ok(None) };
        let Some(lists) = self.read_tile_lists(device, queue)? else { return Ok(None) };
        let particles = self.read_particles(device, queue)?;
        let scene = &frame.scene;
        let params = FieldParams::new(scene, targets.size[0] as f32 / targets.size[1] as f32);
        let view = camera_view(scene, &params, lists.size);
        let planet = scene.atmosphere.planet_radius_m;
        let centre = Vec3::new(0.0, -planet, 0.0);
        let size = lists.size;
        let mut counts = vec![0u32; (size[0] * size[1]) as usize];
        for y in 0..size[1] {
            for x in 0..size[0] {
                let dir = view.ray([x as f32 + 0.5, y as f32 + 0.5], size);
                let ground = ray_sphere_near(view.eye - centre, dir, planet).unwrap_or(f32::INFINITY);
                let crossing = lists
                    .particles(x / lists.tile_size, y / lists.tile_size)
                    .iter()
                    .filter_map(|&i| particles.get(i as usize))
                    .filter(|p| {
                        cumulus_core::field::occlusion::ray_ellipsoid(p, view.eye, dir)
                            .is_some_and(|(t0, t1)| t1.min(ground) > t0.max(0.0))
                    })
                    .count();
                counts[(y * size[0] + x) as usize] = crossing as u32;
            }
        }
        Ok(Some(SegmentCounts { size, counts }))
    }
}

/// Distance along the unit `dir` from `origin` (relative to a sphere's centre) to where it
/// first enters the sphere of `radius`, if it does ahead.
fn ray_sphere_near(origin: Vec3, dir: Vec3, radius: f32) -> Option<f32> {
    let b = origin.dot(dir);
    let c = origin.length_squared() - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

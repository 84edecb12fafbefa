//! The screen tile rasterizer: the camera view's binning (exact perspective bounds of the
//! ellipsoids into screen tiles of [`tile_size`], sorted nearest first on the GPU) and the per-tile
//! compute pass that shades every particle per pixel from the precomputed LUTs and blends them
//! as volumes (`raster.wgsl`). Output: cloud radiance and transmittance (RGBA16F: cloud radiance
//! stays below the f16 limit of 65504 cd/m^2 but for the sun's glow through thin cloud at a high
//! sun, where it is clamped there, and 8-bit display needs no more) and a
//! representative cloud depth (R32F) per pixel, which the compose pass composes.

use crate::Result;
use crate::binning::bins::{TileBins, TileOrder};
use crate::field::CloudField;
use crate::gpu::{ComputeShader, Timer};
use crate::lut::ParticleLuts;
use bytemuck::{Pod, Zeroable};
use cumulus_core::phase::PhaseFunction;
use glam::Vec3;
use std::cell::Cell;

/// The clouds' radiance + transmittance target.
pub const CLOUD_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Format of the clouds' depth target: kilometres in red (cloud_depth.wgsl).
/// A filterable format, so the compose pass gathers a pixel's four texels' depths in one
/// lookup; of those WebGPU can store to, the 16-bit float one (its other channels unused).
pub const CLOUD_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Pixels per tile side (WGSL `TILE_SIZE`, the tile passes' workgroup size) for a cloud target
/// of `size`: 8, or 4 below 180 rows. Every pixel of a tile tests every particle of the tile's
/// list, so with tiles of a fixed pixel size a target of half the resolution has a quarter of
/// the tiles, each with about four times the particles (those smaller than a tile), and costs
/// about as much; smaller tiles on small targets keep the lists as long as at the next size up.
/// Measured on the software GPU (default scene, raster pass ms at 320x180 / 640x360 / 1280x720
/// / 1920x1080 images, clouds at half resolution): 16 x 16 tiles 139 / 178 / 338 / 598, 8 x 8
/// 51 / 94 / 258 / 532, 4 x 4 42 / 117 / 388 / 695.
pub fn tile_size(size: [u32; 2]) -> u32 {
    if size[1] < 180 { 4 } else { 8 }
}

/// Tiles across and down a cloud target of `size`.
pub fn tile_counts(size: [u32; 2]) -> [u32; 2] {
    let tile = tile_size(size);
    [size[0].div_ceil(tile), size[1].div_ceil(tile)]
}

/// Workgroups of the tile pass across and down a cloud target of `size`: each covers 8 x 8
/// pixels (WGSL `GROUP_PIXELS`), one tile or 2 x 2 (raster.wgsl).
pub fn raster_groups(size: [u32; 2]) -> [u32; 2] {
    [size[0].div_ceil(8), size[1].div_ceil(8)]
}

/// The tile passes' define for `tile` pixels per side.
fn tile_define(tile: u32) -> [(&'static str, &'static str); 1] {
    [("TILE_SIZE_VALUE", if tile == 4 { "4u" } else { "8u" })]
}
/// The shading pass's smoothing grid (shared_light.wgsl's GRID_DIM, held to it by a test):
/// 256 x 16 x 256 cells of 250 m (64 km across, 4 km up), SMOOTH_GRID_WORDS u32 each
/// (shared_light.wgsl's GRID_WORDS, held to it by the same test).
const SMOOTH_GRID_DIM: [u64; 3] = [256, 16, 256];
/// Its near level, after it in the same buffer (shared_light.wgsl's NEAR_DIM): 128 x 48 x 128
/// cells of 62.5 m (8 km across, 3 km up).
const NEAR_GRID_DIM: [u64; 3] = [128, 48, 128];
const SMOOTH_GRID_WORDS: u64 = 3;
const SMOOTH_GRID_CELLS: u64 = SMOOTH_GRID_DIM[0] * SMOOTH_GRID_DIM[1] * SMOOTH_GRID_DIM[2]
    + NEAR_GRID_DIM[0] * NEAR_GRID_DIM[1] * NEAR_GRID_DIM[2];
const SMOOTH_GRID_BYTES: u64 = SMOOTH_GRID_CELLS * SMOOTH_GRID_WORDS * 4;
/// The resolve pass's workgroup (shared_light_resolve.wgsl: one invocation per cell of both
/// levels).
const RESOLVE_GROUP: u64 = 64;
// Its one-dimensional dispatch stays within WebGPU's workgroups per dimension.
const _: () = assert!(SMOOTH_GRID_CELLS.div_ceil(RESOLVE_GROUP) <= 65_535);

/// Bytes of one particle's `ParticleShading` (raster_luts.wgsl).
const SHADING_BYTES: u64 = 32;

/// Most open segments a pixel can keep (WGSL `MAX_PENDING`).
pub const MAX_PENDING: u32 = 4;

/// How overlapping particles are merged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Blending {
    /// Volume-aware blending keeping up to this many open segments per pixel (1..=4).
    Volume(u32),
    /// Conventional alpha blending of the same shaded particles, nearest first.
    Alpha,
    /// The brute-force baseline: a ray march through the summed density field with a shadow
    /// march at every step (`raymarch.wgsl`).
    Raymarch { view_steps: u32, shadow_steps: u32, octaves: u32, shell_m: [f32; 2] },
}

/// WGSL `RaymarchParams` (raymarch.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RaymarchParams {
    pub view_steps: u32,
    pub shadow_steps: u32,
    pub density_model: u32,
    /// Scattering octaves summed (1: single scattering alone).
    pub octaves: u32,
    pub phase: [f32; 4],
    /// Altitudes (m) of the shell the particles lie in: the march covers the ray's part in it.
    pub shell_m: [f32; 2],
    /// The phase function's mean cosine (the octaves' lobes are Henyey–Greenstein with it).
    pub mean_cosine: f32,
    pub _pad: u32,
}

/// WGSL `RasterUniform` (raster_common.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RasterUniform {
    pub eye: [f32; 3],
    pub tile_size: u32,
    pub right: [f32; 3],
    pub tiles_x: u32,
    pub up: [f32; 3],
    pub tiles_y: u32,
    pub forward: [f32; 3],
    pub depth_bits: u32,
    pub tan_half: [f32; 2],
    pub size: [u32; 2],
    pub far: f32,
    pub capacity: u32,
    pub extinction: f32,
    pub pending: u32,
    /// The cloud layer's base altitude, where the shading pass's smoothing grid starts.
    pub layer_base_m: f32,
    /// The weights of the particles' light terms the tile pass draws (`render.light_term`):
    /// the sun's beam, the diffused sunlight, the sky's and the ground's light.
    pub term_beam: f32,
    pub term_diffused_sun: f32,
    pub term_sky_ground: f32,
    /// The light pass's nearness length (`field::occlusion::nearness_length`), with which the
    /// shading pass weights the cloud under each particle; 0 without occlusion (no cloud
    /// dims or lights another).
    pub diffusion_length_m: f32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// WGSL `RasterLuts` (raster.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RasterLuts {
    pub od_dim: [f32; 4],
    pub phase: [f32; 4],
    pub mean_fill: f32,
    /// The phase function's mean cosine and forward-peak fraction (field::transport).
    pub mean_cosine: f32,
    pub forward_fraction: f32,
    pub _pad: f32,
    pub scattering_size: [u32; 4],
    pub tau_min: f32,
    pub _pad2: [f32; 3],
}

/// The camera view of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraView {
    pub eye: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// Tangents of the half field of view, horizontal and vertical.
    pub tan_half: [f32; 2],
    /// Farthest cloud distance, metres (sets the depth keys' range).
    pub far: f32,
}

impl CameraView {
    /// The unit view ray through `pixel` (y down) of an image of `size`: the CPU twin of
    /// `camera_ray` in raster_common.wgsl.
    pub fn ray(&self, pixel: [f32; 2], size: [u32; 2]) -> Vec3 {
        let ndc = [2.0 * pixel[0] / size[0] as f32 - 1.0, 1.0 - 2.0 * pixel[1] / size[1] as f32];
        (self.forward + ndc[0] * self.tan_half[0] * self.right + ndc[1] * self.tan_half[1] * self.up).normalize()
    }
}

/// Cloud targets at one image size.
struct Targets {
    size: [u32; 2],
    cloud: wgpu::Texture,
    depth: wgpu::Texture,
    cloud_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    bins: TileBins,
    bin_group: wgpu::BindGroup,
    /// The light each particle slot receives (`ParticleShading`, raster_luts.wgsl), written by
    /// the particle shading pass, read by the tile pass.
    shading: wgpu::Buffer,
    shading_group: wgpu::BindGroup,
    /// The particles' diffused sunlight and beam splatted into a camera-centred grid by the
    /// shading pass, made a volume by the resolve pass and read back by the smoothing dispatch
    /// (particle_shading.wgsl), cleared each frame.
    smooth_grid: wgpu::Buffer,
    /// The grid's sums as a filterable volume (shared_light_resolve.wgsl), which the tile pass
    /// samples where each pixel sees a particle, and the resolve pass's bindings.
    shared_volume: wgpu::Texture,
    /// The near level's volume.
    near_volume: wgpu::Texture,
    resolve_group: wgpu::BindGroup,
    raymarch_group: wgpu::BindGroup,
    /// The tile pass's group 1, one per slice of the tile lists (each binds its `RasterSlice`).
    raster_groups: Vec<wgpu::BindGroup>,
    /// The `RasterSlice` uniforms, one per aligned offset.
    _slice_uniforms: wgpu::Buffer,
    /// [x, y, z] workgroups per slice, written by `raster_slices.wgsl` each frame.
    slice_args: wgpu::Buffer,
    slice_params: wgpu::Buffer,
    slices_group: wgpu::BindGroup,
    /// What pixels carry from one slice to the next (3 words each; one word with one slice).
    carry: wgpu::Buffer,
}

/// WGSL `RasterSlice` (raster.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
struct RasterSlice {
    first: u32,
    count: u32,
    carry_in: u32,
    carry_out: u32,
}

/// Most particles of one tile's list that one dispatch of the tile pass walks. The lists are
/// walked in slices, one dispatch each, so no invocation runs unboundedly long. On the software
/// GPU (Mesa llvmpipe) an invocation is cut off after 65,535 loop iterations, and a pixel spends
/// up to about 30 of them on each particle it shades (raster.wgsl), so its slices are short; on
/// a hardware GPU a slice bounds one dispatch's time (devices are reset after seconds), and
/// lists shorter than it (the default scene at every size) blend in one slice, exactly.
pub fn slice_particles(device: &wgpu::Device) -> u32 {
    if device.adapter_info().device_type == wgpu::DeviceType::Cpu { 1 << 11 } else { 1 << 16 }
}

/// The caller-depth groups of the tile pass and the ray march ([`Rasterizer::bind_caller`]).
#[derive(Clone)]
pub struct CallerGroups {
    raster: wgpu::BindGroup,
    raymarch: wgpu::BindGroup,
}

pub struct Rasterizer {
    uniform: wgpu::Buffer,
    luts_uniform: wgpu::Buffer,
    bin_pass: ComputeShader,
    /// The shading pass's three dispatches (particle_shading.wgsl's `STEP`), on the same
    /// layouts: the grid's weights and beams, its diffused light, the particles' shading.
    shading_pass: ComputeShader,
    light_pass: ComputeShader,
    smoothing_pass: ComputeShader,
    /// Turns the grid's fixed-point sums into the volume the tile pass samples.
    resolve_pass: ComputeShader,
    raster_pass: ComputeShader,
    slices_pass: ComputeShader,
    raymarch_pass: ComputeShader,
    /// The tile pass and the ray march on 4 x 4 tiles (on the same layouts), built when a
    /// target first needs them.
    small_tiles: Option<(ComputeShader, ComputeShader)>,
    raymarch_params: wgpu::Buffer,
    density_model: u32,
    phase: [f32; 4],
    mean_cosine: f32,
    atmosphere_group: wgpu::BindGroup,
    shading_atmosphere_group: wgpu::BindGroup,
    raymarch_atmosphere_group: wgpu::BindGroup,
    targets: Option<Targets>,
    blending: Blending,
    /// The camera uniform last uploaded, and the one the tile lists in the bins were sorted
    /// for (none since the bins were made): when they are equal and the particles are those of
    /// the last frame, the lists are too, and the binning and its sort are not recorded again.
    uploaded: Cell<Option<RasterUniform>>,
    sorted_for: Cell<Option<RasterUniform>>,
}

/// Tile keys per lattice slot the camera bins start with (they grow on overflow, see
/// `Renderer::configure` and `Renderer::grow_overflowed`): the default scene at 1920x1080 needs 0.8 per slot (43,547
/// keys for 52,992 slots); views from inside or into the layer need more and grow the bins once,
/// where starting at the worst case would hold ten times what most frames use.
const KEYS_PER_SLOT: u32 = 1;

impl Rasterizer {
    pub fn new(
        device: &wgpu::Device,
        atmosphere: &crate::atmosphere::AtmosphereResources,
        luts: &ParticleLuts,
        phase: &PhaseFunction,
        mean_fill: f32,
    ) -> Self {
        let bin_pass = ComputeShader::new(device, "camera_bin");
        let shading_pass = ComputeShader::new(device, "particle_shading");
        let mut light_pass = shading_pass.sibling(device, &[("SHADING_STEP_VALUE", "1u")]);
        light_pass.name = "particle_grid_light";
        let mut smoothing_pass = shading_pass.sibling(device, &[("SHADING_STEP_VALUE", "2u")]);
        smoothing_pass.name = "particle_smoothing";
        let resolve_pass = ComputeShader::new(device, "shared_light_resolve");
        let raster_pass = ComputeShader::new(device, "raster");
        let slices_pass = ComputeShader::new(device, "raster_slices");
        let raymarch_pass = ComputeShader::new(device, "raymarch");
        let raymarch_params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.raymarch"),
            size: std::mem::size_of::<RaymarchParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let atmosphere_group = atmosphere.bind_group0(device, &raster_pass);
        let shading_atmosphere_group = atmosphere.bind_group0(device, &shading_pass);
        let raymarch_atmosphere_group = atmosphere.bind_group0(device, &raymarch_pass);
        use wgpu::util::DeviceExt;
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.uniform"),
            size: std::mem::size_of::<RasterUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let od = luts.optical_depth.settings.resolution;
        let s = &luts.scattering.settings;
        let transport = cumulus_core::field::transport::TransportParams::new(phase.mean_cosine() as f32, 1.0);
        let lut_values = RasterLuts {
            od_dim: od.map(|n| n as f32),
            phase: phase.gpu_params(),
            mean_fill,
            mean_cosine: transport.mean_cosine,
            forward_fraction: transport.forward_fraction,
            _pad: 0.0,
            scattering_size: [s.surface[0], s.surface[1], s.surface[2], s.levels],
            tau_min: s.tau_min,
            _pad2: [0.0; 3],
        };
        let luts_uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cumulus.raster.luts"),
            contents: bytemuck::bytes_of(&lut_values),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        Self {
            uniform,
            luts_uniform,
            bin_pass,
            shading_pass,
            light_pass,
            smoothing_pass,
            resolve_pass,
            raster_pass,
            slices_pass,
            raymarch_pass,
            small_tiles: None,
            raymarch_params,
            density_model: cumulus_core::particle::density_model_index(luts.optical_depth.settings.density_model),
            phase: phase.gpu_params(),
            mean_cosine: phase.mean_cosine() as f32,
            atmosphere_group,
            shading_atmosphere_group,
            raymarch_atmosphere_group,
            targets: None,
            blending: Blending::Volume(2),
            uploaded: Cell::new(None),
            sorted_for: Cell::new(None),
        }
    }

    /// (Re)creates the targets and camera bins for `size`, binding `field`'s particles and
    /// `luts`; `capacity` tile keys (0: the default for the field).
    #[allow(clippy::too_many_arguments)]
    pub fn resize(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        size: [u32; 2],
        field: &CloudField,
        light: &crate::light::LightOcclusion,
        luts: &ParticleLuts,
        capacity: u32,
    ) -> Result<()> {
        let tiles = tile_counts(size);
        if tile_size(size) == 4 && self.small_tiles.is_none() {
            let define = tile_define(tile_size(size));
            self.small_tiles =
                Some((self.raster_pass.sibling(device, &define), self.raymarch_pass.sibling(device, &define)));
        }
        let capacity =
            if capacity == 0 { field.lattice.slots().saturating_mul(KEYS_PER_SLOT).max(1 << 16) } else { capacity };
        let bins = TileBins::new(device, queue, tiles[0] * tiles[1], capacity, &field.particles, TileOrder::Radix)?;
        let cloud = crate::gpu::storage_texture_2d(device, "cumulus.raster.cloud", size, CLOUD_FORMAT);
        let depth = crate::gpu::storage_texture_2d(device, "cumulus.raster.depth", size, CLOUD_DEPTH_FORMAT);
        let (cloud_view, depth_view) = (cloud.create_view(&Default::default()), depth.create_view(&Default::default()));
        let linear = |label, mode| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: mode,
                address_mode_v: mode,
                address_mode_w: mode,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            })
        };
        let scattering_sampler = linear("cumulus.raster.scattering_sampler", wgpu::AddressMode::ClampToEdge);
        let resources = [
            (0, self.uniform.as_entire_binding()),
            (1, field.particles.as_entire_binding()),
            (2, field.dispatch_args.as_entire_binding()),
            (3, bins.keys.as_entire_binding()),
            (4, bins.values.as_entire_binding()),
            (5, bins.key_count.as_entire_binding()),
            (7, bins.ranges.as_entire_binding()),
            (8, wgpu::BindingResource::TextureView(&cloud_view)),
            (9, wgpu::BindingResource::TextureView(&depth_view)),
            (10, self.luts_uniform.as_entire_binding()),
            (11, wgpu::BindingResource::TextureView(&luts.optical_depth.view)),
            (12, wgpu::BindingResource::Sampler(&luts.optical_depth.sampler)),
            (13, wgpu::BindingResource::TextureView(&luts.scattering.view)),
            (14, wgpu::BindingResource::Sampler(&scattering_sampler)),
            (15, light.uniform.as_entire_binding()),
            (16, light.bounds.as_entire_binding()),
            (17, light.bins.values.as_entire_binding()),
            (18, light.bins.ranges.as_entire_binding()),
            (19, wgpu::BindingResource::TextureView(&luts.optical_depth.noise_view)),
            (20, wgpu::BindingResource::Sampler(&luts.optical_depth.noise_sampler)),
            (21, self.raymarch_params.as_entire_binding()),
        ];
        // The tile lists' slices (raster.wgsl): their uniforms at aligned offsets of one
        // buffer, a group 1 for each, and the per-slice dispatch arguments.
        let slice_len = slice_particles(device);
        let slice_count = capacity.div_ceil(slice_len).max(1);
        let stride = u64::from(device.limits().min_uniform_buffer_offset_alignment).max(16);
        let slice_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.slices"),
            size: stride * u64::from(slice_count),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        for s in 0..slice_count {
            let slice = RasterSlice {
                first: s * slice_len,
                count: slice_len,
                carry_in: u32::from(s > 0),
                carry_out: u32::from(s + 1 < slice_count),
            };
            queue.write_buffer(&slice_uniforms, stride * u64::from(s), bytemuck::bytes_of(&slice));
        }
        let slice_args = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.slice_args"),
            size: 12 * u64::from(slice_count),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
            mapped_at_creation: false,
        });
        let slice_params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.slice_params"),
            size: 32,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let groups = raster_groups(size);
        let params = [tiles[0], tiles[1], slice_len, slice_count, groups[0], groups[1], 0, 0];
        queue.write_buffer(&slice_params, 0, bytemuck::cast_slice(&params));
        let slices_group = self.slices_pass.bind_group0(
            device,
            &[
                (0, bins.ranges.as_entire_binding()),
                (1, slice_params.as_entire_binding()),
                (2, slice_args.as_entire_binding()),
            ],
        );
        let carry_words = if slice_count > 1 { 3 * u64::from(size[0]) * u64::from(size[1]) } else { 1 };
        let carry = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.carry"),
            size: 4 * carry_words,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let shading = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.shading"),
            size: field.particles.size() / crate::field::PARTICLE_BYTES * SHADING_BYTES,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let smooth_grid = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.raster.smooth_grid"),
            size: SMOOTH_GRID_BYTES,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let volume = |label, dim: [u64; 3]| {
            crate::gpu::storage_texture_3d(device, label, dim.map(|n| n as u32), wgpu::TextureFormat::Rgba16Float)
        };
        let shared_volume = volume("cumulus.raster.shared_volume", SMOOTH_GRID_DIM);
        let near_volume = volume("cumulus.raster.near_volume", NEAR_GRID_DIM);
        let shared_view = shared_volume.create_view(&Default::default());
        let near_view = near_volume.create_view(&Default::default());
        let shared_sampler = linear("cumulus.raster.shared_sampler", wgpu::AddressMode::ClampToEdge);
        let resolve_group = self.resolve_pass.bind_group0(
            device,
            &[
                (0, smooth_grid.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(&shared_view)),
                (2, wgpu::BindingResource::TextureView(&near_view)),
            ],
        );
        let mut resources = resources.to_vec();
        resources.push((22, carry.as_entire_binding()));
        resources.push((24, shading.as_entire_binding()));
        resources.push((25, smooth_grid.as_entire_binding()));
        resources.push((26, wgpu::BindingResource::TextureView(&shared_view)));
        resources.push((27, wgpu::BindingResource::Sampler(&shared_sampler)));
        resources.push((28, wgpu::BindingResource::TextureView(&near_view)));
        resources.push((29, wgpu::BindingResource::TextureView(light.shadow_inputs().map)));
        let bin_group = self.bin_pass.bind_group0(device, &resources);
        let shading_group = self.shading_pass.bind_group(device, 1, &resources);
        // Group 1 of the tile passes (group 0 is the atmosphere's).
        let raster_groups = (0..slice_count)
            .map(|s| {
                let slice = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &slice_uniforms,
                    offset: stride * u64::from(s),
                    size: std::num::NonZeroU64::new(16),
                });
                let mut with_slice = resources.clone();
                with_slice.push((23, slice));
                self.raster_pass.bind_group(device, 1, &with_slice)
            })
            .collect();
        let raymarch_group = self.raymarch_pass.bind_group(device, 1, &resources);
        self.sorted_for.set(None);
        self.targets = Some(Targets {
            size,
            cloud,
            depth,
            cloud_view,
            depth_view,
            bins,
            bin_group,
            shading,
            shading_group,
            smooth_grid,
            shared_volume,
            near_volume,
            resolve_group,
            raymarch_group,
            raster_groups,
            _slice_uniforms: slice_uniforms,
            slice_args,
            slice_params,
            slices_group,
            carry,
        });
        Ok(())
    }

    pub fn set_blending(&mut self, blending: Blending) {
        self.blending = blending;
    }

    /// Uploads the frame's camera view (after [`Rasterizer::resize`]); `layer_base_m` is the
    /// cloud layer's base altitude, where the smoothing grid starts; `terms` the weights of the
    /// particles' light terms (`LightTerm::weights`).
    pub fn prepare(
        &self,
        queue: &wgpu::Queue,
        view: &CameraView,
        extinction: f32,
        layer_base_m: f32,
        terms: [f32; 3],
        diffusion_length_m: f32,
    ) {
        let t = self.targets.as_ref().expect("Rasterizer::resize before prepare");
        let pending = match self.blending {
            Blending::Volume(k) => k.clamp(1, MAX_PENDING),
            Blending::Alpha | Blending::Raymarch { .. } => 0,
        };
        if let Blending::Raymarch { view_steps, shadow_steps, octaves, shell_m } = self.blending {
            let p = RaymarchParams {
                view_steps,
                shadow_steps,
                density_model: self.density_model,
                octaves,
                phase: self.phase,
                shell_m,
                mean_cosine: self.mean_cosine,
                _pad: 0,
            };
            queue.write_buffer(&self.raymarch_params, 0, bytemuck::bytes_of(&p));
        }
        let u = RasterUniform {
            eye: view.eye.to_array(),
            tile_size: tile_size(t.size),
            right: view.right.to_array(),
            tiles_x: tile_counts(t.size)[0],
            up: view.up.to_array(),
            tiles_y: tile_counts(t.size)[1],
            forward: view.forward.to_array(),
            depth_bits: t.bins.depth_bits,
            tan_half: view.tan_half,
            size: t.size,
            far: view.far,
            capacity: t.bins.capacity,
            extinction,
            pending,
            layer_base_m,
            term_beam: terms[0],
            term_diffused_sun: terms[1],
            term_sky_ground: terms[2],
            diffusion_length_m,
            _pad0: 0,
            _pad1: 0,
            _pad2: 0,
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&u));
        self.uploaded.set(Some(u));
    }

    /// Group 2 of the tile pass and of the ray march: the caller's depth (`uniform`: the
    /// `CallerDepth` uniform, `depth`: the caller's depth view, or a stand-in the uniform
    /// disables) and the image's light-shaft volume (`shafts`, compose/light_shafts.wgsl, which
    /// the frame writes before the tile pass). Built when the caller's depth buffer or
    /// projection or the image's targets change, not per frame.
    pub fn bind_caller(
        &self,
        device: &wgpu::Device,
        uniform: &wgpu::Buffer,
        depth: &wgpu::TextureView,
        shafts: &wgpu::TextureView,
    ) -> CallerGroups {
        use wgpu::BindingResource::TextureView;
        let resources = [(0, uniform.as_entire_binding()), (1, TextureView(depth)), (2, TextureView(shafts))];
        CallerGroups {
            raster: self.raster_pass.bind_group(device, 2, &resources),
            raymarch: self.raymarch_pass.bind_group(device, 2, &resources),
        }
    }

    /// Records the camera binning, the sort and the tile pass (after the field and the light
    /// occlusion of the frame); the tile pass stops at the caller's depth `caller` binds.
    /// `same_particles`: the field's buffers hold the particles of the last frame recorded (a
    /// still view); then, unless the camera uniform changed or the bins were made again since,
    /// the bins hold this frame's sorted tile lists already, and only the particle shading and
    /// the tile passes are recorded.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        field: &CloudField,
        caller: &CallerGroups,
        same_particles: bool,
    ) {
        let t = self.targets.as_ref().expect("Rasterizer::resize before encode");
        let uploaded = self.uploaded.get();
        if !(same_particles && uploaded.is_some() && self.sorted_for.get() == uploaded) {
            t.bins.clear(encoder);
            self.bin_pass.dispatch_indirect(encoder, timer, &[&t.bin_group], &field.dispatch_args, 0);
            t.bins.encode_sort_and_ranges(encoder, timer);
            self.sorted_for.set(uploaded);
        }
        let [x, y] = tile_counts(t.size);
        let (raster_pass, raymarch_pass) = match &self.small_tiles {
            Some((raster, raymarch)) if tile_size(t.size) == 4 => (raster, raymarch),
            _ => (&self.raster_pass, &self.raymarch_pass),
        };
        if let Blending::Raymarch { .. } = self.blending {
            raymarch_pass.dispatch(
                encoder,
                timer,
                &[&self.raymarch_atmosphere_group, &t.raymarch_group, &caller.raymarch],
                [x, y, 1],
            );
            return;
        }
        // The light every visible particle receives, once for all the tiles that list it: its
        // own, splatted into the grid; the grid made a volume for the tile pass; then the grid's
        // at the particle's two ends.
        encoder.clear_buffer(&t.smooth_grid, 0, None);
        let shading_groups = [&self.shading_atmosphere_group, &t.shading_group];
        self.shading_pass.dispatch_indirect(encoder, timer, &shading_groups, &field.dispatch_args, 0);
        self.light_pass.dispatch_indirect(encoder, timer, &shading_groups, &field.dispatch_args, 0);
        let groups = SMOOTH_GRID_CELLS.div_ceil(RESOLVE_GROUP) as u32;
        self.resolve_pass.dispatch(encoder, timer, &[&t.resolve_group], [groups, 1, 1]);
        self.smoothing_pass.dispatch_indirect(encoder, timer, &shading_groups, &field.dispatch_args, 0);
        // One dispatch per slice of the tile lists (in one compute pass), each as many workgroups as
        // raster_slices.wgsl finds the longest list needs (none past its end).
        self.slices_pass.dispatch(encoder, timer, &[&t.slices_group], [1, 1, 1]);
        let slices = t
            .raster_groups
            .iter()
            .enumerate()
            .map(|(s, group)| ([&self.atmosphere_group, group, &caller.raster], 12 * s as u64));
        raster_pass.dispatch_indirect_each(encoder, timer, slices, &t.slice_args);
    }

    /// The cloud radiance + transmittance and depth targets.
    pub fn outputs(&self) -> Option<(&wgpu::Texture, &wgpu::Texture)> {
        self.targets.as_ref().map(|t| (&t.cloud, &t.depth))
    }

    /// Views of the same targets, for the passes that read them.
    pub fn output_views(&self) -> Option<(&wgpu::TextureView, &wgpu::TextureView)> {
        self.targets.as_ref().map(|t| (&t.cloud_view, &t.depth_view))
    }

    /// The camera bins (for overflow checks).
    pub fn bins(&self) -> Option<&TileBins> {
        self.targets.as_ref().map(|t| &t.bins)
    }

    /// GPU bytes of the rasterizer's buffers and targets.
    pub fn bytes(&self) -> u64 {
        let targets = self.targets.as_ref().map_or(0, |t| {
            t.bins.bytes()
                + crate::gpu::texture_bytes(&t.cloud)
                + crate::gpu::texture_bytes(&t.depth)
                + t.carry.size()
                + t.shading.size()
                + t.smooth_grid.size()
                + crate::gpu::texture_bytes(&t.shared_volume)
                + crate::gpu::texture_bytes(&t.near_volume)
                + t._slice_uniforms.size()
                + t.slice_args.size()
                + t.slice_params.size()
        });
        targets + self.uniform.size() + self.luts_uniform.size() + self.raymarch_params.size()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::{assert_wgsl_layout, assert_wgsl_offsets, source};

    #[test]
    fn uniforms_match_wgsl() {
        let raster = source("raster");
        assert_wgsl_layout!(
            &raster,
            RasterUniform,
            "RasterUniform",
            [
                eye,
                tile_size,
                right,
                tiles_x,
                up,
                tiles_y,
                forward,
                depth_bits,
                tan_half,
                size,
                far,
                capacity,
                extinction,
                pending,
                layer_base_m,
                term_beam,
                term_diffused_sun,
                term_sky_ground,
                diffusion_length_m,
                _pad0,
                _pad1,
                _pad2,
            ]
        );
        assert_wgsl_layout!(&raster, RasterSlice, "RasterSlice", [first, count, carry_in, carry_out]);
        let [x, y, z] = SMOOTH_GRID_DIM;
        let grid = format!("const GRID_DIM: vec3i = vec3i({x}, {y}, {z});");
        assert!(source("particle_shading").contains(&grid), "shared_light.wgsl's grid is not {grid}");
        let [x, y, z] = NEAR_GRID_DIM;
        let near = format!("const NEAR_DIM: vec3i = vec3i({x}, {y}, {z});");
        assert!(source("particle_shading").contains(&near), "shared_light.wgsl's near grid is not {near}");
        let words = format!("const GRID_WORDS: i32 = {SMOOTH_GRID_WORDS};");
        assert!(source("particle_shading").contains(&words), "shared_light.wgsl's cells are not {words}");
        // The shading buffer holds one WGSL ParticleShading per particle slot.
        let (span, _) = crate::gpu::shaders::wgsl_struct_layout(&raster, "ParticleShading");
        assert_eq!(u64::from(span), SHADING_BYTES);
        assert_wgsl_offsets!(&raster, RasterLuts, "RasterLuts", [
            od_dim => "od_dim", phase => "phase", mean_fill => "mean_fill", mean_cosine => "mean_cosine",
            forward_fraction => "forward_fraction", scattering_size => "scattering",
        ]);
        // The LUT description's tau_min follows its size vector (ScatteringLutInfo).
        let (_, info) = crate::gpu::shaders::wgsl_struct_layout(&raster, "ScatteringLutInfo");
        let tau_min = info.iter().find(|(n, _)| n == "tau_min").expect("tau_min").1 as usize;
        assert_eq!(
            std::mem::offset_of!(RasterLuts, tau_min),
            std::mem::offset_of!(RasterLuts, scattering_size) + tau_min
        );
        assert_wgsl_layout!(
            &source("raymarch"),
            RaymarchParams,
            "RaymarchParams",
            [view_steps, shadow_steps, density_model, octaves, phase, shell_m, mean_cosine, _pad,]
        );
    }
}

//! Light occlusion by light-space tiling (the talk's "Computing light occlusion"; method.md §5):
//! an orthographic view along the sun, fitted on the GPU to the frame's particles; the particles
//! binned into its tiles and sorted from the sun; each particle walks its tile's list to find its
//! sun transmittance (single and multiple scattering), and each texel of a light-space map walks
//! its tile to find the whole field's transmittance, which ground shadows and light shafts
//! sample. The HPG sample needed geometry shaders, append buffers and pixel-shader ordering for
//! the lists; here they are compute passes and a GPU sort. `cumulus_core::field::occlusion` is the
//! brute-force CPU twin.

use crate::Result;
use crate::binning::bins::{TileBins, TileOrder};
use crate::field::CloudField;
use crate::gpu::{ComputeShader, Timer};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// Settings of the light view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSettings {
    /// Tiles per side of the light view.
    pub tiles: u32,
    /// Texels per side of the transmittance map.
    pub map_size: u32,
}

impl Default for LightSettings {
    fn default() -> Self {
        Self { tiles: 256, map_size: 512 }
    }
}

/// The light-view uniform (WGSL `LightUniform` in `light_common.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LightUniform {
    pub right: [f32; 3],
    pub tiles: u32,
    pub up: [f32; 3],
    pub depth_bits: u32,
    pub toward_sun: [f32; 3],
    pub max_radius: f32,
    pub sigma: f32,
    pub mean_cosine: f32,
    pub map_size: u32,
    pub capacity: u32,
    pub diffusion_length: f32,
    pub _pad: [f32; 3],
}

/// Light-space basis for a sun direction: right and up perpendicular to it.
pub fn light_basis(toward_sun: Vec3) -> (Vec3, Vec3) {
    let helper = if toward_sun.y.abs() < 0.99 { Vec3::Y } else { Vec3::Z };
    let right = helper.cross(toward_sun).normalize();
    let up = toward_sun.cross(right);
    (right, up)
}

/// A frame's bounds start empty: every word the encoding of -infinity (`ordered` in
/// light_common.wgsl), below any particle's, so they decode to lo = +inf, hi = -inf. A frame
/// without particles (a camera high above the layer, coverage 0) keeps them so, and
/// `cloud_shadow` reads that as "no shadow"; zeroed words would decode to NaN and turn every
/// pixel that samples the shadows black.
const EMPTY_BOUND: u32 = !f32::NEG_INFINITY.to_bits();

/// The light view's passes and buffers.
pub struct LightOcclusion {
    pub settings: LightSettings,
    pub bins: TileBins,
    pub uniform: wgpu::Buffer,
    /// Light-space bounds of the frame's particles (ordered-integer encoding, see
    /// `light_common.wgsl`).
    pub bounds: wgpu::Buffer,
    /// Transmittance toward the sun of the whole field, over the bounds' x-y rectangle (R32Float).
    pub map: wgpu::Texture,
    map_view: wgpu::TextureView,
    /// What `bounds` starts each frame from: empty bounds, see [`EMPTY_BOUND`].
    empty_bounds: wgpu::Buffer,
    bounds_pass: ComputeShader,
    bin_pass: ComputeShader,
    occlusion_pass: ComputeShader,
    map_pass: ComputeShader,
    groups: [wgpu::BindGroup; 4],
}

impl LightOcclusion {
    /// The light view of `field`'s particles, with room for `capacity` tile keys.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        field: &CloudField,
        settings: LightSettings,
        capacity: u32,
    ) -> Result<Self> {
        let max_side = device.limits().max_texture_dimension_2d;
        if settings.map_size == 0 || settings.map_size > max_side {
            return Err(crate::Error::InvalidParam {
                name: "light map size".into(),
                value: settings.map_size.to_string(),
                allowed: format!("1..={max_side} texels per side on this device"),
            });
        }
        if !(1..=1024).contains(&settings.tiles) {
            return Err(crate::Error::InvalidParam {
                name: "light tiles".into(),
                value: settings.tiles.to_string(),
                allowed: "1..=1024 per side".into(),
            });
        }
        let bins = TileBins::new(
            device,
            queue,
            settings.tiles * settings.tiles,
            capacity,
            &field.particles,
            TileOrder::Counting,
        )?;
        use wgpu::BufferUsages as U;
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.light.uniform"),
            size: std::mem::size_of::<LightUniform>() as u64,
            usage: U::UNIFORM | U::COPY_DST,
            mapped_at_creation: false,
        });
        let bounds = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.light.bounds"),
            size: 32,
            usage: U::STORAGE | U::COPY_SRC | U::COPY_DST,
            mapped_at_creation: false,
        });
        let empty_bounds = {
            use wgpu::util::DeviceExt;
            let words = [EMPTY_BOUND, EMPTY_BOUND, EMPTY_BOUND, EMPTY_BOUND, EMPTY_BOUND, EMPTY_BOUND, 0, 0];
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cumulus.light.empty_bounds"),
                contents: bytemuck::cast_slice(&words),
                usage: U::COPY_SRC,
            })
        };
        let map = crate::gpu::storage_texture_2d(
            device,
            "cumulus.light.map",
            [settings.map_size; 2],
            wgpu::TextureFormat::R32Float,
        );
        let map_view = map.create_view(&Default::default());
        let bounds_pass = ComputeShader::new(device, "light_bounds");
        let bin_pass = ComputeShader::new(device, "light_bin");
        let occlusion_pass = ComputeShader::new(device, "light_occlusion");
        let map_pass = ComputeShader::new(device, "light_map");
        let resources = [
            (0, uniform.as_entire_binding()),
            (1, field.particles.as_entire_binding()),
            (2, field.dispatch_args.as_entire_binding()),
            (3, bins.keys.as_entire_binding()),
            (4, bins.values.as_entire_binding()),
            (5, bins.key_count.as_entire_binding()),
            (6, bounds.as_entire_binding()),
            (7, bins.ranges.as_entire_binding()),
            (8, wgpu::BindingResource::TextureView(&map_view)),
        ];
        let groups = [&bounds_pass, &bin_pass, &occlusion_pass, &map_pass].map(|p| p.bind_group0(device, &resources));
        Ok(Self {
            settings,
            bins,
            uniform,
            bounds,
            map,
            map_view,
            empty_bounds,
            bounds_pass,
            bin_pass,
            occlusion_pass,
            map_pass,
            groups,
        })
    }

    /// Uploads the frame's light view: the sun direction, the layer's extinction per unit
    /// density (`extinction · mean_fill`), the largest particle radius and the phase function's
    /// mean cosine (for how far light diffuses through the column, `field::transport`) and the
    /// distance over which neighbours exchange diffused light
    /// (`field::occlusion::nearness_length`). Without `occlusion` the map reads as "no shadows"
    /// (and the caller skips [`LightOcclusion::encode`]).
    #[allow(clippy::too_many_arguments)]
    pub fn prepare(
        &self,
        queue: &wgpu::Queue,
        toward_sun: Vec3,
        sigma: f32,
        max_radius: f32,
        mean_cosine: f32,
        diffusion_length_m: f32,
        occlusion: bool,
    ) -> LightUniform {
        let (right, up) = light_basis(toward_sun);
        let u = LightUniform {
            right: right.to_array(),
            tiles: self.settings.tiles,
            up: up.to_array(),
            depth_bits: self.bins.depth_bits,
            toward_sun: toward_sun.to_array(),
            max_radius,
            sigma,
            mean_cosine,
            map_size: if occlusion { self.settings.map_size } else { 0 },
            capacity: self.bins.capacity,
            diffusion_length: diffusion_length_m,
            _pad: [0.0; 3],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&u));
        u
    }

    /// Records the frame's light occlusion after the field's generation: fit, bin, sort, ranges,
    /// per-particle transmittance, map.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer, field: &CloudField) {
        encoder.copy_buffer_to_buffer(&self.empty_bounds, 0, &self.bounds, 0, 32);
        self.bins.clear(encoder);
        let [bounds, bin, occlusion, map] = &self.groups;
        self.bounds_pass.dispatch_indirect(encoder, timer, &[bounds], &field.dispatch_args, 0);
        self.bin_pass.dispatch_indirect(encoder, timer, &[bin], &field.dispatch_args, 0);
        self.bins.encode_sort_and_ranges(encoder, timer);
        self.occlusion_pass.dispatch_indirect(encoder, timer, &[occlusion], &field.dispatch_args, 0);
        let n = self.settings.map_size.div_ceil(8);
        self.map_pass.dispatch(encoder, timer, &[map], [n, n, 1]);
    }

    /// The light-space bounds of the last frame, read back: (min, max) of (x, y, depth).
    pub fn read_bounds(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<(Vec3, Vec3)> {
        let raw: Vec<u32> =
            bytemuck::pod_collect_to_vec(&crate::gpu::readback::read_buffer(device, queue, &self.bounds, 0, 32)?);
        let unordered = |u: u32| f32::from_bits(if u & 0x8000_0000 != 0 { u & 0x7fff_ffff } else { !u });
        let lo = -Vec3::new(unordered(raw[0]), unordered(raw[1]), unordered(raw[2]));
        let hi = Vec3::new(unordered(raw[3]), unordered(raw[4]), unordered(raw[5]));
        Ok((lo, hi))
    }

    /// What cloud shadows sample.
    pub fn shadow_inputs(&self) -> ShadowInputs<'_> {
        ShadowInputs { uniform: &self.uniform, bounds: &self.bounds, map: &self.map_view }
    }

    /// GPU bytes of the light view.
    pub fn bytes(&self) -> u64 {
        self.bins.bytes() + self.uniform.size() + self.bounds.size() + crate::gpu::texture_bytes(&self.map)
    }
}

/// What passes that draw cloud shadows bind (group of `cloud_shadow.wgsl` users).
pub struct ShadowInputs<'a> {
    pub uniform: &'a wgpu::Buffer,
    pub bounds: &'a wgpu::Buffer,
    pub map: &'a wgpu::TextureView,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::assert_wgsl_offsets;

    #[test]
    fn light_uniform_matches_wgsl() {
        assert_wgsl_offsets!(&crate::gpu::shaders::source("light_occlusion"), LightUniform, "LightUniform", [
            right => "right", tiles => "tiles", up => "up", depth_bits => "depth_bits",
            toward_sun => "toward_sun", max_radius => "max_radius", sigma => "sigma",
            mean_cosine => "mean_cosine", map_size => "map_size", capacity => "capacity",
            diffusion_length => "diffusion_length", _pad => "_pad0",
        ]);
    }
}

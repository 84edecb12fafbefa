//! The cloud field on the GPU: every frame, one compute pass turns the ring lattice around the
//! camera into a compact buffer of particles (method.md §4), culled to those the camera sees or
//! that can shadow what it sees, and a second writes their count as indirect dispatch
//! arguments, so no count is read back. `cumulus_core::field` holds the model and the CPU twin.

use crate::gpu::{ComputeShader, Timer};
use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};
use cumulus_core::field::{CoverageMaps, FieldParams, Lattice, Map2, Particle};
use cumulus_core::noise::NoiseVolume;
use cumulus_core::scene::Clouds;

/// Bytes per particle in the particle buffer.
pub const PARTICLE_BYTES: u64 = std::mem::size_of::<Particle>() as u64;
/// Threads per workgroup of the generation pass and of the per-particle passes.
pub const WORKGROUP: u32 = 64;

/// The generation uniform (WGSL `FieldUniform` in `field_types.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct FieldUniform {
    pub camera_ground: [f32; 2],
    pub planet_radius: f32,
    pub altitude: f32,
    pub thickness: f32,
    pub coverage: f32,
    pub seed: u32,
    pub weather_extent: f32,
    pub detail_offset: [f32; 2],
    pub weather_offset: [f32; 2],
    pub shape_offset: [f32; 3],
    pub shadow_reach: f32,
    pub toward_sun: [f32; 3],
    pub cell_size: f32,
    pub rings: u32,
    pub inner: u32,
    pub layers: u32,
    pub flags: u32,
    /// `ShapeProfile::to_array`.
    pub shape: [f32; 4],
    pub planes: [[f32; 4]; 6],
}

const FIELD_KEEP_ALL: u32 = 1;
const FIELD_USER_WEATHER: u32 = 2;
const FIELD_USER_HEIGHT: u32 = 4;

/// Which user maps generation reads (the uniform's flags).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UserMaps {
    pub weather: bool,
    pub height: bool,
}

impl UserMaps {
    pub fn of(maps: &CoverageMaps) -> Self {
        Self { weather: maps.user_weather, height: maps.height.is_some() }
    }
}

impl FieldUniform {
    pub fn new(p: &FieldParams, user: UserMaps) -> Self {
        let l = &p.lattice;
        Self {
            camera_ground: p.camera_ground.to_array(),
            planet_radius: p.planet_radius,
            altitude: p.altitude,
            thickness: p.thickness,
            coverage: p.coverage,
            seed: p.seed,
            weather_extent: p.weather_extent,
            detail_offset: p.detail_offset.to_array(),
            weather_offset: p.weather_offset.to_array(),
            shape_offset: p.shape_offset.to_array(),
            shadow_reach: p.shadow_reach,
            toward_sun: p.toward_sun.to_array(),
            cell_size: l.cell_size,
            rings: l.rings,
            inner: l.inner,
            layers: l.layers,
            flags: (u32::from(p.keep_all) * FIELD_KEEP_ALL)
                | (u32::from(user.weather) * FIELD_USER_WEATHER)
                | (u32::from(user.height) * FIELD_USER_HEIGHT),
            shape: p.profile.to_array(),
            planes: p.frustum.planes.map(|v| v.to_array()),
        }
    }
}

/// The particle buffer and its counts.
pub struct CloudField {
    pub lattice: Lattice,
    generate: ComputeShader,
    args_pass: ComputeShader,
    uniform: wgpu::Buffer,
    /// `Particle`s, `lattice.slots()` of them at most.
    pub particles: wgpu::Buffer,
    /// [kept, visible] particle counts of the last generation.
    pub counts: wgpu::Buffer,
    /// Indirect dispatch arguments for one thread per particle: [x, 1, 1, count].
    pub dispatch_args: wgpu::Buffer,
    generate_group: wgpu::BindGroup,
    args_group: wgpu::BindGroup,
    user: UserMaps,
    /// Bytes of the cover (and height) maps on the GPU.
    map_bytes: u64,
}

fn map_texture(device: &wgpu::Device, queue: &wgpu::Queue, label: &str, map: &Map2) -> Result<wgpu::TextureView> {
    let max = device.limits().max_texture_dimension_2d;
    if map.size[0] > max || map.size[1] > max {
        return Err(Error::InvalidParam {
            name: "clouds.weather_map".into(),
            value: format!("{}x{} pixels", map.size[0], map.size[1]),
            allowed: format!("at most {max} pixels per side on this device"),
        });
    }
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: map.size[0], height: map.size[1], depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(&map.data),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * map.size[0]),
            rows_per_image: Some(map.size[1]),
        },
        texture.size(),
    );
    Ok(texture.create_view(&Default::default()))
}

fn noise_texture(device: &wgpu::Device, queue: &wgpu::Queue, noise: &NoiseVolume) -> wgpu::TextureView {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cumulus.field.noise"),
        size: wgpu::Extent3d { width: noise.size, height: noise.size, depth_or_array_layers: noise.size },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::R8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        &noise.data,
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(noise.size), rows_per_image: Some(noise.size) },
        texture.size(),
    );
    texture.create_view(&Default::default())
}

/// The lattice of `clouds` if this device can hold its particles.
pub fn checked_lattice(clouds: &Clouds, limits: &wgpu::Limits) -> Result<Lattice> {
    let lattice = cumulus_core::field::generate::lattice_of(clouds);
    let slots = u64::from(lattice.slots());
    let by_binding = limits.max_storage_buffer_binding_size / PARTICLE_BYTES;
    let by_buffer = limits.max_buffer_size / PARTICLE_BYTES;
    let by_dispatch = u64::from(limits.max_compute_workgroups_per_dimension) * u64::from(WORKGROUP);
    let most = by_binding.min(by_buffer).min(by_dispatch);
    if slots > most {
        return Err(Error::InvalidParam {
            name: "clouds.rings x cells_per_ring x layers".into(),
            value: format!("{} x {} x {} ({slots} particle slots)", clouds.rings, clouds.cells_per_ring, clouds.layers),
            allowed: format!(
                "at most {most} particle slots ({PARTICLE_BYTES} bytes each) on this device: max_storage_buffer_binding_size {} B, max_buffer_size {} B, max_compute_workgroups_per_dimension {}",
                limits.max_storage_buffer_binding_size,
                limits.max_buffer_size,
                limits.max_compute_workgroups_per_dimension
            ),
        });
    }
    Ok(lattice)
}

impl CloudField {
    /// Allocates the particle buffers for `clouds`' lattice and uploads its cover maps and noise.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, clouds: &Clouds, maps: &CoverageMaps) -> Result<Self> {
        let lattice = checked_lattice(clouds, &device.limits())?;
        let generate = ComputeShader::new(device, "field_generate");
        let args_pass = ComputeShader::new(device, "field_args");
        let buffer = |label, size: u64, usage| {
            device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        use wgpu::BufferUsages as U;
        let uniform =
            buffer("cumulus.field.uniform", std::mem::size_of::<FieldUniform>() as u64, U::UNIFORM | U::COPY_DST);
        let particles = buffer(
            "cumulus.field.particles",
            u64::from(lattice.slots()).max(1) * PARTICLE_BYTES,
            U::STORAGE | U::COPY_SRC | U::COPY_DST,
        );
        let counts = buffer("cumulus.field.counts", 8, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let dispatch_args =
            buffer("cumulus.field.dispatch_args", 16, U::STORAGE | U::INDIRECT | U::COPY_SRC | U::COPY_DST);
        let detail = map_texture(device, queue, "cumulus.field.detail", &maps.detail)?;
        let weather = map_texture(device, queue, "cumulus.field.weather", &maps.weather)?;
        let stand_in = Map2 { size: [1, 1], data: vec![1.0] };
        let height = map_texture(device, queue, "cumulus.field.height", maps.height.as_ref().unwrap_or(&stand_in))?;
        let noise = noise_texture(device, queue, &NoiseVolume::new(clouds.seed));
        let generate_group = generate.bind_group0(
            device,
            &[
                (0, uniform.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(&detail)),
                (2, wgpu::BindingResource::TextureView(&weather)),
                (3, wgpu::BindingResource::TextureView(&noise)),
                (4, particles.as_entire_binding()),
                (5, counts.as_entire_binding()),
                (6, wgpu::BindingResource::TextureView(&height)),
            ],
        );
        let args_group =
            args_pass.bind_group0(device, &[(0, counts.as_entire_binding()), (1, dispatch_args.as_entire_binding())]);
        let map_bytes = [Some(&maps.detail), Some(&maps.weather), maps.height.as_ref()]
            .into_iter()
            .flatten()
            .map(|m| 4 * u64::from(m.size[0]) * u64::from(m.size[1]))
            .sum();
        Ok(Self {
            lattice,
            generate,
            args_pass,
            uniform,
            particles,
            counts,
            dispatch_args,
            generate_group,
            args_group,
            user: UserMaps::of(maps),
            map_bytes,
        })
    }

    /// Uploads the frame's generation parameters (their lattice must be this field's).
    pub fn prepare(&self, queue: &wgpu::Queue, params: &FieldParams) -> FieldUniform {
        debug_assert_eq!(params.lattice, self.lattice);
        let u = FieldUniform::new(params, self.user);
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&u));
        u
    }

    /// Records the frame's generation: clear the counts, generate, write the dispatch arguments.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        encoder.clear_buffer(&self.counts, 0, None);
        let dim = self.lattice.dim();
        self.generate.dispatch(
            encoder,
            timer,
            &[&self.generate_group],
            [(dim * dim).div_ceil(WORKGROUP), self.lattice.rings, 1],
        );
        self.args_pass.dispatch(encoder, timer, &[&self.args_group], [1, 1, 1]);
    }

    /// Replaces the generated particles with `particles` (at most `lattice.slots()`), counts and
    /// dispatch arguments included: for tests and the ground truth, which need the later passes
    /// to run on a chosen particle set.
    pub fn load(&self, queue: &wgpu::Queue, particles: &[Particle]) -> Result<()> {
        let n = particles.len() as u32;
        if n > self.lattice.slots() {
            return Err(Error::InvalidParam {
                name: "particles".into(),
                value: n.to_string(),
                allowed: format!("at most {} for this lattice", self.lattice.slots()),
            });
        }
        let visible =
            particles.iter().filter(|p| p.flags & cumulus_core::field::generate::FLAG_VISIBLE != 0).count() as u32;
        if n > 0 {
            queue.write_buffer(&self.particles, 0, bytemuck::cast_slice(particles));
        }
        queue.write_buffer(&self.counts, 0, bytemuck::cast_slice(&[n, visible]));
        queue.write_buffer(&self.dispatch_args, 0, bytemuck::cast_slice(&[n.div_ceil(WORKGROUP), 1, 1, n]));
        Ok(())
    }

    /// Bytes of GPU memory the field allocates (buffers and textures).
    pub fn bytes_allocated(&self) -> u64 {
        let noise = u64::from(cumulus_core::noise::NOISE_SIZE).pow(3);
        self.particles.size()
            + self.uniform.size()
            + self.counts.size()
            + self.dispatch_args.size()
            + noise
            + self.map_bytes
    }

    /// Reads the last generation's particles back, by id (for tests and `cumulus export`; the
    /// frame itself never reads back).
    pub fn read_particles(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<(Vec<Particle>, u32)> {
        let counts: Vec<u32> =
            bytemuck::pod_collect_to_vec(&crate::gpu::readback::read_buffer(device, queue, &self.counts, 0, 8)?);
        let n = u64::from(counts[0]);
        let mut particles: Vec<Particle> = if n == 0 {
            Vec::new()
        } else {
            bytemuck::pod_collect_to_vec(&crate::gpu::readback::read_buffer(
                device,
                queue,
                &self.particles,
                0,
                n * PARTICLE_BYTES,
            )?)
        };
        particles.sort_by_key(|p| p.id);
        Ok((particles, counts[1]))
    }
}

/// The particles of one frame of `scene` (image aspect from `size`), generated on the GPU and
/// read back, by id, with the parameters they were generated from and the visible count.
pub fn generate_frame(
    ctx: &crate::gpu::GpuContext,
    scene: &cumulus_core::Scene,
    size: [u32; 2],
) -> Result<(Vec<Particle>, u32, FieldParams)> {
    let maps = CoverageMaps::new(&scene.clouds)?;
    let field = CloudField::new(&ctx.device, &ctx.queue, &scene.clouds, &maps)?;
    let params = FieldParams::new(scene, size[0] as f32 / size[1] as f32);
    field.prepare(&ctx.queue, &params);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    field.encode(&mut encoder, &mut Timer::disabled());
    ctx.queue.submit([encoder.finish()]);
    let (particles, visible) = field.read_particles(&ctx.device, &ctx.queue)?;
    Ok((particles, visible, params))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::assert_wgsl_layout;

    #[test]
    fn a_lattice_beyond_the_buffer_limits_is_an_error_naming_them() {
        let clouds = cumulus_core::scene::Clouds::default();
        let slots = cumulus_core::field::generate::lattice_of(&clouds).slots();
        assert!(checked_lattice(&clouds, &wgpu::Limits::default()).is_ok());
        // A device whose storage bindings hold half the particles.
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: u64::from(slots) * PARTICLE_BYTES / 2,
            ..wgpu::Limits::default()
        };
        let e = checked_lattice(&clouds, &limits).unwrap_err().to_string();
        assert!(e.contains(&format!("{slots} particle slots")) && e.contains("max_storage_buffer_binding_size"), "{e}");
        let limits = wgpu::Limits { max_buffer_size: u64::from(slots) * PARTICLE_BYTES / 2, ..wgpu::Limits::default() };
        let e = checked_lattice(&clouds, &limits).unwrap_err().to_string();
        assert!(e.contains("max_buffer_size"), "{e}");
    }

    #[test]
    fn layouts_match_wgsl() {
        let src = include_str!("field_types.wgsl");
        assert_wgsl_layout!(
            src,
            Particle,
            "Particle",
            [center, density, semi_axes, morph, rotation, id, flags, sun_optical_depth]
        );
        assert_wgsl_layout!(
            src,
            FieldUniform,
            "FieldUniform",
            [
                camera_ground,
                planet_radius,
                altitude,
                thickness,
                coverage,
                seed,
                weather_extent,
                detail_offset,
                weather_offset,
                shape_offset,
                shadow_reach,
                toward_sun,
                cell_size,
                rings,
                inner,
                layers,
                flags,
                shape,
                planes,
            ]
        );
    }
}

//! Optical-depth LUT of the reference particle (Yusov 2014, "Pre-computed lighting"; docs/method.md
//! §2): the chord-averaged density ρ̄ and first-matter fraction of every ray into the unit sphere,
//! a 4D table (entry point θ_s, φ_s; direction θ_d, φ_d in the entry point's frame) packed into a
//! 3D texture, precomputed once by the `optical_depth_lut` pass from the CPU-made noise volume.
//!
//! Runtime: `optical_depth_lookup` in `particle.wgsl`, bound to [`OpticalDepthLut::view`] and
//! [`OpticalDepthLut::sampler`]; the mass along a view ray is ρ̄·(t_exit − t_entry) (method.md §2).

use crate::gpu::{ComputeShader, Timer};
use crate::{Error, Result};
use cumulus_core::noise::NoiseVolume;
use cumulus_core::particle::density_model_index;
use cumulus_core::scene::DensityModel;
use wgpu::util::DeviceExt;

/// Texel format of the LUT. rgba16float over rgba8unorm (the only other core-storable format
/// that filters; r8/rg8 are not storable and 32-bit floats do not filter in core WebGPU): 8 bytes
/// a texel instead of 4 (2 MiB instead of 1 MiB at the default resolution) for an 11-bit
/// mantissa, so quantisation never limits accuracy. Measured on the CPU twin over 2000 random
/// rays (falloff + noise model): rounding ρ̄ to 8 bits raises the mean lookup error by 4% at the
/// default resolution and by 25% at 32×64×32×64, where interpolation error is smaller.
/// r = ρ̄, g = first-matter fraction, b = a = 0.
pub const LUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Bytes per LUT texel (`LUT_FORMAT`).
const LUT_TEXEL_BYTES: u64 = 8;
/// Format of the noise volume: one byte per texel, as the samples' R8_UNORM (method.md §1).
pub const NOISE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;
/// Threads per workgroup of the precompute, `@workgroup_size` in optical_depth.wgsl.
pub const WORKGROUP_SIZE: [u32; 3] = [8, 8, 1];
/// GP6's resolution (N_θs, N_φs, N_θd, N_φd) = (16, 32, 16, 32) (method.md §2).
pub const GP6_RESOLUTION: [u32; 4] = [16, 32, 16, 32];
/// The sample's midpoint samples per chord (method.md §2: 64).
pub const SAMPLE_CHORD_SAMPLES: u32 = 64;
/// Most midpoint samples per chord. At the CS resolution (4 M texels) 512 samples are 8.6·10⁹
/// trilinear noise fetches, a fraction of a second even at an integrated GPU's ~50 Gtexel/s
/// (estimate), so one dispatch stays inside desktop drivers' ~2 s watchdog; more samples buy
/// nothing, since at 64 the quadrature error is already a tenth of the interpolation error.
pub const MAX_CHORD_SAMPLES: u32 = 512;

/// What the optical-depth LUT is computed for, and at what resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpticalDepthSettings {
    /// (N_θs, N_φs, N_θd, N_φd): bins of the entry point's zenith and azimuth and of the
    /// direction's zenith (over [0, π/2]) and azimuth in the entry point's frame.
    pub resolution: [u32; 4],
    /// Density model of the reference particle (method.md §1).
    pub density_model: DensityModel,
    /// Seed of the noise volume.
    pub seed: u32,
    /// Midpoint samples per chord, 1..=`MAX_CHORD_SAMPLES`.
    pub samples: u32,
}

impl Default for OpticalDepthSettings {
    /// GP6's 16×32×16×32 with the sample's 64 samples. Measured on the CPU twin against 1024-sample
    /// chords, 2000 random rays, mean / max |Δρ̄|: falloff + noise 0.0033 / 0.032, thresholded
    /// 0.016 / 0.19, pyroclastic 0.037 / 0.74. CS's 32×64×32×64 roughly halves that
    /// (0.0012, 0.0070, 0.019) for 16× the memory and time (16 × the 0.8–3.3 s measured per model
    /// on the 2-core software GPU, against a 60 s budget for the whole LUT set); 32×64×16×32 gains
    /// only 26%. The 64-sample quadrature error
    /// (0.00002, 0.0024, 0.0037 mean) is a tenth of the interpolation error, so more samples do
    /// not pay at this resolution.
    fn default() -> Self {
        Self {
            resolution: GP6_RESOLUTION,
            density_model: DensityModel::default(),
            seed: cumulus_core::scene::Clouds::default().seed,
            samples: SAMPLE_CHORD_SAMPLES,
        }
    }
}

impl OpticalDepthSettings {
    /// Size of the packed 3D texture: (N_θs, N_φs, N_θd·N_φd), if the depth fits in u32.
    fn texture_size(&self) -> Option<[u32; 3]> {
        let [theta_s, phi_s, theta_d, phi_d] = self.resolution;
        Some([theta_s, phi_s, theta_d.checked_mul(phi_d)?])
    }

    /// Checks the settings against `limits` (the device's). Errors name the setting, its value and
    /// what is allowed.
    pub fn validate(&self, limits: &wgpu::Limits) -> Result<()> {
        let max = limits.max_texture_dimension_3d;
        let resolution_error = || Error::InvalidParam {
            name: "optical_depth.resolution".into(),
            value: format!("{:?}", self.resolution),
            allowed: format!(
                "[N_theta_s, N_phi_s, N_theta_d, N_phi_d], each >= 1, with N_theta_s <= {max}, N_phi_s <= {max} \
                 and N_theta_d * N_phi_d <= {max} (the device's max_texture_dimension_3d)"
            ),
        };
        if self.resolution.contains(&0) {
            return Err(resolution_error());
        }
        match self.texture_size() {
            Some(size) if size.iter().all(|&n| n <= max) => {}
            _ => return Err(resolution_error()),
        }
        if !(1..=MAX_CHORD_SAMPLES).contains(&self.samples) {
            return Err(Error::InvalidParam {
                name: "optical_depth.samples".into(),
                value: self.samples.to_string(),
                allowed: format!("1..={MAX_CHORD_SAMPLES}"),
            });
        }
        Ok(())
    }
}

/// Uniform of the precompute pass; mirror of `OpticalDepthParams` in optical_depth.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct OpticalDepthParams {
    dim: [u32; 4],
    density_model: u32,
    samples: u32,
    _pad: [u32; 2],
}

/// The noise volume and optical-depth LUT on the GPU, with the pass that fills the LUT.
pub struct OpticalDepthLut {
    /// The settings it was made for.
    pub settings: OpticalDepthSettings,
    /// The seed's noise volume, `NOISE_FORMAT`, 128³, one mip.
    pub noise_texture: wgpu::Texture,
    pub noise_view: wgpu::TextureView,
    /// Linear, repeating on every axis: what `fractal_noise` in particle.wgsl expects.
    pub noise_sampler: wgpu::Sampler,
    /// The packed LUT, `LUT_FORMAT`, N_θs × N_φs × N_θd·N_φd, one mip.
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// Linear; clamps u and the packed w axis, repeats v: what `optical_depth_lookup` expects.
    pub sampler: wgpu::Sampler,
    shader: ComputeShader,
    inputs: wgpu::BindGroup,
    output: wgpu::BindGroup,
    workgroups: [u32; 3],
}

impl OpticalDepthLut {
    /// Validates `settings`, makes the noise volume on the CPU and uploads it, and allocates the
    /// LUT. The LUT is filled by [`OpticalDepthLut::encode`].
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, settings: &OpticalDepthSettings) -> Result<Self> {
        settings.validate(&device.limits())?;
        let [width, height, depth] = settings.texture_size().expect("validated");
        let noise = NoiseVolume::new(settings.seed);
        let out_of_memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let noise_texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("cumulus.optical_depth.noise"),
            size: wgpu::Extent3d { width: noise.size, height: noise.size, depth_or_array_layers: noise.size },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: NOISE_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("cumulus.optical_depth.lut"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: depth },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: LUT_FORMAT,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        if let Some(error) = pollster::block_on(out_of_memory.pop()) {
            return Err(Error::Gpu { context: "optical-depth LUT allocation".into(), message: error.to_string() });
        }
        queue.write_texture(
            noise_texture.as_image_copy(),
            &noise.data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(noise.size),
                rows_per_image: Some(noise.size),
            },
            noise_texture.size(),
        );
        let noise_view = noise_texture.create_view(&Default::default());
        let view = texture.create_view(&Default::default());
        let linear = |label, u, v, w| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: u,
                address_mode_v: v,
                address_mode_w: w,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            })
        };
        use wgpu::AddressMode::{ClampToEdge, Repeat};
        let noise_sampler = linear("cumulus.optical_depth.noise_sampler", Repeat, Repeat, Repeat);
        let sampler = linear("cumulus.optical_depth.lut_sampler", ClampToEdge, Repeat, ClampToEdge);

        let params = OpticalDepthParams {
            dim: settings.resolution,
            density_model: density_model_index(settings.density_model),
            samples: settings.samples,
            _pad: [0; 2],
        };
        let params_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cumulus.optical_depth.params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let shader = ComputeShader::new(device, "optical_depth_lut");
        let inputs = shader.bind_group0(
            device,
            &[
                (0, params_buffer.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(&noise_view)),
                (2, wgpu::BindingResource::Sampler(&noise_sampler)),
            ],
        );
        let output = crate::atmosphere::output_bind_group(device, &shader, &view);
        let workgroups =
            [width.div_ceil(WORKGROUP_SIZE[0]), height.div_ceil(WORKGROUP_SIZE[1]), depth.div_ceil(WORKGROUP_SIZE[2])];
        Ok(Self {
            settings: *settings,
            noise_texture,
            noise_view,
            noise_sampler,
            texture,
            view,
            sampler,
            shader,
            inputs,
            output,
            workgroups,
        })
    }

    /// Records the precompute: one timed dispatch over every texel of the LUT.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        self.shader.dispatch(encoder, timer, &[&self.inputs, &self.output], self.workgroups);
    }

    /// Fills the LUT from texel bytes in its format (a cache file's copy) instead of computing it.
    pub fn upload(&self, queue: &wgpu::Queue, bytes: &[u8]) {
        let size = self.texture.size();
        queue.write_texture(
            self.texture.as_image_copy(),
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(size.width * LUT_TEXEL_BYTES as u32),
                rows_per_image: Some(size.height),
            },
            size,
        );
    }

    /// Bytes of the LUT's texels in its format.
    pub fn texel_bytes(&self) -> u64 {
        let s = self.texture.size();
        u64::from(s.width) * u64::from(s.height) * u64::from(s.depth_or_array_layers) * LUT_TEXEL_BYTES
    }

    /// The LUT's texels read back (r = chord-mean density, g = first-matter fraction), x fastest.
    pub fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<[f32; 4]>> {
        crate::gpu::read_texture_rgba16f(device, queue, &self.texture)
    }

    /// GPU memory of the noise volume and the LUT, bytes.
    pub fn bytes(&self) -> u64 {
        let texels = |t: &wgpu::Texture| {
            let s = t.size();
            u64::from(s.width) * u64::from(s.height) * u64::from(s.depth_or_array_layers)
        };
        texels(&self.noise_texture) + texels(&self.texture) * LUT_TEXEL_BYTES
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Rust mirror has the WGSL struct's size and the Rust workgroup size is the shader's.
    #[test]
    fn params_and_workgroup_match_the_wgsl() {
        let src = crate::gpu::shaders::source("optical_depth_lut");
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("OpticalDepthParams"))
            .expect("struct in the WGSL");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let handle = module.types.get(ty).unwrap();
        assert_eq!(layouter[handle].size as usize, size_of::<OpticalDepthParams>());
        assert_eq!(module.entry_points[0].workgroup_size, WORKGROUP_SIZE);
    }
}

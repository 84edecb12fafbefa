//! Physically based sky and atmosphere in the manner of Hillaire 2020: transmittance,
//! multiple-scattering and sky-irradiance LUTs (rebuilt when the atmosphere changes), sky-view LUT
//! and aerial-perspective volume (rebuilt every frame, they follow the camera and the sun).
//!
//! What the cloud passes take from here (WGSL `functions.wgsl`): `sun_illuminance_at(p)` (sun
//! radiance reaching any point), `sky_ambient_at(p)` (sky irradiance there), `transmittance_between`
//! and `aerial_perspective` (transmittance and in-scatter between two points).

pub mod uniforms;

use crate::gpu::{ComputeShader, Timer};
pub use uniforms::{AtmosphereUniform, FrameUniform};

/// LUT resolutions; the WGSL constants of `common.wgsl` are the source of truth and a unit test
/// checks that these agree.
pub const TRANSMITTANCE_LUT_SIZE: [u32; 2] = [256, 64];
pub const MULTISCATTERING_LUT_SIZE: [u32; 2] = [32, 32];
pub const IRRADIANCE_LUT_SIZE: [u32; 2] = [64, 16];
pub const SKY_VIEW_LUT_SIZE: [u32; 2] = [192, 108];
pub const AERIAL_PERSPECTIVE_SIZE: [u32; 3] = [32, 32, 32];

/// Texel format of every atmosphere LUT: filterable and storable in core WebGPU.
const LUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Workgroup edge of every 2D atmosphere pass (8x8 in the WGSL).
const WORKGROUP: u32 = 8;

/// One LUT texture with its view.
pub struct Lut {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl Lut {
    fn new(device: &wgpu::Device, label: &str, size: [u32; 3], dimension: wgpu::TextureDimension) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
            mip_level_count: 1,
            sample_count: 1,
            dimension,
            format: LUT_FORMAT,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Self { texture, view }
    }
}

/// A pass of this module: its shader and its two bind groups (shared inputs, own output).
struct LutPass {
    shader: ComputeShader,
    inputs: wgpu::BindGroup,
    output: wgpu::BindGroup,
    workgroups: [u32; 3],
}

impl LutPass {
    fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        self.shader.dispatch(encoder, timer, &[&self.inputs, &self.output], self.workgroups);
    }
}

/// The atmosphere's inputs and outputs on the GPU: uniforms, sampler, LUTs. These are group 0 of
/// every pass that reads the atmosphere (indices of `bindings.wgsl`).
pub struct AtmosphereResources {
    pub atmosphere_buffer: wgpu::Buffer,
    pub frame_buffer: wgpu::Buffer,
    pub sampler: wgpu::Sampler,
    pub transmittance: Lut,
    pub multiscattering: Lut,
    pub irradiance: Lut,
    pub sky_view: Lut,
    pub aerial_perspective: Lut,
}

impl AtmosphereResources {
    /// GPU bytes of the LUTs and uniforms.
    pub fn bytes(&self) -> u64 {
        let luts =
            [&self.transmittance, &self.multiscattering, &self.irradiance, &self.sky_view, &self.aerial_perspective];
        luts.iter().map(|l| crate::gpu::texture_bytes(&l.texture)).sum::<u64>()
            + self.atmosphere_buffer.size()
            + self.frame_buffer.size()
    }

    fn new(device: &wgpu::Device) -> Self {
        let uniform = |label, size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let d2 = wgpu::TextureDimension::D2;
        let [tw, th] = TRANSMITTANCE_LUT_SIZE;
        let [mw, mh] = MULTISCATTERING_LUT_SIZE;
        let [iw, ih] = IRRADIANCE_LUT_SIZE;
        let [sw, sh] = SKY_VIEW_LUT_SIZE;
        Self {
            atmosphere_buffer: uniform("cumulus.atmosphere.uniform", size_of::<AtmosphereUniform>() as u64),
            frame_buffer: uniform("cumulus.frame.uniform", size_of::<FrameUniform>() as u64),
            sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("cumulus.atmosphere.lut_sampler"),
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                address_mode_w: wgpu::AddressMode::ClampToEdge,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            }),
            transmittance: Lut::new(device, "cumulus.atmosphere.transmittance_lut", [tw, th, 1], d2),
            multiscattering: Lut::new(device, "cumulus.atmosphere.multiscattering_lut", [mw, mh, 1], d2),
            irradiance: Lut::new(device, "cumulus.atmosphere.irradiance_lut", [iw, ih, 1], d2),
            sky_view: Lut::new(device, "cumulus.atmosphere.sky_view_lut", [sw, sh, 1], d2),
            aerial_perspective: Lut::new(
                device,
                "cumulus.atmosphere.aerial_perspective",
                AERIAL_PERSPECTIVE_SIZE,
                wgpu::TextureDimension::D3,
            ),
        }
    }

    /// Group 0 for `shader`: of the resources at the indices of `bindings.wgsl`, exactly those
    /// its entry point uses.
    pub fn bind_group0(&self, device: &wgpu::Device, shader: &ComputeShader) -> wgpu::BindGroup {
        use wgpu::BindingResource::{Sampler, TextureView};
        shader.bind_group0(
            device,
            &[
                (0, self.atmosphere_buffer.as_entire_binding()),
                (1, self.frame_buffer.as_entire_binding()),
                (2, Sampler(&self.sampler)),
                (3, TextureView(&self.transmittance.view)),
                (4, TextureView(&self.multiscattering.view)),
                (5, TextureView(&self.irradiance.view)),
                (6, TextureView(&self.sky_view.view)),
                (7, TextureView(&self.aerial_perspective.view)),
            ],
        )
    }

    /// Uploads the atmosphere and frame uniforms.
    pub fn upload(&self, queue: &wgpu::Queue, atmosphere: &AtmosphereUniform, frame: &FrameUniform) {
        queue.write_buffer(&self.atmosphere_buffer, 0, bytemuck::bytes_of(atmosphere));
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(frame));
    }
}

/// The atmosphere's resources and the passes that fill its LUTs.
pub struct Atmosphere {
    pub resources: AtmosphereResources,
    transmittance_pass: LutPass,
    multiscattering_pass: LutPass,
    irradiance_pass: LutPass,
    sky_view_pass: LutPass,
    aerial_perspective_pass: LutPass,
}

fn workgroups_2d(size: [u32; 2]) -> [u32; 3] {
    [size[0].div_ceil(WORKGROUP), size[1].div_ceil(WORKGROUP), 1]
}

impl Atmosphere {
    pub fn new(device: &wgpu::Device) -> Self {
        let resources = AtmosphereResources::new(device);
        let make = |name: &'static str, output: &Lut, workgroups: [u32; 3]| {
            let shader = ComputeShader::new(device, name);
            let inputs = resources.bind_group0(device, &shader);
            let output = output_bind_group(device, &shader, &output.view);
            LutPass { shader, inputs, output, workgroups }
        };
        let r = &resources;
        let [ax, ay, _] = AERIAL_PERSPECTIVE_SIZE;
        let transmittance_pass = make("transmittance_lut", &r.transmittance, workgroups_2d(TRANSMITTANCE_LUT_SIZE));
        let multiscattering_pass =
            make("multiscattering_lut", &r.multiscattering, workgroups_2d(MULTISCATTERING_LUT_SIZE));
        let irradiance_pass = make("irradiance_lut", &r.irradiance, workgroups_2d(IRRADIANCE_LUT_SIZE));
        let sky_view_pass = make("sky_view_lut", &r.sky_view, workgroups_2d(SKY_VIEW_LUT_SIZE));
        let aerial_perspective_pass = make("aerial_perspective", &r.aerial_perspective, workgroups_2d([ax, ay]));
        Self {
            resources,
            transmittance_pass,
            multiscattering_pass,
            irradiance_pass,
            sky_view_pass,
            aerial_perspective_pass,
        }
    }

    /// Records the LUTs that depend only on the atmosphere: transmittance, then multiple
    /// scattering (reads transmittance), then sky irradiance (reads both).
    pub fn encode_precompute(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        self.transmittance_pass.encode(encoder, timer);
        self.multiscattering_pass.encode(encoder, timer);
        self.irradiance_pass.encode(encoder, timer);
    }

    /// Records the LUTs that follow the camera and the sun: sky view and aerial perspective.
    pub fn encode_frame(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        self.sky_view_pass.encode(encoder, timer);
        self.aerial_perspective_pass.encode(encoder, timer);
    }
}

/// Group 1 of a LUT pass: its storage-texture output at binding 0.
pub(crate) fn output_bind_group(
    device: &wgpu::Device,
    shader: &ComputeShader,
    view: &wgpu::TextureView,
) -> wgpu::BindGroup {
    shader.bind_group(device, 1, &[(0, wgpu::BindingResource::TextureView(view))])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Rust LUT sizes agree with the WGSL constants they mirror.
    #[test]
    fn lut_sizes_match_wgsl() {
        let src = include_str!("common.wgsl");
        let find = |name: &str| -> String {
            let line = src.lines().find(|l| l.starts_with(&format!("const {name}:"))).unwrap();
            line.split('(').nth(1).unwrap().split(')').next().unwrap().replace(['u', ' '], "")
        };
        let join = |v: &[u32]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
        assert_eq!(find("TRANSMITTANCE_LUT_SIZE"), join(&TRANSMITTANCE_LUT_SIZE));
        assert_eq!(find("MULTISCATTERING_LUT_SIZE"), join(&MULTISCATTERING_LUT_SIZE));
        assert_eq!(find("IRRADIANCE_LUT_SIZE"), join(&IRRADIANCE_LUT_SIZE));
        assert_eq!(find("SKY_VIEW_LUT_SIZE"), join(&SKY_VIEW_LUT_SIZE));
        assert_eq!(find("AERIAL_PERSPECTIVE_SIZE"), join(&AERIAL_PERSPECTIVE_SIZE));
    }
}

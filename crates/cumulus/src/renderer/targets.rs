//! The image's targets and the bind groups that write them: the renderer's own (built when the
//! image size changes) and those for a caller's frame target (built when the caller's depth
//! buffer, projection or kind of colour target changes, never per frame).

use super::stand_ins::StandIns;
use super::{HDR_FORMAT, LDR_FORMAT, LINEAR_FORMAT};
use crate::compose::{ComposeOutputs, ComposePass, ComposeTarget, IntermediateGroups};
use crate::embed::EmbedPass;
use crate::embed::{CallerDepthUniform, DepthProjection};
use crate::raster::CallerGroups;
use wgpu::util::DeviceExt;

/// A texture and the view passes bind.
pub struct ImageTarget {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl ImageTarget {
    /// A storage texture of the image's size.
    pub fn new(device: &wgpu::Device, label: &str, size: [u32; 2], format: wgpu::TextureFormat) -> Self {
        let texture = crate::gpu::storage_texture_2d(device, label, size, format);
        let view = texture.create_view(&Default::default());
        Self { texture, view }
    }
}

/// Size-dependent targets, and the compose pass's outputs for frames into them.
pub struct ImageTargets {
    pub size: [u32; 2],
    /// Display-referred sRGB.
    pub ldr: ImageTarget,
    /// Absolute linear radiance, when kept ([`crate::Renderer::set_hdr_output`]).
    pub hdr: Option<ImageTarget>,
    /// Exposed linear radiance, made when a caller first renders into an `Rgba16Float` target.
    pub linear: Option<ImageTarget>,
    /// The ground's light and what lies behind the clouds at lower resolution and the
    /// light-shaft volume (compose/), and the bind groups of the passes that write them.
    pub ground: ImageTarget,
    pub background: ImageTarget,
    pub shaft_volume: ImageTarget,
    pub intermediates: IntermediateGroups,
    /// The compose pass's group 1 for [`crate::Renderer::render`].
    pub own_outputs: ComposeTarget,
}

impl ImageTargets {
    pub fn new(device: &wgpu::Device, size: [u32; 2], keep_hdr: bool, compose: &mut ComposePass, s: &StandIns) -> Self {
        let ldr = ImageTarget::new(device, "cumulus.ldr", size, LDR_FORMAT);
        let hdr = keep_hdr.then(|| ImageTarget::new(device, "cumulus.hdr", size, HDR_FORMAT));
        let format = crate::compose::INTERMEDIATE_FORMAT;
        let ground = ImageTarget::new(device, "cumulus.ground", crate::compose::ground_size(size), format);
        let layers = crate::compose::background_size(size);
        let texture = crate::gpu::storage_texture_2d_array(device, "cumulus.background", layers, format);
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let background = ImageTarget { texture, view };
        let texture = crate::gpu::storage_texture_3d(
            device,
            "cumulus.shaft_volume",
            crate::compose::shaft_volume_size(size),
            format,
        );
        let shaft_volume = ImageTarget { view: texture.create_view(&Default::default()), texture };
        let intermediates = compose.bind_intermediates(device, &ground.view, &background.view, &shaft_volume.view);
        let outputs = [&ldr.view, hdr.as_ref().map_or(&s.hdr, |h| &h.view), &s.linear];
        let written = ComposeOutputs { linear: false, hdr: keep_hdr, caller_depth: false };
        let own_outputs = compose.bind_outputs(device, outputs, written, (&s.no_caller, &s.depth), &background.view);
        Self { size, ldr, hdr, linear: None, ground, background, shaft_volume, intermediates, own_outputs }
    }

    pub fn bytes(&self) -> u64 {
        [
            Some(&self.ldr),
            self.hdr.as_ref(),
            self.linear.as_ref(),
            Some(&self.ground),
            Some(&self.background),
            Some(&self.shaft_volume),
        ]
        .into_iter()
        .flatten()
        .map(|t| crate::gpu::texture_bytes(&t.texture))
        .sum()
    }
}

/// What a caller's frame target is, as far as its bind groups and pipeline care: its depth
/// buffer and how its values map to distance, and the colour target's format (linear radiance
/// or display-referred, and the embedding pipeline drawing into it).
#[derive(Clone, PartialEq)]
pub struct CallerKey {
    pub depth: Option<(wgpu::Texture, DepthProjection)>,
    pub format: wgpu::TextureFormat,
}

impl CallerKey {
    /// Whether the colour target takes linear radiance.
    pub fn linear(&self) -> bool {
        self.format == LINEAR_FORMAT
    }
}

/// The bind groups of frames into a caller's target described by `key`.
pub struct CallerBindings {
    pub key: CallerKey,
    /// The caller-depth uniform (when the caller has a depth buffer).
    uniform: Option<wgpu::Buffer>,
    pub sky_outputs: ComposeTarget,
    /// The tile pass's caller-depth groups (when there are clouds).
    pub raster: Option<CallerGroups>,
    /// The embedding pass's input: the compose pass's output the caller's target gets.
    pub embed: wgpu::BindGroup,
}

/// The renderer's parts a caller's bindings are made from.
pub struct CallerParts<'a> {
    pub compose: &'a mut ComposePass,
    pub embed: &'a mut EmbedPass,
    pub stand_ins: &'a StandIns,
    pub rasterizer: Option<&'a crate::raster::Rasterizer>,
}

impl CallerBindings {
    /// Builds the groups for `key`, making the linear target first if it is needed and missing.
    pub fn new(device: &wgpu::Device, key: CallerKey, targets: &mut ImageTargets, parts: CallerParts<'_>) -> Self {
        let s = parts.stand_ins;
        if key.linear() && targets.linear.is_none() {
            targets.linear = Some(ImageTarget::new(device, "cumulus.linear", targets.size, LINEAR_FORMAT));
        }
        let uniform = key.depth.as_ref().map(|(_, projection)| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cumulus.caller_depth"),
                contents: bytemuck::bytes_of(&CallerDepthUniform::new(projection)),
                usage: wgpu::BufferUsages::UNIFORM,
            })
        });
        let depth_view = key.depth.as_ref().map(|(texture, _)| crate::embed::depth_view(texture));
        let (uniform_ref, depth_ref) = match (&uniform, &depth_view) {
            (Some(u), Some(v)) => (u, v),
            _ => (&s.no_caller, &s.depth),
        };
        let hdr = targets.hdr.as_ref().map_or(&s.hdr, |h| &h.view);
        let (source, outputs) = if key.linear() {
            let linear = &targets.linear.as_ref().expect("made above").view;
            (linear, [&s.ldr, hdr, linear])
        } else {
            (&targets.ldr.view, [&targets.ldr.view, hdr, &s.linear])
        };
        let written =
            ComposeOutputs { linear: key.linear(), hdr: targets.hdr.is_some(), caller_depth: uniform.is_some() };
        let sky_outputs =
            parts.compose.bind_outputs(device, outputs, written, (uniform_ref, depth_ref), &targets.background.view);
        let shafts = &targets.shaft_volume.view;
        let raster = parts.rasterizer.map(|r| r.bind_caller(device, uniform_ref, depth_ref, shafts));
        parts.embed.add_format(device, key.format);
        let embed = parts.embed.bind_source(device, source);
        Self { key, uniform, sky_outputs, raster, embed }
    }

    pub fn bytes(&self) -> u64 {
        self.uniform.as_ref().map_or(0, |b| b.size())
    }
}

//! The compose passes: the ground under the clouds at lower resolution (`ground.wgsl`), the light
//! shafts' froxel volume (`light_shafts.wgsl`), and the compose pass itself: sky, sun disk and
//! ground, the clouds, their shadows and light shafts composed over them, exposed and tonemapped
//! (`compose.wgsl`, with the tonemappers of `tonemap.wgsl`) (or, where the caller's depth buffer
//! has geometry, the clouds in front of it). What the three share in group 2 is in
//! `compose_inputs.wgsl`.

pub mod sun_rect;

use crate::atmosphere::AtmosphereResources;
use crate::gpu::{ComputeShader, Timer};
use cumulus_core::scene::Tonemapper;
use sun_rect::SunRect;

/// The ground target's resolution is the image's divided by these (x, y): the ground's light
/// changes least across the screen (docs/lighting.md).
pub const GROUND_SCALE: [u32; 2] = [8, 2];
/// The light-shaft volume's froxel columns are about this many across the image, each 8 to 16
/// pixels wide: shafts change across the screen at the scale of the gaps between clouds (FLIP
/// against a march per pixel in docs/lighting.md).
pub const SHAFT_COLUMNS: u32 = 120;
/// Depth slices of the light-shaft volume (`SHAFT_SLICES` in compose_inputs.wgsl).
pub const SHAFT_SLICES: u32 = 32;
/// Format of the ground target and the shaft volume.
pub const INTERMEDIATE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The ground target's size for an image of `size`.
pub fn ground_size(size: [u32; 2]) -> [u32; 2] {
    [size[0].div_ceil(GROUND_SCALE[0]), size[1].div_ceil(GROUND_SCALE[1])]
}

/// The light-shaft volume's size for an image of `size`: square columns of
/// [`shaft_column_pixels`].
pub fn shaft_volume_size(size: [u32; 2]) -> [u32; 3] {
    let pixels = shaft_column_pixels(size);
    [size[0].div_ceil(pixels), size[1].div_ceil(pixels), SHAFT_SLICES]
}

/// Pixels per side of a light-shaft column for an image of `size`.
pub fn shaft_column_pixels(size: [u32; 2]) -> u32 {
    (size[0] / SHAFT_COLUMNS).clamp(8, 16)
}

/// The WGSL `TONEMAP_*` constant of a tonemapper (tonemap.wgsl), as `TONEMAPPER_VALUE`.
fn tonemap_value(t: Tonemapper) -> String {
    let index = match t {
        Tonemapper::Agx => 0,
        Tonemapper::Aces => 1,
        Tonemapper::Reinhard => 2,
        Tonemapper::Linear => 3,
    };
    format!("{index}u")
}

/// The compose pipeline of the sun's square for `tonemapper`, on `compose`'s layouts, timed as
/// pass `sun_disk`.
fn sun_pipeline(device: &wgpu::Device, compose: &ComputeShader, tonemapper: Tonemapper) -> ComputeShader {
    let value = tonemap_value(tonemapper);
    let mut sun = compose.sibling(device, &[("TONEMAPPER_VALUE", &value), ("SUN_PASS_VALUE", "true")]);
    sun.name = "sun_disk";
    sun
}

pub struct ComposePass {
    ground: ComputeShader,
    shafts: ComputeShader,
    /// Built for [`AGX`](Tonemapper::Agx) without the sun disk; its layouts make every bind
    /// group of the pass.
    compose: ComputeShader,
    /// The pipelines of the scene's tonemapper on `compose`'s layouts: the main dispatch's
    /// (none: `compose` is it) and the sun square's (`SUN_PASS` in compose.wgsl).
    tonemapped: (Tonemapper, Option<ComputeShader>, ComputeShader),
    inputs: [wgpu::BindGroup; 3],
}

/// The group-2 bind groups of the three passes (cloud shadows, cloud targets, shaft settings).
pub struct CloudGroups {
    ground: wgpu::BindGroup,
    shafts: wgpu::BindGroup,
    compose: wgpu::BindGroup,
}

/// The group-1 bind groups of the ground and shaft passes: their output targets.
pub struct IntermediateGroups {
    ground: wgpu::BindGroup,
    shafts: wgpu::BindGroup,
}

impl ComposePass {
    pub fn new(device: &wgpu::Device, atmosphere: &AtmosphereResources) -> Self {
        let ground = ComputeShader::new(device, "ground");
        let shafts = ComputeShader::new(device, "light_shafts");
        let compose = ComputeShader::new(device, "compose");
        let inputs = [&ground, &shafts, &compose].map(|s| atmosphere.bind_group0(device, s));
        let sun = sun_pipeline(device, &compose, Tonemapper::Agx);
        Self { ground, shafts, compose, tonemapped: (Tonemapper::Agx, None, sun), inputs }
    }

    /// Builds the compose pipelines for `tonemapper` unless they exist: the curve is a constant
    /// of the pipeline (`TONEMAPPER` in compose.wgsl). Cheap when nothing changed.
    pub fn set_tonemapper(&mut self, device: &wgpu::Device, tonemapper: Tonemapper) {
        if self.tonemapped.0 == tonemapper {
            return;
        }
        let main = (tonemapper != Tonemapper::Agx)
            .then(|| self.compose.sibling(device, &[("TONEMAPPER_VALUE", &tonemap_value(tonemapper))]));
        self.tonemapped = (tonemapper, main, sun_pipeline(device, &self.compose, tonemapper));
    }

    /// Output bind group (compose.wgsl group 1): the display-encoded `Rgba8Unorm`, absolute
    /// `Rgba32Float` and exposed `Rgba16Float` targets (each written when it has the image's
    /// size), the caller-depth uniform and the caller's depth view, and the ground target and
    /// shaft volume the other two passes write.
    pub fn bind_outputs(
        &self,
        device: &wgpu::Device,
        outputs: [&wgpu::TextureView; 3],
        caller: &wgpu::Buffer,
        caller_depth: &wgpu::TextureView,
        intermediates: (&wgpu::TextureView, &wgpu::TextureView),
    ) -> wgpu::BindGroup {
        let [ldr, hdr, linear] = outputs;
        use wgpu::BindingResource::TextureView;
        self.compose.bind_group(
            device,
            1,
            &[
                (0, TextureView(ldr)),
                (1, TextureView(hdr)),
                (2, TextureView(linear)),
                (3, caller.as_entire_binding()),
                (4, TextureView(caller_depth)),
                (5, TextureView(intermediates.0)),
                (6, TextureView(intermediates.1)),
            ],
        )
    }

    /// The ground and shaft passes' output groups: the ground target (of [`ground_size`]) and
    /// the shaft volume (of [`shaft_volume_size`]).
    pub fn bind_intermediates(
        &self,
        device: &wgpu::Device,
        ground: &wgpu::TextureView,
        shafts: &wgpu::TextureView,
    ) -> IntermediateGroups {
        use wgpu::BindingResource::TextureView;
        IntermediateGroups {
            ground: self.ground.bind_group(device, 1, &[(0, TextureView(ground))]),
            shafts: self.shafts.bind_group(device, 1, &[(0, TextureView(shafts))]),
        }
    }

    /// Cloud bind groups: a light uniform, its bounds buffer and transmittance map (see
    /// `light::ShadowInputs`), the clouds' radiance + transmittance and depth targets (any
    /// size other than the image's: no clouds) and the shaft settings.
    pub fn bind_clouds(
        &self,
        device: &wgpu::Device,
        shadows: &crate::light::ShadowInputs<'_>,
        clouds: (&wgpu::TextureView, &wgpu::TextureView),
        shafts: &wgpu::Buffer,
    ) -> CloudGroups {
        use wgpu::BindingResource::TextureView;
        let table = [
            (0, shadows.uniform.as_entire_binding()),
            (1, shadows.bounds.as_entire_binding()),
            (2, TextureView(shadows.map)),
            (3, TextureView(clouds.0)),
            (4, TextureView(clouds.1)),
            (5, shafts.as_entire_binding()),
        ];
        CloudGroups {
            ground: self.ground.bind_group(device, 2, &table),
            shafts: self.shafts.bind_group(device, 2, &table),
            compose: self.compose.bind_group(device, 2, &table),
        }
    }

    /// Records the ground, shaft and compose passes of an image of `size`, the compose pass as
    /// two dispatches where `sun` (the frame uniform's square) has pixels that may see the sun.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        intermediates: &IntermediateGroups,
        target: &wgpu::BindGroup,
        clouds: &CloudGroups,
        size: [u32; 2],
        sun: Option<SunRect>,
    ) {
        let [inputs_ground, inputs_shafts, inputs_compose] = &self.inputs;
        let ground = ground_size(size);
        self.ground.dispatch(
            encoder,
            timer,
            &[inputs_ground, &intermediates.ground, &clouds.ground],
            [ground[0].div_ceil(8), ground[1].div_ceil(8), 1],
        );
        let volume = shaft_volume_size(size);
        self.shafts.dispatch(
            encoder,
            timer,
            &[inputs_shafts, &intermediates.shafts, &clouds.shafts],
            [volume[0].div_ceil(8), volume[1].div_ceil(8), 1],
        );
        let (_, main, sun_pass) = &self.tonemapped;
        let groups = [inputs_compose, target, &clouds.compose];
        main.as_ref().unwrap_or(&self.compose).dispatch(
            encoder,
            timer,
            &groups,
            [size[0].div_ceil(8), size[1].div_ceil(8), 1],
        );
        if let Some(rect) = sun {
            sun_pass.dispatch(encoder, timer, &groups, [rect.size.div_ceil(8), rect.size.div_ceil(8), 1]);
        }
    }
}

//! The compose passes: what lies behind the clouds at lower resolution (`background.wgsl`: the
//! air's in-scatter, the ground under the clouds, less the light shafts' removal), the light
//! shafts' froxel volume (`light_shafts.wgsl`), and the compose pass itself: sky, sun disk and
//! ground, the clouds, their shadows and light shafts composed over them, exposed and tonemapped
//! (`compose.wgsl`, with the tonemappers of `tonemap.wgsl`) (or, where the caller's depth buffer
//! has geometry, the clouds in front of it). What the ground, shaft and compose passes share in
//! group 2 is in `compose_inputs.wgsl`.

pub mod sun_rect;

use crate::atmosphere::AtmosphereResources;
use crate::gpu::{ComputeShader, Timer};
use cumulus_core::scene::Tonemapper;
use std::collections::HashMap;
use sun_rect::SunRect;

/// The ground target's resolution is the image's divided by these (x, y): the ground's light
/// changes least across the screen (docs/lighting.md).
pub const GROUND_SCALE: [u32; 2] = [8, 2];
/// The background target has every row of the image and at least this many columns, each at
/// most 8 pixels wide (background.wgsl): the air's in-scatter changes slowly across the screen
/// but round the sun, whose glow spans a few degrees (at 240 columns a texel spans at most 0.4
/// degrees of a 90-degree view); the distance to the ground next to the horizon changes fast
/// down it.
pub const BACKGROUND_COLUMNS: u32 = 240;
/// The light-shaft volume's froxel columns are about this many across the image, each at most 16
/// pixels wide: shafts change across the screen at the scale of the gaps between clouds (FLIP
/// against a march per pixel in docs/lighting.md). Small images keep as many columns as they
/// have pixels, not fewer: with columns of at least 8 pixels a 96-pixel-wide image had 12, and
/// at the horizon under a low sun a column 8 rows high spread the air of the gap below the
/// clouds' far edge over the clouds above it (docs/lighting.md, "Shaft columns of small images").
pub const SHAFT_COLUMNS: u32 = 120;
/// Depth slices of the light-shaft volume (`SHAFT_SLICES` in shaft_lookup.wgsl, held to it by a
/// test).
pub const SHAFT_SLICES: u32 = 32;
/// Format of the ground and background targets and the shaft volume.
pub const INTERMEDIATE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The ground target's size for an image of `size`.
pub fn ground_size(size: [u32; 2]) -> [u32; 2] {
    [size[0].div_ceil(GROUND_SCALE[0]), size[1].div_ceil(GROUND_SCALE[1])]
}

/// The background target's size for an image of `size`: its two layers (toward the ground,
/// toward space; background.wgsl) as the third.
pub fn background_size(size: [u32; 2]) -> [u32; 3] {
    let pixels = (size[0] / BACKGROUND_COLUMNS).clamp(1, 8);
    [size[0].div_ceil(pixels), size[1], 2]
}

/// The light-shaft volume's size for an image of `size`: square columns of
/// [`shaft_column_pixels`].
pub fn shaft_volume_size(size: [u32; 2]) -> [u32; 3] {
    let pixels = shaft_column_pixels(size);
    [size[0].div_ceil(pixels), size[1].div_ceil(pixels), SHAFT_SLICES]
}

/// Pixels per side of a light-shaft column for an image of `size`.
pub fn shaft_column_pixels(size: [u32; 2]) -> u32 {
    (size[0] / SHAFT_COLUMNS).clamp(1, 16)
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

/// What a compose dispatch writes and reads besides the sky: its display output (8-bit
/// display-encoded, or exposed linear radiance in f16 for a caller's `Rgba16Float` target),
/// whether it also keeps absolute radiance in f32, and whether the caller's depth buffer hides
/// part of the image. Constants of the pipeline (compose.wgsl's `WRITE_LINEAR`, `WRITE_HDR`,
/// `CALLER_DEPTH`): on a software GPU the outputs' checks and stores and the caller-depth
/// lookup cost a seventh of the pass even where they do nothing (docs/lighting.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ComposeOutputs {
    pub linear: bool,
    pub hdr: bool,
    pub caller_depth: bool,
}

/// The compose pass's group 1 and what its pipelines must write for it.
#[derive(Clone)]
pub struct ComposeTarget {
    group: wgpu::BindGroup,
    outputs: ComposeOutputs,
}

/// The compose pipelines for `tonemapper` and `outputs` on `compose`'s layouts: the main
/// dispatch's and the sun square's (timed as pass `sun_disk`).
fn pipelines(
    device: &wgpu::Device,
    compose: &ComputeShader,
    tonemapper: Tonemapper,
    o: ComposeOutputs,
) -> [ComputeShader; 2] {
    let value = tonemap_value(tonemapper);
    let flag = |b: bool| if b { "true" } else { "false" };
    let defines = |sun: bool| {
        [
            ("TONEMAPPER_VALUE", value.as_str()),
            ("SUN_PASS_VALUE", flag(sun)),
            ("OUTPUT_LINEAR_VALUE", flag(o.linear)),
            ("OUTPUT_HDR_VALUE", flag(o.hdr)),
            ("CALLER_DEPTH_VALUE", flag(o.caller_depth)),
        ]
    };
    let main = compose.sibling(device, &defines(false));
    let mut sun = compose.sibling(device, &defines(true));
    sun.name = "sun_disk";
    [main, sun]
}

pub struct ComposePass {
    ground: ComputeShader,
    background: ComputeShader,
    shafts: ComputeShader,
    /// Built with the default constants; its layouts make every bind group of the pass.
    compose: ComputeShader,
    /// The scene's tonemapper, and for each kind of target bound so far its pipelines (main,
    /// sun square) for that tonemapper.
    tonemapper: Tonemapper,
    pipelines: HashMap<ComposeOutputs, [ComputeShader; 2]>,
    /// Group 0 of the ground, background, shaft and compose passes.
    inputs: [wgpu::BindGroup; 4],
}

/// The group-2 bind groups of the ground, shaft and compose passes (cloud shadows, cloud
/// targets, shaft settings).
pub struct CloudGroups {
    ground: wgpu::BindGroup,
    shafts: wgpu::BindGroup,
    compose: wgpu::BindGroup,
}

/// The group-1 bind groups of the ground, background and shaft passes: their targets.
pub struct IntermediateGroups {
    ground: wgpu::BindGroup,
    background: wgpu::BindGroup,
    shafts: wgpu::BindGroup,
}

impl ComposePass {
    pub fn new(device: &wgpu::Device, atmosphere: &AtmosphereResources) -> Self {
        let ground = ComputeShader::new(device, "ground");
        let background = ComputeShader::new(device, "background");
        let shafts = ComputeShader::new(device, "light_shafts");
        let compose = ComputeShader::new(device, "compose");
        let inputs = [&ground, &background, &shafts, &compose].map(|s| atmosphere.bind_group0(device, s));
        Self { ground, background, shafts, compose, tonemapper: Tonemapper::Agx, pipelines: HashMap::new(), inputs }
    }

    /// Rebuilds the compose pipelines for `tonemapper` unless they are for it already: the curve
    /// is a constant of the pipeline (`TONEMAPPER` in compose.wgsl). Cheap when nothing changed.
    pub fn set_tonemapper(&mut self, device: &wgpu::Device, tonemapper: Tonemapper) {
        if self.tonemapper == tonemapper {
            return;
        }
        self.tonemapper = tonemapper;
        for (outputs, p) in &mut self.pipelines {
            *p = pipelines(device, &self.compose, tonemapper, *outputs);
        }
    }

    /// Output bind group (compose.wgsl group 1): the display-encoded `Rgba8Unorm`, absolute
    /// `Rgba32Float` and exposed `Rgba16Float` targets (those `written` names are written, the
    /// others may be stand-ins), the caller-depth uniform and the caller's depth view, and the
    /// background target (a 2D array view); with the pipelines for it.
    pub fn bind_outputs(
        &mut self,
        device: &wgpu::Device,
        outputs: [&wgpu::TextureView; 3],
        written: ComposeOutputs,
        caller: (&wgpu::Buffer, &wgpu::TextureView),
        background: &wgpu::TextureView,
    ) -> ComposeTarget {
        let [ldr, hdr, linear] = outputs;
        let (caller, caller_depth) = caller;
        let (compose, tonemapper) = (&self.compose, self.tonemapper);
        self.pipelines.entry(written).or_insert_with(|| pipelines(device, compose, tonemapper, written));
        use wgpu::BindingResource::TextureView;
        let group = self.compose.bind_group(
            device,
            1,
            &[
                (0, TextureView(ldr)),
                (1, TextureView(hdr)),
                (2, TextureView(linear)),
                (3, caller.as_entire_binding()),
                (4, TextureView(caller_depth)),
                (5, TextureView(background)),
            ],
        );
        ComposeTarget { group, outputs: written }
    }

    /// The ground, background and shaft passes' groups: the ground target (of [`ground_size`])
    /// the first writes, the background target (of [`background_size`], a 2D array view) the
    /// second writes from it and from the shaft volume (of [`shaft_volume_size`]) the third
    /// writes.
    pub fn bind_intermediates(
        &self,
        device: &wgpu::Device,
        ground: &wgpu::TextureView,
        background: &wgpu::TextureView,
        shafts: &wgpu::TextureView,
    ) -> IntermediateGroups {
        use wgpu::BindingResource::TextureView;
        let background_inputs = [(0, TextureView(background)), (1, TextureView(shafts)), (2, TextureView(ground))];
        IntermediateGroups {
            ground: self.ground.bind_group(device, 1, &[(0, TextureView(ground))]),
            background: self.background.bind_group(device, 1, &background_inputs),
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

    /// Records the light-shaft pass of an image of `size`: after the light view's transmittance
    /// map, before the tile passes, which read the shafts in front of the clouds.
    pub fn encode_shafts(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        intermediates: &IntermediateGroups,
        clouds: &CloudGroups,
        size: [u32; 2],
    ) {
        let volume = shaft_volume_size(size);
        self.shafts.dispatch(
            encoder,
            timer,
            &[&self.inputs[2], &intermediates.shafts, &clouds.shafts],
            [volume[0].div_ceil(8), volume[1].div_ceil(8), 1],
        );
    }

    /// Records the ground, background and compose passes of an image of `size` (after
    /// [`ComposePass::encode_shafts`] and the tile passes), the compose pass as two dispatches
    /// where `sun` (the frame uniform's square) has pixels that may see the sun.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        intermediates: &IntermediateGroups,
        target: &ComposeTarget,
        clouds: &CloudGroups,
        size: [u32; 2],
        sun: Option<SunRect>,
    ) {
        let [inputs_ground, inputs_background, _, inputs_compose] = &self.inputs;
        let ground = ground_size(size);
        self.ground.dispatch(
            encoder,
            timer,
            &[inputs_ground, &intermediates.ground, &clouds.ground],
            [ground[0].div_ceil(8), ground[1].div_ceil(8), 1],
        );
        let background = background_size(size);
        self.background.dispatch(
            encoder,
            timer,
            &[inputs_background, &intermediates.background],
            [background[0].div_ceil(8), background[1].div_ceil(8), 1],
        );
        let [main, sun_pass] = &self.pipelines[&target.outputs];
        let groups = [inputs_compose, &target.group, &clouds.compose];
        main.dispatch(encoder, timer, &groups, [size[0].div_ceil(8), size[1].div_ceil(8), 1]);
        if let Some(rect) = sun {
            sun_pass.dispatch(encoder, timer, &groups, [rect.size.div_ceil(8), rect.size.div_ceil(8), 1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::SHAFT_SLICES;
    use crate::gpu::shaders::source;

    #[test]
    fn the_shaft_volume_has_the_slices_its_readers_expect() {
        let slices = format!("const SHAFT_SLICES: u32 = {SHAFT_SLICES}u;");
        assert!(source("light_shafts").contains(&slices), "shaft_lookup.wgsl's slices are not {slices}");
    }
}

//! The renderer: owns the passes and runs a frame, in three steps that say what they cost.
//!
//! 1. [`Renderer::configure`]: (re)builds the GPU state the scene's settings and the image size
//!    need (targets, the cloud lattice, the light view, the rasterizer and its particle LUTs from
//!    a [`LutStore`]), and grows tile bins that recent frames overflowed. Cheap when nothing
//!    changed: call it every frame.
//! 2. [`Renderer::update`]: uploads the frame's uniforms (camera, sun, time, exposure). Never
//!    allocates.
//! 3. [`Renderer::render`] / [`Renderer::render_to`]: record the frame's passes, top to bottom in
//!    `encode_frame`. Every bind group they use was built with its resources.
//!
//! Stills that must be exact use [`Renderer::render_still`], which waits for the frame's tile
//! counts and renders again after growing overflowed bins.
//!
//! A frame whose cloud-field and light-view uniforms equal those of the last frame recorded (a
//! still view: neither the camera, the sun nor the clouds' time moved) records neither the
//! field's generation nor the light view's binning, sort, occlusion and map, nor (while the
//! camera uniform is the one they were sorted for) the camera's tile lists: the buffers hold
//! them already.

mod cloud_layer;
mod inspect;
mod key_counts;
mod stand_ins;
mod still;
mod targets;

pub use inspect::{LightMap, SegmentCounts, TileLists};
pub use key_counts::Needed as TileKeys;
pub use still::{Image, render_image, render_image_with};

use crate::atmosphere::{Atmosphere, AtmosphereUniform, FrameUniform};
use crate::compose::ComposePass;
use crate::compose::sun_rect::SunRect;
use crate::embed::EmbedPass;
use crate::embed::FrameTarget;
use crate::gpu::Timer;
use crate::lut::LutStore;
use crate::raster::CallerGroups;
use crate::{Error, Result};
use cloud_layer::CloudLayer;
use cumulus_core::Scene;
use key_counts::KeyCounts;
use stand_ins::StandIns;
use targets::{CallerBindings, CallerKey, CallerParts, ImageTargets};

/// Linear HDR radiance target (kept only with [`Renderer::set_hdr_output`]): f32, because the
/// sun disk (about 1e9 cd/m^2) exceeds f16.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Display-referred output, sRGB-encoded by the compose pass.
pub const LDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Exposed linear radiance, for callers' `Rgba16Float` targets (allocated when first needed).
pub const LINEAR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The most passes a frame records (precompute and every digit pass of the two sorts included),
/// for the timer's query set (two timestamps each; WebGPU allows 4096 queries).
pub const MAX_PASSES: u32 = 256;

/// The per-frame input as last uploaded.
struct FrameInput {
    scene: Scene,
    atmosphere: AtmosphereUniform,
    /// The pixels the sun disk may touch, for the compose pass's sun dispatch.
    sun_rect: Option<SunRect>,
    /// Light occlusion runs (render.occlusion = "tiling").
    occlusion: bool,
    /// The frame renders a given particle set instead of generating the field; it lies between
    /// these altitudes (m), the shell the ray march covers.
    fixed_shell_m: Option<[f32; 2]>,
}

pub struct Renderer {
    atmosphere: Atmosphere,
    /// Sky, ground and clouds composed, exposed and tonemapped.
    compose: ComposePass,
    /// Draws a finished frame into a caller's colour target.
    embed: EmbedPass,
    stand_ins: StandIns,
    targets: Option<ImageTargets>,
    /// The cloud layer's GPU state; `None` without clouds.
    clouds: Option<CloudLayer>,
    /// Bind groups for the caller's frame target of the last `render_to`.
    caller: Option<CallerBindings>,
    /// Tile keys recent frames needed, read back late.
    key_counts: KeyCounts,
    /// Cloud inputs of the compose pass (shadows, cloud targets, shafts); see `bind_compose_clouds`.
    compose_clouds: crate::compose::CloudGroups,
    /// The compose pass's light-shaft settings (WGSL `Shafts` in compose.wgsl).
    shafts: wgpu::Buffer,
    /// Keep each frame's absolute radiance in an f32 target (`hdr_texture`).
    hdr_output: bool,
    frame: Option<FrameInput>,
    /// The atmosphere the precomputed LUTs were built for; `None` until the first build.
    built_for: Option<AtmosphereUniform>,
    /// Debug groups around each stage (GPU captures read like `encode_frame`); off on CPU
    /// adapters: Mesa lavapipe 22.3 crashes in vkCmdBeginDebugUtilsLabelEXT outside a pass.
    debug_groups: bool,
}

/// Records `record` inside a debug group named `label` when `on`.
fn debug_group(
    encoder: &mut wgpu::CommandEncoder,
    on: bool,
    label: &str,
    record: impl FnOnce(&mut wgpu::CommandEncoder),
) {
    if on {
        encoder.push_debug_group(label);
    }
    record(encoder);
    if on {
        encoder.pop_debug_group();
    }
}

impl Renderer {
    pub fn new(device: &wgpu::Device) -> Self {
        let atmosphere = Atmosphere::new(device);
        let compose = ComposePass::new(device, &atmosphere.resources);
        let stand_ins = StandIns::new(device);
        let shafts = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.compose.shafts"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let none = (&stand_ins.no_cloud, &stand_ins.no_cloud_depth);
        let compose_clouds = compose.bind_clouds(device, &stand_ins.no_shadows(), none, &shafts);
        Self {
            atmosphere,
            compose,
            embed: EmbedPass::new(device),
            stand_ins,
            targets: None,
            clouds: None,
            caller: None,
            key_counts: KeyCounts::new(device),
            compose_clouds,
            shafts,
            hdr_output: false,
            frame: None,
            built_for: None,
            debug_groups: device.adapter_info().device_type != wgpu::DeviceType::Cpu,
        }
    }

    /// (Re)builds what `scene`'s settings and `size` (which overrides the scene's image size)
    /// need and what changed since the last call: the image targets, the cloud field and light
    /// view (lattice, seed, weather map), the rasterizer and its particle LUTs (taken from
    /// `luts`, which may compute them: the one step that can take long). Also grows tile bins
    /// that frames read back since the last call overflowed (so call it after the previous
    /// frame's submission: it maps that frame's counts).
    ///
    /// Errors: a size beyond the device's limits, a weather map that cannot be read, LUTs that
    /// cannot be built, and any allocation the device cannot make ([`Error::OutOfMemory`],
    /// naming the size); the renderer then drops its size-dependent state, and a later call
    /// starts afresh.
    pub fn configure(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
        luts: &mut LutStore,
    ) -> Result<()> {
        let what = || format!("a {}x{} frame", size[0], size[1]);
        let result = crate::gpu::scoped(device, what, || self.configure_unscoped(device, queue, scene, size, luts));
        if result.is_err() {
            self.forget_resources(device);
        }
        result
    }

    fn configure_unscoped(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
        luts: &mut LutStore,
    ) -> Result<()> {
        let max = device.limits().max_texture_dimension_2d;
        if size[0] == 0 || size[1] == 0 || size[0] > max || size[1] > max {
            return Err(Error::InvalidParam {
                name: "image size".into(),
                value: format!("{}x{}", size[0], size[1]),
                allowed: format!("1..={max} pixels per side on this device (its max_texture_dimension_2d)"),
            });
        }
        self.compose.set_tonemapper(device, scene.render.tonemapper);
        let mut rebound = false;
        let new_targets = self.targets.as_ref().map(|t| (t.size, t.hdr.is_some())) != Some((size, self.hdr_output));
        if new_targets {
            self.targets = Some(ImageTargets::new(device, size, self.hdr_output, &mut self.compose, &self.stand_ins));
            rebound = true;
        }
        let shafts = &self.targets.as_ref().expect("made above").shaft_volume.view;
        if !scene.clouds.enabled {
            rebound |= self.clouds.take().is_some();
        } else {
            if self.clouds.as_ref().map(|c| &c.key) != Some(&cloud_layer::FieldKey::of(&scene.clouds)) {
                self.clouds = None;
                self.key_counts.forget(device);
                self.clouds = Some(CloudLayer::new(device, queue, &scene.clouds)?);
                rebound = true;
            }
            let clouds = self.clouds.as_mut().expect("built above");
            let rebuilt =
                clouds.configure_raster(device, queue, scene, size, luts, &self.atmosphere, &self.stand_ins, shafts)?;
            if new_targets && !rebuilt {
                clouds.bind_image(device, &self.stand_ins, shafts);
            }
            rebound |= rebuilt;
        }
        let needed = self.key_counts.latest(device);
        rebound |= self.grow(device, queue, needed)?;
        if rebound {
            self.caller = None;
            self.bind_compose_clouds(device);
        }
        Ok(())
    }

    /// Uploads the frame's uniforms for `scene` (camera, sun, time, exposure, light shafts, the
    /// mode of the clouds) at the configured size; allocates nothing.
    ///
    /// # Panics
    /// If called before [`Renderer::configure`].
    pub fn update(&mut self, queue: &wgpu::Queue, scene: &Scene) {
        let size = self.targets.as_ref().expect("Renderer::configure before update").size;
        let atmosphere = AtmosphereUniform::new(&scene.atmosphere, &scene.ground);
        let frame = FrameUniform::new(scene, size);
        self.atmosphere.resources.upload(queue, &atmosphere, &frame);
        let top_m = scene.clouds.altitude_m + scene.clouds.thickness_m;
        let shafts = [scene.clouds.altitude_m.to_bits(), u32::from(scene.render.light_shafts), 0, top_m.to_bits()];
        queue.write_buffer(&self.shafts, 0, bytemuck::cast_slice(&shafts));
        let occlusion = scene.render.occlusion == cumulus_core::scene::OcclusionMode::Tiling;
        let fixed_shell_m = self.frame.as_ref().and_then(|f| f.fixed_shell_m);
        if let Some(clouds) = &mut self.clouds {
            clouds.update(queue, scene, size, occlusion, fixed_shell_m);
        }
        let sun_rect = frame.sun_rect();
        self.frame = Some(FrameInput { scene: scene.clone(), atmosphere, sun_rect, occlusion, fixed_shell_m });
    }

    /// [`Renderer::configure`] then [`Renderer::update`], for a frame that generates its cloud
    /// field (forgetting a particle set given by [`Renderer::prepare_with_particles`]).
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
        luts: &mut LutStore,
    ) -> Result<()> {
        self.configure(device, queue, scene, size, luts)?;
        if let Some(frame) = &mut self.frame {
            frame.fixed_shell_m = None;
        }
        self.update(queue, scene);
        Ok(())
    }

    /// [`Renderer::prepare`], but the frame renders `particles` (world metres; at most the
    /// scene lattice's slot count) instead of generating the cloud field: for tests and for
    /// comparing with ground truth on a chosen particle set.
    pub fn prepare_with_particles(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
        luts: &mut LutStore,
        particles: &[cumulus_core::field::Particle],
    ) -> Result<()> {
        self.prepare(device, queue, scene, size, luts)?;
        let Some(clouds) = &mut self.clouds else {
            return Err(Error::InvalidParam {
                name: "clouds.enabled".into(),
                value: "false".into(),
                allowed: "true to render particles".into(),
            });
        };
        clouds.field.load(queue, particles)?;
        clouds.forget_recorded();
        // The ray march covers the altitudes of the given particles, wherever they are.
        let radius = f64::from(scene.atmosphere.planet_radius_m);
        let altitude = |p: &cumulus_core::field::Particle| {
            let c = glam::Vec3::from(p.center).as_dvec3() + glam::DVec3::new(0.0, radius, 0.0);
            (c.length() - radius) as f32
        };
        let low = particles.iter().map(|p| altitude(p) - p.radius()).fold(f32::INFINITY, f32::min);
        let high = particles.iter().map(|p| altitude(p) + p.radius()).fold(f32::NEG_INFINITY, f32::max);
        if let Some(frame) = &mut self.frame {
            frame.fixed_shell_m = Some(if low <= high { [low, high] } else { [0.0, 0.0] });
        }
        self.update(queue, scene);
        Ok(())
    }

    /// Whether each frame also keeps its absolute linear radiance (cd/m^2) in an f32 target,
    /// [`Renderer::hdr_texture`], for export and measurement (16 bytes a pixel: off by default).
    /// Takes effect at the next [`Renderer::configure`].
    pub fn set_hdr_output(&mut self, keep: bool) {
        self.hdr_output = keep;
    }

    /// Forces the atmosphere-only LUTs to be rebuilt on the next frame (benchmarks time them).
    pub fn invalidate_luts(&mut self) {
        self.built_for = None;
    }

    /// Records one frame into the renderer's own targets ([`Renderer::ldr_texture`], and
    /// [`Renderer::hdr_texture`] with [`Renderer::set_hdr_output`]): LUTs that changed, cloud
    /// particles, per-frame LUTs, then sky and clouds exposed and tonemapped.
    ///
    /// # Panics
    /// If called before [`Renderer::configure`] and [`Renderer::update`].
    pub fn render(&mut self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        let targets = self.targets.as_ref().expect("Renderer::configure before render");
        let outputs = targets.own_outputs.clone();
        let raster_caller = self.clouds.as_ref().and_then(|c| c.raster.as_ref()).map(|r| r.no_caller.clone());
        self.encode_frame(encoder, timer, &outputs, raster_caller.as_ref());
        timer.resolve(encoder);
    }

    /// Prepares frames into `target` ([`Renderer::render_to`]): checks it and builds its bind
    /// groups and the embedding pipeline for its colour format. Call it after each
    /// [`Renderer::configure`]; it rebuilds only when the target's depth texture, projection or
    /// colour format differ from the last call's, or configure rebuilt what they bind (a new
    /// swap-chain texture of the same format needs nothing).
    ///
    /// Errors: a target whose size is not the configured image size, an unsupported colour
    /// format, a depth texture that is not a depth format or cannot be bound, an invalid
    /// projection; also calling it before [`Renderer::configure`].
    pub fn configure_target(&mut self, device: &wgpu::Device, target: &FrameTarget<'_>) -> Result<()> {
        let key = self.target_key(target)?;
        if self.caller.as_ref().map(|c| &c.key) != Some(&key) {
            let parts = CallerParts {
                compose: &mut self.compose,
                embed: &mut self.embed,
                stand_ins: &self.stand_ins,
                rasterizer: self.clouds.as_ref().and_then(|c| c.raster.as_ref()).map(|r| &r.rasterizer),
            };
            let targets = self.targets.as_mut().expect("checked by target_key");
            self.caller = Some(CallerBindings::new(device, key, targets, parts));
        }
        Ok(())
    }

    /// The checked description of `target` its bindings are built for.
    fn target_key(&self, target: &FrameTarget<'_>) -> Result<CallerKey> {
        let Some(size) = self.targets.as_ref().map(|t| t.size) else {
            return Err(Error::InvalidParam {
                name: "frame target".into(),
                value: "given before Renderer::configure".into(),
                allowed: "after Renderer::configure".into(),
            });
        };
        let format = crate::embed::check_color(target.color, size)?;
        if let Some(d) = &target.depth {
            crate::embed::check_depth(d, size)?;
        }
        Ok(CallerKey { depth: target.depth.as_ref().map(|d| (d.texture.clone(), d.projection)), format })
    }

    /// Records one frame into the caller's colour target, honouring the caller's depth buffer:
    /// the caller's geometry (drawn with the scene's camera, see [`crate::embed::view_projection`])
    /// hides sky, ground and the clouds behind it, and its colour stays there with the clouds in
    /// front of it blended over it. The rasterizer stops integrating each pixel's clouds at the
    /// caller's depth, so a cloud the geometry cuts through keeps exactly its part in front
    /// (at `render.cloud_scale` > 1, up to the farthest geometry under each cloud pixel; each
    /// image pixel then drops cloud texels whose depth lies behind its own geometry). See
    /// [`FrameTarget`] for the formats and what they hold. Records only: the target's bindings
    /// come from [`Renderer::configure_target`].
    ///
    /// Errors: `target` is not the one last given to [`Renderer::configure_target`] since the
    /// last [`Renderer::configure`] (its depth texture, projection or colour format differ), or
    /// any error of `configure_target`'s checks.
    pub fn render_to(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        target: &FrameTarget<'_>,
    ) -> Result<()> {
        let key = self.target_key(target)?;
        let Some(caller) = self.caller.as_ref().filter(|c| c.key == key) else {
            return Err(Error::InvalidParam {
                name: "frame target".into(),
                value: "not configured: its depth texture, projection or colour format differ from the last Renderer::configure_target, or Renderer::configure rebuilt since".into(),
                allowed: "a target given to Renderer::configure_target after the last Renderer::configure".into(),
            });
        };
        let (outputs, raster_caller, embed) = (caller.sky_outputs.clone(), caller.raster.clone(), caller.embed.clone());
        self.encode_frame(encoder, timer, &outputs, raster_caller.as_ref());
        self.embed.encode(encoder, timer, &embed, target.color);
        timer.resolve(encoder);
        Ok(())
    }

    /// The frame's passes up to the compose pass, which writes the outputs `outputs` binds; the tile
    /// pass reads the caller's depth through `raster_caller`.
    fn encode_frame(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        outputs: &crate::compose::ComposeTarget,
        raster_caller: Option<&CallerGroups>,
    ) {
        let frame = self.frame.as_ref().expect("Renderer::update before render");
        let targets = self.targets.as_ref().expect("Renderer::configure before render");
        let size = targets.size;
        let sun_rect = frame.sun_rect;
        // Transmittance, multiple scattering and sky irradiance depend on the atmosphere alone.
        if self.built_for != Some(frame.atmosphere) {
            debug_group(encoder, self.debug_groups, "atmosphere LUTs", |encoder| {
                self.atmosphere.encode_precompute(encoder, timer);
            });
            self.built_for = Some(frame.atmosphere);
        }
        // Sky view and aerial perspective follow the camera and the sun; the tile passes add the
        // aerial perspective to the clouds.
        debug_group(encoder, self.debug_groups, "sky view and aerial perspective", |encoder| {
            self.atmosphere.encode_frame(encoder, timer);
        });
        if let Some(clouds) = &self.clouds {
            // Unless the buffers hold them from the last frame already (a still view), the
            // frame's cloud particles, from the ring lattice around the camera (unless a fixed
            // set was given), and their light view.
            let current = clouds.field_is_current();
            if frame.fixed_shell_m.is_none() && !current {
                debug_group(encoder, self.debug_groups, "cloud field", |encoder| {
                    clouds.field.encode(encoder, timer);
                });
            }
            // Their sun transmittance and the light-space transmittance map, by light-space tiles.
            if frame.occlusion && !current {
                debug_group(encoder, self.debug_groups, "light occlusion", |encoder| {
                    clouds.light.encode(encoder, timer, &clouds.field);
                });
            }
        }
        // The light shafts, from that map (zeros without clouds): the tile passes take them out
        // of the air in front of the clouds, the background pass out of the rest.
        debug_group(encoder, self.debug_groups, "light shafts", |encoder| {
            self.compose.encode_shafts(encoder, timer, &targets.intermediates, &self.compose_clouds, size);
        });
        if let Some(clouds) = &self.clouds {
            let current = clouds.field_is_current();
            // Per pixel: the particles shaded from the LUTs and blended as volumes, up to the
            // caller's depth.
            if let (Some(r), Some(caller)) = (&clouds.raster, raster_caller) {
                debug_group(encoder, self.debug_groups, "clouds", |encoder| {
                    r.rasterizer.encode(encoder, timer, &clouds.field, caller, current);
                });
            }
            // The keys the tile lists needed, read back a frame or two later.
            let camera = clouds.raster.as_ref().and_then(|r| r.rasterizer.bins()).map(|b| &b.key_count);
            self.key_counts.record(encoder, &clouds.light.bins.key_count, camera, &clouds.field.counts);
        }
        if let Some(clouds) = &mut self.clouds {
            clouds.mark_recorded();
        }
        // Sky, ground and shafts behind the clouds at lower resolution; then the clouds over them,
        // the sun; exposure, tonemap, sRGB.
        debug_group(encoder, self.debug_groups, "compose", |encoder| {
            self.compose.encode(encoder, timer, &targets.intermediates, outputs, &self.compose_clouds, size, sun_rect);
        });
    }

    /// Renders one frame into the renderer's own targets and submits it, then
    /// [`Renderer::grow_overflowed`]; again while a tile list overflowed: the still is exact. The
    /// blocking frame path, for stills and measurements.
    pub fn render_still(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, timer: &mut Timer) -> Result<()> {
        let size = self.targets.as_ref().map_or([0, 0], |t| t.size);
        loop {
            timer.begin_frame();
            crate::gpu::scoped(
                device,
                || format!("a {}x{} frame", size[0], size[1]),
                || {
                    let mut encoder =
                        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cumulus.frame") });
                    self.render(&mut encoder, timer);
                    queue.submit([encoder.finish()]);
                    Ok(())
                },
            )?;
            if !self.grow_overflowed(device, queue)? {
                return Ok(());
            }
        }
    }

    /// Waits for the tile counts of the frames submitted so far; if a tile list overflowed
    /// (keys were dropped), grows the bins, uploads the frame's uniforms again and returns true:
    /// the frame should be rendered again to be exact. Interactive use needs none of this:
    /// [`Renderer::configure`] grows the bins from counts read back late.
    pub fn grow_overflowed(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        let size = self.targets.as_ref().map_or([0, 0], |t| t.size);
        let needed = self.key_counts.wait(device);
        let what = || format!("the tile lists of a {}x{} frame", size[0], size[1]);
        match crate::gpu::scoped(device, what, || self.grow(device, queue, needed)) {
            Ok(false) => Ok(false),
            Ok(true) => {
                self.caller = None;
                self.bind_compose_clouds(device);
                if let Some(scene) = self.frame.as_ref().map(|f| f.scene.clone()) {
                    self.update(queue, &scene);
                }
                Ok(true)
            }
            Err(e) => {
                self.forget_resources(device);
                Err(e)
            }
        }
    }

    /// Grows the tile bins `needed` shows overflowed; whether anything grew.
    fn grow(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, needed: Option<TileKeys>) -> Result<bool> {
        match (&mut self.clouds, needed) {
            (Some(clouds), Some(needed)) => clouds.grow(device, queue, needed),
            _ => Ok(false),
        }
    }

    /// After a failed allocation: drops every resource that may be invalid.
    fn forget_resources(&mut self, device: &wgpu::Device) {
        self.targets = None;
        self.clouds = None;
        self.caller = None;
        self.key_counts.forget(device);
        self.bind_compose_clouds(device);
    }

    /// Rebinds the compose pass's cloud inputs to what the renderer holds now: the light view's
    /// shadows and the rasterizer's targets, or the "no clouds" stand-ins for what is missing.
    fn bind_compose_clouds(&mut self, device: &wgpu::Device) {
        let s = &self.stand_ins;
        let none = (&s.no_cloud, &s.no_cloud_depth);
        self.compose_clouds = match &self.clouds {
            None => self.compose.bind_clouds(device, &s.no_shadows(), none, &self.shafts),
            Some(c) => {
                let targets = c.raster.as_ref().and_then(|r| r.rasterizer.output_views()).unwrap_or(none);
                self.compose.bind_clouds(device, &c.light.shadow_inputs(), targets, &self.shafts)
            }
        };
    }

    /// The last frame's tile keys: (view, keys it needed, keys its bins hold) for the light view
    /// and the camera. Reads back two counters (for benchmarks and tests).
    pub fn tile_keys(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<(&'static str, u32, u32)>> {
        let mut out = Vec::new();
        if let Some(c) = &self.clouds {
            out.push(("light view", c.light.bins.needed(device, queue)?, c.light.bins.capacity));
            if let Some(bins) = c.raster.as_ref().and_then(|r| r.rasterizer.bins()) {
                out.push(("camera", bins.needed(device, queue)?, bins.capacity));
            }
        }
        Ok(out)
    }

    /// The linear HDR radiance of the last frame (cd/m^2 per channel), when kept
    /// ([`Renderer::set_hdr_output`]); `None` otherwise.
    pub fn hdr_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().and_then(|t| t.hdr.as_ref()).map(|t| &t.texture)
    }

    /// The tonemapped sRGB image of the last frame rendered with `render`, or with `render_to`
    /// into an 8-bit target (then with the alpha it blended with: 1 - cloud transmittance in
    /// front of the caller's geometry, 1 elsewhere).
    pub fn ldr_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().map(|t| &t.ldr.texture)
    }

    /// The clouds' radiance + transmittance and depth targets of the last frame.
    pub fn cloud_targets(&self) -> Option<(&wgpu::Texture, &wgpu::Texture)> {
        self.clouds.as_ref().and_then(|c| c.raster.as_ref()).and_then(|r| r.rasterizer.outputs())
    }

    /// GPU memory the renderer holds, bytes, by part: every buffer and texture it allocated
    /// (image targets, atmosphere, cloud field, light view, particle LUTs, rasterizer).
    pub fn gpu_bytes(&self) -> Vec<(&'static str, u64)> {
        let mut parts = vec![("atmosphere", self.atmosphere.resources.bytes())];
        if let Some(t) = &self.targets {
            let caller = self.caller.as_ref().map_or(0, CallerBindings::bytes);
            parts.push(("image targets", t.bytes() + self.stand_ins.bytes + caller + self.key_counts.bytes()));
        }
        if let Some(c) = &self.clouds {
            parts.extend(c.bytes());
        }
        parts
    }

    /// The cloud field's [kept, visible] particles in the latest frame whose counts were read
    /// back: a frame or two late, exact after [`Renderer::render_still`]. No readback of its own.
    pub fn particle_counts(&self) -> [u32; 2] {
        if self.clouds.is_some() { self.key_counts.particles() } else { [0, 0] }
    }

    /// The particle LUTs in use (`None` without clouds), for debug views.
    pub fn particle_luts(&self) -> Option<&crate::lut::ParticleLuts> {
        self.clouds.as_ref().and_then(|c| c.raster.as_ref()).map(|r| &*r.luts)
    }

    /// The atmosphere's resources (LUTs), for tests and debug views.
    pub fn atmosphere(&self) -> &crate::atmosphere::AtmosphereResources {
        &self.atmosphere.resources
    }
}

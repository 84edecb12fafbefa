//! The renderer: owns the passes and runs a frame. The frame's data flow reads top to bottom in
//! `Renderer::encode_frame`, which [`Renderer::render`] (into the renderer's own targets) and
//! [`Renderer::render_to`] (into the caller's, honouring its depth buffer) share.

use crate::atmosphere::{Atmosphere, AtmosphereUniform, FrameUniform};
use crate::compose::EmbedPass;
use crate::embed::{CallerDepthUniform, DepthProjection, FrameTarget};
use crate::field::CloudField;
use crate::gpu::{GpuContext, Timer};
use crate::light::{LightOcclusion, LightSettings, NoShadows};
use crate::sky::SkyPass;
use crate::{Error, Result};
use cumulus_core::Scene;
use cumulus_core::field::{CoverageMaps, FieldParams};
use cumulus_core::scene::BlendMode;

/// Linear HDR radiance target (kept only with [`Renderer::set_hdr_output`]): f32, because the
/// sun disk (about 1e9 cd/m^2) exceeds f16.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Display-referred output, sRGB-encoded by the sky pass.
pub const LDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Exposed linear radiance, for callers' `Rgba16Float` targets (allocated when first needed).
pub const LINEAR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The most passes a frame records (precompute and every digit pass of the two sorts included),
/// for the timer's query set (two timestamps each; WebGPU allows 4096 queries).
pub const MAX_PASSES: u32 = 256;

/// Size-dependent targets and the sky pass's output bind group for `render`.
struct Targets {
    size: [u32; 2],
    ldr: (wgpu::Texture, wgpu::TextureView),
    hdr: Option<(wgpu::Texture, wgpu::TextureView)>,
    linear: Option<(wgpu::Texture, wgpu::TextureView)>,
    sky_output: wgpu::BindGroup,
}

/// 1 x 1 stand-ins for the outputs and inputs a frame does not use: the sky pass writes an
/// output only when it has the image's size, and reads the caller's depth only when the
/// caller-depth uniform enables it.
struct StandIns {
    ldr: wgpu::TextureView,
    hdr: wgpu::TextureView,
    linear: wgpu::TextureView,
    depth: wgpu::TextureView,
    /// `CallerDepthUniform::NONE`.
    no_caller: wgpu::Buffer,
    bytes: u64,
}

impl StandIns {
    fn new(device: &wgpu::Device) -> Self {
        use wgpu::util::DeviceExt;
        let view = |format| {
            crate::gpu::storage_texture_2d(device, "cumulus.stand_in", [1, 1], format).create_view(&Default::default())
        };
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("cumulus.stand_in.depth"),
            size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let no_caller = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cumulus.caller_depth.none"),
            contents: bytemuck::bytes_of(&CallerDepthUniform::NONE),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bytes = 4 + 16 + 8 + 4 + no_caller.size();
        Self {
            ldr: view(LDR_FORMAT),
            hdr: view(HDR_FORMAT),
            linear: view(LINEAR_FORMAT),
            depth: depth.create_view(&Default::default()),
            no_caller,
            bytes,
        }
    }
}

pub struct Renderer {
    atmosphere: Atmosphere,
    sky: SkyPass,
    embed: EmbedPass,
    targets: Option<Targets>,
    /// Keep each frame's absolute radiance in an f32 target (`hdr_texture`).
    hdr_output: bool,
    stand_ins: StandIns,
    /// The caller-depth uniform of the last `render_to` with a depth buffer, and its projection.
    caller_uniform: Option<(DepthProjection, wgpu::Buffer)>,
    /// The atmosphere the precomputed LUTs were built for; `None` until the first build.
    built_for: Option<AtmosphereUniform>,
    atmosphere_uniform: AtmosphereUniform,
    frame_uniform: FrameUniform,
    /// The cloud layer's GPU state (rebuilt when its settings change); `None` without clouds.
    clouds: Option<Clouds>,
    no_shadows: NoShadows,
    /// Cloud inputs of the sky pass (shadows, cloud targets, shafts); see `bind_sky_clouds`.
    sky_clouds: wgpu::BindGroup,
    /// The frame renders a given particle set instead of generating the field; it lies between
    /// these altitudes (m), the shell the ray march covers.
    fixed_shell_m: Option<[f32; 2]>,
    /// Light occlusion runs (render.occlusion = "tiling").
    occlusion: bool,
    /// The sky pass's light-shaft settings (WGSL `Shafts` in sky.wgsl).
    shafts: wgpu::Buffer,
    /// Told about particle-LUT builds ([`Renderer::set_lut_observer`]).
    lut_observer: Option<LutObserver>,
}

/// A callback told about particle-LUT builds.
type LutObserver = Box<dyn FnMut(LutEvent<'_>) + Send>;

/// What the renderer reports about the particle LUTs it loads or builds (a build takes seconds
/// to minutes on a software GPU).
#[derive(Debug)]
pub enum LutEvent<'a> {
    /// Building: the stage and the fraction of it done, in 0..=1.
    Progress { stage: &'a str, fraction: f32 },
    /// Loaded or built: where they came from (a build that could not be cached says why).
    Ready(&'a crate::lut::LutSource),
}

/// The cloud layer on the GPU: its particles, their light occlusion and their rasterizer.
struct Clouds {
    key: FieldKey,
    field: CloudField,
    light: LightOcclusion,
    /// Mean density of the reference particle over its ball (occlusion's homogeneous stand-in).
    mean_fill: f32,
    /// The particle LUTs, the rasterizer reading them, and the image size it is set up for.
    raster: Option<(crate::lut::LutSettings, crate::lut::ParticleLuts, crate::raster::Rasterizer, [u32; 2])>,
}

/// How the rasterizer merges particles for `render`'s mode; the ray march covers the altitudes
/// `shell_m` (m) the particles lie in.
fn blending(render: &cumulus_core::scene::Render, shell_m: [f32; 2]) -> crate::raster::Blending {
    use crate::raster::Blending;
    match render.mode {
        BlendMode::Volume => Blending::Volume(render.blend_segments),
        BlendMode::Alpha => Blending::Alpha,
        BlendMode::Raymarch => {
            Blending::Raymarch { view_steps: render.raymarch_steps, shadow_steps: render.shadow_steps, shell_m }
        }
    }
}

/// The camera as the rasterizer sees it: the field's eye and reach, the image's field of view
/// whatever the clouds' resolution.
fn camera_view(scene: &Scene, params: &FieldParams, size: [u32; 2]) -> crate::raster::CameraView {
    let (forward, right, up) = scene.camera.basis();
    let tan_y = scene.camera.tan_half_fov_y();
    crate::raster::CameraView {
        eye: params.eye,
        forward,
        right,
        up,
        tan_half: [tan_y * size[0] as f32 / size[1] as f32, tan_y],
        far: params.far,
    }
}

/// Where the particle LUTs are cached: `CUMULUS_CACHE_DIR`, else the user's cache folder
/// (`XDG_CACHE_HOME` or `~/.cache`; an empty one counts as unset), else the temporary folder;
/// one file per set of settings. `None` when `CUMULUS_CACHE_DIR` is set but empty: caching off.
pub fn lut_cache_path(settings: &crate::lut::LutSettings) -> Option<std::path::PathBuf> {
    let set = |name| std::env::var_os(name).filter(|v| !v.is_empty()).map(std::path::PathBuf::from);
    let dir = match std::env::var_os("CUMULUS_CACHE_DIR") {
        Some(dir) if dir.is_empty() => return None,
        Some(dir) => std::path::PathBuf::from(dir),
        None => set("XDG_CACHE_HOME")
            .map(|d| d.join("cumulus"))
            .or_else(|| set("HOME").map(|h| h.join(".cache").join("cumulus")))
            .unwrap_or_else(|| std::env::temp_dir().join("cumulus")),
    };
    let hash = crc32fast::hash(settings.params_text().as_bytes());
    Some(dir.join(format!("particle_luts-{hash:08x}.bin")))
}

/// The capacity tile bins that overflowed grow to: a quarter above what the frame needed, at most
/// what the device's buffers allow; an error naming the limit when they are there already.
fn grown_capacity(name: &str, device: &wgpu::Device, needed: u32, capacity: u32) -> Result<u32> {
    let limits = device.limits();
    let most = crate::binning::sort::max_capacity(&limits);
    if capacity >= most {
        return Err(Error::InvalidParam {
            name: name.into(),
            value: format!("{needed} keys this frame"),
            allowed: format!(
                "at most {most} on this device (max_storage_buffer_binding_size {} B, max_buffer_size {} B): fewer particles (clouds.rings, cells_per_ring, layers) or a smaller image",
                limits.max_storage_buffer_binding_size, limits.max_buffer_size
            ),
        });
    }
    Ok(needed.saturating_add(needed / 4).min(most))
}

/// Steps of the light-shaft march per pixel.
const SHAFT_STEPS: u32 = 24;

/// Tile keys per particle slot the light bins start with; they grow if a frame needs more.
const LIGHT_KEYS_PER_SLOT: u32 = 4;

/// The cloud settings that size the field's buffers or fill its maps.
#[derive(Debug, Clone, PartialEq)]
struct FieldKey {
    rings: u32,
    cells_per_ring: u32,
    layers: u32,
    seed: u32,
    weather_map: Option<std::path::PathBuf>,
}

impl FieldKey {
    fn of(clouds: &cumulus_core::scene::Clouds) -> Self {
        Self {
            rings: clouds.rings,
            cells_per_ring: clouds.cells_per_ring,
            layers: clouds.layers,
            seed: clouds.seed,
            weather_map: clouds.weather_map.clone(),
        }
    }
}

impl Renderer {
    pub fn new(device: &wgpu::Device) -> Self {
        let atmosphere = Atmosphere::new(device);
        let sky = SkyPass::new(device, &atmosphere.resources);
        let no_shadows = NoShadows::new(device);
        let shafts = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulus.sky.shafts"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let sky_clouds =
            sky.bind_clouds(device, &no_shadows.inputs(), (&no_shadows.no_cloud, &no_shadows.no_depth), &shafts);
        Self {
            atmosphere,
            sky,
            embed: EmbedPass::new(),
            targets: None,
            hdr_output: false,
            stand_ins: StandIns::new(device),
            caller_uniform: None,
            built_for: None,
            atmosphere_uniform: bytemuck::Zeroable::zeroed(),
            frame_uniform: bytemuck::Zeroable::zeroed(),
            clouds: None,
            no_shadows,
            sky_clouds,
            fixed_shell_m: None,
            occlusion: true,
            shafts,
            lut_observer: None,
        }
    }

    /// Calls `observe` as particle LUTs are loaded or built (for a progress bar, and to tell the
    /// user when no cache file could be written).
    pub fn set_lut_observer(&mut self, observe: impl FnMut(LutEvent<'_>) + Send + 'static) {
        self.lut_observer = Some(Box::new(observe));
    }

    /// Takes the scene for the next frame: uploads uniforms and (re)creates the targets when the
    /// image size changes. `size` overrides the scene's image size.
    ///
    /// Errors: a size beyond the device's limits, a weather map that cannot be read, and any
    /// allocation the device cannot make ([`Error::OutOfMemory`], naming the size); the renderer
    /// then drops its size-dependent state, and a later `prepare` starts afresh.
    pub fn prepare(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, scene: &Scene, size: [u32; 2]) -> Result<()> {
        let result = crate::gpu::scoped(
            device,
            || format!("a {}x{} frame", size[0], size[1]),
            || self.prepare_unscoped(device, queue, scene, size),
        );
        if result.is_err() {
            self.forget_resources(device);
        }
        result
    }

    /// After a failed allocation: drops every resource that may be invalid.
    fn forget_resources(&mut self, device: &wgpu::Device) {
        self.targets = None;
        self.clouds = None;
        self.caller_uniform = None;
        self.bind_sky_clouds(device);
    }

    fn prepare_unscoped(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
    ) -> Result<()> {
        let max = device.limits().max_texture_dimension_2d;
        if size[0] == 0 || size[1] == 0 || size[0] > max || size[1] > max {
            return Err(Error::InvalidParam {
                name: "image size".into(),
                value: format!("{}x{}", size[0], size[1]),
                allowed: format!("1..={max} pixels per side on this device (its max_texture_dimension_2d)"),
            });
        }
        if self.targets.as_ref().map(|t| (t.size, t.hdr.is_some())) != Some((size, self.hdr_output)) {
            let target = |label, format| {
                let t = crate::gpu::storage_texture_2d(device, label, size, format);
                let v = t.create_view(&Default::default());
                (t, v)
            };
            let ldr = target("cumulus.ldr", LDR_FORMAT);
            let hdr = self.hdr_output.then(|| target("cumulus.hdr", HDR_FORMAT));
            let s = &self.stand_ins;
            let outputs = [&ldr.1, hdr.as_ref().map_or(&s.hdr, |h| &h.1), &s.linear];
            let sky_output = self.sky.bind_outputs(device, outputs, &s.no_caller, &s.depth);
            self.targets = Some(Targets { size, ldr, hdr, linear: None, sky_output });
        }
        self.atmosphere_uniform = AtmosphereUniform::new(&scene.atmosphere, &scene.ground);
        self.frame_uniform = FrameUniform::new(scene, size);
        self.atmosphere.resources.upload(queue, &self.atmosphere_uniform, &self.frame_uniform);
        self.fixed_shell_m = None;
        let top_m = scene.clouds.altitude_m + scene.clouds.thickness_m;
        let shafts =
            [scene.clouds.altitude_m.to_bits(), u32::from(scene.render.light_shafts), SHAFT_STEPS, top_m.to_bits()];
        queue.write_buffer(&self.shafts, 0, bytemuck::cast_slice(&shafts));
        self.prepare_field(device, queue, scene, size)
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
        particles: &[cumulus_core::field::Particle],
    ) -> Result<()> {
        self.prepare(device, queue, scene, size)?;
        let Some(clouds) = &self.clouds else {
            return Err(Error::InvalidParam {
                name: "clouds.enabled".into(),
                value: "false".into(),
                allowed: "true to render particles".into(),
            });
        };
        clouds.field.load(queue, particles)?;
        // The ray march covers the altitudes of the given particles, wherever they are.
        let radius = f64::from(scene.atmosphere.planet_radius_m);
        let altitude = |p: &cumulus_core::field::Particle| {
            let c = glam::Vec3::from(p.center).as_dvec3() + glam::DVec3::new(0.0, radius, 0.0);
            (c.length() - radius) as f32
        };
        let low = particles.iter().map(|p| altitude(p) - p.radius()).fold(f32::INFINITY, f32::min);
        let high = particles.iter().map(|p| altitude(p) + p.radius()).fold(f32::NEG_INFINITY, f32::max);
        self.fixed_shell_m = Some(if low <= high { [low, high] } else { [0.0, 0.0] });
        let result = crate::gpu::scoped(
            device,
            || format!("a {}x{} frame", size[0], size[1]),
            || self.prepare_field(device, queue, scene, size),
        );
        if result.is_err() {
            self.forget_resources(device);
        }
        result
    }

    /// The clouds' radiance + transmittance and depth targets of the last frame.
    pub fn cloud_targets(&self) -> Option<(&wgpu::Texture, &wgpu::Texture)> {
        self.clouds.as_ref().and_then(|c| c.raster.as_ref()).and_then(|(_, _, r, _)| r.outputs())
    }

    /// (Re)builds the cloud layer when its settings changed, and uploads the frame's generation
    /// and light-view parameters.
    fn prepare_field(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
    ) -> Result<()> {
        if !scene.clouds.enabled {
            if self.clouds.take().is_some() {
                self.bind_sky_clouds(device);
            }
            return Ok(());
        }
        let key = FieldKey::of(&scene.clouds);
        if self.clouds.as_ref().map(|c| &c.key) != Some(&key) {
            let maps = CoverageMaps::new(&scene.clouds)?;
            let field = CloudField::new(device, queue, &scene.clouds, &maps)?;
            let capacity = field.lattice.slots().saturating_mul(LIGHT_KEYS_PER_SLOT).max(1 << 16);
            self.build_light(device, queue, field, key, &scene.clouds, capacity)?;
        }
        self.prepare_raster(device, queue, scene, size)?;
        self.occlusion = scene.render.occlusion == cumulus_core::scene::OcclusionMode::Tiling;
        let params = FieldParams::new(scene, size[0] as f32 / size[1] as f32);
        let extinction = scene.clouds.extinction_per_m * scene.clouds.density;
        let clouds = self.clouds.as_mut().expect("built above");
        clouds.field.prepare(queue, &params);
        let max_radius = cumulus_core::field::generate::max_semi_axis(&clouds.field.lattice);
        let mean_cosine = cumulus_core::phase::PhaseFunction::from_clouds(&scene.clouds).mean_cosine() as f32;
        clouds.light.prepare(
            queue,
            params.toward_sun,
            extinction * clouds.mean_fill,
            max_radius,
            mean_cosine,
            scene.clouds.thickness_m,
            self.occlusion,
        );
        if let Some((_, _, raster, _)) = &mut clouds.raster {
            let shell_m =
                self.fixed_shell_m.unwrap_or_else(|| cumulus_core::field::generate::layer_shell(&scene.clouds));
            raster.set_blending(blending(&scene.render, shell_m));
            raster.prepare(queue, &camera_view(scene, &params, size), extinction);
        }
        Ok(())
    }

    /// Loads (or computes and caches) the particle LUTs the scene's clouds need and sets the
    /// rasterizer up for them, the field and the image size.
    fn prepare_raster(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
    ) -> Result<()> {
        let settings = crate::lut::LutSettings::new(&scene.clouds, scene.clouds.lut_quality);
        // The clouds' own resolution.
        let scale = scene.render.cloud_scale;
        let scaled = [size[0].div_ceil(scale), size[1].div_ceil(scale)];
        // A 1 x 1 cloud target reads as "no clouds" in the sky pass unless the image is 1 x 1
        // too: tiny images keep their clouds at full resolution.
        let size = if scaled == [1, 1] { size } else { scaled };
        let clouds = self.clouds.as_mut().expect("built before");
        if clouds.raster.as_ref().is_some_and(|(s, _, _, at)| *s == settings && *at == size) {
            return Ok(());
        }
        let luts = match clouds.raster.take() {
            Some((s, luts, _, _)) if s == settings => luts,
            _ => {
                let cache = lut_cache_path(&settings);
                let observer = &mut self.lut_observer;
                let mut progress = |stage: &str, fraction: f32| {
                    if let Some(observe) = observer.as_mut() {
                        observe(LutEvent::Progress { stage, fraction });
                    }
                };
                let (luts, source) = crate::lut::ParticleLuts::load_or_compute(
                    device,
                    queue,
                    &settings,
                    cache.as_deref(),
                    &mut Timer::disabled(),
                    &mut progress,
                )?;
                if let Some(observe) = self.lut_observer.as_mut() {
                    observe(LutEvent::Ready(&source));
                }
                luts
            }
        };
        let phase = cumulus_core::phase::PhaseFunction::from_clouds(&scene.clouds);
        let mut raster =
            crate::raster::Rasterizer::new(device, &self.atmosphere.resources, &luts, &phase, clouds.mean_fill);
        raster.resize(device, queue, size, &clouds.field, &clouds.light, &luts, 0)?;
        clouds.raster = Some((settings, luts, raster, size));
        self.bind_sky_clouds(device);
        Ok(())
    }

    fn build_light(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        field: CloudField,
        key: FieldKey,
        clouds: &cumulus_core::scene::Clouds,
        capacity: u32,
    ) -> Result<()> {
        let light = LightOcclusion::new(device, queue, &field, LightSettings::default(), capacity)?;
        let noise = cumulus_core::noise::NoiseVolume::new(clouds.seed);
        let mean_fill = cumulus_core::field::occlusion::mean_fill(clouds.density_model, &noise, 24);
        self.clouds = Some(Clouds { key, field, light, mean_fill, raster: None });
        self.bind_sky_clouds(device);
        Ok(())
    }

    /// Rebinds the sky pass's cloud inputs to what the renderer holds now: the light view's
    /// shadows and the rasterizer's targets, or the "no clouds" stand-ins for what is missing.
    fn bind_sky_clouds(&mut self, device: &wgpu::Device) {
        let none = (&self.no_shadows.no_cloud, &self.no_shadows.no_depth);
        self.sky_clouds = match &self.clouds {
            None => self.sky.bind_clouds(device, &self.no_shadows.inputs(), none, &self.shafts),
            Some(c) => {
                let targets = c.raster.as_ref().and_then(|(_, _, r, _)| r.output_views()).unwrap_or(none);
                self.sky.bind_clouds(device, &c.light.shadow_inputs(), targets, &self.shafts)
            }
        };
    }

    /// The last frame's tile keys: (view, keys it needed, keys its bins hold) for the light view
    /// and the camera. Reads back two counters (for benchmarks and tests).
    pub fn tile_keys(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<(&'static str, u32, u32)>> {
        let mut out = Vec::new();
        if let Some(c) = &self.clouds {
            out.push(("light view", c.light.bins.needed(device, queue)?, c.light.bins.capacity));
            if let Some(bins) = c.raster.as_ref().and_then(|(_, _, r, _)| r.bins()) {
                out.push(("camera", bins.needed(device, queue)?, bins.capacity));
            }
        }
        Ok(out)
    }

    /// After a frame: if the light view's or the camera's tile lists overflowed their buffers
    /// (some keys were dropped), grows them so the next frame fits, and returns true: the frame
    /// should be rendered again. Reads back one counter, so interactive use calls it now and then.
    pub fn grow_if_overflowed(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
    ) -> Result<bool> {
        let result = crate::gpu::scoped(
            device,
            || format!("the tile lists of a {}x{} frame", size[0], size[1]),
            || self.grow_unscoped(device, queue, scene, size),
        );
        if result.is_err() {
            self.forget_resources(device);
        }
        result
    }

    fn grow_unscoped(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
    ) -> Result<bool> {
        let Some(clouds) = &mut self.clouds else { return Ok(false) };
        // The camera's bins first: they only need the rasterizer rebuilt.
        if let Some((_, luts, raster, at)) = &mut clouds.raster
            && let Some(bins) = raster.bins()
        {
            let needed = bins.needed(device, queue)?;
            if needed > bins.capacity {
                let capacity = grown_capacity("camera tile keys", device, needed, bins.capacity)?;
                raster.resize(device, queue, *at, &clouds.field, &clouds.light, luts, capacity)?;
                self.bind_sky_clouds(device);
                self.prepare_field(device, queue, scene, size)?;
                return Ok(true);
            }
        }
        let clouds = self.clouds.as_ref().expect("checked above");
        let needed = clouds.light.bins.needed(device, queue)?;
        if needed <= clouds.light.bins.capacity {
            return Ok(false);
        }
        let capacity = grown_capacity("light-view tile keys", device, needed, clouds.light.bins.capacity)?;
        let Clouds { key, field, .. } = self.clouds.take().expect("checked above");
        self.build_light(device, queue, field, key, &scene.clouds, capacity)?;
        self.prepare_field(device, queue, scene, size)?;
        Ok(true)
    }

    /// Forces the atmosphere-only LUTs to be rebuilt on the next frame (benchmarks time them).
    pub fn invalidate_luts(&mut self) {
        self.built_for = None;
    }

    /// Whether each frame also keeps its absolute linear radiance (cd/m^2) in an f32 target,
    /// [`Renderer::hdr_texture`], for export and measurement (16 bytes a pixel: off by default).
    /// Takes effect at the next [`Renderer::prepare`].
    pub fn set_hdr_output(&mut self, keep: bool) {
        self.hdr_output = keep;
    }

    /// Records one frame into the renderer's own targets ([`Renderer::ldr_texture`], and
    /// [`Renderer::hdr_texture`] with [`Renderer::set_hdr_output`]): LUTs that changed, cloud
    /// particles, per-frame LUTs, then sky and clouds exposed and tonemapped.
    ///
    /// # Panics
    /// If called before [`Renderer::prepare`].
    pub fn render(&mut self, device: &wgpu::Device, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        let targets = self.targets.as_ref().expect("Renderer::prepare before render");
        let (sky_output, size) = (targets.sky_output.clone(), targets.size);
        let (no_caller, no_depth) = (self.stand_ins.no_caller.clone(), self.stand_ins.depth.clone());
        self.encode_frame(device, encoder, timer, (&no_caller, &no_depth), &sky_output, size);
        timer.resolve(encoder);
    }

    /// Records one frame into the caller's colour target, honouring the caller's depth buffer:
    /// the caller's geometry (drawn with the scene's camera, see [`crate::embed::view_projection`])
    /// hides sky, ground and the clouds behind it, and its colour stays there with the clouds in
    /// front of it blended over it. The rasterizer stops integrating each pixel's clouds at the
    /// caller's depth, so a cloud the geometry cuts through keeps exactly its part in front
    /// (at `render.cloud_scale` > 1, up to the farthest geometry under each cloud pixel; each
    /// image pixel then drops cloud texels whose depth lies behind its own geometry). See
    /// [`FrameTarget`] for the formats and what they hold.
    ///
    /// Errors: a target whose size is not the prepared image size, an unsupported colour format,
    /// a depth texture that is not a depth format or cannot be bound, an invalid projection;
    /// also calling it before [`Renderer::prepare`].
    pub fn render_to(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        target: &FrameTarget<'_>,
    ) -> Result<()> {
        let Some(size) = self.targets.as_ref().map(|t| t.size) else {
            return Err(Error::InvalidParam {
                name: "Renderer::render_to".into(),
                value: "called before prepare".into(),
                allowed: "after Renderer::prepare".into(),
            });
        };
        let format = crate::embed::check_color(target.color, size)?;
        let depth_view = target.depth.as_ref().map(|d| crate::embed::check_depth(d, size)).transpose()?;
        if let Some(d) = &target.depth
            && self.caller_uniform.as_ref().map(|(p, _)| p) != Some(&d.projection)
        {
            use wgpu::util::DeviceExt;
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cumulus.caller_depth"),
                contents: bytemuck::bytes_of(&CallerDepthUniform::new(&d.projection)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            self.caller_uniform = Some((d.projection, buffer));
        }
        let hdr_float = format == LINEAR_FORMAT;
        let targets = self.targets.as_mut().expect("checked above");
        if hdr_float && targets.linear.is_none() {
            let t = crate::gpu::storage_texture_2d(device, "cumulus.linear", size, LINEAR_FORMAT);
            let v = t.create_view(&Default::default());
            targets.linear = Some((t, v));
        }
        let targets = self.targets.as_ref().expect("checked above");
        let s = &self.stand_ins;
        let caller = match (&depth_view, &self.caller_uniform) {
            (Some(view), Some((_, buffer))) => (buffer.clone(), view.clone()),
            _ => (s.no_caller.clone(), s.depth.clone()),
        };
        let hdr = targets.hdr.as_ref().map_or(&s.hdr, |h| &h.1);
        let (source, outputs) = if hdr_float {
            let linear = &targets.linear.as_ref().expect("made above").1;
            (linear, [&s.ldr, hdr, linear])
        } else {
            (&targets.ldr.1, [&targets.ldr.1, hdr, &s.linear])
        };
        let sky_output = self.sky.bind_outputs(device, outputs, &caller.0, &caller.1);
        let source = source.clone();
        self.encode_frame(device, encoder, timer, (&caller.0, &caller.1), &sky_output, size);
        self.embed.encode(device, encoder, timer, &source, target.color);
        timer.resolve(encoder);
        Ok(())
    }

    /// The frame's passes up to the sky pass, which writes the outputs `sky_output` binds.
    fn encode_frame(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
        caller: (&wgpu::Buffer, &wgpu::TextureView),
        sky_output: &wgpu::BindGroup,
        size: [u32; 2],
    ) {
        // Transmittance, multiple scattering and sky irradiance depend on the atmosphere alone.
        if self.built_for != Some(self.atmosphere_uniform) {
            self.atmosphere.encode_precompute(encoder, timer);
            self.built_for = Some(self.atmosphere_uniform);
        }
        if let Some(clouds) = &self.clouds {
            // The frame's cloud particles, from the ring lattice around the camera (unless a
            // fixed set was given).
            if self.fixed_shell_m.is_none() {
                clouds.field.encode(encoder, timer);
            }
            // Their sun transmittance and the light-space transmittance map, by light-space tiles.
            if self.occlusion {
                clouds.light.encode(device, encoder, timer, &clouds.field);
            }
            // Per pixel: the particles shaded from the LUTs and blended as volumes, up to the
            // caller's depth.
            if let Some((_, _, raster, _)) = &clouds.raster {
                raster.encode(device, encoder, timer, &clouds.field, caller);
            }
        }
        // Sky view and aerial perspective follow the camera and the sun.
        self.atmosphere.encode_frame(encoder, timer);
        // Sky, sun and ground radiance, the clouds over them; exposure, tonemap, sRGB.
        self.sky.encode(encoder, timer, sky_output, &self.sky_clouds, size);
    }

    /// The linear HDR radiance of the last frame (cd/m^2 per channel), when kept
    /// ([`Renderer::set_hdr_output`]); `None` otherwise.
    pub fn hdr_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().and_then(|t| t.hdr.as_ref()).map(|(t, _)| t)
    }

    /// The tonemapped sRGB image of the last frame rendered with `render`, or with `render_to`
    /// into an 8-bit target (then with the alpha it blended with: 1 - cloud transmittance in
    /// front of the caller's geometry, 1 elsewhere).
    pub fn ldr_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().map(|t| &t.ldr.0)
    }

    /// GPU memory the renderer holds, bytes, by part: every buffer and texture it allocated
    /// (image targets, atmosphere, cloud field, light view, particle LUTs, rasterizer).
    pub fn gpu_bytes(&self) -> Vec<(&'static str, u64)> {
        let mut parts = vec![("atmosphere", self.atmosphere.resources.bytes())];
        if let Some(t) = &self.targets {
            let optional =
                [&t.hdr, &t.linear].into_iter().flatten().map(|(t, _)| crate::gpu::texture_bytes(t)).sum::<u64>();
            let caller = self.caller_uniform.as_ref().map_or(0, |(_, b)| b.size());
            parts.push((
                "image targets",
                crate::gpu::texture_bytes(&t.ldr.0) + optional + self.stand_ins.bytes + caller,
            ));
        }
        if let Some(c) = &self.clouds {
            parts.push(("cloud field", c.field.bytes_allocated()));
            parts.push(("light view", c.light.bytes()));
            if let Some((_, luts, raster, _)) = &c.raster {
                parts.push(("particle LUTs", luts.bytes()));
                parts.push(("rasterizer", raster.bytes()));
            }
        }
        parts
    }

    /// The cloud field of the last prepared frame (`None` when clouds are disabled).
    pub fn field(&self) -> Option<&CloudField> {
        self.clouds.as_ref().map(|c| &c.field)
    }

    /// The light view of the last prepared frame (`None` when clouds are disabled).
    pub fn light(&self) -> Option<&LightOcclusion> {
        self.clouds.as_ref().map(|c| &c.light)
    }

    /// The camera view's rasterizer and the cloud image size it is set up for (`None` without
    /// clouds): its tile bins feed debug views.
    pub fn rasterizer(&self) -> Option<(&crate::raster::Rasterizer, [u32; 2])> {
        self.clouds.as_ref().and_then(|c| c.raster.as_ref()).map(|(_, _, r, at)| (r, *at))
    }

    /// The particle LUTs in use (`None` without clouds), for debug views.
    pub fn particle_luts(&self) -> Option<&crate::lut::ParticleLuts> {
        self.clouds.as_ref().and_then(|c| c.raster.as_ref()).map(|(_, luts, _, _)| luts)
    }

    /// The atmosphere's resources (LUTs), for tests and debug views.
    pub fn atmosphere(&self) -> &crate::atmosphere::AtmosphereResources {
        &self.atmosphere.resources
    }
}

/// A rendered still: linear radiance and the tonemapped sRGB pixels, row-major, top row first.
pub struct Image {
    pub size: [u32; 2],
    pub hdr: Vec<[f32; 4]>,
    pub ldr: Vec<[u8; 4]>,
}

/// Renders one still of `scene` at `size` headlessly and reads it back.
pub fn render_image(ctx: &GpuContext, scene: &Scene, size: [u32; 2]) -> Result<Image> {
    render_image_observed(ctx, scene, size, |_| {})
}

/// [`render_image`], telling `observe` about the particle LUTs' build.
pub fn render_image_observed(
    ctx: &GpuContext,
    scene: &Scene,
    size: [u32; 2],
    observe: impl FnMut(LutEvent<'_>) + Send + 'static,
) -> Result<Image> {
    let mut renderer = Renderer::new(&ctx.device);
    renderer.set_lut_observer(observe);
    renderer.set_hdr_output(true);
    renderer.prepare(&ctx.device, &ctx.queue, scene, size)?;
    let frame = || format!("a {}x{} frame", size[0], size[1]);
    loop {
        crate::gpu::scoped(&ctx.device, frame, || {
            let mut encoder =
                ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cumulus.frame") });
            renderer.render(&ctx.device, &mut encoder, &mut Timer::disabled());
            ctx.queue.submit([encoder.finish()]);
            Ok(())
        })?;
        if !renderer.grow_if_overflowed(&ctx.device, &ctx.queue, scene, size)? {
            break;
        }
    }
    let what = || format!("reading back a {}x{} image", size[0], size[1]);
    let hdr = crate::gpu::scoped(&ctx.device, what, || {
        crate::gpu::read_texture_rgba32f(&ctx.device, &ctx.queue, renderer.hdr_texture().expect("prepared"))
    })?;
    let ldr_bytes = crate::gpu::scoped(&ctx.device, what, || {
        crate::gpu::readback::read_texture_bytes(&ctx.device, &ctx.queue, renderer.ldr_texture().expect("prepared"))
    })?;
    Ok(Image { size, hdr, ldr: bytemuck::pod_collect_to_vec(&ldr_bytes) })
}

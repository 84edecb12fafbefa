//! The cloud layer on the GPU: its particles, their light occlusion, and the camera view's
//! rasterizer with the particle LUTs it reads. What is rebuilt when a setting changes is decided
//! here; the per-frame uniforms are uploaded by [`CloudLayer::update`].

use super::key_counts::Needed;
use super::stand_ins::StandIns;
use crate::atmosphere::Atmosphere;
use crate::field::{CloudField, FieldUniform};
use crate::light::{LightOcclusion, LightSettings, LightUniform};
use crate::lut::{LutSettings, LutStore, ParticleLuts};
use crate::raster::{Blending, CallerGroups, CameraView, Rasterizer};
use crate::{Error, Result};
use cumulus_core::Scene;
use cumulus_core::field::{CoverageMaps, FieldParams};
use cumulus_core::scene::{BlendMode, Clouds};
use std::sync::Arc;

/// Tile keys per particle slot the light bins start with; they grow if a frame needs more.
const LIGHT_KEYS_PER_SLOT: u32 = 4;

/// The cloud settings that size the field's buffers or fill its maps.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldKey {
    rings: u32,
    cells_per_ring: u32,
    layers: u32,
    seed: u32,
    weather_map: Option<std::path::PathBuf>,
    weather_map_height: bool,
}

impl FieldKey {
    pub fn of(clouds: &Clouds) -> Self {
        Self {
            rings: clouds.rings,
            cells_per_ring: clouds.cells_per_ring,
            layers: clouds.layers,
            seed: clouds.seed,
            weather_map: clouds.weather_map.clone(),
            weather_map_height: clouds.weather_map_height,
        }
    }
}

/// The camera view of the clouds: the particle LUTs, the rasterizer reading them, the cloud
/// image size it is set up for, and its tile pass's group for frames without a caller depth.
pub struct CloudRaster {
    pub settings: LutSettings,
    pub luts: Arc<ParticleLuts>,
    pub rasterizer: Rasterizer,
    pub size: [u32; 2],
    pub no_caller: CallerGroups,
}

pub struct CloudLayer {
    pub key: FieldKey,
    pub field: CloudField,
    pub light: LightOcclusion,
    /// Mean density of the reference particle over its ball (occlusion's homogeneous stand-in).
    pub mean_fill: f32,
    pub raster: Option<CloudRaster>,
    /// The frame's generation and light-view uniforms (as last uploaded), and those of the
    /// particles and light view the GPU buffers hold from the last frame recorded: `None` when
    /// those are gone (grown light bins, particles loaded in their place).
    uniforms: Option<(FieldUniform, LightUniform)>,
    recorded: Option<(FieldUniform, LightUniform)>,
}

/// The clouds' own image size: the image's divided by `render.cloud_scale`. A 1 x 1 cloud target
/// reads as "no clouds" in the compose pass unless the image is 1 x 1 too: tiny images keep their
/// clouds at full resolution.
fn cloud_size(scene: &Scene, size: [u32; 2]) -> [u32; 2] {
    let scale = scene.render.cloud_scale;
    let scaled = [size[0].div_ceil(scale), size[1].div_ceil(scale)];
    if scaled == [1, 1] { size } else { scaled }
}

/// How the rasterizer merges particles for `render`'s mode; the ray march covers the altitudes
/// `shell_m` (m) the particles lie in.
fn blending(render: &cumulus_core::scene::Render, shell_m: [f32; 2]) -> Blending {
    match render.mode {
        BlendMode::Volume => Blending::Volume(render.blend_segments),
        BlendMode::Alpha => Blending::Alpha,
        BlendMode::Raymarch => Blending::Raymarch {
            view_steps: render.raymarch_steps,
            shadow_steps: render.shadow_steps,
            octaves: render.raymarch_octaves,
            shell_m,
        },
    }
}

/// The camera as the rasterizer sees it: the field's eye and reach, the image's field of view
/// whatever the clouds' resolution.
pub(super) fn camera_view(scene: &Scene, params: &FieldParams, size: [u32; 2]) -> CameraView {
    let (forward, right, up) = scene.camera.basis();
    let tan_y = scene.camera.tan_half_fov_y();
    CameraView {
        eye: params.eye,
        forward,
        right,
        up,
        tan_half: [tan_y * size[0] as f32 / size[1] as f32, tan_y],
        far: params.far,
    }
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

impl CloudLayer {
    /// The field of `clouds` (its lattice, coverage maps) and its light view.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, clouds: &Clouds) -> Result<Self> {
        let maps = CoverageMaps::new(clouds)?;
        let field = CloudField::new(device, queue, clouds, &maps)?;
        let capacity = field.lattice.slots().saturating_mul(LIGHT_KEYS_PER_SLOT).max(1 << 16);
        let light = LightOcclusion::new(device, queue, &field, LightSettings::default(), capacity)?;
        let noise = cumulus_core::noise::NoiseVolume::new(clouds.seed);
        let mean_fill = cumulus_core::field::occlusion::mean_fill(clouds.density_model, &noise, 24);
        Ok(Self { key: FieldKey::of(clouds), field, light, mean_fill, raster: None, uniforms: None, recorded: None })
    }

    /// Sets the camera view up for `scene`'s LUT settings and the image `size`, taking the LUTs
    /// from `luts` when they change; its tile pass reads the image's light-shaft volume
    /// `shafts`. Returns whether the rasterizer was rebuilt.
    #[allow(clippy::too_many_arguments)]
    pub fn configure_raster(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
        luts: &mut LutStore,
        atmosphere: &Atmosphere,
        stand_ins: &StandIns,
        shafts: &wgpu::TextureView,
    ) -> Result<bool> {
        let settings = LutSettings::new(&scene.clouds, scene.clouds.lut_quality);
        let size = cloud_size(scene, size);
        if self.raster.as_ref().is_some_and(|r| r.settings == settings && r.size == size) {
            return Ok(false);
        }
        let luts = match self.raster.take() {
            Some(r) if r.settings == settings => r.luts,
            _ => luts.get(device, queue, &settings)?,
        };
        let phase = cumulus_core::phase::PhaseFunction::from_clouds(&scene.clouds);
        let mut rasterizer = Rasterizer::new(device, &atmosphere.resources, &luts, &phase, self.mean_fill);
        rasterizer.resize(device, queue, size, &self.field, &self.light, &luts, 0)?;
        let no_caller = rasterizer.bind_caller(device, &stand_ins.no_caller, &stand_ins.depth, shafts);
        self.raster = Some(CloudRaster { settings, luts, rasterizer, size, no_caller });
        Ok(true)
    }

    /// Rebinds the tile pass's inputs from the image (no caller depth) to a new light-shaft
    /// volume `shafts`, after the image's targets were made again.
    pub fn bind_image(&mut self, device: &wgpu::Device, stand_ins: &StandIns, shafts: &wgpu::TextureView) {
        if let Some(r) = &mut self.raster {
            r.no_caller = r.rasterizer.bind_caller(device, &stand_ins.no_caller, &stand_ins.depth, shafts);
        }
    }

    /// Uploads the frame's generation, light-view and camera parameters. `fixed_shell_m`: the
    /// altitudes of a given particle set (instead of the layer's), which the ray march covers.
    pub fn update(
        &mut self,
        queue: &wgpu::Queue,
        scene: &Scene,
        size: [u32; 2],
        occlusion: bool,
        fixed_shell_m: Option<[f32; 2]>,
    ) {
        let params = FieldParams::new(scene, size[0] as f32 / size[1] as f32);
        let extinction = scene.clouds.extinction_per_m * scene.clouds.density;
        let field = self.field.prepare(queue, &params);
        let max_radius = cumulus_core::field::generate::max_semi_axis(&self.field.lattice);
        let mean_cosine = cumulus_core::phase::PhaseFunction::from_clouds(&scene.clouds).mean_cosine() as f32;
        let sigma = extinction * self.mean_fill;
        let nearness_m = cumulus_core::field::occlusion::nearness_length(scene.clouds.thickness_m);
        let light = self.light.prepare(queue, params.toward_sun, sigma, max_radius, mean_cosine, nearness_m, occlusion);
        self.uniforms = Some((field, light));
        if let Some(r) = &mut self.raster {
            let shell_m = fixed_shell_m.unwrap_or_else(|| cumulus_core::field::generate::layer_shell(&scene.clouds));
            r.rasterizer.set_blending(blending(&scene.render, shell_m));
            let view = camera_view(scene, &params, size);
            let terms = scene.render.light_term.weights();
            let nearness_m = if occlusion { nearness_m } else { 0.0 };
            r.rasterizer.prepare(queue, &view, extinction, scene.clouds.altitude_m, terms, nearness_m);
        }
    }

    /// Grows the tile bins a frame overflowed (`needed` keys against what they hold): the camera's
    /// by resizing the rasterizer, the light view's by rebuilding it and rebinding the rasterizer
    /// to it. Returns whether anything grew (then the frame's uniforms must be uploaded again).
    pub fn grow(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, needed: Needed) -> Result<bool> {
        let mut camera_capacity = self.raster.as_ref().and_then(|r| r.rasterizer.bins()).map(|b| b.capacity);
        let camera_grows = camera_capacity.is_some_and(|c| needed.camera > c);
        if camera_grows {
            let capacity = camera_capacity.expect("checked above");
            camera_capacity = Some(grown_capacity("camera tile keys", device, needed.camera, capacity)?);
        }
        let light_grows = needed.light > self.light.bins.capacity;
        if light_grows {
            let capacity = grown_capacity("light-view tile keys", device, needed.light, self.light.bins.capacity)?;
            self.light = LightOcclusion::new(device, queue, &self.field, LightSettings::default(), capacity)?;
        }
        if !(camera_grows || light_grows) {
            return Ok(false);
        }
        self.forget_recorded();
        if let (Some(r), Some(capacity)) = (&mut self.raster, camera_capacity) {
            r.rasterizer.resize(device, queue, r.size, &self.field, &self.light, &r.luts, capacity)?;
        }
        Ok(true)
    }

    pub fn bytes(&self) -> Vec<(&'static str, u64)> {
        let mut parts = vec![("cloud field", self.field.bytes_allocated()), ("light view", self.light.bytes())];
        if let Some(r) = &self.raster {
            parts.push(("particle LUTs", r.luts.bytes()));
            parts.push(("rasterizer", r.rasterizer.bytes()));
        }
        parts
    }

    /// Whether the frame's particles and light view are already in the GPU buffers: its
    /// generation and light-view uniforms are those of the last frame recorded (a still view:
    /// neither the camera, the sun nor the clouds' time moved), so the field's generation and
    /// the light view's binning, sort, occlusion and map need not be recorded again.
    pub fn field_is_current(&self) -> bool {
        self.uniforms.is_some() && self.recorded == self.uniforms
    }

    /// After recording the frame's field and light view.
    pub fn mark_recorded(&mut self) {
        self.recorded = self.uniforms;
    }

    /// The buffers no longer hold the recorded frame's particles and light view.
    pub fn forget_recorded(&mut self) {
        self.recorded = None;
    }
}

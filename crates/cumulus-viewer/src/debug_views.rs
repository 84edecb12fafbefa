//! Debug views: slices of the particle LUTs, the particles' bounds over the image, the
//! light-space transmittance map, and a heat map of particles per screen tile. Each reads the
//! renderer's data back after a frame (blocking, so only while the view is shown) and draws it
//! with egui: images in a window, or shapes over the scene image.

use crate::scene_view::SceneView;
use cumulus::gpu::GpuContext;
use cumulus_core::Scene;
use egui::{Color32, ColorImage, Pos2, Rect, Stroke, TextureHandle, TextureOptions};
use glam::Vec3;

/// Most particle outlines drawn (beyond that the overlay is just noise and slow).
const MAX_OUTLINES: usize = 20_000;
/// Particles fainter than this (density times LOD morph) are not outlined: they hardly show.
const MIN_OUTLINED_DENSITY: f32 = 0.05;
/// Where the debug windows open: right of the panel.
const WINDOW_POS: Pos2 = Pos2::new(240.0, 30.0);

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum DebugView {
    #[default]
    None,
    LutSlices,
    ParticleBounds,
    LightMap,
    TileHeatMap,
    SegmentCount,
}

impl DebugView {
    pub const ALL: [DebugView; 6] = [
        DebugView::None,
        DebugView::LutSlices,
        DebugView::ParticleBounds,
        DebugView::LightMap,
        DebugView::TileHeatMap,
        DebugView::SegmentCount,
    ];

    pub fn name(self) -> &'static str {
        match self {
            DebugView::None => "none",
            DebugView::LutSlices => "LUT slices",
            DebugView::ParticleBounds => "particle bounds",
            DebugView::LightMap => "light-space transmittance",
            DebugView::TileHeatMap => "particles per tile",
            DebugView::SegmentCount => "segments per pixel",
        }
    }
}

/// Which LUT slice is shown.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LutSlice {
    /// 0, 1: scattering single, multiple; 2: optical depth.
    table: u32,
    /// Scattering: the optical-radius level; optical depth: the view zenith bin.
    level: u32,
    /// Scattering: the view azimuth node; optical depth: the view azimuth bin.
    phi: u32,
}

#[derive(Default)]
pub struct DebugViews {
    slice: Option<LutSlice>,
    lut_image: Option<(LutSlice, TextureHandle, String)>,
    /// The optical-depth LUT, read back once per LUT set (its texture and texels).
    optical_depth: Option<(wgpu::Texture, Vec<[f32; 4]>)>,
    light_map: Option<TextureHandle>,
    particles: Vec<cumulus_core::field::Particle>,
    tiles: Option<cumulus::TileLists>,
    /// Per-pixel segment counts as an overlay image, and the largest count.
    segments: Option<(TextureHandle, u32)>,
    pub error: Option<String>,
}

/// An image of `values` (`w` x `h`, row-major) normalised to its maximum, with an sRGB-like
/// curve so dim structure stays visible.
fn grey_image(w: u32, h: u32, values: &[f32]) -> ColorImage {
    let max = values.iter().copied().filter(|v| v.is_finite()).fold(0.0f32, f32::max).max(1e-20);
    let pixels = values
        .iter()
        .map(|v| {
            let g = ((v / max).clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
            Color32::from_gray(g)
        })
        .collect();
    ColorImage::new([w as usize, h as usize], pixels)
}

/// Blue (few) through green to red (many), for the heat map.
fn heat(t: f32) -> Color32 {
    let t = t.clamp(0.0, 1.0);
    let r = (1.5 - (4.0 * t - 3.0).abs()).clamp(0.0, 1.0);
    let g = (1.5 - (4.0 * t - 2.0).abs()).clamp(0.0, 1.0);
    let b = (1.5 - (4.0 * t - 1.0).abs()).clamp(0.0, 1.0);
    Color32::from_rgba_unmultiplied((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8, 150)
}

impl DebugViews {
    /// After a frame: reads back what the selected view needs.
    pub fn update(&mut self, view: DebugView, ctx: &GpuContext, scene_view: &SceneView, egui_ctx: &egui::Context) {
        let result = match view {
            DebugView::None => Ok(()),
            DebugView::LutSlices => self.update_luts(ctx, scene_view, egui_ctx),
            DebugView::ParticleBounds => self.update_particles(ctx, scene_view),
            DebugView::LightMap => self.update_light_map(ctx, scene_view, egui_ctx),
            DebugView::TileHeatMap => self.update_tiles(ctx, scene_view),
            DebugView::SegmentCount => self.update_segments(ctx, scene_view, egui_ctx),
        };
        let error = result.err().map(|e| format!("debug view {}: {e:#}", view.name()));
        if error.is_some() && error != self.error {
            eprintln!("{}", error.as_deref().unwrap_or_default());
        }
        self.error = error;
    }

    fn update_luts(
        &mut self,
        ctx: &GpuContext,
        scene_view: &SceneView,
        egui_ctx: &egui::Context,
    ) -> anyhow::Result<()> {
        let Some(luts) = scene_view.renderer.particle_luts() else {
            self.lut_image = None;
            return Ok(());
        };
        let od = &luts.optical_depth;
        if self.optical_depth.as_ref().is_none_or(|(t, _)| *t != od.texture) {
            let texels = cumulus::gpu::read_texture_rgba16f(&ctx.device, &ctx.queue, &od.texture)?;
            self.optical_depth = Some((od.texture.clone(), texels));
            self.lut_image = None;
        }
        let sc = &luts.scattering;
        let [ns, np, nv] = sc.settings.surface;
        let [ons, onp, ond, onq] = od.settings.resolution;
        let mut slice = self.slice.unwrap_or(LutSlice { table: 0, level: sc.settings.levels / 2, phi: 0 });
        let (levels, phis) = if slice.table == 2 { (ond, onq) } else { (sc.settings.levels, np) };
        slice.level = slice.level.min(levels - 1);
        slice.phi = slice.phi.min(phis - 1);
        self.slice = Some(slice);
        if self.lut_image.as_ref().is_some_and(|(s, _, _)| *s == slice) {
            return Ok(());
        }
        let (image, caption) = if slice.table == 2 {
            let texels = &self.optical_depth.as_ref().expect("read above").1;
            let (k, l) = (slice.level, slice.phi);
            let values: Vec<f32> = (0..ons)
                .flat_map(|i| (0..onp).map(move |j| (i, j)))
                .map(|(i, j)| texels[(((k + ond * l) * onp + j) * ons + i) as usize][0])
                .collect();
            (
                grey_image(onp, ons, &values),
                format!(
                    "optical depth: mean density, view zenith bin {k}, azimuth bin {l}; entry azimuth across, zenith down"
                ),
            )
        } else {
            let channel = slice.table as usize;
            let (level, p) = (slice.level, slice.phi);
            let values: Vec<f32> = (0..nv)
                .flat_map(|j| (0..ns).map(move |i| (i, j)))
                .map(|(i, j)| sc.data[(((j + nv * level) * np + p) * ns + i) as usize][channel])
                .collect();
            let name = if channel == 0 { "single" } else { "multiple" };
            (
                grey_image(ns, nv, &values),
                format!(
                    "{name} scattering, tau {:.3}, view azimuth node {p}; sun zenith across, view zenith down",
                    sc.settings.tau(level)
                ),
            )
        };
        let texture = egui_ctx.load_texture("cumulus.debug.lut", image, TextureOptions::NEAREST);
        self.lut_image = Some((slice, texture, caption));
        Ok(())
    }

    fn update_particles(&mut self, ctx: &GpuContext, scene_view: &SceneView) -> anyhow::Result<()> {
        self.particles = scene_view.renderer.read_particles(&ctx.device, &ctx.queue)?;
        Ok(())
    }

    fn update_light_map(
        &mut self,
        ctx: &GpuContext,
        scene_view: &SceneView,
        egui_ctx: &egui::Context,
    ) -> anyhow::Result<()> {
        let Some(map) = scene_view.renderer.read_light_map(&ctx.device, &ctx.queue)? else {
            self.light_map = None;
            return Ok(());
        };
        // The map holds optical depth; it shows as the direct-sun transmittance.
        let pixels = map
            .optical_depth
            .iter()
            .map(|tau| Color32::from_gray(((-tau).exp().clamp(0.0, 1.0) * 255.0).round() as u8))
            .collect();
        let image = ColorImage::new([map.size as usize, map.size as usize], pixels);
        self.light_map = Some(egui_ctx.load_texture("cumulus.debug.light_map", image, TextureOptions::LINEAR));
        Ok(())
    }

    fn update_tiles(&mut self, ctx: &GpuContext, scene_view: &SceneView) -> anyhow::Result<()> {
        self.tiles = scene_view.renderer.read_tile_lists(&ctx.device, &ctx.queue)?;
        Ok(())
    }

    /// The renderer's count of particle segments per cloud pixel, as a heat-map overlay.
    fn update_segments(
        &mut self,
        ctx: &GpuContext,
        scene_view: &SceneView,
        egui_ctx: &egui::Context,
    ) -> anyhow::Result<()> {
        let Some(segments) = scene_view.renderer.segments_per_pixel(&ctx.device, &ctx.queue)? else {
            self.segments = None;
            return Ok(());
        };
        let max = segments.counts.iter().copied().max().unwrap_or(0);
        let pixels = segments
            .counts
            .iter()
            .map(|&n| if n == 0 { Color32::TRANSPARENT } else { heat(n as f32 / max.max(1) as f32) })
            .collect();
        let image = ColorImage::new([segments.size[0] as usize, segments.size[1] as usize], pixels);
        self.segments = Some((egui_ctx.load_texture("cumulus.debug.segments", image, TextureOptions::NEAREST), max));
        Ok(())
    }

    fn draw_segments(&self, painter: &egui::Painter, rect: Rect) {
        let Some((texture, max)) = &self.segments else { return };
        let uv = Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(1.0, 1.0));
        painter.image(texture.id(), rect, uv, Color32::WHITE);
        painter.text(
            rect.right_bottom() - egui::vec2(8.0, 8.0),
            egui::Align2::RIGHT_BOTTOM,
            format!("segments per pixel: 0 (clear) to {max} (red)"),
            egui::FontId::proportional(13.0),
            Color32::WHITE,
        );
    }

    /// Draws the selected view: overlays on `image_rect` (where the scene image is shown) or a
    /// window.
    pub fn draw(&mut self, view: DebugView, egui_ctx: &egui::Context, image_rect: Rect, scene: &Scene) {
        // The scene image's own layer: shapes added after the image are drawn over it.
        let painter = egui_ctx.layer_painter(egui::LayerId::background());
        if let Some(error) = &self.error {
            painter.text(
                image_rect.center_top() + egui::vec2(0.0, 20.0),
                egui::Align2::CENTER_TOP,
                error,
                egui::FontId::proportional(14.0),
                Color32::LIGHT_RED,
            );
        }
        match view {
            DebugView::None => {}
            DebugView::ParticleBounds => self.draw_particles(&painter, image_rect, scene),
            DebugView::TileHeatMap => self.draw_tiles(&painter, image_rect),
            DebugView::SegmentCount => self.draw_segments(&painter, image_rect),
            DebugView::LutSlices => self.draw_luts(egui_ctx),
            DebugView::LightMap => {
                egui::Window::new("Light-space transmittance").default_pos(WINDOW_POS).default_width(260.0).show(egui_ctx, |ui| match &self.light_map {
                    Some(texture) => {
                        ui.label("Sun transmittance of the whole field over the particles' light-space bounds (white: clear)");
                        ui.add(egui::Image::new(texture).fit_to_exact_size(egui::vec2(256.0, 256.0)));
                    }
                    None => {
                        ui.label("no clouds");
                    }
                });
            }
        }
    }

    fn draw_luts(&mut self, egui_ctx: &egui::Context) {
        egui::Window::new("Particle LUT slices").default_pos(WINDOW_POS).default_width(300.0).show(egui_ctx, |ui| {
            let Some(slice) = &mut self.slice else {
                ui.label("no particle LUTs loaded");
                return;
            };
            ui.horizontal(|ui| {
                ui.selectable_value(&mut slice.table, 0, "single");
                ui.selectable_value(&mut slice.table, 1, "multiple");
                ui.selectable_value(&mut slice.table, 2, "optical depth");
            });
            ui.add(egui::Slider::new(&mut slice.level, 0..=63).text(if slice.table == 2 {
                "view zenith bin"
            } else {
                "level"
            }));
            ui.add(egui::Slider::new(&mut slice.phi, 0..=63).text("azimuth"));
            if let Some((_, texture, caption)) = &self.lut_image {
                ui.label(egui::RichText::new(caption.as_str()).small());
                ui.add(egui::Image::new(texture).fit_to_exact_size(egui::vec2(280.0, 280.0)));
            }
        });
    }

    fn draw_particles(&self, painter: &egui::Painter, rect: Rect, scene: &Scene) {
        let cam = &scene.camera;
        let (forward, right, up) = cam.basis();
        let tan_y = cam.tan_half_fov_y();
        let tan_x = tan_y * rect.width() / rect.height();
        let eye = Vec3::from(cam.position_m);
        let stroke = Stroke::new(1.0, Color32::from_rgba_unmultiplied(255, 220, 0, 90));
        let shown = self.particles.iter().filter(|p| p.density * p.morph >= MIN_OUTLINED_DENSITY);
        for p in shown.take(MAX_OUTLINES) {
            let d = Vec3::from(p.center) - eye;
            let z = d.dot(forward);
            if z <= 1.0 {
                continue;
            }
            let (x, y) = (d.dot(right) / (z * tan_x), d.dot(up) / (z * tan_y));
            let center = Pos2::new(rect.center().x + x * rect.width() * 0.5, rect.center().y - y * rect.height() * 0.5);
            // The bounding sphere of the ellipsoid, projected (its size at the centre's depth).
            let radius = p.semi_axes.iter().copied().fold(0.0f32, f32::max) / (z * tan_y) * rect.height() * 0.5;
            if rect.expand(radius).contains(center) {
                painter.circle_stroke(center, radius.max(1.0), stroke);
            }
        }
        painter.text(
            rect.right_bottom() - egui::vec2(8.0, 8.0),
            egui::Align2::RIGHT_BOTTOM,
            format!("{} particles (outlined: density × morph ≥ {MIN_OUTLINED_DENSITY})", self.particles.len()),
            egui::FontId::proportional(13.0),
            Color32::WHITE,
        );
    }

    fn draw_tiles(&self, painter: &egui::Painter, rect: Rect) {
        let Some(t) = &self.tiles else { return };
        let max = (0..t.tiles[1]).flat_map(|y| (0..t.tiles[0]).map(move |x| t.count(x, y))).max().unwrap_or(0).max(1);
        let side = t.tile_size as f32;
        let (sx, sy) = (rect.width() / t.size[0] as f32, rect.height() / t.size[1] as f32);
        for ty in 0..t.tiles[1] {
            for tx in 0..t.tiles[0] {
                let n = t.count(tx, ty);
                if n == 0 {
                    continue;
                }
                let min = rect.min + egui::vec2(tx as f32 * side * sx, ty as f32 * side * sy);
                let tile = Rect::from_min_size(min, egui::vec2(side * sx, side * sy)).intersect(rect);
                painter.rect_filled(tile, 0.0, heat(n as f32 / max as f32));
            }
        }
        painter.text(
            rect.right_bottom() - egui::vec2(8.0, 8.0),
            egui::Align2::RIGHT_BOTTOM,
            format!("particles per {0}x{0} tile: 0 (clear) to {max} (red)", t.tile_size),
            egui::FontId::proportional(13.0),
            Color32::WHITE,
        );
    }
}

//! The side panel: live scene parameters, the viewer's own settings, and the buttons that
//! return [`Action`]s for the frame loop to carry out.

use crate::camera::FlyCamera;
use crate::debug_views::DebugView;
use cumulus::gpu::TimingMode;
use cumulus_core::Scene;
use cumulus_core::scene::{BlendMode, CloudType, DensityModel, LightTerm, LutQuality, OcclusionMode, Tonemapper};
use cumulus_io::lut_builds::Readiness;
use egui::{ComboBox, Slider, Ui};

/// The viewer's settings that are not part of the scene.
pub struct ViewerSettings {
    /// The scene is rendered at 1/this of the window's size per side (and scaled up).
    pub render_divisor: u32,
    /// Cloud time stands still.
    pub paused: bool,
    /// Cloud seconds per real second.
    pub time_speed: f32,
    /// The sun follows the time of day.
    pub day_cycle: bool,
    /// Hours of the day per real second, while `day_cycle` runs.
    pub day_hours_per_s: f32,
    /// Local solar time, hours.
    pub time_of_day_h: f32,
    pub debug: DebugView,
    pub show_panel: bool,
    pub show_timings: bool,
    pub timing: TimingMode,
}

impl Default for ViewerSettings {
    fn default() -> Self {
        Self {
            render_divisor: 1,
            paused: false,
            time_speed: 1.0,
            day_cycle: false,
            day_hours_per_s: 0.1,
            time_of_day_h: 14.0,
            debug: DebugView::None,
            show_panel: true,
            show_timings: true,
            timing: TimingMode::Off,
        }
    }
}

/// What the panel asks the frame loop to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    ScreenshotPng,
    ScreenshotExr,
    ScreenshotWindow,
    SaveScene,
    ToggleRecording,
    ResetCamera,
}

/// What the panel shows but does not change.
pub struct Status<'a> {
    pub luts: &'a Readiness,
    pub recording: Option<&'a str>,
    pub message: &'a str,
    pub adapter: &'a str,
}

/// Draws the panel's contents; returns the buttons pressed.
pub fn panel(
    ui: &mut Ui,
    scene: &mut Scene,
    camera: &mut FlyCamera,
    settings: &mut ViewerSettings,
    status: &Status,
) -> Vec<Action> {
    let mut actions = Vec::new();
    // The ray march has no light terms, and a scene saved in raymarch mode must not hold one;
    // here, not in the "Debug and timing" header, whose contents run only while it is open.
    if scene.render.mode == BlendMode::Raymarch {
        scene.render.light_term = LightTerm::All;
    }
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.heading("Cumulus");
        ui.label(egui::RichText::new(status.adapter).small());
        luts_status(ui, status.luts);

        egui::CollapsingHeader::new("Camera").default_open(true).show(ui, |ui| {
            let p = camera.position;
            ui.label(format!("position  x {:.0}  z {:.0} m", p.x, p.z));
            ui.label(format!("altitude  {:.0} m", p.y));
            ui.label(format!("yaw {:.1}°  pitch {:.1}°", camera.yaw_deg, camera.pitch_deg));
            ui.add(Slider::new(&mut camera.speed_mps, 1.0..=100_000.0).logarithmic(true).text("speed m/s"));
            ui.add(Slider::new(&mut scene.camera.fov_y_deg, 1.0..=170.0).text("fov °"));
            if ui.button("Reset to the scene's camera").clicked() {
                actions.push(Action::ResetCamera);
            }
            ui.label(
                egui::RichText::new(
                    "WASD move, Q/E down/up, Shift faster, right mouse look, wheel speed, Tab hides the panel",
                )
                .small(),
            );
        });

        egui::CollapsingHeader::new("Sun and time").default_open(true).show(ui, |ui| {
            ui.add_enabled(
                !settings.day_cycle,
                Slider::new(&mut scene.sun.elevation_deg, -10.0..=90.0).text("sun elevation °"),
            );
            ui.add_enabled(
                !settings.day_cycle,
                Slider::new(&mut scene.sun.azimuth_deg, 0.0..=360.0).text("sun azimuth °"),
            );
            ui.checkbox(&mut settings.day_cycle, "animate the time of day");
            if settings.day_cycle {
                ui.add(Slider::new(&mut settings.time_of_day_h, 0.0..=24.0).text("time of day h"));
                ui.add(Slider::new(&mut settings.day_hours_per_s, 0.0..=2.0).text("hours per second"));
            }
            ui.checkbox(&mut settings.paused, "pause clouds");
            ui.add(Slider::new(&mut settings.time_speed, 0.0..=100.0).logarithmic(true).text("cloud time ×"));
            ui.label(format!("cloud time {:.1} s", scene.clouds.time_s));
        });

        egui::CollapsingHeader::new("Clouds").default_open(true).show(ui, |ui| {
            let c = &mut scene.clouds;
            ui.checkbox(&mut c.enabled, "clouds");
            ui.add(Slider::new(&mut c.coverage, 0.0..=1.0).text("coverage"));
            ui.add(Slider::new(&mut c.altitude_m, 0.0..=20_000.0).text("altitude m"));
            ui.add(Slider::new(&mut c.thickness_m, 10.0..=10_000.0).text("thickness m"));
            ui.add(Slider::new(&mut c.density, 0.0..=10.0).text("density"));
            ui.add(Slider::new(&mut c.wind_speed_mps, 0.0..=100.0).text("wind m/s"));
            ui.add(Slider::new(&mut c.wind_toward_deg, 0.0..=360.0).text("wind toward °"));
            ui.add(Slider::new(&mut c.evolution_speed, 0.0..=10.0).text("evolution speed"));
            ComboBox::from_label("cloud type").selected_text(format!("{:?}", c.cloud_type)).show_ui(ui, |ui| {
                for t in CloudType::ALL {
                    ui.selectable_value(&mut c.cloud_type, t, format!("{t:?}"));
                }
            });
            ComboBox::from_label("density model").selected_text(format!("{:?}", c.density_model)).show_ui(ui, |ui| {
                for m in DensityModel::ALL {
                    ui.selectable_value(&mut c.density_model, m, format!("{m:?}"));
                }
            });
            ComboBox::from_label("LUT quality").selected_text(format!("{:?}", c.lut_quality)).show_ui(ui, |ui| {
                for q in [LutQuality::Low, LutQuality::Default, LutQuality::High] {
                    ui.selectable_value(&mut c.lut_quality, q, format!("{q:?}"));
                }
            });
            ui.add(Slider::new(&mut c.rings, 1..=8).text("rings"));
            ui.add(Slider::new(&mut c.cells_per_ring, 8..=256).step_by(4.0).text("cells per ring"));
            ui.add(Slider::new(&mut c.layers, 1..=16).text("layers"));
        });

        egui::CollapsingHeader::new("Rendering").default_open(true).show(ui, |ui| {
            let r = &mut scene.render;
            ComboBox::from_label("blending").selected_text(format!("{:?}", r.mode)).show_ui(ui, |ui| {
                for m in [BlendMode::Volume, BlendMode::Alpha, BlendMode::Raymarch] {
                    ui.selectable_value(&mut r.mode, m, format!("{m:?}"));
                }
            });
            ui.add_enabled(
                r.mode == BlendMode::Volume,
                Slider::new(&mut r.blend_segments, 1..=4).text("K pending segments"),
            );
            ComboBox::from_label("occlusion").selected_text(format!("{:?}", r.occlusion)).show_ui(ui, |ui| {
                for m in [OcclusionMode::Tiling, OcclusionMode::None] {
                    ui.selectable_value(&mut r.occlusion, m, format!("{m:?}"));
                }
            });
            ui.checkbox(&mut r.light_shafts, "light shafts");
            ComboBox::from_label("cloud resolution").selected_text(format!("1/{}", r.cloud_scale)).show_ui(ui, |ui| {
                for s in [1, 2, 4] {
                    ui.selectable_value(&mut r.cloud_scale, s, format!("1/{s}"));
                }
            });
            ComboBox::from_label("image resolution").selected_text(format!("1/{}", settings.render_divisor)).show_ui(
                ui,
                |ui| {
                    for s in [1, 2, 4] {
                        ui.selectable_value(&mut settings.render_divisor, s, format!("1/{s}"));
                    }
                },
            );
            ui.add(Slider::new(&mut r.exposure_ev100, -10.0..=30.0).text("exposure EV100"));
            ComboBox::from_label("tonemapper").selected_text(r.tonemapper.name()).show_ui(ui, |ui| {
                for t in Tonemapper::ALL {
                    ui.selectable_value(&mut r.tonemapper, t, t.name());
                }
            });
        });

        egui::CollapsingHeader::new("Debug and timing").default_open(false).show(ui, |ui| {
            ComboBox::from_label("debug view").selected_text(settings.debug.name()).show_ui(ui, |ui| {
                for v in DebugView::ALL {
                    ui.selectable_value(&mut settings.debug, v, v.name());
                }
            });
            // One term of the clouds' light alone (render.light_term); the ray march has none.
            let r = &mut scene.render;
            ui.add_enabled_ui(r.mode != BlendMode::Raymarch, |ui| {
                ComboBox::from_label("cloud light").selected_text(r.light_term.name()).show_ui(ui, |ui| {
                    for t in LightTerm::ALL {
                        ui.selectable_value(&mut r.light_term, t, t.name());
                    }
                });
            });
            ui.checkbox(&mut settings.show_timings, "timings overlay");
            ComboBox::from_label("pass timing").selected_text(timing_name(settings.timing)).show_ui(ui, |ui| {
                for m in [TimingMode::Off, TimingMode::Timestamps, TimingMode::Wall] {
                    ui.selectable_value(&mut settings.timing, m, timing_name(m));
                }
            });
        });

        egui::CollapsingHeader::new("Output").default_open(true).show(ui, |ui| {
            ui.horizontal(|ui| {
                if ui.button("Screenshot PNG").clicked() {
                    actions.push(Action::ScreenshotPng);
                }
                if ui.button("EXR").clicked() {
                    actions.push(Action::ScreenshotExr);
                }
                if ui.button("Window").clicked() {
                    actions.push(Action::ScreenshotWindow);
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Save scene").clicked() {
                    actions.push(Action::SaveScene);
                }
                let label = if status.recording.is_some() { "Stop recording" } else { "Record frames" };
                if ui.button(label).clicked() {
                    actions.push(Action::ToggleRecording);
                }
            });
            if let Some(dir) = status.recording {
                ui.label(format!("recording into {dir}"));
            }
            if !status.message.is_empty() {
                ui.label(egui::RichText::new(status.message).small());
            }
        });
    });
    actions
}

fn luts_status(ui: &mut Ui, luts: &Readiness) {
    match luts {
        Readiness::Ready => {}
        Readiness::Building { stage, fraction } => {
            ui.label("Building particle LUTs (the window goes on rendering meanwhile):");
            ui.add(egui::ProgressBar::new(*fraction).text(format!("{stage} {:.0}%", fraction * 100.0)));
        }
        Readiness::Failed(why) => {
            ui.colored_label(egui::Color32::LIGHT_RED, format!("LUT build failed: {why}"));
        }
    }
}

pub fn timing_name(mode: TimingMode) -> &'static str {
    match mode {
        TimingMode::Off => "off",
        TimingMode::Timestamps => "GPU timestamps",
        TimingMode::Wall => "wall clock per pass",
    }
}

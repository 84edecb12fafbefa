//! The fly camera: WASD/QE to move, the mouse (right button held) to look, the wheel for speed.
//! It writes position, yaw and pitch into the scene's camera, within the ranges a scene file
//! allows, so a saved scene reproduces the view.

use cumulus_core::scene::Camera;
use glam::Vec3;
use std::collections::HashSet;
use winit::keyboard::KeyCode;

/// Scene-file limits on the camera (docs/scene.md).
const MIN_ALTITUDE_M: f32 = 0.5;
const MAX_ALTITUDE_M: f32 = 100_000.0;
const MAX_HORIZONTAL_M: f32 = 1_000_000.0;
const MAX_PITCH_DEG: f32 = 89.0;
/// Degrees of turn per pixel of mouse motion.
const LOOK_DEG_PER_PIXEL: f32 = 0.15;
/// Speed multiplier while Shift is held.
const BOOST: f32 = 5.0;

pub struct FlyCamera {
    pub position: Vec3,
    pub yaw_deg: f32,
    pub pitch_deg: f32,
    /// Metres per second.
    pub speed_mps: f32,
    held: HashSet<KeyCode>,
    /// Mouse look in progress: the last cursor position.
    look_from: Option<(f64, f64)>,
    looking: bool,
}

impl FlyCamera {
    /// The camera of a scene; a `look_at_m` target becomes the yaw and pitch it implies.
    pub fn from_scene(camera: &Camera) -> Self {
        let f = camera.forward();
        Self {
            position: Vec3::from(camera.position_m),
            yaw_deg: f.x.atan2(-f.z).to_degrees(),
            pitch_deg: f.y.clamp(-1.0, 1.0).asin().to_degrees().clamp(-MAX_PITCH_DEG, MAX_PITCH_DEG),
            speed_mps: 100.0,
            held: HashSet::new(),
            look_from: None,
            looking: false,
        }
    }

    /// Moves `self` to the scene camera's pose, keeping the speed.
    pub fn reset_to(&mut self, camera: &Camera) {
        let speed = self.speed_mps;
        *self = Self { speed_mps: speed, ..Self::from_scene(camera) };
    }

    /// Writes the pose into a scene camera (a `look_at_m` target is dropped: yaw and pitch rule).
    pub fn write_to(&self, camera: &mut Camera) {
        camera.position_m = self.position.to_array();
        camera.yaw_deg = self.yaw_deg;
        camera.pitch_deg = self.pitch_deg;
        camera.look_at_m = None;
    }

    pub fn key(&mut self, code: KeyCode, pressed: bool) {
        if pressed {
            self.held.insert(code);
        } else {
            self.held.remove(&code);
        }
    }

    /// Forgets held keys and buttons (the window lost focus: their releases will not come).
    pub fn release_all(&mut self) {
        self.held.clear();
        self.looking = false;
        self.look_from = None;
    }

    pub fn set_looking(&mut self, looking: bool) {
        self.looking = looking;
        self.look_from = None;
    }

    /// Cursor moved; turns the view while looking. Returns whether the pose changed.
    pub fn cursor(&mut self, x: f64, y: f64) -> bool {
        if !self.looking {
            return false;
        }
        let changed = if let Some((x0, y0)) = self.look_from {
            self.yaw_deg = (self.yaw_deg + (x - x0) as f32 * LOOK_DEG_PER_PIXEL).rem_euclid(360.0);
            self.pitch_deg =
                (self.pitch_deg - (y - y0) as f32 * LOOK_DEG_PER_PIXEL).clamp(-MAX_PITCH_DEG, MAX_PITCH_DEG);
            true
        } else {
            false
        };
        self.look_from = Some((x, y));
        changed
    }

    /// Scales the speed (mouse wheel: a notch is a factor of 1.25).
    pub fn wheel(&mut self, notches: f32) {
        self.speed_mps = (self.speed_mps * 1.25f32.powf(notches)).clamp(1.0, 100_000.0);
    }

    /// Advances by `dt` seconds of held keys. Returns whether the pose changed.
    pub fn update(&mut self, dt: f32) -> bool {
        let axis = |plus: KeyCode, minus: KeyCode| {
            f32::from(u8::from(self.held.contains(&plus))) - f32::from(u8::from(self.held.contains(&minus)))
        };
        let forward = axis(KeyCode::KeyW, KeyCode::KeyS);
        let right = axis(KeyCode::KeyD, KeyCode::KeyA);
        let up = axis(KeyCode::KeyE, KeyCode::KeyQ);
        if forward == 0.0 && right == 0.0 && up == 0.0 {
            return false;
        }
        let boost = if self.held.contains(&KeyCode::ShiftLeft) || self.held.contains(&KeyCode::ShiftRight) {
            BOOST
        } else {
            1.0
        };
        let (yaw, pitch) = (self.yaw_deg.to_radians(), self.pitch_deg.to_radians());
        // W flies along the view (so looking up and flying climbs through the layer); A/D
        // strafe level; Q/E move straight down and up.
        let view = Vec3::new(yaw.sin() * pitch.cos(), pitch.sin(), -yaw.cos() * pitch.cos());
        let side = Vec3::new(yaw.cos(), 0.0, yaw.sin());
        let step = (view * forward + side * right + Vec3::Y * up) * self.speed_mps * boost * dt;
        let p = self.position + step;
        self.position = Vec3::new(
            p.x.clamp(-MAX_HORIZONTAL_M, MAX_HORIZONTAL_M),
            p.y.clamp(MIN_ALTITUDE_M, MAX_ALTITUDE_M),
            p.z.clamp(-MAX_HORIZONTAL_M, MAX_HORIZONTAL_M),
        );
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trips_through_the_scene_camera() {
        let scene = Camera { yaw_deg: 30.0, pitch_deg: 10.0, ..Camera::default() };
        let fly = FlyCamera::from_scene(&scene);
        let mut out = Camera::default();
        fly.write_to(&mut out);
        assert!((out.forward() - scene.forward()).length() < 1e-5);
    }

    #[test]
    fn flying_stays_within_the_scene_limits() {
        let mut fly = FlyCamera::from_scene(&Camera::default());
        fly.key(KeyCode::KeyQ, true);
        assert!(fly.update(1000.0));
        assert_eq!(fly.position.y, MIN_ALTITUDE_M);
        fly.release_all();
        fly.key(KeyCode::KeyE, true);
        fly.speed_mps = 100_000.0;
        fly.update(10.0);
        assert_eq!(fly.position.y, MAX_ALTITUDE_M);
    }
}

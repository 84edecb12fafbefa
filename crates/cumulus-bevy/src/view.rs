//! From Bevy's view to a Cumulus scene: the camera (its transform and projection as the render
//! world extracted them), the sun (a directional light) and the exposure.
//!
//! Both worlds are right-handed with `y` up and metres as units; Cumulus's `x` is east and `-z`
//! north, so a Bevy direction maps to a compass azimuth by `atan2(x, -z)`. Cumulus measures
//! altitude from its ground, which lies at [`crate::Clouds::ground_y`] in Bevy's world.

use bevy::math::{Mat4, Vec3};
use cumulus::DepthProjection;

/// A Bevy camera as Cumulus takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    /// Position above Cumulus's ground, `[x, altitude, z]`, metres.
    pub position_m: [f32; 3],
    /// Compass azimuth of the view direction, degrees.
    pub yaw_deg: f32,
    /// Elevation of the view direction, degrees.
    pub pitch_deg: f32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// The depth convention of the view's depth buffer.
    pub depth: DepthProjection,
    /// Angle between the view's up vector and the one Cumulus derives from the world's up (no
    /// roll), degrees: Cumulus cameras do not roll, so above a fraction of a degree the clouds
    /// and the depth buffer disagree.
    pub roll_deg: f32,
}

/// Compass azimuth (0 north = `-z`, 90 east = `+x`) and elevation of a unit direction, degrees.
pub fn azimuth_elevation(direction: Vec3) -> (f32, f32) {
    let d = direction.normalize_or_zero();
    let azimuth = d.x.atan2(-d.z).to_degrees().rem_euclid(360.0);
    (azimuth, d.y.clamp(-1.0, 1.0).asin().to_degrees())
}

/// The camera of a view from its world-from-view transform and its projection
/// (`clip_from_view`), with Cumulus's ground at world `ground_y`.
///
/// Errors: a projection that is not a perspective one with an infinite, reversed-z far plane
/// (Bevy's `PerspectiveProjection`), which Cumulus's depth test cannot read.
pub fn camera_view(world_from_view: &Mat4, clip_from_view: &Mat4, ground_y: f32) -> Result<CameraView, String> {
    let clip = clip_from_view;
    // Bevy's perspective_infinite_reverse_rh: w = -z_view, z_clip = near, no z_view term.
    let infinite_reverse = clip.w_axis.w == 0.0 && clip.z_axis.w == -1.0 && clip.z_axis.z == 0.0 && clip.w_axis.z > 0.0;
    if !infinite_reverse {
        return Err("the camera's projection is not a perspective one with an infinite reversed-z far plane \
             (Bevy's PerspectiveProjection); orthographic and custom projections are not supported"
            .into());
    }
    let near_m = clip.w_axis.z;
    let fov_y_deg = (2.0 * (1.0 / clip.y_axis.y).atan()).to_degrees();
    let (_, rotation, translation) = world_from_view.to_scale_rotation_translation();
    let forward = rotation * Vec3::NEG_Z;
    let up = rotation * Vec3::Y;
    let (yaw_deg, pitch_deg) = azimuth_elevation(forward);
    // Cumulus's up: the world's up made orthogonal to the view direction.
    let level_up = (Vec3::Y - forward * forward.dot(Vec3::Y)).normalize_or_zero();
    let roll_deg = up.angle_between(level_up).to_degrees();
    Ok(CameraView {
        position_m: [translation.x, translation.y - ground_y, translation.z],
        yaw_deg,
        pitch_deg,
        fov_y_deg,
        depth: DepthProjection { near_m, far_m: f32::INFINITY, reversed_z: true },
        roll_deg: if roll_deg.is_finite() { roll_deg } else { 0.0 },
    })
}

/// EV100 of a Bevy exposure factor (`Exposure::exposure()`, `1 / (1.2 * 2^ev100)`): Cumulus's
/// exposure is the same photometric model, so meshes and clouds share one exposure.
pub fn ev100_of(exposure: f32) -> f32 {
    -(1.2 * exposure).log2()
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy::math::{Quat, Vec4};

    /// Bevy's `PerspectiveProjection` matrix (infinite far plane, reversed z), near 0.1 m.
    fn projection(fov_y: f32) -> Mat4 {
        let f = 1.0 / (fov_y / 2.0).tan();
        Mat4::from_cols(
            Vec4::new(f / (16.0 / 9.0), 0.0, 0.0, 0.0),
            Vec4::new(0.0, f, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 0.0, -1.0),
            Vec4::new(0.0, 0.0, 0.1, 0.0),
        )
    }

    #[test]
    fn a_camera_looking_north_east_and_up() {
        // Yaw 45° toward east of north, pitch 10° up, 300 m above a ground at y = -20.
        let rotation = Quat::from_rotation_y(-45f32.to_radians()) * Quat::from_rotation_x(10f32.to_radians());
        let world_from_view = Mat4::from_rotation_translation(rotation, Vec3::new(5.0, 280.0, -7.0));
        let view = camera_view(&world_from_view, &projection(60f32.to_radians()), -20.0).unwrap();
        assert_eq!(view.position_m, [5.0, 300.0, -7.0]);
        assert!((view.yaw_deg - 45.0).abs() < 1e-3, "yaw {}", view.yaw_deg);
        assert!((view.pitch_deg - 10.0).abs() < 1e-3, "pitch {}", view.pitch_deg);
        assert!((view.fov_y_deg - 60.0).abs() < 1e-3, "fov {}", view.fov_y_deg);
        assert!(view.roll_deg < 1e-2, "roll {}", view.roll_deg);
        assert_eq!(view.depth, DepthProjection { near_m: 0.1, far_m: f32::INFINITY, reversed_z: true });
    }

    #[test]
    fn roll_is_measured() {
        let rotation = Quat::from_rotation_z(5f32.to_radians());
        let view = camera_view(&Mat4::from_quat(rotation), &projection(1.0), 0.0).unwrap();
        assert!((view.roll_deg - 5.0).abs() < 1e-2, "roll {}", view.roll_deg);
    }

    #[test]
    fn an_orthographic_camera_is_refused() {
        // An orthographic projection keeps w = 1.
        let ortho = Mat4::from_diagonal(Vec4::new(1.0, 1.0, 0.01, 1.0));
        let err = camera_view(&Mat4::IDENTITY, &ortho, 0.0).unwrap_err();
        assert!(err.contains("perspective"), "{err}");
    }

    #[test]
    fn compass_directions() {
        assert_eq!(azimuth_elevation(Vec3::NEG_Z), (0.0, 0.0));
        let (east, _) = azimuth_elevation(Vec3::X);
        assert!((east - 90.0).abs() < 1e-4);
        let (south, up) = azimuth_elevation(Vec3::new(0.0, 1.0, 1.0));
        assert!((south - 180.0).abs() < 1e-4 && (up - 45.0).abs() < 1e-4);
    }

    #[test]
    fn exposure_round_trip() {
        for ev in [9.7f32, 15.0, -2.0] {
            let exposure = (-ev).exp2() / 1.2;
            assert!((ev100_of(exposure) - ev).abs() < 1e-4);
        }
    }
}

//! The square of pixels the sun disk may touch, for the compose pass's sun dispatch.
//!
//! The compose pass draws the sun disk, averaged over sub-pixel samples, only where a pixel's
//! centre lies within the disk's angular radius and a pixel and a half of the sun (`near_sun` in
//! compose.wgsl). That path is costly even where no pixel takes it (on a software GPU, the code
//! of an untaken branch still costs about a quarter of the pass), so the pass runs in two
//! pipelines: the main one without the sun path over the whole image except this square, and a
//! second one with it over the square alone. The square holds every pixel `near_sun` accepts,
//! so the image is the same as a single pass's.

use glam::Vec3;

/// A square of `size` x `size` pixels whose top-left pixel is `origin` (which may lie outside
/// the image: the pass skips pixels beyond its edges).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SunRect {
    pub origin: [i32; 2],
    pub size: u32,
}

/// Directions sampled round the cone of accepted pixel centres: its projection is an ellipse,
/// and the polygon through these points falls short of the ellipse's extent by at most
/// 1 - cos(pi / 64) of its half-width, which `MARGIN_PX` covers.
const CONE_SAMPLES: usize = 64;
/// Pixels added on each side of the projected cone's bounding box.
const MARGIN_PX: f32 = 2.0;
/// Where the cone reaches this close to the camera's image plane (the cosine of its directions
/// with the forward axis), its projection grows without bound: the square is the whole image.
const MIN_FORWARD_COSINE: f32 = 0.05;

/// Half-angle (radians) of the cone round the sun within which compose.wgsl's `near_sun` accepts
/// a pixel centre: the disk's angular radius and a pixel and a half, with a pixel's angle taken
/// from the camera's scaled up vector as the shader does.
pub fn near_sun_angle(up: Vec3, height: u32, angular_radius: f32) -> f32 {
    let pixel_angle = 2.0 * up.length() / height as f32;
    angular_radius + 1.5 * pixel_angle
}

/// The square covering every pixel of an image of `size` whose centre lies within
/// [`near_sun_angle`] of the sun `sun` (unit), for the camera basis the compose pass uses
/// (unit `forward`, `right` and `up` scaled by the half-field of view's tangents); `None` where no
/// pixel can see the sun.
pub fn sun_rect(
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    sun: Vec3,
    angular_radius: f32,
    size: [u32; 2],
) -> Option<SunRect> {
    let [width, height] = size;
    if width == 0 || height == 0 {
        return None;
    }
    let beta = near_sun_angle(up, height, angular_radius);
    // The angle between the sun and the view axis, and whether the cone lies wholly behind it.
    let theta = sun.dot(forward).clamp(-1.0, 1.0).acos();
    if theta - beta >= std::f32::consts::FRAC_PI_2 {
        return None;
    }
    if outside_the_frustum(forward, right, up, sun, beta) {
        return None;
    }
    let whole = SunRect { origin: [0, 0], size: width.max(height) };
    if (theta + beta).cos() < MIN_FORWARD_COSINE {
        return Some(whole);
    }
    // Two unit vectors across the sun direction.
    let a = sun.any_orthonormal_vector();
    let b = sun.cross(a);
    let (cos_b, sin_b) = (beta.cos(), beta.sin());
    let (right2, up2) = (right.length_squared(), up.length_squared());
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    for k in 0..CONE_SAMPLES {
        let phi = k as f32 * std::f32::consts::TAU / CONE_SAMPLES as f32;
        let d = sun * cos_b + (a * phi.cos() + b * phi.sin()) * sin_b;
        let z = d.dot(forward);
        // Screen coordinates of d: d is parallel to forward + x right + y up (view_direction).
        let x = d.dot(right) / (right2 * z);
        let y = d.dot(up) / (up2 * z);
        let pixel = [(x + 1.0) * 0.5 * width as f32, (1.0 - y) * 0.5 * height as f32];
        for i in 0..2 {
            lo[i] = lo[i].min(pixel[i]);
            hi[i] = hi[i].max(pixel[i]);
        }
    }
    // Pixel indices whose centres (index + 0.5) may fall inside, clamped to the image.
    let first = lo.map(|v| (v - 0.5 - MARGIN_PX).floor());
    let last = hi.map(|v| (v - 0.5 + MARGIN_PX).ceil());
    let x0 = first[0].max(0.0);
    let y0 = first[1].max(0.0);
    let x1 = last[0].min(width as f32 - 1.0);
    let y1 = last[1].min(height as f32 - 1.0);
    if x1 < x0 || y1 < y0 {
        return None;
    }
    let side = (x1 - x0).max(y1 - y0) + 1.0;
    if side >= width.max(height) as f32 {
        return Some(whole);
    }
    Some(SunRect { origin: [x0 as i32, y0 as i32], size: side as u32 })
}

/// Whether the cone of half-angle `beta` round `sun` lies wholly outside one of the view
/// frustum's four side planes, so that no pixel centre (all inside the frustum) is near the sun.
/// This rejects a sun beside the view at any angle to the view axis, where the cone's projection
/// alone cannot (near 90 degrees from the axis it reaches the image plane).
fn outside_the_frustum(forward: Vec3, right: Vec3, up: Vec3, sun: Vec3, beta: f32) -> bool {
    // Inward normals: a direction d is inside the right edge when d . right / |right|^2 <=
    // d . forward, and so on.
    let (r, u) = (right / right.length_squared(), up / up.length_squared());
    let sin_beta = beta.sin();
    [forward - r, forward + r, forward - u, forward + u].into_iter().any(|n| sun.dot(n.normalize()) < -sin_beta - 1e-4)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// compose.wgsl's view_direction and near_sun, on the CPU.
    fn near_sun(forward: Vec3, right: Vec3, up: Vec3, sun: Vec3, radius: f32, size: [u32; 2], px: [u32; 2]) -> bool {
        let uv = [(px[0] as f32 + 0.5) / size[0] as f32, (px[1] as f32 + 0.5) / size[1] as f32];
        let dir = (forward + (2.0 * uv[0] - 1.0) * right + (1.0 - 2.0 * uv[1]) * up).normalize();
        dir.dot(sun) >= near_sun_angle(up, size[1], radius).cos()
    }

    fn camera(yaw: f32, pitch: f32, fov_y_deg: f32, size: [u32; 2]) -> (Vec3, Vec3, Vec3) {
        let forward = Vec3::new(yaw.sin() * pitch.cos(), pitch.sin(), -yaw.cos() * pitch.cos());
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let tan_half = (fov_y_deg.to_radians() * 0.5).tan();
        let aspect = size[0] as f32 / size[1] as f32;
        (forward, right * tan_half * aspect, up * tan_half)
    }

    #[test]
    fn the_square_holds_every_pixel_near_the_sun() {
        let size = [96, 54];
        let mut seen_sun = 0;
        let mut small = 0;
        for (i, fov) in [20.0f32, 60.0, 100.0, 150.0].into_iter().enumerate() {
            // Wide disks too, so many pixels are near the sun at this small size.
            for radius in [0.00465f32, 0.02, 0.1] {
                let (forward, right, up) = camera(0.3 * i as f32, 0.1, fov, size);
                for s in 0..200 {
                    // Sun directions spread over the view and round it.
                    let u = s as f32 / 200.0;
                    let spread = (fov.to_radians() * 0.8).min(3.0);
                    let phi = u * 40.0;
                    let t = (u * spread).min(std::f32::consts::PI);
                    let across = (right.normalize() * phi.cos() + up.normalize() * phi.sin()) * t.sin();
                    let sun = (forward * t.cos() + across).normalize();
                    let rect = sun_rect(forward, right, up, sun, radius, size);
                    for y in 0..size[1] {
                        for x in 0..size[0] {
                            if !near_sun(forward, right, up, sun, radius, size, [x, y]) {
                                continue;
                            }
                            seen_sun += 1;
                            let r = rect.unwrap_or_else(|| panic!("pixel ({x}, {y}) sees the sun {sun} but no square"));
                            let (px, py) = (x as i32, y as i32);
                            let inside = px >= r.origin[0]
                                && py >= r.origin[1]
                                && px < r.origin[0] + r.size as i32
                                && py < r.origin[1] + r.size as i32;
                            assert!(inside, "pixel ({x}, {y}) near the sun {sun}, fov {fov}, outside {r:?}");
                        }
                    }
                    if rect.is_some_and(|r| r.size < 40) {
                        small += 1;
                    }
                }
            }
        }
        // The test sees the sun often, and the square is usually much smaller than the image.
        assert!(seen_sun > 10_000, "{seen_sun}");
        assert!(small > 1000, "{small}");
    }

    #[test]
    fn a_sun_behind_the_camera_has_no_square() {
        let size = [640, 360];
        let (forward, right, up) = camera(0.0, 0.0, 60.0, size);
        assert_eq!(sun_rect(forward, right, up, -forward, 0.00465, size), None);
        // Beside the view, well outside the frustum: nothing either.
        let side = (forward + right.normalize() * 3.0).normalize();
        assert_eq!(sun_rect(forward, right, up, side, 0.00465, size), None);
        // Square to the view axis, beside it or above it: nothing (the cone's projection alone
        // would give the whole image).
        for sun in [right.normalize(), -right.normalize(), up.normalize(), (right + up).normalize()] {
            assert_eq!(sun_rect(forward, right, up, sun, 0.00465, size), None, "{sun}");
        }
        // 88 degrees from the view axis but inside a very wide view: a square, not nothing.
        let (f, r, u) = camera(0.0, 0.0, 178.0, size);
        let steep = f * 88f32.to_radians().cos() + u.normalize() * 88f32.to_radians().sin();
        assert!(sun_rect(f, r, u, steep, 0.00465, size).is_some());
        // Ahead: a square of a few pixels round the image centre.
        let r = sun_rect(forward, right, up, forward, 0.00465, size).expect("sun ahead");
        assert!(r.size < 16, "{r:?}");
        assert!(
            (r.origin[0] - 320 + r.size as i32 / 2).abs() <= 2 && (r.origin[1] - 180 + r.size as i32 / 2).abs() <= 2,
            "{r:?}"
        );
    }
}

//! The library API's frame target: the caller's colour texture the renderer composes into, and
//! the caller's depth buffer that hides clouds and sky behind the caller's own geometry
//! ([`crate::Renderer::render_to`]). This module holds the types, their validation and the
//! uniform the passes read the depth convention from (`caller_depth.wgsl`).

mod pass;

pub use pass::EmbedPass;

use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};

/// Where a frame goes: the caller's colour texture, and optionally its depth buffer.
///
/// Both must have the image size given to [`crate::Renderer::configure`].
pub struct FrameTarget<'a> {
    /// The colour target: `RENDER_ATTACHMENT` usage, one of [`COLOR_FORMATS`].
    ///
    /// * `Rgba8UnormSrgb` / `Bgra8UnormSrgb` / `Rgba8Unorm` / `Bgra8Unorm`: display-referred,
    ///   exposed and tonemapped like `ldr_texture` (sRGB-encoded by the hardware for the `Srgb`
    ///   formats, by the shader for the others).
    /// * `Rgba16Float`: linear and pre-exposed (radiance in cd/m^2 times the scene's exposure,
    ///   clamped to the f16 range), not tonemapped: the caller tonemaps.
    ///
    /// With a depth buffer, where the caller has geometry its colour stays and the clouds in
    /// front of it are blended over it; elsewhere the target is overwritten with sky, ground
    /// and clouds. Without one, the whole target is overwritten.
    pub color: &'a wgpu::Texture,
    pub depth: Option<CallerDepth<'a>>,
}

/// The caller's depth buffer, written with the same camera the `Scene` describes (eye, basis,
/// vertical field of view, aspect = width / height; see [`view_projection`]).
pub struct CallerDepth<'a> {
    /// A depth texture (`Depth32Float`, `Depth16Unorm`, `Depth24Plus` or their stencil
    /// variants) with `TEXTURE_BINDING` usage. Depth at the clear value of the projection
    /// (1.0, or 0.0 with reversed z) means "no geometry": sky and clouds show there.
    pub texture: &'a wgpu::Texture,
    pub projection: DepthProjection,
}

/// How the caller's depth values map to distance: a perspective projection with WebGPU's
/// depth range [0, 1], as `glam::Mat4::perspective_rh` (or `perspective_infinite_rh`, or either
/// with near and far swapped for reversed z) builds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthProjection {
    /// Near plane distance, metres (> 0).
    pub near_m: f32,
    /// Far plane distance, metres (> near); `f32::INFINITY` for an infinite far plane.
    pub far_m: f32,
    /// Reversed z: depth 1 at the near plane, 0 at the far plane.
    pub reversed_z: bool,
}

/// Colour formats [`FrameTarget::color`] may have.
pub const COLOR_FORMATS: &[wgpu::TextureFormat] = &[
    wgpu::TextureFormat::Rgba8UnormSrgb,
    wgpu::TextureFormat::Bgra8UnormSrgb,
    wgpu::TextureFormat::Rgba8Unorm,
    wgpu::TextureFormat::Bgra8Unorm,
    wgpu::TextureFormat::Rgba16Float,
];

/// WGSL `CallerDepth` (caller_depth.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CallerDepthUniform {
    /// 1 when a caller depth texture is bound.
    pub enabled: u32,
    pub reversed: u32,
    /// 1 for an infinite far plane.
    pub infinite: u32,
    pub _pad: u32,
    pub near_m: f32,
    pub far_m: f32,
    pub _pad2: [f32; 2],
}

impl CallerDepthUniform {
    /// No caller depth: nothing hides the clouds.
    pub const NONE: Self =
        Self { enabled: 0, reversed: 0, infinite: 0, _pad: 0, near_m: 1.0, far_m: 2.0, _pad2: [0.0; 2] };

    pub fn new(projection: &DepthProjection) -> Self {
        Self {
            enabled: 1,
            reversed: u32::from(projection.reversed_z),
            infinite: u32::from(projection.far_m.is_infinite()),
            _pad: 0,
            near_m: projection.near_m,
            far_m: if projection.far_m.is_finite() { projection.far_m } else { 0.0 },
            _pad2: [0.0; 2],
        }
    }
}

/// The colour target's format, checked against what the renderer can write.
pub(crate) fn check_color(color: &wgpu::Texture, size: [u32; 2]) -> Result<wgpu::TextureFormat> {
    let format = color.format();
    if !COLOR_FORMATS.contains(&format) {
        return Err(Error::InvalidParam {
            name: "frame target colour format".into(),
            value: format!("{format:?}"),
            allowed: format!("one of {COLOR_FORMATS:?}"),
        });
    }
    if !color.usage().contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
        return Err(Error::InvalidParam {
            name: "frame target colour usage".into(),
            value: format!("{:?}", color.usage()),
            allowed: "a usage including RENDER_ATTACHMENT".into(),
        });
    }
    check_size("frame target colour size", color, size)?;
    Ok(format)
}

/// The caller depth texture and projection, checked.
pub(crate) fn check_depth(depth: &CallerDepth<'_>, size: [u32; 2]) -> Result<()> {
    let t = depth.texture;
    if !t.format().is_depth_stencil_format() || !t.format().has_depth_aspect() {
        return Err(Error::InvalidParam {
            name: "caller depth format".into(),
            value: format!("{:?}", t.format()),
            allowed: "a depth format (Depth32Float, Depth16Unorm, Depth24Plus or their stencil variants)".into(),
        });
    }
    if !t.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) || t.sample_count() != 1 {
        return Err(Error::InvalidParam {
            name: "caller depth usage".into(),
            value: format!("{:?}, {} samples", t.usage(), t.sample_count()),
            allowed: "TEXTURE_BINDING usage and one sample (resolve multisampled depth first)".into(),
        });
    }
    check_size("caller depth size", t, size)?;
    let p = &depth.projection;
    if !(p.near_m > 0.0 && p.near_m.is_finite() && p.far_m > p.near_m) {
        return Err(Error::InvalidParam {
            name: "caller depth projection".into(),
            value: format!("near {} m, far {} m", p.near_m, p.far_m),
            allowed: "0 < near < far (far may be infinite), finite near".into(),
        });
    }
    Ok(())
}

/// A depth-only view of a (checked) caller depth texture, for the passes that read it.
pub(crate) fn depth_view(texture: &wgpu::Texture) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("cumulus.caller_depth"),
        aspect: wgpu::TextureAspect::DepthOnly,
        ..Default::default()
    })
}

fn check_size(name: &str, t: &wgpu::Texture, size: [u32; 2]) -> Result<()> {
    let s = t.size();
    if [s.width, s.height] != size || s.depth_or_array_layers != 1 {
        return Err(Error::InvalidParam {
            name: name.into(),
            value: format!("{}x{}x{}", s.width, s.height, s.depth_or_array_layers),
            allowed: format!("{}x{}x1, the size given to Renderer::configure", size[0], size[1]),
        });
    }
    Ok(())
}

/// The view-projection matrix of `scene`'s camera for an image of `size` (right-handed, depth in
/// [0, 1]), for callers that draw their own geometry under the clouds: what
/// [`CallerDepth`] expects the depth buffer to be written with. `far_m` may be infinite; with
/// `reversed_z`, near maps to depth 1.
pub fn view_projection(scene: &cumulus_core::Scene, size: [u32; 2], projection: &DepthProjection) -> glam::Mat4 {
    let (forward, _right, up) = scene.camera.basis();
    let eye = glam::Vec3::from(scene.camera.position_m);
    let view = glam::Mat4::look_to_rh(eye, forward, up);
    let fov = 2.0 * scene.camera.tan_half_fov_y().atan();
    let aspect = size[0] as f32 / size[1] as f32;
    let (n, f) = (projection.near_m, projection.far_m);
    let proj = match (f.is_infinite(), projection.reversed_z) {
        (false, false) => glam::Mat4::perspective_rh(fov, aspect, n, f),
        (false, true) => glam::Mat4::perspective_rh(fov, aspect, f, n),
        (true, false) => glam::Mat4::perspective_infinite_rh(fov, aspect, n),
        (true, true) => glam::Mat4::perspective_infinite_reverse_rh(fov, aspect, n),
    };
    proj * view
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_matches_wgsl() {
        let src = crate::gpu::shaders::assemble("#import caller_depth\n");
        crate::gpu::shaders::assert_wgsl_layout!(
            &src,
            CallerDepthUniform,
            "CallerDepth",
            [enabled, reversed, infinite, _pad, near_m, far_m, _pad2]
        );
    }
}

// Embedding: the compose pass's result drawn into the caller's colour target by a fullscreen
// triangle (storage writes to sRGB formats are not allowed, render attachments are). Blending
// with the caller's colour by the result's alpha: 1 where the caller has no geometry (the sky
// replaces it), 1 - cloud transmittance in front of the caller's geometry.

#import tonemap

@group(0) @binding(0) var source: texture_2d<f32>;

// sRGB-encoded source into an sRGB target, whose hardware encodes: decode first.
const DECODE_SRGB: bool = DECODE_SRGB_VALUE;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    // One triangle covering the viewport: (-1, -1), (3, -1), (-1, 3).
    let xy = vec2f(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    return vec4f(xy, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4f) -> @location(0) vec4f {
    let c = textureLoad(source, vec2u(position.xy), 0);
    if DECODE_SRGB {
        return vec4f(srgb_decode(c.rgb), c.a);
    }
    return c;
}

// Exposure's partner: a named tonemapper and sRGB encoding, from linear exposed radiance to
// display-encoded values (the compose pass writes them; the embedding pass decodes them again for
// sRGB targets, whose hardware encodes).

const TONEMAP_AGX: u32 = 0u;
const TONEMAP_ACES: u32 = 1u;
const TONEMAP_REINHARD: u32 = 2u;
const TONEMAP_LINEAR: u32 = 3u;

// sRGB opto-electronic transfer function (IEC 61966-2-1).
fn srgb_encode(linear: vec3<f32>) -> vec3<f32> {
    let c = clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, 12.92 * c, c <= vec3<f32>(0.0031308));
}

// AgX (Troy Sobotka), in the minimal form of B. Wrensch's fit: inset into the AgX working space,
// log2 encoding over [-12.47, 4.03] EV, a polynomial sigmoid, outset. Its output is display-encoded.
fn agx(color: vec3<f32>) -> vec3<f32> {
    let inset = mat3x3<f32>(
        vec3<f32>(0.842479062253094, 0.0423282422610123, 0.0423756549057051),
        vec3<f32>(0.0784335999999992, 0.878468636469772, 0.0784336),
        vec3<f32>(0.0792237451477643, 0.0791661274605434, 0.879142973793104),
    );
    let outset = mat3x3<f32>(
        vec3<f32>(1.19687900512017, -0.0528968517574562, -0.0529716355144438),
        vec3<f32>(-0.0980208811401368, 1.15190312990417, -0.0980434501171241),
        vec3<f32>(-0.0990297440797205, -0.0989611768448433, 1.15107367264116),
    );
    let min_ev = -12.47393;
    let max_ev = 4.026069;
    var v = inset * max(color, vec3<f32>(1e-10));
    v = clamp(log2(v), vec3<f32>(min_ev), vec3<f32>(max_ev));
    v = (v - min_ev) / (max_ev - min_ev);
    let x2 = v * v;
    let x4 = x2 * x2;
    v = 15.5 * x4 * x2 - 40.14 * x4 * v + 31.96 * x4 - 6.868 * x2 * v + 0.4298 * x2 + 0.1191 * v - 0.00232;
    return clamp(outset * v, vec3<f32>(0.0), vec3<f32>(1.0));
}

// Fitted ACES filmic curve (K. Narkowicz 2015), applied per channel; output is linear.
fn aces_fitted(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn tonemap(color: vec3<f32>, tonemapper: u32) -> vec3<f32> {
    switch tonemapper {
        case TONEMAP_AGX: {
            return agx(color);
        }
        case TONEMAP_ACES: {
            return srgb_encode(aces_fitted(color));
        }
        case TONEMAP_REINHARD: {
            return srgb_encode(color / (1.0 + color));
        }
        default: {
            return srgb_encode(color);
        }
    }
}

// sRGB electro-optical transfer function: display-encoded values back to linear.
fn srgb_decode(encoded: vec3<f32>) -> vec3<f32> {
    let c = clamp(encoded, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
}

// Dither before 8-bit quantisation, so smooth gradients (the clear sky) show no bands: triangular
// noise of +-1 code (the sum of two uniforms, whose quantisation error is then independent of
// the signal and unbiased), from a stable hash of the pixel so still frames compare exactly.
// Added to display-encoded values, the domain of the 8-bit codes (the embedding pass into sRGB
// targets decodes and the hardware re-encodes the same codes). Its amplitude fades within one
// code of black and white, so clipped values stay exact there.
fn dither_8bit(encoded: vec3<f32>, pixel: vec2<u32>) -> vec3<f32> {
    let h = pcg2d(pixel);
    // Two uniforms in [0, 1) from the hash's high 24 bits.
    let u = vec2<f32>(h >> vec2<u32>(8u)) * (1.0 / 16777216.0);
    let c = clamp(encoded, vec3<f32>(0.0), vec3<f32>(1.0));
    let room = min(c, 1.0 - c) * 255.0;
    return c + (u.x + u.y - 1.0) * min(room, vec3<f32>(1.0)) / 255.0;
}

// A 2D integer hash (Jarzynski and Olano 2020, "Hash Functions for GPU Rendering", pcg2d).
fn pcg2d(seed: vec2<u32>) -> vec2<u32> {
    var v = seed * 1664525u + 1013904223u;
    v.x += v.y * 1664525u;
    v.y += v.x * 1664525u;
    v = v ^ (v >> vec2<u32>(16u));
    v.x += v.y * 1664525u;
    v.y += v.x * 1664525u;
    v = v ^ (v >> vec2<u32>(16u));
    return v;
}

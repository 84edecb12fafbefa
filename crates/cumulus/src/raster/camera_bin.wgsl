// Bins the visible particles into screen tiles of raster.tile_size pixels: the exact screen bound of each
// ellipsoid's perspective projection (from its dual quadric: the planes through the eye tangent
// to it), one (tile, depth) key per tile it touches, nearest first. A particle around the eye or
// reaching behind it covers the whole screen. Overflow is counted, never silent (tile_keys.wgsl).

#import raster_common
#import particle_inputs
#import tile_keys

@group(0) @binding(0) var<uniform> raster: RasterUniform;

// Screen-space x (or y) range, in tangent units, of the ellipsoid with view-space centre c and
// quadric Q = M M^T (M: view-space semi-axes as columns), along axis a (0: x, 1: y). The planes
// a - k z = 0 tangent to it satisfy (Q_zz - c_z^2) k^2 - 2 (Q_az - c_a c_z) k + (Q_aa - c_a^2) = 0.
fn tangent_range(q_aa: f32, q_az: f32, q_zz: f32, c_a: f32, c_z: f32) -> vec2f {
    let a = q_zz - c_z * c_z;
    let b = q_az - c_a * c_z;
    let c = q_aa - c_a * c_a;
    let root = sqrt(max(b * b - a * c, 0.0));
    // a < 0 when the ellipsoid is wholly in front of the eye.
    let k0 = (b + root) / a;
    let k1 = (b - root) / a;
    return vec2f(min(k0, k1), max(k0, k1));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if i >= field_args[3] {
        return;
    }
    let p = particles[i];
    if !drawn(p) {
        return;
    }
    let d = p.center - raster.eye;
    let c = vec3f(dot(d, raster.right), dot(d, raster.up), dot(d, raster.forward));
    // View-space semi-axes.
    let inverse = quat_conjugate(p.rotation);
    let to_view = mat3x3f(
        quat_rotate(inverse, raster.right) * p.semi_axes,
        quat_rotate(inverse, raster.up) * p.semi_axes,
        quat_rotate(inverse, raster.forward) * p.semi_axes,
    );
    // Q = M M^T with M's rows the view axes in the particle's scaled frame.
    let qxx = dot(to_view[0], to_view[0]);
    let qyy = dot(to_view[1], to_view[1]);
    let qzz = dot(to_view[2], to_view[2]);
    let qxz = dot(to_view[0], to_view[2]);
    let qyz = dot(to_view[1], to_view[2]);
    var lo = vec2i(0);
    var hi = vec2i(i32(raster.tiles_x) - 1, i32(raster.tiles_y) - 1);
    if c.z - sqrt(qzz) > 1.0 {
        let kx = tangent_range(qxx, qxz, qzz, c.x, c.z) / raster.tan_half.x;
        let ky = tangent_range(qyy, qyz, qzz, c.y, c.z) / raster.tan_half.y;
        if kx.x > 1.0 || kx.y < -1.0 || ky.x > 1.0 || ky.y < -1.0 {
            return;
        }
        let size = vec2f(raster.size);
        let px = (vec2f(kx.x, kx.y) * 0.5 + 0.5) * size.x;
        let py = (0.5 - vec2f(ky.y, ky.x) * 0.5) * size.y;
        lo = max(vec2i(floor(vec2f(px.x, py.x) / f32(raster.tile_size))), lo);
        hi = min(vec2i(floor(vec2f(px.y, py.y) / f32(raster.tile_size))), hi);
    }
    if any(hi < lo) {
        return;
    }
    // Nearest possible entry first.
    let near = max(length(d) - max(max(p.semi_axes.x, p.semi_axes.y), p.semi_axes.z), 0.0);
    let depth_max = f32((1u << raster.depth_bits) - 1u);
    let depth = u32(clamp(log2(1.0 + near / DEPTH_SCALE_M) / log2(1.0 + raster.far / DEPTH_SCALE_M), 0.0, 1.0) * depth_max);
    emit_tile_keys(lo, hi, raster.tiles_x, depth, raster.depth_bits, raster.capacity, i);
}

// Gather: J_n(P, v) = sum over the grid's directions w of W(v, w) L_{n-1}(P, w) (method.md §3,
// GatherScatteringPS), in discrete ordinates: the input directions are the table's own nodes at
// the same point (no interpolation), the full azimuth circle rebuilt by mirror symmetry. The
// weights W (`kernel`, built on the CPU by lut/scattering.rs) are the phase function averaged over
// each input cell times its solid angle, balanced so that every output direction's weights sum
// to one and every input direction's light is scattered out exactly once: the discrete scattering
// operator conserves energy even for strongly forward-peaked phase functions on a coarse grid.
// By azimuthal symmetry W depends on (theta_out, theta_in, |phi_out - phi_in|) only.
// For n = 2 the input is the stored single scattering times the light's (normalised) phase.
// Also accumulates J_acc = J_2 + ... + J_n for the final surface integration.

#import scattering

@group(1) @binding(0) var previous: texture_3d<f32>;      // L_{n-1} (n = 2: single scattering, no phase)
@group(1) @binding(1) var accumulated: texture_3d<f32>;   // J_2 + ... + J_{n-1} (unused for n = 2)
@group(1) @binding(2) var source_out: texture_storage_3d<VOLUME_FORMAT, write>;      // J_n
@group(1) @binding(3) var accumulated_out: texture_storage_3d<VOLUME_FORMAT, write>; // J_2 + ... + J_n
// W[theta_out][theta_in][|delta_phi|] (n_phi offsets, 0 to pi), four to a vec4 (uniform arrays
// have a 16-byte stride); a uniform buffer because storage loads in loops are several times slower
// on Mesa's lavapipe.
@group(1) @binding(4) var<uniform> kernel: array<vec4<f32>, MAX_KERNEL_VEC4>;

const MAX_KERNEL_VEC4: u32 = 4096u; // 64 KiB, the default uniform-binding limit
// Stored directions of one point (n_theta_v * n_phi), staged in workgroup memory: every output
// direction of the point reads every input, so each texel is fetched once per point, not once per
// output direction.
const MAX_POINT_DIRECTIONS: u32 = 512u;
const WORKGROUP: u32 = 64u;

var<workgroup> radiance: array<vec4<f32>, MAX_POINT_DIRECTIONS>;
var<workgroup> light_cell: array<f32, MAX_POINT_DIRECTIONS>;

fn kernel_weight(index: u32) -> f32 {
    return kernel[index / 4u][index % 4u];
}

// One workgroup per point (theta_s = group x, r = group y); its threads loop over the point's
// output directions.
@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let size = params.volume_size;
    let n_theta = size.z;
    let n_phi = size.y;
    let n_phi_full = 2u * (n_phi - 1u);
    let n_dirs = n_theta * n_phi;
    let i_s = group.x;
    let i_r = group.y;
    let first = params.order == 2u;
    let pp = phase_params();
    let d_theta = PI / f32(n_theta - 1u);
    let d_phi = PI / f32(n_phi - 1u);
    // The light in this point's frame: (sin theta_s, 0, -cos theta_s) in (x, y, z).
    let theta_s = node(i_s, size.x, PI);
    let light = vec3<f32>(sin(theta_s), 0.0, -cos(theta_s));
    for (var d = lid; d < n_dirs; d += WORKGROUP) {
        let j = d / n_phi;
        let k = d % n_phi;
        var l = textureLoad(previous, vec3<u32>(i_s, k, j + n_theta * i_r), 0);
        if first {
            let theta = f32(j) * d_theta;
            let phi = f32(k) * d_phi;
            let w_dir = vec3<f32>(sin(theta) * cos(phi), sin(theta) * sin(phi), cos(theta));
            let p_light = phase(-dot(light, w_dir), pp);
            let lo = max(theta - 0.5 * d_theta, 0.0);
            let hi = min(theta + 0.5 * d_theta, PI);
            light_cell[d] = p_light * (cos(lo) - cos(hi)) * d_phi;
            l *= p_light;
        }
        radiance[d] = l;
    }
    workgroupBarrier();
    var light_norm = 1.0;
    if first {
        // The grid's integral of the light's phase function (sum of p_light * cell over the full
        // circle) should be 1: divide it out so single-scattered light is neither gained nor lost.
        light_norm = 0.0;
        for (var d = 0u; d < n_dirs; d++) {
            let k = d % n_phi;
            light_norm += light_cell[d] * select(2.0, 1.0, k == 0u || k == n_phi - 1u);
        }
    }
    for (var o = lid; o < n_dirs; o += WORKGROUP) {
        let i_o = o / n_phi;
        let k_o = o % n_phi;
        var sum = vec4<f32>(0.0);
        // By the mirror symmetry of the kernel, W(delta) = W(-delta): the inputs at azimuth
        // offsets +delta and -delta from k_o share a weight. Their stored (mirrored) azimuths are
        // |k_o - delta| and min(k_o + delta, n_phi_full - k_o - delta); offsets 0 and pi occur once.
        // (No integer modulo per term: CPU implementations run integer division lane by lane.)
        let last = n_phi - 1u;
        let opposite = n_phi_full - k_o - last;
        for (var j = 0u; j < n_theta; j++) {
            let row = (i_o * n_theta + j) * n_phi;
            let dirs = j * n_phi;
            var pair = kernel_weight(row) * radiance[dirs + k_o];
            pair += kernel_weight(row + last) * radiance[dirs + min(k_o + last, opposite)];
            for (var d = 1u; d < last; d++) {
                let minus = select(d - k_o, k_o - d, k_o >= d);
                let plus = min(k_o + d, n_phi_full - k_o - d);
                pair += kernel_weight(row + d) * (radiance[dirs + minus] + radiance[dirs + plus]);
            }
            sum += pair;
        }
        let j_n = sum / light_norm;
        let texel = vec3<u32>(i_s, k_o, i_o + n_theta * i_r);
        var acc = j_n;
        if !first {
            acc += textureLoad(accumulated, texel, 0);
        }
        textureStore(source_out, texel, j_n);
        textureStore(accumulated_out, texel, acc);
    }
}

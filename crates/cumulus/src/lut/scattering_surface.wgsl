// The runtime surface LUT of this batch's four levels: at points on the sphere (r = 1) for view
// directions into it, single scattering without the phase (R), the summed orders >= 2 (G) and the
// last order computed (B, the shape of the remaining tail, scaled on the CPU so that energy is
// conserved: lut/scattering.rs). Computed at the surface resolution by integrating the sources
// along the view chords (method.md §3 reads a volume slice instead).

#import scattering

@group(1) @binding(0) var accumulated: texture_3d<f32>; // J_2 + ... + J_N
@group(1) @binding(1) var last: texture_3d<f32>;        // J_N
@group(1) @binding(2) var output: texture_storage_3d<VOLUME_FORMAT, write>;

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = params.surface_size;
    if id.x >= size.x || id.y >= size.y || id.z >= size.z {
        return;
    }
    let p = canonical_direction(node(id.x, size.x, PI));
    let f = local_frame(p);
    let v = frame_direction(f, node(id.z, size.z, 0.5 * PI), node(id.y, size.y, PI));
    let steps = 2u * params.steps;
    // Single scattering as the TMS method computes it (Nakajima and Tanaka 1988): scattering with
    // the true coefficient tau (the true phase function is applied at run time, forward peak
    // included) and attenuation with the truncated tau_ms, because light scattered into the
    // forward peak carries on almost undeviated.
    let ss = single_scattering(p, v, steps, params.tau_ms) * (params.tau / params.tau_ms);
    let ms = integrate_source(accumulated, p, v, steps);
    let tail = integrate_source(last, p, v, steps);
    for (var c = 0u; c < 4u; c++) {
        let level = params.first_level + c;
        if level < size.w {
            textureStore(output, vec3<u32>(id.x, id.y, id.z + size.z * level), vec4<f32>(ss[c], ms[c], tail[c], 0.0));
        }
    }
}

// Integrate: L_n(P, v) = integral over the chord of tau exp(-tau s) J_n(P + s v, v) at every node
// of the volume table (method.md §3, ComputeScatteringOrderPS).

#import scattering

@group(1) @binding(0) var source: texture_3d<f32>; // J_n
@group(1) @binding(1) var output: texture_storage_3d<VOLUME_FORMAT, write>; // L_n

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if outside_volume(id) {
        return;
    }
    let t = volume_texel(id);
    textureStore(output, id, integrate_source(source, t.p, t.v, params.steps));
}

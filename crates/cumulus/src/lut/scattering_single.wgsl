// Single scattering (without the phase function) of the truncated particle at every node of the
// volume table: the source of the first gather (method.md §3, PrecomputeSingleSctrPS).

#import scattering

@group(1) @binding(0) var output: texture_storage_3d<VOLUME_FORMAT, write>;

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if outside_volume(id) {
        return;
    }
    let t = volume_texel(id);
    textureStore(output, id, single_scattering(t.p, t.v, params.steps, params.tau_ms));
}

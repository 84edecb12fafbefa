// Counting sort by tile, step 4: one thread per tile orders its placed keys by depth, equal
// depths by their particles' lattice ids (unique and fixed by the scene, so the lists, and the
// image, are the same on every run), by insertion into the output. A light-view tile holds two
// keys on average in the default view.

#import field_types

@group(0) @binding(0) var<storage, read_write> keys: array<u32>;
@group(0) @binding(2) var<uniform> shift: vec4u;
@group(0) @binding(4) var<storage, read> ranges: array<vec2u>;
@group(0) @binding(5) var<storage, read> placed_keys: array<u32>;
@group(0) @binding(6) var<storage, read> placed_values: array<u32>;
@group(0) @binding(7) var<storage, read_write> values: array<u32>;
@group(0) @binding(8) var<storage, read> particles: array<Particle>;

// Not an id: ids index lattice slots, far fewer than 2^32.
const NO_ID: u32 = 0xffffffffu;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if gid.x >= shift.y {
        return;
    }
    let range = ranges[gid.x];
    for (var i = range.x; i < range.y; i++) {
        let key = placed_keys[i];
        let value = placed_values[i];
        // The particle's id is read only where its key ties with another's.
        var id = NO_ID;
        var j = i;
        loop {
            if j == range.x {
                break;
            }
            let before = keys[j - 1u];
            if before < key {
                break;
            }
            if before == key {
                if id == NO_ID {
                    id = particles[value].id;
                }
                if particles[values[j - 1u]].id < id {
                    break;
                }
            }
            keys[j] = before;
            values[j] = values[j - 1u];
            j--;
        }
        keys[j] = key;
        values[j] = value;
    }
}

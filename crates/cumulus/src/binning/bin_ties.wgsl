// After the sort: the values of every run of equal keys (particles of one tile at the same
// quantised depth) in the order of their particles' lattice ids. The binning passes append keys
// with atomics and generation appends particles with atomics, so without this the order of a
// run is the order the GPU's threads ran in, and the volume blend of nearly coincident entries
// (which depends on it) made two renders of one scene differ. Ids are unique and fixed by the
// scene, so the lists, and the image, are the same on every run.
//
// One thread per key; the first key of a run sorts it by insertion. Runs are short (a few
// particles); one longer than MAX_RUN (all the particles around the eye, at depth 0, in one
// tile) is left as it is, bounding every invocation's loop.

#import field_types

@group(0) @binding(0) var<storage, read> keys: array<u32>;
@group(0) @binding(1) var<storage, read> args: array<u32, 4>;
@group(0) @binding(2) var<storage, read_write> values: array<u32>;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;

const MAX_RUN: u32 = 64u;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let first = gid.x;
    let n = args[3];
    if first >= n {
        return;
    }
    let key = keys[first];
    if first > 0u && keys[first - 1u] == key {
        return;
    }
    var end = first + 1u;
    while end < n && keys[end] == key && end - first <= MAX_RUN {
        end++;
    }
    let run = end - first;
    if run < 2u || run > MAX_RUN {
        return;
    }
    for (var i = first + 1u; i < end; i++) {
        let v = values[i];
        let id = particles[v].id;
        var j = i;
        while j > first && particles[values[j - 1u]].id > id {
            values[j] = values[j - 1u];
            j--;
        }
        values[j] = v;
    }
}

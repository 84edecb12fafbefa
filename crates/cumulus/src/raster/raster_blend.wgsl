// Volume-aware blending of one pixel's particle segments, front to back (raster.wgsl; tested
// on its own against the exact integral). A pixel keeps up to `pending` open segments, all
// starting at its committed front: segments arrive by nearest possible entry, so nothing later
// starts before the newest entry. A new segment commits the open ones exactly up to its entry
// (on each piece of the nested set, extinction is the sum and the source radiance the
// extinction-weighted mean), then joins them; beyond `pending`, the two farthest-reaching merge
// keeping their optical depth. pending = 0 is conventional alpha blending.

const MAX_PENDING: u32 = 4u;
// Slots of a pixel's open segments: MAX_PENDING and the one being added.
const SLOTS: u32 = MAX_PENDING + 1u;

// Per-pixel blending state.
struct Pixel {
    colour: vec3f,
    transmittance: f32,
    front: f32,
    count: u32,
    // One spare slot for the segment being added.
    exits: array<f32, SLOTS>,
    sigma: array<f32, SLOTS>,
    source: array<vec3f, SLOTS>,
    depth_sum: f32,
    weight_sum: f32,
}

// Integrates the homogeneous piece [a, b] of extinction s and source radiance l.
fn integrate(px: ptr<function, Pixel>, a: f32, b: f32, s: f32, l: vec3f) {
    let opacity = 1.0 - exp(-s * (b - a));
    let w = (*px).transmittance * opacity;
    (*px).colour += w * l;
    (*px).depth_sum += w * 0.5 * (a + b);
    (*px).weight_sum += w;
    (*px).transmittance *= 1.0 - opacity;
}

// Commits the open segments (sorted by exit) from the front up to `e`, dropping those that end.
// Every loop here runs a constant SLOTS times (an `if` skips the unused slots), so shader
// compilers unroll it: on the software GPU (Mesa llvmpipe) each loop iteration a pixel runs
// counts against one budget of 65,535 per invocation, and a loop over the open segments per
// particle exhausted it in dense tiles, whose pixels were then never written.
fn commit_to(px: ptr<function, Pixel>, e: f32) {
    var cur = (*px).front;
    let n = (*px).count;
    var kept = 0u;
    for (var i = 0u; i < SLOTS; i++) {
        if i >= n {
            continue;
        }
        let end = min((*px).exits[i], e);
        if end > cur {
            var s = 0.0;
            var sl = vec3f(0.0);
            for (var j = 0u; j < SLOTS; j++) {
                if j >= i && j < n {
                    s += (*px).sigma[j];
                    sl += (*px).sigma[j] * (*px).source[j];
                }
            }
            integrate(px, cur, end, s, sl / max(s, 1e-30));
            cur = end;
        }
    }
    // Keep the segments that reach beyond e, in order.
    for (var i = 0u; i < SLOTS; i++) {
        if i < n && (*px).exits[i] > e {
            (*px).exits[kept] = (*px).exits[i];
            (*px).sigma[kept] = (*px).sigma[i];
            (*px).source[kept] = (*px).source[i];
            kept++;
        }
    }
    (*px).count = kept;
    (*px).front = max((*px).front, e);
}

// Adds the segment [entry, exit) of extinction s and source l.
fn add_segment(px: ptr<function, Pixel>, pending: u32, entry: f32, exit: f32, s: f32, l: vec3f) {
    if pending == 0u {
        integrate(px, entry, exit, s, l);
        return;
    }
    var e = entry;
    var sig = s;
    if e < (*px).front {
        // Arrived after a segment that starts later (the order by nearest possible entry is a
        // bound, not exact): keep its optical depth over the part still open.
        sig = s * (exit - e) / max(exit - (*px).front, 1e-6);
        e = (*px).front;
    }
    commit_to(px, e);
    // Insert by exit (one spare slot).
    // (a constant trip count, as in commit_to: once a slot stops moving, none after it does)
    var i = (*px).count;
    for (var step = 0u; step < SLOTS; step++) {
        if i > 0u && (*px).exits[i - 1u] > exit {
            (*px).exits[i] = (*px).exits[i - 1u];
            (*px).sigma[i] = (*px).sigma[i - 1u];
            (*px).source[i] = (*px).source[i - 1u];
            i--;
        }
    }
    (*px).exits[i] = exit;
    (*px).sigma[i] = sig;
    (*px).source[i] = l;
    (*px).count++;
    if (*px).count > min(pending, MAX_PENDING) {
        // Too many open: the two farthest-reaching become one, with their optical depth from
        // the front and their optical-depth-weighted source.
        let f = (*px).front;
        let a = (*px).count - 2u;
        let b = (*px).count - 1u;
        let ta = (*px).sigma[a] * ((*px).exits[a] - f);
        let tb = (*px).sigma[b] * ((*px).exits[b] - f);
        (*px).sigma[a] = (ta + tb) / max((*px).exits[b] - f, 1e-6);
        (*px).source[a] = (ta * (*px).source[a] + tb * (*px).source[b]) / max(ta + tb, 1e-30);
        (*px).exits[a] = (*px).exits[b];
        (*px).count--;
    }
}


fn empty_pixel() -> Pixel {
    var px: Pixel;
    px.transmittance = 1.0;
    return px;
}

// Commits whatever is still open.
fn finish(px: ptr<function, Pixel>, pending: u32) {
    if pending > 0u {
        commit_to(px, 3.0e38);
    }
}

// Where a ray meets a cloud particle's ellipsoid: the one geometric test the light view, the
// tile rasterizer and the ray march share.

#import math
#import field_types

// How far the particle's ellipsoid reaches from its centre along unit direction `dir`: the
// support function |diag(axes) R^T dir| (also its half-extent along `dir` in an orthographic view).
fn ellipsoid_reach(p: Particle, dir: vec3f) -> f32 {
    return length(p.semi_axes * quat_rotate(quat_conjugate(p.rotation), dir));
}

// Entry and exit distances of origin + t dir (unit dir) through the ellipsoid; x > y if missed.
fn ray_ellipsoid(p: Particle, origin: vec3f, dir: vec3f) -> vec2f {
    let inverse = quat_conjugate(p.rotation);
    let o = quat_rotate(inverse, origin - p.center) / p.semi_axes;
    let d = quat_rotate(inverse, dir) / p.semi_axes;
    let a = dot(d, d);
    let b = dot(o, d);
    let c = dot(o, o) - 1.0;
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return vec2f(1.0, 0.0);
    }
    let root = sqrt(disc);
    return vec2f((-b - root) / a, (-b + root) / a);
}

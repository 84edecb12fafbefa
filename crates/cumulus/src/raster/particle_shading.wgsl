// Particle shading pass: once a frame, per visible particle, the light that reaches it (the
// sun's beam through the cloud toward the sun, and the diffuse light of other particles, the sky
// and the ground: field::transport, light/particle_light.wgsl), for the tile pass to read.
// Every tile whose list holds a particle shades its pixels with the same values; computed there,
// they were computed once per tile and particle (8 tiles a particle on average in the default
// view, and on small targets, where tiles have few pixels, more time than the pixels took).

#import bindings
#import functions
#import raster_common
#import particle_light
#import raster_luts

@group(1) @binding(0) var<uniform> raster: RasterUniform;
@group(1) @binding(1) var<storage, read> particles: array<Particle>;
@group(1) @binding(2) var<storage, read> field_args: array<u32, 4>;
@group(1) @binding(24) var<storage, read_write> shading: array<ParticleShading>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if i >= field_args[3] {
        return;
    }
    let p = particles[i];
    // The particles camera_bin lists (no other is read).
    if !drawn(p) {
        return;
    }
    let toward_sun = frame.sun_direction.xyz;
    let km = planet_km_from_world(p.center);
    let radius = pow(p.semi_axes.x * p.semi_axes.y * p.semi_axes.z, 1.0 / 3.0);
    let tau_radius = raster.extinction * p.density * p.morph * luts.mean_fill * radius;
    let sun_sine = dot(normalize(km), toward_sun);
    let own = 2.0 * tau_radius;
    let above = p.sun_optical_depth.x;
    let near = unpack2x16float(bitcast<u32>(p.sun_optical_depth.y));
    let g = luts.mean_cosine;
    let f = luts.forward_fraction;
    // The light at the particle's sunward side and at its far side: the tile pass runs the
    // diffuse part linearly between them (particle_light is linear in `along` for diffuse light
    // and close to it for the collimated beam's e^-s over one particle), so that it runs on from
    // one particle of a stack to the next.
    let sunward = particle_light(above, near, own, g, f, sun_sine, 1.0);
    let far = particle_light(above, near, own, g, f, sun_sine, -1.0);
    let sun = sun_illuminance_at(km);
    let sky = sky_ambient_at(km);
    // The ground under the particle, lit through the whole column, reflects light up.
    let ground_e = ground_irradiance(above + own + near.y, g, sun_sine);
    // With the light that bounces between the ground and the cloud bases, as the ground pass
    // has it (transport::ground_bounce, the column's diffuse reflectance 1 - its diffuse
    // transmittance of the sky's light).
    let bounce = ground_bounce(atmosphere.ground_albedo.xyz, 1.0 - ground_e.y);
    let ground_exitance = atmosphere.ground_albedo.xyz * (sun * ground_e.x + sky * ground_e.y) * bounce;
    // The sun's diffused light toward the eye: a sunlit face seen from the sun's side sends
    // back more than the mean (sun_diffuse_toward).
    let mu = -dot(normalize(raster.eye - p.center), toward_sun);
    let diffuse_sunward = sun * sun_diffuse_toward(sunward, mu) + sky * sunward.sky + ground_exitance * sunward.ground;
    let diffuse_far = sun * sun_diffuse_toward(far, mu) + sky * far.sky + ground_exitance * far.ground;
    // Per metre toward the sun from the centre, over the particle's reach along the sun's ray.
    let reach = ellipsoid_reach(p, toward_sun);
    let change = (diffuse_sunward - diffuse_far) / (2.0 * max(reach, 1e-3));
    // Halves: kept below the largest (a sun far brighter than Earth's could pass it).
    let diffuse = min(0.5 * (diffuse_sunward + diffuse_far), vec3f(MAX_HALF));
    shading[i] = ParticleShading(
        sun * sunward.beam,
        tau_radius,
        vec3u(pack2x16float(diffuse.rg), pack2x16float(vec2f(diffuse.b, change.r)), pack2x16float(change.gb)),
        0u,
    );
}

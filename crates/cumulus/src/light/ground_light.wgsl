// The light the ground receives under the clouds, from the light view's optical-depth map
// (cloud_shadow.wgsl): what the ground pass (compose/ground.wgsl) draws at each ground point, and
// what the particle shading pass (raster/particle_shading.wgsl) takes as the ground under a
// particle, averaged over the ground the particle sees.

#import cloud_shadow
#import particle_light

// The seven directions of a cosine-weighted hemisphere round the vertical, where they meet a
// plane `distance` metres away: tap i's horizontal offset (xyz) and weight (w): straight down
// or up (i = 6, 1/3) and six 45 degrees out (1/9 each).
fn hemisphere_tap(i: i32, distance: f32) -> vec4f {
    if i == 6 {
        return vec4f(0.0, 0.0, 0.0, 1.0 / 3.0);
    }
    let angle = f32(i) * (2.0 * PI / 6.0);
    return vec4f(cos(angle) * distance, 0.0, sin(angle) * distance, 2.0 / 18.0);
}

// What reaches the ground at world point p from the clouds' undersides, averaged over the
// columns where hemisphere_tap's seven directions cross the height `middle_m` (the middle of
// the layer): x, the fraction of the clear sky's irradiance the clouds let
// through (the diffuse transmittance of each column, field::transport, the column along the sun
// turned vertical), so a gap next to a cloud lets its sky through; y, the sunlight the clouds'
// bases send down diffusely, per unit sun illuminance (each column's diffuse transmittance less
// its direct beam, at the share far_diffuse_share of a low sun); z, the light the clouds' bases
// reflect back down of what the ground sends up (each column's diffuse reflectance, one less its
// diffuse transmittance). A cloud's diffused sunlight leaves its base under the cloud, not along
// the sun's ray into its shadow: under an isolated cloud high above, the shadow on the ground
// lies a slant away from the cloud, and the sky overhead is clear.
fn light_from_clouds(light: LightUniform, bounds: LightBounds, map: texture_2d<f32>, p: vec3f, cos_sun: f32, middle_m: f32) -> vec3f {
    if light.map_size == 0u {
        return vec3f(1.0, 0.0, 0.0);
    }
    let h = max(middle_m - p.y, 0.0);
    let direct_sun = max(cos_sun, 0.0);
    var sky = 0.0;
    var sun_diffuse = 0.0;
    var reflected = 0.0;
    for (var i = 0; i < 7; i++) {
        let tap = hemisphere_tap(i, h);
        let q = p + tap.xyz + vec3f(0.0, h, 0.0);
        // At the interpolated depth: the depth of the interpolated transmittance follows the
        // thinnest texel, and under thick cloud jumps from texel to texel.
        let tau = cloud_column(light, bounds, map, q).y;
        let through = ground_irradiance(tau, light.mean_cosine, cos_sun);
        sky += tap.w * through.y;
        sun_diffuse += tap.w * max(through.x - exp(-tau) * direct_sun, 0.0);
        reflected += tap.w * (1.0 - through.y);
    }
    return vec3f(sky, sun_diffuse * far_diffuse_share(cos_sun), reflected);
}

// The ground's irradiance under the clouds as a particle `height` metres above ground point
// `ground` sees it (cosine-weighted, hemisphere_tap's seven directions, as light_from_clouds
// takes the sky): x, the sun's per unit of its illuminance (the direct beam through each
// point's column, which is sharp, and the sunlight the clouds send down diffusely, which is not
// and is taken at `ground`), y, the fraction of the clear sky's irradiance, z, the clouds'
// diffuse reflectance back down (light_from_clouds).
// The ground under a cloud's particle is not its shadow: under a sun 40 degrees up that lies a
// cloud's height times 1.2 away along the sun's azimuth, and the ground a flank or base sees is
// mostly beside it.
fn ground_seen_from_above(light: LightUniform, bounds: LightBounds, map: texture_2d<f32>, ground: vec3f, height: f32, cos_sun: f32) -> vec3f {
    let clouds = light_from_clouds(light, bounds, map, ground, cos_sun, ground.y + height);
    var direct = 0.0;
    for (var i = 0; i < 7; i++) {
        let tap = hemisphere_tap(i, height);
        direct += tap.w * cloud_column(light, bounds, map, ground + tap.xyz).x;
    }
    return vec3f(direct * max(cos_sun, 0.0) + clouds.y, clouds.x, clouds.z);
}

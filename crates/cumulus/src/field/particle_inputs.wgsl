// The frame's particles and their count (field_args[3], written by field_args.wgsl), read at
// group 0 bindings 1 and 2 by the passes that walk every particle: light_bounds, light_bin and
// camera_bin (light_occlusion writes the particles and declares its own).

#import field_types

@group(0) @binding(1) var<storage, read> particles: array<Particle>;
@group(0) @binding(2) var<storage, read> field_args: array<u32, 4>;

// The WGSL sources by name, as paths under `src/`: shared modules (pulled in with `#import
// name`) and one entry-point shader per pass. Read by `build.rs`, which flattens and validates
// every pass, and by `gpu/shaders.rs` through the table it generates; both flatten with
// `flatten_into`.

/// Shared WGSL modules, by import name.
pub const MODULE_FILES: &[(&str, &str)] = &[
    ("math", "common/math.wgsl"),
    ("particle_geometry", "common/particle_geometry.wgsl"),
    ("atmosphere_types", "atmosphere/types.wgsl"),
    ("bindings", "atmosphere/bindings.wgsl"),
    ("common", "atmosphere/common.wgsl"),
    ("functions", "atmosphere/functions.wgsl"),
    ("particle", "lut/particle.wgsl"),
    ("phase", "lut/phase.wgsl"),
    ("scattering", "lut/scattering_common.wgsl"),
    ("scattering_lookup", "lut/scattering_lookup.wgsl"),
    ("field_types", "field/field_types.wgsl"),
    ("particle_inputs", "field/particle_inputs.wgsl"),
    ("tile_keys", "binning/tile_keys.wgsl"),
    ("sort_common", "binning/sort_common.wgsl"),
    ("sort_scan_common", "binning/sort_scan_common.wgsl"),
    ("light_common", "light/light_common.wgsl"),
    ("cloud_shadow", "light/cloud_shadow.wgsl"),
    ("particle_light", "light/particle_light.wgsl"),
    ("ground_light", "light/ground_light.wgsl"),
    ("raster_common", "raster/raster_common.wgsl"),
    ("tile_bindings", "raster/tile_bindings.wgsl"),
    ("raster_blend", "raster/raster_blend.wgsl"),
    ("raster_luts", "raster/raster_luts.wgsl"),
    ("shared_light", "raster/shared_light.wgsl"),
    ("cloud_depth", "raster/cloud_depth.wgsl"),
    ("tonemap", "compose/tonemap.wgsl"),
    ("compose_inputs", "compose/compose_inputs.wgsl"),
    ("shaft_lookup", "compose/shaft_lookup.wgsl"),
    ("caller_depth", "embed/caller_depth.wgsl"),
];

/// Entry-point shaders, one per pass, by pass name.
pub const PASS_FILES: &[(&str, &str)] = &[
    ("transmittance_lut", "atmosphere/transmittance_lut.wgsl"),
    ("multiscattering_lut", "atmosphere/multiscattering_lut.wgsl"),
    ("irradiance_lut", "atmosphere/irradiance_lut.wgsl"),
    ("sky_view_lut", "atmosphere/sky_view_lut.wgsl"),
    ("aerial_perspective", "atmosphere/aerial_perspective.wgsl"),
    ("ground", "compose/ground.wgsl"),
    ("background", "compose/background.wgsl"),
    ("light_shafts", "compose/light_shafts.wgsl"),
    ("compose", "compose/compose.wgsl"),
    ("embed", "embed/embed.wgsl"),
    ("optical_depth_lut", "lut/optical_depth.wgsl"),
    ("scattering_single", "lut/scattering_single.wgsl"),
    ("scattering_gather", "lut/scattering_gather.wgsl"),
    ("scattering_integrate", "lut/scattering_integrate.wgsl"),
    ("scattering_surface", "lut/scattering_surface.wgsl"),
    ("field_generate", "field/field_generate.wgsl"),
    ("field_args", "field/field_args.wgsl"),
    ("sort_args", "binning/sort_args.wgsl"),
    ("sort_histogram", "binning/sort_histogram.wgsl"),
    ("sort_scan_blocks", "binning/sort_scan_blocks.wgsl"),
    ("sort_scan_partials", "binning/sort_scan_partials.wgsl"),
    ("sort_scatter", "binning/sort_scatter.wgsl"),
    ("sort_copy", "binning/sort_copy.wgsl"),
    ("bin_args", "binning/bin_args.wgsl"),
    ("bin_ranges", "binning/bin_ranges.wgsl"),
    ("bin_ties", "binning/bin_ties.wgsl"),
    ("bin_count", "binning/bin_count.wgsl"),
    ("bin_starts", "binning/bin_starts.wgsl"),
    ("bin_place", "binning/bin_place.wgsl"),
    ("bin_order", "binning/bin_order.wgsl"),
    ("light_bounds", "light/light_bounds.wgsl"),
    ("light_bin", "light/light_bin.wgsl"),
    ("light_occlusion", "light/light_occlusion.wgsl"),
    ("light_map", "light/light_map.wgsl"),
    ("camera_bin", "raster/camera_bin.wgsl"),
    ("particle_shading", "raster/particle_shading.wgsl"),
    ("shared_light_resolve", "raster/shared_light_resolve.wgsl"),
    ("raster", "raster/raster.wgsl"),
    ("raster_slices", "raster/raster_slices.wgsl"),
    ("raymarch", "raster/raymarch.wgsl"),
];

/// Words a pass may leave for its Rust side to choose, each with every value it may take (the
/// first is the default): the storage format of the scattering passes' volume tables
/// (`rgba16float` where the adapter cannot filter 32-bit floats); whether the embedding pass
/// decodes sRGB (for sRGB colour targets); the tile passes' tile size (their workgroup size);
/// the compose pass's tonemapper (a `TONEMAP_*` of tonemap.wgsl) and whether it is the pipeline
/// of its sun-disk dispatch (compose/sun_rect.rs), and what it writes and reads
/// (compose::ComposeOutputs). The build validates and
/// reflects a pass once per combination of the words it contains.
pub const DEFINES: &[(&str, &[&str])] = &[
    ("VOLUME_FORMAT", &["rgba32float", "rgba16float"]),
    ("DECODE_SRGB_VALUE", &["false", "true"]),
    ("TILE_SIZE_VALUE", &["8u", "4u"]),
    ("TONEMAPPER_VALUE", &["0u", "1u", "2u", "3u"]),
    ("SUN_PASS_VALUE", &["false", "true"]),
    ("SHADING_STEP_VALUE", &["0u", "1u", "2u"]),
    ("OUTPUT_LINEAR_VALUE", &["false", "true"]),
    ("OUTPUT_HDR_VALUE", &["false", "true"]),
    ("CALLER_DEPTH_VALUE", &["false", "true"]),
];

/// Every word of [`DEFINES`] with its default value.
pub const DEFAULT_DEFINES: &[(&str, &str)] = &[
    ("VOLUME_FORMAT", "rgba32float"),
    ("DECODE_SRGB_VALUE", "false"),
    ("TILE_SIZE_VALUE", "8u"),
    ("TONEMAPPER_VALUE", "0u"),
    ("SUN_PASS_VALUE", "false"),
    ("SHADING_STEP_VALUE", "0u"),
    ("OUTPUT_LINEAR_VALUE", "false"),
    ("OUTPUT_HDR_VALUE", "false"),
    ("CALLER_DEPTH_VALUE", "false"),
];

/// Appends `src` to `out` with every `#import name` line replaced by module `name` of `modules`,
/// recursively, each module at most once (`included` holds those already in), in dependency
/// order.
///
/// # Panics
/// If an imported module is not in `modules`: a programming error (add it to [`MODULE_FILES`]).
fn flatten_into<T: AsRef<str>>(src: &str, modules: &[(&str, T)], out: &mut String, included: &mut Vec<String>) {
    for line in src.lines() {
        if let Some(module) = line.trim().strip_prefix("#import ") {
            let module = module.trim();
            let (_, text) = modules
                .iter()
                .find(|(n, _)| *n == module)
                .unwrap_or_else(|| panic!("no WGSL module named {module} (add it to src/gpu/shader_files.rs)"));
            if !included.iter().any(|m| m == module) {
                included.push(module.to_string());
                flatten_into(text.as_ref(), modules, out, included);
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
}

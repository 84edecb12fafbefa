//! WGSL assembly: each pass has one WGSL file beside its Rust module; shared code is pulled in
//! with `#import name` lines, resolved here from a fixed table (each module at most once, in
//! dependency order). A unit test validates every assembled shader with naga, so a shader error
//! fails `cargo test` without a GPU.

/// Shared WGSL modules, by import name.
const MODULES: &[(&str, &str)] = &[
    ("math", include_str!("../common/math.wgsl")),
    ("particle_geometry", include_str!("../common/particle_geometry.wgsl")),
    ("atmosphere_types", include_str!("../atmosphere/types.wgsl")),
    ("bindings", include_str!("../atmosphere/bindings.wgsl")),
    ("common", include_str!("../atmosphere/common.wgsl")),
    ("functions", include_str!("../atmosphere/functions.wgsl")),
    ("particle", include_str!("../lut/particle.wgsl")),
    ("phase", include_str!("../lut/phase.wgsl")),
    ("scattering", include_str!("../lut/scattering_common.wgsl")),
    ("scattering_lookup", include_str!("../lut/scattering_lookup.wgsl")),
    ("field_types", include_str!("../field/field_types.wgsl")),
    ("sort_common", include_str!("../binning/sort_common.wgsl")),
    ("sort_scan_common", include_str!("../binning/sort_scan_common.wgsl")),
    ("light_common", include_str!("../light/light_common.wgsl")),
    ("cloud_shadow", include_str!("../light/cloud_shadow.wgsl")),
    ("particle_light", include_str!("../light/particle_light.wgsl")),
    ("raster_common", include_str!("../raster/raster_common.wgsl")),
    ("raster_blend", include_str!("../raster/raster_blend.wgsl")),
    ("tonemap", include_str!("../compose/tonemap.wgsl")),
    ("caller_depth", include_str!("../embed/caller_depth.wgsl")),
];

/// Entry-point shaders, one per pass, by pass name.
pub const PASSES: &[(&str, &str)] = &[
    ("transmittance_lut", include_str!("../atmosphere/transmittance_lut.wgsl")),
    ("multiscattering_lut", include_str!("../atmosphere/multiscattering_lut.wgsl")),
    ("irradiance_lut", include_str!("../atmosphere/irradiance_lut.wgsl")),
    ("sky_view_lut", include_str!("../atmosphere/sky_view_lut.wgsl")),
    ("aerial_perspective", include_str!("../atmosphere/aerial_perspective.wgsl")),
    ("sky", include_str!("../sky/sky.wgsl")),
    ("embed", include_str!("../compose/embed.wgsl")),
    ("optical_depth_lut", include_str!("../lut/optical_depth.wgsl")),
    ("scattering_single", include_str!("../lut/scattering_single.wgsl")),
    ("scattering_gather", include_str!("../lut/scattering_gather.wgsl")),
    ("scattering_integrate", include_str!("../lut/scattering_integrate.wgsl")),
    ("scattering_surface", include_str!("../lut/scattering_surface.wgsl")),
    ("field_generate", include_str!("../field/field_generate.wgsl")),
    ("field_args", include_str!("../field/field_args.wgsl")),
    ("sort_args", include_str!("../binning/sort_args.wgsl")),
    ("sort_histogram", include_str!("../binning/sort_histogram.wgsl")),
    ("sort_scan_blocks", include_str!("../binning/sort_scan_blocks.wgsl")),
    ("sort_scan_partials", include_str!("../binning/sort_scan_partials.wgsl")),
    ("sort_scatter", include_str!("../binning/sort_scatter.wgsl")),
    ("sort_copy", include_str!("../binning/sort_copy.wgsl")),
    ("bin_args", include_str!("../binning/bin_args.wgsl")),
    ("bin_ranges", include_str!("../binning/bin_ranges.wgsl")),
    ("light_bounds", include_str!("../light/light_bounds.wgsl")),
    ("light_bin", include_str!("../light/light_bin.wgsl")),
    ("light_occlusion", include_str!("../light/light_occlusion.wgsl")),
    ("light_map", include_str!("../light/light_map.wgsl")),
    ("camera_bin", include_str!("../raster/camera_bin.wgsl")),
    ("raster", include_str!("../raster/raster.wgsl")),
    ("raster_slices", include_str!("../raster/raster_slices.wgsl")),
    ("raymarch", include_str!("../raster/raymarch.wgsl")),
];

/// Words a pass may leave for its Rust side to choose, with the value used when it does not (and
/// by the validation test): the storage format of the scattering passes' volume tables
/// (`rgba16float` where the adapter cannot filter 32-bit floats); whether the embedding pass
/// decodes sRGB (for sRGB colour targets).
pub const DEFAULT_DEFINES: &[(&str, &str)] = &[("VOLUME_FORMAT", "rgba32float"), ("DECODE_SRGB_VALUE", "false")];

/// The flattened source of pass `name`, with every `#import` replaced by its module and the
/// [`DEFAULT_DEFINES`] applied.
///
/// # Panics
/// If `name` or an imported module is not in the tables: a programming error caught by the
/// unit test below, never user input.
pub fn source(name: &str) -> String {
    source_with(name, DEFAULT_DEFINES)
}

/// [`source`] with `defines` (word, value) substituted instead of the defaults.
pub fn source_with(name: &str, defines: &[(&str, &str)]) -> String {
    let mut src = flatten(name);
    for (word, value) in defines {
        src = src.replace(word, value);
    }
    src
}

/// Resolves the `#import` lines of `src` (WGSL written outside the pass table, e.g. a test's
/// harness around a shared module).
pub fn assemble(src: &str) -> String {
    let mut out = String::new();
    let mut included = Vec::new();
    append(src, &mut out, &mut included);
    out
}

fn flatten(name: &str) -> String {
    let (_, src) = PASSES.iter().find(|(n, _)| *n == name).unwrap_or_else(|| panic!("no WGSL pass named {name}"));
    let mut out = String::new();
    let mut included = Vec::new();
    append(src, &mut out, &mut included);
    out
}

fn append(src: &str, out: &mut String, included: &mut Vec<&'static str>) {
    for line in src.lines() {
        if let Some(module) = line.trim().strip_prefix("#import ") {
            let module = module.trim();
            let (key, text) =
                MODULES.iter().find(|(n, _)| *n == module).unwrap_or_else(|| panic!("no WGSL module named {module}"));
            if !included.contains(key) {
                included.push(key);
                append(text, out, included);
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
}

/// Bind groups a pass may use (WebGPU's default `max_bind_groups`).
const MAX_GROUPS: usize = 4;

/// A compute pass's pipeline and the bindings of each group its entry point actually uses.
pub struct ComputeShader {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    used: [Vec<u32>; MAX_GROUPS],
}

impl ComputeShader {
    /// Builds pass `name` (entry point `main`, layout derived from the shader).
    pub fn new(device: &wgpu::Device, name: &'static str) -> Self {
        Self::with_defines(device, name, DEFAULT_DEFINES)
    }

    /// Builds pass `name` with `defines` substituted (see [`DEFAULT_DEFINES`]).
    pub fn with_defines(device: &wgpu::Device, name: &'static str, defines: &[(&str, &str)]) -> Self {
        let src = source_with(name, defines);
        let used = used_bindings(&src);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(src.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { name, pipeline, used }
    }

    /// Binding indices of group 0 that the entry point reads: the entries its derived layout
    /// expects, so shared bind groups can be built for each pass without listing them by hand.
    pub fn group0_bindings(&self) -> &[u32] {
        &self.used[0]
    }

    /// A group-0 bind group from a table of (binding, resource) shared by several passes: only
    /// the bindings this pass uses are taken.
    pub fn bind_group0(
        &self,
        device: &wgpu::Device,
        resources: &[(u32, wgpu::BindingResource<'_>)],
    ) -> wgpu::BindGroup {
        self.bind_group(device, 0, resources)
    }

    /// [`ComputeShader::bind_group0`] for any `group`.
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        group: u32,
        resources: &[(u32, wgpu::BindingResource<'_>)],
    ) -> wgpu::BindGroup {
        let used = &self.used[group as usize];
        let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
            .iter()
            .filter(|(binding, _)| used.contains(binding))
            .map(|(binding, resource)| wgpu::BindGroupEntry { binding: *binding, resource: resource.clone() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.name),
            layout: &self.pipeline.get_bind_group_layout(group),
            entries: &entries,
        })
    }

    /// Records one timed compute pass of this shader.
    pub fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut super::Timer,
        bind_groups: &[&wgpu::BindGroup],
        workgroups: [u32; 3],
    ) {
        self.record(encoder, timer, bind_groups, |pass| {
            pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2])
        });
    }

    /// Records one timed compute pass of this shader whose workgroup counts the GPU reads from
    /// `args` at byte `offset` (three u32s, x y z, written by an earlier pass).
    pub fn dispatch_indirect(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut super::Timer,
        bind_groups: &[&wgpu::BindGroup],
        args: &wgpu::Buffer,
        offset: u64,
    ) {
        self.record(encoder, timer, bind_groups, |pass| pass.dispatch_workgroups_indirect(args, offset));
    }

    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut super::Timer,
        bind_groups: &[&wgpu::BindGroup],
        dispatch: impl FnOnce(&mut wgpu::ComputePass<'_>),
    ) {
        {
            let timestamp_writes = timer.begin_pass(self.name, encoder);
            let mut pass =
                encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(self.name), timestamp_writes });
            pass.set_pipeline(&self.pipeline);
            for (i, group) in bind_groups.iter().enumerate() {
                pass.set_bind_group(i as u32, Some(*group), &[]);
            }
            dispatch(&mut pass);
        }
        timer.end_pass(encoder);
    }
}

/// Size and member (name, offset) list of WGSL struct `name` in `src`, as naga lays it out: tests
/// check that a Rust `Pod` mirror matches.
#[cfg(test)]
pub(crate) fn wgsl_struct_layout(src: &str, name: &str) -> (u32, Vec<(String, u32)>) {
    let module = naga::front::wgsl::parse_str(src).expect("WGSL parses");
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    for (_, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(name)
            && let naga::TypeInner::Struct { members, span } = &ty.inner
        {
            return (*span, members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect());
        }
    }
    panic!("no struct {name} in the WGSL");
}

/// Asserts that `Pod` type `$ty` has the size and member offsets of WGSL struct `$name` in `$src`,
/// member by member in order.
#[cfg(test)]
macro_rules! assert_wgsl_layout {
    ($src:expr, $ty:ty, $name:literal, [$($field:ident),* $(,)?]) => {{
        let (size, members) = crate::gpu::shaders::wgsl_struct_layout($src, $name);
        assert_eq!(size as usize, std::mem::size_of::<$ty>(), "size of {}", $name);
        let rust = [$((stringify!($field), std::mem::offset_of!($ty, $field))),*];
        assert_eq!(members.len(), rust.len(), "member count of {}", $name);
        for ((wname, woff), (rname, roff)) in members.iter().zip(rust) {
            assert_eq!(wname, rname, "member order of {}", $name);
            assert_eq!(*woff as usize, roff, "offset of {}.{}", $name, wname);
        }
    }};
}
#[cfg(test)]
pub(crate) use assert_wgsl_layout;

/// Asserts that `Pod` type `$ty` has the size of WGSL struct `$name` in `$src` and that each
/// listed Rust field sits at the offset of the WGSL member paired with it (for mirrors whose
/// padding or nesting is spelled differently on the two sides).
#[cfg(test)]
macro_rules! assert_wgsl_offsets {
    ($src:expr, $ty:ty, $name:literal, [$($field:ident => $member:literal),* $(,)?]) => {{
        let (size, members) = crate::gpu::shaders::wgsl_struct_layout($src, $name);
        assert_eq!(size as usize, std::mem::size_of::<$ty>(), "size of {}", $name);
        $(
            let offset = members.iter().find(|(n, _)| n == $member).unwrap_or_else(|| panic!("no {}.{}", $name, $member)).1;
            assert_eq!(offset as usize, std::mem::offset_of!($ty, $field), "offset of {}.{}", $name, $member);
        )*
    }};
}
#[cfg(test)]
pub(crate) use assert_wgsl_offsets;

/// Reflects the flattened WGSL with naga: the bindings of each group used by the first entry
/// point.
fn used_bindings(src: &str) -> [Vec<u32>; MAX_GROUPS] {
    let module = naga::front::wgsl::parse_str(src).expect("pass WGSL parses (checked by unit test)");
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .expect("pass WGSL validates (checked by unit test)");
    let entry = info.get_entry_point(0);
    let mut used: [Vec<u32>; MAX_GROUPS] = Default::default();
    let bindings = module
        .global_variables
        .iter()
        .filter(|(handle, _)| !entry[*handle].is_empty())
        .filter_map(|(_, var)| var.binding.as_ref());
    for b in bindings {
        used[b.group as usize].push(b.binding);
    }
    for group in &mut used {
        group.sort_unstable();
    }
    used
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses and validates one flattened shader, reporting naga's message with the pass name.
    pub(crate) fn validate(name: &str) -> naga::Module {
        let src = source(name);
        let module =
            naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&src)));
        // pack2x16float / unpack2x16float (the particles' two f16 near depths) are core WGSL:
        // wgpu grants the capability wherever downlevel SHADER_F16_IN_F32 holds, which WebGPU,
        // Vulkan, Metal and DX12 adapters all do.
        let capabilities = naga::valid::Capabilities::default() | naga::valid::Capabilities::SHADER_FLOAT16_IN_FLOAT32;
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), capabilities)
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&src)));
        module
    }

    #[test]
    fn every_pass_validates() {
        for (name, _) in PASSES {
            validate(name);
        }
    }

    #[test]
    fn imports_are_included_once() {
        let src = source("sky");
        assert_eq!(src.matches("struct Atmosphere {").count(), 1);
        assert!(!src.contains("#import"));
    }
}

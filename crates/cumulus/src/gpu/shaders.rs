//! WGSL assembly: each pass has one WGSL file beside its Rust module; shared code is pulled in
//! with `#import name` lines. `build.rs` flattens every pass from the table in
//! `src/gpu/shader_files.rs`, validates it with naga (a shader error
//! fails the build) and reflects the bindings its entry point uses; this module reads the table
//! it generates.

mod generated {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
include!("shader_files.rs");

/// Bind groups a pass may use (WebGPU's default `max_bind_groups`).
const MAX_GROUPS: usize = 4;

/// Pass `name`'s flattened source and the bindings its entry point uses per group.
///
/// # Panics
/// If there is no pass `name`: a programming error, never user input.
fn pass(name: &str) -> (&'static str, [&'static [u32]; MAX_GROUPS]) {
    let (_, src, used) =
        generated::PASSES.iter().find(|(n, _, _)| *n == name).unwrap_or_else(|| panic!("no WGSL pass named {name}"));
    (src, *used)
}

/// The names of every pass.
pub fn pass_names() -> impl Iterator<Item = &'static str> {
    generated::PASSES.iter().map(|(name, _, _)| *name)
}

/// The flattened source of pass `name`, with every `#import` replaced by its module and the
/// [`DEFAULT_DEFINES`] applied.
pub fn source(name: &str) -> String {
    source_with(name, DEFAULT_DEFINES)
}

/// [`source`] with `defines` (word, value) substituted instead of the defaults.
pub fn source_with(name: &str, defines: &[(&str, &str)]) -> String {
    let mut src = pass(name).0.to_string();
    for (word, value) in defines {
        src = src.replace(word, value);
    }
    src
}

/// Resolves the `#import` lines of `src` (WGSL written outside the pass table, e.g. a test's
/// harness around a shared module).
///
/// # Panics
/// If an imported module is not in the table: a programming error.
pub fn assemble(src: &str) -> String {
    let mut out = String::new();
    flatten_into(src, generated::MODULES, &mut out, &mut Vec::new());
    out
}

/// A compute pass's pipeline and the bindings of each group its entry point actually uses.
pub struct ComputeShader {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    used: [&'static [u32]; MAX_GROUPS],
}

impl ComputeShader {
    /// Builds pass `name` (entry point `main`, layout derived from the shader).
    pub fn new(device: &wgpu::Device, name: &'static str) -> Self {
        Self::with_defines(device, name, DEFAULT_DEFINES)
    }

    /// Builds pass `name` with `defines` substituted (see [`DEFAULT_DEFINES`]).
    pub fn with_defines(device: &wgpu::Device, name: &'static str, defines: &[(&str, &str)]) -> Self {
        let src = source_with(name, defines);
        let used = pass(name).1;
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
        self.used[0]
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
        let used = self.used[group as usize];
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pass_is_in_the_generated_table() {
        assert_eq!(pass_names().count(), PASS_FILES.len());
        for (name, _) in PASS_FILES {
            assert!(!source(name).contains("#import"), "{name} is flattened");
        }
    }

    #[test]
    fn imports_are_included_once() {
        let src = source("compose");
        assert_eq!(src.matches("struct Atmosphere {").count(), 1);
        assert!(!src.contains("#import"));
    }

    #[test]
    fn used_bindings_come_from_the_entry_point() {
        // The tile pass declares the ray march's light bindings nowhere, and the ray march reads
        // none of the tile pass's LUT bindings: each layout holds only what its pass reads.
        let raster = pass("raster").1;
        let raymarch = pass("raymarch").1;
        assert!(raster[1].contains(&13) && !raster[1].contains(&21));
        assert!(raymarch[1].contains(&21) && !raymarch[1].contains(&13));
        assert_eq!(raster[2], [0, 1]);
    }
}

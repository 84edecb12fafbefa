//! WGSL assembly and pass layouts: each pass has one WGSL file beside its Rust module; shared
//! code is pulled in with `#import name` lines. `build.rs` flattens every pass from the table in
//! `src/gpu/shader_files.rs`, validates it with naga (a shader error fails the build) and
//! reflects the bindings its entry points use; this module reads the table it generates and
//! builds every pass's bind-group layouts and bind groups from it ([`PassLayout`]).

/// One binding a pass's entry points use, as `build.rs` reflected it from the WGSL: the layout
/// entry wgpu would derive for it.
pub struct Binding {
    pub group: u32,
    pub binding: u32,
    /// The WGSL variable's name (for messages).
    pub name: &'static str,
    pub visibility: wgpu::ShaderStages,
    pub ty: wgpu::BindingType,
}

/// A pass under one combination of the define words it contains: the words' values and its
/// bindings.
pub struct Variant {
    pub defines: &'static [(&'static str, &'static str)],
    pub bindings: &'static [Binding],
}

mod generated {
    use super::{Binding, Variant};
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
include!("shader_files.rs");

/// Bind groups a pass may use (WebGPU's default `max_bind_groups`).
const MAX_GROUPS: usize = 4;

/// Pass `name`'s flattened source (defines not applied) and the binding table of its variant
/// under `defines` (a word missing from `defines` takes its default).
///
/// # Panics
/// If there is no pass `name` or no such variant: a programming error, never user input.
fn pass(name: &str, defines: &[(&str, &str)]) -> (&'static str, &'static [Binding]) {
    let (_, src, variants) =
        generated::PASSES.iter().find(|(n, _, _)| *n == name).unwrap_or_else(|| panic!("no WGSL pass named {name}"));
    let value = |word: &str| {
        defines.iter().chain(DEFAULT_DEFINES).find(|(w, _)| *w == word).map(|(_, v)| *v).unwrap_or_default()
    };
    let variant = variants
        .iter()
        .find(|v| v.defines.iter().all(|(word, v)| value(word) == *v))
        .unwrap_or_else(|| panic!("WGSL pass {name} has no variant for {defines:?} (see DEFINES)"));
    (src, variant.bindings)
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
    let mut src = pass(name, defines).0.to_string();
    for (word, value) in defines.iter().chain(DEFAULT_DEFINES) {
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

/// A pass's bind-group layouts, built from its reflected binding table (one per group up to the
/// last it uses; a group it skips gets an empty layout), and the pipeline layout over them.
#[derive(Clone)]
pub struct PassLayout {
    pub name: &'static str,
    bindings: &'static [Binding],
    groups: Vec<wgpu::BindGroupLayout>,
    pub pipeline: wgpu::PipelineLayout,
}

impl PassLayout {
    /// The layouts of pass `name` under `defines` (see [`DEFINES`]).
    pub fn new(device: &wgpu::Device, name: &'static str, defines: &[(&str, &str)]) -> Self {
        let bindings = pass(name, defines).1;
        let count = bindings.iter().map(|b| b.group as usize + 1).max().unwrap_or(0);
        let groups: Vec<wgpu::BindGroupLayout> = (0..count as u32)
            .map(|group| {
                let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
                    .iter()
                    .filter(|b| b.group == group)
                    .map(|b| wgpu::BindGroupLayoutEntry {
                        binding: b.binding,
                        visibility: b.visibility,
                        ty: b.ty,
                        count: None,
                    })
                    .collect();
                device
                    .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(name), entries: &entries })
            })
            .collect();
        let group_refs: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().map(Some).collect();
        let pipeline = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(name),
            bind_group_layouts: &group_refs,
            immediate_size: 0,
        });
        Self { name, bindings, groups, pipeline }
    }

    /// The bindings of `group` the pass uses, in binding order.
    pub fn bindings(&self, group: u32) -> impl Iterator<Item = &'static Binding> {
        self.bindings.iter().filter(move |b| b.group == group)
    }

    /// A bind group for `group` from a table of (binding, resource) that may be shared by
    /// several passes of a family: exactly the bindings this pass uses are taken.
    ///
    /// # Panics
    /// If the table lacks a binding the pass uses (a programming error), naming the pass and the
    /// WGSL variable.
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        group: u32,
        resources: &[(u32, wgpu::BindingResource<'_>)],
    ) -> wgpu::BindGroup {
        assert!((group as usize) < MAX_GROUPS, "pass {}: group {group}", self.name);
        let entries: Vec<wgpu::BindGroupEntry<'_>> = self
            .bindings(group)
            .map(|b| {
                let resource = resources.iter().find(|(binding, _)| *binding == b.binding).unwrap_or_else(|| {
                    panic!("pass {}: no resource for @group({group}) @binding({}) {}", self.name, b.binding, b.name)
                });
                wgpu::BindGroupEntry { binding: b.binding, resource: resource.1.clone() }
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.name),
            layout: &self.groups[group as usize],
            entries: &entries,
        })
    }
}

/// A compute pass's pipeline and its layouts.
pub struct ComputeShader {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    layout: PassLayout,
}

impl ComputeShader {
    /// Builds pass `name` (entry point `main`).
    pub fn new(device: &wgpu::Device, name: &'static str) -> Self {
        Self::with_defines(device, name, DEFAULT_DEFINES)
    }

    /// Builds pass `name` with `defines` substituted (see [`DEFINES`]).
    pub fn with_defines(device: &wgpu::Device, name: &'static str, defines: &[(&str, &str)]) -> Self {
        let layout = PassLayout::new(device, name, defines);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(source_with(name, defines).into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: Some(&layout.pipeline),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { name, pipeline, layout }
    }

    /// The same pass under other `defines` that leave its bindings as they are (a workgroup
    /// size): its pipeline on this shader's layouts, so one set of bind groups serves both.
    ///
    /// # Panics
    /// If the variant's bindings differ (a programming error).
    pub fn sibling(&self, device: &wgpu::Device, defines: &[(&str, &str)]) -> Self {
        let same = |a: &Binding, b: &Binding| {
            (a.group, a.binding, a.name, a.visibility, a.ty) == (b.group, b.binding, b.name, b.visibility, b.ty)
        };
        let bindings = pass(self.name, defines).1;
        assert!(
            bindings.len() == self.layout.bindings.len()
                && bindings.iter().zip(self.layout.bindings).all(|(a, b)| same(a, b)),
            "pass {}: the variant {defines:?} has other bindings",
            self.name
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(self.name),
            source: wgpu::ShaderSource::Wgsl(source_with(self.name, defines).into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(self.name),
            layout: Some(&self.layout.pipeline),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { name: self.name, pipeline, layout: self.layout.clone() }
    }

    /// The bindings of `group` the entry point uses, in binding order.
    pub fn bindings(&self, group: u32) -> impl Iterator<Item = &'static Binding> {
        self.layout.bindings(group)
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

    /// [`ComputeShader::bind_group0`] for any `group` (see [`PassLayout::bind_group`]).
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        group: u32,
        resources: &[(u32, wgpu::BindingResource<'_>)],
    ) -> wgpu::BindGroup {
        self.layout.bind_group(device, group, resources)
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

    /// Records one timed compute pass of this shader with one indirect dispatch per entry of
    /// `dispatches`: its bind groups (group 0 up) and the byte offset of its workgroup counts in
    /// `args`. One pass for all of them, so one timing and, with the wall-clock timer, one
    /// submission (dispatches that the GPU finds empty then cost what they cost in a frame).
    pub fn dispatch_indirect_each<'a, const N: usize>(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut super::Timer,
        dispatches: impl IntoIterator<Item = ([&'a wgpu::BindGroup; N], u64)>,
        args: &wgpu::Buffer,
    ) {
        self.record(encoder, timer, &[], |pass| {
            for (groups, offset) in dispatches {
                for (i, group) in groups.iter().enumerate() {
                    pass.set_bind_group(i as u32, Some(*group), &[]);
                }
                pass.dispatch_workgroups_indirect(args, offset);
            }
        });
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
        // The tile pass declares the ray march's light bindings nowhere, the ray march reads
        // none of the tile pass's LUT bindings, and the scattering LUT (13), which the shading
        // pass reads for the tile pass, is in the shading pass's layout alone: each layout holds
        // only what its pass reads.
        let used = |name, group| -> Vec<u32> {
            pass(name, DEFAULT_DEFINES).1.iter().filter(|b| b.group == group).map(|b| b.binding).collect()
        };
        assert!(used("raster", 1).contains(&11) && !used("raster", 1).contains(&21));
        assert!(!used("raster", 1).contains(&13) && used("particle_shading", 1).contains(&13));
        assert!(used("raymarch", 1).contains(&21) && !used("raymarch", 1).contains(&11));
        assert_eq!(used("raster", 2), [0, 1, 2]);
    }

    #[test]
    fn binding_types_are_those_wgpu_derives() {
        let binding = |name, group, binding| {
            let table = pass(name, DEFAULT_DEFINES).1;
            table.iter().find(|b| b.group == group && b.binding == binding).expect("binding is used").ty
        };
        // Textures read with textureLoad only are not filterable; sampled ones are.
        assert!(matches!(
            binding("embed", 0, 0),
            wgpu::BindingType::Texture { sample_type: wgpu::TextureSampleType::Float { filterable: false }, .. }
        ));
        assert!(matches!(
            binding("optical_depth_lut", 0, 1),
            wgpu::BindingType::Texture { sample_type: wgpu::TextureSampleType::Float { filterable: true }, .. }
        ));
        // A uniform's minimum size is its WGSL struct's.
        assert!(matches!(
            binding("sort_histogram", 0, 0),
            wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, min_binding_size: Some(s), .. }
                if s.get() == 16
        ));
        // The embedding pass's texture is read by its fragment stage only.
        let embed = pass("embed", &[]).1;
        assert_eq!(embed[0].visibility, wgpu::ShaderStages::FRAGMENT);
    }

    #[test]
    fn each_define_value_has_its_own_table() {
        let format = |value| {
            let table = pass("scattering_single", &[("VOLUME_FORMAT", value)]).1;
            match table.iter().find(|b| b.group == 1 && b.binding == 0).expect("output").ty {
                wgpu::BindingType::StorageTexture { format, .. } => format,
                other => panic!("output is {other:?}"),
            }
        };
        assert_eq!(format("rgba32float"), wgpu::TextureFormat::Rgba32Float);
        assert_eq!(format("rgba16float"), wgpu::TextureFormat::Rgba16Float);
        assert!(source_with("scattering_single", &[("VOLUME_FORMAT", "rgba16float")]).contains("rgba16float"));
    }

    #[test]
    fn default_defines_are_the_first_values() {
        let firsts: Vec<(&str, &str)> = DEFINES.iter().map(|(word, values)| (*word, values[0])).collect();
        assert_eq!(firsts, DEFAULT_DEFINES);
    }
}

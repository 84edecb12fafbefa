//! Build step of the renderer's shaders: every pass's WGSL is flattened (`#import name` lines
//! replaced by their modules, each at most once, in dependency order), validated with naga
//! (a shader error fails the build, with naga's message and the pass's name) once per value of
//! each define word it contains, and reflected: the binding table of each such variant, every
//! binding its entry points use with the layout entry wgpu would derive for it. The library
//! builds its layouts from the generated table, so naga is needed only to build, not at run time.

use std::fmt::Write as _;
use std::path::Path;

include!("src/gpu/shader_files.rs");

/// Bind groups a pass may use (WebGPU's default `max_bind_groups`).
const MAX_GROUPS: usize = 4;

fn read(path: &str) -> String {
    let full = Path::new("src").join(path);
    println!("cargo:rerun-if-changed={}", full.display());
    std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("cannot read {}: {e}", full.display()))
}

/// Parses and validates `src` as pass `name`; returns every binding its entry points use, as
/// the Rust expression of a `gpu::shaders::Binding` (the layout entry wgpu would derive).
fn validate(name: &str, src: &str) -> Vec<String> {
    let module =
        naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("WGSL pass {name}: {}", e.emit_to_string(src)));
    // pack2x16float / unpack2x16float (the particles' two f16 near depths) are core WGSL: wgpu
    // grants the capability wherever downlevel SHADER_F16_IN_F32 holds, which WebGPU, Vulkan,
    // Metal and DX12 adapters all do.
    let capabilities = naga::valid::Capabilities::default() | naga::valid::Capabilities::SHADER_FLOAT16_IN_FLOAT32;
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), capabilities)
        .validate(&module)
        .unwrap_or_else(|e| panic!("WGSL pass {name}: {}", e.emit_to_string(src)));
    // (group, binding) -> (variable name, binding type, stage bits), over all entry points.
    let mut found: std::collections::BTreeMap<(u32, u32), (String, String, u32)> = Default::default();
    for (index, entry_point) in module.entry_points.iter().enumerate() {
        let uses = info.get_entry_point(index);
        let stage = match entry_point.stage {
            naga::ShaderStage::Vertex => 1,
            naga::ShaderStage::Fragment => 2,
            naga::ShaderStage::Compute => 4,
            other => panic!("WGSL pass {name}: unsupported stage {other:?}"),
        };
        for (handle, var) in module.global_variables.iter() {
            let Some(b) = &var.binding else { continue };
            if uses[handle].is_empty() {
                continue;
            }
            let sampled = uses.sampling_set.iter().any(|key| key.image == handle);
            let ty = binding_type(name, &module, var, sampled);
            let entry = found
                .entry((b.group, b.binding))
                .or_insert_with(|| (var.name.clone().unwrap_or_default(), ty.clone(), 0));
            assert_eq!(entry.1, ty, "WGSL pass {name}: entry points disagree on binding {}/{}", b.group, b.binding);
            entry.2 |= stage;
        }
    }
    found
        .into_iter()
        .map(|((group, binding), (var, ty, stages))| {
            assert!((group as usize) < MAX_GROUPS, "WGSL pass {name}: group {group} (at most {MAX_GROUPS} groups)");
            format!(
                "Binding {{ group: {group}, binding: {binding}, name: {var:?}, \
                 visibility: wgpu::ShaderStages::from_bits_truncate({stages}), ty: {ty} }}"
            )
        })
        .collect()
}

/// The layout entry type of `var` as wgpu derives it for a pipeline without a layout (see
/// wgpu-core's `derive_binding_type`): buffers with their type's size as the minimum binding
/// size, float textures filterable exactly when the entry point samples them.
fn binding_type(name: &str, module: &naga::Module, var: &naga::GlobalVariable, sampled: bool) -> String {
    let inner = &module.types[var.ty].inner;
    let dimension = |dim: naga::ImageDimension, arrayed: bool| {
        let d = match (dim, arrayed) {
            (naga::ImageDimension::D1, _) => "D1",
            (naga::ImageDimension::D2, false) => "D2",
            (naga::ImageDimension::D2, true) => "D2Array",
            (naga::ImageDimension::D3, _) => "D3",
            (naga::ImageDimension::Cube, false) => "Cube",
            (naga::ImageDimension::Cube, true) => "CubeArray",
        };
        format!("wgpu::TextureViewDimension::{d}")
    };
    match *inner {
        naga::TypeInner::Sampler { comparison } => {
            let kind = if comparison { "Comparison" } else { "Filtering" };
            format!("wgpu::BindingType::Sampler(wgpu::SamplerBindingType::{kind})")
        }
        naga::TypeInner::Image { dim, arrayed, class } => match class {
            naga::ImageClass::Sampled { kind, multi } => {
                let sample_type = match kind {
                    naga::ScalarKind::Float => format!("wgpu::TextureSampleType::Float {{ filterable: {sampled} }}"),
                    naga::ScalarKind::Sint => "wgpu::TextureSampleType::Sint".into(),
                    naga::ScalarKind::Uint => "wgpu::TextureSampleType::Uint".into(),
                    other => panic!("WGSL pass {name}: texture of {other:?}"),
                };
                format!(
                    "wgpu::BindingType::Texture {{ sample_type: {sample_type}, view_dimension: {}, multisampled: {multi} }}",
                    dimension(dim, arrayed)
                )
            }
            naga::ImageClass::Depth { multi } => format!(
                "wgpu::BindingType::Texture {{ sample_type: wgpu::TextureSampleType::Depth, view_dimension: {}, \
                 multisampled: {multi} }}",
                dimension(dim, arrayed)
            ),
            naga::ImageClass::Storage { format, access } => {
                let load = access.contains(naga::StorageAccess::LOAD);
                let store = access.contains(naga::StorageAccess::STORE);
                let access = match (load, store) {
                    (true, false) => "ReadOnly",
                    (false, true) => "WriteOnly",
                    (true, true) => "ReadWrite",
                    _ => panic!("WGSL pass {name}: storage texture access {access:?}"),
                };
                format!(
                    "wgpu::BindingType::StorageTexture {{ access: wgpu::StorageTextureAccess::{access}, \
                     format: wgpu::TextureFormat::{format:?}, view_dimension: {} }}",
                    dimension(dim, arrayed)
                )
            }
            naga::ImageClass::External => panic!("WGSL pass {name}: external textures are not used"),
        },
        ref other => {
            let buffer = match var.space {
                naga::AddressSpace::Uniform => "wgpu::BufferBindingType::Uniform".to_string(),
                naga::AddressSpace::Storage { access } => format!(
                    "wgpu::BufferBindingType::Storage {{ read_only: {} }}",
                    !access.contains(naga::StorageAccess::STORE)
                ),
                space => panic!("WGSL pass {name}: binding in address space {space:?}"),
            };
            format!(
                "wgpu::BindingType::Buffer {{ ty: {buffer}, has_dynamic_offset: false, \
                 min_binding_size: wgpu::BufferSize::new({}) }}",
                other.size(module.to_ctx())
            )
        }
    }
}

/// Every combination of the values of the [`DEFINES`] words that `src` contains, as (word, value)
/// lists (one empty list when it contains none).
fn define_variants(src: &str) -> Vec<Vec<(&'static str, &'static str)>> {
    let mut variants = vec![Vec::new()];
    for (word, values) in DEFINES.iter().filter(|(word, _)| src.contains(word)) {
        variants = variants
            .into_iter()
            .flat_map(|v| {
                values.iter().map(move |value| {
                    let mut v = v.clone();
                    v.push((*word, *value));
                    v
                })
            })
            .collect();
    }
    variants
}

fn main() {
    println!("cargo:rerun-if-changed=src/gpu/shader_files.rs");
    let modules: Vec<(&str, String)> = MODULE_FILES.iter().map(|(n, p)| (*n, read(p))).collect();
    let mut out = String::from("// Generated by build.rs from src/gpu/shader_files.rs: do not edit.\n\n");
    out.push_str("/// Shared WGSL modules, by import name.\npub const MODULES: &[(&str, &str)] = &[\n");
    for (name, text) in &modules {
        writeln!(out, "    ({name:?}, {text:?}),").expect("string");
    }
    out.push_str("];\n\n/// Every pass: name, flattened source (defines not applied), and per combination of\n");
    out.push_str("/// the define words it contains, the bindings its entry points use.\n");
    out.push_str("pub const PASSES: &[(&str, &str, &[Variant])] = &[\n");
    for (name, path) in PASS_FILES {
        let mut flat = String::new();
        flatten_into(&read(path), &modules, &mut flat, &mut Vec::new());
        writeln!(out, "    ({name:?}, {flat:?}, &[").expect("string");
        for defines in define_variants(&flat) {
            let mut defined = flat.clone();
            for (word, value) in &defines {
                defined = defined.replace(word, value);
            }
            let bindings = validate(name, &defined);
            writeln!(out, "        Variant {{ defines: &{defines:?}, bindings: &[").expect("string");
            for b in bindings {
                writeln!(out, "            {b},").expect("string");
            }
            out.push_str("        ] },\n");
        }
        out.push_str("    ]),\n");
    }
    out.push_str("];\n");
    let dest = Path::new(&std::env::var("OUT_DIR").expect("OUT_DIR")).join("shaders.rs");
    std::fs::write(&dest, out).unwrap_or_else(|e| panic!("cannot write {}: {e}", dest.display()));
}

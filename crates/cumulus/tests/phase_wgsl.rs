//! The WGSL `phase` (src/lut/phase.wgsl) against its f64 twin `PhaseFunction::eval`: a compute
//! shader evaluates it for a table of (cos θ, parameters) cases, on whatever adapter is present
//! (the software Vulkan driver in CI).
//!
//! The CPU side evaluates the same f32 inputs (the cosine and the parameter block as the GPU sees
//! them, through `PhaseFunction::from_gpu_params`), so the difference is the f32 arithmetic of
//! the shader alone. Measured on lavapipe (llvmpipe, LLVM 15.0.6, Vulkan): a largest relative
//! error of 3.5e-7 over the 1212 cases, which include g = 0.9999 at cos θ = 1 and the fit's
//! g_HG = 0.998 at 50 µm (the textbook `1 + g² − 2gc` in f32 is off by 1.1% there and infinite
//! at g = 0.9999). The tolerance, [`RELATIVE_TOLERANCE`], leaves room for GPUs whose `sqrt` and division
//! are only as accurate as WGSL requires (2.5 ulp each).

use cumulus_core::phase::PhaseFunction;

mod common;
use common::context;

/// Largest relative difference allowed between the shader and the f64 twin on the same inputs.
/// The shader's error is a handful of f32 roundings (a few times 6e-8 each), and its forward
/// peak is computed without cancellation (see the comment at the top of phase.wgsl).
const RELATIVE_TOLERANCE: f64 = 1e-5;

/// Invocations per workgroup of the test shader.
const WORKGROUP_SIZE: u32 = 64;

/// The test entry point, appended to phase.wgsl: one case (cos θ, then the `PhaseParams` block)
/// per invocation, 20-byte array stride.
const ENTRY_POINT: &str = r"
struct Case {
    cos_theta: f32,
    params: PhaseParams,
}

@group(0) @binding(0) var<storage, read> cases: array<Case>;
@group(0) @binding(1) var<storage, read_write> results: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&cases) {
        return;
    }
    let case_ = cases[id.x];
    results[id.x] = phase(case_.cos_theta, case_.params);
}
";

fn shader_source() -> String {
    format!("{}\n{ENTRY_POINT}", include_str!("../src/lut/phase.wgsl"))
}

/// The phase functions of the table: HG across its range (the forward peak at g = 0.9999 is
/// 3e7 per steradian) and the Jendersie–d'Eon fit across its diameter range.
fn phase_functions() -> Vec<PhaseFunction> {
    let mut out: Vec<PhaseFunction> =
        [-0.9, -0.3, 0.0, 0.5, 0.85, 0.99, 0.9999].into_iter().map(PhaseFunction::henyey_greenstein).collect();
    out.extend([5.0, 10.0, 20.0, 40.0, 50.0].into_iter().map(PhaseFunction::hg_draine));
    out
}

/// Cosines of the table: both ends, the forward peak down to one f32 ulp below 1, values just
/// outside [-1, 1] (clamped by both sides), and a spread of others.
fn cosines() -> Vec<f32> {
    let mut out = vec![-1.0001, -1.0, -0.999, -0.5, -0.1, 0.0, 0.3, 0.7, 0.9, 0.99, 0.999, 0.9999, 1.0, 1.0001];
    out.extend((1..=23).map(|k| 1.0 - 2f32.powi(-k)));
    out.extend((0..64).map(|i| -1.0 + (2 * i + 1) as f32 / 64.0));
    out
}

#[test]
fn phase_wgsl_validates_with_naga() {
    let module = naga::front::wgsl::parse_str(&shader_source())
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&shader_source())));
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&shader_source())));
}

#[test]
fn phase_wgsl_matches_cpu_twin() {
    let Some(ctx) = context() else { return };

    let mut cases: Vec<[f32; 5]> = Vec::new();
    for f in phase_functions() {
        let [g_hg, g_d, alpha, w_d] = f.gpu_params();
        cases.extend(cosines().into_iter().map(|c| [c, g_hg, g_d, alpha, w_d]));
    }
    let count = cases.len() as u32;

    let input = common::storage(&ctx, bytemuck::cast_slice(&cases));
    let output = common::output(&ctx, u64::from(count) * 4);
    let resources = [(0, input.as_entire_binding()), (1, output.as_entire_binding())];
    let results: Vec<f32> =
        common::run_harness(&ctx, &shader_source(), &resources, count.div_ceil(WORKGROUP_SIZE), &output);

    let mut worst = (0.0_f64, [0.0_f32; 5], 0.0_f32, 0.0_f64);
    for (case, &gpu) in cases.iter().zip(&results) {
        let [c, params @ ..] = *case;
        let twin = PhaseFunction::from_gpu_params(params).expect("valid parameter block");
        let cpu = twin.eval(f64::from(c));
        assert!(gpu.is_finite() && gpu > 0.0, "{case:?}: GPU gives {gpu}");
        let error = (f64::from(gpu) - cpu).abs() / cpu;
        if error > worst.0 {
            worst = (error, *case, gpu, cpu);
        }
    }
    let (error, case, gpu, cpu) = worst;
    eprintln!(
        "{} cases on {} ({:?}): largest relative error {error:.2e} at {case:?} (GPU {gpu:e}, f64 {cpu:e})",
        cases.len(),
        ctx.info.name,
        ctx.info.backend
    );
    assert!(error <= RELATIVE_TOLERANCE, "relative error {error:e} at {case:?}: GPU {gpu}, f64 {cpu}");
}

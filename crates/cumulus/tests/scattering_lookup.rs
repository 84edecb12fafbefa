//! The WGSL run-time lookup of the scattering LUT equals its CPU twin (coordinates and values) on
//! random configurations, on the GPU.

use cumulus::gpu::Timer;
use cumulus::lut::scattering::{ScatteringSettings, compute};
use cumulus_core::phase::PhaseFunction;
use cumulus_core::scene::LutQuality;
use glam::DVec3;

mod common;
use common::context;

const ENTRY: &str = r#"
@group(0) @binding(0) var lut: texture_3d<f32>;
@group(0) @binding(1) var lut_sampler: sampler;
@group(0) @binding(2) var<uniform> info: ScatteringLutInfo;
@group(0) @binding(3) var<storage, read> cases: array<vec4<f32>>; // (p, tau), (v, 0), (light, 0)
@group(0) @binding(4) var<storage, read_write> results: array<vec4<f32>>; // nodes; (value, thin scale)

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = arrayLength(&results) / 2u;
    if id.x >= n {
        return;
    }
    let p = cases[3u * id.x];
    let v = cases[3u * id.x + 1u].xyz;
    let light = cases[3u * id.x + 2u].xyz;
    let c = scattering_lut_coords(info, p.w, p.xyz, v, light);
    results[2u * id.x] = c.nodes;
    results[2u * id.x + 1u] = vec4<f32>(scattering_lookup(lut, lut_sampler, info, p.w, p.xyz, v, light), c.thin_scale);
}
"#;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn unit(&mut self) -> DVec3 {
        let c = 2.0 * self.next() - 1.0;
        let s = (1.0 - c * c).sqrt();
        let a = 2.0 * std::f64::consts::PI * self.next();
        DVec3::new(s * a.cos(), s * a.sin(), c)
    }
}

#[test]
fn gpu_lookup_matches_cpu_twin() {
    let Some(ctx) = context() else { return };
    let settings = ScatteringSettings::for_quality(LutQuality::Low, PhaseFunction::henyey_greenstein(0.6));
    let lut = compute(&ctx.device, &ctx.queue, &settings, &mut Timer::disabled(), &mut |_, _| {}).unwrap();

    let mut rng = Rng(3);
    let mut cases = Vec::new();
    let mut expected = Vec::new();
    for i in 0..256 {
        let p = rng.unit();
        // Views into the sphere; a few with the light along the point's axis (degenerate frame).
        let mut v = rng.unit();
        if v.dot(p) > 0.0 {
            v = -v;
        }
        let light = if i % 16 == 0 { -p } else { rng.unit() };
        let tau = 0.05 * (4000.0f64).powf(rng.next()); // below tau_min to beyond the last level
        let c = settings.surface_coords(tau, p, v, light);
        expected.push((c, lut.lookup(tau, p, v, light)));
        cases.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32, tau as f32]);
        cases.extend_from_slice(&[v.x as f32, v.y as f32, v.z as f32, 0.0]);
        cases.extend_from_slice(&[light.x as f32, light.y as f32, light.z as f32, 0.0]);
    }

    let [ns, np, nv] = settings.surface;
    let mut info = [0u8; 32];
    info[..16].copy_from_slice(bytemuck::cast_slice(&[ns, np, nv, settings.levels]));
    info[16..20].copy_from_slice(&settings.tau_min.to_le_bytes());
    let info_buf = common::storage(&ctx, &info);
    let cases_buf = common::storage(&ctx, bytemuck::cast_slice(&cases));
    let results = common::output(&ctx, (expected.len() * 32) as u64);
    let sampler = ctx.device.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let resources = [
        (0, wgpu::BindingResource::TextureView(&lut.view)),
        (1, wgpu::BindingResource::Sampler(&sampler)),
        (2, info_buf.as_entire_binding()),
        (3, cases_buf.as_entire_binding()),
        (4, results.as_entire_binding()),
    ];
    let src = format!("#import scattering_lookup\n{ENTRY}");
    let got: Vec<[f32; 4]> =
        common::run_harness(&ctx, &src, &resources, (expected.len() as u32).div_ceil(64), &results);

    let (mut worst_node, mut worst_value) = (0.0f64, 0.0f64);
    for (i, (c, value)) in expected.iter().enumerate() {
        let nodes = got[2 * i];
        for (gpu_node, cpu_node) in nodes.iter().zip(c.nodes) {
            worst_node = worst_node.max((f64::from(*gpu_node) - cpu_node).abs());
        }
        let (gpu, scale) = ([got[2 * i + 1][0], got[2 * i + 1][1]], [got[2 * i + 1][2], got[2 * i + 1][3]]);
        for k in 0..2 {
            assert!((f64::from(scale[k]) - c.thin_scale[k]).abs() < 1e-5, "case {i}: thin scale");
            // Texture filtering on GPUs weights with 8-bit fractions at worst (WebGPU allows it):
            // allow that much of the local spread of the table.
            let err = (f64::from(gpu[k]) - value[k]).abs() / value[k].abs().max(1e-3);
            worst_value = worst_value.max(err);
        }
    }
    eprintln!("worst node-coordinate difference {worst_node:.2e}, worst relative value difference {worst_value:.2e}");
    // f32 acos/atan2 against f64: node coordinates agree to a few ulps of the grid.
    assert!(worst_node < 2e-3, "node coordinates differ by {worst_node}");
    assert!(worst_value < 1e-2, "looked-up values differ by {worst_value}");
}

//! The optical-depth LUT and the particle WGSL against their CPU twins (cumulus-core `noise`,
//! `particle`): coordinate maps, noise sampling, densities, and LUT lookups through the runtime path
//! (`optical_depth_lookup`) against direct integration of the chord on the CPU.
//!
//! Runs on whatever adapter is present (lavapipe here). GPU tests hold one lock so that the
//! precompute timings they print are not shared with another test's dispatches.

use cumulus::Error;
use cumulus::gpu::{GpuContext, Timer, readback};
use cumulus::lut::optical_depth::{OpticalDepthLut, OpticalDepthSettings};
use cumulus_core::noise::NoiseVolume;
use cumulus_core::particle::{
    FIRST_MATTER_DENSITY, chord_length, chord_mean_density, density, density_model_index, optical_depth_coords,
    optical_depth_ray,
};
use cumulus_core::scene::DensityModel;
use glam::{Vec3, Vec4};
use std::sync::Mutex;
use std::time::Instant;

mod common;
use common::context;

const MODELS: [DensityModel; 4] = DensityModel::ALL;
/// Rays per density model in the lookup test.
const LOOKUP_RAYS: usize = 256;
/// Midpoint samples of the CPU reference chords: the 64-sample quadrature error is 1–10% of the
/// LUT's interpolation error; 1024 samples make the reference's own error negligible.
const REFERENCE_SAMPLES: u32 = 1024;

static GPU: Mutex<()> = Mutex::new(());

/// xorshift64*: a small deterministic generator for test vectors.
struct Rng(u64);

impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }

    /// Uniform on the unit sphere (rejection from the cube).
    fn unit_vector(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            if (0.01..=1.0).contains(&v.length_squared()) {
                return v.normalize();
            }
        }
    }

    /// A ray into the unit sphere: entry uniform on the sphere, direction uniform over the inward
    /// hemisphere.
    fn ray_into_sphere(&mut self) -> (Vec3, Vec3) {
        let a = self.unit_vector();
        let d = self.unit_vector();
        (a, if d.dot(a) > 0.0 { -d } else { d })
    }
}

/// Distance between two coordinates on a circle of circumference 1.
fn wrapped(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

/// Runs `body` (WGSL, inside `main`, with `i` the probe index) over `count` probes: it reads
/// `probe_in` and writes `probe_out` (both `array<vec4f>`), and may call anything in particle.wgsl
/// with `noise`, `noise_sampler`, `lut`, `lut_sampler` bound to `od`'s textures.
fn run_probe(
    ctx: &GpuContext,
    od: &OpticalDepthLut,
    body: &str,
    count: usize,
    inputs: &[Vec4],
    outputs: usize,
) -> Vec<Vec4> {
    let device = &ctx.device;
    let src = cumulus::gpu::shaders::assemble(&format!(
        "#import particle
@group(0) @binding(0) var<storage, read> probe_in: array<vec4f>;
@group(0) @binding(1) var<storage, read_write> probe_out: array<vec4f>;
@group(0) @binding(2) var noise: texture_3d<f32>;
@group(0) @binding(3) var noise_sampler: sampler;
@group(0) @binding(4) var lut: texture_3d<f32>;
@group(0) @binding(5) var lut_sampler: sampler;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u) {{
    let i = id.x;
    if i >= {count}u {{ return; }}
    {body}
}}"
    ));
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("optical_depth_probe"),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let texture = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D3,
            multisampled: false,
        },
        count: None,
    };
    let sampler = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    };
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("optical_depth_probe"),
        entries: &[storage(0, true), storage(1, false), texture(2), sampler(3), texture(4), sampler(5)],
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("optical_depth_probe"),
        layout: Some(&device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("optical_depth_probe"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        })),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let input_bytes: Vec<f32> = inputs.iter().flat_map(|v| v.to_array()).collect();
    let input = wgpu::util::DeviceExt::create_buffer_init(
        device,
        &wgpu::util::BufferInitDescriptor {
            label: Some("optical_depth_probe.in"),
            contents: bytemuck::cast_slice(&input_bytes),
            usage: wgpu::BufferUsages::STORAGE,
        },
    );
    let size = (outputs * 16) as u64;
    let buffer = |label, usage| {
        device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
    };
    let output = buffer("optical_depth_probe.out", wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC);
    let staging = buffer("optical_depth_probe.staging", wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ);
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("optical_depth_probe"),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: input.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: output.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&od.noise_view) },
            wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(&od.noise_sampler) },
            wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(&od.view) },
            wgpu::BindGroupEntry { binding: 5, resource: wgpu::BindingResource::Sampler(&od.sampler) },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, Some(&bind_group), &[]);
        pass.dispatch_workgroups((count as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, size);
    ctx.queue.submit([encoder.finish()]);
    let bytes = readback::map_blocking(device, &staging).unwrap();
    bytemuck::cast_slice::<u8, [f32; 4]>(&bytes).iter().map(|&v| Vec4::from_array(v)).collect()
}

/// Makes the LUT of `settings` and runs its precompute, timed (submit + wait) on the CPU clock.
fn precomputed_lut(ctx: &GpuContext, settings: &OpticalDepthSettings) -> OpticalDepthLut {
    let od = OpticalDepthLut::new(&ctx.device, &ctx.queue, settings).unwrap();
    // Flush the noise upload first, so that only the dispatch is timed.
    ctx.queue.submit([]);
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    od.encode(&mut encoder, &mut Timer::disabled());
    let start = Instant::now();
    ctx.queue.submit([encoder.finish()]);
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    println!(
        "optical-depth LUT precompute, {:?} {:?} x {} samples, {} bytes of textures: {:.0} ms on {}",
        settings.density_model,
        settings.resolution,
        settings.samples,
        od.bytes(),
        start.elapsed().as_secs_f64() * 1e3,
        ctx.info.name
    );
    od
}

/// Test 1: the GPU coordinate maps and their inverses equal the CPU twins, including entry points
/// at and next to the poles (the degenerate frame), at the φ_s wrap (A.z = ±0 with A.x < 0),
/// directions along Z (no local azimuth), and coordinates on every edge of [0, 1]⁴.
#[test]
fn gpu_coordinate_maps_equal_the_cpu_twins() {
    let _lock = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ctx) = context() else { return };
    let od = OpticalDepthLut::new(&ctx.device, &ctx.queue, &OpticalDepthSettings::default()).unwrap();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut rays: Vec<(Vec3, Vec3)> = (0..200).map(|_| rng.ray_into_sphere()).collect();
    let special_entries = [
        Vec3::Y,
        -Vec3::Y,
        Vec3::new(1e-7, 1.0, 0.0),
        Vec3::new(0.0, -1.0, 3e-7),
        Vec3::new(1e-3, 1.0, -1e-3).normalize(),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(-1.0, 0.0, -0.0),
        Vec3::new(-1.0, 0.3, 1e-6).normalize(),
        Vec3::new(-1.0, -0.3, -1e-6).normalize(),
    ];
    for a in special_entries {
        rays.push((a, -a));
        for _ in 0..4 {
            let (_, d) = rng.ray_into_sphere();
            rays.push((a, if d.dot(a) > 0.0 { -d } else { d }));
        }
    }
    let mut coords: Vec<Vec4> =
        (0..200).map(|_| Vec4::new(rng.next_f32(), rng.next_f32(), rng.next_f32(), rng.next_f32())).collect();
    for edge in [0.0, 1.0] {
        coords.push(Vec4::new(edge, 0.3, 0.4, 0.6));
        coords.push(Vec4::new(0.3, edge, 0.4, 0.6));
        coords.push(Vec4::new(0.3, 0.7, edge, 0.6));
        coords.push(Vec4::new(0.3, 0.7, 0.4, edge));
    }
    let count = rays.len().max(coords.len());
    let mut inputs = Vec::with_capacity(3 * count);
    for i in 0..count {
        let (a, d) = rays[i % rays.len()];
        inputs.extend([a.extend(0.0), d.extend(0.0), coords[i % coords.len()]]);
    }
    let body = "let ray = optical_depth_ray(probe_in[3u * i + 2u]);
    probe_out[3u * i] = optical_depth_coords(probe_in[3u * i].xyz, probe_in[3u * i + 1u].xyz);
    probe_out[3u * i + 1u] = vec4f(ray.entry, 0.0);
    probe_out[3u * i + 2u] = vec4f(ray.dir, 0.0);";
    let out = run_probe(&ctx, &od, body, count, &inputs, 3 * count);

    // Measured on lavapipe (Mesa 22.3): 1.3e-6 in the coordinates, 1.8e-7 in the vectors. The
    // bound leaves room for other drivers' atan2/sin/cos, which Vulkan lets be less precise.
    const COORD_TOLERANCE: f32 = 1e-5;
    const VECTOR_TOLERANCE: f32 = 1e-5;
    let (mut worst_coord, mut worst_vector) = (0.0_f32, 0.0_f32);
    for (i, &(a, d)) in rays.iter().enumerate() {
        let cpu = optical_depth_coords(a, d);
        let gpu = out[3 * i];
        // v and q wrap; q is meaningless along Z, so its error counts in proportion to sin θ_d.
        let sin_theta_d = (cpu.z * std::f32::consts::FRAC_PI_2).sin();
        let errors =
            [(cpu.x - gpu.x).abs(), wrapped(cpu.y, gpu.y), (cpu.z - gpu.z).abs(), wrapped(cpu.w, gpu.w) * sin_theta_d];
        let error = errors.iter().cloned().fold(0.0, f32::max);
        assert!(error <= COORD_TOLERANCE, "coords of entry {a} dir {d}: CPU {cpu} GPU {gpu}");
        worst_coord = worst_coord.max(error);
    }
    for (i, &c) in coords.iter().enumerate() {
        let (a, d) = optical_depth_ray(c);
        let (ga, gd) = (out[3 * i + 1].truncate(), out[3 * i + 2].truncate());
        let error = (a - ga).abs().max_element().max((d - gd).abs().max_element());
        assert!(error <= VECTOR_TOLERANCE, "ray of {c}: CPU ({a}, {d}) GPU ({ga}, {gd})");
        worst_vector = worst_vector.max(error);
    }
    println!("coordinate maps, GPU vs CPU: coords {worst_coord:.2e}, rays {worst_vector:.2e} (max abs)");
}

/// Test 3: GPU sampling of the uploaded noise equals `NoiseVolume::sample_trilinear` at random
/// points (outside [0, 1]³ too: the repeat wrap), and the GPU densities equal the CPU ones; the
/// volume is deterministic per seed and differs between seeds.
#[test]
fn gpu_noise_and_densities_equal_the_cpu_twins() {
    let a = NoiseVolume::new(1234);
    assert_eq!(a, NoiseVolume::new(1234), "same seed, same volume");
    let b = NoiseVolume::new(1235);
    let same = a.data.iter().zip(&b.data).filter(|(x, y)| x == y).count();
    assert!(same < a.data.len() / 10, "seeds 1234 and 1235 share {same} of {} texels", a.data.len());

    let _lock = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ctx) = context() else { return };
    let settings = OpticalDepthSettings { seed: 1234, ..Default::default() };
    let od = OpticalDepthLut::new(&ctx.device, &ctx.queue, &settings).unwrap();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let count = 1000;
    let mut inputs = Vec::with_capacity(2 * count);
    for _ in 0..count {
        let p = Vec3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let q = rng.unit_vector() * rng.next_f32().cbrt();
        inputs.extend([p.extend(0.0), q.extend(0.0)]);
    }
    let body = "let p = probe_in[2u * i].xyz;
    let q = probe_in[2u * i + 1u].xyz;
    probe_out[2u * i] = vec4f(textureSampleLevel(noise, noise_sampler, p, 0.0).r, 0.0, 0.0, 0.0);
    probe_out[2u * i + 1u] = vec4f(
        particle_density(noise, noise_sampler, DENSITY_FALLOFF_NOISE, q),
        particle_density(noise, noise_sampler, DENSITY_THRESHOLDED, q),
        particle_density(noise, noise_sampler, DENSITY_PYROCLASTIC, q),
        particle_density(noise, noise_sampler, DENSITY_BILLOWED, q));";
    let out = run_probe(&ctx, &od, body, count, &inputs, 2 * count);

    // Measured on lavapipe: 5.3e-3 = 1.4/255 for the noise (lavapipe filters R8Unorm in 8-bit
    // fixed point: its results are multiples of 1/255, with 8-bit weights), 5.6e-3 for the
    // falloff + noise density, 3 of 2000 binary density samples flipped next to a threshold.
    const SAMPLE_TOLERANCE: f32 = 6.5e-3;
    const DENSITY_TOLERANCE: f32 = 7e-3;
    const MAX_FLIPS: usize = 5;
    let (mut worst_sample, mut worst_density, mut flips) = (0.0_f32, 0.0_f32, 0);
    let mut worst_billowed = 0.0_f32;
    for i in 0..count {
        let p = inputs[2 * i].truncate();
        worst_sample = worst_sample.max((a.sample_trilinear(p) - out[2 * i].x).abs());
        let q = inputs[2 * i + 1].truncate();
        let gpu = out[2 * i + 1];
        worst_density = worst_density.max((density(DensityModel::FalloffNoise, q, &a) - gpu.x).abs());
        flips += usize::from(density(DensityModel::Thresholded, q, &a) != gpu.y);
        flips += usize::from(density(DensityModel::Pyroclastic, q, &a) != gpu.z);
        worst_billowed = worst_billowed.max((density(DensityModel::Billowed, q, &a) - gpu.w).abs());
    }
    println!(
        "noise GPU vs CPU: sample {worst_sample:.2e}, density {worst_density:.2e} (max abs), binary flips {flips} of {}",
        2 * count
    );
    println!("billowed density GPU vs CPU: {worst_billowed:.2e} (max abs)");
    // The billowed density is the noise error times its slope: 0.8 displacement over a 0.1 edge
    // and six octaves of 8-bit-filtered fetches. Measured 6.1e-2.
    assert!(worst_billowed <= 0.075, "billowed density differs by {worst_billowed}");
    assert!(worst_sample <= SAMPLE_TOLERANCE && worst_density <= DENSITY_TOLERANCE);
    // A binary density flips only where the CPU and GPU fetches straddle the threshold.
    assert!(flips <= MAX_FLIPS, "{flips} binary density samples differ");
}

/// Test 2: LUT lookups on the GPU through `optical_depth_lookup` (clamping, 4th-coordinate
/// filtering) against `chord_mean_density` on the CPU for random rays into the particle, per
/// density model; plus the stored texels against the CPU chords at their centres, and the azimuth
/// bias against an explicit rotation of the ray about y.
#[test]
fn gpu_lookups_match_direct_integration() {
    let _lock = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ctx) = context() else { return };
    // Mean and max |Δρ̄| of the lookup over the rays, measured on lavapipe at the default settings
    // (seed 1), asserted with a margin of about 20%: falloff + noise, thresholded, pyroclastic,
    // billowed. Measured: 0.0028 / 0.029, 0.0163 / 0.116, 0.0423 / 0.650, 0.0491 / 0.343 (mean /
    // max; the billowed model's six octaves reach below the LUT's texel spacing).
    let bounds = [(0.0034, 0.035), (0.020, 0.14), (0.051, 0.78), (0.059, 0.41)];
    for (model, (mean_bound, max_bound)) in MODELS.into_iter().zip(bounds) {
        let settings = OpticalDepthSettings { density_model: model, ..Default::default() };
        let od = precomputed_lut(&ctx, &settings);
        let noise = NoiseVolume::new(settings.seed);
        let mut rng = Rng(0x1234_5678_9abc_def1 ^ u64::from(density_model_index(model)));
        let rays: Vec<(Vec3, Vec3)> = (0..LOOKUP_RAYS).map(|_| rng.ray_into_sphere()).collect();
        let bias = 0.3;
        // The same rays turned by −2π·bias about y: read with the bias they are the original rays.
        let turned = |v: Vec3| {
            let (s, c) = (-bias * std::f32::consts::TAU).sin_cos();
            Vec3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z)
        };
        let mut inputs = Vec::with_capacity(4 * rays.len());
        for &(a, d) in &rays {
            inputs.extend([a.extend(0.0), d.extend(0.0), turned(a).extend(bias), turned(d).extend(0.0)]);
        }
        let [n0, n1, n2, n3] = settings.resolution;
        let body = format!(
            "let dim = vec4f({n0}.0, {n1}.0, {n2}.0, {n3}.0);
    let plain = optical_depth_lookup(lut, lut_sampler, dim, probe_in[4u * i].xyz, probe_in[4u * i + 1u].xyz, 0.0);
    let biased = optical_depth_lookup(lut, lut_sampler, dim, probe_in[4u * i + 2u].xyz, probe_in[4u * i + 3u].xyz, probe_in[4u * i + 2u].w);
    probe_out[i] = vec4f(plain, biased);"
        );
        let out = run_probe(&ctx, &od, &body, rays.len(), &inputs, rays.len());

        let (mut sum, mut max, mut mass_sum, mut bias_error) = (0.0_f32, 0.0_f32, 0.0_f32, 0.0_f32);
        for (&(a, d), gpu) in rays.iter().zip(&out) {
            let reference = chord_mean_density(model, &noise, a, d, REFERENCE_SAMPLES).mean;
            let error = (gpu.x - reference).abs();
            sum += error;
            max = max.max(error);
            // The same error in the mass ρ̄·L, as a fraction of the diameter's.
            mass_sum += error * chord_length(a, d) / 2.0;
            bias_error = bias_error.max((gpu.x - gpu.z).abs().max((gpu.y - gpu.w).abs()));
        }
        let mean = sum / rays.len() as f32;
        println!(
            "{model:?}: lookup vs direct integration over {} rays: mean |Δρ̄| {mean:.4}, max {max:.4}, mean |Δ(ρ̄L)|/2 {:.4}; \
             azimuth bias vs rotated ray {bias_error:.1e}",
            rays.len(),
            mass_sum / rays.len() as f32
        );
        assert!(
            mean <= mean_bound && max <= max_bound,
            "{model:?}: mean {mean} (bound {mean_bound}), max {max} (bound {max_bound})"
        );
        // The rotated rays land on the same texture coordinates up to rounding of v.
        assert!(bias_error < 1e-4, "{model:?}: azimuth bias differs from the rotated ray by {bias_error}");

        // Stored texels equal the CPU chord at the texel centre with the same samples, up to
        // rgba16float rounding (half an ulp of 1 is 2.4e-4) and the GPU's 8-bit noise filtering,
        // and for the binary models a sample that flips where the GPU and CPU fetches straddle
        // the threshold (1/samples each). Measured: 4.2e-4 for the falloff + noise model, one
        // flip (1.6e-2) for the binary ones. The first-matter sample is where the density crosses
        // FIRST_MATTER_DENSITY: a binary density jumps there, so a flip moves it by one sample; a
        // smooth one may cross slowly, where tiny density differences shift it by several, so
        // there the CPU densities must be below the threshold before the GPU's first-matter
        // sample and above it there, within the density tolerance of the noise test.
        let step = 1.0 / settings.samples as f32;
        let mean_tolerance = if model == DensityModel::FalloffNoise { 1e-3 } else { step + 1e-3 };
        const DENSITY_TOLERANCE: f32 = 7e-3;
        let texels = readback::read_texture_rgba16f(&ctx.device, &ctx.queue, &od.texture).unwrap();
        let dim = settings.resolution;
        let mut texel_error = 0.0_f32;
        for _ in 0..100 {
            let index = [0, 1, 2, 3].map(|k| (rng.next_f32() * dim[k] as f32) as u32 % dim[k]);
            let centre = (Vec4::new(index[0] as f32, index[1] as f32, index[2] as f32, index[3] as f32)
                + Vec4::splat(0.5))
                / Vec4::new(dim[0] as f32, dim[1] as f32, dim[2] as f32, dim[3] as f32);
            let (a, d) = optical_depth_ray(centre);
            let cpu = chord_mean_density(model, &noise, a, d, settings.samples);
            let slice = index[2] + dim[2] * index[3];
            let stored = texels[(index[0] + dim[0] * (index[1] + dim[1] * slice)) as usize];
            texel_error = texel_error.max((stored[0] - cpu.mean).abs());
            assert!((stored[0] - cpu.mean).abs() <= mean_tolerance, "texel {index:?}: {stored:?} vs {cpu:?}");
            // The smooth models, each within its GPU-vs-CPU density tolerance of the noise test
            // (the billowed density amplifies the noise's 8-bit filtering: 0.075).
            let smooth_tolerance = match model {
                DensityModel::FalloffNoise => Some(DENSITY_TOLERANCE),
                DensityModel::Billowed => Some(0.075),
                _ => None,
            };
            let first_matter_ok = if let Some(tolerance) = smooth_tolerance {
                let length = chord_length(a, d);
                let rho = |k: u32| density(model, a + d * ((k as f32 + 0.5) * step * length), &noise);
                let first = (stored[1] / step).floor() as u32;
                (0..first.min(settings.samples)).all(|k| rho(k) <= FIRST_MATTER_DENSITY + tolerance)
                    && (first >= settings.samples || rho(first) > FIRST_MATTER_DENSITY - tolerance)
            } else {
                (stored[1] - cpu.first_matter).abs() <= step + 1e-3
            };
            assert!(first_matter_ok, "first matter of texel {index:?}: stored {stored:?}, CPU {cpu:?}");
        }
        println!("{model:?}: stored texels vs CPU chords, max |Δρ̄| {texel_error:.1e}");
    }
}

/// Test 4: invalid settings give `InvalidParam` naming the setting, from `validate` and from `new`.
#[test]
fn invalid_settings_name_the_setting() {
    let name_of = |result: cumulus::Result<()>| match result {
        Err(Error::InvalidParam { name, .. }) => name,
        other => panic!("expected InvalidParam, got {other:?}"),
    };
    let limits = wgpu::Limits::default();
    let max = limits.max_texture_dimension_3d;
    OpticalDepthSettings::default().validate(&limits).unwrap();
    // The CS resolution just fits the default 3D-texture limit (method.md §10).
    OpticalDepthSettings { resolution: [32, 64, 32, 64], ..Default::default() }.validate(&limits).unwrap();
    let bad_resolutions = [
        [0, 32, 16, 32],
        [16, 32, 16, 0],
        [max + 1, 32, 16, 32],
        [16, max + 1, 16, 32],
        [16, 32, 64, 64],
        [16, 32, u32::MAX, 2],
    ];
    for resolution in bad_resolutions {
        let settings = OpticalDepthSettings { resolution, ..Default::default() };
        assert_eq!(name_of(settings.validate(&limits)), "optical_depth.resolution", "{resolution:?}");
    }
    for samples in [0, cumulus::lut::optical_depth::MAX_CHORD_SAMPLES + 1] {
        let settings = OpticalDepthSettings { samples, ..Default::default() };
        assert_eq!(name_of(settings.validate(&limits)), "optical_depth.samples", "{samples}");
    }

    let _lock = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ctx) = context() else { return };
    let settings = OpticalDepthSettings { resolution: [16, 32, 0, 32], ..Default::default() };
    let result = OpticalDepthLut::new(&ctx.device, &ctx.queue, &settings).map(|_| ());
    assert_eq!(name_of(result), "optical_depth.resolution");
}

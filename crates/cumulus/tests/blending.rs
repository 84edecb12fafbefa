//! Volume-aware blending (raster_blend.wgsl) on random per-pixel stacks of homogeneous
//! segments, against the exact integral of the piecewise-homogeneous medium they make.
// Per-channel loops over parallel arrays read clearest indexed.
#![allow(clippy::needless_range_loop)]

mod common;

use cumulus::gpu::GpuContext;
use cumulus_core::rng::SplitMix64;

const HARNESS: &str = r#"
#import raster_blend

struct Seg { entry: f32, exit: f32, sigma: f32, pad: f32, source: vec4f }
@group(0) @binding(0) var<storage, read> segs: array<Seg>;
@group(0) @binding(1) var<storage, read> stacks: array<vec2u>;
@group(0) @binding(2) var<storage, read_write> out: array<vec4f>;
@group(0) @binding(3) var<uniform> pending: vec4u;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if gid.x >= arrayLength(&stacks) {
        return;
    }
    let st = stacks[gid.x];
    var px = empty_pixel();
    for (var k = 0u; k < st.y; k++) {
        let s = segs[st.x + k];
        add_segment(&px, pending.x, s.entry, s.exit, s.sigma, s.source.xyz);
    }
    finish(&px, pending.x);
    out[gid.x] = vec4f(px.colour, px.transmittance);
}
"#;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable, Debug)]
struct Seg {
    entry: f32,
    exit: f32,
    sigma: f32,
    pad: f32,
    source: [f32; 4],
}

/// Random stacks sorted by entry: 1 to 6 segments of 20 to 300 m, optical depths up to about 3.
fn stacks(n: usize, seed: u64) -> Vec<Vec<Seg>> {
    let mut rng = SplitMix64(seed);
    (0..n)
        .map(|_| {
            let count = 1 + (rng.next_f32() * 6.0) as usize;
            let mut entry = 100.0 * rng.next_f32();
            let mut v: Vec<Seg> = (0..count)
                .map(|_| {
                    entry += 150.0 * rng.next_f32() * rng.next_f32();
                    let length = 20.0 + 280.0 * rng.next_f32();
                    Seg {
                        entry,
                        exit: entry + length,
                        sigma: 0.01 * rng.next_f32(),
                        pad: 0.0,
                        source: [rng.next_f32(), rng.next_f32(), rng.next_f32(), 0.0],
                    }
                })
                .collect();
            v.sort_by(|a, b| a.entry.total_cmp(&b.entry));
            v
        })
        .collect()
}

/// The exact integral, front to back, of the medium the segments make: on each piece between
/// boundaries, extinction is the sum of the open segments' and the source their
/// extinction-weighted mean.
fn exact(stack: &[Seg]) -> [f64; 4] {
    let mut cuts: Vec<f64> = stack.iter().flat_map(|s| [f64::from(s.entry), f64::from(s.exit)]).collect();
    cuts.sort_by(f64::total_cmp);
    let (mut c, mut t) = ([0.0f64; 3], 1.0f64);
    for w in cuts.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let open: Vec<&Seg> = stack.iter().filter(|s| f64::from(s.entry) <= mid && mid < f64::from(s.exit)).collect();
        let sigma: f64 = open.iter().map(|s| f64::from(s.sigma)).sum();
        if sigma <= 0.0 {
            continue;
        }
        let opacity = 1.0 - (-sigma * (w[1] - w[0])).exp();
        for k in 0..3 {
            let source: f64 = open.iter().map(|s| f64::from(s.sigma) * f64::from(s.source[k])).sum::<f64>() / sigma;
            c[k] += t * opacity * source;
        }
        t *= 1.0 - opacity;
    }
    [c[0], c[1], c[2], t]
}

/// Conventional alpha blending of the segments in order, each with its own opacity.
fn alpha(stack: &[Seg]) -> [f64; 4] {
    let (mut c, mut t) = ([0.0f64; 3], 1.0f64);
    for s in stack {
        let opacity = 1.0 - (-f64::from(s.sigma) * f64::from(s.exit - s.entry)).exp();
        for k in 0..3 {
            c[k] += t * opacity * f64::from(s.source[k]);
        }
        t *= 1.0 - opacity;
    }
    [c[0], c[1], c[2], t]
}

/// Most segments open at once.
fn overlap(stack: &[Seg]) -> usize {
    stack.iter().map(|s| stack.iter().filter(|o| o.entry <= s.entry && s.entry < o.exit).count()).max().unwrap_or(0)
}

fn blend_gpu(ctx: &GpuContext, stacks: &[Vec<Seg>], pending: u32) -> Vec<[f32; 4]> {
    let segs: Vec<Seg> = stacks.iter().flatten().copied().collect();
    let mut first = 0u32;
    let ranges: Vec<[u32; 2]> = stacks
        .iter()
        .map(|s| {
            let r = [first, s.len() as u32];
            first += s.len() as u32;
            r
        })
        .collect();
    let segs_buf = common::storage(ctx, bytemuck::cast_slice(&segs));
    let ranges_buf = common::storage(ctx, bytemuck::cast_slice(&ranges));
    let out = common::output(ctx, 16 * stacks.len() as u64);
    let pending_buf = common::storage(ctx, bytemuck::cast_slice(&[pending, 0, 0, 0]));
    let resources = [
        (0, segs_buf.as_entire_binding()),
        (1, ranges_buf.as_entire_binding()),
        (2, out.as_entire_binding()),
        (3, pending_buf.as_entire_binding()),
    ];
    common::run_harness(ctx, HARNESS, &resources, (stacks.len() as u32).div_ceil(64), &out)
}

fn error(a: [f32; 4], b: [f64; 4]) -> f64 {
    (0..4).map(|k| (f64::from(a[k]) - b[k]).abs()).fold(0.0, f64::max)
}

#[test]
fn volume_blending_is_exact_up_to_k_overlaps() {
    let Some(ctx) = common::context() else { return };
    let stacks = stacks(4000, 1);
    for k in [1u32, 2, 3, 4] {
        let gpu = blend_gpu(&ctx, &stacks, k);
        let (mut within, mut beyond) = ((0usize, 0.0f64), (0usize, 0.0f64, 0.0f64));
        for (s, g) in stacks.iter().zip(&gpu) {
            let e = error(*g, exact(s));
            if overlap(s) <= k as usize {
                within = (within.0 + 1, within.1.max(e));
            } else {
                beyond = (beyond.0 + 1, beyond.1.max(e), beyond.2 + e);
            }
        }
        eprintln!(
            "K = {k}: {} stacks with <= K overlaps, max abs error {:.1e}; {} beyond K, max {:.3}, mean {:.4}",
            within.0,
            within.1,
            beyond.0,
            beyond.1,
            beyond.2 / beyond.0.max(1) as f64
        );
        assert!(within.0 > 500);
        assert!(within.1 <= 1e-3, "K = {k}: max error {} where <= K overlap", within.1);
    }
}

#[test]
fn alpha_mode_is_plain_alpha_blending_and_agrees_for_disjoint_segments() {
    let Some(ctx) = common::context() else { return };
    let stacks = stacks(2000, 2);
    let gpu_alpha = blend_gpu(&ctx, &stacks, 0);
    let gpu_volume = blend_gpu(&ctx, &stacks, 2);
    for ((s, a), v) in stacks.iter().zip(&gpu_alpha).zip(&gpu_volume) {
        assert!(error(*a, alpha(s)) <= 1e-4, "alpha mode is alpha blending");
        if overlap(s) <= 1 {
            // Nothing overlaps: both modes are the exact integral.
            assert!(error(*a, exact(s)) <= 1e-4 && error(*v, exact(s)) <= 1e-4);
        }
    }
}

#[test]
fn equal_depth_particles_blend_the_same_in_any_order() {
    let Some(ctx) = common::context() else { return };
    // Stacks whose segments all start together, submitted forward and reversed.
    let mut rng = SplitMix64(3);
    let forward: Vec<Vec<Seg>> = (0..1000)
        .map(|_| {
            let n = 1 + (rng.next_f32() * 2.0) as usize;
            let entry = 50.0 + 100.0 * rng.next_f32();
            (0..n)
                .map(|_| Seg {
                    entry,
                    exit: entry + 20.0 + 300.0 * rng.next_f32(),
                    sigma: 0.01 * rng.next_f32(),
                    pad: 0.0,
                    source: [rng.next_f32(), rng.next_f32(), rng.next_f32(), 0.0],
                })
                .collect()
        })
        .collect();
    let reversed: Vec<Vec<Seg>> = forward.iter().map(|s| s.iter().rev().copied().collect()).collect();
    let (a, b) = (blend_gpu(&ctx, &forward, 2), blend_gpu(&ctx, &reversed, 2));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (0..4).map(|k| (x[k] - y[k]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max);
    assert!(worst <= 1e-4, "order changes the result by {worst}");
}

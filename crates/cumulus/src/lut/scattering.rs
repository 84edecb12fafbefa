//! Single- and multiple-scattering LUTs of the homogeneous reference particle (Yusov 2014,
//! "Pre-computed lighting"; method.md §3), with the HPG version's density axis as the particle's
//! optical radius tau, so thin and thick particles are both right.
//!
//! Orders are computed one by one through 4D volume tables (gather J_n, integrate L_n) until the
//! orders still to come (estimated from the ratio of the last two) add less than `tolerance` of
//! the scattered energy. Orders >= 2 are solved for the delta-truncated particle (the droplets'
//! sub-degree forward peak counts as unscattered light, `PhaseFunction::delta_truncated`), single
//! scattering is TMS-corrected (Nakajima and Tanaka 1988). Where `max_orders` stops the series
//! first (thick particles need thousands of orders), the remaining tail is added with the shape of
//! the last order and the size that closes the energy balance: the scattered flux of a
//! non-absorbing particle is exactly the incident flux minus the transmission. The sample instead
//! stops at 18 orders and loses about 46% of the exiting energy.
//!
//! The runtime table (see [`ScatteringLut`]) is a 3D texture `n_theta_s x n_phi x (n_theta_v *
//! levels)`, `Rg16Float`: R = single scattering without the phase function (multiply by
//! `phase(-light . view)`), G = all orders >= 2, per unit sun irradiance, read with manual
//! filtering of the level axis: the levels are a factor 2 apart in tau, and radiance is
//! interpolated across four of them as a cubic in log radiance over log tau ([`mix_levels`]),
//! which is exact for the power laws of thin particles. Linear interpolation of two levels was
//! the largest error of the tables against Monte Carlo (radiance midway between levels 3.5-10%
//! off, against 0.05-0.75%, and 1.9% on the shadowed side at tau 11, for the cubic).

use crate::gpu::{ComputeShader, Timer};
use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};
use cumulus_core::phase::PhaseFunction;
use cumulus_core::scene::LutQuality;
use std::f64::consts::PI;

/// Resolution and convergence settings of the scattering LUTs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScatteringSettings {
    /// Volume (iteration) tables: theta_s, phi, theta_v, r nodes.
    pub volume: [u32; 4],
    /// Runtime surface table: theta_s, phi, theta_v (inward hemisphere) nodes.
    pub surface: [u32; 3],
    /// Optical radii tau_min * 2^k, k = 0..levels.
    pub levels: u32,
    /// Optical radius of the thinnest level.
    pub tau_min: f32,
    /// Most orders summed before the energy-closing tail is added.
    pub max_orders: u32,
    /// An order adding less than this fraction of the scattered energy ends the series.
    pub tolerance: f32,
    /// Segments per chord in the volume passes (the surface pass uses twice as many).
    pub steps: u32,
    pub phase: PhaseFunction,
}

/// Level k has optical radius tau_min * 2^k: thin (0.125) to beyond any cloud particle (256).
const DEFAULT_TAU_MIN: f32 = 0.125;
const DEFAULT_LEVELS: u32 = 12;
/// An order carrying less than this fraction of `tolerance` has converged whatever its ratio to
/// the previous one (at such sizes the f16 tables' rounding dominates the ratio).
const NEGLIGIBLE_ORDER: f64 = 0.05;
/// Largest node count per axis: more buys nothing measurable and would only cost precompute time.
const MAX_NODES: u32 = 256;

impl ScatteringSettings {
    /// Resolution presets. Measured against Monte Carlo with the cloud phase function (HG-Draine,
    /// 20 um) on the 2-core software GPU: accuracy is bought mostly with theta_s resolution (the
    /// shadowed side of thick particles) and view-direction resolution (the forward-peaked
    /// remainder of the phase function), once the level axis is interpolated as a cubic in
    /// log-log (see the module doc); at default quality, mean radiance error 1.8% (max 8.4%,
    /// Monte-Carlo noise 1.1%); the gather runs in 0.6 of its former time under the same load
    /// (the whole set took 59 s before on an idle machine; see `cumulus precompute --json`).
    pub fn for_quality(quality: LutQuality, phase: PhaseFunction) -> Self {
        let (volume, surface, max_orders) = match quality {
            LutQuality::Low => ([12, 7, 12, 10], [16, 9, 8], 32),
            LutQuality::Default => ([40, 13, 24, 24], [32, 17, 16], 40),
            LutQuality::High => ([64, 13, 24, 32], [64, 33, 32], 96),
        };
        Self {
            volume,
            surface,
            levels: DEFAULT_LEVELS,
            tau_min: DEFAULT_TAU_MIN,
            max_orders,
            tolerance: 1e-3,
            steps: 32,
            phase,
        }
    }

    /// Optical radius of level k.
    pub fn tau(&self, level: u32) -> f32 {
        self.tau_min * 2f32.powi(level as i32)
    }

    /// Checks every setting against what the passes and the device allow.
    pub fn validate(&self, limits: &wgpu::Limits) -> Result<()> {
        let invalid = |name: &str, value: String, allowed: String| {
            Err(Error::InvalidParam { name: format!("scattering.{name}"), value, allowed })
        };
        for (name, nodes) in [("volume", &self.volume[..]), ("surface", &self.surface[..])] {
            if nodes.iter().any(|&n| !(2..=MAX_NODES).contains(&n)) {
                return invalid(name, format!("{nodes:?}"), format!("2..={MAX_NODES} nodes per axis"));
            }
        }
        let max3d = limits.max_texture_dimension_3d;
        let volume_depth = self.volume[2] * self.volume[3];
        if volume_depth > max3d {
            return invalid(
                "volume",
                format!("{:?} (packed depth {volume_depth})", self.volume),
                format!("n_theta_v * n_r <= {max3d} (the adapter's 3D texture limit)"),
            );
        }
        if self.volume[1] * self.volume[2] > MAX_POINT_DIRECTIONS {
            return invalid(
                "volume",
                format!("{:?}", self.volume),
                format!("n_phi * n_theta_v <= {MAX_POINT_DIRECTIONS} (directions staged per point)"),
            );
        }
        let weights = self.volume[2] * self.volume[2] * self.volume[1];
        if weights > MAX_KERNEL_WEIGHTS {
            return invalid(
                "volume",
                format!("{:?} ({weights} gather weights)", self.volume),
                format!("n_theta_v^2 * n_phi <= {MAX_KERNEL_WEIGHTS}"),
            );
        }
        let surface_depth = self.surface[2] * self.levels;
        if self.levels == 0 || surface_depth > max3d {
            return invalid(
                "levels",
                self.levels.to_string(),
                format!("at least 1, with n_theta_v * levels <= {max3d} (the adapter's 3D texture limit)"),
            );
        }
        if !(self.tau_min.is_finite() && self.tau_min > 0.0) {
            return invalid("tau_min", self.tau_min.to_string(), "a positive optical radius".into());
        }
        if self.max_orders < 2 {
            return invalid("max_orders", self.max_orders.to_string(), "at least 2".into());
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return invalid("tolerance", self.tolerance.to_string(), "a fraction in (0, 1)".into());
        }
        if !(4..=1024).contains(&self.steps) {
            return invalid("steps", self.steps.to_string(), "4..=1024 segments per chord".into());
        }
        Ok(())
    }
}

/// Mirror of WGSL `ScatteringParams` (scattering_common.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct ScatteringParams {
    volume_size: [u32; 4],
    surface_size: [u32; 4],
    tau: [f32; 4],
    tau_ms: [f32; 4],
    phase: [f32; 4],
    first_level: u32,
    steps: u32,
    order: u32,
    _pad: u32,
}

/// Energy balance of one level, each flux relative to the incident flux (pi for unit irradiance
/// on the unit disk), for the problem solved: the delta-truncated particle (optical radius
/// tau (1 - F), smooth phase function), whose light scattered into the forward peak counts as
/// transmitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelReport {
    pub tau: f32,
    /// Orders computed (1 = single scattering only).
    pub orders: u32,
    /// Whether the series ended by `tolerance` (else `max_orders` and a tail was added).
    pub converged: bool,
    pub single: f64,
    /// Orders 2..=orders.
    pub multiple: f64,
    /// The added tail (0 when converged).
    pub tail: f64,
    /// Transmission of the truncated particle (analytic), forward-peak scattering included.
    pub transmitted: f64,
}

impl LevelReport {
    /// Everything that leaves the particle over what enters it, without the tail.
    pub fn energy_ratio_orders(&self) -> f64 {
        self.single + self.multiple + self.transmitted
    }
    /// The same with the tail: the final tables' energy balance.
    pub fn energy_ratio(&self) -> f64 {
        self.energy_ratio_orders() + self.tail
    }
}

/// The scattering LUTs on the GPU, with a CPU copy and the energy report.
pub struct ScatteringLut {
    pub settings: ScatteringSettings,
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// The runtime table as uploaded, rounded to f16 as the texture holds it: (single,
    /// multiple) per texel, x fastest.
    pub data: Vec<[f32; 2]>,
    pub levels: Vec<LevelReport>,
}

/// Unscattered fraction of a collimated beam through a sphere of optical radius tau:
/// the disk integral of exp(-2 tau cos) = (1 - (1 + 2 tau) e^{-2 tau}) / (2 tau^2).
pub fn transmitted_fraction(tau: f64) -> f64 {
    if tau < 1e-4 {
        return 1.0 - 4.0 * tau / 3.0;
    }
    (1.0 - (1.0 + 2.0 * tau) * (-2.0 * tau).exp()) / (2.0 * tau * tau)
}

/// Node i of n over [0, range], endpoints included (twin of WGSL `node`).
pub fn node(i: u32, n: u32, range: f64) -> f64 {
    f64::from(i) / f64::from(n - 1) * range
}

/// Radius of the volume grid's unit coordinate (twin of WGSL `radius_from_unit`).
pub fn radius_from_unit(x: f64) -> f64 {
    let y = 1.0 - x;
    1.0 - y * y * y
}

/// Quadrature weights of node i of n over [0, range] clipped to [0, clip]: the integral of
/// `f(theta)` over the node's cell, `f` given as its antiderivative `big_f`.
fn cell_weight(i: u32, n: u32, range: f64, clip: f64, big_f: impl Fn(f64) -> f64) -> f64 {
    let h = range / f64::from(n - 1);
    let c = node(i, n, range);
    let lo = (c - 0.5 * h).max(0.0);
    let hi = (c + 0.5 * h).min(range).min(clip);
    if hi <= lo { 0.0 } else { big_f(hi) - big_f(lo) }
}

/// Outgoing flux through the sphere's surface of a radiance table in the viewing convention,
/// `value(i_theta_s, i_phi, i_theta_v)` at nodes over theta_v in [0, theta_range], of which the
/// inward hemisphere [0, pi/2] counts: the integral over the surface and the hemisphere of
/// L cos(theta_v), by the nodes' cell weights. For smooth tables (orders >= 2); single
/// scattering carries the sharply peaked phase function and uses [`single_scattering_flux`].
fn surface_flux(n: [u32; 3], theta_range: f64, value: impl Fn(u32, u32, u32) -> f64) -> f64 {
    let [n_s, n_phi, n_v] = n;
    let d_phi = PI / f64::from(n_phi - 1);
    let mut total = 0.0;
    for i in 0..n_s {
        // Ring of the surface about the light axis: 2 pi sin(theta_s) d theta_s.
        let w_s = cell_weight(i, n_s, PI, PI, |t| -2.0 * PI * t.cos());
        for k in 0..n_phi {
            let w_phi = if k == 0 || k == n_phi - 1 { d_phi } else { 2.0 * d_phi };
            for j in 0..n_v {
                // cos(theta_v) sin(theta_v) d theta_v over the inward hemisphere.
                let w_v = cell_weight(j, n_v, theta_range, 0.5 * PI, |t| 0.5 * t.sin().powi(2));
                total += w_s * w_phi * w_v * value(i, k, j);
            }
        }
    }
    total
}

/// Samples of the single-scattering flux integral.
const SINGLE_FLUX_SAMPLES: u32 = 1 << 16;

/// Single-scattered flux leaving the sphere over the incident flux (pi), for single scattering
/// without the phase `ss(p, v)`: the integral over the surface and the inward hemisphere of
/// phase(-light . v) ss cos(theta_v). The phase function of cloud droplets peaks within a degree,
/// far narrower than any table cell, so directions are drawn from the phase function itself
/// (the scattered light's direction -v around the light) and points uniformly over the surface:
/// flux / pi = 4 mean(ss cos(theta_v)) over samples with v inward. Stratified and deterministic.
pub fn single_scattering_flux(phase: &PhaseFunction, ss: impl Fn(glam::DVec3, glam::DVec3) -> f64) -> f64 {
    let n = (SINGLE_FLUX_SAMPLES as f64).sqrt() as u32;
    let mut sum = 0.0;
    for a in 0..n {
        for b in 0..n {
            // A low-discrepancy offset per stratum (R2 sequence) decorrelates the four dimensions.
            let k = f64::from(a * n + b);
            let u = [
                (f64::from(a) + (k * 0.754_877_666).fract()) / f64::from(n),
                (k * 0.569_840_291).fract(),
                (f64::from(b) + (k * 0.362_437_95).fract()) / f64::from(n),
                (k * 0.618_033_988_7).fract(),
            ];
            let cos_p = 2.0 * u[0] - 1.0;
            let az_p = 2.0 * PI * u[1];
            let sin_p = (1.0 - cos_p * cos_p).max(0.0).sqrt();
            let p = glam::DVec3::new(sin_p * az_p.cos(), sin_p * az_p.sin(), cos_p);
            let cos_scatter = phase.sample(u[3], u[2]);
            let sin_scatter = (1.0 - cos_scatter * cos_scatter).max(0.0).sqrt();
            let az = 2.0 * PI * ((k * 0.414_213_562).fract());
            // The scattered light travels along `out` (angle acos(cos_scatter) from the light);
            // the camera that sees it looks along v = -out.
            let out = glam::DVec3::new(sin_scatter * az.cos(), sin_scatter * az.sin(), cos_scatter);
            let v = -out;
            let cos_v = v.dot(-p);
            if cos_v > 0.0 {
                sum += ss(p, v) * cos_v;
            }
        }
    }
    4.0 * sum / f64::from(n * n)
}

/// Sub-samples per axis of an input cell when averaging the phase function for the gather kernel.
const KERNEL_SUBSAMPLES: u32 = 4;
/// Sinkhorn balancing sweeps; the balance converges geometrically, far below f16 precision.
const KERNEL_BALANCE_SWEEPS: u32 = 200;
/// Most stored directions per point the gather pass stages (WGSL `MAX_POINT_DIRECTIONS`).
const MAX_POINT_DIRECTIONS: u32 = 512;
/// Most kernel weights the gather pass's uniform buffer holds (64 KiB of f32).
pub const MAX_KERNEL_WEIGHTS: u32 = 16_384;

/// The gather weights `W[theta_out][theta_in][|delta_phi|]` (offsets 0..=pi, n_phi of them) of
/// scattering_gather.wgsl on the volume grid: the phase function averaged over each input cell times the cell's solid angle, then
/// balanced (Sinkhorn) so that (a) every output direction's weights sum to 1 (a uniform radiance
/// field stays uniform) and (b) sum over outputs of W * cell_out = cell_in (every input
/// direction's energy is scattered out exactly once).
pub fn gather_kernel(phase: &PhaseFunction, settings: &ScatteringSettings) -> Vec<f32> {
    let n_theta = settings.volume[2];
    let n_full = 2 * (settings.volume[1] - 1);
    let d_theta = PI / f64::from(n_theta - 1);
    let d_phi = PI / f64::from(settings.volume[1] - 1);
    // Solid angle of a theta band's cell (over one azimuth step).
    let band = |j: u32| {
        let t = node(j, n_theta, PI);
        let (lo, hi) = ((t - 0.5 * d_theta).max(0.0), (t + 0.5 * d_theta).min(PI));
        (lo.cos() - hi.cos()) * d_phi
    };
    let m = KERNEL_SUBSAMPLES;
    let nt = n_theta as usize;
    let nf = n_full as usize;
    let mut k = vec![0.0f64; nt * nt * nf];
    for o in 0..n_theta {
        let (so, co) = node(o, n_theta, PI).sin_cos();
        for i in 0..n_theta {
            let t = node(i, n_theta, PI);
            let (lo, hi) = ((t - 0.5 * d_theta).max(0.0), (t + 0.5 * d_theta).min(PI));
            for delta in 0..n_full {
                let dphi = f64::from(delta) * d_phi;
                let (mut sum, mut weight) = (0.0, 0.0);
                for a in 0..m {
                    let theta = lo + (hi - lo) * (f64::from(a) + 0.5) / f64::from(m);
                    for b in 0..m {
                        let phi = dphi + d_phi * ((f64::from(b) + 0.5) / f64::from(m) - 0.5);
                        let cos = co * theta.cos() + so * theta.sin() * phi.cos();
                        sum += theta.sin() * phase.eval(cos);
                        weight += theta.sin();
                    }
                }
                k[(o as usize * nt + i as usize) * nf + delta as usize] = sum / weight * band(i);
            }
        }
    }
    // Balance: rows (o) sum to 1; columns satisfy sum_o band(o) A[o][i] = band(i).
    let bands: Vec<f64> = (0..n_theta).map(band).collect();
    let mut row_scale = vec![1.0; nt];
    let mut col_scale = vec![1.0; nt];
    let a = |k: &[f64], o: usize, i: usize| k[(o * nt + i) * nf..(o * nt + i + 1) * nf].iter().sum::<f64>();
    let sums: Vec<f64> = (0..nt * nt).map(|x| a(&k, x / nt, x % nt)).collect();
    for _ in 0..KERNEL_BALANCE_SWEEPS {
        for o in 0..nt {
            row_scale[o] = 1.0 / (0..nt).map(|i| sums[o * nt + i] * col_scale[i]).sum::<f64>();
        }
        for i in 0..nt {
            col_scale[i] = bands[i] / (0..nt).map(|o| bands[o] * row_scale[o] * sums[o * nt + i]).sum::<f64>();
        }
    }
    // Stored for the offsets 0..=pi only: W(delta) = W(-delta) by mirror symmetry (the cell
    // averages are symmetric; the mean of the two removes rounding).
    let np = settings.volume[1] as usize;
    let mut out = Vec::with_capacity(nt * nt * np);
    for o in 0..nt {
        for i in 0..nt {
            let w = &k[(o * nt + i) * nf..(o * nt + i + 1) * nf];
            for d in 0..np {
                let mean = 0.5 * (w[d] + w[(nf - d) % nf]);
                out.push((mean * row_scale[o] * col_scale[i]) as f32);
            }
        }
    }
    out
}

/// Texel format of the volume tables: f32 if the device filters it, else f16.
fn volume_format(device: &wgpu::Device) -> wgpu::TextureFormat {
    if device.features().contains(wgpu::Features::FLOAT32_FILTERABLE) {
        wgpu::TextureFormat::Rgba32Float
    } else {
        wgpu::TextureFormat::Rgba16Float
    }
}

/// A volume-table 3D texture usable as storage output and filtered input.
fn volume_texture(device: &wgpu::Device, label: &str, size: [u32; 3]) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: volume_format(device),
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

fn bind_group(
    device: &wgpu::Device,
    shader: &ComputeShader,
    group: u32,
    views: &[&wgpu::TextureView],
) -> wgpu::BindGroup {
    let entries: Vec<_> = views
        .iter()
        .enumerate()
        .map(|(i, v)| wgpu::BindGroupEntry { binding: i as u32, resource: wgpu::BindingResource::TextureView(v) })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(shader.name),
        layout: &shader.pipeline.get_bind_group_layout(group),
        entries: &entries,
    })
}

/// Precompute progress: a stage name and the fraction of all work done.
pub type Progress<'a> = &'a mut dyn FnMut(&str, f32);

/// Computes the scattering LUTs on the GPU (see the module doc). `timer` gets every pass; pass a
/// [`Timer::wall`] to time stages on any device.
pub fn compute(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    settings: &ScatteringSettings,
    timer: &mut Timer,
    progress: Progress<'_>,
) -> Result<ScatteringLut> {
    settings.validate(&device.limits())?;
    let [vs, vp, vv, vr] = settings.volume;
    let [ss, sp, sv] = settings.surface;
    let volume_size = [vs, vp, vv * vr];
    let surface_size = [ss, sp, sv * settings.levels];

    // Orders are summed through dozens of passes: f16 tables lose a few parts in ten thousand at
    // every store, which compounds into percents of energy for thick particles. So the volume
    // tables are f32 where the adapter can filter them (FLOAT32_FILTERABLE), f16 otherwise.
    let format = volume_format(device);
    let defines =
        [("VOLUME_FORMAT", if format == wgpu::TextureFormat::Rgba32Float { "rgba32float" } else { "rgba16float" })];
    let single_pass = ComputeShader::with_defines(device, "scattering_single", &defines);
    let gather_pass = ComputeShader::with_defines(device, "scattering_gather", &defines);
    let integrate_pass = ComputeShader::with_defines(device, "scattering_integrate", &defines);
    let surface_pass = ComputeShader::with_defines(device, "scattering_surface", &defines);

    let params_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cumulus.scattering.params"),
        size: size_of::<ScatteringParams>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("cumulus.scattering.sampler"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let group0 = |shader: &ComputeShader| {
        let entries: Vec<_> = shader
            .group0_bindings()
            .iter()
            .map(|&binding| wgpu::BindGroupEntry {
                binding,
                resource: match binding {
                    0 => params_buffer.as_entire_binding(),
                    _ => wgpu::BindingResource::Sampler(&sampler),
                },
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(shader.name),
            layout: &shader.pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    };
    let (g_single, g_gather, g_integrate, g_surface) =
        (group0(&single_pass), group0(&gather_pass), group0(&integrate_pass), group0(&surface_pass));

    // Volume tables: L (previous order's radiance; first the single scattering), J_n, and two
    // accumulators of J, ping-ponged.
    let (l_tex, l_view) = volume_texture(device, "cumulus.scattering.radiance", volume_size);
    let (l_next_tex, l_next_view) = volume_texture(device, "cumulus.scattering.radiance_next", volume_size);
    let (_j_tex, j_view) = volume_texture(device, "cumulus.scattering.source", volume_size);
    let (_acc_a, acc_a_view) = volume_texture(device, "cumulus.scattering.accumulated_a", volume_size);
    let (_acc_b, acc_b_view) = volume_texture(device, "cumulus.scattering.accumulated_b", volume_size);
    let (surface_tex, surface_view) = volume_texture(device, "cumulus.scattering.surface_parts", surface_size);

    // Orders >= 2 are solved for the delta-truncated particle (see scattering_common.wgsl).
    let (ms_phase, truncated) = settings.phase.delta_truncated();
    let mut kernel = gather_kernel(&ms_phase, settings);
    kernel.resize(MAX_KERNEL_WEIGHTS as usize, 0.0);
    let kernel_buffer = wgpu::util::DeviceExt::create_buffer_init(
        device,
        &wgpu::util::BufferInitDescriptor {
            label: Some("cumulus.scattering.gather_kernel"),
            contents: bytemuck::cast_slice(&kernel),
            usage: wgpu::BufferUsages::UNIFORM,
        },
    );
    let workgroups = |size: [u32; 3]| [size[0].div_ceil(4), size[1].div_ceil(4), size[2].div_ceil(4)];
    let single_out = bind_group(device, &single_pass, 1, &[&l_view]);
    // Gather reads L and writes J_n and the accumulator; the two directions of the ping-pong.
    let gather_io = [[&acc_a_view, &acc_b_view], [&acc_b_view, &acc_a_view]].map(|[acc_in, acc_out]| {
        let views = [&l_view, acc_in, &j_view, acc_out];
        let mut entries: Vec<_> = views
            .iter()
            .enumerate()
            .map(|(i, v)| wgpu::BindGroupEntry { binding: i as u32, resource: wgpu::BindingResource::TextureView(v) })
            .collect();
        entries.push(wgpu::BindGroupEntry { binding: 4, resource: kernel_buffer.as_entire_binding() });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scattering_gather"),
            layout: &gather_pass.pipeline.get_bind_group_layout(1),
            entries: &entries,
        })
    });
    let integrate_io = bind_group(device, &integrate_pass, 1, &[&j_view, &l_next_view]);
    // Indexed by the ping-pong parity after the last gather: a gather at parity 0 writes
    // accumulator b and flips the parity to 1, one at parity 1 writes a and flips it to 0.
    let surface_io = [
        bind_group(device, &surface_pass, 1, &[&acc_a_view, &j_view, &surface_view]),
        bind_group(device, &surface_pass, 1, &[&acc_b_view, &j_view, &surface_view]),
    ];

    let batches = settings.levels.div_ceil(4);
    let mut reports = Vec::new();
    for batch in 0..batches {
        let first = batch * 4;
        let tau: [f32; 4] = std::array::from_fn(|c| settings.tau((first + c as u32).min(settings.levels - 1)));
        let active = (settings.levels - first).min(4) as usize;
        let tau_ms = tau.map(|t| t * (1.0 - truncated) as f32);
        let mut p = ScatteringParams {
            volume_size: settings.volume,
            surface_size: [ss, sp, sv, settings.levels],
            tau,
            tau_ms,
            phase: ms_phase.gpu_params(),
            first_level: first,
            steps: settings.steps,
            order: 1,
            _pad: 0,
        };
        queue.write_buffer(&params_buffer, 0, bytemuck::bytes_of(&p));
        let mut encoder = device.create_command_encoder(&Default::default());
        single_pass.dispatch(&mut encoder, timer, &[&g_single, &single_out], workgroups(volume_size));
        queue.submit([encoder.finish()]);

        // Scattered energy of the truncated, non-absorbing particle: everything not transmitted.
        let scattered: Vec<f64> = tau_ms.iter().map(|&t| 1.0 - transmitted_fraction(f64::from(t))).collect();
        let mut orders = 1;
        let mut converged = [false; 4];
        let mut previous_flux = [f64::INFINITY; 4];
        let mut acc_parity = 0usize;
        for order in 2..=settings.max_orders {
            p.order = order;
            queue.write_buffer(&params_buffer, 0, bytemuck::bytes_of(&p));
            let mut encoder = device.create_command_encoder(&Default::default());
            // One workgroup per point (theta_s, r).
            gather_pass.dispatch(&mut encoder, timer, &[&g_gather, &gather_io[acc_parity]], [vs, vr, 1]);
            integrate_pass.dispatch(&mut encoder, timer, &[&g_integrate, &integrate_io], workgroups(volume_size));
            // L_n becomes the next gather's input.
            encoder.copy_texture_to_texture(
                l_next_tex.as_image_copy(),
                l_tex.as_image_copy(),
                wgpu::Extent3d { width: volume_size[0], height: volume_size[1], depth_or_array_layers: volume_size[2] },
            );
            queue.submit([encoder.finish()]);
            acc_parity ^= 1;
            orders = order;
            // Energy this order sends out through the surface (the outermost shell of L_n), and
            // what all later orders would add if each kept the ratio q of this one to the last:
            // flux q / (1 - q). The series has converged when that is below `tolerance` of the
            // scattered energy: a bare "this order is small" test is fooled by slowly decaying
            // series (thick particles), whose many small orders add up to a lot.
            let shell = read_shell(device, queue, &l_next_tex, settings)?;
            for c in 0..active {
                let flux =
                    surface_flux([vs, vp, vv], PI, |i, k, j| f64::from(shell[((j * vp + k) * vs + i) as usize][c]))
                        / PI;
                // The ratio needs two orders; until then nothing has converged.
                let q = if previous_flux[c].is_finite() { (flux / previous_flux[c]).min(1.0) } else { 1.0 };
                let remaining = if q < 1.0 { flux * q / (1.0 - q) } else { f64::INFINITY };
                // Orders below f16 resolution make q meaningless noise; they have converged too.
                let negligible = flux < NEGLIGIBLE_ORDER * f64::from(settings.tolerance) * scattered[c];
                converged[c] = negligible || remaining < f64::from(settings.tolerance) * scattered[c];
                previous_flux[c] = flux;
            }
            progress("scattering", (batch as f32 + order as f32 / settings.max_orders as f32) / batches as f32);
            if converged[..active].iter().all(|&c| c) {
                break;
            }
        }

        // Surface LUT of this batch: single scattering, orders >= 2 and the last order's shape.
        let mut encoder = device.create_command_encoder(&Default::default());
        surface_pass.dispatch(&mut encoder, timer, &[&g_surface, &surface_io[acc_parity]], workgroups([ss, sp, sv]));
        queue.submit([encoder.finish()]);
        for c in 0..active {
            reports.push(LevelReport {
                tau: tau[c],
                orders,
                converged: converged[c],
                single: 0.0,
                multiple: 0.0,
                tail: 0.0,
                transmitted: transmitted_fraction(f64::from(tau_ms[c])),
            });
        }
    }

    // Energy balance per level from the surface parts, then the tail that closes it.
    let parts = read_volume(device, queue, &surface_tex, 0..surface_size[2])?;
    let n = [ss, sp, sv];
    let index = |level: u32, i: u32, k: u32, j: u32| (((j + sv * level) * sp + k) * ss + i) as usize;
    let mut data = vec![[0f32; 2]; parts.len()];
    for (level, report) in reports.iter_mut().enumerate() {
        let level = level as u32;
        let tau = f64::from(report.tau);
        // The balance of the problem solved, the truncated particle: its single scattering is the
        // stored one (true tau, TMS attenuation) scaled to tau_ms, with the smooth phase function.
        report.single = single_scattering_flux(&ms_phase, |p, v| {
            (1.0 - truncated) * interpolate(settings, &parts, &settings.surface_coords(tau, p, v, glam::DVec3::Z))[0]
        });
        let flux =
            |channel: usize| surface_flux(n, 0.5 * PI, |i, k, j| f64::from(parts[index(level, i, k, j)][channel])) / PI;
        report.multiple = flux(1);
        let last = flux(2);
        let scale = if report.converged || last <= 0.0 {
            0.0
        } else {
            ((1.0 - report.transmitted - report.single - report.multiple) / last).max(0.0)
        };
        report.tail = scale * last;
        for i in 0..ss {
            for k in 0..sp {
                for j in 0..sv {
                    let t = parts[index(level, i, k, j)];
                    data[index(level, i, k, j)] = [t[0], t[1] + scale as f32 * t[2]];
                }
            }
        }
    }
    progress("scattering", 1.0);

    Ok(ScatteringLut::from_data(device, queue, *settings, data, reports))
}

impl ScatteringLut {
    /// The runtime table from its texels (computed, or read from a cache file), which are kept
    /// rounded to f16 so that [`ScatteringLut::lookup`] reads what the shaders read.
    pub fn from_data(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: ScatteringSettings,
        data: Vec<[f32; 2]>,
        levels: Vec<LevelReport>,
    ) -> Self {
        let data: Vec<[f32; 2]> = data.iter().map(|t| t.map(|v| half::f16::from_f32(v).to_f32())).collect();
        let [ss, sp, sv] = settings.surface;
        let size = [ss, sp, sv * settings.levels];
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("cumulus.scattering.lut"),
            size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::Rg16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        upload_rg16f(queue, &texture, &data, size);
        let view = texture.create_view(&Default::default());
        Self { settings, texture, view, data, levels }
    }
}

/// Uploads (R, G) f32 pairs into an `Rg16Float` texture.
fn upload_rg16f(queue: &wgpu::Queue, texture: &wgpu::Texture, data: &[[f32; 2]], size: [u32; 3]) {
    let halves: Vec<u16> = data.iter().flatten().map(|&v| half::f16::from_f32(v).to_bits()).collect();
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(&halves),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(size[0] * 4), rows_per_image: Some(size[1]) },
        wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
    );
}

/// Depth slices of a volume table (either format) as f32 texels.
fn read_volume(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    slices: std::ops::Range<u32>,
) -> Result<Vec<[f32; 4]>> {
    let bytes = crate::gpu::readback::read_texture_slices(device, queue, texture, slices)?;
    Ok(match texture.format() {
        wgpu::TextureFormat::Rgba32Float => bytemuck::pod_collect_to_vec(&bytes),
        _ => crate::gpu::readback::rgba16f_texels(&bytes),
    })
}

/// The outermost radius block (r = 1) of a volume table, as (theta_s, phi, theta_v) texels.
fn read_shell(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    s: &ScatteringSettings,
) -> Result<Vec<[f32; 4]>> {
    let [_, _, vv, vr] = s.volume;
    read_volume(device, queue, texture, vv * (vr - 1)..vv * vr)
}

/// Where a (point, view, light) configuration falls in the surface LUT: fractional node
/// coordinates (theta_s, phi, theta_v, level) and the thin-particle scale factors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceCoords {
    pub nodes: [f64; 4],
    /// Below the thinnest level, single scattering scales with tau and orders >= 2 with tau^2.
    pub thin_scale: [f64; 2],
}

impl ScatteringSettings {
    /// Where `p` on the unit sphere, seen along `v` (into it), lit by light travelling along
    /// `light`, falls in the surface LUT of a particle of optical radius `tau`.
    pub fn surface_coords(&self, tau: f64, p: glam::DVec3, v: glam::DVec3, light: glam::DVec3) -> SurfaceCoords {
        let p_hat = p.normalize();
        let z = -p_hat;
        let mut t = light - light.dot(z) * z;
        if t.length_squared() < 1e-12 {
            // On the light axis every azimuth is equivalent (WGSL `local_frame` does the same).
            t = glam::DVec3::X - z.x * z;
        }
        let x = t.normalize();
        let y = z.cross(x);
        let theta_s = p_hat.dot(light).clamp(-1.0, 1.0).acos();
        let theta_v = v.dot(z).clamp(-1.0, 1.0).acos().min(0.5 * PI);
        let phi = v.dot(y).atan2(v.dot(x)).abs();
        let [ns, np, nv] = self.surface;
        let ratio = (tau / f64::from(self.tau_min)).min(1.0);
        SurfaceCoords {
            nodes: [
                theta_s / PI * f64::from(ns - 1),
                phi / PI * f64::from(np - 1),
                theta_v / (0.5 * PI) * f64::from(nv - 1),
                (tau / f64::from(self.tau_min)).log2().clamp(0.0, f64::from(self.levels - 1)),
            ],
            thin_scale: [ratio, ratio * ratio],
        }
    }
}

impl ScatteringLut {
    /// (single scattering without the phase, orders >= 2) leaving the particle toward a camera
    /// that looks at `p` along `v`, per unit irradiance of light travelling along `light`, read
    /// from the table as the shaders read it (linear in every coordinate).
    pub fn lookup(&self, tau: f64, p: glam::DVec3, v: glam::DVec3, light: glam::DVec3) -> [f64; 2] {
        let c = self.settings.surface_coords(tau, p, v, light);
        let [single, multiple] = interpolate(&self.settings, &self.data, &c);
        [single * c.thin_scale[0], multiple * c.thin_scale[1]]
    }

    /// GPU memory of the runtime table, bytes (Rg16Float).
    pub fn bytes(&self) -> u64 {
        self.data.len() as u64 * 4
    }
}

/// Interpolation of a surface table (`[f32; N]` texels, x fastest) at fractional node
/// coordinates, as the shaders read it: trilinear within each level of the stencil around the
/// optical radius (what the texture units do), then across the levels by [`mix_levels`].
fn interpolate<const N: usize>(settings: &ScatteringSettings, data: &[[f32; N]], c: &SurfaceCoords) -> [f64; N] {
    let [ns, np, nv] = settings.surface;
    let dims = [ns, np, nv];
    let base: [u32; 3] = std::array::from_fn(|a| (c.nodes[a].floor() as u32).min(dims[a].saturating_sub(2)));
    let frac: [f64; 3] = std::array::from_fn(|a| if dims[a] < 2 { 0.0 } else { c.nodes[a] - f64::from(base[a]) });
    let (first, count) = level_stencil(c.nodes[3], settings.levels);
    let mut levels = [[0.0; N]; 4];
    for (l, out) in levels.iter_mut().take(count as usize).enumerate() {
        let level = first + l as u32;
        for corner in 0..8u32 {
            let mut w = 1.0;
            let mut idx = [0u32; 3];
            for a in 0..3 {
                let bit = (corner >> a) & 1;
                idx[a] = (base[a] + bit).min(dims[a] - 1);
                w *= if bit == 1 { frac[a] } else { 1.0 - frac[a] };
            }
            if w == 0.0 {
                continue;
            }
            let t = data[(((idx[2] + nv * level) * np + idx[1]) * ns + idx[0]) as usize];
            for ch in 0..N {
                out[ch] += w * f64::from(t[ch]);
            }
        }
    }
    std::array::from_fn(|ch| {
        let values: Vec<f64> = levels[..count as usize].iter().map(|v| v[ch]).collect();
        mix_levels(&values, first, c.nodes[3])
    })
}

/// Levels read to interpolate at fractional level `x` (in [0, levels - 1]): (first, count), the
/// four around the interval of `x` (shifted inward at the ends), or all when there are fewer.
pub fn level_stencil(x: f64, levels: u32) -> (u32, u32) {
    let count = levels.min(4);
    let k = (x.max(0.0).floor() as u32).min(levels.saturating_sub(2));
    (k.saturating_sub(1).min(levels - count), count)
}

/// Interpolation across the levels (a factor 2 apart in optical radius) of `values`, the levels
/// `first..` of [`level_stencil`], at fractional level `x`: the cubic through the four in log
/// value over log tau, which is exact for power laws of tau (thin particles: single scattering
/// grows like tau, orders >= 2 like tau^2, where linear interpolation is 6% and 25% too bright
/// midway) and follows the bending of thick particles' curves. Where a value of the stencil is
/// not positive (f16 underflow in deep shadow), geometric between the two neighbouring levels,
/// or linear where one of those is not positive either. Twin of WGSL `scattering_mix_levels`.
pub fn mix_levels(values: &[f64], first: u32, x: f64) -> f64 {
    let n = values.len();
    if n < 2 {
        return values.first().copied().unwrap_or(0.0);
    }
    let t = x - f64::from(first);
    let k = (t.max(0.0).floor() as usize).min(n - 2);
    let (a, b, f) = (values[k], values[k + 1], t - k as f64);
    if !(a > 0.0 && b > 0.0) {
        return a + (b - a) * f;
    }
    if values.iter().any(|&v| v <= 0.0) {
        return a.powf(1.0 - f) * b.powf(f);
    }
    let mut log = 0.0;
    for (i, v) in values.iter().enumerate() {
        let mut w = 1.0;
        for j in 0..n {
            if j != i {
                w *= (t - j as f64) / (i as f64 - j as f64);
            }
        }
        log += w * v.ln();
    }
    log.exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_stencil_holds_four_levels_around_the_interval() {
        assert_eq!(level_stencil(0.0, 12), (0, 4));
        assert_eq!(level_stencil(0.7, 12), (0, 4));
        assert_eq!(level_stencil(1.5, 12), (0, 4));
        assert_eq!(level_stencil(2.5, 12), (1, 4));
        assert_eq!(level_stencil(10.2, 12), (8, 4));
        assert_eq!(level_stencil(11.0, 12), (8, 4));
        assert_eq!(level_stencil(1.0, 3), (0, 3));
        assert_eq!(level_stencil(0.0, 1), (0, 1));
    }

    #[test]
    fn mix_levels_is_exact_for_power_laws_and_at_the_levels() {
        for power in [0.0, 1.0, 2.0, -0.7] {
            // Level l has tau = 2^l.
            let values: Vec<f64> = (3..7).map(|l| 2f64.powi(l).powf(power) * 0.3).collect();
            for x in [3.0, 3.25, 4.5, 5.9, 6.0] {
                let want = 2f64.powf(x).powf(power) * 0.3;
                let got = mix_levels(&values, 3, x);
                assert!((got - want).abs() < 1e-12 * want, "power {power} x {x}: {got} vs {want}");
            }
        }
        let bent = [0.5, 0.9, 0.2, 0.01];
        for (l, v) in bent.iter().enumerate() {
            assert!((mix_levels(&bent, 0, l as f64) - v).abs() < 1e-12);
        }
    }

    #[test]
    fn mix_levels_falls_back_where_values_are_not_positive() {
        // An outer level underflowed: geometric between the neighbours.
        assert!((mix_levels(&[0.0, 1e-2, 1e-4, 1e-6], 0, 1.5) - 1e-3).abs() < 1e-15);
        // A neighbour underflowed: linear.
        assert!((mix_levels(&[1e-2, 1e-4, 0.0, 0.0], 0, 1.5) - 0.5e-4).abs() < 1e-15);
        assert_eq!(mix_levels(&[0.25], 0, 0.0), 0.25);
        assert!((mix_levels(&[1.0, 4.0], 0, 0.5) - 2.0).abs() < 1e-12);
    }
}

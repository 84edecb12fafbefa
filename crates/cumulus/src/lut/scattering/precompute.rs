//! The GPU precompute of the scattering tables: single scattering, then orders gathered and
//! integrated through 4D volume tables until the series converges, and the runtime texture.

use super::*;
use crate::Result;
use crate::gpu::{ComputeShader, Timer};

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

/// Group `group` of `shader`: `views` at bindings 0, 1, ...
fn bind_group(
    device: &wgpu::Device,
    shader: &ComputeShader,
    group: u32,
    views: &[&wgpu::TextureView],
) -> wgpu::BindGroup {
    let resources: Vec<_> =
        views.iter().enumerate().map(|(i, v)| (i as u32, wgpu::BindingResource::TextureView(v))).collect();
    shader.bind_group(device, group, &resources)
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
        shader.bind_group0(
            device,
            &[(0, params_buffer.as_entire_binding()), (1, wgpu::BindingResource::Sampler(&sampler))],
        )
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
        use wgpu::BindingResource::TextureView;
        gather_pass.bind_group(
            device,
            1,
            &[
                (0, TextureView(&l_view)),
                (1, TextureView(acc_in)),
                (2, TextureView(&j_view)),
                (3, TextureView(acc_out)),
                (4, kernel_buffer.as_entire_binding()),
            ],
        )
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

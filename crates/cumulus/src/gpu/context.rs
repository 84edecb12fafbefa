//! Adapter choice and device creation, headless.
//!
//! The adapter is the best available one (discrete > integrated > virtual > software), unless
//! `WGPU_BACKEND` (e.g. `vulkan`, `metal`, `dx12`, `gl`) restricts the backends or
//! `WGPU_ADAPTER_NAME` (a case-insensitive substring) names one. The device gets only the
//! features the renderer uses; optional ones are requested when present and their absence only
//! disables what needs them: timestamp queries (per-pass timing) and 32-bit float filtering (f32
//! volume tables in the scattering precompute, else f16).

use crate::{Error, Result};

/// Features the renderer uses when the adapter has them; none is required (WebGPU core suffices).
const OPTIONAL_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::FLOAT32_FILTERABLE);

/// How the adapter was selected, for `cumulus info` and error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdapterChoice {
    /// `WGPU_ADAPTER_NAME` matched this adapter.
    ByName,
    /// The highest-ranked device type among the enumerated adapters.
    BestType,
}

/// A device and queue with the facts about them that the passes and the CLI need.
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub choice: AdapterChoice,
}

/// Hint printed whenever no adapter is found.
const NO_ADAPTER_HELP: &str = "on a machine without a GPU, install Mesa's software Vulkan driver \
(Debian/Ubuntu: `apt-get install mesa-vulkan-drivers libvulkan1`); to force a backend set \
WGPU_BACKEND (vulkan, metal, dx12, gl)";

fn type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

impl GpuContext {
    /// Picks an adapter as described in the module doc and opens a device on it.
    pub fn new() -> Result<Self> {
        pollster::block_on(Self::new_async())
    }

    pub async fn new_async() -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::from_instance(&instance, None).await
    }

    /// As [`GpuContext::new`], on `instance`, among the adapters that can present to
    /// `compatible_surface` when one is given (for a window).
    pub async fn from_instance(
        instance: &wgpu::Instance,
        compatible_surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self> {
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let mut adapters = instance.enumerate_adapters(backends).await;
        if let Some(surface) = compatible_surface {
            adapters.retain(|a| a.is_surface_supported(surface));
            if adapters.is_empty() {
                return Err(Error::NoAdapter(format!(
                    "no GPU adapter for backends {backends:?} can present to this window; {NO_ADAPTER_HELP}"
                )));
            }
        }
        if adapters.is_empty() {
            return Err(Error::NoAdapter(format!("no GPU adapter found for backends {backends:?}; {NO_ADAPTER_HELP}")));
        }
        let (adapter, choice) = match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(wanted) => {
                let wanted_lc = wanted.to_lowercase();
                let names: Vec<String> = adapters
                    .iter()
                    .map(|a| {
                        let i = a.get_info();
                        format!("{} ({:?})", i.name, i.backend)
                    })
                    .collect();
                let found = adapters.into_iter().find(|a| a.get_info().name.to_lowercase().contains(&wanted_lc));
                match found {
                    Some(a) => (a, AdapterChoice::ByName),
                    None => {
                        return Err(Error::NoAdapter(format!(
                            "WGPU_ADAPTER_NAME={wanted:?} matches no adapter; available: {}",
                            names.join(", ")
                        )));
                    }
                }
            }
            Err(_) => {
                let best = adapters
                    .into_iter()
                    .min_by_key(|a| {
                        let i = a.get_info();
                        // Prefer the native modern APIs over GL when the type ties.
                        (type_rank(i.device_type), i.backend == wgpu::Backend::Gl)
                    })
                    .expect("adapters is not empty");
                (best, AdapterChoice::BestType)
            }
        };
        let info = adapter.get_info();
        let features = adapter.features() & OPTIONAL_FEATURES;
        // The default (WebGPU) limits, raised only where the adapter allows and the renderer
        // benefits: large images need big 2D textures.
        let adapter_limits = adapter.limits();
        let limits = wgpu::Limits {
            max_texture_dimension_2d: adapter_limits.max_texture_dimension_2d,
            max_buffer_size: adapter_limits.max_buffer_size,
            max_storage_buffer_binding_size: adapter_limits.max_storage_buffer_binding_size,
            ..wgpu::Limits::default().using_resolution(adapter_limits.clone())
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("cumulus.device"),
                required_features: features,
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| Error::RequestDevice { adapter: info.name.clone(), message: e.to_string() })?;
        Ok(Self { adapter, device, queue, info, choice })
    }

    /// Whether pass timing with timestamp queries is available on this device.
    pub fn has_timestamps(&self) -> bool {
        self.device.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Checks an image size against the device's 2D texture limit.
    pub fn check_image_size(&self, width: u32, height: u32) -> Result<()> {
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::InvalidParam {
                name: "image size".into(),
                value: format!("{width}x{height}"),
                allowed: format!("1..={max} pixels per side on {} (its max_texture_dimension_2d)", self.info.name),
            });
        }
        Ok(())
    }
}

//! A headless wgpu device. The adapter comes from `WGPU_BACKEND` (default: the primary native
//! APIs, Vulkan/Metal/DX12; GL is left out because it lacks what the solver needs) and
//! `WGPU_ADAPTER_NAME` (a case-insensitive part of the adapter's name); otherwise the
//! high-performance adapter. Mesa's lavapipe appears as a `Cpu` adapter named `llvmpipe`.

use crate::error::{Error, Result};
pub use crate::solver::AdapterInfo;

/// Storage buffers the solver binds in one stage: the most any one family binds.
pub use super::shaders::STORAGE_BUFFERS;

/// Device, queue and what the adapter can hold.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: AdapterInfo,
    pub limits: wgpu::Limits,
    pub timestamps: bool,
    /// The subgroup size where the device has subgroup operations and one fixed size (the
    /// tiled walks need both), else `None`.
    pub subgroup_size: Option<u32>,
    /// Whether the adapter is a software rasterizer on the CPU (lavapipe, SwiftShader, WARP),
    /// which runs a subgroup as one SIMD vector and loads lane by lane.
    pub software: bool,
}

/// Without a session's runtime folder there is no display to reach, and Mesa's implicit
/// device-selection layer, which orders the Vulkan devices by the display's default, prints
/// "error: XDG_RUNTIME_DIR is invalid or not set" twice while enumerating them although nothing
/// failed. A headless run chooses its adapter itself, so the layer is switched off
/// (`NODEVICE_SELECT=1`, its manifest's own switch) for this process, unless the user set that
/// switch or picks a device through the layer (`MESA_VK_DEVICE_SELECT`).
fn headless_device_select() {
    let runtime_dir =
        std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    let chosen = ["NODEVICE_SELECT", "MESA_VK_DEVICE_SELECT"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    if !runtime_dir && !chosen {
        // Before the instance exists: nothing else reads the environment concurrently here.
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

impl GpuContext {
    /// Opens the adapter chosen by the environment, or the default one. `Ok(None)` when the
    /// machine has no usable adapter.
    pub fn new() -> Result<Option<GpuContext>> {
        headless_device_select();
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(wanted) if !wanted.is_empty() => {
                let wanted_lower = wanted.to_lowercase();
                let adapters = pollster::block_on(instance.enumerate_adapters(backends));
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                match adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&wanted_lower))
                {
                    Some(a) => a,
                    None => {
                        return Err(Error::Unsupported(format!(
                            "WGPU_ADAPTER_NAME={wanted} matches no adapter; found: {}",
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        )))
                    }
                }
            }
            _ => match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                ..Default::default()
            })) {
                Ok(a) => a,
                Err(_) => return Ok(None),
            },
        };
        let raw = adapter.get_info();
        let info = AdapterInfo {
            name: raw.name.clone(),
            backend: format!("{:?}", raw.backend),
            device_type: format!("{:?}", raw.device_type),
            driver: raw.driver_info.clone(),
        };
        let available = adapter.limits();
        if available.max_storage_buffers_per_shader_stage < STORAGE_BUFFERS {
            return Err(Error::Unsupported(format!(
                "adapter {info} binds {} storage buffers per shader stage; the solver needs {STORAGE_BUFFERS}",
                available.max_storage_buffers_per_shader_stage
            )));
        }
        let limits = wgpu::Limits {
            max_storage_buffers_per_shader_stage: STORAGE_BUFFERS,
            max_storage_buffer_binding_size: available.max_storage_buffer_binding_size,
            max_buffer_size: available.max_buffer_size,
            max_compute_workgroups_per_dimension: available.max_compute_workgroups_per_dimension,
            ..wgpu::Limits::default()
        };
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let subgroups = adapter.features().contains(wgpu::Features::SUBGROUP);
        let subgroup_size = (subgroups
            && raw.subgroup_min_size == raw.subgroup_max_size
            && (4..=32).contains(&raw.subgroup_min_size))
        .then_some(raw.subgroup_min_size);
        let mut features = wgpu::Features::empty();
        if timestamps {
            features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        if subgroup_size.is_some() {
            features |= wgpu::Features::SUBGROUP;
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("wgsph"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| Error::Unsupported(format!("adapter {info} refused a device: {e}")))?;
        Ok(Some(GpuContext {
            device,
            queue,
            info,
            limits,
            timestamps,
            subgroup_size,
            software: raw.device_type == wgpu::DeviceType::Cpu,
        }))
    }

    /// The largest storage binding (bytes).
    pub fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }
}

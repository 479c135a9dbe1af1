//! A headless wgpu device. The API comes from `WGPU_BACKEND` (default: the primary native
//! APIs, Vulkan/Metal/DX12; GL is left out because it lacks what the solver needs), the
//! adapter from the first of these that is set (`choose`): `WGSPH_ADAPTER` (what `--adapter`
//! sets: an index in wgsph's list or a part of a name), `WGPU_ADAPTER_NAME` (a part of a
//! name), a scheduler's GPU variables (`CUDA_VISIBLE_DEVICES`, `SLURM_STEP_GPUS`,
//! `SLURM_JOB_GPUS`, `ROCR_VISIBLE_DEVICES`, `GPU_DEVICE_ORDINAL`: their first entry as an
//! index among the hardware adapters, so array tasks sharing a node use different GPUs);
//! otherwise the high-performance adapter. Mesa's lavapipe appears as a `Cpu` adapter named
//! `llvmpipe`.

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
    /// What chose the adapter ("--adapter 1", "CUDA_VISIBLE_DEVICES=2"), when not the default.
    pub chosen_by: Option<String>,
}

/// The variables a scheduler names a task's GPUs by, in the order they are asked.
pub const SCHEDULER_VARIABLES: [&str; 5] = [
    "CUDA_VISIBLE_DEVICES",
    "SLURM_STEP_GPUS",
    "SLURM_JOB_GPUS",
    "ROCR_VISIBLE_DEVICES",
    "GPU_DEVICE_ORDINAL",
];

/// The adapters wgsph sees, one per line as errors list them: index, name, API, type.
fn listing(adapters: &[wgpu::Adapter]) -> String {
    if adapters.is_empty() {
        return "none".into();
    }
    adapters
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let i = a.get_info();
            format!("{k}: {} ({:?}, {:?})", i.name, i.backend, i.device_type)
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The first adapter whose name holds `wanted` (any case), and `by`, the choice as the run
/// names it; or an error that lists the adapters.
fn by_name(
    adapters: Vec<wgpu::Adapter>,
    wanted: &str,
    by: String,
) -> Result<(wgpu::Adapter, String)> {
    let lower = wanted.to_lowercase();
    let list = listing(&adapters);
    match adapters
        .into_iter()
        .find(|a| a.get_info().name.to_lowercase().contains(&lower))
    {
        Some(a) => Ok((a, by)),
        None => Err(Error::Unsupported(format!(
            "{by} matches no adapter's name; the adapters are: {list}"
        ))),
    }
}

/// The adapter the environment asks for, and what asked (see the module's doc), or `None`
/// for the default pick. A scheduler's entry that is no index (a GPU UUID) is passed over.
fn choose(adapters: Vec<wgpu::Adapter>) -> Result<Option<(wgpu::Adapter, String)>> {
    let var = |name: &str| std::env::var(name).ok().filter(|v| !v.trim().is_empty());
    if let Some(wanted) = var("WGSPH_ADAPTER") {
        let wanted = wanted.trim().to_string();
        let list = listing(&adapters);
        if let Ok(k) = wanted.parse::<usize>() {
            let n = adapters.len();
            return match adapters.into_iter().nth(k) {
                Some(a) => Ok(Some((a, format!("--adapter {k}")))),
                None => Err(Error::Unsupported(format!(
                    "--adapter {k}: wgsph sees {n} adapter{}, numbered from 0 ({list}); pass one of those indices or a part of a name",
                    if n == 1 { "" } else { "s" }
                ))),
            };
        }
        return by_name(adapters, &wanted, format!("--adapter {wanted}")).map(Some);
    }
    if let Some(wanted) = var("WGPU_ADAPTER_NAME") {
        return by_name(adapters, &wanted, format!("WGPU_ADAPTER_NAME={wanted}")).map(Some);
    }
    for name in SCHEDULER_VARIABLES {
        let Some(value) = var(name) else { continue };
        let first = value.split(',').next().unwrap_or("").trim();
        let Ok(k) = first.parse::<usize>() else {
            continue;
        };
        // Indices count the hardware adapters when there are any (a software one such as
        // lavapipe may be listed among them), else every adapter.
        let hardware = adapters
            .iter()
            .any(|a| a.get_info().device_type != wgpu::DeviceType::Cpu);
        let list = listing(&adapters);
        let mut pool: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(|a| !hardware || a.get_info().device_type != wgpu::DeviceType::Cpu)
            .collect();
        let n = pool.len();
        if k >= n {
            return Err(Error::Unsupported(format!(
                "{name}={value} names GPU {k}, but wgsph sees {n} {}adapter{} ({list}); pass --adapter N|NAME to choose one",
                if hardware { "hardware " } else { "" },
                if n == 1 { "" } else { "s" }
            )));
        }
        return Ok(Some((pool.swap_remove(k), format!("{name}={value}"))));
    }
    Ok(None)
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
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let (adapter, chosen_by) = match choose(adapters)? {
            Some((a, by)) => (a, Some(by)),
            None => {
                match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    ..Default::default()
                })) {
                    Ok(a) => (a, None),
                    Err(_) => return Ok(None),
                }
            }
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
            chosen_by,
        }))
    }

    /// The largest storage binding (bytes).
    pub fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }
}

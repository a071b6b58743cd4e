//! Opening the device: the adapter wgpu finds (hardware before software), its full limits,
//! and error callbacks that turn what wgpu would panic on into typed errors.

use super::{GpuEvaluator, Precision};
use crate::error::{GnomonError, GpuError, Result};
use std::sync::{Arc, Mutex};

/// How to set up the evaluator.
#[derive(Clone, Debug)]
pub struct GpuOptions {
    /// Invocations per workgroup, a power of two in 32..=128 (default 64, chosen by measurement:
    /// see docs/gpu.md).
    pub workgroup_size: u32,
    /// Upper bound on one chunk's largest buffer (bytes, default 32 MiB: small enough that
    /// reading back one chunk overlaps computing the next); the adapter's limits cap it too.
    /// Tests lower it to force many chunks.
    pub max_chunk_bytes: u64,
    /// The float the kernels compute in (f64 needs an adapter with `SHADER_F64`).
    pub precision: Precision,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            workgroup_size: 64,
            max_chunk_bytes: 32 << 20,
            precision: Precision::F32,
        }
    }
}

/// What the evaluator runs on.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    /// Adapter name.
    pub name: String,
    /// wgpu backend (Vulkan, Gl, Metal, Dx12).
    pub backend: String,
    /// Discrete, integrated, virtual GPU or CPU.
    pub device_type: String,
    /// A software rasterizer (lavapipe, llvmpipe, WARP, SwiftShader).
    pub software: bool,
    /// Driver name and version.
    pub driver: String,
    /// Largest storage binding (bytes).
    pub max_storage_binding: u64,
    /// Workgroups per dispatch dimension.
    pub max_workgroups_per_dim: u32,
    /// Whether kernel times can be measured.
    pub timestamps: bool,
    /// Whether the adapter runs f64 shaders (`SHADER_F64`: the `gpu64` backend).
    pub f64: bool,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({}, {}{})",
            self.name,
            self.backend,
            if self.software {
                "software"
            } else {
                "hardware"
            },
            if self.driver.is_empty() {
                String::new()
            } else {
                format!(", {}", self.driver)
            }
        )
    }
}

const HINT: &str = "install a Vulkan driver (for a software one: apt-get install \
    mesa-vulkan-drivers libvulkan1, then WGPU_BACKEND=vulkan), or use --backend cpu";

pub(super) fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "integrated GPU",
        wgpu::DeviceType::VirtualGpu => "virtual GPU",
        wgpu::DeviceType::Cpu => "CPU",
        wgpu::DeviceType::Other => "other",
    }
}

/// Hardware first, software (lavapipe, llvmpipe, WARP) last.
fn adapter_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// An error wgpu raised outside an error scope, as its variant says.
#[derive(Clone, Debug)]
pub(super) enum Caught {
    /// `wgpu::Error::OutOfMemory`.
    OutOfMemory,
    /// Any other error, with wgpu's message.
    Failed(String),
}

/// What [`open`] hands the evaluator.
pub(super) struct Opened {
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    pub(super) info: wgpu::AdapterInfo,
    pub(super) limits: wgpu::Limits,
    pub(super) timestamps: bool,
    pub(super) errors: Arc<Mutex<Vec<Caught>>>,
    pub(super) lost: Arc<Mutex<Option<String>>>,
    pub(super) f64: bool,
}

/// Picks the best adapter (hardware before software; `WGPU_BACKEND` and the other wgpu
/// environment variables are honoured) and requests its full limits, and `SHADER_F64` where
/// it has it (required for f64 kernels: an adapter without it is a typed error).
pub(super) fn open(precision: Precision) -> Result<Opened> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    adapters.sort_by_key(|a| adapter_rank(a.get_info().device_type));
    let adapter = adapters.into_iter().next().ok_or_else(|| {
        GnomonError::Gpu(GpuError::NoAdapter {
            hint: HINT.to_string(),
        })
    })?;
    let info = adapter.get_info();
    let limits = adapter.limits();
    let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
    let f64 = adapter.features().contains(wgpu::Features::SHADER_F64);
    if precision == Precision::F64 && !f64 {
        return Err(GnomonError::Gpu(GpuError::NoF64 {
            adapter: info.name.clone(),
        }));
    }
    let mut features = wgpu::Features::empty();
    if timestamps {
        features |= wgpu::Features::TIMESTAMP_QUERY;
    }
    if f64 {
        features |= wgpu::Features::SHADER_F64;
    }
    // The defaults are lower than what adapters offer (128 MiB storage bindings on lavapipe):
    // ask for the adapter's own limits explicitly.
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("gnomon"),
        required_features: features,
        required_limits: limits.clone(),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|e| {
        GnomonError::Gpu(GpuError::DeviceRequest {
            message: e.to_string(),
            hint: HINT.to_string(),
        })
    })?;

    // Errors wgpu would otherwise panic on are collected and turned into typed errors.
    let errors = Arc::new(Mutex::new(Vec::new()));
    let sink = errors.clone();
    // Kept typed: an out-of-memory error is told by its variant, never by its text.
    device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
        sink.lock().unwrap().push(match e {
            wgpu::Error::OutOfMemory { .. } => Caught::OutOfMemory,
            other => Caught::Failed(other.to_string()),
        });
    }));
    let lost = Arc::new(Mutex::new(None));
    let lost_sink = lost.clone();
    device.set_device_lost_callback(move |reason, message| {
        *lost_sink.lock().unwrap() = Some(format!("{reason:?}: {message}"));
    });

    Ok(Opened {
        device,
        queue,
        info,
        limits,
        timestamps,
        errors,
        lost,
        f64,
    })
}

impl GpuEvaluator {
    /// Raises errors collected from wgpu since the last check.
    pub(super) fn check(&self, while_doing: &'static str) -> Result<()> {
        if let Some(message) = self.lost.lock().unwrap().clone() {
            return Err(GnomonError::Gpu(GpuError::DeviceLost { message }));
        }
        let mut errors = self.errors.lock().unwrap();
        let first = errors.first().cloned();
        errors.clear();
        match first {
            None => Ok(()),
            Some(Caught::OutOfMemory) => Err(GnomonError::Gpu(GpuError::OutOfMemory {
                while_doing,
                hint: "lower the chunk size or the sample count".into(),
            })),
            Some(Caught::Failed(message)) => Err(GnomonError::Gpu(GpuError::Failed {
                while_doing,
                message,
            })),
        }
    }
}

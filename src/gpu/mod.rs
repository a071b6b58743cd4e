//! The GPU batch evaluator (wgpu, f32): dense samples and per-set summaries for many sets at
//! once, checked against the f64 reference in `tests/gpu.rs`.
//!
//! One [`GpuEvaluator`] holds the device, both pipelines, the bind-group layout and a pool of
//! two buffer slots, all made once and reused. A call splits its sets into chunks that respect
//! the adapter's limits; chunk i+1 is uploaded and submitted before chunk i is read back, so
//! upload, compute and readback overlap. Host memory per call is bounded by two chunks.

pub mod accuracy;
pub mod layout;

pub use accuracy::{cancellation, tolerance_factor, u_derivatives, Cancellation, UDerivatives};

use crate::arm::Arm;
use crate::contract::{dense::COUNT as DENSE_COLUMNS, MAX_SLOTS, SUM_SLOTS};
use crate::error::{GnomonError, Result};
use crate::eval::{self, Accumulator, Sample, Summary};
use crate::plan::Plan;
use layout::{GpuParams, GpuPartial, GpuSegment, GpuSet};
use rayon::prelude::*;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
const DENSE_WGSL: &str = include_str!("../../shaders/dense.wgsl");
const SUMMARY_WGSL: &str = include_str!("../../shaders/summary.wgsl");

pub use crate::contract::MAX_WORKGROUP;

/// The WGSL a kernel is built from: the contract's generated constants, the shared code and
/// the kernel, joined in that order.
pub(crate) fn shader_source(kernel: &str) -> String {
    format!(
        "{}\n{COMMON_WGSL}\n{kernel}",
        crate::contract::wgsl_prelude()
    )
}

/// The kernels by name, each as [`shader_source`] builds it (for the layout test).
#[cfg(test)]
pub(crate) fn kernels() -> [(&'static str, String); 2] {
    [
        ("dense", shader_source(DENSE_WGSL)),
        ("summary", shader_source(SUMMARY_WGSL)),
    ]
}

/// How to set up the evaluator.
#[derive(Clone, Debug)]
pub struct GpuOptions {
    /// Invocations per workgroup, a power of two in 32..=128 (default 64, chosen by measurement:
    /// see the README).
    pub workgroup_size: u32,
    /// Upper bound on one chunk's largest buffer (bytes, default 32 MiB: small enough that
    /// reading back one chunk overlaps computing the next); the adapter's limits cap it too.
    /// Tests lower it to force many chunks.
    pub max_chunk_bytes: u64,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            workgroup_size: 64,
            max_chunk_bytes: 32 << 20,
        }
    }
}

/// What the evaluator runs on.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub software: bool,
    pub driver: String,
    pub max_storage_binding: u64,
    pub max_workgroups_per_dim: u32,
    pub timestamps: bool,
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

/// Buffers of one in-flight chunk.
struct Slot {
    params: wgpu::Buffer,
    sets: wgpu::Buffer,
    segments: wgpu::Buffer,
    output: wgpu::Buffer,
    readback: wgpu::Buffer,
    query_resolve: Option<wgpu::Buffer>,
    /// Capacities in bytes (sets, segments, output).
    caps: (u64, u64, u64),
}

/// A chunk of sets to evaluate: indices into the plan, and the samples of each set it covers
/// (dense: `(first, count)`; summary: `(0, samples per workgroup)`).
struct Chunk {
    sets: Vec<usize>,
    window: (usize, usize),
}

/// The most samples of one long set a dense window takes (6.5 MB of f32 columns, 13 MB of
/// f64 rows on the host).
pub const DENSE_WINDOW: usize = 1 << 16;

/// Samples each summary invocation sums in f32 (one block of a set is this many times the
/// workgroup size).
pub const SUMMARY_ITERATIONS: usize = 256;

pub struct GpuEvaluator {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: AdapterSummary,
    layout: wgpu::BindGroupLayout,
    dense: wgpu::ComputePipeline,
    summary: wgpu::ComputePipeline,
    query_set: Option<wgpu::QuerySet>,
    timestamp_period_ns: f64,
    workgroup_size: u32,
    chunk_bytes: u64,
    max_dim: u32,
    slots: Mutex<Vec<Slot>>,
    errors: Arc<Mutex<Vec<String>>>,
    lost: Arc<Mutex<Option<String>>>,
    kernel_ns: Mutex<Option<f64>>,
}

const HINT: &str = "install a Vulkan driver (for a software one: apt-get install \
    mesa-vulkan-drivers libvulkan1, then WGPU_BACKEND=vulkan), or use --backend cpu";

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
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

impl GpuEvaluator {
    /// Picks the best adapter (hardware before software; `WGPU_BACKEND` and the other wgpu
    /// environment variables are honoured), requests its full limits, and builds the pipelines.
    pub fn new(opts: GpuOptions) -> Result<Self> {
        let wg = opts.workgroup_size;
        if !(32..=MAX_WORKGROUP).contains(&wg) || !wg.is_power_of_two() {
            return Err(GnomonError::Gpu {
                while_doing: "configuring",
                message: format!(
                    "workgroup size {wg} is not a power of two in 32..={MAX_WORKGROUP}"
                ),
            });
        }
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        adapters.sort_by_key(|a| adapter_rank(a.get_info().device_type));
        let adapter = adapters
            .into_iter()
            .next()
            .ok_or_else(|| GnomonError::NoAdapter {
                hint: HINT.to_string(),
            })?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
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
        .map_err(|e| GnomonError::DeviceRequest {
            message: e.to_string(),
            hint: HINT.to_string(),
        })?;

        // Errors wgpu would otherwise panic on are collected and turned into typed errors.
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            sink.lock().unwrap().push(e.to_string());
        }));
        let lost = Arc::new(Mutex::new(None));
        let lost_sink = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            *lost_sink.lock().unwrap() = Some(format!("{reason:?}: {message}"));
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
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gnomon bindings"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gnomon pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |label: &str, kernel: &str| {
            let source = shader_source(kernel);
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[("WG", wg as f64)],
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            })
        };
        let dense = pipeline("gnomon dense", DENSE_WGSL);
        let summary = pipeline("gnomon summary", SUMMARY_WGSL);
        let query_set = timestamps.then(|| {
            device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("gnomon timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 4,
            })
        });
        let max_binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let evaluator = GpuEvaluator {
            adapter: AdapterSummary {
                name: info.name.clone(),
                backend: format!("{:?}", info.backend),
                device_type: device_type_name(info.device_type).to_string(),
                software: info.device_type == wgpu::DeviceType::Cpu,
                driver: format!("{} {}", info.driver, info.driver_info)
                    .trim()
                    .to_string(),
                max_storage_binding: max_binding,
                max_workgroups_per_dim: limits.max_compute_workgroups_per_dimension,
                timestamps,
            },
            timestamp_period_ns: queue.get_timestamp_period() as f64,
            device,
            queue,
            layout,
            dense,
            summary,
            query_set,
            workgroup_size: wg,
            chunk_bytes: opts.max_chunk_bytes.min(max_binding).max(1 << 16),
            max_dim: limits.max_compute_workgroups_per_dimension.max(1),
            slots: Mutex::new(Vec::new()),
            errors,
            lost,
            kernel_ns: Mutex::new(None),
        };
        evaluator.check("building the pipelines")?;
        Ok(evaluator)
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    pub fn workgroup_size(&self) -> u32 {
        self.workgroup_size
    }

    /// GPU time of the kernels of the last call (timestamp queries), if the adapter has them.
    pub fn last_kernel_seconds(&self) -> Option<f64> {
        self.kernel_ns.lock().unwrap().map(|ns| ns * 1e-9)
    }

    /// Raises errors collected from wgpu since the last check.
    fn check(&self, while_doing: &'static str) -> Result<()> {
        if let Some(message) = self.lost.lock().unwrap().clone() {
            return Err(GnomonError::DeviceLost { message });
        }
        let mut errors = self.errors.lock().unwrap();
        if let Some(message) = errors.first().cloned() {
            errors.clear();
            if message.to_lowercase().contains("out of memory") {
                return Err(GnomonError::GpuOutOfMemory {
                    while_doing,
                    hint: "lower the chunk size or the sample count".into(),
                });
            }
            return Err(GnomonError::Gpu {
                while_doing,
                message,
            });
        }
        Ok(())
    }

    /// Samples per summary workgroup: every invocation sums at most
    /// [`SUMMARY_ITERATIONS`] samples in f32, however long the set.
    fn summary_block(&self) -> usize {
        self.workgroup_size as usize * SUMMARY_ITERATIONS
    }

    /// Summaries of every set of `plan` over `samples` uniform samples (the sweep path):
    /// nothing per sample leaves the GPU. Invalid sets get their status, the others are
    /// evaluated.
    pub fn summaries(&self, plan: &Plan, arm: &Arm, samples: usize) -> Result<Vec<Summary>> {
        check_samples(samples)?;
        let block = self.summary_block();
        let blocks = samples.div_ceil(block);
        let part = std::mem::size_of::<GpuPartial>();
        let per_set = (blocks * part) as u64;
        if per_set > self.chunk_bytes {
            return Err(GnomonError::Gpu {
                while_doing: "planning chunks",
                message: format!(
                    "{samples} samples per set need {blocks} summary blocks, more than one chunk holds"
                ),
            });
        }
        let all: Vec<usize> = (0..plan.len()).collect();
        let chunks = self.chunks(plan, &all, per_set, (0, block));
        let mut out: Vec<Summary> = Vec::with_capacity(plan.len());
        self.run(
            plan,
            arm,
            samples,
            Kernel::Summary,
            chunks,
            |chunk, bytes| {
                let parts: &[GpuPartial] =
                    bytemuck::cast_slice(&bytes[..chunk.sets.len() * per_set as usize]);
                for (&set, p) in chunk.sets.iter().zip(parts.chunks(blocks)) {
                    out.push(match plan.status(set) {
                        Some(e) => Summary::invalid(e),
                        None => partials_to_accumulator(p).finish(plan, set, arm),
                    });
                }
            },
        )?;
        Ok(out)
    }

    /// Dense samples of the chosen sets of `plan` into `out` (sets.len() x samples, in the
    /// order of `sets`). Returns each set's result; failed sets keep zeroed rows.
    pub fn samples_into(
        &self,
        plan: &Plan,
        sets: &[usize],
        arm: &Arm,
        samples: usize,
        out: &mut [Sample],
    ) -> Result<Vec<Result<()>>> {
        let expected = sets.len() * samples;
        if out.len() != expected {
            return Err(GnomonError::BufferSize {
                expected,
                got: out.len(),
            });
        }
        let mut results: Vec<Result<()>> = Vec::with_capacity(sets.len());
        self.samples_for_each(plan, sets, arm, samples, |_, first, rows, result| {
            if first == 0 {
                results.push(Ok(()));
            }
            let base = (results.len() - 1) * samples + first;
            out[base..base + rows.len()].copy_from_slice(rows);
            let last = results.last_mut().expect("one entry per set");
            if last.is_ok() {
                *last = result;
            }
        })?;
        // A set that failed in any window is zeroed whole, as on the CPU.
        for (r, rows) in results.iter().zip(out.chunks_mut(samples)) {
            if r.is_err() {
                rows.fill(Sample::default());
            }
        }
        Ok(results)
    }

    /// Dense samples of the chosen sets, streamed: `f(set, first, rows, result)` gets the
    /// samples `first..first + rows.len()` of `set`, in the order of `sets` and of the samples,
    /// as chunks come back. A set whose samples do not fit one chunk comes in windows, so
    /// memory stays bounded by two chunks whatever the sample count. A failed window has zeroed
    /// rows and its error.
    pub fn samples_for_each(
        &self,
        plan: &Plan,
        sets: &[usize],
        arm: &Arm,
        samples: usize,
        mut f: impl FnMut(usize, usize, &[Sample], Result<()>),
    ) -> Result<()> {
        check_samples(samples)?;
        let per_sample = (DENSE_COLUMNS * 4) as u64;
        let chunks = if samples as u64 * per_sample <= self.chunk_bytes {
            self.chunks(plan, sets, samples as u64 * per_sample, (0, samples))
        } else {
            // Windows of a multiple of 4 samples (the CPU's lane groups), one set a chunk, of at
            // most DENSE_WINDOW samples: host rows (f64) and device buffers stay small.
            let fit = (self.chunk_bytes / per_sample) as usize;
            let window = (fit.min(DENSE_WINDOW) / 4 * 4).max(4);
            sets.iter()
                .flat_map(|&s| {
                    (0..samples).step_by(window).map(move |k0| Chunk {
                        sets: vec![s],
                        window: (k0, window.min(samples - k0)),
                    })
                })
                .collect()
        };
        let mut rows =
            vec![Sample::default(); chunks.iter().map(|c| c.window.1).max().unwrap_or(0)];
        self.run(plan, arm, samples, Kernel::Dense, chunks, |chunk, bytes| {
            let (first, len) = chunk.window;
            let rows = &mut rows[..len];
            let n = chunk.sets.len() * len;
            let cols: &[f32] = bytemuck::cast_slice(&bytes[..n * DENSE_COLUMNS * 4]);
            for (j, &set) in chunk.sets.iter().enumerate() {
                if let Some(e) = plan.status(set) {
                    rows.fill(Sample::default());
                    f(set, first, rows, Err(e.clone()));
                    continue;
                }
                read_set(cols, n, j * len, rows);
                let result = eval::reject_non_finite(plan.label(set), rows, "GPU sample");
                f(set, first, rows, result);
            }
        })
    }

    /// Splits `sets` into chunks whose output (`per_set` bytes a set) and segment table fit
    /// one chunk's buffers; every chunk covers the samples `window` of its sets.
    fn chunks(
        &self,
        plan: &Plan,
        sets: &[usize],
        per_set: u64,
        window: (usize, usize),
    ) -> Vec<Chunk> {
        let seg_bytes = std::mem::size_of::<GpuSegment>() as u64;
        let set_bytes = std::mem::size_of::<GpuSet>() as u64;
        let empty = || Chunk {
            sets: vec![],
            window,
        };
        let mut chunks = vec![];
        let mut cur = empty();
        let (mut out_b, mut seg_b) = (0u64, 0u64);
        for &s in sets {
            let segs = plan.headers[s].segment_count as u64 * seg_bytes;
            let full = out_b + per_set > self.chunk_bytes
                || seg_b + segs > self.chunk_bytes
                || (cur.sets.len() as u64 + 1) * set_bytes > self.chunk_bytes;
            if full && !cur.sets.is_empty() {
                chunks.push(std::mem::replace(&mut cur, empty()));
                out_b = 0;
                seg_b = 0;
            }
            cur.sets.push(s);
            out_b += per_set;
            seg_b += segs;
        }
        if !cur.sets.is_empty() {
            chunks.push(cur);
        }
        chunks
    }

    /// A slot whose buffers hold at least these byte counts.
    fn slot(&self, slots: &mut Vec<Slot>, index: usize, need: (u64, u64, u64)) -> Result<()> {
        let fits = slots
            .get(index)
            .is_some_and(|s| s.caps.0 >= need.0 && s.caps.1 >= need.1 && s.caps.2 >= need.2);
        if fits {
            return Ok(());
        }
        // Grow to the chunk limit at once so later chunks (and calls) reuse the slot.
        let caps = (
            need.0
                .max(4096)
                .next_power_of_two()
                .min(self.chunk_bytes.max(need.0)),
            need.1
                .max(4096)
                .next_power_of_two()
                .min(self.chunk_bytes.max(need.1)),
            need.2
                .max(4096)
                .next_power_of_two()
                .min(self.chunk_bytes.max(need.2)),
        );
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buffer = |label, size, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let slot = Slot {
            params: buffer("params", 64, U::UNIFORM | U::COPY_DST),
            sets: buffer("sets", caps.0, U::STORAGE | U::COPY_DST),
            segments: buffer("segments", caps.1, U::STORAGE | U::COPY_DST),
            output: buffer("output", caps.2, U::STORAGE | U::COPY_SRC),
            readback: buffer("readback", caps.2 + 256, U::MAP_READ | U::COPY_DST),
            query_resolve: self
                .query_set
                .as_ref()
                .map(|_| buffer("timestamps", 256, U::QUERY_RESOLVE | U::COPY_SRC)),
            caps,
        };
        if pollster::block_on(scope.pop()).is_some() {
            return Err(GnomonError::GpuOutOfMemory {
                while_doing: "allocating chunk buffers",
                hint: format!(
                    "{} bytes a chunk were asked for; lower max_chunk_bytes or the sample count",
                    caps.0 + caps.1 + 2 * caps.2
                ),
            });
        }
        self.check("allocating chunk buffers")?;
        if index < slots.len() {
            slots[index] = slot;
        } else {
            slots.push(slot);
        }
        Ok(())
    }

    /// Folds `groups` workgroups into a 2-D grid within the per-dimension limit, as square as
    /// needed and no wider: x * y >= groups with x <= max_dim, waste < y.
    fn fold(&self, groups: u32) -> (u32, u32) {
        if groups <= self.max_dim {
            return (groups.max(1), 1);
        }
        let y = groups.div_ceil(self.max_dim);
        (groups.div_ceil(y), y)
    }

    /// Uploads, dispatches and reads back the chunks, two in flight; `consume` gets each
    /// chunk's readback bytes in order.
    fn run(
        &self,
        plan: &Plan,
        arm: &Arm,
        samples: usize,
        kernel: Kernel,
        chunks: Vec<Chunk>,
        mut consume: impl FnMut(&Chunk, &[u8]),
    ) -> Result<()> {
        let mut slots = self.slots.lock().unwrap();
        let mut pending: Option<InFlight> = None;
        let mut kernel_ns = 0.0;
        for (ci, chunk) in chunks.into_iter().enumerate() {
            let index = ci % 2;
            // Pack the chunk (on all cores): each set's f32 segments with the time law local to
            // the call's sample count, then the sets rebased onto the chunk's own table.
            let per_set: Vec<Vec<GpuSegment>> = chunk
                .sets
                .par_iter()
                .map_init(Vec::new, |starts, &s| {
                    if plan.status(s).is_some() {
                        return vec![];
                    }
                    let h = &plan.headers[s];
                    let segs = plan.segments_of(s);
                    eval::segment_starts(h, segs, samples, starts);
                    segs.iter()
                        .zip(starts.iter())
                        .map(|(g, &k)| GpuSegment::new(h, g, k, samples))
                        .collect()
                })
                .collect();
            let mut gsets = Vec::with_capacity(chunk.sets.len());
            let mut gsegs = Vec::with_capacity(per_set.iter().map(Vec::len).sum());
            for (&s, segs) in chunk.sets.iter().zip(per_set) {
                let h = &plan.headers[s];
                gsets.push(GpuSet::new(h, plan.status(s).is_none(), gsegs.len() as u32));
                gsegs.extend(segs);
            }
            if gsegs.is_empty() {
                gsegs.push(GpuSegment::default()); // bindings may not be empty
            }
            let blocks = samples.div_ceil(chunk.window.1);
            let out_bytes = match kernel {
                Kernel::Dense => (chunk.sets.len() * chunk.window.1 * DENSE_COLUMNS * 4) as u64,
                Kernel::Summary => {
                    (chunk.sets.len() * blocks * std::mem::size_of::<GpuPartial>()) as u64
                }
            };
            let set_bytes = std::mem::size_of_val(&gsets[..]) as u64;
            let seg_bytes = std::mem::size_of_val(&gsegs[..]) as u64;
            self.slot(&mut slots, index, (set_bytes, seg_bytes, out_bytes))?;
            let slot = &slots[index];
            let groups = match kernel {
                Kernel::Dense => ((chunk.sets.len() * chunk.window.1) as u64)
                    .div_ceil(self.workgroup_size as u64) as u32,
                Kernel::Summary => (chunk.sets.len() * blocks) as u32,
            };
            let (gx, gy) = self.fold(groups);
            let window = (chunk.window.0 as u32, chunk.window.1 as u32);
            let params = GpuParams::new(arm, chunk.sets.len() as u32, samples as u32, gx, window);
            self.queue
                .write_buffer(&slot.params, 0, bytemuck::bytes_of(&params));
            self.queue
                .write_buffer(&slot.sets, 0, bytemuck::cast_slice(&gsets));
            self.queue
                .write_buffer(&slot.segments, 0, bytemuck::cast_slice(&gsegs));
            let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("gnomon chunk"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: slot.params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: slot.sets.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: slot.segments.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: slot.output.as_entire_binding(),
                    },
                ],
            });
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            let q0 = 2 * index as u32;
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("gnomon kernel"),
                    timestamp_writes: self.query_set.as_ref().map(|qs| {
                        wgpu::ComputePassTimestampWrites {
                            query_set: qs,
                            beginning_of_pass_write_index: Some(q0),
                            end_of_pass_write_index: Some(q0 + 1),
                        }
                    }),
                });
                pass.set_pipeline(match kernel {
                    Kernel::Dense => &self.dense,
                    Kernel::Summary => &self.summary,
                });
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            encoder.copy_buffer_to_buffer(&slot.output, 0, &slot.readback, 0, out_bytes);
            let ts_offset = out_bytes.div_ceil(8) * 8;
            if let (Some(qs), Some(resolve)) = (&self.query_set, &slot.query_resolve) {
                encoder.resolve_query_set(qs, q0..q0 + 2, resolve, 0);
                encoder.copy_buffer_to_buffer(resolve, 0, &slot.readback, ts_offset, 16);
            }
            let read_len = if self.query_set.is_some() {
                ts_offset + 16
            } else {
                out_bytes
            };
            let submission = self.queue.submit(Some(encoder.finish()));
            let (tx, rx) = mpsc::channel();
            slot.readback
                .slice(..read_len)
                .map_async(wgpu::MapMode::Read, move |r| {
                    let _ = tx.send(r);
                });
            self.check("submitting a chunk")?;
            // While this chunk computes, read back the previous one.
            if let Some(p) = pending.take() {
                kernel_ns += self.finish(&slots, p, &mut consume)?;
            }
            pending = Some(InFlight {
                slot: index,
                chunk,
                submission,
                rx,
                out_bytes,
                ts_offset: self.query_set.as_ref().map(|_| ts_offset),
                read_len,
            });
        }
        if let Some(p) = pending.take() {
            kernel_ns += self.finish(&slots, p, &mut consume)?;
        }
        *self.kernel_ns.lock().unwrap() = self.query_set.as_ref().map(|_| kernel_ns);
        Ok(())
    }

    /// Waits for one chunk, hands its bytes to `consume` and unmaps; returns its kernel time.
    fn finish(
        &self,
        slots: &[Slot],
        p: InFlight,
        consume: &mut impl FnMut(&Chunk, &[u8]),
    ) -> Result<f64> {
        let lost = |e: &dyn std::fmt::Display| GnomonError::DeviceLost {
            message: e.to_string(),
        };
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(p.submission),
                timeout: Some(Duration::from_secs(600)),
            })
            .map_err(|e| lost(&e))?;
        self.check("computing a chunk")?;
        match p.rx.recv_timeout(Duration::from_secs(60)) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(lost(&e)),
            Err(e) => return Err(lost(&e)),
        }
        let slot = &slots[p.slot];
        let ns = {
            let view = slot
                .readback
                .slice(..p.read_len)
                .get_mapped_range()
                .map_err(|e| lost(&e))?;
            consume(&p.chunk, &view[..p.out_bytes as usize]);
            p.ts_offset.map_or(0.0, |off| {
                let ts: &[u64] = bytemuck::cast_slice(&view[off as usize..off as usize + 16]);
                ts[1].saturating_sub(ts[0]) as f64 * self.timestamp_period_ns
            })
        };
        slot.readback.unmap();
        Ok(ns)
    }
}

#[derive(Clone, Copy)]
enum Kernel {
    Dense,
    Summary,
}

struct InFlight {
    slot: usize,
    chunk: Chunk,
    submission: wgpu::SubmissionIndex,
    rx: mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>,
    out_bytes: u64,
    ts_offset: Option<u64>,
    read_len: u64,
}

fn check_samples(samples: usize) -> Result<()> {
    if samples < 2 {
        return Err(GnomonError::TooFewSamples { value: samples });
    }
    if samples > u32::MAX as usize / 2 {
        return Err(GnomonError::Gpu {
            while_doing: "planning chunks",
            message: format!("{samples} samples per set do not fit the GPU's 32-bit indices"),
        });
    }
    Ok(())
}

/// The rows of one set, starting at sample `first` of the chunk's `n`, from the
/// struct-of-arrays columns (order of `dense.wgsl`, which is `Sample`'s field order): a
/// transpose that reads each column's contiguous run once.
fn read_set(cols: &[f32], n: usize, first: usize, rows: &mut [Sample]) {
    let flat: &mut [[f64; DENSE_COLUMNS]] = bytemuck::cast_slice_mut(rows);
    for c in 0..DENSE_COLUMNS {
        let col = &cols[c * n + first..c * n + first + flat.len()];
        for (row, &x) in flat.iter_mut().zip(col) {
            row[c] = x as f64;
        }
    }
}

/// One set's accumulator from its blocks: sums added and extremes taken in f64.
fn partials_to_accumulator(blocks: &[GpuPartial]) -> Accumulator {
    let mut sums = [0.0f64; SUM_SLOTS];
    let mut maxs = [f64::NEG_INFINITY; MAX_SLOTS];
    for p in blocks {
        for (acc, &x) in sums.iter_mut().zip(&p.sums) {
            *acc += x as f64;
        }
        for (acc, &x) in maxs.iter_mut().zip(&p.maxs) {
            // NaN must survive (the probe sum catches it too, but a NaN peak must not vanish).
            *acc = if x.is_nan() || acc.is_nan() {
                f64::NAN
            } else {
                acc.max(x as f64)
            };
        }
    }
    Accumulator::from_slots(sums, maxs)
}

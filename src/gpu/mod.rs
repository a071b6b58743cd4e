//! The GPU batch evaluator (wgpu, f32): dense samples and per-set summaries for many sets at
//! once, checked against the f64 reference in `tests/gpu.rs`.
//!
//! One [`GpuEvaluator`] holds the device, both pipelines, the bind-group layout and a pool of
//! two buffer slots, all made once and reused. A call splits its sets into chunks that respect
//! the adapter's limits; chunk i+1 is uploaded and submitted before chunk i is read back, so
//! upload, compute and readback overlap, within a call and, through
//! [`GpuEvaluator::summaries_stream`], across the plans of a sweep. Host memory is bounded by
//! two chunks (and the plans they are of).

// The accuracy bounds are the GPU's stated promise (docs/gpu.md): public by their re-exports.
mod accuracy;
mod device;
pub(crate) mod layout;
mod pipelines;
mod stream;

pub use crate::contract::{max_workgroup, MAX_WORKGROUP};
pub use device::{AdapterSummary, GpuOptions};

/// The float the kernels compute in: f32 (every adapter; each summary row carries its
/// `error_bound`), or f64 on adapters with `SHADER_F64` (equal to the f64 reference to
/// rounding; data-center GPUs run it at 1/2 to 1/4 of their f32 rate, consumer GPUs at 1/32
/// to 1/64).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// f32 kernels.
    #[default]
    F32,
    /// f64 kernels (their sin, cos and atan written in WGSL, `shaders/real_f64.wgsl`).
    F64,
}

impl Precision {
    /// `f32` or `f64`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }

    /// Bytes of one float.
    pub fn bytes(self) -> usize {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }
}
pub use pipelines::kernels;

pub use accuracy::{
    cancellation, cancellation_bound, row_bound, runaway, sample_tolerance, summary_cancellation,
    summary_tolerance, tolerance_factor, u_derivatives, Cancellation, UDerivatives, RUNAWAY_FACTOR,
};

use crate::arm::Arm;
use crate::contract::dense::COUNT as DENSE_COLUMNS;
use crate::error::{GnomonError, GpuError, InputError, Result};
use crate::layout::Plan;
use crate::output::{Sample, SetOutcomes, Summary};
use layout::{GpuPartial, GpuReal};
use std::sync::{Arc, Mutex};
use stream::{check_samples, partials_to_slots, read_set, Chunk, Kernel, Slot};

/// The most samples of one long set a dense window takes (6.5 MB of f32 columns, 13 MB of
/// f64 rows on the host).
pub const DENSE_WINDOW: usize = 1 << 16;

/// Samples each summary invocation sums in f32 (one block of a set is this many times the
/// workgroup size).
pub const SUMMARY_ITERATIONS: usize = 256;

/// The summary kernel's layout for one sample count.
struct SummaryShape {
    /// The kernels' float.
    precision: Precision,
    /// Samples per block (one workgroup).
    block: usize,
    /// Readback bytes per set.
    per_set: u64,
}

impl SummaryShape {
    /// A chunk's readback: each set's blocks folded into its summary, appended to `out`, on
    /// all cores: an f32 row's bound (`row_bound`, about 11 us a set of 8 via-points on one
    /// core here) would otherwise cap a GPU sweep near 90,000 sets/s on the host.
    fn absorb(&self, plan: &Plan, arm: &Arm, chunk: &Chunk, bytes: &[u8], out: &mut Vec<Summary>) {
        use rayon::prelude::*;
        let per_set = self.per_set as usize;
        let rows = chunk.sets.par_iter().enumerate().map(|(i, &set)| {
            let blocks = &bytes[i * per_set..(i + 1) * per_set];
            match plan.status(set) {
                Some(e) => Summary::invalid_in(plan, set, e),
                None => match self.precision {
                    Precision::F32 => {
                        let s = slots_of::<f32>(blocks).finish(plan, set, arm);
                        Summary {
                            error_bound: row_bound(plan, set, arm, &s),
                            ..s
                        }
                    }
                    // f64 rows are the reference's to rounding: no bound, as on the CPU.
                    Precision::F64 => slots_of::<f64>(blocks).finish(plan, set, arm),
                },
            }
        });
        out.par_extend(rows);
    }
}

/// One set's slots from its blocks' bytes in the float `R`.
fn slots_of<R: GpuReal>(bytes: &[u8]) -> crate::output::Slots
where
    GpuPartial<R>: bytemuck::Pod,
{
    partials_to_slots::<R>(bytemuck::cast_slice(bytes))
}

/// A chunk's dense columns as f64 rows of one set (see [`stream::read_set`]).
fn read_rows<R: GpuReal>(bytes: &[u8], n: usize, first: usize, rows: &mut [Sample]) {
    read_set::<R>(
        bytemuck::cast_slice(&bytes[..n * DENSE_COLUMNS * R::BYTES]),
        n,
        first,
        rows,
    );
}

/// The GPU batch evaluator: device, pipelines and buffer pool, made once and reused.
pub struct GpuEvaluator {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: AdapterSummary,
    pipelines: pipelines::Pipelines,
    query_set: Option<wgpu::QuerySet>,
    timestamp_period_ns: f64,
    workgroup_size: u32,
    precision: Precision,
    chunk_bytes: u64,
    max_dim: u32,
    slots: Mutex<Vec<Slot>>,
    errors: Arc<Mutex<Vec<device::Caught>>>,
    lost: Arc<Mutex<Option<String>>>,
    kernel_ns: Mutex<Option<f64>>,
}

impl GpuEvaluator {
    /// Picks the best adapter (hardware before software; `WGPU_BACKEND` and the other wgpu
    /// environment variables are honoured), requests its full limits, and builds the pipelines.
    pub fn new(opts: GpuOptions) -> Result<Self> {
        let wg = opts.workgroup_size;
        let precision = opts.precision;
        let most = max_workgroup(precision.bytes());
        if !(32..=most).contains(&wg) || !wg.is_power_of_two() {
            return Err(GnomonError::Gpu(GpuError::Failed {
                while_doing: "configuring",
                message: format!(
                    "workgroup size {wg} is not a power of two in 32..={most} ({} kernels)",
                    precision.name()
                ),
            }));
        }
        let device::Opened {
            device,
            queue,
            info,
            limits,
            timestamps,
            errors,
            lost,
            f64,
        } = device::open(precision)?;
        let pipelines = pipelines::Pipelines::build(&device, wg, precision);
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
                device_type: device::device_type_name(info.device_type).to_string(),
                software: info.device_type == wgpu::DeviceType::Cpu,
                driver: format!("{} {}", info.driver, info.driver_info)
                    .trim()
                    .to_string(),
                max_storage_binding: max_binding,
                max_workgroups_per_dim: limits.max_compute_workgroups_per_dimension,
                timestamps,
                f64,
            },
            timestamp_period_ns: queue.get_timestamp_period() as f64,
            device,
            queue,
            pipelines,
            query_set,
            workgroup_size: wg,
            precision,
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

    /// What the evaluator runs on.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    /// Invocations per workgroup.
    pub fn workgroup_size(&self) -> u32 {
        self.workgroup_size
    }

    /// The float the kernels compute in.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// GPU time of the kernels of the last call (timestamp queries), if the adapter has them.
    pub fn last_kernel_seconds(&self) -> Option<f64> {
        self.kernel_ns.lock().unwrap().map(|ns| ns * 1e-9)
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
        let all: Vec<usize> = (0..plan.len()).collect();
        self.summaries_of(plan, &all, arm, samples)
    }

    /// As [`GpuEvaluator::summaries`] for the chosen sets only, in the order of `sets`.
    pub fn summaries_of(
        &self,
        plan: &Plan,
        sets: &[usize],
        arm: &Arm,
        samples: usize,
    ) -> Result<Vec<Summary>> {
        check_samples(samples)?;
        plan.check_sets(sets)?;
        let shape = self.summary_shape(samples)?;
        let chunks = self.chunks(plan, sets, shape.per_set, (0, shape.block));
        let mut out: Vec<Summary> = Vec::with_capacity(sets.len());
        self.run(
            plan,
            arm,
            samples,
            Kernel::Summary,
            chunks,
            |chunk, bytes| {
                shape.absorb(plan, arm, chunk, bytes, &mut out);
            },
        )?;
        Ok(out)
    }

    /// The summaries of every set of each plan `plans` yields, handed to `done` plan by plan
    /// in order, with the GPU fed across plans: the first chunk of a plan is uploaded while
    /// the last of the one before computes, so a sweep's pieces keep the device as busy as
    /// one long call would. An error from `plans` or `done` stops the stream (the chunk in
    /// flight is waited for and discarded) and is returned.
    pub fn summaries_stream<P: std::borrow::Borrow<Plan>>(
        &self,
        plans: impl Iterator<Item = Result<P>>,
        arm: &Arm,
        samples: usize,
        mut done: impl FnMut(P, Vec<Summary>) -> Result<()>,
    ) -> Result<()> {
        use std::collections::VecDeque;
        check_samples(samples)?;
        let shape = self.summary_shape(samples)?;
        // Plans with chunks still in flight, oldest first, each with its summaries so far and
        // its chunks not yet read back.
        let mut open: VecDeque<P> = VecDeque::new();
        let mut results: VecDeque<(Vec<Summary>, usize)> = VecDeque::new();
        let mut first_tag = 0usize;
        let mut stream = stream::Stream::new(self);
        let absorb = |open: &VecDeque<P>,
                      results: &mut VecDeque<(Vec<Summary>, usize)>,
                      first_tag: usize,
                      chunk: &Chunk,
                      bytes: &[u8]| {
            let k = chunk.tag - first_tag;
            let (out, left) = &mut results[k];
            shape.absorb(open[k].borrow(), arm, chunk, bytes, out);
            *left -= 1;
        };
        for (tag, plan) in plans.enumerate() {
            let plan = plan?;
            let all: Vec<usize> = (0..plan.borrow().len()).collect();
            let mut chunks = self.chunks(plan.borrow(), &all, shape.per_set, (0, shape.block));
            for c in &mut chunks {
                c.tag = tag;
            }
            results.push_back((Vec::with_capacity(all.len()), chunks.len()));
            open.push_back(plan);
            for chunk in chunks {
                let plan = open.back().expect("just pushed").borrow();
                stream.submit(plan, arm, samples, Kernel::Summary, chunk, &mut |c, b| {
                    absorb(&open, &mut results, first_tag, c, b);
                })?;
            }
            // Plans whose every chunk is read back go on, in order.
            while results.front().is_some_and(|r| r.1 == 0) {
                let (sums, _) = results.pop_front().expect("a front");
                done(open.pop_front().expect("a plan per result"), sums)?;
                first_tag += 1;
            }
        }
        stream.finish(&mut |c, b| absorb(&open, &mut results, first_tag, c, b))?;
        for (plan, (sums, _)) in open.into_iter().zip(results) {
            done(plan, sums)?;
        }
        Ok(())
    }

    /// How summaries of `samples` samples are laid out: blocks of a set, bytes a set.
    fn summary_shape(&self, samples: usize) -> Result<SummaryShape> {
        let block = self.summary_block();
        let blocks = samples.div_ceil(block);
        let per_set = blocks as u64 * stream::Sizes::of(self.precision).partial;
        if per_set > self.chunk_bytes {
            return Err(GnomonError::Gpu(GpuError::Failed {
                while_doing: "planning chunks",
                message: format!(
                    "{samples} samples per set need {blocks} summary blocks, more than one chunk holds"
                ),
            }));
        }
        Ok(SummaryShape {
            precision: self.precision,
            block,
            per_set,
        })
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
    ) -> Result<SetOutcomes> {
        let expected = sets.len() * samples;
        if out.len() != expected {
            return Err(GnomonError::Input(InputError::BufferSize {
                expected,
                got: out.len(),
            }));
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
        Ok(results.into())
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
        let per_sample = (DENSE_COLUMNS * self.precision.bytes()) as u64;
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
                        tag: 0,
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
            for (j, &set) in chunk.sets.iter().enumerate() {
                if let Some(e) = plan.status(set) {
                    rows.fill(Sample::default());
                    f(set, first, rows, Err(e.clone()));
                    continue;
                }
                match self.precision {
                    Precision::F32 => read_rows::<f32>(bytes, n, j * len, rows),
                    Precision::F64 => read_rows::<f64>(bytes, n, j * len, rows),
                }
                let result = crate::output::reject_non_finite(plan.label(set), rows, "GPU sample");
                f(set, first, rows, result);
            }
        })
    }
}

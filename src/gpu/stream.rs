//! The chunked stream: a call's sets split into chunks that fit the adapter's limits, each
//! packed, uploaded, dispatched and read back with two chunks in flight, so upload, compute
//! and readback overlap and host memory stays bounded by two chunks.

use super::layout::{GpuParams, GpuPartial, GpuReal, GpuSegment, GpuSet};
use super::{GpuEvaluator, Precision};
use crate::arm::Arm;
use crate::contract::{dense::COUNT as DENSE_COLUMNS, max_neutral, MAX_SLOTS, SUM_SLOTS};
use crate::error::{GnomonError, GpuError, InputError, Result};
use crate::layout::Plan;
use crate::output::{Sample, Slots};
use rayon::prelude::*;
use std::sync::mpsc;
use std::time::Duration;

/// The segments a set takes on the GPU: a tabulated law's pieces, else its segments.
fn gpu_segment_count(plan: &Plan, set: usize) -> u32 {
    let h = &plan.headers[set];
    if h.piece_count > 0 {
        h.piece_count
    } else {
        h.segment_count
    }
}

/// Buffers of one in-flight chunk.
pub(super) struct Slot {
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
pub(super) struct Chunk {
    pub(super) sets: Vec<usize>,
    pub(super) window: (usize, usize),
    /// Which plan of a stream of plans the chunk is of (0 in a one-plan call).
    pub(super) tag: usize,
}

impl GpuEvaluator {
    /// Splits `sets` into chunks whose output (`per_set` bytes a set) and segment table fit
    /// one chunk's buffers; every chunk covers the samples `window` of its sets.
    pub(super) fn chunks(
        &self,
        plan: &Plan,
        sets: &[usize],
        per_set: u64,
        window: (usize, usize),
    ) -> Vec<Chunk> {
        let sizes = Sizes::of(self.precision);
        let (seg_bytes, set_bytes) = (sizes.segment, sizes.set);
        let empty = || Chunk {
            sets: vec![],
            window,
            tag: 0,
        };
        let mut chunks = vec![];
        let mut cur = empty();
        let (mut out_b, mut seg_b) = (0u64, 0u64);
        for &s in sets {
            let segs = gpu_segment_count(plan, s) as u64 * seg_bytes;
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
            params: buffer(
                "params",
                Sizes::of(self.precision).params,
                U::UNIFORM | U::COPY_DST,
            ),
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
            return Err(GnomonError::Gpu(GpuError::OutOfMemory {
                while_doing: "allocating chunk buffers",
                hint: format!(
                    "{} bytes a chunk were asked for; lower max_chunk_bytes or the sample count",
                    caps.0 + caps.1 + 2 * caps.2
                ),
            }));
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

    /// Uploads, dispatches and reads back the chunks of one plan, two in flight; `consume`
    /// gets each chunk's readback bytes in order.
    pub(super) fn run(
        &self,
        plan: &Plan,
        arm: &Arm,
        samples: usize,
        kernel: Kernel,
        chunks: Vec<Chunk>,
        mut consume: impl FnMut(&Chunk, &[u8]),
    ) -> Result<()> {
        let mut stream = Stream::new(self);
        for chunk in chunks {
            stream.submit(plan, arm, samples, kernel, chunk, &mut consume)?;
        }
        stream.finish(&mut consume)
    }

    /// Waits for one chunk, hands its bytes to `consume` and unmaps; returns its kernel time.
    fn finish(
        &self,
        slots: &[Slot],
        p: InFlight,
        consume: &mut dyn FnMut(&Chunk, &[u8]),
    ) -> Result<f64> {
        let lost = |e: &dyn std::fmt::Display| {
            GnomonError::Gpu(GpuError::DeviceLost {
                message: e.to_string(),
            })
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

/// Chunks in flight, two at a time, whichever plans they come from: a chunk is packed and
/// submitted while the one before it computes, and the one before that is read back, so that
/// upload, compute and readback overlap across the chunks of one plan and across plans (a
/// sweep's pieces, an `eval`'s chunks) alike.
pub(super) struct Stream<'g> {
    gpu: &'g GpuEvaluator,
    slots: std::sync::MutexGuard<'g, Vec<Slot>>,
    pending: Option<InFlight>,
    /// Chunks submitted so far (they take the two slots in turn).
    count: usize,
    kernel_ns: f64,
}

impl<'g> Stream<'g> {
    pub(super) fn new(gpu: &'g GpuEvaluator) -> Self {
        Stream {
            gpu,
            slots: gpu
                .slots
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner),
            pending: None,
            count: 0,
            kernel_ns: 0.0,
        }
    }

    /// Packs `chunk` of `plan` and submits it; then reads back the chunk submitted before
    /// (if any) into `consume`.
    pub(super) fn submit(
        &mut self,
        plan: &Plan,
        arm: &Arm,
        samples: usize,
        kernel: Kernel,
        chunk: Chunk,
        consume: &mut dyn FnMut(&Chunk, &[u8]),
    ) -> Result<()> {
        let gpu = self.gpu;
        let index = self.count % 2;
        self.count += 1;
        let blocks = samples.div_ceil(chunk.window.1);
        let sizes = Sizes::of(gpu.precision);
        let out_bytes = match kernel {
            Kernel::Dense => {
                (chunk.sets.len() * chunk.window.1 * DENSE_COLUMNS) as u64 * sizes.float
            }
            Kernel::Summary => (chunk.sets.len() * blocks) as u64 * sizes.partial,
        };
        let groups = match kernel {
            Kernel::Dense => ((chunk.sets.len() * chunk.window.1) as u64)
                .div_ceil(gpu.workgroup_size as u64) as u32,
            Kernel::Summary => (chunk.sets.len() * blocks) as u32,
        };
        let (gx, gy) = gpu.fold(groups);
        let window = (chunk.window.0 as u32, chunk.window.1 as u32);
        let packed = match gpu.precision {
            Precision::F32 => Packed::of::<f32>(plan, arm, samples, &chunk, gx, window),
            Precision::F64 => Packed::of::<f64>(plan, arm, samples, &chunk, gx, window),
        };
        let (set_bytes, seg_bytes) = (packed.sets.len() as u64, packed.segments.len() as u64);
        gpu.slot(&mut self.slots, index, (set_bytes, seg_bytes, out_bytes))?;
        let slot = &self.slots[index];
        gpu.queue.write_buffer(&slot.params, 0, &packed.params);
        gpu.queue.write_buffer(&slot.sets, 0, &packed.sets);
        gpu.queue.write_buffer(&slot.segments, 0, &packed.segments);
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gnomon chunk"),
            layout: &gpu.pipelines.layout,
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
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let q0 = 2 * index as u32;
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gnomon kernel"),
                timestamp_writes: gpu.query_set.as_ref().map(|qs| {
                    wgpu::ComputePassTimestampWrites {
                        query_set: qs,
                        beginning_of_pass_write_index: Some(q0),
                        end_of_pass_write_index: Some(q0 + 1),
                    }
                }),
            });
            pass.set_pipeline(match kernel {
                Kernel::Dense => &gpu.pipelines.dense,
                Kernel::Summary => &gpu.pipelines.summary,
            });
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        encoder.copy_buffer_to_buffer(&slot.output, 0, &slot.readback, 0, out_bytes);
        let ts_offset = out_bytes.div_ceil(8) * 8;
        if let (Some(qs), Some(resolve)) = (&gpu.query_set, &slot.query_resolve) {
            encoder.resolve_query_set(qs, q0..q0 + 2, resolve, 0);
            encoder.copy_buffer_to_buffer(resolve, 0, &slot.readback, ts_offset, 16);
        }
        let read_len = if gpu.query_set.is_some() {
            ts_offset + 16
        } else {
            out_bytes
        };
        let submission = gpu.queue.submit(Some(encoder.finish()));
        let (tx, rx) = mpsc::channel();
        slot.readback
            .slice(..read_len)
            .map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        gpu.check("submitting a chunk")?;
        // While this chunk computes, read back the previous one.
        if let Some(p) = self.pending.take() {
            self.kernel_ns += gpu.finish(&self.slots, p, consume)?;
        }
        self.pending = Some(InFlight {
            slot: index,
            chunk,
            submission,
            rx,
            out_bytes,
            ts_offset: gpu.query_set.as_ref().map(|_| ts_offset),
            read_len,
        });
        Ok(())
    }

    /// Reads back the last chunk; records the stream's kernel time.
    pub(super) fn finish(mut self, consume: &mut dyn FnMut(&Chunk, &[u8])) -> Result<()> {
        if let Some(p) = self.pending.take() {
            self.kernel_ns += self.gpu.finish(&self.slots, p, consume)?;
        }
        let gpu = self.gpu;
        *gpu.kernel_ns.lock().unwrap() = gpu.query_set.as_ref().map(|_| self.kernel_ns);
        Ok(())
    }
}

impl Drop for Stream<'_> {
    /// A stream dropped with a chunk in flight (an error stopped it) waits for that chunk and
    /// unmaps its readback, so that the slot can be used again: a buffer left mapped fails the
    /// next submission that uses it.
    fn drop(&mut self) {
        if let Some(p) = self.pending.take() {
            let _ = self.gpu.finish(&self.slots, p, &mut |_, _| {});
        }
    }
}

/// Bytes of the twins in one precision.
pub(super) struct Sizes {
    pub(super) float: u64,
    pub(super) set: u64,
    pub(super) segment: u64,
    pub(super) params: u64,
    pub(super) partial: u64,
}

impl Sizes {
    pub(super) fn of(precision: Precision) -> Self {
        fn of<R: GpuReal>() -> Sizes {
            Sizes {
                float: R::BYTES as u64,
                set: size_of::<GpuSet<R>>() as u64,
                segment: size_of::<GpuSegment<R>>() as u64,
                params: size_of::<GpuParams<R>>() as u64,
                partial: size_of::<GpuPartial<R>>() as u64,
            }
        }
        match precision {
            Precision::F32 => of::<f32>(),
            Precision::F64 => of::<f64>(),
        }
    }
}

/// One chunk packed for upload: its params, sets and segments as bytes.
struct Packed {
    params: Vec<u8>,
    sets: Vec<u8>,
    segments: Vec<u8>,
}

impl Packed {
    /// Packs `chunk` of `plan` in the float `R` (on all cores): each set's segments with the
    /// time law local to the call's sample count, then the sets rebased onto the chunk's own
    /// table.
    fn of<R: GpuReal>(
        plan: &Plan,
        arm: &Arm,
        samples: usize,
        chunk: &Chunk,
        groups_x: u32,
        window: (u32, u32),
    ) -> Self
    where
        GpuSegment<R>: bytemuck::Pod,
        GpuSet<R>: bytemuck::Pod,
        GpuParams<R>: bytemuck::Pod,
    {
        let per_set: Vec<Vec<GpuSegment<R>>> = chunk
            .sets
            .par_iter()
            .map_init(Vec::new, |starts, &s| {
                if plan.status(s).is_some() {
                    return vec![];
                }
                GpuSegment::of_set(plan, s, samples, starts)
            })
            .collect();
        let mut gsets = Vec::with_capacity(chunk.sets.len());
        let mut gsegs = Vec::with_capacity(per_set.iter().map(Vec::len).sum());
        for (&s, segs) in chunk.sets.iter().zip(per_set) {
            let h = &plan.headers[s];
            let first = gsegs.len() as u32;
            gsets.push(GpuSet::<R>::new(
                h,
                plan.status(s).is_none(),
                first,
                segs.len() as u32,
            ));
            gsegs.extend(segs);
        }
        if gsegs.is_empty() {
            gsegs.push(GpuSegment::default()); // bindings may not be empty
        }
        let params = GpuParams::<R>::new(
            arm,
            chunk.sets.len() as u32,
            samples as u32,
            groups_x,
            window,
        );
        Packed {
            params: bytemuck::bytes_of(&params).to_vec(),
            sets: bytemuck::cast_slice(&gsets).to_vec(),
            segments: bytemuck::cast_slice(&gsegs).to_vec(),
        }
    }
}

#[derive(Clone, Copy)]
pub(super) enum Kernel {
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

pub(super) fn check_samples(samples: usize) -> Result<()> {
    if samples < 2 {
        return Err(GnomonError::Input(InputError::TooFewSamples {
            value: samples,
        }));
    }
    if samples > u32::MAX as usize / 2 {
        return Err(GnomonError::Gpu(GpuError::Failed {
            while_doing: "planning chunks",
            message: format!("{samples} samples per set do not fit the GPU's 32-bit indices"),
        }));
    }
    Ok(())
}

/// The rows of one set, starting at sample `first` of the chunk's `n`, from the
/// struct-of-arrays columns (order of `dense.wgsl`, which is `Sample`'s field order): a
/// transpose that reads each column's contiguous run once.
pub(super) fn read_set<R: GpuReal>(cols: &[R], n: usize, first: usize, rows: &mut [Sample]) {
    let flat: &mut [[f64; DENSE_COLUMNS]] = bytemuck::cast_slice_mut(rows);
    for c in 0..DENSE_COLUMNS {
        let col = &cols[c * n + first..c * n + first + flat.len()];
        for (row, &x) in flat.iter_mut().zip(col) {
            row[c] = x.to_f64();
        }
    }
}

/// One set's slots from its blocks: sums added and extremes taken in f64.
pub(super) fn partials_to_slots<R: GpuReal>(blocks: &[GpuPartial<R>]) -> Slots {
    let mut sums = [0.0f64; SUM_SLOTS];
    let mut maxs = [f64::NEG_INFINITY; MAX_SLOTS];
    for p in blocks {
        for (acc, &x) in sums.iter_mut().zip(&p.sums) {
            *acc += x.to_f64();
        }
        for (acc, &x) in maxs.iter_mut().zip(&p.maxs) {
            // NaN must survive (the probe sum catches it too, but a NaN peak must not vanish).
            *acc = if x.to_f64().is_nan() || acc.is_nan() {
                f64::NAN
            } else {
                acc.max(x.to_f64())
            };
        }
    }
    // As the reference's accumulator combines its lanes (`(a + 0) + (0 + 0)` and the max with
    // the neutral value): a sum of -0 reads +0, and a NaN extreme yields to the neutral value
    // (the probe sum holds the NaN and makes the set invalid).
    let neutral = max_neutral();
    Slots {
        sums: sums.map(|x| x + 0.0),
        maxs: std::array::from_fn(|i| maxs[i].max(neutral[i])),
        last_t: 0.0,
    }
}

//! One evaluator for both backends: the f64 CPU reference (all cores) and the f32 GPU batch
//! evaluator, behind the same calls, so a planner or a sweep picks a backend once.

use crate::arm::Arm;
use crate::error::{GnomonError, Result};
use crate::eval::{self, Sample, Summary};
use crate::gpu::{GpuEvaluator, GpuOptions};
use crate::plan::Plan;
use rayon::prelude::*;

/// Which backend to use; `Auto` takes a hardware GPU if wgpu finds one, else the CPU reference
/// (a software adapter only when asked for by `Gpu`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendChoice {
    Cpu,
    Gpu,
    #[default]
    Auto,
}

pub struct Evaluator {
    arm: Arm,
    gpu: Option<GpuEvaluator>,
    note: String,
}

impl Evaluator {
    /// The f64 reference on all cores.
    pub fn cpu(arm: Arm) -> Self {
        Evaluator {
            arm,
            gpu: None,
            note: format!(
                "CPU reference (f64, {} threads)",
                rayon::current_num_threads()
            ),
        }
    }

    /// The GPU evaluator; an error (with a hint) if there is no usable adapter.
    pub fn gpu(arm: Arm, opts: GpuOptions) -> Result<Self> {
        let gpu = GpuEvaluator::new(opts)?;
        let note = format!("GPU (f32): {}", gpu.adapter());
        Ok(Evaluator {
            arm,
            gpu: Some(gpu),
            note,
        })
    }

    /// By choice; `Auto` falls back to the CPU and says why in [`Evaluator::describe`].
    pub fn new(choice: BackendChoice, arm: Arm) -> Result<Self> {
        arm.validate()?;
        match choice {
            BackendChoice::Cpu => Ok(Self::cpu(arm)),
            BackendChoice::Gpu => Self::gpu(arm, GpuOptions::default()),
            // A software adapter (lavapipe, WARP, SwiftShader) runs on the same cores as the CPU
            // reference and is several times slower than it: auto takes it only by name.
            BackendChoice::Auto => match Self::gpu(arm, GpuOptions::default()) {
                Ok(e) if !e.gpu.as_ref().is_some_and(|g| g.adapter().software) => {
                    let mut e = e;
                    e.note = format!("{} (auto: a hardware GPU)", e.note);
                    Ok(e)
                }
                Ok(e) => {
                    let name = e
                        .gpu
                        .as_ref()
                        .map(|g| g.adapter().name.clone())
                        .unwrap_or_default();
                    let mut cpu = Self::cpu(arm);
                    cpu.note = format!(
                        "{} (auto: the only GPU adapter, {name}, is a software rasterizer, slower than \
                         the CPU reference; --backend gpu uses it anyway)",
                        cpu.note
                    );
                    Ok(cpu)
                }
                Err(e) => {
                    let mut cpu = Self::cpu(arm);
                    cpu.note = format!("{} (auto: no GPU: {e})", cpu.note);
                    Ok(cpu)
                }
            },
        }
    }

    /// Which backend runs, in words.
    pub fn describe(&self) -> &str {
        &self.note
    }

    pub fn is_gpu(&self) -> bool {
        self.gpu.is_some()
    }

    pub fn gpu_evaluator(&self) -> Option<&GpuEvaluator> {
        self.gpu.as_ref()
    }

    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// One summary per set of `plan` (invalid sets carry their status).
    pub fn summaries(&self, plan: &Plan, samples: usize) -> Result<Vec<Summary>> {
        match &self.gpu {
            Some(g) => g.summaries(plan, &self.arm, samples),
            None => eval::summaries(plan, &self.arm, samples),
        }
    }

    /// Dense samples of the chosen sets into a caller-owned buffer (sets.len() x samples).
    pub fn samples_into(
        &self,
        plan: &Plan,
        sets: &[usize],
        samples: usize,
        out: &mut [Sample],
    ) -> Result<Vec<Result<()>>> {
        if let Some(g) = &self.gpu {
            return g.samples_into(plan, sets, &self.arm, samples, out);
        }
        if samples < 2 {
            return Err(GnomonError::TooFewSamples { value: samples });
        }
        if out.len() != sets.len() * samples {
            return Err(GnomonError::BufferSize {
                expected: sets.len() * samples,
                got: out.len(),
            });
        }
        Ok(out
            .par_chunks_mut(samples)
            .zip(sets.par_iter())
            .map(|(rows, &set)| eval::samples_into(plan, set, &self.arm, rows))
            .collect())
    }

    /// Dense samples streamed in order, with memory bounded whatever the sample count:
    /// `f(set, first, rows, result)` gets samples `first..first + rows.len()` of `set`, the sets
    /// in the order of `sets`, each set's samples in order (one call per set when a set fits a
    /// window, several for a long set).
    pub fn samples_for_each(
        &self,
        plan: &Plan,
        sets: &[usize],
        samples: usize,
        mut f: impl FnMut(usize, usize, &[Sample], Result<()>),
    ) -> Result<()> {
        if let Some(g) = &self.gpu {
            return g.samples_for_each(plan, sets, &self.arm, samples, f);
        }
        if samples < 2 {
            return Err(GnomonError::TooFewSamples { value: samples });
        }
        // CPU: blocks of whole sets evaluated in parallel when a set is short; a long set in
        // windows of WINDOW samples, evaluated in parallel pieces. At most WINDOW rows
        // (~50 MB) are held.
        const WINDOW: usize = 1 << 18;
        if samples <= WINDOW {
            let block = (WINDOW / samples).min(sets.len()).max(1);
            let mut rows = try_rows(block * samples)?;
            for group in sets.chunks(block) {
                let rows = &mut rows[..group.len() * samples];
                let results = self.samples_into(plan, group, samples, rows)?;
                for ((&set, r), res) in group.iter().zip(rows.chunks(samples)).zip(results) {
                    f(set, 0, r, res);
                }
            }
            return Ok(());
        }
        const PIECE: usize = 1 << 14;
        let mut rows = try_rows(WINDOW)?;
        for &set in sets {
            for first in (0..samples).step_by(WINDOW) {
                let rows = &mut rows[..WINDOW.min(samples - first)];
                let result = rows
                    .par_chunks_mut(PIECE)
                    .enumerate()
                    .try_for_each(|(i, piece)| {
                        let k0 = first + i * PIECE;
                        eval::samples_window_into(plan, set, &self.arm, samples, k0, piece)
                    });
                if result.is_err() {
                    rows.fill(Sample::default());
                }
                f(set, first, rows, result);
            }
        }
        Ok(())
    }
}

/// A buffer of `n` rows, or a typed error if the memory cannot be had (never an abort).
pub(crate) fn try_rows(n: usize) -> Result<Vec<Sample>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n)
        .map_err(|_| GnomonError::OutOfMemory {
            bytes: n.saturating_mul(std::mem::size_of::<Sample>()),
            what: "sample rows",
        })?;
    v.resize(n, Sample::default());
    Ok(v)
}

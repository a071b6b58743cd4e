//! One evaluator for both backends: the f64 CPU reference (all cores) and the f32 GPU batch
//! evaluator, behind the same calls, so a planner or a sweep picks a backend once.

use crate::arm::Arm;
use crate::error::{GnomonError, Result};
use crate::eval::{self, Sample, Summary};
use crate::gpu::{GpuEvaluator, GpuOptions};
use crate::plan::Plan;
use rayon::prelude::*;

/// Which backend to use; `Auto` takes the GPU if wgpu finds any adapter, else the CPU.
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
            BackendChoice::Auto => match Self::gpu(arm, GpuOptions::default()) {
                Ok(e) => Ok(e),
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

    /// Dense samples streamed set by set, in the order of `sets`, with bounded memory:
    /// `f(set, rows, result)`.
    pub fn samples_for_each(
        &self,
        plan: &Plan,
        sets: &[usize],
        samples: usize,
        mut f: impl FnMut(usize, &[Sample], Result<()>),
    ) -> Result<()> {
        if let Some(g) = &self.gpu {
            return g.samples_for_each(plan, sets, &self.arm, samples, f);
        }
        // CPU: blocks of sets evaluated in parallel, handed over in order.
        const BLOCK: usize = 256;
        let mut rows = vec![Sample::default(); BLOCK.min(sets.len().max(1)) * samples];
        for block in sets.chunks(BLOCK) {
            let rows = &mut rows[..block.len() * samples];
            let results = self.samples_into(plan, block, samples, rows)?;
            for ((&set, r), res) in block.iter().zip(rows.chunks(samples)).zip(results) {
                f(set, r, res);
            }
        }
        Ok(())
    }
}

//! One evaluator for both backends: the f64 CPU reference (all cores) and the f32 GPU batch
//! evaluator, behind the same calls, so a planner or a sweep picks a backend once.

use crate::arm::Arm;
#[cfg(not(feature = "gpu"))]
use crate::error::GpuError;
use crate::error::{GnomonError, InputError, Result};
use crate::eval::{self, Sample, Summary};
#[cfg(feature = "gpu")]
use crate::gpu::{GpuEvaluator, GpuOptions};
use crate::layout::Plan;
use rayon::prelude::*;

/// Which backend to use; `Auto` takes a hardware GPU if wgpu finds one, else the CPU reference
/// (a software adapter only when asked for by `Gpu`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// The f64 reference on all cores.
    Cpu,
    /// The GPU evaluator on the best adapter wgpu finds, software ones included (f32 kernels;
    /// each summary row carries its error bound).
    Gpu,
    /// The GPU's f64 kernels, on an adapter with `SHADER_F64` (an error otherwise): the f64
    /// reference's figures to rounding.
    GpuF64,
    /// A hardware GPU if there is one, else the CPU reference.
    #[default]
    Auto,
}

/// What an [`Evaluator`] runs on.
pub enum Backend {
    /// The f64 reference on all cores.
    Cpu,
    /// The GPU evaluator, f32 or f64 kernels (boxed: it holds the device, pipelines and
    /// buffer pool).
    #[cfg(feature = "gpu")]
    Gpu(Box<GpuEvaluator>),
}

/// Evaluates plans on one backend, chosen once: summaries per set, or dense samples.
pub struct Evaluator {
    arm: Arm,
    backend: Backend,
    note: String,
}

impl Evaluator {
    /// The f64 reference on all cores.
    pub fn cpu(arm: Arm) -> Self {
        Evaluator {
            arm,
            backend: Backend::Cpu,
            note: format!(
                "CPU reference (f64, {} threads)",
                rayon::current_num_threads()
            ),
        }
    }

    /// The GPU evaluator; an error (with a hint) if there is no usable adapter.
    #[cfg(feature = "gpu")]
    pub fn gpu(arm: Arm, opts: GpuOptions) -> Result<Self> {
        let gpu = GpuEvaluator::new(opts)?;
        let note = format!("GPU ({}): {}", gpu.precision().name(), gpu.adapter());
        Ok(Evaluator {
            arm,
            backend: Backend::Gpu(Box::new(gpu)),
            note,
        })
    }

    /// The GPU by choice (f64 kernels when `f64`), or why there is none in this build.
    fn gpu_default(arm: Arm, f64: bool) -> Result<Self> {
        #[cfg(feature = "gpu")]
        return Self::gpu(
            arm,
            GpuOptions {
                precision: if f64 {
                    crate::gpu::Precision::F64
                } else {
                    crate::gpu::Precision::F32
                },
                ..GpuOptions::default()
            },
        );
        #[cfg(not(feature = "gpu"))]
        {
            let _ = (arm, f64);
            Err(GnomonError::Gpu(GpuError::Failed {
                while_doing: "choosing a backend",
                message: "gnomon was built without its `gpu` feature".into(),
            }))
        }
    }

    /// By choice; `Auto` falls back to the CPU and says why in [`Evaluator::describe`].
    pub fn new(choice: BackendChoice, arm: Arm) -> Result<Self> {
        arm.validate()?;
        match choice {
            BackendChoice::Cpu => Ok(Self::cpu(arm)),
            BackendChoice::Gpu => Self::gpu_default(arm, false),
            BackendChoice::GpuF64 => Self::gpu_default(arm, true),
            // A software adapter (lavapipe, WARP, SwiftShader) runs on the same cores as the CPU
            // reference and is several times slower than it: auto takes it only by name.
            BackendChoice::Auto => match Self::gpu_default(arm, false) {
                Ok(mut e) => {
                    let Some(name) = e.software_adapter() else {
                        e.note = format!("{} (auto: a hardware GPU)", e.note);
                        return Ok(e);
                    };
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

    /// The backend this evaluator runs on.
    pub fn backend(&self) -> &Backend {
        &self.backend
    }

    /// Whether this evaluator runs on a GPU.
    pub fn is_gpu(&self) -> bool {
        !matches!(self.backend, Backend::Cpu)
    }

    /// The backend as `--backend` names it: `cpu`, `gpu` (f32 kernels) or `gpu64`.
    pub fn backend_name(&self) -> &'static str {
        match &self.backend {
            Backend::Cpu => "cpu",
            #[cfg(feature = "gpu")]
            Backend::Gpu(g) if g.precision() == crate::gpu::Precision::F64 => "gpu64",
            #[cfg(feature = "gpu")]
            Backend::Gpu(_) => "gpu",
        }
    }

    /// Whether its figures are f32 (the `gpu` backend): what a sweep's top rows are rechecked
    /// for in f64.
    pub fn is_f32(&self) -> bool {
        self.backend_name() == "gpu"
    }

    /// The GPU evaluator, when the backend is a GPU.
    #[cfg(feature = "gpu")]
    pub fn gpu_evaluator(&self) -> Option<&GpuEvaluator> {
        match &self.backend {
            Backend::Gpu(g) => Some(g),
            Backend::Cpu => None,
        }
    }

    /// The adapter's name when the backend is a software GPU (lavapipe, WARP, SwiftShader).
    fn software_adapter(&self) -> Option<String> {
        match &self.backend {
            #[cfg(feature = "gpu")]
            Backend::Gpu(g) if g.adapter().software => Some(g.adapter().name.clone()),
            _ => None,
        }
    }

    /// The arm the forces are computed for, for a plan that carries none (a plan made with
    /// [`Plan::with_arm`] is evaluated with its own: [`Evaluator::arm_for`]).
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The arm `plan` is evaluated with: the plan's own (a plan owns its arm: its limits and
    /// masses planned the time-optimal law), when the evaluator was built with the same arm
    /// or with the default one; the evaluator's for a plan without one. An evaluator built
    /// for another arm than the plan's refuses it ([`InputError::ArmMismatch`]) rather than
    /// give the forces of the wrong arm.
    pub fn arm_for<'a>(&'a self, plan: &'a Plan) -> Result<&'a Arm> {
        match plan.arm() {
            None => Ok(&self.arm),
            Some(own) if own == &self.arm || self.arm == Arm::default() => Ok(own),
            Some(own) => Err(InputError::ArmMismatch {
                what: self.arm.differs_in(own),
            }
            .into()),
        }
    }

    /// The derivatives of `fields` with respect to every set's via-points and time-law
    /// parameters (docs/model.md §13, [`crate::grad`]): in f64 on the CPU reference, on all
    /// cores, whatever the backend. A set that cannot be differentiated keeps its place with
    /// its status.
    pub fn gradients(
        &self,
        plan: &Plan,
        samples: usize,
        fields: &[crate::grad::Field],
    ) -> Result<Vec<crate::grad::SetGradient>> {
        crate::grad::gradients(plan, self.arm_for(plan)?, samples, fields)
    }

    /// [`Evaluator::gradients`] of the chosen sets, in the order of `sets`.
    pub fn gradients_of(
        &self,
        plan: &Plan,
        sets: &[usize],
        samples: usize,
        fields: &[crate::grad::Field],
    ) -> Result<Vec<crate::grad::SetGradient>> {
        crate::grad::gradients_of(plan, self.arm_for(plan)?, sets, samples, fields)
    }

    /// The summaries of the chosen sets of `plan`, in the order of `sets`.
    pub fn summaries_of(
        &self,
        plan: &Plan,
        sets: &[usize],
        samples: usize,
    ) -> Result<Vec<Summary>> {
        let arm = self.arm_for(plan)?;
        match &self.backend {
            #[cfg(feature = "gpu")]
            Backend::Gpu(g) => g.summaries_of(plan, sets, arm, samples),
            Backend::Cpu => {
                if samples < 2 {
                    return Err(InputError::TooFewSamples { value: samples }.into());
                }
                plan.check_sets(sets)?;
                Ok(sets
                    .par_iter()
                    .map(|&s| eval::summary(plan, s, arm, samples))
                    .collect())
            }
        }
    }

    /// One summary per set of `plan` (invalid sets carry their status).
    pub fn summaries(&self, plan: &Plan, samples: usize) -> Result<Vec<Summary>> {
        let arm = self.arm_for(plan)?;
        match &self.backend {
            #[cfg(feature = "gpu")]
            Backend::Gpu(g) => g.summaries(plan, arm, samples),
            Backend::Cpu => eval::summaries(plan, arm, samples),
        }
    }

    /// The summaries of every set of each plan `plans` yields, handed to `done` plan by plan,
    /// in order. On a GPU the device is fed across plans (the next plan's first chunk is
    /// uploaded while this one's last computes:
    /// [`crate::gpu::GpuEvaluator::summaries_stream`]); on the
    /// CPU each plan is evaluated on all cores in turn. The first error, from `plans`, the
    /// evaluation or `done`, stops the stream and is returned.
    pub fn summaries_stream<P: std::borrow::Borrow<Plan>>(
        &self,
        plans: impl Iterator<Item = Result<P>>,
        samples: usize,
        mut done: impl FnMut(P, Vec<Summary>) -> Result<()>,
    ) -> Result<()> {
        match &self.backend {
            #[cfg(feature = "gpu")]
            Backend::Gpu(g) => {
                // The stream keeps one arm for all its plans: the evaluator's, which each
                // plan's must be.
                let plans = plans.map(|p| {
                    p.and_then(|p| match self.arm_for(p.borrow())? {
                        arm if arm == &self.arm => Ok(p),
                        arm => Err(InputError::ArmMismatch {
                            what: self.arm.differs_in(arm),
                        }
                        .into()),
                    })
                });
                g.summaries_stream(plans, &self.arm, samples, done)
            }
            Backend::Cpu => {
                for plan in plans {
                    let plan = plan?;
                    let sums =
                        eval::summaries(plan.borrow(), self.arm_for(plan.borrow())?, samples)?;
                    done(plan, sums)?;
                }
                Ok(())
            }
        }
    }

    /// Dense samples of the chosen sets into a caller-owned buffer (sets.len() x samples).
    pub fn samples_into(
        &self,
        plan: &Plan,
        sets: &[usize],
        samples: usize,
        out: &mut [Sample],
    ) -> Result<eval::SetOutcomes> {
        plan.check_sets(sets)?;
        let arm = self.arm_for(plan)?;
        #[cfg(feature = "gpu")]
        if let Backend::Gpu(g) = &self.backend {
            return g.samples_into(plan, sets, self.arm_for(plan)?, samples, out);
        }
        if samples < 2 {
            return Err(GnomonError::Input(InputError::TooFewSamples {
                value: samples,
            }));
        }
        if out.len() != sets.len() * samples {
            return Err(GnomonError::Input(InputError::BufferSize {
                expected: sets.len() * samples,
                got: out.len(),
            }));
        }
        Ok(out
            .par_chunks_mut(samples)
            .zip(sets.par_iter())
            .map(|(rows, &set)| eval::samples_into(plan, set, arm, rows))
            .collect::<Vec<_>>()
            .into())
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
        plan.check_sets(sets)?;
        let arm = self.arm_for(plan)?;
        #[cfg(feature = "gpu")]
        if let Backend::Gpu(g) = &self.backend {
            return g.samples_for_each(plan, sets, self.arm_for(plan)?, samples, f);
        }
        if samples < 2 {
            return Err(GnomonError::Input(InputError::TooFewSamples {
                value: samples,
            }));
        }
        // CPU: blocks of whole sets evaluated in parallel when a set is short; a long set in
        // windows of WINDOW samples, evaluated in parallel pieces. At most WINDOW rows
        // (~50 MB) are held.
        const WINDOW: usize = 1 << 18;
        if samples <= WINDOW {
            // Blocks of about BLOCK_ROWS rows (3.2 MB): they stay in the CPU's cache for `f` to
            // read; blocks of 50 MB left both cores waiting on memory (dense 1.7x one core's
            // rate on two, against 1.9x). At least a set per thread, so long sets still run on
            // every core.
            const BLOCK_ROWS: usize = 1 << 14;
            let block = (BLOCK_ROWS / samples)
                .max(rayon::current_num_threads())
                .min(sets.len())
                .max(1);
            let mut rows = try_rows(block * samples)?;
            for group in sets.chunks(block) {
                let rows = &mut rows[..group.len() * samples];
                let outcomes = self.samples_into(plan, group, samples, rows)?;
                for ((&set, r), e) in group.iter().zip(rows.chunks(samples)).zip(outcomes.iter()) {
                    f(set, 0, r, e.map_or(Ok(()), |e| Err(e.clone())));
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
                        eval::samples_window_into(plan, set, arm, samples, k0, piece)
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
            bytes: n.saturating_mul(size_of::<Sample>()),
            what: "sample rows",
        })?;
    v.resize(n, Sample::default());
    Ok(v)
}

//! One planned set seen whole, for a planner: its duration, its knots, its state at any time,
//! and its samples or summary on whichever backend an [`Evaluator`] runs, in the spirit of
//! SciPy's `PPoly` and Drake's `PiecewisePolynomial`.

use crate::arm::Arm;
use crate::error::{GnomonError, Result};
use crate::eval::{self, Sample, Summary};
use crate::evaluator::Evaluator;
use crate::layout::Plan;

/// A view of set `index` of a [`Plan`] ([`Plan::trajectory`]).
#[derive(Clone, Copy, Debug)]
pub struct Trajectory<'p> {
    plan: &'p Plan,
    index: usize,
}

impl<'p> Trajectory<'p> {
    pub(crate) fn new(plan: &'p Plan, index: usize) -> Self {
        Trajectory { plan, index }
    }

    /// The set's index in its plan.
    pub fn index(&self) -> usize {
        self.index
    }

    /// Why the set could not be planned, if it could not.
    pub fn status(&self) -> Option<&'p GnomonError> {
        self.plan.status(self.index)
    }

    fn check(&self) -> Result<()> {
        self.plan.result(self.index).map(|_| ())
    }

    /// T (s): the trajectory runs on `[0, T]`.
    pub fn duration(&self) -> Result<f64> {
        self.check()?;
        Ok(self.plan.headers[self.index].duration)
    }

    /// The via-points' theta (rad, unwrapped): the breakpoints of both interpolants.
    pub fn theta_knots(&self) -> Result<Vec<f64>> {
        self.check()?;
        let h = &self.plan.headers[self.index];
        let segs = self.plan.segments_of(self.index);
        let mut knots: Vec<f64> = segs.iter().map(|s| h.theta0 + s.theta_start).collect();
        knots.push(h.theta0 + h.span);
        Ok(knots)
    }

    /// The times (s) at which the arm passes its via-points: the breakpoints in time, where a
    /// C1 rule's accelerations and forces jump. The first is 0 and the last T.
    pub fn knots(&self) -> Result<Vec<f64>> {
        self.check()?;
        let h = &self.plan.headers[self.index];
        let segs = self.plan.segments_of(self.index);
        let timing = self.plan.timing(self.index);
        let mut knots = vec![0.0];
        knots.extend(
            segs[1..]
                .iter()
                .map(|s| timing.time_at_offset(s.theta_start)),
        );
        knots.push(h.duration);
        Ok(knots)
    }

    /// The state at time `t` (s) in f64: q and its derivatives, the tip's motion, the forces
    /// for `arm`. A `t` outside `[0, T]` extrapolates the end segments.
    pub fn at(&self, arm: &Arm, t: f64) -> Result<Sample> {
        eval::at(self.plan, self.index, arm, t)
    }

    /// `samples` samples uniform in time (both ends included) on the evaluator's backend.
    pub fn samples(&self, evaluator: &Evaluator, samples: usize) -> Result<Vec<Sample>> {
        self.check()?;
        let mut rows = crate::evaluator::try_rows(samples)?;
        evaluator
            .samples_into(self.plan, &[self.index], samples, &mut rows)?
            .check()?;
        Ok(rows)
    }

    /// The summary over `samples` uniform samples, on the evaluator's backend.
    pub fn summary(&self, evaluator: &Evaluator, samples: usize) -> Result<Summary> {
        match evaluator.backend() {
            crate::evaluator::Backend::Cpu => Ok(eval::summary(
                self.plan,
                self.index,
                evaluator.arm(),
                samples,
            )),
            #[cfg(feature = "gpu")]
            crate::evaluator::Backend::Gpu(g) => {
                let mut one = g.summaries_of(self.plan, &[self.index], evaluator.arm(), samples)?;
                Ok(one.remove(0))
            }
        }
    }
}

impl Plan {
    /// A view of set `set`: duration, knots, the state at any time, samples and summary on
    /// either backend. An error if the plan has no set `set`.
    pub fn trajectory(&self, set: usize) -> Result<Trajectory<'_>> {
        self.check_sets(&[set])?;
        Ok(Trajectory::new(self, set))
    }
}

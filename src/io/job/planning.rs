//! A job's sets as the planner takes them: via-points (in radians), rules, laws, and plans of
//! any range of its sets.

use super::{Angles, Job, TimeSpec};
use crate::error::{GnomonError, InputError, Interpolant, Result};
use crate::plan::{Plan, RadialLaw, Rules};
use crate::tangent::TangentRule;
use crate::time::TimeLaw;
use crate::via::ViaPoints;

impl Job {
    /// The radial law.
    pub fn radial_law(&self) -> RadialLaw {
        self.radial.into()
    }

    /// The time law.
    pub fn time_law(&self) -> TimeLaw {
        self.time.into()
    }

    /// The via-points of set `i` in radians, validated, with its times under the via-times
    /// law (times given under another law are an error, not silently ignored).
    pub fn via_points(&self, i: usize) -> Result<ViaPoints> {
        let s = &self.sets[i];
        let via = match self.angles {
            Angles::Deg => ViaPoints::from_degrees(&s.theta, &s.phi, &s.l),
            Angles::Rad => ViaPoints::new(s.theta.clone(), s.phi.clone(), s.l.clone()),
        };
        let via = match (&s.times, self.time) {
            (Some(times), TimeSpec::ViaTimes {}) => via.and_then(|v| v.with_times(times.clone())),
            (Some(_), _) => Err(GnomonError::Input(InputError::BadTimes {
                set: i,
                index: 0,
                value: f64::NAN,
                why: "`times` are given but the time law is not via-times",
            })),
            (None, _) => via,
        };
        via.map_err(|e| e.in_set(i))
    }

    /// The tangent rules of set `i` (with its clamped / given data).
    pub fn rules(&self, i: usize) -> Result<Rules> {
        let (p, r) = self.tangents.names();
        let s = &self.sets[i];
        let rules = TangentRule::from_name(p, s.polar_tangents.as_deref(), Interpolant::Polar)
            .and_then(|polar| {
                let radial =
                    TangentRule::from_name(r, s.radial_tangents.as_deref(), Interpolant::Radial)?;
                Ok(Rules { polar, radial })
            });
        rules.map_err(|e| e.in_set(i))
    }

    /// Plans every set; invalid sets keep their place with their error.
    pub fn plan(&self) -> Plan {
        self.plan_of(0..self.sets.len())
    }

    /// Plans the sets `sets` (a range of indices into [`Job::sets`]), in order; errors name
    /// each set by its index in the job.
    pub fn plan_of(&self, sets: std::ops::Range<usize>) -> Plan {
        self.plan_numbered(sets, 0)
    }

    /// Plans all of [`Job::sets`], which are sets `first..` of a larger job (a chunk of a
    /// streamed parse): a set without an `id` is named by its index in that job.
    pub fn plan_from(&self, first: usize) -> Plan {
        self.plan_numbered(0..self.sets.len(), first)
    }

    /// [`Job::plan_from`] for a batch that is only evaluated (`gnomon eval`): the plan keeps
    /// no inputs ([`Plan::without_inputs`]).
    pub fn plan_from_without_inputs(&self, first: usize) -> Plan {
        self.plan_with(0..self.sets.len(), first, true)
    }

    fn plan_numbered(&self, sets: std::ops::Range<usize>, first: usize) -> Plan {
        self.plan_with(sets, first, false)
    }

    fn plan_with(&self, sets: std::ops::Range<usize>, first: usize, lean: bool) -> Plan {
        Plan::build_parallel_with(&self.arm, sets.len(), lean, |plan, j| {
            let i = sets.start + j;
            let label = self.sets[i].id.map_or(first + i, |id| id as usize);
            match self.via_points(i).and_then(|v| Ok((v, self.rules(i)?))) {
                Ok((via, rules)) => {
                    plan.push_as(label, &via, &rules, self.radial_law(), self.time_law())
                }
                Err(e) => plan.push_invalid_with(label, e.in_set(label), self.sets[i].theta.len()),
            };
        })
    }
}

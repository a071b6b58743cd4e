//! The per-set summary a sweep needs (docs/model.md §8), built by one [`Accumulator`] from samples
//! with trapezoid weights; `shaders/summary.wgsl` computes the same fields with a workgroup
//! reduction.

use super::{Kin, Sample};
use crate::arm::Arm;
use crate::contract::{max_neutral, Max, Sum, MAX_SLOTS, SUM_SLOTS};
use crate::error::{GnomonError, InputError};
use crate::lanes::Lanes;
use crate::layout::Plan;
use crate::output::{Slots, Summary};
use crate::via::PHI_MAX;
use wide::f64x4;

impl Summary {
    /// The summary of already evaluated dense samples of `set` (uniform in time, both ends).
    pub fn from_samples(plan: &Plan, set: usize, arm: &Arm, samples: &[Sample]) -> Self {
        if let Some(e) = plan.status(set) {
            return Summary::invalid_in(plan, set, e);
        }
        let n = samples.len();
        if n < 2 {
            return Summary::invalid(&GnomonError::Input(InputError::TooFewSamples { value: n }));
        }
        let dt = plan.headers[set].duration / (n - 1) as f64;
        let mut acc = Accumulator::new(arm);
        for (k, s) in samples.iter().enumerate() {
            acc.push(s, if k == 0 || k + 1 == n { 0.5 * dt } else { dt });
        }
        acc.finish(plan, set, arm)
    }
}

/// Running peaks, extremes and weighted sums over a set's samples, one per slot of the
/// contract ([`Sum`], [`Max`]), in four lanes: sample `k` (in push order) goes to lane `k % 4`,
/// so four samples evaluated at once update the lanes together and one at a time the same
/// lanes, with the same arithmetic per lane. The lanes are combined in a fixed order at the end.
#[derive(Clone, Debug)]
pub struct Accumulator {
    sums: [[f64; 4]; SUM_SLOTS],
    maxs: [[f64; 4]; MAX_SLOTS],
    count: usize,
    last_t: f64,
    penalty: Penalty,
}

fn norm_sq(v: [f64; 3]) -> f64 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

fn norm_sq4(v: [f64x4; 3]) -> f64x4 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

fn sum4(a: [f64; 4]) -> f64 {
    (a[0] + a[1]) + (a[2] + a[3])
}

fn max4(a: [f64; 4]) -> f64 {
    a[0].max(a[1]).max(a[2].max(a[3]))
}

/// What the slots take of four samples, in lanes: joint coordinates, rates and accelerations,
/// the squared magnitudes of the tip's velocity, acceleration and jerk, and the forces.
pub(super) struct Figures<V> {
    pub(super) q: [V; 3],
    pub(super) qd: [V; 3],
    pub(super) qdd: [V; 3],
    pub(super) v2: V,
    pub(super) a2: V,
    pub(super) j2: V,
    pub(super) force: [V; 3],
}

/// The values of one sample that go into the slots, in f64 or four lanes of it.
struct SlotValues<T> {
    sums: [T; SUM_SLOTS],
    maxs: [T; MAX_SLOTS],
}

/// The slot values of a sample (or four, in lanes), from its figures: one formula for both
/// widths, each value stored under its slot's name.
/// `$v2`, `$a2`, `$j2` are |v|^2, |a|^2 and |jerk|^2.
/// `$weigh` applies a sample's trapezoid weight to a time integral's integrand.
macro_rules! slot_values {
    ($zero:expr, $splat:expr, $weigh:expr, $pen:expr, $q:expr, $qd:expr, $qdd:expr, $v2:expr, $a2:expr, $j2:expr, $f:expr) => {{
        let speed = $v2.sqrt();
        // The penalties (docs/model.md §13): squared excesses, branch-free.
        let excess_sq = |x| {
            let e = $zero.max(x);
            e * e
        };
        let pen: &Penalty = $pen;
        let (phi, l) = ($q[1], $q[2]);
        let reach = excess_sq(l - $splat(pen.reach.1)) + excess_sq($splat(pen.reach.0) - l);
        let phi_excess = excess_sq($zero - phi) + excess_sq(phi - $splat(PHI_MAX));
        let limited = [
            $qd[0], $qd[1], $qd[2], $qdd[0], $qdd[1], $qdd[2], $f[0], $f[1], $f[2],
        ];
        let mut limit = $zero;
        for (x, inv) in limited.into_iter().zip(pen.inverse_limits) {
            if inv > 0.0 {
                limit += excess_sq(x.abs() * $splat(inv) - $splat(1.0));
            }
        }
        let power = (($f[0] * $qd[0] + $f[1] * $qd[1]) + $f[2] * $qd[2]).abs();
        let (a2, j2) = ($a2, $j2);
        let mut x = SlotValues {
            sums: [$zero; SUM_SLOTS],
            maxs: [$zero; MAX_SLOTS],
        };
        x.sums[Sum::Path as usize] = $weigh(speed);
        x.sums[Sum::Energy as usize] = $weigh(power);
        x.sums[Sum::Q1Sq as usize] = $weigh($f[0] * $f[0]);
        x.sums[Sum::Q2Sq as usize] = $weigh($f[1] * $f[1]);
        x.sums[Sum::Q3Sq as usize] = $weigh($f[2] * $f[2]);
        x.sums[Sum::ReachSq as usize] = $weigh(reach);
        x.sums[Sum::PhiSq as usize] = $weigh(phi_excess);
        x.sums[Sum::LimitSq as usize] = $weigh(limit);
        x.sums[Sum::Probe as usize] = $q[1] + $q[2] + a2 + j2;
        x.maxs[Max::Speed as usize] = speed;
        x.maxs[Max::AccelSq as usize] = a2;
        x.maxs[Max::JerkSq as usize] = j2;
        x.maxs[Max::Q1 as usize] = $f[0].abs();
        x.maxs[Max::Q2 as usize] = $f[1].abs();
        x.maxs[Max::Q3 as usize] = $f[2].abs();
        x.maxs[Max::Power as usize] = power;
        x.maxs[Max::NegLMin as usize] = -$q[2];
        x.maxs[Max::LMax as usize] = $q[2];
        x.maxs[Max::NegPhiMin as usize] = -$q[1];
        x.maxs[Max::PhiMax as usize] = $q[1];
        x.maxs[Max::ThetaD as usize] = $qd[0].abs();
        x.maxs[Max::PhiD as usize] = $qd[1].abs();
        x.maxs[Max::LD as usize] = $qd[2].abs();
        x.maxs[Max::ThetaDd as usize] = $qdd[0].abs();
        x.maxs[Max::PhiDd as usize] = $qdd[1].abs();
        x.maxs[Max::LDd as usize] = $qdd[2].abs();
        x
    }};
}

/// The [`Sum`] slots that are time integrals (trapezoid-weighted).
pub(super) const WEIGHTED: [Sum; 8] = [
    Sum::Path,
    Sum::Energy,
    Sum::Q1Sq,
    Sum::Q2Sq,
    Sum::Q3Sq,
    Sum::ReachSq,
    Sum::PhiSq,
    Sum::LimitSq,
];

/// What the penalties take of the arm (docs/model.md §13): its reach `(l3, l2 + l3)` and the
/// inverse of each limit in the order of `Limits::all` (0 where none is given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Penalty {
    pub(crate) reach: (f64, f64),
    pub(crate) inverse_limits: [f64; 9],
}

impl Penalty {
    /// For an accumulator that is not pushed to (its sums were made elsewhere).
    const NONE: Penalty = Penalty {
        reach: (0.0, f64::INFINITY),
        inverse_limits: [0.0; 9],
    };

    pub(crate) fn of(arm: &Arm) -> Self {
        Penalty {
            reach: arm.reach(),
            inverse_limits: arm.limits.all().map(|l| l.map_or(0.0, |l| 1.0 / l)),
        }
    }
}

/// Adds the figures of four samples in lanes, of which the first `lanes` count (the others
/// repeat a counted sample, so they leave every extreme as it is, and add nothing to the sums),
/// to running lanes of the slots. `w`: the samples' weights in the [`WEIGHTED`] sums, `None`
/// for weight 1 (the caller scales those sums once at the end). With `THETA_SLOTS` false the
/// theta rate and acceleration peaks are left to the caller (constant under constant rate).
#[inline(always)]
pub(super) fn push_lanes<V: Lanes, const THETA_SLOTS: bool>(
    sums: &mut [V; SUM_SLOTS],
    maxs: &mut [V; MAX_SLOTS],
    f: &Figures<V>,
    w: Option<V>,
    lanes: usize,
    penalty: &Penalty,
) {
    let weigh = |x: V| w.map_or(x, |w| w * x);
    let mut x = slot_values!(
        V::ZERO,
        V::splat,
        weigh,
        penalty,
        f.q,
        f.qd,
        f.qdd,
        f.v2,
        f.a2,
        f.j2,
        f.force
    );
    if lanes < 4 {
        let counted =
            V::from(std::array::from_fn::<f64, 4, _>(|i| i as f64)).cmp_lt(V::splat(lanes as f64));
        // A loop, not `map`: `map`'s closure would run inside core's `try_map`, compiled
        // without the AVX2 path's target features (see `uniform::VisitQuads`).
        for s in &mut x.sums {
            *s = counted.blend(*s, V::ZERO);
        }
    }
    for (acc, x) in sums.iter_mut().zip(x.sums) {
        *acc += x;
    }
    // `x.fast_max(acc)` keeps `acc` where `x` is NaN, as `f64::max` does (and a NaN figure
    // reaches a sum too, which voids the set).
    for (i, (acc, x)) in maxs.iter_mut().zip(x.maxs).enumerate() {
        if THETA_SLOTS || (i != Max::ThetaD as usize && i != Max::ThetaDd as usize) {
            *acc = x.fast_max(*acc);
        }
    }
}

impl Accumulator {
    /// An empty accumulator for samples of `arm` (whose reach and limits the penalties take).
    pub fn new(arm: &Arm) -> Self {
        Accumulator {
            sums: [[0.0; 4]; SUM_SLOTS],
            maxs: max_neutral().map(|n| [n; 4]),
            count: 0,
            last_t: 0.0,
            penalty: Penalty::of(arm),
        }
    }

    /// Adds the next sample with trapezoid weight `w` (s).
    #[inline]
    pub fn push(&mut self, s: &Sample, w: f64) {
        let i = self.count % 4;
        self.count += 1;
        let (v2, a2, j2) = (norm_sq(s.v), norm_sq(s.a), norm_sq(s.j));
        let x = slot_values!(
            0.0f64,
            |x: f64| x,
            |x| w * x,
            &self.penalty,
            s.q,
            s.qd,
            s.qdd,
            v2,
            a2,
            j2,
            s.force
        );
        for (acc, x) in self.sums.iter_mut().zip(x.sums) {
            acc[i] += x;
        }
        for (acc, x) in self.maxs.iter_mut().zip(x.maxs) {
            acc[i] = acc[i].max(x);
        }
        self.last_t = s.t;
    }

    /// Adds the next four samples (lanes 0..3, the push count a multiple of 4) with weights
    /// `w`; the same arithmetic as four [`Accumulator::push`] calls. Inlined across codegen
    /// units: called once per four samples, it must not cost a call (without the hint its
    /// inlining depended on how the crate happened to be partitioned, 10% of the summary path).
    #[inline]
    pub(crate) fn push4(&mut self, k: &Kin<f64x4>, w: f64x4, t_last: f64) {
        debug_assert_eq!(self.count % 4, 0);
        let figures = Figures {
            q: k.q,
            qd: k.qd,
            qdd: k.qdd,
            v2: norm_sq4(k.v),
            a2: norm_sq4(k.a),
            j2: norm_sq4(k.j),
            force: k.force,
        };
        self.push_figures4(&figures, w, 4, t_last);
    }

    /// Adds the figures of the next four samples in lanes, of which the first `lanes` count:
    /// the others repeat a counted sample (so they leave every extreme as it is) and add
    /// nothing to the sums.
    #[inline(always)]
    pub(super) fn push_figures4(
        &mut self,
        f: &Figures<f64x4>,
        w: f64x4,
        lanes: usize,
        t_last: f64,
    ) {
        let mut sums = self.sums.map(f64x4::from);
        let mut maxs = self.maxs.map(f64x4::from);
        push_lanes::<_, true>(&mut sums, &mut maxs, f, Some(w), lanes, &self.penalty);
        self.sums = sums.map(f64x4::to_array);
        self.maxs = maxs.map(f64x4::to_array);
        self.count += lanes;
        self.last_t = t_last;
    }

    /// An accumulator from lanes that [`push_lanes`] filled with `count` samples, the last at
    /// `last_t`.
    pub(super) fn from_lanes<V: Lanes>(
        sums: [V; SUM_SLOTS],
        maxs: [V; MAX_SLOTS],
        count: usize,
        last_t: f64,
    ) -> Self {
        Accumulator {
            sums: sums.map(V::to_array),
            maxs: maxs.map(V::to_array),
            count,
            last_t,
            penalty: Penalty::NONE,
        }
    }

    /// The slots' values: each slot's four lanes combined in a fixed order.
    pub(crate) fn slots(&self) -> Slots {
        Slots {
            sums: std::array::from_fn(|i| sum4(self.sums[i])),
            maxs: std::array::from_fn(|i| max4(self.maxs[i])),
            last_t: self.last_t,
        }
    }

    /// The summary of set `set` of `plan` from what was pushed.
    pub fn finish(self, plan: &Plan, set: usize, arm: &Arm) -> Summary {
        self.slots().finish(plan, set, arm)
    }
}

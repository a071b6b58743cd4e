//! The per-set summary a sweep needs (docs/model.md §8), built by one [`Accumulator`] from samples
//! with trapezoid weights; `shaders/summary.wgsl` computes the same fields with a workgroup
//! reduction.

use super::{Kin, Sample};
use crate::arm::Arm;
use crate::contract::{max_neutral, Max, Sum, MAX_SLOTS, SUM_SLOTS};
use crate::error::{GnomonError, InputError};
use crate::layout::{Plan, FLAG_CLOSED};
use crate::via::PHI_MAX;
use std::f64::consts::FRAC_PI_2;
use wide::{f64x4, CmpLt};

/// Slack (m) on the reach bounds `[l3, l2 + l3]`: the paper example touches both ends exactly,
/// and the f32 path must reach the same verdict.
pub const REACH_TOL: f64 = 1e-6;

/// The largest figure either backend can give (f32::MAX): the GPU evaluates in f32.
pub(super) const F32_RANGE: f64 = f32::MAX as f64;

/// Whether a set was evaluated.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Evaluated.
    Ok,
    /// The input was rejected: the error's class ([`GnomonError::kind`]) and its message.
    Invalid {
        /// The error class ([`GnomonError::kind`]).
        kind: &'static str,
        /// The error message.
        message: String,
    },
}

impl Status {
    /// The error message of an invalid set, "ok" otherwise.
    pub fn message(&self) -> &str {
        match self {
            Status::Ok => "ok",
            Status::Invalid { message, .. } => message,
        }
    }

    /// The status name: `ok` or the error class.
    pub fn label(&self) -> &str {
        match self {
            Status::Ok => "ok",
            Status::Invalid { kind, .. } => kind,
        }
    }
}

/// One set's figures of merit. Peaks are over the samples; integrals use the trapezoid rule on
/// them. For an invalid set every float is NaN (written as missing: empty in CSV, null in
/// Parquet, NaN in NumPy), counts are 0 and flags false, so no invalid row ranks first.
/// Equality is field by field with a missing value (NaN) equal to a missing value.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Whether the set was evaluated.
    pub status: Status,
    /// Number of via-points.
    pub via_points: usize,
    /// Whether the set is a closed loop.
    pub closed: bool,
    /// Segments where l fell back to a function of theta (docs/model.md §4).
    pub degenerate_segments: u32,
    /// T (s).
    pub duration: f64,
    /// Integral of |v| dt (m).
    pub path_length: f64,
    /// Lowest and highest l over the samples and the via-points (m).
    pub l_min: f64,
    /// Highest l (m).
    pub l_max: f64,
    /// l within `[l3, l2 + l3]` (with [`REACH_TOL`]).
    pub l_in_reach: bool,
    /// phi within `[0, pi/2)` at every sample.
    pub phi_in_range: bool,
    /// max |v| (m/s).
    pub peak_speed: f64,
    /// max |a| (m/s^2).
    pub peak_accel: f64,
    /// max |jerk| (m/s^3).
    pub peak_jerk: f64,
    /// max |Q1|, |Q2|, |Q3| (N m, N m, N).
    pub peak_force: [f64; 3],
    /// sqrt(integral Q^2 dt / T).
    pub rms_force: [f64; 3],
    /// max |Q . q_d| (W).
    pub peak_power: f64,
    /// integral |Q . q_d| dt (J).
    pub energy: f64,
    /// max |theta_d|, |phi_d|, |l_d| (rad/s, rad/s, m/s).
    pub peak_rate: [f64; 3],
    /// max |theta_dd|, |phi_dd|, |l_dd| (rad/s^2, rad/s^2, m/s^2).
    pub peak_joint_accel: [f64; 3],
    /// Every given limit kept at every sample (`limit_ratio <= 1`; true when the arm has no
    /// limits, false for an invalid set).
    pub within_limits: bool,
    /// max over samples and given limits of |value| / limit (NaN without limits).
    pub limit_ratio: f64,
    /// The limit that attains `limit_ratio` (a name of [`crate::limits::LIMIT_NAMES`]; empty
    /// without limits).
    pub binding: &'static str,
    /// `mean(max(0, l - (l2 + l3))^2 + max(0, l3 - l)^2)` over the motion (m^2): a smooth
    /// penalty for optimisers (docs/model.md §13), 0 exactly when every sample is in reach.
    pub reach_excess: f64,
    /// `mean(max(0, -phi)^2 + max(0, phi - PHI_MAX)^2)` (rad^2).
    pub phi_excess: f64,
    /// `mean(sum over the given limits of max(0, |x| / limit - 1)^2)` (0 without limits).
    pub limit_excess: f64,
}

impl Summary {
    /// The row of a set that was not evaluated: its status, NaN figures.
    pub fn invalid(e: &GnomonError) -> Self {
        let nan = f64::NAN;
        Summary {
            status: Status::Invalid {
                kind: e.kind(),
                message: e.to_string(),
            },
            via_points: 0,
            closed: false,
            degenerate_segments: 0,
            duration: nan,
            path_length: nan,
            l_min: nan,
            l_max: nan,
            l_in_reach: false,
            phi_in_range: false,
            peak_speed: nan,
            peak_accel: nan,
            peak_jerk: nan,
            peak_force: [nan; 3],
            rms_force: [nan; 3],
            peak_power: nan,
            energy: nan,
            peak_rate: [nan; 3],
            peak_joint_accel: [nan; 3],
            within_limits: false,
            limit_ratio: nan,
            binding: "",
            reach_excess: nan,
            phi_excess: nan,
            limit_excess: nan,
        }
    }

    /// The row of set `set` of `plan`, invalid with `e`: NaN figures, and the set's own
    /// via-point count where the plan knows it (0 where its via-points could not be read).
    pub fn invalid_in(plan: &Plan, set: usize, e: &GnomonError) -> Self {
        Summary {
            via_points: plan.via_count(set),
            ..Summary::invalid(e)
        }
    }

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

    /// The fields by name, in the order of the summary outputs (after `set, status`).
    pub fn fields(&self) -> [(&'static str, Value); 32] {
        use Value::{Count, Flag, Real, Text};
        [
            ("via_points", Count(self.via_points as u64)),
            ("closed", Flag(self.closed)),
            (
                "degenerate_segments",
                Count(self.degenerate_segments as u64),
            ),
            ("duration", Real(self.duration)),
            ("path_length", Real(self.path_length)),
            ("l_min", Real(self.l_min)),
            ("l_max", Real(self.l_max)),
            ("l_in_reach", Flag(self.l_in_reach)),
            ("phi_in_range", Flag(self.phi_in_range)),
            ("peak_speed", Real(self.peak_speed)),
            ("peak_accel", Real(self.peak_accel)),
            ("peak_jerk", Real(self.peak_jerk)),
            ("peak_q1", Real(self.peak_force[0])),
            ("peak_q2", Real(self.peak_force[1])),
            ("peak_q3", Real(self.peak_force[2])),
            ("rms_q1", Real(self.rms_force[0])),
            ("rms_q2", Real(self.rms_force[1])),
            ("rms_q3", Real(self.rms_force[2])),
            ("peak_power", Real(self.peak_power)),
            ("energy", Real(self.energy)),
            ("peak_theta_d", Real(self.peak_rate[0])),
            ("peak_phi_d", Real(self.peak_rate[1])),
            ("peak_l_d", Real(self.peak_rate[2])),
            ("peak_theta_dd", Real(self.peak_joint_accel[0])),
            ("peak_phi_dd", Real(self.peak_joint_accel[1])),
            ("peak_l_dd", Real(self.peak_joint_accel[2])),
            ("within_limits", Flag(self.within_limits)),
            ("limit_ratio", Real(self.limit_ratio)),
            ("binding", Text(self.binding)),
            ("reach_excess", Real(self.reach_excess)),
            ("phi_excess", Real(self.phi_excess)),
            ("limit_excess", Real(self.limit_excess)),
        ]
    }
}

impl PartialEq for Summary {
    fn eq(&self, other: &Self) -> bool {
        let same = |a: &Value, b: &Value| match (a, b) {
            (Value::Real(x), Value::Real(y)) => x == y || (x.is_nan() && y.is_nan()),
            _ => a == b,
        };
        self.status == other.status
            && self
                .fields()
                .iter()
                .zip(other.fields().iter())
                .all(|((_, a), (_, b))| same(a, b))
    }
}

/// A typed summary field, so writers keep counts as integers and flags as booleans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A count.
    Count(u64),
    /// A yes/no flag.
    Flag(bool),
    /// A real number (NaN for missing).
    Real(f64),
    /// A name from a fixed list (empty for none).
    Text(&'static str),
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
pub(super) struct Figures {
    pub(super) q: [f64x4; 3],
    pub(super) qd: [f64x4; 3],
    pub(super) qdd: [f64x4; 3],
    pub(super) v2: f64x4,
    pub(super) a2: f64x4,
    pub(super) j2: f64x4,
    pub(super) force: [f64x4; 3],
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
pub(super) fn push_lanes<const THETA_SLOTS: bool>(
    sums: &mut [f64x4; SUM_SLOTS],
    maxs: &mut [f64x4; MAX_SLOTS],
    f: &Figures,
    w: Option<f64x4>,
    lanes: usize,
    penalty: &Penalty,
) {
    let weigh = |x: f64x4| w.map_or(x, |w| w * x);
    let mut x = slot_values!(
        f64x4::ZERO,
        f64x4::splat,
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
        let counted = f64x4::from(std::array::from_fn::<f64, 4, _>(|i| i as f64))
            .cmp_lt(f64x4::splat(lanes as f64));
        x.sums = x.sums.map(|s| counted.blend(s, f64x4::ZERO));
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
    /// An accumulator holding sums and extremes computed elsewhere (the GPU's blocks).
    #[cfg(feature = "gpu")]
    pub(crate) fn from_slots(sums: [f64; SUM_SLOTS], maxs: [f64; MAX_SLOTS]) -> Self {
        let neutral = max_neutral();
        Accumulator {
            sums: sums.map(|x| [x, 0.0, 0.0, 0.0]),
            maxs: std::array::from_fn(|i| [maxs[i], neutral[i], neutral[i], neutral[i]]),
            count: 0,
            last_t: 0.0,
            penalty: Penalty::NONE,
        }
    }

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
    pub(super) fn push_figures4(&mut self, f: &Figures, w: f64x4, lanes: usize, t_last: f64) {
        let mut sums = self.sums.map(f64x4::from);
        let mut maxs = self.maxs.map(f64x4::from);
        push_lanes::<true>(&mut sums, &mut maxs, f, Some(w), lanes, &self.penalty);
        self.sums = sums.map(f64x4::to_array);
        self.maxs = maxs.map(f64x4::to_array);
        self.count += lanes;
        self.last_t = t_last;
    }

    /// An accumulator from lanes that [`push_lanes`] filled with `count` samples, the last at
    /// `last_t`.
    pub(super) fn from_lanes(
        sums: [f64x4; SUM_SLOTS],
        maxs: [f64x4; MAX_SLOTS],
        count: usize,
        last_t: f64,
    ) -> Self {
        Accumulator {
            sums: sums.map(f64x4::to_array),
            maxs: maxs.map(f64x4::to_array),
            count,
            last_t,
            penalty: Penalty::NONE,
        }
    }

    fn sum(&self, slot: Sum) -> f64 {
        sum4(self.sums[slot as usize])
    }

    fn max(&self, slot: Max) -> f64 {
        max4(self.maxs[slot as usize])
    }

    /// The summary of set `set` of `plan` from what was pushed.
    pub fn finish(self, plan: &Plan, set: usize, arm: &Arm) -> Summary {
        let h = &plan.headers[set];
        let path = self.sum(Sum::Path);
        let energy = self.sum(Sum::Energy);
        let force_sq = [Sum::Q1Sq, Sum::Q2Sq, Sum::Q3Sq].map(|c| self.sum(c));
        let sums = path + energy + force_sq.iter().sum::<f64>() + self.sum(Sum::Probe);
        let label = plan.label(set);
        let (l_lo, l_hi) = (-self.max(Max::NegLMin), self.max(Max::LMax));
        if sums.is_nan() {
            return Summary::invalid_in(
                plan,
                set,
                &GnomonError::Input(InputError::NonFiniteResult {
                    set: label,
                    what: "summary",
                    t: self.last_t,
                }),
            );
        }
        // One verdict for both backends: figures (or the squares the summary sums) beyond the
        // f32 range overflow on the GPU, so they make the set invalid on the CPU too. Only a set
        // whose l runs away by orders of magnitude gets here (l(phi) extrapolated far outside a
        // short knot interval, docs/model.md §4).
        let squares = [
            self.max(Max::AccelSq),
            self.max(Max::JerkSq),
            self.max(Max::Power),
            force_sq.iter().fold(0.0, |a, &b| a.max(b)),
        ];
        if !sums.is_finite() || squares.iter().any(|&x| x > F32_RANGE) {
            return Summary::invalid_in(
                plan,
                set,
                &GnomonError::Input(InputError::OutOfF32Range {
                    set: label,
                    l_min: l_lo,
                    l_max: l_hi,
                }),
            );
        }
        let l_min = l_lo.min(h.l_via_min);
        let l_max = l_hi.max(h.l_via_max);
        let (lo, hi) = arm.reach();
        let rms = |sq: f64| (sq / h.duration).sqrt();
        let peak_rate = [Max::ThetaD, Max::PhiD, Max::LD].map(|c| self.max(c));
        let peak_joint_accel = [Max::ThetaDd, Max::PhiDd, Max::LDd].map(|c| self.max(c));
        let peak_force = [Max::Q1, Max::Q2, Max::Q3].map(|c| self.max(c));
        let [r0, r1, r2] = peak_rate;
        let [a0, a1, a2] = peak_joint_accel;
        let [f0, f1, f2] = peak_force;
        let verdict = arm.limits.verdict([r0, r1, r2, a0, a1, a2, f0, f1, f2]);
        Summary {
            status: Status::Ok,
            via_points: plan.via_count(set),
            closed: h.flags & FLAG_CLOSED != 0,
            degenerate_segments: h.degenerate,
            duration: h.duration,
            path_length: path,
            l_min,
            l_max,
            l_in_reach: l_min >= lo - REACH_TOL && l_max <= hi + REACH_TOL,
            phi_in_range: -self.max(Max::NegPhiMin) >= 0.0 && self.max(Max::PhiMax) < FRAC_PI_2,
            peak_speed: self.max(Max::Speed),
            peak_accel: self.max(Max::AccelSq).sqrt(),
            peak_jerk: self.max(Max::JerkSq).sqrt(),
            peak_force,
            rms_force: force_sq.map(rms),
            peak_power: self.max(Max::Power),
            energy,
            peak_rate,
            peak_joint_accel,
            within_limits: verdict.is_none_or(|(r, _)| crate::Limits::within(r)),
            limit_ratio: verdict.map_or(f64::NAN, |(r, _)| r),
            binding: verdict.map_or("", |(_, i)| crate::limits::LIMIT_NAMES[i]),
            reach_excess: self.sum(Sum::ReachSq) / h.duration,
            phi_excess: self.sum(Sum::PhiSq) / h.duration,
            limit_excess: self.sum(Sum::LimitSq) / h.duration,
        }
    }
}

//! The per-set summary (docs/model.md §8) and the slot values it is made from: the f64
//! reference's accumulator (`crate::eval`) and the GPU's blocks both come down to [`Slots`],
//! and one [`Slots::finish`] turns them into a [`Summary`].

use crate::arm::Arm;
use crate::contract::{Max, Sum, MAX_SLOTS, SUM_SLOTS};
use crate::error::{GnomonError, InputError};
use crate::layout::{Plan, FLAG_CLOSED};
use std::f64::consts::FRAC_PI_2;

/// Slack (m) on the reach bounds `[l3, l2 + l3]`: the paper example touches both ends exactly,
/// and the f32 path must reach the same verdict.
pub const REACH_TOL: f64 = 1e-6;

/// The largest figure either backend can give (f32::MAX): the GPU evaluates in f32.
const F32_RANGE: f64 = f32::MAX as f64;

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
    /// For a row of the f32 GPU path, the relative error bound its set's conditioning gives
    /// every float field of the row (`gpu::row_bound`, docs/model.md §10); NaN (an empty
    /// cell) for rows of the f64 reference, which need none.
    pub error_bound: f64,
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
            error_bound: nan,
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

    /// The fields by name, in the order of the summary outputs (after `set, status`).
    pub fn fields(&self) -> [(&'static str, Value); 33] {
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
            ("error_bound", Real(self.error_bound)),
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

/// The contract's slots of one set ([`Sum`], [`Max`]) once accumulated, and the time of the
/// last sample (which a non-finite result names).
#[derive(Clone, Copy, Debug)]
pub struct Slots {
    /// The weighted sums, by [`Sum`].
    pub sums: [f64; SUM_SLOTS],
    /// The peaks and extremes, by [`Max`].
    pub maxs: [f64; MAX_SLOTS],
    /// The last sample's time (s).
    pub last_t: f64,
}

impl Slots {
    fn sum(&self, slot: Sum) -> f64 {
        self.sums[slot as usize]
    }

    fn max(&self, slot: Max) -> f64 {
        self.maxs[slot as usize]
    }

    /// The summary of set `set` of `plan` from these slots: docs/model.md §8's fields, the
    /// verdicts (reach, phi, limits) and the checks of range, the same for both backends.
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
            error_bound: f64::NAN,
        }
    }
}

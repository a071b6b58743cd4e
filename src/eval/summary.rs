//! The per-set summary a sweep needs (docs/model.md §8), built by one [`Accumulator`] from samples
//! with trapezoid weights; `shaders/summary.wgsl` computes the same fields with a workgroup
//! reduction.

use super::{Kin, Sample};
use crate::arm::Arm;
use crate::error::GnomonError;
use crate::plan::{Plan, FLAG_CLOSED};
use std::f64::consts::FRAC_PI_2;
use wide::f64x4;

/// Slack (m) on the reach bounds `[l3, l2 + l3]`: the paper example touches both ends exactly,
/// and the f32 path must reach the same verdict.
pub const REACH_TOL: f64 = 1e-6;

/// The largest figure either backend can give (f32::MAX): the GPU evaluates in f32.
pub const F32_RANGE: f64 = f32::MAX as f64;

/// Whether a set was evaluated.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Ok,
    /// The input was rejected: the error's class ([`GnomonError::kind`]) and its message.
    Invalid {
        kind: &'static str,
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
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub status: Status,
    pub via_points: usize,
    pub closed: bool,
    /// Segments where l fell back to a function of theta (docs/model.md §4).
    pub degenerate_segments: u32,
    /// T (s).
    pub duration: f64,
    /// Integral of |v| dt (m).
    pub path_length: f64,
    /// Lowest and highest l over the samples and the via-points (m).
    pub l_min: f64,
    pub l_max: f64,
    /// l within `[l3, l2 + l3]` (with [`REACH_TOL`]).
    pub l_in_reach: bool,
    /// phi within `[0, pi/2)` at every sample.
    pub phi_in_range: bool,
    pub peak_speed: f64,
    pub peak_accel: f64,
    pub peak_jerk: f64,
    /// max |Q1|, |Q2|, |Q3| (N m, N m, N).
    pub peak_force: [f64; 3],
    /// sqrt(integral Q^2 dt / T).
    pub rms_force: [f64; 3],
    /// max |Q . q_d| (W).
    pub peak_power: f64,
    /// integral |Q . q_d| dt (J).
    pub energy: f64,
}

impl Summary {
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
        }
    }

    /// The summary of already evaluated dense samples of `set` (uniform in time, both ends).
    pub fn from_samples(plan: &Plan, set: usize, arm: &Arm, samples: &[Sample]) -> Self {
        if let Some(e) = plan.status(set) {
            return Summary::invalid(e);
        }
        let n = samples.len();
        if n < 2 {
            return Summary::invalid(&GnomonError::TooFewSamples { value: n });
        }
        let dt = plan.headers[set].duration / (n - 1) as f64;
        let mut acc = Accumulator::new();
        for (k, s) in samples.iter().enumerate() {
            acc.push(s, if k == 0 || k + 1 == n { 0.5 * dt } else { dt });
        }
        acc.finish(plan, set, arm)
    }

    /// The fields by name, in the order of the summary outputs (after `set, status`).
    pub fn fields(&self) -> [(&'static str, Value); 20] {
        use Value::{Count, Flag, Real};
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
        ]
    }
}

/// A typed summary field, so writers keep counts as integers and flags as booleans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Count(u64),
    Flag(bool),
    Real(f64),
}

impl Value {
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Count(c) => c as f64,
            Value::Flag(b) => b as u8 as f64,
            Value::Real(x) => x,
        }
    }
}

/// Running peaks, extremes and weighted sums over a set's samples, in four lanes: sample `k`
/// (in push order) goes to lane `k % 4`, so four samples evaluated at once update the lanes
/// together and one at a time the same lanes, with the same arithmetic per lane. The lanes are
/// combined in a fixed order at the end.
#[derive(Clone, Debug)]
pub struct Accumulator {
    path: [f64; 4],
    force_sq: [[f64; 4]; 3],
    energy: [f64; 4],
    peak_speed: [f64; 4],
    /// Squared norms until `finish`.
    peak_accel: [f64; 4],
    peak_jerk: [f64; 4],
    peak_force: [[f64; 4]; 3],
    peak_power: [f64; 4],
    l_min: [f64; 4],
    l_max: [f64; 4],
    phi_min: [f64; 4],
    phi_max: [f64; 4],
    probe: [f64; 4],
    count: usize,
    last_t: f64,
}

impl Default for Accumulator {
    fn default() -> Self {
        Self::new()
    }
}

fn norm_sq(v: [f64; 3]) -> f64 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

fn norm_sq4(v: [f64x4; 3]) -> f64x4 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

/// The raw sums and extremes of an [`Accumulator`], as the GPU's summary kernel returns them.
#[derive(Clone, Copy, Debug, Default)]
pub struct AccumulatorParts {
    pub path: f64,
    pub energy: f64,
    pub force_sq: [f64; 3],
    pub probe: f64,
    pub peak_speed: f64,
    pub peak_accel_sq: f64,
    pub peak_jerk_sq: f64,
    pub peak_force: [f64; 3],
    pub peak_power: f64,
    pub l_min: f64,
    pub l_max: f64,
    pub phi_min: f64,
    pub phi_max: f64,
}

/// Lane 0 holds `x`, the others `neutral`.
fn lane0(x: f64, neutral: f64) -> [f64; 4] {
    [x, neutral, neutral, neutral]
}

fn sum4(a: [f64; 4]) -> f64 {
    (a[0] + a[1]) + (a[2] + a[3])
}

fn max4(a: [f64; 4]) -> f64 {
    a[0].max(a[1]).max(a[2].max(a[3]))
}

fn min4(a: [f64; 4]) -> f64 {
    a[0].min(a[1]).min(a[2].min(a[3]))
}

impl Accumulator {
    /// An accumulator from sums and extremes computed elsewhere (the GPU).
    pub fn from_parts(p: AccumulatorParts) -> Self {
        let inf = f64::INFINITY;
        Accumulator {
            path: lane0(p.path, 0.0),
            force_sq: p.force_sq.map(|x| lane0(x, 0.0)),
            energy: lane0(p.energy, 0.0),
            peak_speed: lane0(p.peak_speed, 0.0),
            peak_accel: lane0(p.peak_accel_sq, 0.0),
            peak_jerk: lane0(p.peak_jerk_sq, 0.0),
            peak_force: p.peak_force.map(|x| lane0(x, 0.0)),
            peak_power: lane0(p.peak_power, 0.0),
            l_min: lane0(p.l_min, inf),
            l_max: lane0(p.l_max, -inf),
            phi_min: lane0(p.phi_min, inf),
            phi_max: lane0(p.phi_max, -inf),
            probe: lane0(p.probe, 0.0),
            count: 0,
            last_t: 0.0,
        }
    }

    pub fn new() -> Self {
        let inf = f64::INFINITY;
        Accumulator {
            path: [0.0; 4],
            force_sq: [[0.0; 4]; 3],
            energy: [0.0; 4],
            peak_speed: [0.0; 4],
            peak_accel: [0.0; 4],
            peak_jerk: [0.0; 4],
            peak_force: [[0.0; 4]; 3],
            peak_power: [0.0; 4],
            l_min: [inf; 4],
            l_max: [-inf; 4],
            phi_min: [inf; 4],
            phi_max: [-inf; 4],
            probe: [0.0; 4],
            count: 0,
            last_t: 0.0,
        }
    }

    /// Adds the next sample with trapezoid weight `w` (s).
    pub fn push(&mut self, s: &Sample, w: f64) {
        let i = self.count % 4;
        self.count += 1;
        let speed = norm_sq(s.v).sqrt();
        let power = ((s.force[0] * s.qd[0] + s.force[1] * s.qd[1]) + s.force[2] * s.qd[2]).abs();
        self.path[i] += w * speed;
        self.energy[i] += w * power;
        for c in 0..3 {
            self.force_sq[c][i] += w * s.force[c] * s.force[c];
            self.peak_force[c][i] = self.peak_force[c][i].max(s.force[c].abs());
        }
        // Peaks of squared norms; the roots are taken once in `finish`.
        self.peak_speed[i] = self.peak_speed[i].max(speed);
        self.peak_accel[i] = self.peak_accel[i].max(norm_sq(s.a));
        self.peak_jerk[i] = self.peak_jerk[i].max(norm_sq(s.j));
        self.peak_power[i] = self.peak_power[i].max(power);
        self.l_min[i] = self.l_min[i].min(s.q[2]);
        self.l_max[i] = self.l_max[i].max(s.q[2]);
        self.phi_min[i] = self.phi_min[i].min(s.q[1]);
        self.phi_max[i] = self.phi_max[i].max(s.q[1]);
        // `max` drops NaN, sums keep it: this sum sees every input of a peak that is not
        // already in a sum (q, a, jerk), so a non-finite sample cannot go unnoticed.
        self.probe[i] += s.q[1] + s.q[2] + norm_sq(s.a) + norm_sq(s.j);
        self.last_t = s.t;
    }

    /// Adds the next four samples (lanes 0..3, the push count a multiple of 4) with weights
    /// `w`; the same arithmetic as four [`Accumulator::push`] calls.
    pub fn push4(&mut self, k: &Kin<f64x4>, w: f64x4, t_last: f64) {
        debug_assert_eq!(self.count % 4, 0);
        self.count += 4;
        let v = |a: [f64; 4]| f64x4::from(a);
        let speed = norm_sq4(k.v).sqrt();
        let power = ((k.force[0] * k.qd[0] + k.force[1] * k.qd[1]) + k.force[2] * k.qd[2]).abs();
        self.path = (v(self.path) + w * speed).to_array();
        self.energy = (v(self.energy) + w * power).to_array();
        for c in 0..3 {
            let f = k.force[c];
            self.force_sq[c] = (v(self.force_sq[c]) + w * f * f).to_array();
            self.peak_force[c] = v(self.peak_force[c]).max(f.abs()).to_array();
        }
        self.peak_speed = v(self.peak_speed).max(speed).to_array();
        self.peak_accel = v(self.peak_accel).max(norm_sq4(k.a)).to_array();
        self.peak_jerk = v(self.peak_jerk).max(norm_sq4(k.j)).to_array();
        self.peak_power = v(self.peak_power).max(power).to_array();
        self.l_min = v(self.l_min).min(k.q[2]).to_array();
        self.l_max = v(self.l_max).max(k.q[2]).to_array();
        self.phi_min = v(self.phi_min).min(k.q[1]).to_array();
        self.phi_max = v(self.phi_max).max(k.q[1]).to_array();
        self.probe = (v(self.probe) + (k.q[1] + k.q[2] + norm_sq4(k.a) + norm_sq4(k.j))).to_array();
        self.last_t = t_last;
    }

    /// The summary of set `set` of `plan` from what was pushed.
    pub fn finish(self, plan: &Plan, set: usize, arm: &Arm) -> Summary {
        let h = &plan.headers[set];
        let path = sum4(self.path);
        let energy = sum4(self.energy);
        let force_sq = self.force_sq.map(sum4);
        let sums = path + energy + force_sq.iter().sum::<f64>() + sum4(self.probe);
        let label = plan.label(set);
        if sums.is_nan() {
            return Summary::invalid(&GnomonError::NonFiniteResult {
                set: label,
                what: "summary",
                t: self.last_t,
            });
        }
        // One verdict for both backends: figures (or the squares the summary sums) beyond the
        // f32 range overflow on the GPU, so they make the set invalid on the CPU too. Only a set
        // whose l runs away by orders of magnitude gets here (l(phi) extrapolated far outside a
        // short knot interval, docs/model.md §4).
        let squares = [
            max4(self.peak_accel),
            max4(self.peak_jerk),
            max4(self.peak_power),
            force_sq.iter().fold(0.0, |a, &b| a.max(b)),
        ];
        if !sums.is_finite() || squares.iter().any(|&x| x > F32_RANGE) {
            return Summary::invalid(&GnomonError::OutOfF32Range {
                set: label,
                l_min: min4(self.l_min),
                l_max: max4(self.l_max),
            });
        }
        let l_min = min4(self.l_min).min(h.l_via_min);
        let l_max = max4(self.l_max).max(h.l_via_max);
        let (lo, hi) = arm.reach();
        let rms = |sq: f64| (sq / h.duration).sqrt();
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
            phi_in_range: min4(self.phi_min) >= 0.0 && max4(self.phi_max) < FRAC_PI_2,
            peak_speed: max4(self.peak_speed),
            peak_accel: max4(self.peak_accel).sqrt(),
            peak_jerk: max4(self.peak_jerk).sqrt(),
            peak_force: self.peak_force.map(max4),
            rms_force: force_sq.map(rms),
            peak_power: max4(self.peak_power),
            energy,
        }
    }
}

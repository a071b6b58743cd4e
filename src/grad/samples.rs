//! The forward pass of the gradients (docs/model.md §13): every sample of a set evaluated by
//! the evaluator's own kinematics (`eval::kinematics_of`) in dual numbers, whose directions are
//! the coefficients of the sample's segment and a few set-wide quantities of the time law.
//! Each figure's sum or peak is kept as its value and, per segment, its derivative with respect
//! to that segment's coefficients: the adjoint that `chain.rs` takes back to the via-points.

use super::partials::Partials;
use crate::arm::Arm;
use crate::eval::{kinematics_of, segment_starts, Kin, SegmentConstants, SetConstants};
use crate::hermite::{hermite_coefficients, Cubic};
use crate::jet::Jet;
use crate::plan::{Plan, Segment};
use crate::real::Real;
use crate::time::{theta_offset, CONSTANT_RATE, REST_TO_REST};
use crate::via::PHI_MAX;

/// Directions of a segment's coefficients, in this order: theta_i, h, r0..r3, phi_i, h_phi,
/// l0..l3, L (the plane). Then, under the formula laws, the set-wide theta_0, theta_{n-1} and
/// omega (constant rate) or T (rest-to-rest); under via-times the sample's time piece `j`
/// (t_j, t_{j+1}, theta_j - theta_0, theta_{j+1} - theta_0, its two PCHIP slopes: per
/// segment, since piece j runs on segment j), then the set-wide theta_0 and T = t_{n-1}.
pub(super) const COEFFICIENT_DIRS: usize = 13;
/// Per-segment directions under via-times (the most of any law).
pub(super) const SEGMENT_DIRS: usize = COEFFICIENT_DIRS + 6;
/// All directions under the formula laws.
pub(super) const FORMULA_DIRS: usize = COEFFICIENT_DIRS + 3;
/// All directions under via-times.
pub(super) const VIA_TIME_DIRS: usize = SEGMENT_DIRS + 2;

/// The summed figures, each weighted by the trapezoid rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SumOf {
    Path,
    Energy,
    ForceSq(usize),
    Reach,
    Phi,
    Limit,
}
pub(super) const SUMS: usize = 8;

impl SumOf {
    pub(super) fn index(self) -> usize {
        match self {
            SumOf::Path => 0,
            SumOf::Energy => 1,
            SumOf::ForceSq(i) => 2 + i,
            SumOf::Reach => 5,
            SumOf::Phi => 6,
            SumOf::Limit => 7,
        }
    }
}

/// The peak figures (the largest over the samples, the first sample that attains it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum PeakOf {
    Speed,
    Accel,
    Jerk,
    Force(usize),
    Power,
    Rate(usize),
    JointAccel(usize),
    L,
    NegL,
}
pub(super) const PEAKS: usize = 15;

impl PeakOf {
    /// Every peak, in the order of [`PeakOf::index`].
    pub(super) const ALL: [PeakOf; PEAKS] = [
        PeakOf::Speed,
        PeakOf::Accel,
        PeakOf::Jerk,
        PeakOf::Force(0),
        PeakOf::Force(1),
        PeakOf::Force(2),
        PeakOf::Power,
        PeakOf::Rate(0),
        PeakOf::Rate(1),
        PeakOf::Rate(2),
        PeakOf::JointAccel(0),
        PeakOf::JointAccel(1),
        PeakOf::JointAccel(2),
        PeakOf::L,
        PeakOf::NegL,
    ];

    pub(super) fn index(self) -> usize {
        match self {
            PeakOf::Speed => 0,
            PeakOf::Accel => 1,
            PeakOf::Jerk => 2,
            PeakOf::Force(i) => 3 + i,
            PeakOf::Power => 6,
            PeakOf::Rate(i) => 7 + i,
            PeakOf::JointAccel(i) => 10 + i,
            PeakOf::L => 13,
            PeakOf::NegL => 14,
        }
    }
}

/// A figure's derivative: per segment with respect to its per-segment directions, and with
/// respect to the set-wide ones.
#[derive(Clone, Debug)]
pub(super) struct Adjoint {
    pub segments: Vec<[f64; SEGMENT_DIRS]>,
    pub global: Vec<f64>,
    /// How many of the directions are per segment (the rest are set-wide).
    per_segment: usize,
}

impl Adjoint {
    pub(super) fn zeros(segments: usize, per_segment: usize, global: usize) -> Self {
        Adjoint {
            segments: vec![[0.0; SEGMENT_DIRS]; segments],
            global: vec![0.0; global],
            per_segment,
        }
    }

    /// How many of the directions are per segment.
    pub(super) fn per_segment(&self) -> usize {
        self.per_segment
    }

    /// `self += k * eps` for a dual's derivative `eps` of a sample on segment `seg`.
    pub(super) fn add(&mut self, seg: usize, k: f64, eps: &[f64]) {
        let (own, shared) = eps.split_at(self.per_segment);
        for (a, e) in self.segments[seg].iter_mut().zip(own) {
            *a += k * e;
        }
        for (a, e) in self.global.iter_mut().zip(shared) {
            *a += k * e;
        }
    }

    /// `self += k * other`.
    pub(super) fn add_scaled(&mut self, k: f64, other: &Adjoint) {
        for (a, b) in self.segments.iter_mut().zip(&other.segments) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += k * y;
            }
        }
        for (x, y) in self.global.iter_mut().zip(&other.global) {
            *x += k * y;
        }
    }
}

/// A peak: its value, the sample's segment and the derivative there.
#[derive(Clone, Debug)]
pub(super) struct Peak {
    pub value: f64,
    pub segment: usize,
    pub eps: Vec<f64>,
}

/// What the forward pass leaves: the sums and peaks with their derivatives, and T's.
pub(super) struct Figures {
    pub sums: Vec<(f64, Adjoint)>,
    pub peaks: Vec<Peak>,
    /// T and its derivative with respect to the set-wide directions.
    pub duration: (f64, Vec<f64>),
}

type Dual<const N: usize, const F: bool> = Partials<N, F>;

fn constant<const N: usize, const F: bool>(x: f64) -> Dual<N, F> {
    Partials::constant(x)
}

/// `x` with derivative 1 in direction `k`.
fn seed<const N: usize, const F: bool>(x: f64, k: usize) -> Dual<N, F> {
    Partials::seed(x, k)
}

/// `x` with derivative `+1` in direction `plus` and `-1` in `minus`.
fn difference<const N: usize, const F: bool>(x: f64, plus: usize, minus: usize) -> Dual<N, F> {
    let mut d = constant::<N, F>(x);
    d.eps[plus] += 1.0;
    d.eps[minus] -= 1.0;
    d
}

/// `|x|` with derivative `sign(x) dx`, 0 where x is exactly 0 (docs/model.md §13).
#[inline(always)]
pub(super) fn abs<const N: usize, const F: bool>(x: Partials<N, F>) -> Partials<N, F> {
    if x.re > 0.0 {
        x
    } else if x.re < 0.0 {
        -x
    } else {
        Partials::constant(0.0)
    }
}

/// `|v|`, with derivative 0 where v = 0 (its subgradient; a tip at rest).
#[inline(always)]
fn norm<const N: usize, const F: bool>(v: [Dual<N, F>; 3]) -> Dual<N, F> {
    let sq = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if sq.re > 0.0 {
        Real::sqrt(sq)
    } else {
        constant(0.0)
    }
}

/// `max(0, x)^2`.
#[inline(always)]
fn excess_sq<const N: usize, const F: bool>(x: Partials<N, F>) -> Partials<N, F> {
    if x.re > 0.0 {
        x * x
    } else {
        Partials::constant(0.0)
    }
}

/// The penalties' integrands at a sample (docs/model.md §13), each `None` where it is 0,
/// derivative included (most samples): both passes make their duals only where the values say
/// they are not.
///
/// The reach penalty of a sample of length `l`, the arm reaching `lo..hi`.
#[inline(always)]
fn reach_excess<const N: usize, const F: bool>(
    l: Partials<N, F>,
    (lo, hi): (f64, f64),
) -> Option<Partials<N, F>> {
    if l.re - hi > 0.0 || lo - l.re > 0.0 {
        Some(excess_sq(l - Partials::constant(hi)) + excess_sq(Partials::constant(lo) - l))
    } else {
        None
    }
}

/// The phi penalty of a sample of elevation `phi`.
#[inline(always)]
fn phi_excess<const N: usize, const F: bool>(phi: Partials<N, F>) -> Option<Partials<N, F>> {
    if -phi.re > 0.0 || phi.re - PHI_MAX > 0.0 {
        Some(excess_sq(-phi) + excess_sq(phi - Partials::constant(PHI_MAX)))
    } else {
        None
    }
}

/// The limit penalty of a sample's nine limited quantities (in the order of `Limits::all`).
#[inline(always)]
fn limit_excess<const N: usize, const F: bool>(
    limited: [Partials<N, F>; 9],
    limits: &[Option<f64>; 9],
) -> Option<Partials<N, F>> {
    let mut sum = Partials::constant(0.0);
    for (x, lim) in limited.into_iter().zip(limits) {
        if let Some(lim) = *lim {
            sum += excess_sq(abs(x) / Partials::constant(lim) - Partials::constant(1.0));
        }
    }
    if sum.re != 0.0 {
        Some(sum)
    } else {
        None
    }
}

/// A segment's coefficients as duals in the segment directions.
#[inline(always)]
fn segment_constants<const N: usize, const F: bool>(
    seg: &Segment,
    theta0: usize,
) -> SegmentConstants<Dual<N, F>> {
    segment_duals(seg, seed, seed(0.0, theta0))
}

/// A segment's coefficients as duals, coefficient `c` (in [`COEFFICIENT_DIRS`]' order) with
/// value `x` made by `dual(x, c)`, and `theta0` the dual of theta_0 at value 0: one body for
/// the per-sample passes (`dual` seeds direction c) and the time-optimal one (`optimal.rs`:
/// the coefficient's derivatives with respect to the via-points).
#[inline(always)]
pub(super) fn segment_duals<const N: usize, const F: bool>(
    seg: &Segment,
    dual: impl Fn(f64, usize) -> Dual<N, F>,
    theta0: Dual<N, F>,
) -> SegmentConstants<Dual<N, F>> {
    let theta_i = dual(0.0, 0);
    let one = constant::<N, F>(1.0);
    // d sin(theta_i) = cos(theta_i) d theta_i.
    let sin_theta = Partials {
        re: seg.sin_theta,
        eps: theta_i.eps.map(|e| seg.cos_theta * e),
    };
    let cos_theta = Partials {
        re: seg.cos_theta,
        eps: theta_i.eps.map(|e| -seg.sin_theta * e),
    };
    SegmentConstants {
        // theta_i - theta_0.
        theta_start: theta_i.shift(seg.theta_start) - theta0,
        inv_h_theta: one / dual(seg.h_theta, 1),
        sin_theta,
        cos_theta,
        r: std::array::from_fn(|c| dual(seg.r[c], 2 + c)),
        phi_start: dual(seg.phi_start, 6),
        inv_h_phi: one / dual(seg.h_phi, 7),
        l: std::array::from_fn(|c| dual(seg.l[c], 8 + c)),
        l_in_theta: seg.l_in_theta != 0,
    }
}

/// How a set's theta advances with time, as duals in the set-wide directions.
pub(super) enum TimeModel<'a> {
    /// Constant rate (`omega`) or rest-to-rest (`duration`): one parameter.
    Formula {
        code: u32,
        span: f64,
        parameter: f64,
    },
    /// Via-times: the times and `theta_i - theta_0`, their PCHIP slopes.
    ViaTimes {
        times: &'a [f64],
        offsets: &'a [f64],
        slopes: &'a [f64],
    },
}

impl TimeModel<'_> {
    /// How many directions are per segment.
    pub(super) fn per_segment(&self) -> usize {
        match self {
            TimeModel::Formula { .. } => COEFFICIENT_DIRS,
            TimeModel::ViaTimes { .. } => SEGMENT_DIRS,
        }
    }

    /// The direction of theta_0.
    fn theta0(&self) -> usize {
        self.per_segment()
    }

    /// T as a dual.
    #[inline(always)]
    fn duration<const N: usize, const F: bool>(&self) -> Dual<N, F> {
        match *self {
            TimeModel::Formula {
                code,
                span,
                parameter,
            } => {
                let g = COEFFICIENT_DIRS;
                if code == CONSTANT_RATE {
                    difference::<N, F>(span, g + 1, g) / seed(parameter, g + 2)
                } else {
                    seed(parameter, g + 2)
                }
            }
            TimeModel::ViaTimes { times, .. } => seed(times[times.len() - 1], SEGMENT_DIRS + 1),
        }
    }

    /// `theta(t) - theta_0` at time `t` on segment `seg`, as a jet of duals.
    #[inline(always)]
    fn offset<const N: usize, const F: bool>(
        &self,
        seg: usize,
        t: Dual<N, F>,
        duration: Dual<N, F>,
    ) -> Jet<Dual<N, F>> {
        match *self {
            TimeModel::Formula { code, span, .. } => {
                debug_assert!(code == CONSTANT_RATE || code == REST_TO_REST);
                let g = COEFFICIENT_DIRS;
                theta_offset(code, difference(span, g + 1, g), duration, t)
            }
            TimeModel::ViaTimes {
                times,
                offsets,
                slopes,
            } => {
                let (j, p) = (seg, COEFFICIENT_DIRS);
                let t0 = seed::<N, F>(times[j], p);
                let h = seed::<N, F>(times[j + 1], p + 1) - t0;
                let cubic = Cubic(hermite_coefficients(
                    h,
                    seed(offsets[j], p + 2),
                    seed(offsets[j + 1], p + 3),
                    seed(slopes[j], p + 4),
                    seed(slopes[j + 1], p + 5),
                ));
                let zero = constant(0.0);
                let inv_h = constant::<N, F>(1.0) / h;
                cubic.compose(Jet::new((t - t0) * inv_h, inv_h, zero, zero))
            }
        }
    }
}

/// The nine limited quantities of a sample, in the order of `Limits::all`.
#[inline(always)]
fn limited<const N: usize, const F: bool>(k: &Kin<Dual<N, F>>) -> [Dual<N, F>; 9] {
    [
        k.qd[0], k.qd[1], k.qd[2], k.qdd[0], k.qdd[1], k.qdd[2], k.force[0], k.force[1], k.force[2],
    ]
}

/// The peaked figures of a sample, in the order of [`PeakOf::index`], given its number
/// type's `|x|` and `|v|`.
#[inline(always)]
fn peak_figures<T: Real>(
    kin: &Kin<T>,
    abs: impl Fn(T) -> T,
    norm: impl Fn([T; 3]) -> T,
) -> [T; PEAKS] {
    let power = power(kin);
    let l = kin.q[2];
    [
        norm(kin.v),
        norm(kin.a),
        norm(kin.j),
        abs(kin.force[0]),
        abs(kin.force[1]),
        abs(kin.force[2]),
        abs(power),
        abs(kin.qd[0]),
        abs(kin.qd[1]),
        abs(kin.qd[2]),
        abs(kin.qdd[0]),
        abs(kin.qdd[1]),
        abs(kin.qdd[2]),
        l,
        -l,
    ]
}

/// `|v|` of plain numbers, as [`norm`] computes its value.
#[inline(always)]
fn norm_of(v: [f64; 3]) -> f64 {
    let sq = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if sq > 0.0 {
        sq.sqrt()
    } else {
        0.0
    }
}

/// A sample's values alone (what the peaks are found by).
#[inline(always)]
fn values<const N: usize, const F: bool>(k: &Kin<Dual<N, F>>) -> Kin<f64> {
    let re = |v: [Dual<N, F>; 3]| [v[0].re, v[1].re, v[2].re];
    Kin {
        q: re(k.q),
        qd: re(k.qd),
        qdd: re(k.qdd),
        p: re(k.p),
        v: re(k.v),
        a: re(k.a),
        j: re(k.j),
        force: re(k.force),
        sin_cos_phi: (k.sin_cos_phi.0.re, k.sin_cos_phi.1.re),
    }
}

/// Adds `w f` to sum `which`, for a sample on segment `seg` of trapezoid weight `w`.
#[inline(always)]
fn add_weighted<const N: usize, const F: bool>(
    sums: &mut [(f64, Adjoint)],
    which: SumOf,
    seg: usize,
    w: Dual<N, F>,
    f: Dual<N, F>,
) {
    // d(w f) = w df + f dw.
    let (value, adjoint) = &mut sums[which.index()];
    *value += w.re * f.re;
    adjoint.add(seg, 1.0, &(w * f).eps);
}

/// `Q . q_d`.
#[inline(always)]
fn power<T: Real>(kin: &Kin<T>) -> T {
    kin.force[0] * kin.qd[0] + kin.force[1] * kin.qd[1] + kin.force[2] * kin.qd[2]
}

/// The samples of one set as duals of `N` directions.
struct Sampler<'a, const N: usize, const F: bool> {
    set_c: SetConstants<Dual<N, F>>,
    segments: &'a [Segment],
    starts: &'a [u32],
    time: &'a TimeModel<'a>,
    duration: Dual<N, F>,
    samples: usize,
    seg: usize,
    seg_c: SegmentConstants<Dual<N, F>>,
}

impl<'a, const N: usize, const F: bool> Sampler<'a, N, F> {
    fn new(
        plan: &'a Plan,
        set: usize,
        starts: &'a [u32],
        time: &'a TimeModel<'a>,
        samples: usize,
    ) -> Self {
        let header = &plan.headers[set];
        let segments = plan.segments_of(set);
        Sampler {
            set_c: SetConstants {
                plane: seed::<N, F>(header.plane, 12),
                theta0: seed::<N, F>(header.theta0, time.theta0()),
            },
            segments,
            starts,
            time,
            duration: time.duration::<N, F>(),
            samples,
            seg: 0,
            seg_c: segment_constants::<N, F>(&segments[0], time.theta0()),
        }
    }

    /// Sample `k` (visited in increasing order): its segment, trapezoid weight and the time
    /// law's `theta - theta_0` there.
    #[inline(always)]
    fn at(&mut self, k: usize) -> (usize, Dual<N, F>, Jet<Dual<N, F>>) {
        while self
            .starts
            .get(self.seg + 1)
            .is_some_and(|&s| s as usize <= k)
        {
            self.seg += 1;
            self.seg_c = segment_constants::<N, F>(&self.segments[self.seg], self.time.theta0());
        }
        let (w, offset) = self.offset_at(k, self.seg);
        (self.seg, w, offset)
    }

    /// Sample `k`'s trapezoid weight and offset, on segment `seg`.
    #[inline(always)]
    fn offset_at(&self, k: usize, seg: usize) -> (Dual<N, F>, Jet<Dual<N, F>>) {
        let (duration, last) = (self.duration, (self.samples - 1) as f64);
        let t = if k + 1 == self.samples {
            duration
        } else {
            constant::<N, F>(k as f64) * duration / constant(last)
        };
        let dt = duration / constant(last);
        let w = if k == 0 || k + 1 == self.samples {
            dt * constant(0.5)
        } else {
            dt
        };
        (w, self.time.offset(seg, t, duration))
    }

    /// The kinematics of sample `k`, on segment `seg`, out of the order of [`Sampler::at`].
    #[inline(always)]
    fn revisit(&self, arm: &Arm, k: usize, seg: usize) -> Kin<Dual<N, F>> {
        let seg_c = segment_constants::<N, F>(&self.segments[seg], self.time.theta0());
        let (_, offset) = self.offset_at(k, seg);
        kinematics_of(&self.set_c, &seg_c, arm, offset)
    }

    /// The kinematics at an offset from [`Sampler::at`] (on its segment).
    #[inline(always)]
    fn kinematics(&self, arm: &Arm, offset: Jet<Dual<N, F>>) -> Kin<Dual<N, F>> {
        kinematics_of(&self.set_c, &self.seg_c, arm, offset)
    }
}

/// The forward pass over the `samples` samples of valid set `set`, in duals: the sums and the
/// peaks with their derivatives. Each sample's sums are differentiated; a peak only at the
/// sample that attains it, found by value and evaluated again in duals after the loop (the
/// dual pass then needs no Cartesian acceleration or jerk, which only the peaks take).
#[inline(always)] // into `grad::forward`'s two paths (`grad::forward_avx2`)
pub(super) fn figures<const N: usize, const F: bool>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    time: &TimeModel<'_>,
) -> Figures {
    let segments = plan.segments_of(set);
    let per_segment = time.per_segment();
    let global = N - per_segment;
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(plan, set, samples, &mut starts);
    let reach = arm.reach();
    let limits = arm.limits.all();
    let limited_any = limits.iter().any(Option::is_some);
    let mut sums: Vec<(f64, Adjoint)> =
        vec![(0.0, Adjoint::zeros(segments.len(), per_segment, global)); SUMS];
    // (value, sample, segment)
    let mut peaks = [(f64::NEG_INFINITY, 0usize, 0usize); PEAKS];
    let mut sampler = Sampler::<N, F>::new(plan, set, &starts, time, samples);
    for k in 0..samples {
        let (seg, w, offset) = sampler.at(k);
        let kin = sampler.kinematics(arm, offset);
        let (phi, l) = (kin.q[1], kin.q[2]);
        let v = values(&kin);
        // A function, not a closure: a closure is compiled without the caller's target
        // features (AVX2).
        add_weighted(&mut sums, SumOf::Path, seg, w, norm(kin.v));
        add_weighted(&mut sums, SumOf::Energy, seg, w, abs(power(&kin)));
        for i in 0..3 {
            add_weighted(
                &mut sums,
                SumOf::ForceSq(i),
                seg,
                w,
                kin.force[i] * kin.force[i],
            );
        }
        if let Some(reach) = reach_excess(l, reach) {
            add_weighted(&mut sums, SumOf::Reach, seg, w, reach);
        }
        if let Some(phi_pen) = phi_excess(phi) {
            add_weighted(&mut sums, SumOf::Phi, seg, w, phi_pen);
        }
        if limited_any {
            if let Some(limit_pen) = limit_excess(limited(&kin), &limits) {
                add_weighted(&mut sums, SumOf::Limit, seg, w, limit_pen);
            }
        }
        // The peaks by value; each is differentiated at its sample after the loop.
        for (i, f) in peak_figures(&v, f64::abs, norm_of).into_iter().enumerate() {
            // The first sample that attains the peak (docs/model.md §13).
            if f > peaks[i].0 {
                peaks[i] = (f, k, seg);
            }
        }
    }
    // A loop, not closures, so that the duals at the peaks' samples keep the target features.
    let mut out = Vec::with_capacity(PEAKS);
    for (i, &(value, k, seg)) in peaks.iter().enumerate() {
        let kin = sampler.revisit(arm, k, seg);
        let f = peak_figures(&kin, abs, norm)[i];
        out.push(Peak {
            value,
            segment: seg,
            eps: f.eps.to_vec(),
        });
    }
    let peaks = out;
    let duration = sampler.duration;
    Figures {
        sums,
        peaks,
        duration: (duration.re, duration.eps[per_segment..].to_vec()),
    }
}

/// The columns of the dense Jacobians: q, P, Q.
pub(super) const COLUMNS: usize = 9;

/// Every sample's q, P and Q as duals (the segment and set-wide directions): `each(k, seg,
/// columns)` in sample order.
pub(super) fn columns<const N: usize, const F: bool>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    time: &TimeModel<'_>,
    mut each: impl FnMut(usize, usize, &[Dual<N, F>; COLUMNS]),
) {
    let segments = plan.segments_of(set);
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(plan, set, samples, &mut starts);
    let mut sampler = Sampler::<N, F>::new(plan, set, &starts, time, samples);
    for k in 0..samples {
        let (seg, _, offset) = sampler.at(k);
        let kin = sampler.kinematics(arm, offset);
        let cols = [
            kin.q[0],
            kin.q[1],
            kin.q[2],
            kin.p[0],
            kin.p[1],
            kin.p[2],
            kin.force[0],
            kin.force[1],
            kin.force[2],
        ];
        each(k, seg, &cols);
    }
}

//! The time-optimal law (docs/model.md §12): the fastest theta(t) along a set's path that keeps
//! the arm's limits, by TOPP-RA (Pham and Pham, IEEE T-RO 34(3), 2018) with theta itself as the
//! path parameter.
//!
//! With `x = theta_d^2` and `u = theta_dd`, every limit at a path point is linear in `(u, x)`
//! (`lo <= alpha u + beta x <= hi`, a row); on each grid interval u is constant and
//! `x_{k+1} = x_k + 2 (s_{k+1} - s_k) u_k`. The limits are imposed at both ends of every
//! interval (the "interpolation" discretization), the backward pass computes the controllable
//! sets `K_k` (each the projection onto x of a two-variable polygon), and the
//! forward pass takes the largest u that stays controllable. Each two-variable linear program
//! is solved exactly by walking the breakpoints of the polygon's boundary (no LP solver).

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Result};
use crate::eval::{kinematics, kinematics_of, locate, Kin, SegmentConstants, SetConstants};
use crate::jet::Jet;
use crate::layout::{Segment, SetHeader};
use crate::real::Real;
use crate::time::{TimeOptimal, TimePiece};
use wide::f64x4;

/// A number the solver runs on: `f64` for profiles, dual numbers for the duration's derivative
/// (`crate::grad`, docs/model.md §13). Every decision (a comparison, a branch) is taken on the
/// value, so the duals follow the f64 solve's branches and differentiate the pieces it took.
pub(crate) trait Num: Real + PartialEq + Default + std::fmt::Debug {
    /// The value.
    fn re(self) -> f64;
    /// `f64::min` (the other where one is NaN).
    fn min(self, o: Self) -> Self;
    /// `f64::max`.
    fn max(self, o: Self) -> Self;
    fn abs(self) -> Self;
    /// `sqrt`, with derivative 0 at 0 (where a squared rate sits at its bound 0: a constant).
    fn sqrt0(self) -> Self;
}

impl Num for f64 {
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt0(self) -> Self {
        f64::sqrt(self)
    }
}

/// `lo <= alpha u + beta x <= hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row<T> {
    alpha: T,
    beta: T,
    lo: T,
    hi: T,
}

/// The path's data at one point (docs/model.md §12): `q'`, `q''`, and the force coefficients
/// `Q = a u + b x + c`.
///
/// `T` is `f64` but where the gradients run the solver on dual numbers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathPoint<T = f64> {
    /// dq/dtheta.
    pub qp: [T; 3],
    /// d2q/dtheta2.
    pub qpp: [T; 3],
    /// `M q'`.
    pub a: [T; 3],
    /// `Q(q, q', q'') - c`.
    pub b: [T; 3],
    /// `Q(q, 0, 0)` (gravity).
    pub c: [T; 3],
}

/// The path's data at theta offset `s` on a segment, in a scalar or in lanes (one body for
/// both): `[q', q'', M q', Q(q, q', q'') - c, c]`, [`PathPoint`]'s fields in order.
#[inline(always)]
fn path_terms<T: Real>(header: &SetHeader, seg: &Segment, arm: &Arm, s: T) -> [[T; 3]; 5] {
    let (one, zero) = (T::splat(1.0), T::splat(0.0));
    // theta_d = 1, theta_dd = 0: the rates are q' and the accelerations q''.
    terms_of(
        &kinematics(header, seg, arm, Jet::new(s, one, zero, zero)),
        arm,
    )
}

/// [`path_terms`] from the kinematics at theta_d = 1, theta_dd = 0.
#[inline(always)]
fn terms_of<T: Real>(k: &Kin<T>, arm: &Arm) -> [[T; 3]; 5] {
    let zero = T::splat(0.0);
    // phi's sine and cosine as the forces took them (no second trigonometric call).
    let (sp, cp) = k.sin_cos_phi;
    let l = k.q[2];
    let c = arm.forces_sc(sp, cp, l, [zero; 3], [zero; 3]);
    let mq = arm.forces_sc(sp, cp, l, [zero; 3], k.qd);
    [
        k.qd,
        k.qdd,
        std::array::from_fn(|i| mq[i] - c[i]),
        std::array::from_fn(|i| k.force[i] - c[i]),
        c,
    ]
}

impl PathPoint {
    /// The path at theta offset `s` (theta - theta_0) on segment `seg`.
    pub fn at(header: &SetHeader, seg: &Segment, arm: &Arm, s: f64) -> Self {
        let [qp, qpp, a, b, c] = path_terms(header, seg, arm, s);
        PathPoint { qp, qpp, a, b, c }
    }

    /// [`PathPoint::at`] at four offsets on one segment at once, in `f64x4` lanes (the
    /// evaluator's kernel: the same formulas, its lanes' atan within a few ulp of libm's).
    fn at_four(header: &SetHeader, seg: &Segment, arm: &Arm, s: [f64; 4]) -> [Self; 4] {
        let [qp, qpp, a, b, c] = path_terms(header, seg, arm, f64x4::from(s));
        // Loops, not nested `map`s: those were left calls, and the lanes went through memory.
        let mut out = [PathPoint::default(); 4];
        for i in 0..3 {
            let lanes = [qp[i], qpp[i], a[i], b[i], c[i]].map(f64x4::to_array);
            for (j, p) in out.iter_mut().enumerate() {
                p.qp[i] = lanes[0][j];
                p.qpp[i] = lanes[1][j];
                p.a[i] = lanes[2][j];
                p.b[i] = lanes[3][j];
                p.c[i] = lanes[4][j];
            }
        }
        out
    }

    /// The path at theta offset `s` (theta - theta_0) on a segment given by its constants in
    /// any scalar (the gradients' duals).
    pub(crate) fn of<T: Real>(
        set: &SetConstants<T>,
        seg: &SegmentConstants<T>,
        arm: &Arm,
        s: T,
    ) -> PathPoint<T> {
        let one = T::splat(1.0);
        let k = kinematics_of(
            set,
            seg,
            arm,
            Jet::new(s, one, T::splat(0.0), T::splat(0.0)),
        );
        let [qp, qpp, a, b, c] = terms_of(&k, arm);
        PathPoint { qp, qpp, a, b, c }
    }
}

// The solver's own methods, private: the public `PathPoint` is its f64 instance.
#[allow(private_bounds)]
impl<T: Num> PathPoint<T> {
    /// The velocity limits, times `scale`, as a bound on x (infinite without one).
    fn x_max(&self, arm: &Arm, scale: T) -> T {
        // theta_d = theta's rate limit at most (required), which is finite; a bound on x
        // beyond X_CAP (theta_d 1e15 rad/s) is left there, so the walk never starts at an
        // infinite or overflowing x (a huge limit over a tiny q').
        let mut x = T::splat(X_CAP);
        for (v, qp) in arm.limits.velocity.iter().zip(self.qp) {
            if let Some(v) = *v {
                if qp.re() != 0.0 {
                    let v = scale.scale(v);
                    x = x.min((v / qp) * (v / qp));
                }
            }
        }
        x
    }

    /// The limits (times `scale`) at this point alone, on `(u, x)`.
    fn alone(&self, arm: &Arm, scale: T) -> Stage<T> {
        let mut st = Stage::new(T::splat(0.0), self.x_max(arm, scale));
        self.add_to(arm, &mut st, T::splat(0.0), scale);
        st
    }

    /// Whether some `(u, x >= 0)` keeps the limits (times `scale`) at this point alone.
    fn keepable(&self, arm: &Arm, scale: T) -> bool {
        self.alone(arm, scale).x_range().is_some()
    }

    /// The acceleration and force limits, times `scale`, into `st`, on `(u, x)`, or with
    /// `shift = 2 d` on `(u, x + 2 d u)` (the right end of an interval of length d, in the
    /// start's x).
    #[inline]
    fn add_to(&self, arm: &Arm, st: &mut Stage<T>, shift: T, scale: T) {
        for i in 0..3 {
            if let Some(amax) = arm.limits.acceleration[i] {
                let amax = scale.scale(amax);
                st.push(&Row {
                    alpha: self.qp[i] + shift * self.qpp[i],
                    beta: self.qpp[i],
                    lo: -amax,
                    hi: amax,
                });
            }
            if let Some(qmax) = arm.limits.force[i] {
                let qmax = scale.scale(qmax);
                st.push(&Row {
                    alpha: self.a[i] + shift * self.b[i],
                    beta: self.b[i],
                    lo: -qmax - self.c[i],
                    hi: qmax - self.c[i],
                });
            }
        }
    }
}

/// A time-optimal profile: the grid, the squared rate there, and the theta(t) pieces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile {
    /// Grid points as theta offsets `s_k = theta_k - theta_0` (rad), k = 0..=N'.
    pub grid: Vec<f64>,
    /// `x_k = theta_d(s_k)^2`.
    pub x: Vec<f64>,
    /// `u_k = theta_dd` on interval k.
    pub u: Vec<f64>,
    /// The controllable sets `K_k = [lo, hi]` of x.
    pub controllable: Vec<[f64; 2]>,
    /// Time at each grid point (s).
    pub t: Vec<f64>,
    /// theta(t), one piece per interval.
    pub pieces: Vec<TimePiece>,
    /// The minimal duration `t_N` (s).
    pub duration: f64,
    /// The factor each interval's limits were tightened by so that they hold along the whole
    /// interval (1 where the grid points alone keep them; all 1 without certification).
    pub scale: Vec<f64>,
}

/// The grid: `grid` uniform intervals over `[0, span]` with every knot added (a knot within
/// 1e-12 of the span of a grid point replaces it), each interval with the segment it lies on.
/// A segment that holds fewer than [`MIN_INSIDE`] uniform points is split evenly into
/// `MIN_INSIDE + 1` intervals instead, so that the certification's bound has the points it fits
/// (docs/model.md §12).
///
/// `knots` are the segments' starts but the first's (`theta_i - theta_0`, i = 1..n-1), in any
/// scalar; the choices are taken on their values.
pub(crate) fn build_grid<T: Num>(
    segments: &[Segment],
    knots: impl Iterator<Item = T>,
    span: T,
    grid: usize,
) -> (Vec<T>, Vec<u32>) {
    let tol = 1e-12 * span.re();
    let uniform = |i: usize| {
        if i == grid {
            span
        } else {
            span.scale(i as f64) / T::splat(grid as f64)
        }
    };
    // The segments' ends: 0, the knots, the span.
    let mut ends = vec![uniform(0)];
    ends.extend(knots);
    ends.push(span);
    let mut s = Vec::with_capacity(grid + (MIN_INSIDE + 1) * ends.len());
    let mut i = 0;
    for w in ends.windows(2) {
        let (a, b) = (w[0], w[1]);
        s.push(a);
        let first = s.len();
        while i <= grid && uniform(i).re() <= a.re() + tol {
            i += 1;
        }
        while i <= grid && uniform(i).re() < b.re() - tol {
            s.push(uniform(i));
            i += 1;
        }
        if s.len() - first < MIN_INSIDE {
            s.truncate(first);
            let parts = (MIN_INSIDE + 1) as f64;
            s.extend((1..=MIN_INSIDE).map(|k| a + (b - a).scale(k as f64 / parts)));
        }
    }
    s.push(span);
    let mut seg_of = Vec::with_capacity(s.len() - 1);
    seg_of.extend(
        s[..s.len() - 1]
            .iter()
            .map(|x| locate(segments, x.re()) as u32),
    );
    (s, seg_of)
}

/// The fewest grid points inside a segment ([`build_grid`]): every interval then has a
/// neighbour on its segment, so the certification fits a cubic through four points, and spans
/// at most an eighth of the segment (with 3, a quarter, 2 of 40 generated sets of 40 and 60
/// via-points at grid 50 still broke a limit by up to 1.7% between the points the fit sees;
/// with 7, none: `tests/time_laws.rs`).
const MIN_INSIDE: usize = 7;

/// The largest x the walk considers (see [`PathPoint::x_max`]).
const X_CAP: f64 = 1e30;

/// The most lines a stage holds: acceleration and force rows at both ends (2 x 6) and the
/// controllable set of the next grid point.
const MAX_LINES: usize = 13;

/// A row solved for u: `p x + lo <= u <= p x + hi` (both bounds share the slope).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Line<T> {
    p: T,
    lo: T,
    hi: T,
}

impl<T: Num> Line<T> {
    /// Row `lo <= alpha u + beta x <= hi` with `alpha != 0`.
    fn of(r: &Row<T>) -> Self {
        let inv = T::splat(1.0) / r.alpha;
        let (a, b) = (r.lo * inv, r.hi * inv);
        let p = -r.beta * inv;
        if r.alpha.re() > 0.0 {
            Line { p, lo: a, hi: b }
        } else {
            Line { p, lo: b, hi: a }
        }
    }
}

/// One interval's limits on `(u, x_k)`: lines for u, and bounds on x alone.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Stage<T> {
    lines: [Line<T>; MAX_LINES],
    count: usize,
    x_lo: T,
    x_hi: T,
    /// False if a row without u can never be met (`0 * u + 0 * x` outside its bounds).
    ok: bool,
}

impl<T: Num> Stage<T> {
    /// No lines yet, x within `[x_lo, x_hi]`.
    fn new(x_lo: T, x_hi: T) -> Self {
        Stage {
            x_lo,
            x_hi,
            ok: true,
            ..Stage::default()
        }
    }

    /// Adds a row: a line for u, or (`alpha = 0`) bounds on x.
    #[inline]
    fn push(&mut self, r: &Row<T>) {
        if r.alpha.re() != 0.0 {
            self.lines[self.count] = Line::of(r);
            self.count += 1;
        } else if r.beta.re() > 0.0 {
            self.x_lo = self.x_lo.max(r.lo / r.beta);
            self.x_hi = self.x_hi.min(r.hi / r.beta);
        } else if r.beta.re() < 0.0 {
            self.x_lo = self.x_lo.max(r.hi / r.beta);
            self.x_hi = self.x_hi.min(r.lo / r.beta);
        } else if !(r.lo.re() <= 0.0 && 0.0 <= r.hi.re()) {
            self.ok = false;
        }
    }

    fn lines(&self) -> &[Line<T>] {
        &self.lines[..self.count]
    }

    /// The range of x for which some u satisfies every line, within the x bounds; `None` if
    /// empty.
    ///
    /// Each line bounds u from both sides with one slope; the feasible x are those where the
    /// highest lower bound is below the lowest upper one, a concave condition, so from each
    /// end the walk jumps to where the violating pair of lines cross, until no pair is
    /// violated (a few steps: each lands on a breakpoint of the polygon's boundary).
    fn x_range(&self) -> Option<[T; 2]> {
        if !self.ok || self.x_lo.re() > self.x_hi.re() {
            return None;
        }
        let hi = walk(self.lines(), self.x_hi, -1.0)?;
        let lo = walk(self.lines(), self.x_lo, 1.0)?;
        (lo.re() <= hi.re()).then_some([lo, hi])
    }
}

/// `(max lower, its line, min upper, its line)` of u at x.
#[inline]
fn u_bounds<T: Num>(lines: &[Line<T>], x: T) -> (T, usize, T, usize) {
    let (mut lo, mut lo_i) = (T::splat(f64::NEG_INFINITY), 0);
    let (mut hi, mut hi_i) = (T::splat(f64::INFINITY), 0);
    for (i, l) in lines.iter().enumerate() {
        let (a, b) = (l.p * x + l.lo, l.p * x + l.hi);
        if a.re() > lo.re() {
            lo = a;
            lo_i = i;
        }
        if b.re() < hi.re() {
            hi = b;
            hi_i = i;
        }
    }
    (lo, lo_i, hi, hi_i)
}

/// Slack allowed between two bounds (relative to the terms that form them): rounding of
/// the crossing points.
const SLACK: f64 = 1e-12;

fn feasible(lo: f64, hi: f64) -> bool {
    lo <= hi + SLACK * (1.0 + lo.abs().max(hi.abs()))
}

/// Whether the highest lower bound on u at x (line j) is below the lowest upper one (line i),
/// up to the rounding of lines that can be steep: a row whose alpha nearly cancels (at the
/// right end of an interval, `alpha + 2 d beta`) has a slope of 1e5 and more, and its value
/// at a crossing point computed in f64 is off by slope * x * eps.
fn meets<T: Num>(lines: &[Line<T>], x: T, (lo, j, hi, i): (T, usize, T, usize)) -> bool {
    let (lo, hi, x) = (lo.re(), hi.re(), x.re());
    if lo <= hi {
        return true;
    }
    let (li, lj) = (&lines[i], &lines[j]);
    let (pi, pj) = (li.p.re(), lj.p.re());
    let scale = 1.0 + (pi * x).abs() + (pj * x).abs() + li.hi.re().abs() + lj.lo.re().abs();
    lo <= hi + SLACK * scale
}

/// From `x` (an end of the allowed range) towards the other end (`dir` -1: down, +1: up), the
/// first x where the lines can be met.
fn walk<T: Num>(lines: &[Line<T>], mut x: T, dir: f64) -> Option<T> {
    for _ in 0..2 * lines.len() + 2 {
        let bounds = u_bounds(lines, x);
        if meets(lines, x, bounds) {
            return Some(x);
        }
        // The pair (upper i, lower j) is violated: p_j x + lo_j > p_i x + hi_i. It holds where
        // (p_j - p_i) x <= hi_i - lo_j, which lies towards `dir` only if the slopes allow.
        let (_, j, _, i) = bounds;
        let dp = lines[j].p - lines[i].p;
        if dp.re() * dir >= 0.0 {
            return None;
        }
        let next = (lines[i].hi - lines[j].lo) / dp;
        if (next.re() - x.re()) * dir <= 0.0 || !next.re().is_finite() {
            return None;
        }
        x = next;
    }
    None
}

/// The path data at every grid point: `start[k]` at s_k on interval k's segment, `end[k]` at
/// s_{k+1} on the same segment (its left limit there; the same point as `start[k + 1]` but
/// at a knot).
fn path_data(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    s: &[f64],
    seg_of: &[u32],
    (start, end): (&mut Vec<PathPoint>, &mut Vec<PathPoint>),
) {
    let n = seg_of.len();
    at_points(header, segments, arm, |k| s[k + 1], seg_of, end);
    start.clear();
    for k in 0..n {
        let p = if k > 0 && seg_of[k - 1] == seg_of[k] {
            end[k - 1]
        } else {
            PathPoint::at(header, &segments[seg_of[k] as usize], arm, s[k])
        };
        start.push(p);
    }
}

/// `out[k]` = the path at theta offset `at(k)` on segment `seg_of[k]`, for every k: four
/// points of a segment at a time ([`PathPoint::at_four`]), the rest of its run one by one.
fn at_points(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    at: impl Fn(usize) -> f64,
    seg_of: &[u32],
    out: &mut Vec<PathPoint>,
) {
    out.clear();
    let mut k = 0;
    while k < seg_of.len() {
        let g = seg_of[k];
        let seg = &segments[g as usize];
        let run = seg_of[k..].iter().take_while(|&&h| h == g).count();
        let mut j = 0;
        while j + 4 <= run {
            let s = std::array::from_fn(|i| at(k + j + i));
            out.extend(PathPoint::at_four(header, seg, arm, s));
            j += 4;
        }
        out.extend((j..run).map(|i| PathPoint::at(header, seg, arm, at(k + i))));
        k += run;
    }
}

/// A thread's working memory for [`profile`], kept between sets: a set at grid 1000 needs
/// about 600 KB, which fresh allocations would map and fault in page by page every time.
#[derive(Default)]
struct Scratch {
    start: Vec<PathPoint>,
    end: Vec<PathPoint>,
    mid: Vec<PathPoint>,
    stages: Vec<Stage<f64>>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
}

/// Interval k's limits (times `scale`) on `(u, x_k)` into `st`: those at s_k, and those at
/// s_{k+1} on `(u, x_k + 2 d u)`, with the velocity limits at s_k as bounds on x_k; returns the
/// velocity bound at s_{k+1} (for the controllable-set line).
fn stage<T: Num>(
    arm: &Arm,
    (start, end): (&PathPoint<T>, &PathPoint<T>),
    d: T,
    scale: T,
    st: &mut Stage<T>,
) -> T {
    st.count = 0;
    st.ok = true;
    st.x_lo = T::splat(0.0);
    st.x_hi = start.x_max(arm, scale);
    start.add_to(arm, st, T::splat(0.0), scale);
    end.add_to(arm, st, d.scale(2.0), scale);
    end.x_max(arm, scale)
}

/// The most times a profile is solved again with tightened intervals. Each round tightens an
/// interval by twice the excess it showed ([`OVERSHOOT`]); one round certifies nearly every
/// set seen, a second the rest (docs/model.md §12).
const MAX_ROUNDS: usize = 16;

/// An interval is certified when its bound is at most `1 + CERTIFY_TOL` of every limit: the
/// rounding of the figures themselves, far inside the verdict's own tolerance
/// ([`crate::limits::LIMIT_RTOL`]).
const CERTIFY_TOL: f64 = 1e-10;

/// The most an interval's scale falls in one round (to this share of its last). Where the
/// excess is large (a coarse grid over a winding path) [`needed_scale`]'s linear step goes to 0
/// or below, and an interval at scale 0 cannot be crossed at all: a set that some timing keeps
/// within its limits came out infeasible (25 generated via-points on a grid of 50). Rounds go
/// on from the floor instead.
const SCALE_FLOOR: f64 = 0.25;

/// How many times its excess an interval over its limits is tightened by in a round.
const OVERSHOOT: f64 = 2.0;

/// The share of the fitted polynomial's quadratic and cubic coefficients added to its extreme
/// as a margin for the higher terms the points cannot see ([`interval_peak`]): on a grid of
/// 1000 each term is about 1/100 of the one before.
const CUBIC_MARGIN: f64 = 0.05;

/// A scalar or four lanes of them: the fit of [`interval_peak`] runs on both, one body, so a
/// lane's figure is the scalar's bit for bit.
pub(crate) trait Lanes:
    Copy + std::ops::Add<Output = Self> + std::ops::Sub<Output = Self> + std::ops::Mul<Output = Self>
{
    fn splat(x: f64) -> Self;
    fn abs(self) -> Self;
}

impl Lanes for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

impl Lanes for f64x4 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64x4::abs(self)
    }
}

/// The cubic `p = f0 + b1 tau + c1 tau^2 + d tau^3` through a quantity's values at an
/// interval's start, midpoint and end (`tau` 0, 1/2, 1) and, with `n = (tau_n, f_n, k)`, a
/// neighbouring grid point (else the quadratic, `d = 0`; `k = 1 / (tau_n (tau_n - 1/2)
/// (tau_n - 1))`), with [`CUBIC_MARGIN`] of its quadratic and cubic coefficients:
/// `(b1, c1, d, margin)`.
#[inline(always)]
fn cubic_fit<T: Lanes>(f0: T, fm: T, f1: T, n: Option<(T, T, T)>) -> (T, T, T, T) {
    // The quadratic through tau = 0, 1/2, 1: f0 + b tau + c tau^2.
    let b = T::splat(-3.0) * f0 + T::splat(4.0) * fm - f1;
    let c = T::splat(2.0) * (f0 - T::splat(2.0) * fm + f1);
    // The cubic's term d tau (tau - 1/2) (tau - 1) through (tau_n, f_n).
    let d = n.map_or(T::splat(0.0), |(tn, fn_, k)| {
        (fn_ - (f0 + tn * (b + tn * c))) * k
    });
    let (b1, c1) = (b + T::splat(0.5) * d, c - T::splat(1.5) * d);
    let margin = T::splat(CUBIC_MARGIN) * (c.abs() + d.abs());
    (b1, c1, d, margin)
}

/// The crude bound `(|f0| + |b1| + |c1| + |d| + margin) inv` of [`cubic_fit`]'s cubic on
/// `[0, 1]`, a ratio to the limit.
#[inline(always)]
fn crude_bound<T: Lanes>(f0: T, (b1, c1, d, margin): (T, T, T, T), inv: T) -> T {
    (f0.abs() + b1.abs() + c1.abs() + d.abs() + margin) * inv
}

/// An upper bound of `|f|` on an interval from its values at the ends, the midpoint and, where
/// the interval's segment goes on, a neighbouring grid point `(tau_n, f_n)` (in units of the
/// interval from its start: beyond 1, or below 0). Through four points the cubic `p`, through
/// three the quadratic ([`cubic_fit`]); its largest `|p|` on `[0, 1]` plus [`CUBIC_MARGIN`] of
/// its quadratic and cubic coefficients, for the terms the points cannot see. The cubic is
/// needed where the quantity turns inside the interval (its curvature small against its third
/// derivative): there a quadratic, and a margin in proportion to its curvature, missed an
/// excess of 4e-7.
///
/// Returned times `inv` (the reciprocal limit): a ratio to the limit. `n` carries
/// `(tau_n, f_n, 1 / (tau_n (tau_n - 1/2) (tau_n - 1)))`. A quantity whose crude bound
/// `|f0| + |b| + |c| + |d|` is within its limit (most of the nine on an interval) is answered
/// by that, without the extremes.
fn interval_peak<T: Num + Lanes>(f0: T, fm: T, f1: T, n: Option<(T, T, T)>, inv: f64) -> T {
    let fit = cubic_fit(f0, fm, f1, n);
    let crude = crude_bound(f0, fit, <T as Real>::splat(inv));
    if crude.re() <= 1.0 {
        return crude;
    }
    let (b1, c1, d, margin) = fit;
    let p = |t: T| f0 + t * (b1 + t * (c1 + t * d));
    let mut peak = Num::max(Num::abs(f0), Num::abs(f1));
    // Extremes inside: the roots of p' = b1 + 2 c1 tau + 3 d tau^2 in (0, 1).
    let mut inside = |t: T| {
        if t.re() > 0.0 && t.re() < 1.0 {
            peak = Num::max(peak, Num::abs(p(t)));
        }
    };
    if d.re() == 0.0 {
        if c1.re() != 0.0 {
            inside(-b1 / c1.scale(2.0));
        }
    } else {
        let disc = c1 * c1 - d.scale(3.0) * b1;
        if disc.re() >= 0.0 {
            let r = disc.sqrt0();
            inside((-c1 + r) / d.scale(3.0));
            inside((-c1 - r) / d.scale(3.0));
        }
    }
    (peak + margin).scale(inv)
}

/// The reciprocals of the nine limits in [`crate::limits::LIMIT_NAMES`] order, 0 where a
/// limit is not given (a finite figure times 0 counts for nothing): [`interval_ratios`]
/// multiplies by them, where dividing by each limit was a tenth of a certified profile's time.
fn reciprocal_limits(arm: &Arm) -> [f64; 9] {
    arm.limits.all().map(|l| l.map_or(0.0, |l| 1.0 / l))
}

/// An interval's path at its start, midpoint and end, and a neighbouring grid point on its
/// segment with its tau (`S`, in the interval's units from its start), if there is one.
type Interval<'a, T, S> = ([&'a PathPoint<T>; 3], Option<(&'a PathPoint<T>, S)>);

/// Per limit (in [`crate::limits::LIMIT_NAMES`] order), `(peak, ends)`: a bound of
/// `|value| / limit` over the whole of an interval ([`interval_peak`]) and its larger value at
/// the two ends, where the limits are imposed; from the path at the interval's start, midpoint
/// and end and at `next` (a neighbouring grid point on its segment and its tau), the squared
/// rates at its ends and its u; `inv` from [`reciprocal_limits`]. Along the interval u is
/// constant and x is linear in theta, so each limited quantity is a smooth function of theta
/// there (squared for the velocities, whose square root is not smooth where x starts from 0).
///
/// Only the quantities `check` marks are bounded (the others, which [`crude_bounds`] found
/// within their limits, are `(0, 0)`).
fn interval_ratios<T: Num + Lanes>(
    inv: &[f64; 9],
    (points, next): Interval<'_, T, T>,
    (x0, x1): (T, T),
    u: T,
    check: [bool; 9],
) -> [(T, T); 9] {
    let zero = <T as Real>::splat(0.0);
    // x is linear in theta along the interval, and so extended to the neighbouring point.
    let x = [x0, (x0 + x1).scale(0.5), x1];
    let xn = next.map_or(zero, |(_, tn)| x0 + (x1 - x0) * tn);
    let mut ratios = [(zero, zero); 9];
    let ends = |f0: T, f1: T| Num::max(Num::abs(f0), Num::abs(f1));
    // Generic, not `dyn`: each quantity's three lines inline into the bound.
    let k = next.map_or(zero, |(_, tn)| {
        <T as Real>::splat(1.0) / (tn * tn.shift(-0.5) * tn.shift(-1.0))
    });
    for i in 0..3 {
        if check[i] {
            let g = |p: &PathPoint<T>, x: T| p.qp[i] * p.qp[i] * x;
            let [g0, gm, g1] = std::array::from_fn(|j| g(points[j], x[j]));
            // Of the squares, against the squared limit.
            let sq = interval_peak(
                g0,
                gm,
                g1,
                next.map(|(p, tn)| (tn, g(p, xn), k)),
                inv[i] * inv[i],
            );
            ratios[i] = (
                Num::max(sq, zero).sqrt0(),
                ends(g0, g1).sqrt0().scale(inv[i]),
            );
        }
        if check[3 + i] {
            let f = |p: &PathPoint<T>, x: T| p.qp[i] * u + p.qpp[i] * x;
            let [f0, fm, f1] = std::array::from_fn(|j| f(points[j], x[j]));
            let n = next.map(|(p, tn)| (tn, f(p, xn), k));
            ratios[3 + i] = (
                interval_peak(f0, fm, f1, n, inv[3 + i]),
                ends(f0, f1).scale(inv[3 + i]),
            );
        }
        if check[6 + i] {
            let q = |p: &PathPoint<T>, x: T| p.a[i] * u + p.b[i] * x + p.c[i];
            let [f0, fm, f1] = std::array::from_fn(|j| q(points[j], x[j]));
            let n = next.map(|(p, tn)| (tn, q(p, xn), k));
            ratios[6 + i] = (
                interval_peak(f0, fm, f1, n, inv[6 + i]),
                ends(f0, f1).scale(inv[6 + i]),
            );
        }
    }
    ratios
}

/// Which of the nine quantities of [`interval_ratios`] may exceed their limits on an interval:
/// those whose crude bound ([`crude_bound`]) is above 1. The three joints of a kind go in three
/// lanes of an `f64x4` (velocity squared, acceleration, force), through the scalar's own
/// operations in its order, so a lane's bound is the scalar's bit for bit and the profile does
/// not depend on this screen; most quantities pass it and are not bounded one by one (it
/// halved the certification's checks: docs/model.md §12).
fn crude_bounds<T: Num>(
    inv: &[f64; 9],
    (points, next): Interval<'_, T, f64>,
    (x0, x1): (f64, f64),
    u: f64,
) -> [bool; 9] {
    let lanes = |v: [f64; 3]| f64x4::from([v[0], v[1], v[2], 0.0]);
    let values = |v: [T; 3]| lanes([v[0].re(), v[1].re(), v[2].re()]);
    let x = [x0, 0.5 * (x0 + x1), x1];
    let xn = next.map_or(0.0, |(_, tn)| x0 + (x1 - x0) * tn);
    let k = next.map_or(0.0, |(_, tn)| 1.0 / (tn * (tn - 0.5) * (tn - 1.0)));
    let (xs, un) = (x.map(f64x4::splat), f64x4::splat(u));
    let velocity = |p: &PathPoint<T>, x: f64x4| values(p.qp) * values(p.qp) * x;
    let accel = |p: &PathPoint<T>, x: f64x4| values(p.qp) * un + values(p.qpp) * x;
    let force = |p: &PathPoint<T>, x: f64x4| values(p.a) * un + values(p.b) * x + values(p.c);
    let inv_v = [inv[0] * inv[0], inv[1] * inv[1], inv[2] * inv[2]];
    // Generic, not `dyn`: each kind's value inlines into the fit.
    fn bound<T>(
        f: impl Fn(&PathPoint<T>, f64x4) -> f64x4,
        (points, next): Interval<'_, T, f64>,
        (xs, xn, k): ([f64x4; 3], f64, f64),
        inv: f64x4,
    ) -> [f64; 4] {
        let [f0, fm, f1] = std::array::from_fn(|j| f(points[j], xs[j]));
        let n = next.map(|(p, tn)| (f64x4::splat(tn), f(p, f64x4::splat(xn)), f64x4::splat(k)));
        crude_bound(f0, cubic_fit(f0, fm, f1, n), inv).to_array()
    }
    let at = (xs, xn, k);
    let crude = [
        bound(velocity, (points, next), at, lanes(inv_v)),
        bound(accel, (points, next), at, lanes([inv[3], inv[4], inv[5]])),
        bound(force, (points, next), at, lanes([inv[6], inv[7], inv[8]])),
    ];
    // As the scalar's `crude <= 1.0` decides: a NaN is bounded one by one.
    std::array::from_fn(|i| {
        let c = crude[i / 3][i % 3];
        c > 1.0 || c.is_nan()
    })
}

/// The scale an interval's limits need so that its bound comes within them, or `None` when it
/// is within already (to [`CERTIFY_TOL`]). A limit whose bound exceeds it by `r - 1` while its
/// ends stand at `e` of it has a bump of `r - e` above its ends: the ends must come down to
/// `1 - (r - e)`, and [`OVERSHOOT`] times the excess more (an end held by a neighbour's
/// binding limit moves less than its own limit does). With the ends at the limit (`e = 1`)
/// that is `1 - (1 + OVERSHOOT) (r - 1)`.
fn needed_scale<T: Num>(ratios: &[(T, T); 9]) -> Option<T> {
    let needed = ratios
        .iter()
        .filter(|(peak, _)| peak.re() > 1.0 + CERTIFY_TOL)
        .map(|&(peak, ends)| T::splat(1.0) - (peak - ends) - peak.shift(-1.0).scale(OVERSHOOT))
        .fold(T::splat(f64::INFINITY), Num::min);
    needed.re().is_finite().then_some(needed)
}

/// The fastest timing of the path of one set (its header and segments, as planned) under the
/// limits of `arm`; `Err(Infeasible)` naming the theta where no timing keeps them.
pub fn profile(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    law: &TimeOptimal,
) -> Result<Profile> {
    SCRATCH.with_borrow_mut(|scratch| profile_in(header, segments, arm, law, scratch))
}

/// One TOPP-RA solve on the grid `s` with each interval's limits times `scale[k]`: the
/// controllable sets, x and u.
#[derive(Default)]
pub(crate) struct Solved<T> {
    pub controllable: Vec<[T; 2]>,
    pub x: Vec<T>,
    pub u: Vec<T>,
    /// Solving again: whether interval k's lines (its own limits, or its controllable-set
    /// line) changed since the previous solve; the forward pass recomputes only from there.
    changed: Vec<bool>,
}

/// A set's path on the grid, in any scalar: the grid `s`, each interval's segment, the path
/// at each interval's start and end (`path_data`), and the squared rates `x` it starts and
/// ends with (the law's `start_rate^2`, `end_rate^2`).
pub(crate) struct GridPath<'a, T> {
    pub s: &'a [T],
    pub seg_of: &'a [u32],
    pub start: &'a [PathPoint<T>],
    pub end: &'a [PathPoint<T>],
    pub ends: [T; 2],
}

fn profile_in(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    law: &TimeOptimal,
    scratch: &mut Scratch,
) -> Result<Profile> {
    let knots = segments.iter().skip(1).map(|g| g.theta_start);
    let (s, seg_of) = build_grid(segments, knots, header.span, law.grid);
    let Scratch {
        start,
        end,
        mid,
        stages,
    } = scratch;
    path_data(header, segments, arm, &s, &seg_of, (start, end));
    let n = seg_of.len();
    let path = GridPath {
        s: &s,
        seg_of: &seg_of,
        start,
        end,
        ends: [law.start_rate, law.end_rate].map(|r| r * r),
    };
    let midpoints = |mid: &mut Vec<PathPoint>| {
        let midpoint = |k: usize| 0.5 * (s[k] + s[k + 1]);
        at_points(header, segments, arm, midpoint, &seg_of, mid);
    };
    let (solved, scale) = certified(header, arm, law, &path, (midpoints, mid), stages)?;
    let Solved {
        controllable, x, u, ..
    } = solved;
    let infeasible = |k: usize| infeasible_at(header, &s, k, false);

    // Time and pieces: theta = s_k + sqrt(x_k) tau + u_k tau^2 / 2 on interval k.
    let mut t = vec![0.0; n + 1];
    let mut pieces = Vec::with_capacity(n);
    for k in 0..n {
        let (a, b) = (x[k].sqrt(), x[k + 1].sqrt());
        if a + b <= 0.0 {
            return Err(infeasible(k));
        }
        t[k + 1] = t[k] + 2.0 * (s[k + 1] - s[k]) / (a + b);
        pieces.push(TimePiece {
            t_start: t[k],
            theta: [s[k], a, 0.5 * u[k], 0.0],
            segment: seg_of[k],
        });
    }
    Ok(Profile {
        duration: t[n],
        grid: s,
        x,
        u,
        controllable,
        t,
        pieces,
        scale,
    })
}

/// The certified solve (docs/model.md §12) of a set's path on its grid, in any scalar: the
/// last solve and each interval's scale. `midpoints` fills `mid` with the path at each
/// interval's midpoint, when the law certifies.
pub(crate) fn certified<T: Num + Lanes>(
    header: &SetHeader,
    arm: &Arm,
    law: &TimeOptimal,
    path: &GridPath<'_, T>,
    (midpoints, mid): (impl FnOnce(&mut Vec<PathPoint<T>>), &mut Vec<PathPoint<T>>),
    stages: &mut Vec<Stage<T>>,
) -> Result<(Solved<T>, Vec<T>)> {
    let GridPath {
        s,
        seg_of,
        start,
        end,
        ..
    } = *path;
    let n = seg_of.len();
    let mut scale = vec![<T as Real>::splat(1.0); n];
    let mut solved = Solved::default();
    solve(header, arm, path, &scale, None, (stages, &mut solved))?;
    if law.certify {
        midpoints(mid);
        let inv = reciprocal_limits(arm);
        let mut tightened = vec![false; n];
        // The previous round's x and u: an interval that passed then and whose x and u came
        // out of the new solve the same passes again without a check.
        let (mut last_x, mut last_u) = (vec![], vec![]);
        for round in 0..MAX_ROUNDS {
            let mut over = false;
            for k in 0..n {
                let (x0, x1, u) = (solved.x[k], solved.x[k + 1], solved.u[k]);
                let same = round > 0 && (last_x[k], last_x[k + 1], last_u[k]) == (x0, x1, u);
                if same && !tightened[k] {
                    continue;
                }
                tightened[k] = false;
                // The next grid point on the interval's segment, else the one before: a fourth
                // point for the bound (none for an interval alone on its segment).
                let d = s[k + 1] - s[k];
                let next = if k + 1 < n && seg_of[k + 1] == seg_of[k] {
                    Some((&end[k + 1], ((s[k + 2] - s[k + 1]) / d).shift(1.0)))
                } else if k > 0 && seg_of[k - 1] == seg_of[k] {
                    Some((&start[k - 1], -(s[k] - s[k - 1]) / d))
                } else {
                    None
                };
                let points = ([&start[k], &mid[k], &end[k]], next);
                let screen = (points.0, next.map(|(p, tn)| (p, tn.re())));
                let check = crude_bounds(&inv, screen, (x0.re(), x1.re()), u.re());
                if !check.contains(&true) {
                    continue;
                }
                let ratios = interval_ratios(&inv, points, (x0, x1), u, check);
                if let Some(needed) = needed_scale(&ratios) {
                    // At least a rounding's worth down each time, so that it ends, and at most
                    // SCALE_FLOOR of it, so that the interval can still be crossed.
                    let lower = scale[k].scale(1.0 - CERTIFY_TOL);
                    scale[k] = Num::max(Num::min(needed, lower), scale[k].scale(SCALE_FLOOR));
                    tightened[k] = true;
                    over = true;
                }
            }
            if !over {
                break;
            }
            last_x.clone_from(&solved.x);
            last_u.clone_from(&solved.u);
            let again = Some(&tightened[..]);
            solve(header, arm, path, &scale, again, (stages, &mut solved))?;
        }
    }
    Ok((solved, scale))
}

fn infeasible_at<T: Num>(header: &SetHeader, s: &[T], k: usize, at_start: bool) -> GnomonError {
    GnomonError::Input(InputError::Infeasible {
        set: 0,
        theta: header.theta0 + s[k].re(),
        at_start,
    })
}

/// The backward and forward passes of TOPP-RA on the grid `s` (docs/model.md §12). With
/// `again`, `stages` hold a previous solve's, and only the intervals it marks were tightened
/// since: the others keep their limits' lines and take the new controllable set's alone.
fn solve<T: Num>(
    header: &SetHeader,
    arm: &Arm,
    path: &GridPath<'_, T>,
    scale: &[T],
    again: Option<&[bool]>,
    (stages, out): (&mut Vec<Stage<T>>, &mut Solved<T>),
) -> Result<()> {
    let GridPath {
        s,
        start,
        end,
        ends: [x_start, x_end],
        ..
    } = *path;
    let n = s.len() - 1;
    let infeasible = |k: usize, at_start: bool| infeasible_at(header, s, k, at_start);
    // K_N: x_end, if the limits at the end allow it with some u.
    let last = end[n - 1].alone(arm, scale[n - 1]).x_range();
    // A second solve reuses the first one's room, and its controllable sets where nothing
    // they depend on changed.
    let Solved {
        controllable,
        x,
        u,
        changed,
    } = out;
    if again.is_none() {
        controllable.clear();
        controllable.resize(n + 1, [T::splat(0.0); 2]);
    }
    changed.clear();
    changed.resize(n, again.is_none());
    match last {
        Some([a, b]) if feasible(a.re(), x_end.re()) && feasible(x_end.re(), b.re()) => {
            controllable[n] = [x_end; 2];
        }
        _ => return Err(infeasible(n, false)),
    }

    // Backward pass: K_k from K_{k+1}. Each interval's stage is kept for the forward pass.
    // Every stage is written whole by `stage` before it is read.
    if stages.len() < n {
        stages.resize(n, Stage::default());
    }
    // Solving again, K_k is the previous solve's where interval k was not tightened and
    // K_{k+1} came out the same (its stage, K row included, is then the same too): the
    // tightening's effect on the controllable sets dies out a few intervals before it.
    let mut next_changed = false;
    for k in (0..n).rev() {
        if again.is_some_and(|tightened| !tightened[k]) && !next_changed {
            continue;
        }
        changed[k] = true;
        let before = controllable[k];
        let d = s[k + 1] - s[k];
        let st = &mut stages[k];
        let xn_max = match again {
            // The controllable-set line is the stage's last (its alpha, 2 d, is not 0).
            Some(tightened) if !tightened[k] => {
                st.count -= 1;
                end[k].x_max(arm, scale[k])
            }
            _ => stage(arm, (&start[k], &end[k]), d, scale[k], st),
        };
        let [klo, khi] = controllable[k + 1];
        st.push(&Row {
            alpha: d.scale(2.0),
            beta: T::splat(1.0),
            lo: klo,
            hi: khi.min(xn_max),
        });
        match st.x_range() {
            Some(r) => controllable[k] = r,
            // Name the end of the interval whose own limits cannot be kept, if one is to
            // blame; else it is the way between them (the start).
            None if !end[k].keepable(arm, scale[k]) => return Err(infeasible(k + 1, false)),
            None => return Err(infeasible(k, false)),
        }
        next_changed = controllable[k] != before;
    }

    // Forward pass: the largest u that keeps x_{k+1} controllable.
    let [k0lo, k0hi] = controllable[0];
    if !(feasible(k0lo.re(), x_start.re()) && feasible(x_start.re(), k0hi.re())) {
        return Err(infeasible(0, true));
    }
    if again.is_none() {
        x.clear();
        x.resize(n + 1, T::splat(0.0));
        u.clear();
        u.resize(n, T::splat(0.0));
    }
    // max/min, not clamp: never a panic, whatever the path's numbers.
    let x0 = x_start.max(k0lo).min(k0hi);
    // Solving again, x and u hold the previous solve's: an interval whose lines did not change,
    // entered at the same x_k, gives the same x_{k+1} and u_k, and is passed by.
    let mut moved = again.is_none() || x0 != x[0];
    x[0] = x0;
    for k in 0..n {
        if !moved && !changed[k] {
            continue;
        }
        let d = s[k + 1] - s[k];
        let [klo, khi] = controllable[k + 1];
        // Lines without u only bound x_k, which K_k already keeps.
        let lines = stages[k].lines();
        let bounds = u_bounds(lines, x[k]);
        if !meets(lines, x[k], bounds) {
            return Err(infeasible(k, false));
        }
        let x1 = (x[k] + d.scale(2.0) * bounds.2).max(klo).min(khi.max(klo));
        moved = x1 != x[k + 1];
        x[k + 1] = x1;
        // u consistent with the clamped x_{k+1} (a rounding-size change).
        u[k] = (x[k + 1] - x[k]) / d.scale(2.0);
    }
    Ok(())
}

/// The maximum velocity curve: at each grid point of `profile`, the largest x that the limits
/// there allow with some u (right limit; 0 where none), the boundary of the TOPP phase plane.
pub fn max_x_curve(header: &SetHeader, segments: &[Segment], arm: &Arm, grid: &[f64]) -> Vec<f64> {
    grid.iter()
        .map(|&s| {
            let seg = &segments[locate(segments, s)];
            let p = PathPoint::at(header, seg, arm, s);
            p.alone(arm, 1.0).x_range().map_or(0.0, |r| r[1])
        })
        .collect()
}

/// For each limit (in [`crate::limits::LIMIT_NAMES`] order), the share of the profile's
/// interval ends at which it binds (`|value| >= (1 - tol) limit`, the limit as the interval
/// imposed it: times its certification [`Profile::scale`]), from the evaluator's own
/// samples of set `set` of `plan` at the grid times: the right limit at the start of each
/// interval, the left limit at its end.
pub fn binding_share(
    plan: &crate::layout::Plan,
    set: usize,
    arm: &Arm,
    profile: &Profile,
    tol: f64,
) -> Result<[f64; 9]> {
    let mut count = [0usize; 9];
    let limits = arm.limits.all();
    let n = profile.t.len() - 1;
    for k in 0..n {
        for s in [
            crate::eval::at(plan, set, arm, profile.t[k])?,
            crate::eval::at_left(plan, set, arm, profile.t[k + 1])?,
        ] {
            let values = [s.qd, s.qdd, s.force].concat();
            for (i, (l, v)) in limits.iter().zip(values).enumerate() {
                if l.is_some_and(|l| v.abs() >= (1.0 - tol) * profile.scale[k] * l) {
                    count[i] += 1;
                }
            }
        }
    }
    Ok(count.map(|c| c as f64 / (2 * n) as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn point(rng: &mut impl Rng, size: f64) -> PathPoint {
        let mut three = || std::array::from_fn(|_| size * rng.random_range(-1.0..1.0));
        PathPoint {
            qp: three(),
            qpp: three(),
            a: three(),
            b: three(),
            c: three(),
        }
    }

    /// The lanes' screen clears a quantity only where the scalar bound would have found it
    /// within its limit: on random intervals of every size against the limits, the scale an
    /// interval needs is the same bits with the screen as with all nine bounded one by one.
    #[test]
    fn the_screen_changes_no_interval_s_verdict() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let inv = reciprocal_limits(&Arm {
            limits: crate::Limits::paper_example(),
            ..Arm::default()
        });
        let (mut screened, mut over) = (0, 0);
        for _ in 0..20_000 {
            let size = 10f64.powf(rng.random_range(-1.0..1.0));
            let [p0, pm, p1, pn] = std::array::from_fn(|_| point(&mut rng, size));
            let tn = if rng.random_bool(0.5) { 1.5 } else { -0.5 };
            let next = rng.random_bool(0.8).then_some((&pn, tn));
            let points = ([&p0, &pm, &p1], next);
            let (x, u) = (rng.random_range(0.0..2.0), rng.random_range(-3.0..3.0));
            let xs = (x, x + rng.random_range(-0.1..0.1f64).max(-x));
            let check = crude_bounds(&inv, points, xs, u);
            let all = needed_scale(&interval_ratios(&inv, points, xs, u, [true; 9]));
            let some = needed_scale(&interval_ratios(&inv, points, xs, u, check));
            assert_eq!(all.map(f64::to_bits), some.map(f64::to_bits));
            screened += check.iter().filter(|&&c| !c).count();
            over += usize::from(all.is_some());
        }
        // Both kinds are met: quantities cleared by the screen, intervals over a limit.
        assert!(screened > 20_000 && over > 1_000, "{screened} {over}");
    }
}

//! The time-optimal law (docs/model.md §12): the fastest theta(t) along a set's path that keeps
//! the arm's limits, by TOPP-RA (Pham and Pham, IEEE T-RO 34(3), 2018) with theta itself as the
//! path parameter.
//!
//! With `x = theta_d^2` and `u = theta_dd`, every limit at a path point is linear in `(u, x)`
//! (`lo <= alpha u + beta x <= hi`, a [`Row`]); on each grid interval u is constant and
//! `x_{k+1} = x_k + 2 (s_{k+1} - s_k) u_k`. The limits are imposed at both ends of every
//! interval (the "interpolation" discretization), the backward pass computes the controllable
//! sets `K_k` (each the projection onto x of a two-variable polygon, [`x_range`]), and the
//! forward pass takes the largest u that stays controllable. Each two-variable linear program
//! is solved exactly by walking the breakpoints of the polygon's boundary (no LP solver).

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Result};
use crate::eval::{kinematics, locate};
use crate::jet::Jet;
use crate::plan::{Segment, SetHeader};
use crate::time::{TimeOptimal, TimePiece};

/// `lo <= alpha u + beta x <= hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row {
    alpha: f64,
    beta: f64,
    lo: f64,
    hi: f64,
}

/// The path's data at one point (docs/model.md §12): `q'`, `q''`, and the force coefficients
/// `Q = a u + b x + c`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathPoint {
    /// dq/dtheta.
    pub qp: [f64; 3],
    /// d2q/dtheta2.
    pub qpp: [f64; 3],
    /// `M q'`.
    pub a: [f64; 3],
    /// `Q(q, q', q'') - c`.
    pub b: [f64; 3],
    /// `Q(q, 0, 0)` (gravity).
    pub c: [f64; 3],
}

impl PathPoint {
    /// The path at theta offset `s` (theta - theta_0) on segment `seg`.
    pub fn at(header: &SetHeader, seg: &Segment, arm: &Arm, s: f64) -> Self {
        // theta_d = 1, theta_dd = 0: the rates are q' and the accelerations q''.
        let k = kinematics(header, seg, arm, Jet::new(s, 1.0, 0.0, 0.0));
        let (sp, cp) = k.q[1].sin_cos();
        let l = k.q[2];
        let c = arm.forces_sc(sp, cp, l, [0.0; 3], [0.0; 3]);
        let mq = arm.forces_sc(sp, cp, l, [0.0; 3], k.qd);
        PathPoint {
            qp: k.qd,
            qpp: k.qdd,
            a: std::array::from_fn(|i| mq[i] - c[i]),
            b: std::array::from_fn(|i| k.force[i] - c[i]),
            c,
        }
    }

    /// The velocity limits as a bound on x (infinite without one).
    fn x_max(&self, arm: &Arm) -> f64 {
        let mut x = f64::INFINITY;
        for (v, qp) in arm.limits.velocity.iter().zip(self.qp) {
            if let Some(v) = *v {
                if qp != 0.0 {
                    x = x.min((v / qp) * (v / qp));
                }
            }
        }
        x
    }

    /// Whether some `(u, x >= 0)` keeps the limits at this point alone.
    fn keepable(&self, arm: &Arm) -> bool {
        let mut rows = Vec::new();
        self.rows(arm, &mut rows);
        let (mut lo, mut hi) = (0.0, self.x_max(arm));
        fold_pure_x(&mut rows, &mut lo, &mut hi) && x_range(&rows, lo, hi).is_some()
    }

    /// The acceleration and force limits as rows in `(u, x)`.
    fn rows(&self, arm: &Arm, out: &mut Vec<Row>) {
        for i in 0..3 {
            if let Some(amax) = arm.limits.acceleration[i] {
                out.push(Row {
                    alpha: self.qp[i],
                    beta: self.qpp[i],
                    lo: -amax,
                    hi: amax,
                });
            }
            if let Some(qmax) = arm.limits.force[i] {
                out.push(Row {
                    alpha: self.a[i],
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
}

/// The grid: `grid` uniform intervals over `[0, span]` with every knot added (a knot within
/// 1e-12 of the span of a grid point replaces it), each interval with the segment it lies on.
fn build_grid(segments: &[Segment], span: f64, grid: usize) -> (Vec<f64>, Vec<u32>) {
    let tol = 1e-12 * span;
    let mut s = Vec::with_capacity(grid + segments.len() + 1);
    let mut seg_of = Vec::with_capacity(grid + segments.len());
    let knots = segments.iter().skip(1).map(|g| g.theta_start);
    let mut knots = knots.peekable();
    for i in 0..=grid {
        let p = if i == grid {
            span
        } else {
            span * i as f64 / grid as f64
        };
        while let Some(&k) = knots.peek() {
            if k < p - tol {
                s.push(k);
                knots.next();
            } else {
                break;
            }
        }
        match knots.peek() {
            Some(&k) if (k - p).abs() <= tol => {
                s.push(k);
                knots.next();
            }
            _ => s.push(p),
        }
    }
    for k in 0..s.len() - 1 {
        seg_of.push(locate(segments, s[k]) as u32);
    }
    (s, seg_of)
}

/// The range of x for which some u satisfies every row, within `[x_lo, x_hi]`; `None` if
/// empty. Rows with `alpha = 0` must have been folded into the bounds.
///
/// Each row bounds u between two lines in x of the same slope; the feasible x are those where
/// the highest lower line is below the lowest upper line, a concave condition, so from each end
/// the walk jumps to where the violating pair of lines cross, until no pair is violated (a few
/// steps: each lands on a breakpoint of the polygon's boundary).
fn x_range(rows: &[Row], x_lo: f64, x_hi: f64) -> Option<[f64; 2]> {
    if x_lo > x_hi {
        return None;
    }
    let hi = walk(rows, x_hi, -1.0)?;
    let lo = walk(rows, x_lo, 1.0)?;
    (lo <= hi).then_some([lo, hi])
}

/// Lines of row r: u between `p x + q_lo` and `p x + q_hi`.
#[inline]
fn lines(r: &Row) -> (f64, f64, f64) {
    let p = -r.beta / r.alpha;
    let (a, b) = (r.lo / r.alpha, r.hi / r.alpha);
    if r.alpha > 0.0 {
        (p, a, b)
    } else {
        (p, b, a)
    }
}

/// `(max lower, its row, min upper, its row)` of u at x.
#[inline]
fn u_bounds(rows: &[Row], x: f64) -> (f64, usize, f64, usize) {
    let (mut lo, mut lo_i, mut hi, mut hi_i) = (f64::NEG_INFINITY, 0, f64::INFINITY, 0);
    for (i, r) in rows.iter().enumerate() {
        let (p, ql, qh) = lines(r);
        let (l, h) = (p * x + ql, p * x + qh);
        if l > lo {
            lo = l;
            lo_i = i;
        }
        if h < hi {
            hi = h;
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

/// Whether the highest lower bound on u at x (row j) is below the lowest upper one (row i),
/// up to the rounding of lines that can be steep: a row whose alpha nearly cancels (at the
/// right end of an interval, `alpha + 2 d beta`) has a slope of 1e5 and more, and its value
/// at a crossing point computed in f64 is off by slope * x * eps.
fn meets(rows: &[Row], x: f64, (lo, j, hi, i): (f64, usize, f64, usize)) -> bool {
    if lo <= hi {
        return true;
    }
    let (pi, _, qh) = lines(&rows[i]);
    let (pj, ql, _) = lines(&rows[j]);
    let scale = 1.0 + (pi * x).abs() + (pj * x).abs() + qh.abs() + ql.abs();
    lo <= hi + SLACK * scale
}

/// From `x` (an end of the allowed range) towards the other end (`dir` -1: down, +1: up), the
/// first x where the rows can be met.
fn walk(rows: &[Row], mut x: f64, dir: f64) -> Option<f64> {
    for _ in 0..2 * rows.len() + 2 {
        let (lo, j, hi, i) = u_bounds(rows, x);
        if meets(rows, x, (lo, j, hi, i)) {
            return Some(x);
        }
        // The pair (upper i, lower j) is violated: p_j x + ql_j > p_i x + qh_i. It holds where
        // (p_j - p_i) x <= qh_i - ql_j, which lies towards `dir` only if the slopes allow.
        let (pi, _, qh) = lines(&rows[i]);
        let (pj, ql, _) = lines(&rows[j]);
        let dp = pj - pi;
        if dp * dir >= 0.0 {
            return None;
        }
        let next = (qh - ql) / dp;
        if (next - x) * dir <= 0.0 || !next.is_finite() {
            return None;
        }
        x = next;
    }
    None
}

/// Splits rows into those with `alpha != 0` (kept) and bounds on x (folded into `[lo, hi]`);
/// false if a row with `alpha = 0` cannot be met at all.
fn fold_pure_x(rows: &mut Vec<Row>, lo: &mut f64, hi: &mut f64) -> bool {
    let mut ok = true;
    rows.retain(|r| {
        if r.alpha != 0.0 {
            return true;
        }
        if r.beta > 0.0 {
            *lo = lo.max(r.lo / r.beta);
            *hi = hi.min(r.hi / r.beta);
        } else if r.beta < 0.0 {
            *lo = lo.max(r.hi / r.beta);
            *hi = hi.min(r.lo / r.beta);
        } else if !(r.lo <= 0.0 && 0.0 <= r.hi) {
            ok = false;
        }
        false
    });
    ok
}

/// The path data at both ends of every interval: `start[k]` at s_k on interval k's segment,
/// `end[k]` at s_{k+1} on the same segment (its left limit there).
fn path_data(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    s: &[f64],
    seg_of: &[u32],
) -> (Vec<PathPoint>, Vec<PathPoint>) {
    let n = seg_of.len();
    let mut start = Vec::with_capacity(n);
    let mut end = Vec::with_capacity(n);
    for k in 0..n {
        let seg = &segments[seg_of[k] as usize];
        let p = if k > 0 && seg_of[k - 1] == seg_of[k] {
            end[k - 1]
        } else {
            PathPoint::at(header, seg, arm, s[k])
        };
        start.push(p);
        end.push(PathPoint::at(header, seg, arm, s[k + 1]));
    }
    (start, end)
}

/// The rows of interval k on `(u, x_k)`: the limits at s_k, and at s_{k+1} on
/// `(u, x_k + 2 d u)`; the velocity limits as bounds on x_k, and on x_{k+1} into `next`.
fn interval_rows(
    arm: &Arm,
    start: &PathPoint,
    end: &PathPoint,
    d: f64,
    rows: &mut Vec<Row>,
) -> (f64, f64) {
    rows.clear();
    start.rows(arm, rows);
    let first_end = rows.len();
    end.rows(arm, rows);
    for r in &mut rows[first_end..] {
        r.alpha += 2.0 * d * r.beta;
    }
    (start.x_max(arm), end.x_max(arm))
}

/// The fastest timing of the path of one set (its header and segments, as planned) under the
/// limits of `arm`; `Err(Infeasible)` naming the theta where no timing keeps them.
pub fn profile(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    law: &TimeOptimal,
) -> Result<Profile> {
    let (s, seg_of) = build_grid(segments, header.span, law.grid);
    let (start, end) = path_data(header, segments, arm, &s, &seg_of);
    let n = seg_of.len();
    let infeasible = |k: usize, at_start: bool| {
        GnomonError::Input(InputError::Infeasible {
            set: 0,
            theta: header.theta0 + s[k],
            at_start,
        })
    };
    let mut rows = Vec::with_capacity(16);

    // K_N: x_end, if the limits at the end allow it with some u.
    let x_end = law.end_rate * law.end_rate;
    end[n - 1].rows(arm, &mut rows);
    let (mut lo, mut hi) = (0.0, end[n - 1].x_max(arm));
    let ok = fold_pure_x(&mut rows, &mut lo, &mut hi);
    let last = if ok { x_range(&rows, lo, hi) } else { None };
    let mut controllable = vec![[0.0; 2]; n + 1];
    match last {
        Some([a, b]) if feasible(a, x_end) && feasible(x_end, b) => controllable[n] = [x_end; 2],
        _ => return Err(infeasible(n, false)),
    }

    // Backward pass: K_k from K_{k+1}.
    for k in (0..n).rev() {
        let d = s[k + 1] - s[k];
        let (xk_max, xn_max) = interval_rows(arm, &start[k], &end[k], d, &mut rows);
        let [klo, khi] = controllable[k + 1];
        rows.push(Row {
            alpha: 2.0 * d,
            beta: 1.0,
            lo: klo,
            hi: khi.min(xn_max),
        });
        let (mut lo, mut hi) = (0.0, xk_max);
        let range = if fold_pure_x(&mut rows, &mut lo, &mut hi) {
            x_range(&rows, lo, hi)
        } else {
            None
        };
        match range {
            Some(r) => controllable[k] = r,
            // Name the end of the interval whose own limits cannot be kept, if one is to
            // blame; else it is the way between them (the start).
            None if !end[k].keepable(arm) => return Err(infeasible(k + 1, false)),
            None => return Err(infeasible(k, false)),
        }
    }

    // Forward pass: the largest u that keeps x_{k+1} controllable.
    let x_start = law.start_rate * law.start_rate;
    let [k0lo, k0hi] = controllable[0];
    if !(feasible(k0lo, x_start) && feasible(x_start, k0hi)) {
        return Err(infeasible(0, true));
    }
    let mut x = vec![0.0; n + 1];
    let mut u = vec![0.0; n];
    x[0] = x_start.clamp(k0lo, k0hi);
    for k in 0..n {
        let d = s[k + 1] - s[k];
        let (_, xn_max) = interval_rows(arm, &start[k], &end[k], d, &mut rows);
        let [klo, khi] = controllable[k + 1];
        rows.push(Row {
            alpha: 2.0 * d,
            beta: 1.0,
            lo: klo,
            hi: khi.min(xn_max),
        });
        // Rows with alpha = 0 only bound x_k, which K_k already keeps.
        rows.retain(|r| r.alpha != 0.0);
        let bounds = u_bounds(&rows, x[k]);
        let (_, _, uhi, _) = bounds;
        if !meets(&rows, x[k], bounds) {
            return Err(infeasible(k, false));
        }
        u[k] = uhi;
        x[k + 1] = (x[k] + 2.0 * d * uhi).clamp(klo, khi.max(klo));
        // Keep u consistent with the clamped x_{k+1} (a rounding-size change).
        u[k] = (x[k + 1] - x[k]) / (2.0 * d);
    }

    // Time and pieces: theta = s_k + sqrt(x_k) tau + u_k tau^2 / 2 on interval k.
    let mut t = vec![0.0; n + 1];
    let mut pieces = Vec::with_capacity(n);
    for k in 0..n {
        let (a, b) = (x[k].sqrt(), x[k + 1].sqrt());
        if a + b <= 0.0 {
            return Err(infeasible(k, false));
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
    })
}

/// The maximum velocity curve: at each grid point of `profile`, the largest x that the limits
/// there allow with some u (right limit; 0 where none), the boundary of the TOPP phase plane.
pub fn max_x_curve(header: &SetHeader, segments: &[Segment], arm: &Arm, grid: &[f64]) -> Vec<f64> {
    let mut rows = Vec::new();
    grid.iter()
        .map(|&s| {
            let seg = &segments[locate(segments, s)];
            let p = PathPoint::at(header, seg, arm, s);
            rows.clear();
            p.rows(arm, &mut rows);
            let (mut lo, mut hi) = (0.0, p.x_max(arm));
            if !fold_pure_x(&mut rows, &mut lo, &mut hi) {
                return 0.0;
            }
            x_range(&rows, lo, hi).map_or(0.0, |r| r[1])
        })
        .collect()
}

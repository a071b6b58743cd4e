//! The time-optimal duration's derivative with respect to the via-points (docs/model.md §13,
//! "Time-optimal law").
//!
//! The duration is what the certified TOPP-RA solve computes (`crate::topp`): controllable sets
//! by a backward pass, the profile by a forward one, each step a breakpoint of a two-variable
//! polygon, and rounds that tighten an interval's limits where they are exceeded between grid
//! points. Every value it takes is an explicit function of the path data at the grid points
//! (and of the grid itself, which moves with the knots) on the branch the solve took: which
//! constraint is active at each stage, where each walk stops, which interval a round tightens.
//! Running the same solver on dual numbers, with every decision taken on the value, therefore
//! differentiates the duration along that piece, the active constraints' sensitivities and
//! the tightening rounds included (the envelope theorem, executed). A finite difference agrees
//! with it away from the switches of the active set.
//!
//! The directions are the set's parameters `(theta_i, phi_i, l_i)`, the plane L alone and the
//! law's start and end rates, in chunks of [`CHUNK`]: the segments' coefficients are seeded
//! with their derivatives with respect to each chunk, from the reverse pass (`chain.rs`) run
//! once per coefficient.

use super::chain::Chain;
use super::partials::Partials;
use super::samples::{segment_duals, Adjoint, COEFFICIENT_DIRS};
use crate::arm::Arm;
use crate::error::Result;
use crate::eval::{SegmentConstants, SetConstants};
use crate::layout::{Segment, SetHeader};
use crate::real::Real;
use crate::time::TimeOptimal;
use crate::topp::{self, GridPath, Lanes, Num, PathPoint, Stage};

/// The most via-points whose duration is differentiated: the cost grows as n^2 (a solve on
/// duals per 8 of the 3 n + 3 parameters), and the coefficients' derivatives take 13 n (3 n)
/// numbers (14 MB at 200 via-points).
pub(super) const MAX_VIA: usize = 200;

/// Why a larger time-optimal set has no gradients.
pub(super) const TOO_MANY_VIA: &str = "the time-optimal duration is differentiated for at most \
     200 via-points (its cost grows as the square of their number): split the set, or plan it \
     with a formula law or via-times";

/// Directions a solve in duals carries at once.
const CHUNK: usize = 8;
type D = Partials<CHUNK>;

impl<const N: usize, const F: bool> Num for Partials<N, F> {
    #[inline(always)]
    fn re(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // f64::min: the other where one is NaN; ties keep `self`.
        if self.re.is_nan() || o.re < self.re {
            o
        } else {
            self
        }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if self.re.is_nan() || o.re > self.re {
            o
        } else {
            self
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        super::samples::abs(self)
    }
    #[inline(always)]
    fn sqrt0(self) -> Self {
        if self.re > 0.0 {
            Real::sqrt(self)
        } else {
            Partials::constant(self.re.sqrt())
        }
    }
}

impl<const N: usize, const F: bool> Lanes for Partials<N, F> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Partials::constant(x)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        super::samples::abs(self)
    }
}

/// The derivatives of every segment coefficient (in `samples.rs`'s order) and of theta_0 and
/// theta_{n-1} with respect to the parameters: `3 n` via-point coordinates, then L alone.
struct Sensitivity {
    /// `coefficients[j][c]`: coefficient c of segment j.
    coefficients: Vec<Vec<Vec<f64>>>,
    theta0: Vec<f64>,
    theta_last: Vec<f64>,
}

impl Sensitivity {
    /// From the reverse pass: the gradient of a coefficient is the chain's answer to a unit
    /// adjoint on it.
    fn of(chain: &Chain, segments: usize) -> Self {
        let column = |adj: &Adjoint| {
            let g = chain.gradient(adj, None);
            let mut v: Vec<f64> = g.via.iter().flatten().copied().collect();
            v.push(g.plane);
            v
        };
        let unit = |seg: Option<(usize, usize)>, global: Option<usize>| {
            let mut a = Adjoint::zeros(segments, COEFFICIENT_DIRS, 3);
            if let Some((j, c)) = seg {
                a.segments[j][c] = 1.0;
            }
            if let Some(g) = global {
                a.global[g] = 1.0;
            }
            column(&a)
        };
        Sensitivity {
            coefficients: (0..segments)
                .map(|j| {
                    (0..COEFFICIENT_DIRS)
                        .map(|c| unit(Some((j, c)), None))
                        .collect()
                })
                .collect(),
            theta0: unit(None, Some(0)),
            theta_last: unit(None, Some(1)),
        }
    }

    /// The via-point coordinates and L; then the law's start and end rates.
    fn parameters(&self) -> usize {
        self.theta0.len() + 2
    }
}

/// `x` with the derivatives `grad[first..first + CHUNK]`.
fn dual(x: f64, grad: &[f64], first: usize) -> D {
    let mut d = D::constant(x);
    for (k, e) in d.eps.iter_mut().enumerate() {
        *e = grad.get(first + k).copied().unwrap_or(0.0);
    }
    d
}

/// The duration of a time-optimal set and its derivative with respect to `3 n` via-point
/// coordinates (row-major `(theta_i, phi_i, l_i)`), L alone, and the law's start and end rates.
pub(super) fn duration(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    law: &TimeOptimal,
    chain: &Chain,
) -> Result<(f64, Vec<f64>)> {
    let sens = Sensitivity::of(chain, segments.len());
    let p = sens.parameters();
    let mut gradient = vec![0.0; p];
    for first in (0..p).step_by(CHUNK) {
        let t = duration_in(header, segments, arm, law, &sens, first)?;
        for (k, e) in t.eps.iter().enumerate() {
            if let Some(g) = gradient.get_mut(first + k) {
                *g = *e;
            }
        }
    }
    // The plan's own duration (the summary's): the solve on duals takes the path point by point
    // in scalars, where the plan took four at a time in lanes, a few ulp apart.
    Ok((header.duration, gradient))
}

/// The certified solve on duals in the chunk of parameters from `first`, and its duration.
fn duration_in(
    header: &SetHeader,
    segments: &[Segment],
    arm: &Arm,
    law: &TimeOptimal,
    sens: &Sensitivity,
    first: usize,
) -> Result<D> {
    let segs: Vec<SegmentConstants<D>> = segments
        .iter()
        .zip(&sens.coefficients)
        .map(|(seg, coef)| {
            let theta0 = dual(0.0, &sens.theta0, first);
            segment_duals(seg, |x, c| dual(x, &coef[c], first), theta0)
        })
        .collect();
    let set = SetConstants {
        plane: dual(header.plane, &sens.coefficients[0][12], first),
        theta0: dual(header.theta0, &sens.theta0, first),
    };
    let span = dual(header.span, &sens.theta_last, first) - dual(0.0, &sens.theta0, first);
    // The rates: the last two parameters.
    let rate = |r: f64, index: usize| {
        let mut d = D::constant(r);
        if (first..first + CHUNK).contains(&index) {
            d.eps[index - first] = 1.0;
        }
        d
    };
    let p = sens.parameters();
    let rates = [rate(law.start_rate, p - 2), rate(law.end_rate, p - 1)];
    let knots = segs.iter().skip(1).map(|g| g.theta_start);
    let (s, seg_of) = topp::build_grid(segments, knots, span, law.grid);
    let n = seg_of.len();
    let at = |k: usize, x: D| PathPoint::of(&set, &segs[seg_of[k] as usize], arm, x);
    // A thread's buffers, kept between chunks and sets: a set at grid 1000 needs some 10 MB of
    // duals, which fresh allocations would fault in page by page every time.
    SCRATCH.with_borrow_mut(
        |Scratch {
             start,
             end,
             mid,
             stages,
         }| {
            end.clear();
            end.extend((0..n).map(|k| at(k, s[k + 1])));
            start.clear();
            for k in 0..n {
                let p = if k > 0 && seg_of[k - 1] == seg_of[k] {
                    end[k - 1]
                } else {
                    at(k, s[k])
                };
                start.push(p);
            }
            let path = GridPath {
                s: &s,
                seg_of: &seg_of,
                start,
                end,
                ends: rates.map(|r| r * r),
            };
            let midpoints = |mid: &mut Vec<PathPoint<D>>| {
                mid.clear();
                mid.extend((0..n).map(|k| at(k, (s[k] + s[k + 1]).scale(0.5))));
            };
            let (solved, _) = topp::certified(header, arm, law, &path, (midpoints, mid), stages)?;
            // t_N = sum of 2 d_k / (sqrt(x_k) + sqrt(x_{k+1})), as the profile sums it. Where
            // x is the law's own squared rate, sqrt(x) moves with the rate one for one, also at
            // rate 0 (where the square's derivative, 0, says nothing).
            let x = &solved.x;
            let root = |k: usize| {
                let r = x[k].sqrt0();
                // By value: x_N is x_end by construction (K_N = {x_end}), and x_0 is x_start
                // where K_0 does not clamp it; their duals can differ from the ends' by
                // rounding, as sums that cancel.
                if k == 0 && x[0].re == path.ends[0].re {
                    D {
                        eps: rates[0].eps,
                        ..r
                    }
                } else if k == n {
                    D {
                        eps: rates[1].eps,
                        ..r
                    }
                } else {
                    r
                }
            };
            let mut t = D::constant(0.0);
            for k in 0..n {
                t += (s[k + 1] - s[k]).scale(2.0) / (root(k) + root(k + 1));
            }
            Ok(t)
        },
    )
}

/// [`duration_in`]'s working memory.
#[derive(Default)]
struct Scratch {
    start: Vec<PathPoint<D>>,
    end: Vec<PathPoint<D>>,
    mid: Vec<PathPoint<D>>,
    stages: Vec<Stage<D>>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
}

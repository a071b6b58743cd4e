//! Time laws (docs/model.md §6): theta as a function of time, as a jet.

use crate::error::{GnomonError, InputError, Result};
use crate::jet::Jet;
use crate::real::Real;

/// How theta advances from `theta_0` to `theta_{n-1}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeLaw {
    /// `theta(t) = theta_0 + omega t` (the paper's law; omega in rad/s), duration `span / omega`.
    ConstantRate {
        /// Rate (rad/s).
        omega: f64,
    },
    /// `theta(t) = theta_0 + span s(t / T)`, `s(u) = 10u^3 - 15u^4 + 6u^5`: starts and ends at rest.
    RestToRest {
        /// T (s).
        duration: f64,
    },
    /// theta(t) is the PCHIP interpolant through `(t_i, theta_i)`, the times the set carries
    /// ([`crate::ViaPoints::with_times`]); duration `t_{n-1}` (docs/model.md §12).
    ViaTimes,
    /// The fastest timing that keeps the arm's limits (TOPP-RA, docs/model.md §12; [`crate::topp`]).
    TimeOptimal(TimeOptimal),
}

/// Parameters of the time-optimal law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeOptimal {
    /// Uniform intervals of the theta grid (every via-point's theta is added to them, and a
    /// segment with fewer than 7 of their points inside is split into 8 instead).
    pub grid: usize,
    /// theta_d at the start (rad/s, >= 0).
    pub start_rate: f64,
    /// theta_d at the end (rad/s, >= 0).
    pub end_rate: f64,
    /// Keep the limits along the whole motion, not only at the grid points (docs/model.md
    /// §12, "Certified profiles"): the default. `false` is the classic grid-only TOPP-RA, as
    /// toppra computes it, whose limits can be exceeded between grid points by O(step^2).
    pub certify: bool,
}

impl Default for TimeOptimal {
    fn default() -> Self {
        TimeOptimal {
            grid: DEFAULT_GRID,
            start_rate: 0.0,
            end_rate: 0.0,
            certify: true,
        }
    }
}

/// The largest start or end rate of the time-optimal law (rad/s): its square, 1e30, is the
/// largest theta_d^2 the profile considers.
pub const MAX_RATE: f64 = 1e15;

/// The time-optimal law's default grid.
pub const DEFAULT_GRID: usize = 1000;
/// The largest grid accepted: a set's profile is 48 bytes a grid interval in the plan and 96
/// on the GPU (25 MB at this grid, within every adapter's storage-binding limit).
pub const MAX_GRID: usize = 1 << 18;

/// One piece of a tabulated theta(t) (the via-times and time-optimal laws): from `t_start`
/// to the next piece's start, `theta - theta_0 = c0 + c1 tau + c2 tau^2 + c3 tau^3` with
/// `tau = t - t_start`, on the path segment `segment` (pieces never straddle a knot).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimePiece {
    /// Start time (s).
    pub t_start: f64,
    /// `[c0, c1, c2, c3]` (rad, rad/s, rad/s^2, rad/s^3).
    pub theta: [f64; 4],
    /// The path segment it lies on (index within its set).
    pub segment: u32,
}

impl TimePiece {
    /// `theta - theta_0` and its time derivatives at `t`.
    pub fn offset(&self, t: f64) -> Jet {
        let tau = t - self.t_start;
        let [c0, c1, c2, c3] = self.theta;
        Jet::new(
            c0 + tau * (c1 + tau * (c2 + tau * c3)),
            c1 + tau * (2.0 * c2 + 3.0 * c3 * tau),
            2.0 * c2 + 6.0 * c3 * tau,
            6.0 * c3,
        )
    }
}

/// How one set's theta(t) is given: by a formula (constant rate, rest-to-rest) or by a table
/// of pieces (via-times, time-optimal).
#[derive(Clone, Copy, Debug)]
pub enum Timing<'a> {
    /// A law of [`theta_offset`]: its code, the theta span and the duration.
    Formula {
        /// [`CONSTANT_RATE`] or [`REST_TO_REST`].
        code: u32,
        /// theta_{n-1} - theta_0 (rad).
        span: f64,
        /// T (s).
        duration: f64,
    },
    /// Pieces in time order, the first starting at 0.
    Table {
        /// The pieces.
        pieces: &'a [TimePiece],
        /// T (s), where the last piece reaches the end of the path.
        duration: f64,
    },
}

impl Timing<'_> {
    /// `theta(t) - theta_0` as a jet.
    pub fn offset(&self, t: f64) -> Jet {
        match *self {
            Timing::Formula {
                code,
                span,
                duration,
            } => theta_offset(code, span, duration, t),
            Timing::Table { pieces, .. } => pieces[piece_at(pieces, t)].offset(t),
        }
    }

    /// T (s).
    pub fn duration(&self) -> f64 {
        match *self {
            Timing::Formula { duration, .. } | Timing::Table { duration, .. } => duration,
        }
    }

    /// `theta(t_k) - theta_0` of sample `k` of `samples` (uniform in time, both ends): the
    /// one expression every path uses to place a sample (docs/model.md §6, §10).
    pub fn sample_offset(&self, k: usize, samples: usize) -> Jet {
        self.offset(sample_time(k, samples, self.duration()))
    }

    /// The time at which `theta - theta_0` reaches `offset` (in `[0, span]`): every law is
    /// monotone, so bisection finds it to the last bit.
    pub fn time_at_offset(&self, offset: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, self.duration());
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if self.offset(mid).v < offset {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// Index of the piece that holds time `t`: the last one starting at or before it (a time on a
/// piece boundary takes the piece that starts there, so a sample on a knot takes the segment
/// that starts there, as for the formula laws).
pub fn piece_at(pieces: &[TimePiece], t: f64) -> usize {
    pieces
        .partition_point(|p| p.t_start <= t)
        .clamp(1, pieces.len())
        - 1
}

impl Default for TimeLaw {
    fn default() -> Self {
        TimeLaw::ConstantRate { omega: 1.0 }
    }
}

pub use crate::contract::{MAX_DURATION, MIN_DURATION};

/// Code of each law in the packed layout (`SetHeader::time_law`, and in the shaders).
pub const CONSTANT_RATE: u32 = 0;
/// [`SetHeader::time_law`](crate::plan::SetHeader) code of the rest-to-rest law.
pub const REST_TO_REST: u32 = 1;
/// Code of the via-times law (a table of pieces).
pub const VIA_TIMES: u32 = 2;
/// Code of the time-optimal law (a table of pieces).
pub const TIME_OPTIMAL: u32 = 3;

impl TimeLaw {
    /// Checks the law's parameter.
    pub fn validate(&self) -> Result<()> {
        match *self {
            TimeLaw::ConstantRate { omega } if !(omega.is_finite() && omega > 0.0) => {
                Err(GnomonError::Input(InputError::BadOmega { value: omega }))
            }
            TimeLaw::RestToRest { duration } if !(duration.is_finite() && duration > 0.0) => {
                Err(GnomonError::Input(InputError::BadDuration {
                    value: duration,
                }))
            }
            TimeLaw::TimeOptimal(o) => o.validate(),
            _ => Ok(()),
        }
    }

    /// Duration of a trajectory whose theta spans `span` rad, for the formula laws (`None`
    /// for the tabulated ones, whose duration comes from their table).
    pub fn duration(&self, span: f64) -> Option<f64> {
        match *self {
            TimeLaw::ConstantRate { omega } => Some(span / omega),
            TimeLaw::RestToRest { duration } => Some(duration),
            TimeLaw::ViaTimes | TimeLaw::TimeOptimal(_) => None,
        }
    }

    /// The law's code in the packed layout.
    pub fn code(&self) -> u32 {
        match self {
            TimeLaw::ConstantRate { .. } => CONSTANT_RATE,
            TimeLaw::RestToRest { .. } => REST_TO_REST,
            TimeLaw::ViaTimes => VIA_TIMES,
            TimeLaw::TimeOptimal(_) => TIME_OPTIMAL,
        }
    }

    /// The most sets a batch should hold so that their theta(t) tables stay within `budget`
    /// bytes: a time-optimal set carries one 48-byte piece a grid interval (48 KB at grid
    /// 1000, some 240 times its segments); the other laws are not limited.
    pub fn sets_within(&self, budget: usize) -> usize {
        match self {
            TimeLaw::TimeOptimal(o) => {
                (budget / (size_of::<TimePiece>() * (o.grid.max(1) + 16))).max(1)
            }
            _ => usize::MAX,
        }
    }

    /// What the law needs of the arm it plans for: the time-optimal law a rate limit on theta
    /// (without one the fastest timing is unbounded).
    pub fn check_arm(&self, arm: &crate::arm::Arm) -> Result<()> {
        match self {
            TimeLaw::TimeOptimal(_) if arm.limits.velocity[0].is_none() => {
                Err(GnomonError::Input(InputError::BadTimeOptimal {
                    why: "the arm needs a velocity limit on theta (limits.velocity[0]): \
                          without it the fastest timing is unbounded"
                        .into(),
                }))
            }
            _ => Ok(()),
        }
    }

    /// Its name in job files and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            TimeLaw::ConstantRate { .. } => "constant-rate",
            TimeLaw::RestToRest { .. } => "rest-to-rest",
            TimeLaw::ViaTimes => "via-times",
            TimeLaw::TimeOptimal(_) => "time-optimal",
        }
    }
}

impl TimeOptimal {
    /// Checks the grid and the rates.
    pub fn validate(&self) -> Result<()> {
        let bad = |why: String| Err(GnomonError::Input(InputError::BadTimeOptimal { why }));
        if !(1..=MAX_GRID).contains(&self.grid) {
            return bad(format!("grid = {} must be in [1, {MAX_GRID}]", self.grid));
        }
        for (name, rate) in [("start_rate", self.start_rate), ("end_rate", self.end_rate)] {
            // Its square is the profile's x, which must stay finite (and within the walk's cap).
            if !(rate.is_finite() && (0.0..=MAX_RATE).contains(&rate)) {
                return bad(format!(
                    "{name} = {rate} rad/s must be finite, >= 0 and at most {MAX_RATE:e}"
                ));
            }
        }
        Ok(())
    }
}

/// `theta(t) - theta_0` and its time derivatives, for a law given by its code, the theta span
/// and the duration (what the packed layout stores).
#[inline(always)] // into the gradients' AVX2 entry, whose target features it needs
pub fn theta_offset<T: Real>(code: u32, span: T, duration: T, t: T) -> Jet<T> {
    let c = T::splat;
    if code == REST_TO_REST {
        // s(u) = 10u^3 - 15u^4 + 6u^5; the derivatives in factored form (v = 1 - u), which
        // keeps their relative precision near both ends where they vanish.
        let u = t / duration;
        let v = c(1.0) - u;
        let k1 = span / duration;
        let k2 = k1 / duration;
        let k3 = k2 / duration;
        Jet::new(
            span * u * u * u * (c(10.0) + u * (c(-15.0) + c(6.0) * u)),
            k1 * c(30.0) * u * u * v * v,
            k2 * c(60.0) * u * v * (v - u),
            k3 * c(60.0) * (c(1.0) - c(6.0) * u * v),
        )
    } else {
        let omega = span / duration;
        Jet::new(omega * t, omega, c(0.0), c(0.0))
    }
}

/// Taylor coefficients of `theta(t) - theta(t_0)` in `d = (t - t_0) / T` around `u_0 = t_0 / T`:
/// `[c1, c2, c3, c4, c5]` with `theta - theta(t_0) = c1 d + c2 d^2 + ... + c5 d^5` exactly (the
/// quintic has no higher terms). The GPU evaluates the time law in this local coordinate so
/// that the short offset of a sample from its segment's first sample keeps its relative
/// precision in f32 (docs/model.md §10 applied to time).
pub fn local_polynomial(code: u32, span: f64, u0: f64) -> [f64; 5] {
    if code == REST_TO_REST {
        // s^(n)(u0) / n!, factored as in `theta_offset` (v = 1 - u0).
        let (u, v) = (u0, 1.0 - u0);
        [
            span * 30.0 * u * u * v * v,
            span * 30.0 * u * v * (v - u),
            span * 10.0 * (1.0 - 6.0 * u * v),
            span * 15.0 * (u - v),
            span * 6.0,
        ]
    } else {
        [span, 0.0, 0.0, 0.0, 0.0]
    }
}

/// Time of sample `k` of `samples` (both ends included), from the integer index (docs/model.md §10).
pub fn sample_time(k: usize, samples: usize, duration: f64) -> f64 {
    if k + 1 == samples {
        duration
    } else {
        k as f64 * duration / (samples - 1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_polynomial_reproduces_the_law_at_other_times() {
        for code in [CONSTANT_RATE, REST_TO_REST] {
            let (span, duration) = (5.5, 3.0);
            for &u0 in &[0.0, 0.21, 0.5, 0.93] {
                let base = theta_offset(code, span, duration, u0 * duration).v;
                let c = local_polynomial(code, span, u0);
                for &d in &[0.01, 0.05, 1.0 - u0] {
                    let poly = d * (c[0] + d * (c[1] + d * (c[2] + d * (c[3] + d * c[4]))));
                    let want = theta_offset(code, span, duration, (u0 + d) * duration).v - base;
                    assert!(
                        (poly - want).abs() < 1e-12,
                        "code {code} u0 {u0} d {d}: {poly} vs {want}"
                    );
                }
            }
        }
    }
}

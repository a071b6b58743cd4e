//! Time laws (docs/model.md §6): theta as a function of time, as a jet.

use crate::error::{GnomonError, InputError, Result};
use crate::jet::Jet;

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
}

impl Default for TimeLaw {
    fn default() -> Self {
        TimeLaw::ConstantRate { omega: 1.0 }
    }
}

/// The shortest duration accepted (s): below it the jerk (`~ span / T^3`) and its square
/// leave the f32 range of the GPU's summary.
pub const MIN_DURATION: f64 = 1e-3;
/// The longest duration accepted (s): past it the GPU's `1 / T` and sample times lose f32 range.
pub const MAX_DURATION: f64 = 1e9;

/// Code of each law in the packed layout (`SetHeader::time_law`, and in the shaders).
pub const CONSTANT_RATE: u32 = 0;
/// [`SetHeader::time_law`](crate::plan::SetHeader) code of the rest-to-rest law.
pub const REST_TO_REST: u32 = 1;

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
            _ => Ok(()),
        }
    }

    /// Duration of a trajectory whose theta spans `span` rad.
    pub fn duration(&self, span: f64) -> f64 {
        match *self {
            TimeLaw::ConstantRate { omega } => span / omega,
            TimeLaw::RestToRest { duration } => duration,
        }
    }

    /// The law's code in the packed layout.
    pub fn code(&self) -> u32 {
        match self {
            TimeLaw::ConstantRate { .. } => CONSTANT_RATE,
            TimeLaw::RestToRest { .. } => REST_TO_REST,
        }
    }
}

/// `theta(t) - theta_0` and its time derivatives, for a law given by its code, the theta span
/// and the duration (what the packed layout stores).
pub fn theta_offset(code: u32, span: f64, duration: f64, t: f64) -> Jet {
    if code == REST_TO_REST {
        // s(u) = 10u^3 - 15u^4 + 6u^5; the derivatives in factored form (v = 1 - u), which
        // keeps their relative precision near both ends where they vanish.
        let u = t / duration;
        let v = 1.0 - u;
        let k1 = span / duration;
        let k2 = k1 / duration;
        let k3 = k2 / duration;
        Jet::new(
            span * u * u * u * (10.0 + u * (-15.0 + 6.0 * u)),
            k1 * 30.0 * u * u * v * v,
            k2 * 60.0 * u * v * (v - u),
            k3 * 60.0 * (1.0 - 6.0 * u * v),
        )
    } else {
        let omega = span / duration;
        Jet::new(omega * t, omega, 0.0, 0.0)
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

/// The time at which `theta - theta_0` reaches `offset` (in `[0, span]`): both laws are
/// monotone, so bisection on [`theta_offset`] finds it to the last bit.
pub fn time_at_offset(code: u32, span: f64, duration: f64, offset: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, duration);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if theta_offset(code, span, duration, mid).v < offset {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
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

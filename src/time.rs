//! Time laws (MODEL §6): theta as a function of time, as a jet.

use crate::error::{GnomonError, Result};
use crate::jet::Jet;

/// How theta advances from `theta_0` to `theta_{n-1}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeLaw {
    /// `theta(t) = theta_0 + omega t` (the paper's law; omega in rad/s), duration `span / omega`.
    ConstantRate { omega: f64 },
    /// `theta(t) = theta_0 + span s(t / T)`, `s(u) = 10u^3 - 15u^4 + 6u^5`: starts and ends at rest.
    RestToRest { duration: f64 },
}

impl Default for TimeLaw {
    fn default() -> Self {
        TimeLaw::ConstantRate { omega: 1.0 }
    }
}

/// Code of each law in the packed layout (`SetHeader::time_law`, and in the shaders).
pub const CONSTANT_RATE: u32 = 0;
pub const REST_TO_REST: u32 = 1;

impl TimeLaw {
    pub fn validate(&self) -> Result<()> {
        match *self {
            TimeLaw::ConstantRate { omega } if !(omega.is_finite() && omega > 0.0) => {
                Err(GnomonError::BadOmega { value: omega })
            }
            TimeLaw::RestToRest { duration } if !(duration.is_finite() && duration > 0.0) => {
                Err(GnomonError::BadDuration { value: duration })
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
        let u = t / duration;
        let k1 = span / duration;
        let k2 = k1 / duration;
        let k3 = k2 / duration;
        let u2 = u * u;
        Jet::new(
            span * u2 * u * (10.0 + u * (-15.0 + 6.0 * u)),
            k1 * 30.0 * u2 * (1.0 + u * (-2.0 + u)),
            k2 * 60.0 * u * (1.0 + u * (-3.0 + 2.0 * u)),
            k3 * 60.0 * (1.0 + u * (-6.0 + 6.0 * u)),
        )
    } else {
        let omega = span / duration;
        Jet::new(omega * t, omega, 0.0, 0.0)
    }
}

/// Time of sample `k` of `samples` (both ends included), from the integer index (MODEL §10).
pub fn sample_time(k: usize, samples: usize, duration: f64) -> f64 {
    if k + 1 == samples {
        duration
    } else {
        k as f64 * duration / (samples - 1) as f64
    }
}

//! Cubic Hermite segments in the local coordinate `u = (x - x_i) / h` (docs/model.md §3, §10).
//!
//! docs/model.md §3 writes a segment as `y_i + m_i s + c2 s^2 + c3 s^3` in `s = x - x_i`. Substituting
//! `s = h u` gives coefficients that need no division and are what both evaluators (f64 here,
//! f32 in `shaders/common.wgsl`) use, so no sample is ever computed in absolute x:
//!
//! ```text
//! a0 = y_i
//! a1 = m_i h                           (= m_i s / u)
//! a2 = 3 (y_{i+1} - y_i) - (2 m_i + m_{i+1}) h      (= c2 h^2)
//! a3 = (m_i + m_{i+1}) h - 2 (y_{i+1} - y_i)        (= c3 h^3)
//! ```

use crate::jet::Jet;
use crate::real::Real;

/// `a0 + a1 u + a2 u^2 + a3 u^3` on `u in [0, 1]`, its coefficients in the evaluator's scalar
/// (`f64`, four lanes, or a dual number carrying derivatives with respect to the via-points).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct Cubic<T = f64>(pub [T; 4]);

impl Cubic {
    /// The Hermite cubic with values `y0, y1` and slopes `m0, m1` (dy/dx) over a step `h` (may be negative).
    pub(crate) fn hermite(h: f64, y0: f64, y1: f64, m0: f64, m1: f64) -> Self {
        Cubic(hermite_coefficients(h, y0, y1, m0, m1))
    }
}

/// The coefficients of [`Cubic::hermite`] in any scalar that carries derivatives: the plan
/// takes them in `f64`, the gradients (`grad`) in dual numbers, from this one formula.
#[inline]
pub(crate) fn hermite_coefficients<T: Real>(h: T, y0: T, y1: T, m0: T, m1: T) -> [T; 4] {
    let dy = y1 - y0;
    let (two, three) = (T::splat(2.0), T::splat(3.0));
    [
        y0,
        m0 * h,
        three * dy - (two * m0 + m1) * h,
        (m0 + m1) * h - two * dy,
    ]
}

impl<T: Real> Cubic<T> {
    /// Value at `u` (Horner).
    #[inline(always)]
    pub(crate) fn value(&self, u: T) -> T {
        let [a0, a1, a2, a3] = self.0;
        a0 + u * (a1 + u * (a2 + u * a3))
    }

    /// `y(u) - y(0)`, computed without the cancellation of subtracting `a0` (docs/model.md §4).
    #[inline(always)]
    pub(crate) fn rise(&self, u: T) -> T {
        let [_, a1, a2, a3] = self.0;
        u * (a1 + u * (a2 + u * a3))
    }

    /// First, second and third derivatives with respect to `u`.
    #[inline(always)]
    pub(crate) fn derivatives(&self, u: T) -> [T; 3] {
        let [_, a1, a2, a3] = self.0;
        [
            a1 + u * (a2.scale(2.0) + a3.scale(3.0) * u),
            a2.scale(2.0) + a3.scale(6.0) * u,
            a3.scale(6.0),
        ]
    }

    /// The cubic composed with a jet of its argument `u(t)`: `y(u(t))` and its time derivatives.
    #[inline(always)]
    pub(crate) fn compose(&self, u: Jet<T>) -> Jet<T> {
        let [d1, d2, d3] = self.derivatives(u.v);
        u.compose(self.value(u.v), d1, d2, d3)
    }
}

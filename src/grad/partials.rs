//! A value and its partial derivatives in `N` directions: the scalar of the gradients'
//! per-sample kernel (`samples.rs`).
//!
//! `num_dual`'s vector duals (which the CPU stage's Jacobians use, a few operations a set) keep
//! their derivative as an `Option` of an nalgebra vector, and their arithmetic was not inlined:
//! 63% of the per-sample kernel's time went to calls of `Derivative::mul` and `add` (perf,
//! `cargo bench --bench gradients`). This type is the same forward mode on a plain array, every
//! operation inlined, which the compiler turns into AVX2 lanes over the directions.
//!
//! `F` says whether the product and quotient rules fuse their multiply-adds: the AVX2+FMA path
//! (`crate::cpu::Path`) takes `true` (13% faster there, `cargo bench --bench gradients`), the
//! baseline path `false`, where a fused multiply-add would be a call into libm's software fma.
//! The two round differently, within 1e-13 of each other (`grad`'s tests).

use crate::real::Real;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// `re + sum_k eps[k] dx_k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Partials<const N: usize, const F: bool = false> {
    pub re: f64,
    pub eps: [f64; N],
}

/// `a * b + c`, fused where `F` says so.
#[inline(always)]
fn mul_add<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

impl<const N: usize, const F: bool> Partials<N, F> {
    /// A constant.
    #[inline(always)]
    pub(crate) fn constant(re: f64) -> Self {
        Partials { re, eps: [0.0; N] }
    }

    /// `x` with derivative 1 in direction `k`.
    #[inline(always)]
    pub(crate) fn seed(re: f64, k: usize) -> Self {
        let mut p = Self::constant(re);
        p.eps[k] = 1.0;
        p
    }

    /// `f(self)` given `f(re)` and `f'(re)` (the chain rule).
    #[inline(always)]
    fn chain(self, f: f64, df: f64) -> Self {
        Partials {
            re: f,
            eps: self.eps.map(|e| df * e),
        }
    }
}

impl<const N: usize, const F: bool> Default for Partials<N, F> {
    fn default() -> Self {
        Self::constant(0.0)
    }
}

impl<const N: usize, const F: bool> Add for Partials<N, F> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Partials {
            re: self.re + o.re,
            eps: std::array::from_fn(|k| self.eps[k] + o.eps[k]),
        }
    }
}

impl<const N: usize, const F: bool> AddAssign for Partials<N, F> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const N: usize, const F: bool> Sub for Partials<N, F> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Partials {
            re: self.re - o.re,
            eps: std::array::from_fn(|k| self.eps[k] - o.eps[k]),
        }
    }
}

// The product and quotient rules add and subtract inside `*` and `/`.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const N: usize, const F: bool> Mul for Partials<N, F> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Partials {
            re: self.re * o.re,
            eps: std::array::from_fn(|k| mul_add::<F>(self.eps[k], o.re, self.re * o.eps[k])),
        }
    }
}

#[allow(clippy::suspicious_arithmetic_impl)]
impl<const N: usize, const F: bool> Div for Partials<N, F> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let q = self.re * inv;
        Partials {
            re: self.re / o.re,
            eps: std::array::from_fn(|k| mul_add::<F>(-q, o.eps[k], self.eps[k]) * inv),
        }
    }
}

impl<const N: usize, const F: bool> Neg for Partials<N, F> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Partials {
            re: -self.re,
            eps: self.eps.map(|e| -e),
        }
    }
}

impl<const N: usize, const F: bool> Real for Partials<N, F> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self::constant(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn atan(self) -> Self {
        let x = self.re;
        self.chain(x.atan(), 1.0 / (1.0 + x * x))
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2).
        let (y, xr) = (self.re, x.re);
        let r2 = xr * xr + y * y;
        Partials {
            re: y.atan2(xr),
            eps: std::array::from_fn(|k| (xr * self.eps[k] - y * x.eps[k]) / r2),
        }
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        Partials {
            re: self.re * k,
            eps: self.eps.map(|e| e * k),
        }
    }
    #[inline(always)]
    fn shift(self, k: f64) -> Self {
        Partials {
            re: self.re + k,
            eps: self.eps,
        }
    }
    #[inline(always)]
    fn phase(self, den: Self) -> Self {
        // The branch of the scalar path, so the value is the one the evaluator computes.
        if den.re > 0.0 {
            (self / den).atan()
        } else {
            self.atan2(den)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partials_agree_with_num_dual() {
        type D = crate::real::Dual<2>;
        let f = |x: Partials<2>, y: Partials<2>| {
            (x * y / (x + y)).atan() + (x * x + y).sqrt() + y.atan2(x).sin_cos().0
        };
        let g = |x: D, y: D| {
            (x * y / (x + y)).atan() + Real::sqrt(x * x + y) + Real::sin_cos(Real::atan2(y, x)).0
        };
        for (a, b) in [(0.3, 1.7), (-2.0, 0.4), (5.0, -0.1)] {
            let p = f(Partials::seed(a, 0), Partials::seed(b, 1));
            let d = g(crate::real::seed(a, 0), crate::real::seed(b, 1));
            let e = crate::real::derivatives(&d);
            assert!((p.re - d.re).abs() < 1e-15);
            for (x, y) in p.eps.iter().zip(e) {
                assert!((x - y).abs() < 1e-14 * y.abs().max(1.0), "{a} {b}");
            }
        }
    }
}

//! Four samples' values and partial derivatives in `N` directions, lane by lane: the scalar of
//! the constant-rate gradient pass (`steady.rs`), as [`super::partials::Partials`] is of the
//! others.
//!
//! `Partials` keeps one sample's directions in the lanes of a register, so every product
//! broadcasts both values across them and the value itself, its square roots, quotients and
//! arc tangents, are computed one sample at a time (perf, `cargo bench --bench gradients`:
//! broadcasts, shuffles and scalar operations were most of that pass). Here each value and
//! each direction is a register of four samples ([`Lanes`]): every operation is the same
//! vertical instruction, the value's functions are the lanes' own (those of the summary
//! kernel, `eval/uniform.rs`), and a branch on the value is a blend.
//!
//! Loops, not `map` or `from_fn`: a closure is compiled without the AVX2 entry's target
//! features, and the lanes' operations in it would be calls.

use crate::lanes::Lanes;
use crate::real::Real;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// `re + sum_k eps[k] dx_k`, four samples at once.
#[derive(Clone, Copy)]
pub(super) struct Quad<V, const N: usize> {
    pub re: V,
    pub eps: [V; N],
}

impl<V: Lanes, const N: usize> Quad<V, N> {
    /// A constant in every lane.
    #[inline(always)]
    pub(super) fn constant(x: f64) -> Self {
        Self::lanes(splat::<V>(x))
    }

    /// Lanes of constants.
    #[inline(always)]
    pub(super) fn lanes(re: V) -> Self {
        Quad {
            re,
            eps: [V::ZERO; N],
        }
    }

    /// The same in `M >= N` directions, the new ones 0.
    #[inline(always)]
    pub(super) fn widen<const M: usize>(self) -> Quad<V, M> {
        debug_assert!(M >= N);
        let mut eps = [V::ZERO; M];
        eps[..N].copy_from_slice(&self.eps);
        Quad { re: self.re, eps }
    }

    /// `self * u` for lanes of numbers `u`.
    #[inline(always)]
    pub(super) fn times(self, u: V) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e *= u;
        }
        Quad {
            re: self.re * u,
            eps,
        }
    }

    /// `a` where `mask` is set, `b` where it is clear.
    #[inline(always)]
    pub(super) fn select(mask: V, a: Self, b: Self) -> Self {
        let mut eps = b.eps;
        for (e, x) in eps.iter_mut().zip(a.eps) {
            *e = mask.blend(x, *e);
        }
        Quad {
            re: mask.blend(a.re, b.re),
            eps,
        }
    }

    /// `|x|` with derivative `sign(x) dx`, 0 where x is exactly 0 (docs/model.md §13).
    #[inline(always)]
    pub(super) fn abs(self) -> Self {
        self.times(sign(self.re))
    }

    /// `max(0, x)^2`.
    #[inline(always)]
    pub(super) fn excess_sq(self) -> Self {
        let sq = self * self;
        Self::select(self.re.cmp_gt(V::ZERO), sq, Self::constant(0.0))
    }

    /// `f(self)` given `f(re)` and `f'(re)` (the chain rule).
    #[inline(always)]
    fn chain(self, f: V, df: V) -> Self {
        Quad {
            re: f,
            ..self.times(df)
        }
    }
}

/// `sign(x)` lane by lane, 0 at 0 (and at NaN).
#[inline(always)]
pub(super) fn sign<V: Lanes>(x: V) -> V {
    let (one, zero) = (V::ONE, V::ZERO);
    x.cmp_gt(zero).blend(one, x.cmp_lt(zero).blend(-one, zero))
}

/// `x` in every lane (`Lanes::splat`, which `Real::splat` shares its name with).
#[inline(always)]
pub(super) fn splat<V: Lanes>(x: f64) -> V {
    <V as Lanes>::splat(x)
}

/// Whether any lane of a mask is set.
#[inline(always)]
pub(super) fn any<V: Lanes>(mask: V) -> bool {
    mask.to_array().iter().any(|b| b.to_bits() != 0)
}

impl<V: Lanes, const N: usize> Add for Quad<V, N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut eps = self.eps;
        for (e, x) in eps.iter_mut().zip(o.eps) {
            *e += x;
        }
        Quad {
            re: self.re + o.re,
            eps,
        }
    }
}

impl<V: Lanes, const N: usize> Sub for Quad<V, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let mut eps = self.eps;
        for (e, x) in eps.iter_mut().zip(o.eps) {
            *e = *e - x;
        }
        Quad {
            re: self.re - o.re,
            eps,
        }
    }
}

// The product and quotient rules add and subtract inside `*` and `/`.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<V: Lanes, const N: usize> Mul for Quad<V, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut eps = self.eps;
        for (e, x) in eps.iter_mut().zip(o.eps) {
            *e = e.mul_add(o.re, self.re * x);
        }
        Quad {
            re: self.re * o.re,
            eps,
        }
    }
}

#[allow(clippy::suspicious_arithmetic_impl)]
impl<V: Lanes, const N: usize> Div for Quad<V, N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = V::ONE / o.re;
        let q = self.re * inv;
        let mut eps = self.eps;
        for (e, y) in eps.iter_mut().zip(o.eps) {
            // (dx - q dy) / y.
            *e = y.mul_neg_add(q, *e) * inv;
        }
        Quad {
            re: self.re / o.re,
            eps,
        }
    }
}

impl<V: Lanes, const N: usize> Neg for Quad<V, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e = -*e;
        }
        Quad { re: -self.re, eps }
    }
}

impl<V: Lanes + Real, const N: usize> Real for Quad<V, N> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self::constant(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = Lanes::sqrt(self.re);
        self.chain(r, splat::<V>(0.5) / r)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = Lanes::sin_cos(self.re);
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn atan(self) -> Self {
        let x = self.re;
        self.chain(Lanes::atan(x), V::ONE / x.mul_add(x, V::ONE))
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2).
        let (y, xr) = (self.re, x.re);
        let inv_r2 = V::ONE / xr.mul_add(xr, y * y);
        let mut eps = self.eps;
        for (e, dx) in eps.iter_mut().zip(x.eps) {
            *e = dx.mul_neg_add(y, xr * *e) * inv_r2;
        }
        Quad {
            re: Lanes::atan2(y, xr),
            eps,
        }
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self.times(splat(k))
    }
    #[inline(always)]
    fn shift(self, k: f64) -> Self {
        Quad {
            re: self.re + splat::<V>(k),
            eps: self.eps,
        }
    }
    #[inline(always)]
    fn phase(self, den: Self) -> Self {
        // The lanes' branch-free atan2, as the summary kernel takes the direction.
        self.atan2(den)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grad::partials::Partials;
    use wide::f64x4;

    /// Each lane of a `Quad` is the `Partials` of that lane's sample, to a few ulp (the lanes'
    /// arc tangent is a polynomial, not libm's).
    #[test]
    fn each_lane_is_one_samples_partials() {
        let xs = [0.3, -1.7, 2.5, 1e-3];
        let ys = [1.1, 0.4, -0.9, 3.0];
        fn f<T: Real>(x: T, y: T) -> T {
            (x * y / (x + y)).atan() + (x * x + y).sqrt() + y.atan2(x).sin_cos().0
                - y.phase(x).scale(0.5)
        }
        let q = |v: [f64; 4], k: usize| {
            let mut d = Quad::<f64x4, 2>::lanes(f64x4::from(v));
            d.eps[k] = f64x4::ONE;
            d
        };
        let lanes = f(q(xs, 0), q(ys, 1));
        for i in 0..4 {
            let p = f(Partials::<2>::seed(xs[i], 0), Partials::<2>::seed(ys[i], 1));
            let got = [lanes.re, lanes.eps[0], lanes.eps[1]].map(|v| v.to_array()[i]);
            for (g, w) in got.iter().zip([p.re, p.eps[0], p.eps[1]]) {
                assert!(
                    (g - w).abs() <= 1e-14 * w.abs().max(1.0),
                    "lane {i}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn abs_sign_and_excess_take_each_lanes_branch() {
        let mut x = Quad::<f64x4, 1>::lanes(f64x4::from([-2.0, 0.0, 3.0, -0.0]));
        x.eps[0] = f64x4::ONE;
        let a = x.abs();
        assert_eq!(a.re.to_array(), [2.0, 0.0, 3.0, 0.0]);
        assert_eq!(a.eps[0].to_array(), [-1.0, 0.0, 1.0, 0.0]);
        let e = x.excess_sq();
        assert_eq!(e.re.to_array(), [0.0, 0.0, 9.0, 0.0]);
        assert_eq!(e.eps[0].to_array(), [0.0, 0.0, 6.0, 0.0]);
        assert!(any(x.re.cmp_gt(f64x4::ZERO)));
        assert!(!any(x.re.cmp_gt(f64x4::splat(5.0))));
    }
}

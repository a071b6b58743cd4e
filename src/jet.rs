//! Truncated Taylor series ("jets") in time: a value and its first three time derivatives.
//!
//! Pushing `theta(t)` through the interpolants, `atan`, `sin`, `cos` and products gives q, its
//! derivatives and the end-effector's position, velocity, acceleration and jerk from one code path
//! (docs/model.md §6). `shaders/common.wgsl` has the same type as `vec4<f32>` with the same functions.
//! Generic over [`Real`]: `f64`, or four samples at once.

use crate::real::Real;

/// `(f, f', f'', f''')` of some function of time.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Jet<T = f64> {
    pub v: T,
    pub d1: T,
    pub d2: T,
    pub d3: T,
}

impl<T: Real> Jet<T> {
    #[inline(always)]
    pub fn new(v: T, d1: T, d2: T, d3: T) -> Self {
        Jet { v, d1, d2, d3 }
    }

    #[inline(always)]
    pub fn scale(self, k: T) -> Self {
        Jet::new(self.v * k, self.d1 * k, self.d2 * k, self.d3 * k)
    }

    /// `F(self(t))` given `F` and its first three derivatives at `self.v` (Faa di Bruno).
    #[inline(always)]
    pub fn compose(self, f0: T, f1: T, f2: T, f3: T) -> Self {
        let (d1, d2, d3) = (self.d1, self.d2, self.d3);
        Jet::new(
            f0,
            f1 * d1,
            f2 * d1 * d1 + f1 * d2,
            f3 * d1 * d1 * d1 + T::splat(3.0) * f2 * d1 * d2 + f1 * d3,
        )
    }

    /// `sin` and `cos` of this jet, given `sin(self.v)` and `cos(self.v)` (computed by the caller
    /// in whatever precise way it has).
    #[inline(always)]
    pub fn sin_cos_with(self, s: T, c: T) -> (Jet<T>, Jet<T>) {
        (self.compose(s, c, -s, -c), self.compose(c, -s, -c, s))
    }

    /// `atan(self)` with the value supplied by the caller (e.g. `phi_i + atan2` difference).
    #[inline(always)]
    pub fn atan_with(self, value: T) -> Jet<T> {
        let x = self.v;
        let w = T::splat(1.0) / (T::splat(1.0) + x * x);
        let two = T::splat(2.0);
        self.compose(
            value,
            w,
            -(two * x * w * w),
            (T::splat(6.0) * x * x - two) * w * w * w,
        )
    }
}

impl<T: Real> std::ops::Add for Jet<T> {
    type Output = Jet<T>;
    #[inline(always)]
    fn add(self, o: Jet<T>) -> Jet<T> {
        Jet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2, self.d3 + o.d3)
    }
}

/// The product of two jets: Leibniz's rule up to the third derivative.
impl<T: Real> std::ops::Mul for Jet<T> {
    type Output = Jet<T>;
    #[inline(always)]
    fn mul(self, o: Jet<T>) -> Jet<T> {
        let (two, three) = (T::splat(2.0), T::splat(3.0));
        Jet::new(
            self.v * o.v,
            self.d1 * o.v + self.v * o.d1,
            self.d2 * o.v + two * self.d1 * o.d1 + self.v * o.d2,
            self.d3 * o.v + three * (self.d2 * o.d1 + self.d1 * o.d2) + self.v * o.d3,
        )
    }
}

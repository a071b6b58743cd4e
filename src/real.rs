//! The scalar type of the reference evaluator: `f64`, or four `f64` lanes (`wide::f64x4`) so
//! the CPU evaluates four samples of one segment at once. One generic code path serves both
//! (`jet.rs`, `hermite.rs`, `arm.rs`, `eval/`); the lanes' sin, cos and atan are Agner Fog's
//! vector-class polynomials (within a few ulp of libm's).

use std::ops::{Add, Div, Mul, Neg, Sub};
use wide::f64x4;

pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn sin_cos(self) -> (Self, Self);
    fn atan(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    /// `atan2(self, den)` where `den` is usually positive: scalars then take the cheaper
    /// `atan(self / den)`, lanes the branch-free `atan2`.
    fn phase(self, den: Self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn phase(self, den: Self) -> Self {
        if den > 0.0 {
            (self / den).atan()
        } else {
            self.atan2(den)
        }
    }
}

impl Real for f64x4 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64x4::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64x4::sin_cos(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        f64x4::atan(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64x4::atan2(self, x)
    }
    #[inline(always)]
    fn phase(self, den: Self) -> Self {
        f64x4::atan2(self, den)
    }
}

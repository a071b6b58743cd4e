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
    /// `self * k`: the same number as `self * splat(k)`, which a dual number computes with a
    /// product rule whose second half is a product with 0.
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * Self::splat(k)
    }
    /// `self + k`, as [`Real::scale`] is `self * k`.
    #[inline(always)]
    fn shift(self, k: f64) -> Self {
        self + Self::splat(k)
    }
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

/// The AVX2 path's lanes (`crate::lanes`): the same functions as `wide`'s, written over
/// [`crate::lanes::Lanes`], with fused multiply-adds.
#[cfg(target_arch = "x86_64")]
impl Real for crate::lanes::Avx2 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        <Self as crate::lanes::Lanes>::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        crate::lanes::Lanes::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        crate::lanes::Lanes::sin_cos(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        crate::lanes::Lanes::atan(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        crate::lanes::Lanes::atan2(self, x)
    }
    #[inline(always)]
    fn phase(self, den: Self) -> Self {
        crate::lanes::Lanes::atan2(self, den)
    }
}

/// Below this magnitude the lanes' argument reduction (three-part pi/2, Cody and Waite) is
/// exact to the last bits; beyond it the scalar libm functions take over.
const LANE_REDUCTION_LIMIT: f64 = 1e5;

/// `(sin x, cos x)` of four values at once (the CPU stage's per-knot sines and cosines; the
/// lanes' polynomials are within a few ulp of libm's).
pub(crate) fn sin_cos4(x: [f64; 4]) -> [(f64, f64); 4] {
    if x.iter().all(|v| v.abs() < LANE_REDUCTION_LIMIT) {
        let (s, c) = f64x4::from(x).sin_cos();
        let (s, c) = (s.to_array(), c.to_array());
        std::array::from_fn(|i| (s[i], c[i]))
    } else {
        x.map(f64::sin_cos)
    }
}

/// `tan x` of four values at once, as [`sin_cos4`].
pub(crate) fn tan4(x: [f64; 4]) -> [f64; 4] {
    if x.iter().all(|v| v.abs() < LANE_REDUCTION_LIMIT) {
        f64x4::from(x).tan().to_array()
    } else {
        x.map(f64::tan)
    }
}

/// Dual numbers (`num_dual`'s vector duals): the scalar of the gradients (docs/model.md §13),
/// which run the evaluator's own formulas and carry the derivatives with respect to `N`
/// coefficients along.
impl<const N: usize> Real for num_dual::DualSVec64<N> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self::from_re(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        num_dual::DualNum::sqrt(&self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        num_dual::DualNum::sin_cos(&self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        num_dual::DualNum::atan(&self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        num_dual::DualNum::atan2(&self, x)
    }
    #[inline(always)]
    fn phase(self, den: Self) -> Self {
        // The branch of the scalar path, so the value is the one the evaluator computes.
        if den.re > 0.0 {
            num_dual::DualNum::atan(&(self / den))
        } else {
            num_dual::DualNum::atan2(&self, den)
        }
    }
}

/// A dual number of `N` directions (`num_dual`'s vector dual): the scalar of the gradients.
pub(crate) type Dual<const N: usize> = num_dual::DualSVec64<N>;

/// `x` with derivative 1 in direction `k`.
#[inline]
pub(crate) fn seed<const N: usize>(x: f64, k: usize) -> Dual<N> {
    Dual::<N>::from_re(x).derivative(k)
}

/// The derivative part of a dual number as an array (zeros where it carries none).
#[inline]
pub(crate) fn derivatives<const N: usize>(x: &Dual<N>) -> [f64; N] {
    let v = x.eps.unwrap_generic(nalgebra::Const::<N>, nalgebra::U1);
    std::array::from_fn(|k| v[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_trig_matches_libm() {
        let mut x = -1e4;
        while x < 1e4 {
            let xs = [x, x + 0.1, x * 0.37, 1.57];
            for (v, (s, c)) in xs.iter().zip(sin_cos4(xs)) {
                assert!(
                    (s - v.sin()).abs() <= 4e-16 && (c - v.cos()).abs() <= 4e-16,
                    "{v}"
                );
            }
            for (v, t) in xs.iter().zip(tan4(xs)) {
                assert!((t - v.tan()).abs() <= 4e-16 * v.tan().abs().max(1.0), "{v}");
            }
            x += 77.7;
        }
        // Past the limit the scalar functions answer.
        let far = [1e6, 1e7, 2.0, 3.0];
        assert_eq!(sin_cos4(far)[0], 1e6f64.sin_cos());
    }
}

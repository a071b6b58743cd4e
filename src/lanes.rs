//! Four f64 lanes on the instructions this CPU has: what the constant-rate kernel
//! (`eval/uniform.rs`, the sweep's hot path) and the jet kernel of the other time laws
//! (`eval/mod.rs`, through [`crate::real::Real`]) compute in, chosen at run time
//! ([`crate::cpu::Path`]).
//!
//! The kernel is written once, generic over [`Lanes`], and compiled twice:
//! - [`Avx2`]: one AVX register, fused multiply-adds; entered only through a
//!   `#[target_feature(enable = "avx2,fma")]` function, once the CPU was found to have both, so
//!   that every inlined operation below it compiles to those instructions.
//! - `wide::f64x4` as the crate is built (for the x86-64 baseline: two SSE2 registers, a
//!   multiply and an add where the other path fuses them).
//!
//! The two give the same figures to a few ulp (FMA rounds once where the baseline rounds
//! twice); `eval::uniform`'s tests and `tests/cpu_guard.rs` (under qemu's CPU models) hold them together. Every operation is `#[inline(always)]`:
//! a call left standing would be compiled without the entry's extensions.

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Sub};

/// Four f64 lanes and the operations the constant-rate kernel takes of them, named as `wide`
/// names them. Masks are lanes with all bits set (true) or clear (false).
pub(crate) trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<f64, Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + MulAssign
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + From<[f64; 4]>
    + bytemuck::Pod
{
    const ZERO: Self;
    const ONE: Self;
    fn splat(x: f64) -> Self;
    fn to_array(self) -> [f64; 4];
    /// Lanes from their bit patterns.
    fn from_bits(bits: [u64; 4]) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// Rounded to the nearest integer, ties to even.
    fn round(self) -> Self;
    /// The larger, or `self` where `rhs` is NaN (as `f64::max`).
    fn max(self, rhs: Self) -> Self;
    /// The larger, `rhs` where either is NaN (the instruction's own rule).
    fn fast_max(self, rhs: Self) -> Self;
    /// `self m + a`.
    fn mul_add(self, m: Self, a: Self) -> Self;
    /// `self m - a`.
    fn mul_sub(self, m: Self, a: Self) -> Self;
    /// `a - self m`.
    fn mul_neg_add(self, m: Self, a: Self) -> Self;
    /// `t` where the mask `self` is set, `f` where it is clear.
    fn blend(self, t: Self, f: Self) -> Self;
    fn cmp_eq(self, rhs: Self) -> Self;
    fn cmp_ge(self, rhs: Self) -> Self;
    fn cmp_gt(self, rhs: Self) -> Self;
    fn cmp_lt(self, rhs: Self) -> Self;
    /// Set where the sign bit is (-0.0 included).
    fn sign_mask(self) -> Self;
    /// Flips the sign of the lanes where `signs` has its sign bit set.
    fn flip_signs(self, signs: Self) -> Self;

    /// `(sin x, cos x)`: Agner Fog's vector-class polynomials with a three-part Cody-Waite
    /// reduction, as `wide` has them (within a few ulp of libm's for |x| < 1e5).
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        sin_cos(self)
    }

    /// `atan x`: the vector-class rational approximation with its three ranges, as `wide`
    /// has it.
    #[inline(always)]
    fn atan(self) -> Self {
        let (z, offset) = atan_reduce(self.abs());
        let re = atan_core(z) + offset;
        self.sign_mask().blend(-re, re)
    }

    /// `atan2(self, x)` (self the ordinate): the same steps as `wide`'s `atan2`, quadrant by
    /// quadrant (atan2(0, 0) is 0; both infinite give the octant's diagonal).
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        let y = self;
        let k = Self::splat;
        let (x1, y1) = (x.abs(), y.abs());
        let swap = y1.cmp_gt(x1);
        let (mut x2, mut y2) = (swap.blend(y1, x1), swap.blend(x1, y1));
        let infinite = |v: Self| v.abs().cmp_eq(k(f64::INFINITY));
        let both_infinite = infinite(x) & infinite(y);
        if both_infinite.to_array().iter().any(|b| b.to_bits() != 0) {
            x2 = both_infinite.blend(x2 & -Self::ONE, x2);
            y2 = both_infinite.blend(y2 & -Self::ONE, y2);
        }
        let (z, offset) = atan_reduce(y2 / x2);
        let mut re = atan_core(z) + offset;
        re = swap.blend(k(std::f64::consts::FRAC_PI_2) - re, re);
        re = (x | y).cmp_eq(Self::ZERO).blend(Self::ZERO, re);
        re = x.sign_mask().blend(k(std::f64::consts::PI) - re, re);
        y.sign_mask().blend(-re, re)
    }
}

/// `atan` of `t >= 0` as `atan z + offset`: `z = t` below 0.66, `(t - 1) / (t + 1)` up to
/// `1 + sqrt 2` (offset pi/4), `-1 / t` above (offset pi/2); the offsets carry pi's next bits.
#[inline(always)]
fn atan_reduce<V: Lanes>(t: V) -> (V, V) {
    const MORE_BITS: f64 = 6.123_233_995_736_766E-17;
    let k = V::splat;
    let not_big = k(std::f64::consts::SQRT_2 + 1.0).cmp_ge(t);
    let not_small = t.cmp_ge(k(0.66));
    let s = not_small
        & not_big.blend(
            k(std::f64::consts::FRAC_PI_4),
            k(std::f64::consts::FRAC_PI_2),
        );
    let fac = not_small & not_big.blend(k(MORE_BITS * 0.5), k(MORE_BITS));
    let a = not_big & t;
    let a = not_small.blend(a - V::ONE, a);
    let b = not_big & V::ONE;
    let b = not_small.blend(b + t, b);
    (a / b, s + fac)
}

/// Cephes' atan numerator `P` and denominator `Q` (its leading coefficient 1) on
/// `|z| <= 0.66`, digit for digit as published (and as `wide` has them).
#[allow(clippy::excessive_precision)]
pub(crate) const ATAN_P: [f64; 5] = [
    -6.485021904942025371773E1,
    -1.228866684490136173410E2,
    -7.500855792314704667340E1,
    -1.615753718733365076637E1,
    -8.750608600031904122785E-1,
];
/// See [`ATAN_P`].
#[allow(clippy::excessive_precision)]
pub(crate) const ATAN_Q: [f64; 5] = [
    1.945506571482613964425E2,
    4.853903996359136964868E2,
    4.328810604912902668951E2,
    1.650270098316988542046E2,
    2.485846490142306297962E1,
];

/// `atan z` for `|z| <= 0.66` (the Cephes rational function).
#[inline(always)]
fn atan_core<V: Lanes>(z: V) -> V {
    use crate::lanes::{ATAN_P as P, ATAN_Q as Q};
    let k = V::splat;
    let zz = z * z;
    let (x2, x4) = (zz * zz, zz * zz * (zz * zz));
    // wide's polynomial_4! and polynomial_5n! (the latter's leading coefficient 1).
    let px = k(P[3])
        .mul_add(zz, k(P[2]))
        .mul_add(x2, k(P[1]).mul_add(zz, k(P[0])))
        + k(P[4]) * x4;
    let qx = x2.mul_add(
        zz.mul_add(k(Q[3]), k(Q[2])),
        x4.mul_add(k(Q[4]) + zz, zz.mul_add(k(Q[1]), k(Q[0]))),
    );
    (px / qx).mul_add(z * zz, z)
}

/// The Cephes coefficients of sin and cos on [-pi/4, pi/4], digit for digit as published.
#[allow(clippy::excessive_precision)]
const SIN: [f64; 6] = [
    -1.66666666666666307295E-1,
    8.33333333332211858878E-3,
    -1.98412698295895385996E-4,
    2.75573136213857245213E-6,
    -2.50507477628578072866E-8,
    1.58962301576546568060E-10,
];
#[allow(clippy::excessive_precision)]
const COS: [f64; 6] = [
    4.16666666666665929218E-2,
    -1.38888888888730564116E-3,
    2.48015872888517045348E-5,
    -2.75573141792967388112E-7,
    2.08757008419747316778E-9,
    -1.13585365213876817300E-11,
];

/// `c0 + c1 x + ... + c5 x^5` in Estrin's scheme, as `wide`'s `polynomial_5!`.
#[inline(always)]
fn polynomial_5<V: Lanes>(x: V, c: &[f64; 6]) -> V {
    let k = V::splat;
    let (x2, x4) = (x * x, x * x * (x * x));
    k(c[3]).mul_add(x, k(c[2])).mul_add(
        x2,
        k(c[5])
            .mul_add(x, k(c[4]))
            .mul_add(x4, k(c[1]).mul_add(x, k(c[0]))),
    )
}

/// [`Lanes::sin_cos`], the same steps as `wide::f64x4::sin_cos`; the quadrant's integer
/// arithmetic is done lane by lane (as `wide` does its `round_int`).
#[inline(always)]
fn sin_cos<V: Lanes>(x: V) -> (V, V) {
    // pi/2 in three parts (Cephes' DP1..3 for pi/4, doubled), written as the shortest
    // decimals of the same f64 values.
    const DP1: f64 = 7.853_981_554_508_209E-1 * 2.;
    const DP2: f64 = 7.946_627_356_147_928E-9 * 2.;
    const DP3: f64 = 3.061_616_997_868_383E-17 * 2.;
    let k = V::splat;
    let xa = x.abs();
    let y = (xa * k(2.0 / std::f64::consts::PI)).round();
    let q = y.to_array().map(|y| y as i64);
    let r = y.mul_neg_add(k(DP3), y.mul_neg_add(k(DP2), y.mul_neg_add(k(DP1), xa)));
    let r2 = r * r;
    let mut s = (r * r2).mul_add(polynomial_5(r2, &SIN), r);
    let mut c = (r2 * r2).mul_add(polynomial_5(r2, &COS), r2.mul_neg_add(k(0.5), V::ONE));
    // Past 2^53 the quadrant is lost: sin 0, cos 1 there (NaN and infinity stay NaN).
    let overflow = V::from_bits(std::array::from_fn(|i| {
        if q[i] > 0x80000000000000 && xa.to_array()[i].is_finite() {
            u64::MAX
        } else {
            0
        }
    }));
    s = overflow.blend(V::ZERO, s);
    c = overflow.blend(V::ONE, c);
    let swap = V::from_bits(q.map(|q| if q & 1 != 0 { u64::MAX } else { 0 }));
    let x_bits = x.to_array().map(f64::to_bits);
    let sin_signs = V::from_bits(std::array::from_fn(|i| ((q[i] as u64) << 62) ^ x_bits[i]));
    let cos_signs = V::from_bits(q.map(|q| ((q.wrapping_add(1) & 2) as u64) << 62));
    (
        swap.blend(c, s).flip_signs(sin_signs),
        swap.blend(s, c).flip_signs(cos_signs),
    )
}

impl Lanes for wide::f64x4 {
    const ZERO: Self = wide::f64x4::ZERO;
    const ONE: Self = wide::f64x4::ONE;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        wide::f64x4::splat(x)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        wide::f64x4::to_array(self)
    }
    #[inline(always)]
    fn from_bits(bits: [u64; 4]) -> Self {
        bytemuck::cast(bits)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        wide::f64x4::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        wide::f64x4::sqrt(self)
    }
    #[inline(always)]
    fn round(self) -> Self {
        wide::f64x4::round(self)
    }
    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        wide::f64x4::max(self, rhs)
    }
    #[inline(always)]
    fn fast_max(self, rhs: Self) -> Self {
        wide::f64x4::fast_max(self, rhs)
    }
    #[inline(always)]
    fn mul_add(self, m: Self, a: Self) -> Self {
        wide::f64x4::mul_add(self, m, a)
    }
    #[inline(always)]
    fn mul_sub(self, m: Self, a: Self) -> Self {
        wide::f64x4::mul_sub(self, m, a)
    }
    #[inline(always)]
    fn mul_neg_add(self, m: Self, a: Self) -> Self {
        wide::f64x4::mul_neg_add(self, m, a)
    }
    #[inline(always)]
    fn blend(self, t: Self, f: Self) -> Self {
        wide::f64x4::blend(self, t, f)
    }
    #[inline(always)]
    fn cmp_eq(self, rhs: Self) -> Self {
        wide::CmpEq::cmp_eq(self, rhs)
    }
    #[inline(always)]
    fn cmp_ge(self, rhs: Self) -> Self {
        wide::CmpGe::cmp_ge(self, rhs)
    }
    #[inline(always)]
    fn cmp_gt(self, rhs: Self) -> Self {
        wide::CmpGt::cmp_gt(self, rhs)
    }
    #[inline(always)]
    fn cmp_lt(self, rhs: Self) -> Self {
        wide::CmpLt::cmp_lt(self, rhs)
    }
    #[inline(always)]
    fn sign_mask(self) -> Self {
        let bits: wide::i64x4 = bytemuck::cast(self);
        bytemuck::cast(wide::CmpLt::cmp_lt(bits, wide::i64x4::ZERO))
    }
    #[inline(always)]
    fn flip_signs(self, signs: Self) -> Self {
        wide::f64x4::flip_signs(self, signs)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        wide::f64x4::sin_cos(self)
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Lanes;
    use std::arch::x86_64::*;
    use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Sub};

    /// Four lanes in one AVX register.
    ///
    /// Its operations are AVX, AVX2 and FMA instructions: a value of this type may only be
    /// made where `crate::cpu::Path::Avx2Fma` was found available, and is, only under the
    /// `#[target_feature(enable = "avx2,fma")]` entries that `eval/uniform.rs` and
    /// `eval/mod.rs` take on that path, and in tests that ask first (the `SAFETY` of each
    /// `unsafe` block here).
    #[derive(Clone, Copy)]
    #[repr(transparent)]
    pub(crate) struct Avx2(__m256d);

    // SAFETY: four f64, any bit pattern valid, no padding.
    unsafe impl bytemuck::Zeroable for Avx2 {}
    // SAFETY: as above.
    unsafe impl bytemuck::Pod for Avx2 {}

    /// One operation on the path's instructions; see [`Avx2`] for why this is sound.
    macro_rules! avx {
        ($e:expr) => {
            // SAFETY: an `Avx2` exists only on a CPU with AVX2 and FMA ([`Avx2`]).
            unsafe { $e }
        };
    }

    macro_rules! binary {
        ($tr:ident, $f:ident, $op:ident) => {
            impl $tr for Avx2 {
                type Output = Avx2;
                #[inline(always)]
                fn $f(self, rhs: Avx2) -> Avx2 {
                    Avx2(avx!($op(self.0, rhs.0)))
                }
            }
        };
    }
    binary!(Add, add, _mm256_add_pd);
    binary!(Sub, sub, _mm256_sub_pd);
    binary!(Mul, mul, _mm256_mul_pd);
    binary!(Div, div, _mm256_div_pd);
    binary!(BitAnd, bitand, _mm256_and_pd);
    binary!(BitOr, bitor, _mm256_or_pd);

    impl Mul<f64> for Avx2 {
        type Output = Avx2;
        #[inline(always)]
        fn mul(self, rhs: f64) -> Avx2 {
            self * Avx2::splat(rhs)
        }
    }
    impl Neg for Avx2 {
        type Output = Avx2;
        #[inline(always)]
        fn neg(self) -> Avx2 {
            Avx2(avx!(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))))
        }
    }
    impl AddAssign for Avx2 {
        #[inline(always)]
        fn add_assign(&mut self, rhs: Avx2) {
            *self = *self + rhs;
        }
    }
    impl MulAssign for Avx2 {
        #[inline(always)]
        fn mul_assign(&mut self, rhs: Avx2) {
            *self = *self * rhs;
        }
    }
    impl From<[f64; 4]> for Avx2 {
        #[inline(always)]
        fn from(a: [f64; 4]) -> Avx2 {
            Avx2(avx!(_mm256_loadu_pd(a.as_ptr())))
        }
    }

    impl Avx2 {
        #[inline(always)]
        fn cmp<const OP: i32>(self, rhs: Avx2) -> Avx2 {
            Avx2(avx!(_mm256_cmp_pd::<OP>(self.0, rhs.0)))
        }
    }

    impl Lanes for Avx2 {
        // SAFETY (of the two): plain bits, no instruction runs.
        const ZERO: Self = unsafe { std::mem::transmute::<[f64; 4], Avx2>([0.0; 4]) };
        const ONE: Self = unsafe { std::mem::transmute::<[f64; 4], Avx2>([1.0; 4]) };
        #[inline(always)]
        fn splat(x: f64) -> Self {
            Avx2(avx!(_mm256_set1_pd(x)))
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            bytemuck::cast(self)
        }
        #[inline(always)]
        fn from_bits(bits: [u64; 4]) -> Self {
            bytemuck::cast(bits)
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Avx2(avx!(_mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0)))
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            Avx2(avx!(_mm256_sqrt_pd(self.0)))
        }
        #[inline(always)]
        fn round(self) -> Self {
            Avx2(avx!(_mm256_round_pd::<
                { _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC },
            >(self.0)))
        }
        #[inline(always)]
        fn max(self, rhs: Self) -> Self {
            // maxpd gives its second operand where either is NaN: keep self where rhs is.
            let is_nan = rhs.cmp::<_CMP_UNORD_Q>(rhs);
            is_nan.blend(self, self.fast_max(rhs))
        }
        #[inline(always)]
        fn fast_max(self, rhs: Self) -> Self {
            Avx2(avx!(_mm256_max_pd(self.0, rhs.0)))
        }
        #[inline(always)]
        fn mul_add(self, m: Self, a: Self) -> Self {
            Avx2(avx!(_mm256_fmadd_pd(self.0, m.0, a.0)))
        }
        #[inline(always)]
        fn mul_sub(self, m: Self, a: Self) -> Self {
            Avx2(avx!(_mm256_fmsub_pd(self.0, m.0, a.0)))
        }
        #[inline(always)]
        fn mul_neg_add(self, m: Self, a: Self) -> Self {
            Avx2(avx!(_mm256_fnmadd_pd(self.0, m.0, a.0)))
        }
        #[inline(always)]
        fn blend(self, t: Self, f: Self) -> Self {
            Avx2(avx!(_mm256_blendv_pd(f.0, t.0, self.0)))
        }
        #[inline(always)]
        fn cmp_eq(self, rhs: Self) -> Self {
            self.cmp::<_CMP_EQ_OQ>(rhs)
        }
        #[inline(always)]
        fn cmp_ge(self, rhs: Self) -> Self {
            self.cmp::<_CMP_GE_OQ>(rhs)
        }
        #[inline(always)]
        fn cmp_gt(self, rhs: Self) -> Self {
            self.cmp::<_CMP_GT_OQ>(rhs)
        }
        #[inline(always)]
        fn cmp_lt(self, rhs: Self) -> Self {
            self.cmp::<_CMP_LT_OQ>(rhs)
        }
        #[inline(always)]
        fn sign_mask(self) -> Self {
            Avx2(avx!(_mm256_castsi256_pd(_mm256_cmpgt_epi64(
                _mm256_setzero_si256(),
                _mm256_castpd_si256(self.0)
            ))))
        }
        #[inline(always)]
        fn flip_signs(self, signs: Self) -> Self {
            Avx2(avx!(_mm256_xor_pd(
                self.0,
                _mm256_and_pd(signs.0, _mm256_set1_pd(-0.0))
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const VALUES: [f64; 16] = [
        0.0,
        1e-300,
        1e-9,
        0.3,
        0.65,
        0.66,
        0.67,
        1.0,
        2.41,
        2.42,
        7.0,
        1e9,
        1e300,
        f64::INFINITY,
        f64::NAN,
        0.5,
    ];

    /// Every pair of `VALUES` with every sign, four at a time.
    fn quads() -> Vec<([f64; 4], [f64; 4])> {
        let mut pairs = vec![];
        for &a in &VALUES {
            for &b in &VALUES {
                for (sy, sx) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                    pairs.push((sy * a, sx * b));
                }
            }
        }
        pairs
            .chunks(4)
            .map(|c| {
                (
                    std::array::from_fn(|i| c[i].0),
                    std::array::from_fn(|i| c[i].1),
                )
            })
            .collect()
    }

    /// The generic atan and atan2 on `wide`'s lanes are `wide`'s own, bit for bit.
    #[test]
    fn atan_and_atan2_are_wides() {
        use wide::f64x4;
        for (y, x) in quads() {
            let (y, x) = (f64x4::from(y), f64x4::from(x));
            let same = |a: f64x4, b: f64x4| {
                a.to_array()
                    .iter()
                    .zip(b.to_array())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            };
            assert!(same(Lanes::atan2(y, x), f64x4::atan2(y, x)), "{y:?} {x:?}");
            assert!(same(Lanes::atan(y), f64x4::atan(y)), "{y:?}");
        }
    }

    /// On the AVX2 lanes (fused multiply-adds), within 4 ulp of libm's, NaN where it is NaN,
    /// at the axes, the octants' edges and the infinities.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_atan_and_atan2_match_libm() {
        if !crate::cpu::Path::Avx2Fma.available() {
            eprintln!("this CPU has no AVX2: the baseline's lanes are tested above");
            return;
        }
        #[target_feature(enable = "avx2,fma")]
        fn both(y: [f64; 4], x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
            let (y, x) = (Avx2::from(y), Avx2::from(x));
            (Lanes::atan2(y, x).to_array(), Lanes::atan(y).to_array())
        }
        let close = |got: f64, want: f64| {
            (got.is_nan() && want.is_nan())
                || got == want
                || (got - want).abs() <= 4.0 * f64::EPSILON * want.abs()
        };
        for (y, x) in quads() {
            // SAFETY: the CPU has AVX2 and FMA (asked above).
            let (atan2, atan) = unsafe { both(y, x) };
            for i in 0..4 {
                assert!(
                    close(atan2[i], y[i].atan2(x[i])),
                    "atan2({}, {}) = {}",
                    y[i],
                    x[i],
                    atan2[i]
                );
                assert!(close(atan[i], y[i].atan()), "atan({}) = {}", y[i], atan[i]);
            }
        }
    }
}

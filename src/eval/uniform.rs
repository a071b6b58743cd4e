//! The summary of a constant-rate set: the sweep's hot path, in a form that does only the work
//! the summary needs (docs/model.md §6, §8; "Constant rate in path coordinates").
//!
//! Under the constant-rate law theta is linear in time, so on one segment every time derivative
//! is a power of `kappa = omega / h` times the derivative in the segment's coordinate
//! `u = (theta - theta_i) / h`: the kernel differentiates in `u` (where the polar interpolant is
//! a plain cubic and its chain rule costs nothing) and scales once. The summary needs only the
//! magnitudes of the tip's velocity, acceleration and jerk, which do not depend on the azimuth:
//! in the frame that turns with theta (radial, tangential, vertical) the horizontal part of
//! `P = rho e^{i theta}` has the derivatives `e^{i theta} (rho_u + i h rho)`, ..., so no sine or
//! cosine of theta is taken. The general kernel ([`super::kinematics`], which the shaders
//! mirror) gives the same figures to rounding; the tests hold the two together.

use super::summary::{push_lanes, Accumulator, Figures, WEIGHTED};
use super::{segment_starts, Summary};
use crate::arm::Arm;
use crate::contract::{max_neutral, Max, SUM_SLOTS};
use crate::plan::{Plan, Segment};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use wide::{f64x4, i64x4, CmpEq, CmpGe, CmpGt, CmpLt};

/// One segment's constants, lane by lane: the same segment in every lane (the common case) or,
/// for four samples that straddle a knot, each lane's own.
struct SegmentLanes {
    theta_start: f64x4,
    /// h, h^2, h^3 (theta_u = h: the turning frame's rate in u).
    h_powers: [f64x4; 3],
    inv_h: f64x4,
    /// R(u) coefficients, and `2 r2`, `3 r3`, `6 r3` for its derivatives.
    r: [f64x4; 4],
    r_deriv: [f64x4; 3],
    phi_start: f64x4,
    inv_h_phi: f64x4,
    /// l(w) coefficients and `2 l2`, `3 l3`, `6 l3`.
    l: [f64x4; 4],
    l_deriv: [f64x4; 3],
    /// Lanes where l is a function of theta (all bits set) rather than of phi.
    l_in_theta: f64x4,
}

impl SegmentLanes {
    fn of(segs: [&Segment; 4]) -> Self {
        let lanes = |f: &dyn Fn(&Segment) -> f64| f64x4::from(segs.map(f));
        let deriv = |c: [f64x4; 4]| [c[2] * 2.0, c[3] * 3.0, c[3] * 6.0];
        let r = std::array::from_fn(|i| lanes(&|s| s.r[i]));
        let l = std::array::from_fn(|i| lanes(&|s| s.l[i]));
        SegmentLanes {
            theta_start: lanes(&|s| s.theta_start),
            h_powers: [1, 2, 3].map(|p| lanes(&|s| s.h_theta.powi(p))),
            inv_h: lanes(&|s| 1.0 / s.h_theta),
            r,
            r_deriv: deriv(r),
            phi_start: lanes(&|s| s.phi_start),
            inv_h_phi: lanes(&|s| 1.0 / s.h_phi),
            l,
            l_deriv: deriv(l),
            l_in_theta: lanes(&|s| f64::from(s.l_in_theta)).cmp_eq(f64x4::ONE),
        }
    }
}

/// A value and its first three derivatives in `u`.
#[derive(Clone, Copy)]
struct UJet {
    v: f64x4,
    d1: f64x4,
    d2: f64x4,
    d3: f64x4,
}

impl UJet {
    /// Leibniz's rule.
    #[inline(always)]
    fn mul(self, o: UJet) -> UJet {
        UJet {
            v: self.v * o.v,
            d1: fma(self.d1, o.v, self.v * o.d1),
            d2: fma(self.d2, o.v, fma(self.d1 + self.d1, o.d1, self.v * o.d2)),
            d3: fma(
                self.d3,
                o.v,
                fma(
                    fma(self.d2, o.d1, self.d1 * o.d2),
                    f64x4::splat(3.0),
                    self.v * o.d3,
                ),
            ),
        }
    }

    /// `F(self)` given `F` and its derivatives at `self.v` (Faa di Bruno).
    #[inline(always)]
    fn compose(self, f0: f64x4, f1: f64x4, f2: f64x4, f3: f64x4) -> UJet {
        let (d1, d2) = (self.d1, self.d2);
        let d1_sq = d1 * d1;
        UJet {
            v: f0,
            d1: f1 * d1,
            d2: fma(f2, d1_sq, f1 * d2),
            d3: fma(f3 * d1_sq, d1, fma(3.0 * f2 * d1, d2, f1 * self.d3)),
        }
    }
}

/// `a b + c`, fused where the CPU has FMA (one rounding instead of two).
#[inline(always)]
fn fma(a: f64x4, b: f64x4, c: f64x4) -> f64x4 {
    a.mul_add(b, c)
}

/// A cubic `c0 + c1 w + c2 w^2 + c3 w^3` (with `deriv = [2 c2, 3 c3, 6 c3]`) and its first three
/// derivatives at `w`, the value split as `c0 + rise` (the rise keeps its precision near the knot).
#[inline(always)]
fn cubic(c: &[f64x4; 4], deriv: &[f64x4; 3], w: f64x4) -> (f64x4, [f64x4; 4]) {
    let rise = w * fma(w, fma(w, c[3], c[2]), c[1]);
    let d1 = fma(w, fma(deriv[1], w, deriv[0]), c[1]);
    let d2 = fma(deriv[2], w, deriv[0]);
    (rise, [c[0] + rise, d1, d2, deriv[2]])
}

/// `(atan2(y, x), 1 / s)`, with two divisions where `y.atan2(x)` and `1 / s` take four:
/// the octant reduction divides once (wide's `atan2` divides for `y / x` and again for the
/// reduced argument), and the rational `P / Q` shares its division with `1 / s`. The same
/// reduction and Cephes coefficients as wide's (Agner Fog's) `atan2`; the tests hold it to
/// libm's `atan2`.
#[inline(always)]
// Cephes's coefficients, digit for digit as published (and as wide has them).
#[allow(clippy::excessive_precision)]
fn atan2_and_reciprocal(y: f64x4, x: f64x4, s: f64x4) -> (f64x4, f64x4) {
    const P: [f64; 5] = [
        -6.485021904942025371773E1,
        -1.228866684490136173410E2,
        -7.500855792314704667340E1,
        -1.615753718733365076637E1,
        -8.750608600031904122785E-1,
    ];
    const Q: [f64; 5] = [
        1.945506571482613964425E2,
        4.853903996359136964868E2,
        4.328810604912902668951E2,
        1.650270098316988542046E2,
        2.485846490142306297962E1,
    ];
    let c = f64x4::splat;
    let (ay, ax) = (y.abs(), x.abs());
    // Into the first octant (n <= d); the blends carry a NaN through.
    let swap = ay.cmp_gt(ax);
    let (n, d) = (swap.blend(ax, ay), swap.blend(ay, ax));
    // atan(n / d) = pi/4 + atan((n - d) / (n + d)) from n / d = 0.66 on, so |z| <= 0.66.
    let medium = n.cmp_ge(d * 0.66);
    // (At y = x = 0 the denominator is 0; 1 keeps z, and with it 1 / s, finite.)
    let den = medium.blend(n + d, d);
    let z = medium.blend(n - d, n) / den.cmp_eq(f64x4::ZERO).blend(f64x4::ONE, den);
    let zz = z * z;
    let horner =
        |init: f64x4, coef: &[f64]| coef.iter().rev().fold(init, |acc, &k| fma(acc, zz, c(k)));
    let p = horner(c(P[4]), &P[..4]);
    let q = horner(zz + c(Q[4]), &Q[..4]);
    let inv = f64x4::ONE / (q * s);
    let mut re = fma(p * s * inv, z * zz, z) + (medium & c(FRAC_PI_4));
    re = swap.blend(c(FRAC_PI_2) - re, re);
    re = (x | y).cmp_eq(f64x4::ZERO).blend(f64x4::ZERO, re);
    re = sign_mask(x).blend(c(PI) - re, re);
    (sign_mask(y).blend(-re, re), q * inv)
}

/// All bits set in the lanes whose sign bit is set (-0.0 included, as libm's `atan2` reads it).
#[inline(always)]
fn sign_mask(v: f64x4) -> f64x4 {
    let bits: i64x4 = bytemuck::cast(v);
    bytemuck::cast(bits.cmp_lt(i64x4::ZERO))
}

/// The figures of four samples of one set at theta offsets `offset` (theta - theta_0), the
/// rate `omega`, on the plane `plane`.
#[inline(always)]
fn figures(seg: &SegmentLanes, arm: &Arm, plane: f64, omega: f64, offset: f64x4) -> Figures {
    let u = (offset - seg.theta_start) * seg.inv_h;
    // §4 polar interpolant R(u) and phi - phi_i = atan2((R - R_i) L, L^2 + R R_i).
    let (rise, [r, r1, r2, r3]) = cubic(&seg.r, &seg.r_deriv, u);
    // phi = atan(x), x = R / L: its u-derivatives; sin and cos of phi are algebraic in x.
    let inv_plane = 1.0 / plane;
    let x = r * inv_plane;
    let (x1, x2, x3) = (r1 * inv_plane, r2 * inv_plane, r3 * inv_plane);
    // phi - phi_i = atan2((R - R_i) L, L^2 + R R_i); cos(phi) = 1 / sqrt(1 + x^2).
    let (dphi, cp) = atan2_and_reciprocal(
        rise * plane,
        f64x4::splat(plane * plane) + r * seg.r[0],
        (f64x4::ONE + x * x).sqrt(),
    );
    let sp = x * cp;
    let w = cp * cp; // atan'(x) = 1 / (1 + x^2)
    let phi = UJet {
        v: dphi,
        d1: x1,
        d2: x2,
        d3: x3,
    }
    .compose(
        dphi,
        w,
        {
            let xw = x * w;
            -(xw + xw) * w
        },
        (6.0 * x * x - 2.0) * w * w * w,
    );
    // §4 radial interpolant, in (phi - phi_i) / h_phi or, where l is a function of theta, in u.
    let pick = |in_theta: f64, in_phi: f64x4| seg.l_in_theta.blend(f64x4::splat(in_theta), in_phi);
    let arg = UJet {
        v: seg.l_in_theta.blend(u, phi.v * seg.inv_h_phi),
        d1: pick(1.0, phi.d1 * seg.inv_h_phi),
        d2: pick(0.0, phi.d2 * seg.inv_h_phi),
        d3: pick(0.0, phi.d3 * seg.inv_h_phi),
    };
    let (_, [l0, l1, l2, l3]) = cubic(&seg.l, &seg.l_deriv, arg.v);
    let l = arg.compose(l0, l1, l2, l3);
    // §6 the tip in the turning frame: rho = l sin(phi) out, z = l cos(phi) up.
    let rho = l.mul(phi.compose(sp, cp, -sp, -cp));
    let z = l.mul(phi.compose(cp, -sp, -cp, sp));
    let [h, h2, h3] = seg.h_powers;
    let sq = |a: f64x4, b: f64x4, c: f64x4| fma(a, a, fma(b, b, c * c));
    let v2u = sq(rho.d1, h * rho.v, z.d1);
    let a2u = sq(rho.d2 - h2 * rho.v, (h + h) * rho.d1, z.d2);
    let three = f64x4::splat(3.0);
    let j2u = sq(
        rho.d3 - three * h2 * rho.d1,
        three * h * rho.d2 - h3 * rho.v,
        z.d3,
    );
    // Back to time: d/dt = kappa d/du.
    let kappa = seg.inv_h * omega;
    let k2 = kappa * kappa;
    let qd = [f64x4::splat(omega), kappa * phi.d1, kappa * l.d1];
    let qdd = [f64x4::ZERO, k2 * phi.d2, k2 * l.d2];
    Figures {
        q: [offset, seg.phi_start + dphi, l.v],
        qd,
        qdd,
        v2: k2 * v2u,
        a2: k2 * k2 * a2u,
        j2: k2 * k2 * k2 * j2u,
        force: arm.forces_sc(sp, cp, l.v, qd, qdd),
    }
}

/// The summary of constant-rate set `set` over `samples` (>= 2) uniform samples.
pub(super) fn summary(plan: &Plan, set: usize, arm: &Arm, samples: usize) -> Summary {
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(plan, set, samples, &mut starts);
    let duration = header.duration;
    // The sample times and offsets as `time::sample_time` and `theta_offset` compute them.
    let omega = header.span / duration;
    let dt = duration / (samples - 1) as f64;
    let last = samples - 1;
    let mut sums = [f64x4::ZERO; SUM_SLOTS];
    let mut maxs = max_neutral().map(f64x4::splat);
    let mut seg = 0;
    let mut uniform: Option<(usize, SegmentLanes)> = None;
    let segment_of = |k: usize, from: usize| {
        let mut s = from;
        while starts.get(s + 1).is_some_and(|&b| b as usize <= k) {
            s += 1;
        }
        s
    };
    for k0 in (0..samples).step_by(4) {
        // Lanes past the last sample repeat it.
        let ks: [usize; 4] = std::array::from_fn(|i| (k0 + i).min(last));
        seg = segment_of(ks[0], seg);
        let seg_last = segment_of(ks[3], seg);
        let lanes_of;
        let lanes = if seg == seg_last {
            if uniform.as_ref().is_none_or(|(s, _)| *s != seg) {
                uniform = Some((seg, SegmentLanes::of([&segments[seg]; 4])));
            }
            &uniform.as_ref().expect("just set").1
        } else {
            let mut s = seg;
            lanes_of = SegmentLanes::of(ks.map(|k| {
                s = segment_of(k, s);
                &segments[s]
            }));
            &lanes_of
        };
        // t = k dt, the last sample at T exactly; trapezoid weights in units of dt.
        let t = f64x4::from(ks.map(|k| k as f64)) * dt;
        let counted = (samples - k0).min(4);
        if k0 == 0 || k0 + 4 > last {
            let mut tl = t.to_array();
            let mut wl = [1.0; 4];
            for (i, &k) in ks.iter().enumerate() {
                if k == last {
                    tl[i] = duration;
                }
                if k == 0 || k == last {
                    wl[i] = 0.5;
                }
            }
            let t = f64x4::from(tl);
            let f = figures(lanes, arm, header.plane, omega, t * omega);
            push_lanes::<false>(&mut sums, &mut maxs, &f, Some(f64x4::from(wl)), counted);
        } else {
            let f = figures(lanes, arm, header.plane, omega, t * omega);
            push_lanes::<false>(&mut sums, &mut maxs, &f, None, 4);
        }
    }
    for slot in WEIGHTED {
        sums[slot as usize] *= f64x4::splat(dt);
    }
    maxs[Max::ThetaD as usize] = f64x4::splat(omega.abs());
    maxs[Max::ThetaDd as usize] = f64x4::ZERO;
    Accumulator::from_lanes(sums, maxs, samples, duration).finish(plan, set, arm)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against libm's `atan2` in every octant, on both sides of the 0.66 split, at the axes;
    /// the reciprocal to the last bits; a NaN goes through.
    #[test]
    fn atan2_and_reciprocal_match_libm() {
        let mut worst = 0.0f64;
        let values = [
            0.0, 1e-300, 1e-9, 0.3, 0.65, 0.66, 0.67, 1.0, 1.5, 2.4, 2.5, 7.0, 1e9, 1e300,
        ];
        for &a in &values {
            for &b in &values {
                for (sy, sx) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                    let (y, x) = (sy * a, sx * b);
                    let s = 1.0 + a;
                    let (angle, inv) =
                        atan2_and_reciprocal(f64x4::splat(y), f64x4::splat(x), f64x4::splat(s));
                    let (angle, inv) = (angle.to_array()[0], inv.to_array()[0]);
                    let want = y.atan2(x);
                    let err = (angle - want).abs() / want.abs().max(1e-300);
                    assert!(
                        err < 4.0 * f64::EPSILON,
                        "atan2({y}, {x}) = {angle}, libm {want}"
                    );
                    worst = worst.max(err);
                    assert!(
                        (inv * s - 1.0).abs() < 4.0 * f64::EPSILON,
                        "1 / {s} = {inv}"
                    );
                }
            }
        }
        assert!(worst > 0.0, "the comparison compares");
        let (angle, _) =
            atan2_and_reciprocal(f64x4::splat(f64::NAN), f64x4::splat(1.0), f64x4::splat(1.0));
        assert!(angle.to_array()[0].is_nan());
        let (angle, _) =
            atan2_and_reciprocal(f64x4::splat(1.0), f64x4::splat(f64::NAN), f64x4::splat(1.0));
        assert!(angle.to_array()[0].is_nan());
    }
}

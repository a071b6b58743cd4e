//! The forward pass of the gradients for constant-rate sets, in path coordinates (docs/model.md
//! §6, "Constant rate in path coordinates"; §13): what the sums and the joint-space peaks need,
//! from the segment coordinate u, with 8 dual directions, no jets in time and no Cartesian
//! motion. Under constant rate every time derivative is a power of `kappa = omega / h` times
//! the derivative in u, and |v| is `sqrt(l_d^2 + (l phi_d)^2 + (l sin(phi) theta_d)^2)`. The
//! peaks of |a| and |jerk| need the Cartesian jets: a request for them takes the general pass
//! (`samples.rs`), which the tests hold this one to.
//!
//! The duals carry 8 directions, the coefficients of both cubics in the power basis of the
//! offsets themselves: 0..3 those of R(s), s = theta - theta_i (`R_c / h^c`), the knot's
//! `R_i` held where the direction formula takes it; 4..7 those of l(dphi) (`l_c / h_phi^c`),
//! or of l(s) where l is a function of theta. The radius's are the only ones the direction
//! phi and its path derivatives depend on, so that part of a sample runs in 4 directions and
//! the rest in 8. Each number is four samples' lanes ([`Quad`]): a segment's samples are
//! visited four at a time. Every other quantity of the segment moves a sample as a
//! combination of the 8, and its share is formed per segment after the loop
//! ([`Accumulated::local`]; docs/model.md §13, "How gnomon differentiates", step 3):
//! - s (theta_i, theta_0, theta_{n-1}): a shift of s is a Taylor shift of R(s)'s
//!   coefficients (and l(s)'s);
//! - the knot's R_i in the direction formula, `phi - phi_i = atan(R / L) - atan(R_i / L)`: it
//!   shifts phi by `-L / (L^2 + R_i^2)` per unit, a Taylor shift of l(dphi) and a move of phi;
//! - 1/h and 1/h_phi: they rescale the power-basis coefficients;
//! - the plane L (it cancels, docs/model.md §2, but the reverse pass takes R = L tan(phi) with
//!   it, so its share must be there to cancel): the figures are homogeneous of degree 0 in
//!   (R's coefficients, L), so Euler's relation gives it;
//! - omega: under constant rate q_d is omega times a path quantity and q_dd omega^2 times
//!   one, so Q = omega^2 B + G with G the gravity terms (docs/model.md §7), and
//!   `dQ/d omega = 2 (Q - G) / omega`, from the sample's values;
//! - phi_i moves phi alone, so only the phi penalty has a share of it.
//!
//! The values are the general evaluator's operations in its order, with the lanes' atan2 and
//! square roots (the summary kernel's) and the sums added lane by lane: equal to the jet pass
//! to rounding (1e-12 relative in the tests).

use super::quad::{any, sign, splat, Quad};
use super::samples::{
    Adjoint, Figures, Peak, PeakOf, SumOf, COEFFICIENT_DIRS, PEAKS, SEGMENT_DIRS, SUMS,
};
use crate::arm::Arm;
use crate::eval::segment_starts;
use crate::hermite::Cubic;
use crate::lanes::Lanes;
use crate::plan::{Plan, Segment};
use crate::real::Real;
use crate::via::PHI_MAX;

/// The directions of a segment's share before [`map_into`]: 0 s, 1 1/h, 2..5 the four of
/// R(u), 6 1/h_phi, 7..10 the four of l(w), 11 the plane L, 12 omega, 13 phi_i.
const LOCAL: usize = 14;
/// The directions the duals carry: the coefficients of R(s) and l.
const HOT: usize = 8;
/// Those of R(s) alone.
const RADIUS: usize = 4;
/// Four samples in the [`HOT`] directions.
type H<V> = Quad<V, HOT>;
/// Four samples in the [`RADIUS`] directions.
type R<V> = Quad<V, RADIUS>;

/// A sample's joint-space figures.
#[derive(Clone, Copy)]
struct Steady<T> {
    phi: T,
    l: T,
    qd: [T; 3],
    qdd: [T; 3],
    force: [T; 3],
    speed_sq: T,
    /// sin(phi) and cos(phi), as the forces take them.
    sp: T,
    cp: T,
}

/// The plane L, as every sample takes it.
#[derive(Clone, Copy)]
struct Plane {
    l: f64,
    inv: f64,
    sq: f64,
}

/// `c1 u + c2 u^2 + c3 u^3` of dual coefficients at lanes of numbers `u`, as `Cubic::rise`
/// orders it.
#[inline(always)]
fn rise_at<V: Lanes, const N: usize>(c: &[Quad<V, N>; 4], u: V) -> Quad<V, N> {
    (c[1] + (c[2] + c[3].times(u)).times(u)).times(u)
}

/// `Cubic::derivatives`' first two at lanes of numbers `u`.
#[inline(always)]
fn derivatives_at<V: Lanes + Real, const N: usize>(c: &[Quad<V, N>; 4], u: V) -> [Quad<V, N>; 2] {
    [
        c[1] + (c[2].scale(2.0) + c[3].scale(3.0).times(u)).times(u),
        c[2].scale(2.0) + c[3].scale(6.0).times(u),
    ]
}

/// docs/model.md §4, §7 at segment coordinates `u` (four samples of one segment), under the
/// rate `omega`, in u.
#[inline(always)]
fn steady<V: Lanes + Real>(
    arm: &Arm,
    plane: Plane,
    seg: &SegmentDuals<V>,
    u: V,
    omega: f64,
) -> Steady<H<V>> {
    let c = H::<V>::constant;
    // R(u) - R_i with the knot's R_i held: direction 0 moves R's constant term alone.
    let mut rise = rise_at(&seg.r, u);
    rise.eps[0] = V::ONE;
    let rv = rise.shift(seg.r_i);
    let [r_u, r_uu] = derivatives_at(&seg.r, u);
    let (x, x_u, x_uu) = (
        rv.scale(plane.inv),
        r_u.scale(plane.inv),
        r_uu.scale(plane.inv),
    );
    // The direction as the evaluator takes it: phi - phi_i = atan2((R - R_i) L, L^2 + R R_i).
    let dphi = rise.scale(plane.l).phase(rv.scale(seg.r_i).shift(plane.sq));
    let q = (x * x).shift(1.0);
    let inv_q = R::<V>::constant(1.0) / q;
    let phi_u = x_u * inv_q;
    let phi_uu = (x_uu - x.scale(2.0) * x_u * phi_u) * inv_q;
    let inv_root = R::<V>::constant(1.0) / q.sqrt();
    let (sp, cp) = ((x * inv_root).widen(), inv_root.widen());
    let (w, w_u, w_uu) = if seg.l_in_theta {
        (H::<V>::lanes(u), c(1.0), c(0.0))
    } else {
        (
            dphi.scale(seg.inv_h_phi).widen(),
            phi_u.scale(seg.inv_h_phi).widen(),
            phi_uu.scale(seg.inv_h_phi).widen(),
        )
    };
    let lc = Cubic(seg.l);
    let l = lc.value(w);
    let [l_w, l_ww, _] = lc.derivatives(w);
    let (l_u, l_uu) = (l_w * w_u, l_ww * w_u * w_u + l_w * w_uu);
    let kappa = seg.inv_h * omega;
    let k2 = kappa * kappa;
    let qd = [c(omega), phi_u.widen().scale(kappa), l_u.scale(kappa)];
    let qdd = [c(0.0), phi_uu.widen().scale(k2), l_uu.scale(k2)];
    let force = arm.forces_at_rate_sc((sp, cp, l), omega, [qd[1], qd[2]], [qdd[1], qdd[2]]);
    let (lp, ls) = (l * qd[1], (l * sp).scale(omega));
    Steady {
        phi: dphi.widen().shift(seg.phi_i),
        l,
        qd,
        qdd,
        force,
        speed_sq: qd[2] * qd[2] + lp * lp + ls * ls,
        sp,
        cp,
    }
}

/// A segment's coefficients as duals: R's and l's seeded by `h^c` and `h_phi^c` (or `h^c`),
/// the power-basis coefficients in the offsets being `R_c / h^c` and `l_c / h_phi^c`.
struct SegmentDuals<V> {
    theta_start: f64,
    inv_h: f64,
    /// R(u)'s coefficients; the constant one carries no direction (the knot's, see
    /// [`steady`]).
    r: [R<V>; 4],
    r_i: f64,
    phi_i: f64,
    inv_h_phi: f64,
    l: [H<V>; 4],
    l_in_theta: bool,
}

/// `h^c` for c = 0..3.
fn powers(h: f64) -> [f64; 4] {
    [1.0, h, h * h, h * h * h]
}

impl<V: Lanes> SegmentDuals<V> {
    /// A segment's coefficients in the hot directions, the same in every lane.
    #[inline(always)]
    fn of(seg: &Segment) -> Self {
        let l_in_theta = seg.l_in_theta != 0;
        let (hr, hl) = (
            powers(seg.h_theta),
            powers(if l_in_theta { seg.h_theta } else { seg.h_phi }),
        );
        // Loops, not `from_fn`: a closure is compiled without the caller's target features.
        let mut r = [R::<V>::constant(0.0); 4];
        let mut l = [H::<V>::constant(0.0); 4];
        for c in 0..4 {
            r[c].re = splat(seg.r[c]);
            if c > 0 {
                r[c].eps[c] = splat(hr[c]);
            }
            l[c].re = splat(seg.l[c]);
            l[c].eps[RADIUS + c] = splat(hl[c]);
        }
        SegmentDuals {
            theta_start: seg.theta_start,
            inv_h: 1.0 / seg.h_theta,
            r,
            r_i: seg.r[0],
            phi_i: seg.phi_start,
            inv_h_phi: 1.0 / seg.h_phi,
            l,
            l_in_theta,
        }
    }
}

/// A figure's derivative in the hot directions on one segment, summed over its samples:
/// the plain sum, the sum weighted by each sample's fraction tau of the span (s moves with
/// theta_0 and theta_{n-1} by tau), and the shares of omega and phi_i.
#[derive(Clone, Copy)]
struct Accumulated {
    eps: [f64; HOT],
    tau: [f64; HOT],
    omega: f64,
    phi_i: f64,
}

impl Accumulated {
    const ZERO: Accumulated = Accumulated {
        eps: [0.0; HOT],
        tau: [0.0; HOT],
        omega: 0.0,
        phi_i: 0.0,
    };

    /// The derivative in the segment's own quantities ([`LOCAL`]'s order) and tau's share of
    /// s's, from the hot directions (see the module's notes).
    fn local(&self, seg: &Segment, plane: f64) -> ([f64; LOCAL], f64) {
        let l_in_theta = seg.l_in_theta != 0;
        let inv_h = 1.0 / seg.h_theta;
        let inv_hl = if l_in_theta { inv_h } else { 1.0 / seg.h_phi };
        let (ih, ihl) = (powers(inv_h), powers(inv_hl));
        // The power-basis coefficients R_c / h^c and l_c / h_l^c.
        let rt: [f64; 4] = std::array::from_fn(|c| seg.r[c] * ih[c]);
        let lt: [f64; 4] = std::array::from_fn(|c| seg.l[c] * ihl[c]);
        // d/d(shift of a cubic's argument) = sum_c (c + 1) a_{c+1} d/d a_c.
        let shift = |a: &[f64; 4], d: &[f64]| {
            (0..3)
                .map(|c| (c + 1) as f64 * a[c + 1] * d[c])
                .sum::<f64>()
        };
        let s_of = |d: &[f64; HOT]| {
            shift(&rt, &d[..RADIUS])
                + if l_in_theta {
                    shift(&lt, &d[RADIUS..])
                } else {
                    0.0
                }
        };
        let e = &self.eps;
        // A shift of phi - phi_i: l(dphi)'s argument and phi itself.
        let dphi = self.phi_i
            + if l_in_theta {
                0.0
            } else {
                shift(&lt, &e[RADIUS..])
            };
        let knot = -plane / (plane * plane + seg.r[0] * seg.r[0]) * dphi;
        let mut out = [0.0; LOCAL];
        out[0] = s_of(e);
        let rescale = |a: &[f64; 4], d: &[f64], ip: &[f64; 4]| {
            (1..4)
                .map(|c| d[c] * c as f64 * a[c] * ip[c - 1])
                .sum::<f64>()
        };
        out[1] = rescale(&seg.r, &e[..RADIUS], &ih)
            + if l_in_theta {
                rescale(&seg.l, &e[RADIUS..], &ih)
            } else {
                0.0
            };
        out[2] = e[0] + knot;
        for c in 1..4 {
            out[2 + c] = e[c] * ih[c];
        }
        out[6] = if l_in_theta {
            0.0
        } else {
            rescale(&seg.l, &e[RADIUS..], &ihl)
        };
        for c in 0..4 {
            out[7 + c] = e[RADIUS + c] * ihl[c];
        }
        // Euler: sum_c R_c dF/dR_c + L dF/dL = 0.
        out[11] = -(0..4).map(|c| seg.r[c] * out[2 + c]).sum::<f64>() / plane;
        out[12] = self.omega;
        out[13] = self.phi_i;
        (out, s_of(&self.tau))
    }
}

/// `samples.rs`'s layout of a local derivative on segment `seg`, scaled by `k`, added to that
/// segment's row `a` and the set-wide directions `global`.
fn map_into(
    a: &mut [f64; SEGMENT_DIRS],
    global: &mut [f64],
    s: &Segment,
    eps: &[f64; LOCAL],
    tau_s: f64,
    k: f64,
) {
    // s = (1 - tau) theta_0 + tau theta_{n-1} - theta_i.
    a[0] -= k * eps[0];
    global[0] += k * (eps[0] - tau_s);
    global[1] += k * tau_s;
    // 1/h and 1/h_phi: d(1/h) = -dh / h^2.
    let inv_h = 1.0 / s.h_theta;
    a[1] -= k * eps[1] * inv_h * inv_h;
    for c in 0..4 {
        a[2 + c] += k * eps[2 + c];
        a[8 + c] += k * eps[7 + c];
    }
    a[6] += k * eps[13];
    a[12] += k * eps[11];
    let inv_h_phi = 1.0 / s.h_phi;
    if eps[6] != 0.0 {
        a[7] -= k * eps[6] * inv_h_phi * inv_h_phi;
    }
    global[2] += k * eps[12];
}

/// The sum of the lanes.
#[inline(always)]
fn sum<V: Lanes>(v: V) -> f64 {
    let [a, b, c, d] = v.to_array();
    (a + b) + (c + d)
}

/// The first lane.
#[inline(always)]
fn first<V: Lanes>(v: V) -> f64 {
    v.to_array()[0]
}

/// [`Accumulated`] four samples at a time, with the figure's value; summed across the lanes
/// at the end of each segment.
#[derive(Clone, Copy)]
struct LaneSum<V> {
    value: V,
    eps: [V; HOT],
    tau: [V; HOT],
    omega: V,
    phi_i: V,
}

impl<V: Lanes> LaneSum<V> {
    const ZERO: Self = LaneSum {
        value: V::ZERO,
        eps: [V::ZERO; HOT],
        tau: [V::ZERO; HOT],
        omega: V::ZERO,
        phi_i: V::ZERO,
    };

    /// Four samples' shares `x` (at fractions `tau`), with their derivatives in omega and
    /// phi_i; `l_in_theta`: whether s moves l's coefficients too ([`Accumulated::local`]).
    #[inline(always)]
    fn add(&mut self, x: &H<V>, tau: V, omega: V, phi_i: V, l_in_theta: bool) {
        self.value += x.re;
        for (a, e) in self.eps.iter_mut().zip(x.eps) {
            *a += e;
        }
        let moved = if l_in_theta { HOT } else { RADIUS };
        for (t, e) in self.tau.iter_mut().zip(x.eps).take(moved) {
            *t = tau.mul_add(e, *t);
        }
        self.omega += omega;
        self.phi_i += phi_i;
    }

    /// The value and the derivatives summed across the lanes.
    fn total(&self) -> (f64, Accumulated) {
        let mut out = Accumulated::ZERO;
        for j in 0..HOT {
            out.eps[j] = sum(self.eps[j]);
            out.tau[j] = sum(self.tau[j]);
        }
        out.omega = sum(self.omega);
        out.phi_i = sum(self.phi_i);
        (sum(self.value), out)
    }
}

impl<V: Lanes> Steady<H<V>> {
    /// The figures' values alone.
    #[inline(always)]
    fn values(&self) -> Steady<V> {
        let [a, b, c] = [self.qd, self.qdd, self.force];
        Steady {
            phi: self.phi.re,
            l: self.l.re,
            qd: [a[0].re, a[1].re, a[2].re],
            qdd: [b[0].re, b[1].re, b[2].re],
            force: [c[0].re, c[1].re, c[2].re],
            speed_sq: self.speed_sq.re,
            sp: self.sp.re,
            cp: self.cp.re,
        }
    }
}

/// |v| from its square, with derivative 0 where it is 0 (a tip at rest).
#[inline(always)]
fn speed_of<V: Lanes + Real>(speed_sq: H<V>) -> H<V> {
    let moving = speed_sq.re.cmp_gt(V::ZERO);
    H::select(moving, Real::sqrt(speed_sq), H::constant(0.0))
}

/// The peaked figures of four samples, in the order of [`PeakOf::index`] less |a| and |jerk|
/// (not in path coordinates). `Quad::abs` called, not passed: a function passed as `impl Fn`
/// is called through a shim compiled without the caller's target features (a twelfth of the
/// pass, perf).
#[inline(always)]
fn peaked<V: Lanes + Real>(f: &Steady<H<V>>, speed: H<V>, power: H<V>) -> [(PeakOf, H<V>); 13] {
    [
        (PeakOf::Speed, speed),
        (PeakOf::Force(0), f.force[0].abs()),
        (PeakOf::Force(1), f.force[1].abs()),
        (PeakOf::Force(2), f.force[2].abs()),
        (PeakOf::Power, power.abs()),
        (PeakOf::Rate(0), f.qd[0].abs()),
        (PeakOf::Rate(1), f.qd[1].abs()),
        (PeakOf::Rate(2), f.qd[2].abs()),
        (PeakOf::JointAccel(0), f.qdd[0].abs()),
        (PeakOf::JointAccel(1), f.qdd[1].abs()),
        (PeakOf::JointAccel(2), f.qdd[2].abs()),
        (PeakOf::L, f.l),
        (PeakOf::NegL, -f.l),
    ]
}

/// [`peaked`]'s values in the order of [`PeakOf::index`], |a| and |jerk| at -inf (never a
/// peak): an array the loop over the samples compares element by element, with no enum to
/// match (the matching took an eighth of the pass, perf).
#[inline(always)]
fn peak_values<V: Lanes>(f: &Steady<V>, speed: V, power: V) -> [V; PEAKS] {
    let none = splat::<V>(f64::NEG_INFINITY);
    [
        speed,
        none,
        none,
        f.force[0].abs(),
        f.force[1].abs(),
        f.force[2].abs(),
        power.abs(),
        f.qd[0].abs(),
        f.qd[1].abs(),
        f.qd[2].abs(),
        f.qdd[0].abs(),
        f.qdd[1].abs(),
        f.qdd[2].abs(),
        f.l,
        -f.l,
    ]
}

/// `Q . q_d`, `q_d[0]` being `omega`.
#[inline(always)]
fn power_of<T: Real>(f: &Steady<T>, omega: f64) -> T {
    f.force[0].scale(omega) + f.force[1] * f.qd[1] + f.force[2] * f.qd[2]
}

/// The samples of a constant-rate set, and what every sample's figures share.
struct Place {
    samples: usize,
    span: f64,
    duration: f64,
    plane: Plane,
    omega: f64,
}

impl Place {
    /// Samples `ks` on segment `seg`: their fractions tau of the span and their figures, at
    /// the offsets the evaluator computes (`time::theta_offset` at t = k T / (S - 1)).
    #[inline(always)]
    fn at<V: Lanes + Real>(
        &self,
        arm: &Arm,
        ks: [usize; 4],
        seg: &SegmentDuals<V>,
    ) -> (V, Steady<H<V>>) {
        let last = (self.samples - 1) as f64;
        let (mut tau, mut u) = ([0.0; 4], [0.0; 4]);
        for i in 0..4 {
            let k = ks[i];
            let t = if k + 1 == self.samples {
                tau[i] = 1.0;
                self.duration
            } else {
                tau[i] = k as f64 / last;
                k as f64 * self.duration / last
            };
            let offset = self.span / self.duration * t;
            u[i] = (offset - seg.theta_start) * seg.inv_h;
        }
        let f = steady(arm, self.plane, seg, V::from(u), self.omega);
        (V::from(tau), f)
    }

    /// The derivative of peak `which` at sample `k` on segment `seg` in the local directions,
    /// and tau's share of s's.
    #[inline(always)]
    fn peak_at<V: Lanes + Real>(
        &self,
        arm: &Arm,
        which: PeakOf,
        k: usize,
        seg: &Segment,
    ) -> ([f64; LOCAL], f64) {
        let (tau, f) = self.at(arm, [k; 4], &SegmentDuals::<V>::of(seg));
        // NaN where not kept: the caller asks only for listed peaks.
        let mut at = Accumulated {
            eps: [f64::NAN; HOT],
            ..Accumulated::ZERO
        };
        let power = power_of(&f, self.omega);
        for (w, x) in peaked(&f, speed_of(f.speed_sq), power) {
            if w == which {
                let v = f.values();
                let rates = omega_shares(arm, &v, power.re, self.omega, &[None; 9]);
                let omega = first(peak_omega_share(which, &v, &rates, self.omega));
                let tau = first(tau);
                at = Accumulated::ZERO;
                for j in 0..HOT {
                    at.eps[j] = first(x.eps[j]);
                    at.tau[j] = tau * at.eps[j];
                }
                // No peak depends on phi.
                at.omega = omega;
            }
        }
        at.local(seg, self.plane.l)
    }
}

/// d/d omega of peak `which` at samples of values `v`, their shares `r`.
#[inline(always)]
fn peak_omega_share<V: Lanes>(which: PeakOf, v: &Steady<V>, r: &Rates<V>, omega: f64) -> V {
    let inv = 1.0 / omega;
    match which {
        PeakOf::Speed => r.path,
        PeakOf::Force(i) => sign(v.force[i]) * r.dq[i],
        PeakOf::Power => r.energy,
        // |q_d,i| = omega |path rate|, |q_dd,i| = omega^2 |path acceleration|.
        PeakOf::Rate(i) => v.qd[i].abs() * inv,
        PeakOf::JointAccel(i) => v.qdd[i].abs() * (2.0 * inv),
        PeakOf::L | PeakOf::NegL => V::ZERO,
        PeakOf::Accel | PeakOf::Jerk => splat::<V>(f64::NAN),
    }
}

/// Samples' derivatives in omega of the summed figures' integrands, from their values `v`
/// and `power` (`Q . q_d`, [`power_of`]'s value; see the module's notes): path, energy, the
/// three squared forces, the limit penalty (under `limits`, in the order of `Limits::all`).
#[inline(always)]
fn omega_shares<V: Lanes + Real>(
    arm: &Arm,
    v: &Steady<V>,
    power: V,
    omega: f64,
    limits: &[Option<f64>; 9],
) -> Rates<V> {
    let g = arm.gravity_forces_sc(v.sp, v.cp, v.l);
    let inv = 1.0 / omega;
    let two_inv = 2.0 * inv;
    // Arrays written out, not mapped: a closure would lose the caller's target features.
    let dq = [
        (v.force[0] - g[0]) * two_inv,
        (v.force[1] - g[1]) * two_inv,
        (v.force[2] - g[2]) * two_inv,
    ];
    // d(Q . q_d) = dQ . q_d + Q . q_d / omega.
    let d_power = dq[0] * v.qd[0] + dq[1] * v.qd[1] + dq[2] * v.qd[2] + power * inv;
    let mut limit = V::ZERO;
    let values = [v.qd, v.qdd, v.force];
    let rates = [
        [v.qd[0] * inv, v.qd[1] * inv, v.qd[2] * inv],
        [v.qdd[0] * two_inv, v.qdd[1] * two_inv, v.qdd[2] * two_inv],
        dq,
    ];
    for (i, lim) in limits.iter().enumerate() {
        if let Some(lim) = *lim {
            let (x, dx) = (values[i / 3][i % 3], rates[i / 3][i % 3]);
            let excess = x.abs() * (1.0 / lim) - V::ONE;
            let share = excess * sign(x) * dx * (2.0 / lim);
            limit += excess.cmp_gt(V::ZERO).blend(share, V::ZERO);
        }
    }
    Rates {
        path: Lanes::sqrt(v.speed_sq.max(V::ZERO)) * inv,
        energy: sign(power) * d_power,
        force_sq: [
            v.force[0] * dq[0] * 2.0,
            v.force[1] * dq[1] * 2.0,
            v.force[2] * dq[2] * 2.0,
        ],
        limit,
        dq,
    }
}

/// [`omega_shares`]' figures: the integrands' derivatives in omega, and the forces'.
struct Rates<V> {
    path: V,
    energy: V,
    force_sq: [V; 3],
    limit: V,
    dq: [V; 3],
}

/// Where four samples' shares of a sum go: their fractions tau, their trapezoid weights
/// (`None` where all are 1), whether s moves l.
#[derive(Clone, Copy)]
struct Share<V> {
    tau: V,
    weight: Option<V>,
    l_in_theta: bool,
}

/// Adds four samples' shares `x` of a sum (with their derivatives in omega and phi_i).
#[inline(always)]
fn add_share<V: Lanes>(sum: &mut LaneSum<V>, at: Share<V>, x: H<V>, d_omega: V, d_phi_i: V) {
    let (x, d_omega, d_phi_i) = match at.weight {
        None => (x, d_omega, d_phi_i),
        Some(w) => (x.times(w), d_omega * w, d_phi_i * w),
    };
    sum.add(&x, at.tau, d_omega, d_phi_i, at.l_in_theta);
}

/// The penalties of four samples (docs/model.md §13), lane by lane, `None` where no lane has
/// one (most samples): the reach penalty of lengths `l`, the arm reaching `lo..hi`.
#[inline(always)]
fn reach_excess<V: Lanes + Real>(l: H<V>, (lo, hi): (f64, f64)) -> Option<H<V>> {
    let outside = l.re.cmp_gt(splat::<V>(hi)) | l.re.cmp_lt(splat::<V>(lo));
    // `if`, not `bool::then`: a closure is compiled without the caller's target features.
    if any(outside) {
        Some(l.shift(-hi).excess_sq() + (-l).shift(lo).excess_sq())
    } else {
        None
    }
}

/// The phi penalty of elevations `phi`, and its derivative in phi.
#[inline(always)]
fn phi_excess<V: Lanes + Real>(phi: H<V>) -> Option<(H<V>, V)> {
    let outside = phi.re.cmp_lt(V::ZERO) | phi.re.cmp_gt(splat::<V>(PHI_MAX));
    if !any(outside) {
        return None;
    }
    let pen = (-phi).excess_sq() + phi.shift(-PHI_MAX).excess_sq();
    let over = (phi.re - splat::<V>(PHI_MAX)).max(V::ZERO);
    let under = (-phi.re).max(V::ZERO);
    Some((pen, (over - under) * 2.0))
}

/// The limit penalty of four samples' nine limited quantities (in the order of
/// `Limits::all`).
#[inline(always)]
fn limit_excess<V: Lanes + Real>(limited: [H<V>; 9], limits: &[Option<f64>; 9]) -> Option<H<V>> {
    let mut over = V::ZERO;
    for (x, lim) in limited.iter().zip(limits) {
        if let Some(lim) = *lim {
            over = over | x.re.abs().cmp_gt(splat::<V>(lim));
        }
    }
    if !any(over) {
        return None;
    }
    let mut sum = H::<V>::constant(0.0);
    for (x, lim) in limited.into_iter().zip(limits) {
        if let Some(lim) = *lim {
            sum = sum + (x.abs().scale(1.0 / lim).shift(-1.0)).excess_sq();
        }
    }
    Some(sum)
}

/// The running peaks of four lanes: each lane's largest value and the first sample that
/// attains it.
struct LanePeaks<V> {
    value: [V; PEAKS],
    sample: [V; PEAKS],
}

impl<V: Lanes> LanePeaks<V> {
    #[inline(always)]
    fn update(&mut self, values: [V; PEAKS], ks: V) {
        for ((best, at), x) in self.value.iter_mut().zip(&mut self.sample).zip(values) {
            let larger = x.cmp_gt(*best);
            *best = larger.blend(x, *best);
            *at = larger.blend(ks, *at);
        }
    }

    /// Each peak's value and sample over all lanes: the largest, the first sample of equals.
    fn peaks(&self) -> [(f64, usize); PEAKS] {
        let mut out = [(f64::NEG_INFINITY, 0usize); PEAKS];
        for (o, (v, k)) in out.iter_mut().zip(self.value.iter().zip(&self.sample)) {
            for (x, k) in v.to_array().into_iter().zip(k.to_array()) {
                let k = k as usize;
                if x > o.0 || (x == o.0 && k < o.1) {
                    *o = (x, k);
                }
            }
        }
        out
    }
}

/// The forward pass of a constant-rate set (rate `omega`) over `samples` samples, four at a
/// time (`V`: the lanes of the CPU path): the sums and every peak but |a|'s and |jerk|'s
/// (NaN), in `samples.rs`'s layout. Each sample's sums are differentiated; a peak only at
/// the sample that attains it, found by value and evaluated again in duals after the loop.
#[inline(always)] // into `grad::forward`'s two paths (`grad::forward_avx2`)
pub(super) fn figures<V: Lanes + Real>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    omega: f64,
) -> Figures {
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(plan, set, samples, &mut starts);
    let (span, last) = (header.span, (samples - 1) as f64);
    let reach = arm.reach();
    let limits = arm.limits.all();
    let limited_any = limits.iter().any(Option::is_some);
    let place = Place {
        samples,
        span,
        duration: header.duration,
        plane: Plane {
            l: header.plane,
            inv: 1.0 / header.plane,
            sq: header.plane * header.plane,
        },
        omega,
    };
    let mut sums = vec![(0.0, vec![Accumulated::ZERO; segments.len()]); SUMS];
    let mut peaks = LanePeaks {
        value: [splat::<V>(f64::NEG_INFINITY); PEAKS],
        sample: [V::ZERO; PEAKS],
    };
    for (seg, segment) in segments.iter().enumerate() {
        let begin = starts[seg] as usize;
        let end = starts.get(seg + 1).map_or(samples, |&s| s as usize);
        let seg_d = SegmentDuals::<V>::of(segment);
        let mut acc = [LaneSum::<V>::ZERO; SUMS];
        let mut k0 = begin;
        while k0 < end {
            // Four samples; past the segment's end, its last again with weight 0.
            let n = (end - k0).min(4);
            let mut ks = [0usize; 4];
            let mut weight = [1.0; 4];
            for i in 0..4 {
                ks[i] = k0 + i.min(n - 1);
                if i >= n {
                    weight[i] = 0.0;
                } else if ks[i] == 0 || ks[i] + 1 == samples {
                    weight[i] = 0.5;
                }
            }
            let plain = weight == [1.0; 4];
            let (tau, f) = place.at(arm, ks, &seg_d);
            let at = Share {
                tau,
                weight: if plain { None } else { Some(V::from(weight)) },
                l_in_theta: seg_d.l_in_theta,
            };
            let speed = speed_of(f.speed_sq);
            let power = power_of(&f, omega);
            let v = f.values();
            let rates = omega_shares(arm, &v, power.re, omega, &limits);
            let (zero, s) = (V::ZERO, SumOf::index);
            add_share(&mut acc[s(SumOf::Path)], at, speed, rates.path, zero);
            add_share(
                &mut acc[s(SumOf::Energy)],
                at,
                power.abs(),
                rates.energy,
                zero,
            );
            for i in 0..3 {
                let q_sq = f.force[i] * f.force[i];
                let d_omega = rates.force_sq[i];
                add_share(&mut acc[s(SumOf::ForceSq(i))], at, q_sq, d_omega, zero);
            }
            if let Some(reach) = reach_excess(f.l, reach) {
                add_share(&mut acc[s(SumOf::Reach)], at, reach, zero, zero);
            }
            if let Some((phi_pen, phi_i)) = phi_excess(f.phi) {
                // d/d phi_i: phi moves with phi_i one for one.
                add_share(&mut acc[s(SumOf::Phi)], at, phi_pen, zero, phi_i);
            }
            if limited_any {
                let limited = [
                    f.qd[0], f.qd[1], f.qd[2], f.qdd[0], f.qdd[1], f.qdd[2], f.force[0],
                    f.force[1], f.force[2],
                ];
                if let Some(limit_pen) = limit_excess(limited, &limits) {
                    add_share(&mut acc[s(SumOf::Limit)], at, limit_pen, rates.limit, zero);
                }
            }
            let mut values = peak_values(&v, speed.re, power.re);
            if n < 4 {
                let kept = V::from(weight).cmp_gt(V::ZERO);
                let none = splat::<V>(f64::NEG_INFINITY);
                for x in &mut values {
                    *x = kept.blend(*x, none);
                }
            }
            peaks.update(values, V::from(ks.map(|k| k as f64)));
            k0 += 4;
        }
        for (sum, lanes) in sums.iter_mut().zip(&acc) {
            let (value, at) = lanes.total();
            sum.0 += value;
            sum.1[seg] = at;
        }
    }
    // T = span / omega and the weights dt = T / (S - 1): S_f = dt G_f.
    let duration = header.duration;
    let dt = duration / last;
    // dT / d(theta_0, theta_{n-1}, omega).
    let d_duration = [-1.0 / omega, 1.0 / omega, -duration / omega];
    let global = 3;
    let adjoint = |local: &[Accumulated], k: f64| {
        let mut a = Adjoint::zeros(segments.len(), COEFFICIENT_DIRS, global);
        for (row, (acc, seg)) in a.segments.iter_mut().zip(local.iter().zip(segments)) {
            let (eps, tau_s) = acc.local(seg, header.plane);
            map_into(row, &mut a.global, seg, &eps, tau_s, k);
        }
        a
    };
    let sums = sums
        .iter()
        .map(|(g, local)| {
            let mut a = adjoint(local, dt);
            for (x, d) in a.global.iter_mut().zip(d_duration) {
                *x += g / last * d;
            }
            (dt * g, a)
        })
        .collect();
    // Each peak's derivative at its sample. A loop, not a closure, so that the duals at the
    // peaks' samples keep the target features.
    let mut out = Vec::with_capacity(PEAKS);
    for (which, (value, k)) in PeakOf::ALL.into_iter().zip(peaks.peaks()) {
        // The segment the pass took sample k on (the last of those starting at or before it).
        let seg = starts
            .partition_point(|&s| s as usize <= k)
            .saturating_sub(1);
        let (mut row, mut shared) = ([0.0; SEGMENT_DIRS], [0.0; 3]);
        let cartesian = matches!(which, PeakOf::Accel | PeakOf::Jerk);
        if !cartesian {
            let (eps, tau_s) = place.peak_at::<V>(arm, which, k, &segments[seg]);
            map_into(&mut row, &mut shared, &segments[seg], &eps, tau_s, 1.0);
        }
        let mut flat = Vec::with_capacity(COEFFICIENT_DIRS + 3);
        flat.extend(&row[..COEFFICIENT_DIRS]);
        flat.extend(&shared);
        out.push(Peak {
            value: if cartesian { f64::NAN } else { value },
            segment: seg,
            eps: flat,
        });
    }
    Figures {
        sums,
        peaks: out,
        duration: (duration, d_duration.to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wide::f64x4;

    /// `PeakOf::ALL` is in the order of `PeakOf::index`, `peaked` lists every peak but the
    /// two Cartesian ones, and `peak_values` puts each of its values at the peak's index, so
    /// `Place::peak_at` finds each peak it is asked for.
    #[test]
    fn every_path_coordinate_peak_is_listed_once() {
        for (i, p) in PeakOf::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), i, "{p:?}");
        }
        let s = H::<f64x4>::constant;
        // Distinct values, some negative: each must land at its own index, made positive.
        let f = Steady {
            phi: s(0.1),
            l: s(0.2),
            qd: [s(0.3), s(-0.4), s(0.5)],
            qdd: [s(0.6), s(0.7), s(-0.8)],
            force: [s(-0.9), s(1.0), s(1.1)],
            speed_sq: s(1.2),
            sp: s(0.1),
            cp: s(1.0),
        };
        let list = peaked(&f, s(1.3), s(-1.4));
        let values = peak_values(&f.values(), s(1.3).re, s(-1.4).re);
        for (w, x) in list {
            assert_eq!(values[w.index()].to_array(), x.re.to_array(), "{w:?}");
        }
        for p in [PeakOf::Accel, PeakOf::Jerk] {
            assert_eq!(
                values[p.index()].to_array(),
                [f64::NEG_INFINITY; 4],
                "{p:?}"
            );
        }
        let listed: Vec<PeakOf> = list.map(|(w, _)| w).to_vec();
        for p in PeakOf::ALL {
            let cartesian = matches!(p, PeakOf::Accel | PeakOf::Jerk);
            let count = listed.iter().filter(|&&w| w == p).count();
            assert_eq!(count, usize::from(!cartesian), "{p:?}");
        }
    }

    /// Across lanes the largest value wins, and of equal ones the first sample.
    #[test]
    fn lane_peaks_keep_the_first_sample_of_the_largest() {
        let mut p = LanePeaks {
            value: [f64x4::splat(f64::NEG_INFINITY); PEAKS],
            sample: [f64x4::ZERO; PEAKS],
        };
        // Samples 0..3, then 4..7, as the pass visits them.
        let mut values = [f64x4::splat(1.0); PEAKS];
        values[0] = f64x4::from([1.0, 3.0, 0.0, 2.0]);
        p.update(values, f64x4::from([0.0, 1.0, 2.0, 3.0]));
        values[0] = f64x4::from([3.0, 3.0, f64::NAN, 1.0]);
        p.update(values, f64x4::from([4.0, 5.0, 6.0, 7.0]));
        let peaks = p.peaks();
        // 3.0 is first attained at sample 1 (lane 1), again at 4 and 5.
        assert_eq!(peaks[0], (3.0, 1));
        // Equal values everywhere: the first sample.
        assert_eq!(peaks[1], (1.0, 0));
    }
}

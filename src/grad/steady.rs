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
//! phi and its path derivatives depend on, so that part of a sample runs in 4 directions
//! (one AVX2 register) and the rest in 8 (two). Every other quantity of the segment moves a
//! sample as a combination of these, and its share is formed per segment after the loop
//! ([`Accumulated::local`], docs/model.md §13, "The constant-rate pass"):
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
//! The values are the evaluator's to the bit: the same operations on the same numbers, only
//! the directions differ.

use super::partials::Partials;
use super::samples::{
    abs, limit_excess, phi_excess, reach_excess, Adjoint, Figures, Peak, PeakOf, SumOf,
    COEFFICIENT_DIRS, PEAKS, SUMS,
};
use crate::arm::Arm;
use crate::eval::segment_starts;
use crate::hermite::Cubic;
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
/// A dual in the [`HOT`] directions; `F`: whether its arithmetic fuses multiply-adds
/// (`partials.rs`).
type H<const F: bool> = Partials<HOT, F>;
/// A dual in the [`RADIUS`] directions.
type R<const F: bool> = Partials<RADIUS, F>;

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

/// `c1 u + c2 u^2 + c3 u^3` of dual coefficients at a number `u`, as `Cubic::rise` orders it.
#[inline(always)]
fn rise_at<const N: usize, const F: bool>(c: &[Partials<N, F>; 4], u: f64) -> Partials<N, F> {
    (c[1] + (c[2] + c[3].scale(u)).scale(u)).scale(u)
}

/// `Cubic::derivatives`' first two at a number `u`.
#[inline(always)]
fn derivatives_at<const N: usize, const F: bool>(
    c: &[Partials<N, F>; 4],
    u: f64,
) -> [Partials<N, F>; 2] {
    [
        c[1] + (c[2].scale(2.0) + c[3].scale(3.0).scale(u)).scale(u),
        c[2].scale(2.0) + c[3].scale(6.0).scale(u),
    ]
}

/// docs/model.md §4, §7 at segment coordinate `u`, under the rate `omega`, in u.
#[inline(always)]
fn steady<const F: bool>(
    arm: &Arm,
    plane: Plane,
    seg: &SegmentDuals<F>,
    u: f64,
    omega: f64,
) -> Steady<H<F>> {
    let c = H::<F>::constant;
    // R(u) - R_i with the knot's R_i held: direction 0 moves R's constant term alone.
    let mut rise = rise_at(&seg.r, u);
    rise.eps[0] = 1.0;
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
    let inv_q = R::<F>::constant(1.0) / q;
    let phi_u = x_u * inv_q;
    let phi_uu = (x_uu - x.scale(2.0) * x_u * phi_u) * inv_q;
    let inv_root = R::<F>::constant(1.0) / q.sqrt();
    let (sp, cp) = ((x * inv_root).widen(), inv_root.widen());
    let (w, w_u, w_uu) = if seg.l_in_theta {
        (c(u), c(1.0), c(0.0))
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
struct SegmentDuals<const F: bool> {
    inv_h: f64,
    /// R(u)'s coefficients; the constant one carries no direction (the knot's, see
    /// [`steady`]).
    r: [R<F>; 4],
    r_i: f64,
    phi_i: f64,
    inv_h_phi: f64,
    l: [H<F>; 4],
    l_in_theta: bool,
}

/// `h^c` for c = 0..3.
fn powers(h: f64) -> [f64; 4] {
    [1.0, h, h * h, h * h * h]
}

/// A segment's coefficients in the hot directions.
#[inline(always)]
fn duals<const F: bool>(seg: &Segment) -> SegmentDuals<F> {
    let l_in_theta = seg.l_in_theta != 0;
    let (hr, hl) = (
        powers(seg.h_theta),
        powers(if l_in_theta { seg.h_theta } else { seg.h_phi }),
    );
    let mut r: [R<F>; 4] = std::array::from_fn(|c| R::<F>::constant(seg.r[c]));
    for c in 1..4 {
        r[c].eps[c] = hr[c];
    }
    let mut l: [H<F>; 4] = std::array::from_fn(|c| H::<F>::constant(seg.l[c]));
    for c in 0..4 {
        l[c].eps[RADIUS + c] = hl[c];
    }
    SegmentDuals {
        inv_h: 1.0 / seg.h_theta,
        r,
        r_i: seg.r[0],
        phi_i: seg.phi_start,
        inv_h_phi: 1.0 / seg.h_phi,
        l,
        l_in_theta,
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

    /// A sample's share `x` (at fraction `tau`), with its derivatives in omega and phi_i.
    #[inline(always)]
    fn add<const F: bool>(&mut self, x: &H<F>, tau: f64, omega: f64, phi_i: f64) {
        for ((a, t), e) in self.eps.iter_mut().zip(&mut self.tau).zip(&x.eps) {
            *a += e;
            *t += tau * e;
        }
        self.omega += omega;
        self.phi_i += phi_i;
    }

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

/// `samples.rs`'s layout of a local derivative on segment `seg`: scaled by `k`, into `out`.
fn map_into(
    out: &mut Adjoint,
    seg: usize,
    segs: &[Segment],
    eps: &[f64; LOCAL],
    tau_s: f64,
    k: f64,
) {
    let s = &segs[seg];
    let a = &mut out.segments[seg];
    // s = (1 - tau) theta_0 + tau theta_{n-1} - theta_i.
    a[0] -= k * eps[0];
    out.global[0] += k * (eps[0] - tau_s);
    out.global[1] += k * tau_s;
    let a = &mut out.segments[seg];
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
    out.global[2] += k * eps[12];
}

impl<const F: bool> Steady<H<F>> {
    /// The figures' values alone.
    #[inline(always)]
    fn values(&self) -> Steady<f64> {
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
fn speed_of<const F: bool>(speed_sq: H<F>) -> H<F> {
    if speed_sq.re > 0.0 {
        Real::sqrt(speed_sq)
    } else {
        Partials::constant(0.0)
    }
}

/// The peaked figures of a sample, `abs` the absolute value of its number type, in the order
/// of [`PeakOf::index`] less |a| and |jerk| (not in path coordinates).
#[inline(always)]
fn peaked<T: Real>(f: &Steady<T>, speed: T, power: T, abs: impl Fn(T) -> T) -> [(PeakOf, T); 13] {
    [
        (PeakOf::Speed, speed),
        (PeakOf::Force(0), abs(f.force[0])),
        (PeakOf::Force(1), abs(f.force[1])),
        (PeakOf::Force(2), abs(f.force[2])),
        (PeakOf::Power, abs(power)),
        (PeakOf::Rate(0), abs(f.qd[0])),
        (PeakOf::Rate(1), abs(f.qd[1])),
        (PeakOf::Rate(2), abs(f.qd[2])),
        (PeakOf::JointAccel(0), abs(f.qdd[0])),
        (PeakOf::JointAccel(1), abs(f.qdd[1])),
        (PeakOf::JointAccel(2), abs(f.qdd[2])),
        (PeakOf::L, f.l),
        (PeakOf::NegL, -f.l),
    ]
}

/// [`peaked`]'s values in the order of [`PeakOf::index`], |a| and |jerk| at -inf (never a
/// peak): an array the loop over the samples compares element by element, with no enum to
/// match (the matching took an eighth of the pass, perf).
#[inline(always)]
fn peak_values(f: &Steady<f64>, speed: f64, power: f64) -> [f64; PEAKS] {
    let none = f64::NEG_INFINITY;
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
struct Place<const F: bool> {
    samples: usize,
    span: f64,
    duration: f64,
    plane: Plane,
    omega: f64,
    _fused: std::marker::PhantomData<H<F>>,
}

impl<const F: bool> Place<F> {
    /// Sample `k` on segment `seg` (its coefficients as duals `seg_d`): its fraction tau of the
    /// span and its figures, at the offset the evaluator computes (`time::theta_offset` at
    /// t = k T / (S - 1)).
    #[inline(always)]
    fn at(
        &self,
        arm: &Arm,
        k: usize,
        seg: &Segment,
        seg_d: &SegmentDuals<F>,
    ) -> (f64, Steady<H<F>>) {
        let last = (self.samples - 1) as f64;
        let (tau, t) = if k + 1 == self.samples {
            (1.0, self.duration)
        } else {
            (k as f64 / last, k as f64 * self.duration / last)
        };
        let offset = self.span / self.duration * t;
        let u = (offset - seg.theta_start) * seg_d.inv_h;
        (tau, steady(arm, self.plane, seg_d, u, self.omega))
    }

    /// The derivative of peak `which` at sample `k` on segment `seg` in the local directions,
    /// and tau's share of s's.
    #[inline(always)]
    fn peak_at(&self, arm: &Arm, which: PeakOf, k: usize, seg: &Segment) -> ([f64; LOCAL], f64) {
        let (tau, f) = self.at(arm, k, seg, &duals(seg));
        // NaN where not kept: the caller asks only for listed peaks.
        let mut at = Accumulated {
            eps: [f64::NAN; HOT],
            ..Accumulated::ZERO
        };
        let power = power_of(&f, self.omega);
        for (w, x) in peaked(&f, speed_of(f.speed_sq), power, abs) {
            if w == which {
                let v = f.values();
                let omega =
                    peak_omega_share(which, &v, &omega_shares(arm, &v, self.omega), self.omega);
                // No peak depends on phi.
                at = Accumulated::ZERO;
                at.add(&x, tau, omega, 0.0);
            }
        }
        at.local(seg, self.plane.l)
    }
}

/// `sign(x)`, 0 at 0: the derivative of |x| (docs/model.md §13).
#[inline(always)]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// d/d omega of peak `which` at a sample of values `v`, its shares `r`.
#[inline(always)]
fn peak_omega_share(which: PeakOf, v: &Steady<f64>, r: &Rates, omega: f64) -> f64 {
    match which {
        PeakOf::Speed => r.path,
        PeakOf::Force(i) => sign(v.force[i]) * r.dq[i],
        PeakOf::Power => r.energy,
        // |q_d,i| = omega |path rate|, |q_dd,i| = omega^2 |path acceleration|.
        PeakOf::Rate(i) => v.qd[i].abs() / omega,
        PeakOf::JointAccel(i) => 2.0 * v.qdd[i].abs() / omega,
        PeakOf::L | PeakOf::NegL => 0.0,
        PeakOf::Accel | PeakOf::Jerk => f64::NAN,
    }
}

/// A sample's derivatives in omega of the summed figures' integrands, from its values `v`
/// (see the module's notes): path, energy, the three squared forces, the limit penalty.
#[inline(always)]
fn omega_shares(arm: &Arm, v: &Steady<f64>, omega: f64) -> Rates {
    let g = arm.gravity_forces_sc(v.sp, v.cp, v.l);
    let inv = 1.0 / omega;
    // Arrays written out, not mapped: a closure would lose the caller's target features.
    let dq = [
        2.0 * (v.force[0] - g[0]) * inv,
        2.0 * (v.force[1] - g[1]) * inv,
        2.0 * (v.force[2] - g[2]) * inv,
    ];
    let power = v.force[0] * v.qd[0] + v.force[1] * v.qd[1] + v.force[2] * v.qd[2];
    // d(Q . q_d) = dQ . q_d + Q . q_d / omega.
    let d_power = dq[0] * v.qd[0] + dq[1] * v.qd[1] + dq[2] * v.qd[2] + power * inv;
    let mut limit = 0.0;
    let (values, rates) = (
        [v.qd, v.qdd, v.force],
        [
            [v.qd[0] * inv, v.qd[1] * inv, v.qd[2] * inv],
            [
                2.0 * v.qdd[0] * inv,
                2.0 * v.qdd[1] * inv,
                2.0 * v.qdd[2] * inv,
            ],
            dq,
        ],
    );
    for (i, lim) in arm.limits.all().into_iter().enumerate() {
        if let Some(lim) = lim {
            let (x, dx) = (values[i / 3][i % 3], rates[i / 3][i % 3]);
            let excess = x.abs() / lim - 1.0;
            if excess > 0.0 {
                limit += 2.0 * excess * sign(x) * dx / lim;
            }
        }
    }
    Rates {
        path: v.speed_sq.max(0.0).sqrt() * inv,
        energy: sign(power) * d_power,
        force_sq: [
            2.0 * v.force[0] * dq[0],
            2.0 * v.force[1] * dq[1],
            2.0 * v.force[2] * dq[2],
        ],
        limit,
        dq,
    }
}

/// [`omega_shares`]' figures: the integrands' derivatives in omega, and the forces'.
struct Rates {
    path: f64,
    energy: f64,
    force_sq: [f64; 3],
    limit: f64,
    dq: [f64; 3],
}

/// Where a sample's share of a sum goes: its segment, its tau, its trapezoid weight.
#[derive(Clone, Copy)]
struct Share {
    seg: usize,
    tau: f64,
    weight: f64,
}

/// Adds a sample's share `x` of sum `which` (with its derivatives in omega and phi_i).
#[inline(always)]
fn add_share<const F: bool>(
    sums: &mut [(f64, Vec<Accumulated>)],
    which: SumOf,
    at: Share,
    x: H<F>,
    d_omega: f64,
    d_phi_i: f64,
) {
    let (value, local) = &mut sums[which.index()];
    let (x, d_omega, d_phi_i) = if at.weight == 1.0 {
        (x, d_omega, d_phi_i)
    } else {
        let w = at.weight;
        (x.scale(w), d_omega * w, d_phi_i * w)
    };
    *value += x.re;
    local[at.seg].add(&x, at.tau, d_omega, d_phi_i);
}

/// The forward pass of a constant-rate set (rate `omega`) over `samples` samples: the sums
/// and every peak but |a|'s and |jerk|'s (NaN), in `samples.rs`'s layout. Each sample's sums
/// are differentiated; a peak only at the sample that attains it, found by value and
/// evaluated again in duals after the loop. `F`: whether the duals fuse multiply-adds.
#[inline(always)] // into `grad::forward`'s two paths (`grad::forward_avx2`)
pub(super) fn figures<const F: bool>(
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
    // Not closures: a closure is compiled without the caller's target features (AVX2, FMA).
    let place = Place::<F> {
        samples,
        span,
        duration: header.duration,
        plane: Plane {
            l: header.plane,
            inv: 1.0 / header.plane,
            sq: header.plane * header.plane,
        },
        omega,
        _fused: std::marker::PhantomData,
    };
    let mut sums = vec![(0.0, vec![Accumulated::ZERO; segments.len()]); SUMS];
    // (value, sample, segment)
    let mut peaks = [(f64::NEG_INFINITY, 0usize, 0usize); PEAKS];
    let mut seg = 0;
    let mut seg_d = duals(&segments[0]);
    for k in 0..samples {
        while starts.get(seg + 1).is_some_and(|&s| s as usize <= k) {
            seg += 1;
            seg_d = duals(&segments[seg]);
        }
        let (tau, f) = place.at(arm, k, &segments[seg], &seg_d);
        let weight = if k == 0 || k + 1 == samples { 0.5 } else { 1.0 };
        let speed = speed_of(f.speed_sq);
        let power = power_of(&f, omega);
        let v = f.values();
        let rates = omega_shares(arm, &v, omega);
        let at = Share { seg, tau, weight };
        add_share(&mut sums, SumOf::Path, at, speed, rates.path, 0.0);
        add_share(&mut sums, SumOf::Energy, at, abs(power), rates.energy, 0.0);
        for i in 0..3 {
            let q_sq = f.force[i] * f.force[i];
            add_share(
                &mut sums,
                SumOf::ForceSq(i),
                at,
                q_sq,
                rates.force_sq[i],
                0.0,
            );
        }
        if let Some(reach) = reach_excess(f.l, reach) {
            add_share(&mut sums, SumOf::Reach, at, reach, 0.0, 0.0);
        }
        if let Some(phi_pen) = phi_excess(f.phi) {
            // d/d phi_i: phi moves with phi_i one for one.
            let phi_i = 2.0 * ((v.phi - PHI_MAX).max(0.0) - (-v.phi).max(0.0));
            add_share(&mut sums, SumOf::Phi, at, phi_pen, 0.0, phi_i);
        }
        if limited_any {
            let limited = [
                f.qd[0], f.qd[1], f.qd[2], f.qdd[0], f.qdd[1], f.qdd[2], f.force[0], f.force[1],
                f.force[2],
            ];
            if let Some(limit_pen) = limit_excess(limited, &limits) {
                add_share(&mut sums, SumOf::Limit, at, limit_pen, rates.limit, 0.0);
            }
        }
        let (speed, power) = (speed.re, power.re);
        for (p, x) in peaks.iter_mut().zip(peak_values(&v, speed, power)) {
            if x > p.0 {
                *p = (x, k, seg);
            }
        }
    }
    // Each peak's derivative at its sample.
    // T = span / omega and the weights dt = T / (S - 1): S_f = dt G_f.
    let duration = header.duration;
    let dt = duration / last;
    // dT / d(theta_0, theta_{n-1}, omega).
    let d_duration = [-1.0 / omega, 1.0 / omega, -duration / omega];
    let global = 3;
    let adjoint = |local: &[Accumulated], k: f64| {
        let mut a = Adjoint::zeros(segments.len(), COEFFICIENT_DIRS, global);
        for (i, (acc, seg)) in local.iter().zip(segments).enumerate() {
            let (eps, tau_s) = acc.local(seg, header.plane);
            map_into(&mut a, i, segments, &eps, tau_s, k);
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
    // A loop, not a closure, so that the duals at the peaks' samples keep the target features.
    let mut out = Vec::with_capacity(PEAKS);
    for (which, (value, k, seg)) in PeakOf::ALL.into_iter().zip(peaks) {
        let mut a = Adjoint::zeros(segments.len(), COEFFICIENT_DIRS, global);
        let cartesian = matches!(which, PeakOf::Accel | PeakOf::Jerk);
        if !cartesian {
            let (eps, tau_s) = place.peak_at(arm, which, k, &segments[seg]);
            map_into(&mut a, seg, segments, &eps, tau_s, 1.0);
        }
        let mut flat = a.segments[seg][..COEFFICIENT_DIRS].to_vec();
        flat.extend(&a.global);
        out.push(Peak {
            value: if cartesian { f64::NAN } else { value },
            segment: seg,
            eps: flat,
        });
    }
    let peaks = out;
    Figures {
        sums,
        peaks,
        duration: (duration, d_duration.to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `PeakOf::ALL` is in the order of `PeakOf::index`, and `peaked` lists every peak but the
    /// two Cartesian ones, so `Place::peak_at` finds each peak it is asked for.
    #[test]
    fn every_path_coordinate_peak_is_listed_once() {
        for (i, p) in PeakOf::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), i, "{p:?}");
        }
        let f = Steady {
            phi: 0.1,
            l: 0.2,
            qd: [0.3, 0.4, 0.5],
            qdd: [0.6, 0.7, 0.8],
            force: [0.9, 1.0, 1.1],
            speed_sq: 1.2,
            sp: 0.1,
            cp: 1.0,
        };
        let list = peaked(&f, 1.3, 1.4, f64::abs);
        let values = peak_values(&f, 1.3, 1.4);
        for (w, x) in list {
            assert_eq!(values[w.index()], x, "{w:?}");
        }
        for p in [PeakOf::Accel, PeakOf::Jerk] {
            assert_eq!(values[p.index()], f64::NEG_INFINITY, "{p:?}");
        }
        let listed: Vec<PeakOf> = list.map(|(w, _)| w).to_vec();
        for p in PeakOf::ALL {
            let cartesian = matches!(p, PeakOf::Accel | PeakOf::Jerk);
            let count = listed.iter().filter(|&&w| w == p).count();
            assert_eq!(count, usize::from(!cartesian), "{p:?}");
        }
    }
}

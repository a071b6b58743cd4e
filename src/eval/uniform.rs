//! The CPU kernel for constant-rate sets, summaries and dense rows: the sweep's hot path, in a
//! form that does only the work each needs (docs/model.md §6, §8; "Constant rate in path
//! coordinates").
//!
//! Under the constant-rate law theta is linear in time, so on one segment every time derivative
//! is a power of `kappa = omega / h` times the derivative in the segment's coordinate
//! `u = (theta - theta_i) / h`: the kernel differentiates in `u` (where the polar interpolant is
//! a plain cubic and its chain rule costs nothing) and scales once. The tip's derivatives are
//! formed in the frame that turns with theta (radial, tangential, vertical): the horizontal
//! part of `P = rho e^{i theta}` has the derivatives `e^{i theta} (rho_u + i h rho)`, .... The
//! summary needs only their magnitudes, which do not depend on the azimuth, so it takes no sine
//! or cosine of theta; dense rows turn them into frame (0). The general kernel
//! ([`super::kinematics`], which the shaders mirror) gives the same values to rounding; the
//! tests hold the two together.

use super::summary::{push_lanes, Accumulator, Figures, Penalty, WEIGHTED};
use super::{segment_starts, Sample, Summary};
use crate::arm::Arm;
use crate::contract::dense::{self, COUNT};
use crate::contract::{max_neutral, Max, MAX_SLOTS, SUM_SLOTS};
use crate::cpu::Path;
#[cfg(target_arch = "x86_64")]
use crate::lanes::Avx2;
use crate::lanes::Lanes;
use crate::layout::{Plan, Segment};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// One segment's constants, lane by lane: the same segment in every lane (the common case) or,
/// for four samples that straddle a knot, each lane's own.
#[repr(C)]
#[derive(Clone, Copy)]
struct SegmentLanes<V> {
    theta_start: V,
    /// sin and cos of theta_i.
    sin_theta: V,
    cos_theta: V,
    /// h, h^2, h^3 (theta_u = h: the turning frame's rate in u).
    h_powers: [V; 3],
    inv_h: V,
    /// x(u) = R(u) / L coefficients, and `2 x2`, `3 x3`, `6 x3` for its derivatives.
    x: [V; 4],
    x_deriv: [V; 3],
    phi_start: V,
    inv_h_phi: V,
    /// l(w) coefficients and `2 l2`, `3 l3`, `6 l3`.
    l: [V; 4],
    l_deriv: [V; 3],
    /// Lanes where l is a function of theta (all bits set) rather than of phi.
    l_in_theta: V,
}

// SAFETY: `repr(C)` and every field a `V` or an array of them (four f64, any bit pattern
// valid), so no padding.
unsafe impl<V: Lanes> bytemuck::Zeroable for SegmentLanes<V> {}
// SAFETY: as above.
unsafe impl<V: Lanes> bytemuck::Pod for SegmentLanes<V> {}

impl<V: Lanes> SegmentLanes<V> {
    /// `a` in the lanes where `mask` is clear, `b` where it is set (four samples across a knot
    /// from the two segments' constants, without building them again lane by lane).
    #[inline(always)]
    fn blend(mask: V, a: &Self, b: &Self) -> Self {
        let mut out = *a;
        let lanes: &mut [V] = bytemuck::cast_slice_mut(std::slice::from_mut(&mut out));
        let b: &[V] = bytemuck::cast_slice(std::slice::from_ref(b));
        for (o, b) in lanes.iter_mut().zip(b) {
            *o = mask.blend(*b, *o);
        }
        out
    }

    /// Once a segment a set (or for four samples across more than one knot); inlined so that
    /// its lane operations are the caller's path's instructions.
    #[inline(always)]
    fn of(segs: [&Segment; 4], plane: f64) -> Self {
        let lanes = |f: &dyn Fn(&Segment) -> f64| V::from(segs.map(f));
        let deriv = |c: [V; 4]| [c[2] * 2.0, c[3] * 3.0, c[3] * 6.0];
        let x = std::array::from_fn(|i| lanes(&|s| s.r[i] / plane));
        let l = std::array::from_fn(|i| lanes(&|s| s.l[i]));
        SegmentLanes {
            theta_start: lanes(&|s| s.theta_start),
            sin_theta: lanes(&|s| s.sin_theta),
            cos_theta: lanes(&|s| s.cos_theta),
            // Not `[1, 2, 3].map(..)`: core's `map` would make the loads calls (see `VisitQuads`).
            h_powers: [
                lanes(&|s| s.h_theta),
                lanes(&|s| s.h_theta.powi(2)),
                lanes(&|s| s.h_theta.powi(3)),
            ],
            inv_h: lanes(&|s| 1.0 / s.h_theta),
            x,
            x_deriv: deriv(x),
            phi_start: lanes(&|s| s.phi_start),
            inv_h_phi: lanes(&|s| 1.0 / s.h_phi),
            l,
            l_deriv: deriv(l),
            l_in_theta: lanes(&|s| f64::from(s.l_in_theta)).cmp_eq(V::ONE),
        }
    }
}

/// A value and its first three derivatives in `u`.
#[derive(Clone, Copy)]
struct UJet<V> {
    v: V,
    d1: V,
    d2: V,
    d3: V,
}

impl<V: Lanes> UJet<V> {
    /// `F(self)` given `F` and its derivatives at `self.v` (Faa di Bruno).
    #[inline(always)]
    fn compose(self, f0: V, f1: V, f2: V, f3: V) -> Self {
        let (d1, d2) = (self.d1, self.d2);
        let d1_sq = d1 * d1;
        UJet {
            v: f0,
            d1: f1 * d1,
            d2: fma(f2, d1_sq, f1 * d2),
            d3: fma(f3 * d1_sq, d1, fma(f2 * 3.0 * d1, d2, f1 * self.d3)),
        }
    }
}

/// `a b + c`, fused where the CPU has FMA (one rounding instead of two).
#[inline(always)]
fn fma<V: Lanes>(a: V, b: V, c: V) -> V {
    a.mul_add(b, c)
}

/// A cubic `c0 + c1 w + c2 w^2 + c3 w^3` (with `deriv = [2 c2, 3 c3, 6 c3]`) and its first three
/// derivatives at `w`, the value split as `c0 + rise` (the rise keeps its precision near the knot).
#[inline(always)]
fn cubic<V: Lanes>(c: &[V; 4], deriv: &[V; 3], w: V) -> (V, [V; 4]) {
    let rise = w * fma(w, fma(w, c[3], c[2]), c[1]);
    let d1 = fma(w, fma(deriv[1], w, deriv[0]), c[1]);
    let d2 = fma(deriv[2], w, deriv[0]);
    (rise, [c[0] + rise, d1, d2, deriv[2]])
}

/// docs/model.md §7's generalized forces with theta_d = omega constant and theta_dd = 0, their
/// configuration terms as polynomials in l (what [`Arm::forces_sc`] computes, less the
/// `A theta_dd` term and the products that are constants here; the tests hold the two
/// together).
struct SteadyForces {
    /// `J = j[0] + j[1] l + j[2] l^2`.
    j: [f64; 3],
    /// `J_l = dJ/dl = jl[0] + jl[1] l`.
    jl: [f64; 2],
    /// The gravity moment's factor `g (m2 l2/2 + m3 d3 + mp l) = g[0] + g[1] l`.
    g: [f64; 2],
    /// `Ix - Iz` and `Iy` of guide and slider.
    ix_iz: f64,
    iy: f64,
    /// `m3 + mp`, and times gravity.
    m_axial: f64,
    weight: f64,
    omega: f64,
}

impl SteadyForces {
    fn new(arm: &Arm, omega: f64) -> Self {
        let (m2, m3, mp) = (arm.guide.mass, arm.slider.mass, arm.payload);
        let (half2, half3) = (arm.l2 / 2.0, arm.l3 / 2.0);
        let grav = arm.gravity;
        SteadyForces {
            j: [
                m2 * half2 * half2 + m3 * half3 * half3,
                -2.0 * m3 * half3,
                m3 + mp,
            ],
            jl: [-2.0 * m3 * half3, 2.0 * (m3 + mp)],
            g: [grav * (m2 * half2 - m3 * half3), grav * (m3 + mp)],
            ix_iz: arm.guide.ixx + arm.slider.ixx - arm.guide.izz - arm.slider.izz,
            iy: arm.guide.iyy + arm.slider.iyy,
            m_axial: m3 + mp,
            weight: grav * (m3 + mp),
            omega,
        }
    }

    /// `[Q1, Q2, Q3]` from sin and cos of phi, l, and the rates and accelerations of phi and l.
    #[inline(always)]
    fn forces<V: Lanes>(&self, s: V, c: V, l: V, rates: [V; 2], accels: [V; 2]) -> [V; 3] {
        let k = V::splat;
        let ([pd, ld], [pdd, ldd]) = (rates, accels);
        let j = fma(fma(k(self.j[2]), l, k(self.j[1])), l, k(self.j[0]));
        let jl = fma(k(self.jl[1]), l, k(self.jl[0]));
        let g = fma(k(self.g[1]), l, k(self.g[0]));
        let ksc = (j + k(self.ix_iz)) * (s * c);
        let s2 = s * s;
        let w = self.omega;
        let q1 = fma(ksc + ksc, pd, jl * s2 * ld) * k(w);
        let q2 = fma(
            j + k(self.iy),
            pdd,
            fma(jl * ld, pd, fma(ksc, k(-w * w), -(g * s))),
        );
        let q3 = fma(
            k(self.m_axial),
            ldd,
            fma(-k(0.5) * jl, fma(s2, k(w * w), pd * pd), k(self.weight) * c),
        );
        [q1, q2, q3]
    }
}

/// `(atan2(y, x), 1 / s)`, with two divisions where `y.atan2(x)` and `1 / s` take four:
/// the octant reduction divides once (wide's `atan2` divides for `y / x` and again for the
/// reduced argument), and the rational `P / Q` shares its division with `1 / s`. The same
/// reduction and Cephes coefficients as wide's (Agner Fog's) `atan2`; the tests hold it to
/// libm's `atan2`.
#[inline(always)]
fn atan2_and_reciprocal<V: Lanes>(y: V, x: V, s: V) -> (V, V) {
    // Cephes's coefficients (`crate::lanes`).
    use crate::lanes::{ATAN_P as P, ATAN_Q as Q};
    let c = V::splat;
    let (ay, ax) = (y.abs(), x.abs());
    // Into the first octant (n <= d); the blends carry a NaN through.
    let swap = ay.cmp_gt(ax);
    let (n, d) = (swap.blend(ax, ay), swap.blend(ay, ax));
    // atan(n / d) = pi/4 + atan((n - d) / (n + d)) from n / d = 0.66 on, so |z| <= 0.66.
    let medium = n.cmp_ge(d * 0.66);
    // (At y = x = 0 the denominator is 0; 1 keeps z, and with it 1 / s, finite.)
    let den = medium.blend(n + d, d);
    let z = medium.blend(n - d, n) / den.cmp_eq(V::ZERO).blend(V::ONE, den);
    let zz = z * z;
    let horner = |init: V, coef: &[f64]| coef.iter().rev().fold(init, |acc, &k| fma(acc, zz, c(k)));
    let p = horner(c(P[4]), &P[..4]);
    let q = horner(zz + c(Q[4]), &Q[..4]);
    let inv = V::ONE / (q * s);
    let mut re = fma(p * s * inv, z * zz, z) + (medium & c(FRAC_PI_4));
    re = swap.blend(c(FRAC_PI_2) - re, re);
    re = (x | y).cmp_eq(V::ZERO).blend(V::ZERO, re);
    re = x.sign_mask().blend(c(PI) - re, re);
    (y.sign_mask().blend(-re, re), q * inv)
}

/// Four samples' configuration and its u-derivatives: what the summary and the dense rows
/// share. The tip's derivatives are in the frame that turns with theta (outward, along
/// increasing theta, up): `tip[k]` is `d^k P / du^k` there, `[radial, tangential, vertical]`.
struct Turning<V> {
    dphi: V,
    sin_phi: V,
    cos_phi: V,
    /// phi_u, phi_uu.
    phi_u: [V; 2],
    /// l, l_u, l_uu.
    l: [V; 3],
    tip: [[V; 3]; 4],
}

/// docs/model.md §4 and §6 at theta offsets `offset` (theta - theta_0) on one segment.
#[inline(always)]
fn turning<V: Lanes>(seg: &SegmentLanes<V>, offset: V) -> Turning<V> {
    let u = (offset - seg.theta_start) * seg.inv_h;
    // §4 the polar interpolant over the plane's height, x = R / L = tan(phi), in u.
    let (rise, [x, x1, x2, x3]) = cubic(&seg.x, &seg.x_deriv, u);
    // phi - phi_i = atan2((R - R_i) L, L^2 + R R_i) = atan2(x - x_i, 1 + x x_i) (both over
    // L^2); cos(phi) = 1 / sqrt(1 + x^2), sin(phi) = x cos(phi).
    let (dphi, cp) = atan2_and_reciprocal(rise, fma(x, seg.x[0], V::ONE), fma(x, x, V::ONE).sqrt());
    let sp = x * cp;
    // phi's u-derivatives from (1 + x^2) phi_u = x_u, differentiated twice.
    let w = cp * cp;
    let xx1 = x * x1;
    let p1 = w * x1;
    let p2 = w * fma(xx1 * p1, V::splat(-2.0), x2);
    let p3 = w * fma(
        xx1 * p2,
        V::splat(-4.0),
        fma(fma(x1, x1, x * x2) * p1, V::splat(-2.0), x3),
    );
    // §4 radial interpolant, in (phi - phi_i) / h_phi or, where l is a function of theta, in u.
    let pick = |in_theta: f64, in_phi: V| seg.l_in_theta.blend(V::splat(in_theta), in_phi);
    let arg = UJet {
        v: seg.l_in_theta.blend(u, dphi * seg.inv_h_phi),
        d1: pick(1.0, p1 * seg.inv_h_phi),
        d2: pick(0.0, p2 * seg.inv_h_phi),
        d3: pick(0.0, p3 * seg.inv_h_phi),
    };
    let (_, [l0, l1, l2, l3]) = cubic(&seg.l, &seg.l_deriv, arg.v);
    let l = arg.compose(l0, l1, l2, l3);
    // §6 the tip in its vertical half-plane, z + i rho = l e^{i phi} = e^{i phi} W: W's
    // u-derivatives (Leibniz on l and e^{i phi}), then turned by phi for rho and z.
    let three = V::splat(3.0);
    let p1_sq = p1 * p1;
    let lp1 = l.v * p1;
    let w1 = (l.d1, lp1);
    let w2 = (lp1.mul_neg_add(p1, l.d2), fma(l.d1 + l.d1, p1, l.v * p2));
    let w3 = (
        fma(fma(l.d1, p1_sq, lp1 * p2), -three, l.d3),
        lp1.mul_neg_add(p1_sq, fma(fma(l.d2, p1, l.d1 * p2), three, l.v * p3)),
    );
    let rho_of = |(re, im): (V, V)| fma(sp, re, cp * im);
    let z_of = |(re, im): (V, V)| sp.mul_neg_add(im, cp * re);
    let rho = [l.v * sp, rho_of(w1), rho_of(w2), rho_of(w3)];
    // The turning frame (theta_u = h): d/du (rho e^{i theta}) = e^{i theta} (rho_u + i h rho),
    // and so on (docs/model.md §6).
    let [h, h2, h3] = seg.h_powers;
    Turning {
        dphi,
        sin_phi: sp,
        cos_phi: cp,
        phi_u: [p1, p2],
        l: [l.v, l.d1, l.d2],
        tip: [
            [rho[0], V::ZERO, l.v * cp],
            [rho[1], h * rho[0], z_of(w1)],
            [rho[2] - h2 * rho[0], (h + h) * rho[1], z_of(w2)],
            [
                (three * h2).mul_neg_add(rho[1], rho[3]),
                (three * h).mul_sub(rho[2], h3 * rho[0]),
                z_of(w3),
            ],
        ],
    }
}

/// The joint rates and accelerations (theta's: omega and 0) and the forces, in time.
#[inline(always)]
fn joints<V: Lanes>(
    g: &Turning<V>,
    forces: &SteadyForces,
    kappa: V,
    omega: f64,
) -> ([V; 3], [V; 3], [V; 3]) {
    let k2 = kappa * kappa;
    let qd = [V::splat(omega), kappa * g.phi_u[0], kappa * g.l[1]];
    let qdd = [V::ZERO, k2 * g.phi_u[1], k2 * g.l[2]];
    let force = forces.forces(
        g.sin_phi,
        g.cos_phi,
        g.l[0],
        [qd[1], qd[2]],
        [qdd[1], qdd[2]],
    );
    (qd, qdd, force)
}

/// The figures of four samples of one set at theta offsets `offset`, the rate `omega`.
#[inline(always)]
fn figures<V: Lanes>(
    seg: &SegmentLanes<V>,
    forces: &SteadyForces,
    omega: f64,
    offset: V,
) -> Figures<V> {
    let g = turning(seg, offset);
    let kappa = seg.inv_h * omega;
    let (qd, qdd, force) = joints(&g, forces, kappa, omega);
    let sq = |[a, b, c]: [V; 3]| fma(a, a, fma(b, b, c * c));
    let k2 = kappa * kappa;
    Figures {
        q: [offset, seg.phi_start + g.dphi, g.l[0]],
        qd,
        qdd,
        v2: k2 * sq(g.tip[1]),
        a2: k2 * k2 * sq(g.tip[2]),
        j2: k2 * k2 * k2 * sq(g.tip[3]),
        force,
    }
}

/// sin and cos of theta at theta offsets `offset`, from the reduced knot angle (docs/model.md
/// §10), as the jet path takes them.
#[inline(always)]
fn theta_trig<V: Lanes>(seg: &SegmentLanes<V>, offset: V) -> (V, V) {
    let (ss, cs) = (offset - seg.theta_start).sin_cos();
    let (st, ct) = (seg.sin_theta, seg.cos_theta);
    (st * cs + ct * ss, ct * cs - st * ss)
}

/// Four samples' dense columns (docs/model.md §6, in the order of [`Sample`]'s fields): the
/// turning frame's components turned by theta (`sin`, `cos` given) into frame (0).
#[inline(always)]
fn columns<V: Lanes>(
    seg: &SegmentLanes<V>,
    forces: &SteadyForces,
    arm_l1: f64,
    theta0: f64,
    omega: f64,
    t: V,
    (sin_t, cos_t): (V, V),
) -> [V; COUNT] {
    let offset = t * omega;
    let g = turning(seg, offset);
    let kappa = seg.inv_h * omega;
    let (qd, qdd, force) = joints(&g, forces, kappa, omega);
    let mut out = [V::ZERO; COUNT];
    out[dense::T] = t;
    out[dense::Q] = V::splat(theta0) + offset;
    out[dense::Q + 1] = seg.phi_start + g.dphi;
    out[dense::Q + 2] = g.l[0];
    out[dense::QD..dense::QD + 3].copy_from_slice(&qd);
    out[dense::QDD..dense::QDD + 3].copy_from_slice(&qdd);
    out[dense::FORCE..dense::FORCE + 3].copy_from_slice(&force);
    let mut scale = V::ONE;
    for (k, col) in [dense::P, dense::V, dense::A, dense::J]
        .into_iter()
        .enumerate()
    {
        let [radial, tangential, vertical] = g.tip[k];
        out[col] = scale * sin_t.mul_neg_add(tangential, cos_t * radial);
        out[col + 1] = scale * fma(sin_t, radial, cos_t * tangential);
        out[col + 2] = scale * vertical;
        scale *= kappa;
    }
    out[dense::P + 2] += V::splat(arm_l1);
    out
}

/// Visits the samples `range` (its start a multiple of 4) of constant-rate set `set` four
/// at a time: `visit(k0, ks, lanes)` for samples `k0..k0 + 4`, where `ks` are the lanes' sample
/// indices (past the last sample they repeat it), `lanes` their segments' constants and `run`
/// the first four-aligned sample of their segment (`None` for four that straddle a knot).
/// Which four go together depends only on `k0`, so windows of a set join bit for bit.
#[inline(always)]
fn for_each_quad<V: Lanes>(
    plan: &Plan,
    set: usize,
    samples: usize,
    range: std::ops::Range<usize>,
    visit: &mut impl VisitQuads<V>,
) {
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(plan, set, samples, &mut starts);
    let last = samples - 1;
    let segment_of = |k: usize, from: usize| {
        let mut s = from;
        while starts.get(s + 1).is_some_and(|&b| b as usize <= k) {
            s += 1;
        }
        s
    };
    // The constants of segments seg and seg + 1 (by parity), built once each.
    type Cache<V> = [Option<(usize, SegmentLanes<V>)>; 2];
    #[inline(always)]
    fn ensure<V: Lanes>(cache: &mut Cache<V>, segments: &[Segment], seg: usize, plane: f64) {
        let slot = &mut cache[seg % 2];
        if slot.as_ref().is_none_or(|(s, _)| *s != seg) {
            *slot = Some((seg, SegmentLanes::of([&segments[seg]; 4], plane)));
        }
    }
    let mut cache: Cache<V> = [None, None];
    let mut seg = 0;
    for k0 in range.step_by(4) {
        let ks: [usize; 4] = std::array::from_fn(|i| (k0 + i).min(last));
        seg = segment_of(ks[0], seg);
        let seg_last = segment_of(ks[3], seg);
        ensure(&mut cache, segments, seg, header.plane);
        // One call site, so that `visit` is inlined here (its accumulators stay local).
        let straddle;
        let (lanes, run) = if seg_last == seg {
            let run = (starts[seg] as usize).next_multiple_of(4);
            (&cache[seg % 2].as_ref().expect("ensured").1, Some(run))
        } else if seg_last == seg + 1 {
            // Across one knot: the next segment's lanes from its first sample on.
            ensure(&mut cache, segments, seg + 1, header.plane);
            let next = V::from(ks.map(|k| k as f64)).cmp_ge(V::splat(f64::from(starts[seg + 1])));
            let (a, b) = (cache[seg % 2].as_ref(), cache[(seg + 1) % 2].as_ref());
            let [a, b] = [a, b].map(|c| &c.expect("ensured").1);
            straddle = SegmentLanes::blend(next, a, b);
            (&straddle, None)
        } else {
            // Across more than one knot (segments shorter than four samples).
            let mut s = seg;
            let each = ks.map(|k| {
                s = segment_of(k, s);
                &segments[s]
            });
            straddle = SegmentLanes::of(each, header.plane);
            (&straddle, None)
        };
        visit.quad(k0, ks, lanes, run);
    }
}

/// What [`for_each_quad`] calls for each four samples. A trait with an `#[inline(always)]`
/// method rather than a closure: a closure is a function of its own, compiled without the
/// AVX2 path's target features (it is defined in generic code, not inside the
/// `#[target_feature]` entry), and one as large as a visit is not inlined, so every lane
/// operation in it would be a call to an out-of-line intrinsic.
trait VisitQuads<V: Lanes> {
    /// Samples `k0..k0 + 4` (`ks` their indices, repeating the last), their segments'
    /// constants `lanes`, `run` the first four-aligned sample of their segment (`None` across a knot).
    fn quad(&mut self, k0: usize, ks: [usize; 4], lanes: &SegmentLanes<V>, run: Option<usize>);
}

/// The summary of constant-rate set `set` over `samples` (>= 2) uniform samples, on `path`
/// ([`Path::current`] for this CPU's): the baseline where this CPU lacks `path`.
pub(crate) fn summary_on(
    path: Path,
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
) -> Summary {
    match path {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma if path.available() => {
            // SAFETY: the CPU has AVX2 and FMA (just asked).
            unsafe { summary_avx2(plan, set, arm, samples) }
        }
        _ => summary_in::<wide::f64x4>(plan, set, arm, samples),
    }
}

/// [`summary_in`] compiled for AVX2 and FMA: the entry under which [`Avx2`] lanes are made.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn summary_avx2(plan: &Plan, set: usize, arm: &Arm, samples: usize) -> Summary {
    summary_in::<Avx2>(plan, set, arm, samples)
}

#[inline(always)]
fn summary_in<V: StoreRows>(plan: &Plan, set: usize, arm: &Arm, samples: usize) -> Summary {
    let header = &plan.headers[set];
    let duration = header.duration;
    // The rate as `time::theta_offset` computes it.
    let omega = header.span / duration;
    let dt = duration / (samples - 1) as f64;
    let forces = SteadyForces::new(arm, omega);
    let penalty = Penalty::of(arm);
    let mut visit = SummaryQuads {
        sums: [V::ZERO; SUM_SLOTS],
        maxs: max_neutral().map(V::splat),
        forces: &forces,
        penalty: &penalty,
        omega,
        dt,
        duration,
        samples,
    };
    for_each_quad(plan, set, samples, 0..samples, &mut visit);
    let SummaryQuads {
        mut sums, mut maxs, ..
    } = visit;
    for slot in WEIGHTED {
        sums[slot as usize] *= V::splat(dt);
    }
    maxs[Max::ThetaD as usize] = V::splat(omega.abs());
    maxs[Max::ThetaDd as usize] = V::ZERO;
    Accumulator::from_lanes(sums, maxs, samples, duration).finish(plan, set, arm)
}

/// The summary's accumulation over four samples at a time (see [`VisitQuads`]).
struct SummaryQuads<'a, V> {
    sums: [V; SUM_SLOTS],
    maxs: [V; MAX_SLOTS],
    forces: &'a SteadyForces,
    penalty: &'a Penalty,
    omega: f64,
    dt: f64,
    duration: f64,
    samples: usize,
}

impl<V: Lanes> VisitQuads<V> for SummaryQuads<'_, V> {
    #[inline(always)]
    fn quad(&mut self, k0: usize, ks: [usize; 4], lanes: &SegmentLanes<V>, _: Option<usize>) {
        let (omega, last) = (self.omega, self.samples - 1);
        // t = k dt, the last sample at T exactly; trapezoid weights in units of dt.
        let t = V::from(ks.map(|k| k as f64)) * self.dt;
        if k0 == 0 || k0 + 4 > last {
            let mut tl = t.to_array();
            let mut wl = [1.0; 4];
            for (i, &k) in ks.iter().enumerate() {
                if k == last {
                    tl[i] = self.duration;
                }
                if k == 0 || k == last {
                    wl[i] = 0.5;
                }
            }
            let f = figures(lanes, self.forces, omega, V::from(tl) * omega);
            let counted = (self.samples - k0).min(4);
            let weights = Some(V::from(wl));
            push_lanes::<_, false>(
                &mut self.sums,
                &mut self.maxs,
                &f,
                weights,
                counted,
                self.penalty,
            );
        } else {
            let f = figures(lanes, self.forces, omega, t * omega);
            push_lanes::<_, false>(&mut self.sums, &mut self.maxs, &f, None, 4, self.penalty);
        }
    }
}

/// Dense rows of samples `first..first + out.len()` of the `samples` of constant-rate set
/// `set` (`first` a multiple of 4), on `path` (as [`summary_on`]). Returns whether every value
/// is finite (a non-finite one is for the caller to report; the rows are written either way).
pub(crate) fn rows_on(
    path: Path,
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    first: usize,
    out: &mut [Sample],
) -> bool {
    match path {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma if path.available() => {
            // SAFETY: the CPU has AVX2 and FMA (just asked).
            unsafe { rows_avx2(plan, set, arm, samples, first, out) }
        }
        _ => rows_in::<wide::f64x4>(plan, set, arm, samples, first, out),
    }
}

/// [`rows_in`] compiled for AVX2 and FMA (as [`summary_avx2`]).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn rows_avx2(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    first: usize,
    out: &mut [Sample],
) -> bool {
    rows_in::<Avx2>(plan, set, arm, samples, first, out)
}

#[inline(always)]
fn rows_in<V: StoreRows>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    first: usize,
    out: &mut [Sample],
) -> bool {
    let header = &plan.headers[set];
    let duration = header.duration;
    let omega = header.span / duration;
    let forces = SteadyForces::new(arm, omega);
    let end = first + out.len();
    // theta advances by the same angle every four samples: sin and cos of theta by a rotation
    // from four samples before, taken exactly every SEED samples and at each segment's first
    // four (so at most SEED / 4 - 1 rotations, a few ulp, from an exact value), and at points
    // fixed by the sample index alone (windows join bit for bit).
    let (s4, c4) = (4.0 * header.span / (samples - 1) as f64).sin_cos();
    let mut visit = RowQuads {
        out,
        first,
        // A running sum of every value: finite unless a value is not (or the sum overflows,
        // which only sends the caller to look row by row).
        check: V::ZERO,
        previous: None,
        forces: &forces,
        arm_l1: arm.l1,
        theta0: header.theta0,
        omega,
        duration,
        steps: V::splat((samples - 1) as f64),
        last: samples - 1,
        rotation: (V::splat(s4), V::splat(c4)),
    };
    for_each_quad(plan, set, samples, first..end, &mut visit);
    visit.check.to_array().iter().all(|x| x.is_finite())
}

/// Dense rows four samples at a time (see [`VisitQuads`]).
struct RowQuads<'a, V> {
    out: &'a mut [Sample],
    first: usize,
    check: V,
    /// The last four's first sample and sin, cos of their theta, within a segment.
    previous: Option<(usize, (V, V))>,
    forces: &'a SteadyForces,
    arm_l1: f64,
    theta0: f64,
    omega: f64,
    duration: f64,
    steps: V,
    last: usize,
    /// sin and cos of the angle theta advances in four samples.
    rotation: (V, V),
}

/// Rows whose sin and cos of theta are taken exactly (not by rotation) at least this often.
const SEED: usize = 32;

impl<V: StoreRows> RowQuads<'_, V> {
    /// sin, cos of theta four samples later.
    #[inline(always)]
    fn rotate(&self, (s, c): (V, V)) -> (V, V) {
        let (s4, c4) = self.rotation;
        (fma(s, c4, c * s4), s.mul_neg_add(s4, c * c4))
    }

    /// The times of samples `k0..k0 + 4`.
    #[inline(always)]
    fn time_of(&self, k0: usize) -> V {
        let (last, duration) = (self.last, self.duration);
        let ks: [usize; 4] = std::array::from_fn(|i| (k0 + i).min(last));
        // t_k = k T / (S - 1), the last at T exactly (`time::sample_time`).
        let t = V::from(ks.map(|k| k as f64)) * V::splat(duration) / self.steps;
        if k0 + 4 > last {
            let tl = t.to_array();
            V::from(std::array::from_fn::<f64, 4, _>(|i| {
                if ks[i] == last {
                    duration
                } else {
                    tl[i]
                }
            }))
        } else {
            t
        }
    }
}

impl<V: StoreRows> VisitQuads<V> for RowQuads<'_, V> {
    #[inline(always)]
    fn quad(&mut self, k0: usize, _: [usize; 4], lanes: &SegmentLanes<V>, run: Option<usize>) {
        let omega = self.omega;
        let t = self.time_of(k0);
        let trig = match run {
            None => theta_trig(lanes, t * omega),
            Some(run) => {
                let seed = run.max(k0 - k0 % SEED);
                match self.previous {
                    Some((k, trig)) if k + 4 == k0 && k0 > seed => self.rotate(trig),
                    _ => {
                        let mut trig = theta_trig(lanes, self.time_of(seed) * omega);
                        for _ in (seed..k0).step_by(4) {
                            trig = self.rotate(trig);
                        }
                        trig
                    }
                }
            }
        };
        self.previous = run.map(|_| (k0, trig));
        let cols = columns(lanes, self.forces, self.arm_l1, self.theta0, omega, t, trig);
        self.check += sum_of(&cols);
        let end = self.first + self.out.len();
        V::store_rows(
            &cols,
            &mut self.out[k0 - self.first..(k0 + 4).min(end) - self.first],
        );
    }
}

/// The sum of the columns, in four independent chains (no long dependency).
#[inline(always)]
fn sum_of<V: Lanes>(cols: &[V; COUNT]) -> V {
    let mut part = [V::ZERO; 4];
    for (i, c) in cols.iter().enumerate() {
        part[i % 4] += *c;
    }
    (part[0] + part[1]) + (part[2] + part[3])
}

/// Lanes that can be written out as dense rows: one row a lane.
trait StoreRows: Lanes {
    /// Lanes of columns into rows (one row a lane, as many as `rows` holds, at most 4).
    #[inline(always)]
    fn store_rows(cols: &[Self; COUNT], rows: &mut [Sample]) {
        store_lane_by_lane(cols, rows);
    }
}

/// [`StoreRows::store_rows`] a value at a time.
#[inline(always)]
fn store_lane_by_lane<V: Lanes>(cols: &[V; COUNT], rows: &mut [Sample]) {
    let lanes = cols.map(V::to_array);
    for (i, row) in rows.iter_mut().enumerate() {
        let flat: &mut [f64; COUNT] = bytemuck::cast_mut(row);
        for (f, col) in lanes.iter().enumerate() {
            flat[f] = col[i];
        }
    }
}

impl StoreRows for wide::f64x4 {}

#[cfg(target_arch = "x86_64")]
impl StoreRows for Avx2 {
    #[inline(always)]
    fn store_rows(cols: &[Self; COUNT], rows: &mut [Sample]) {
        match <&mut [Sample; 4]>::try_from(&mut *rows) {
            Ok(four) => store_four(cols, four),
            Err(_) => store_lane_by_lane(cols, rows),
        }
    }
}

/// Four rows from lanes of columns with 16-byte stores: four columns at a time, each pair of
/// lanes unpacked within its 128-bit half (no cross-half shuffle, which costs several cycles
/// on CPUs that split 256-bit work in two), half of a row's four values a store.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn store_four(cols: &[Avx2; COUNT], rows: &mut [Sample; 4]) {
    use std::arch::x86_64::{
        __m256d, _mm256_castpd256_pd128, _mm256_extractf128_pd, _mm256_unpackhi_pd,
        _mm256_unpacklo_pd, _mm_storeu_pd,
    };
    let base: *mut f64 = rows.as_mut_ptr().cast();
    let reg = |c: Avx2| -> __m256d { bytemuck::cast(c) };
    for b in 0..COUNT / 4 {
        let f = 4 * b;
        let [r0, r1, r2, r3] = [0, 1, 2, 3].map(|i| reg(cols[f + i]));
        // SAFETY: an `Avx2` exists only on a CPU with AVX2 (see its docs); row < 4 and
        // f + 4 <= COUNT, so every store lies inside `rows` (4 rows of COUNT f64, contiguous),
        // and the stores are the unaligned kind.
        unsafe {
            // t0 = [r0[0], r1[0] | r0[2], r1[2]], t1 = [r0[1], r1[1] | r0[3], r1[3]], ...
            let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
            let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
            let halves = [
                (_mm256_castpd256_pd128(t0), _mm256_castpd256_pd128(t2)),
                (_mm256_castpd256_pd128(t1), _mm256_castpd256_pd128(t3)),
                (
                    _mm256_extractf128_pd::<1>(t0),
                    _mm256_extractf128_pd::<1>(t2),
                ),
                (
                    _mm256_extractf128_pd::<1>(t1),
                    _mm256_extractf128_pd::<1>(t3),
                ),
            ];
            for (row, (lo, hi)) in halves.into_iter().enumerate() {
                let at = base.add(row * COUNT + f);
                _mm_storeu_pd(at, lo);
                _mm_storeu_pd(at.add(2), hi);
            }
        }
    }
    let tail = cols[COUNT - 1].to_array();
    for (row, value) in rows.iter_mut().zip(tail) {
        row.force[2] = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wide::f64x4;

    /// The steady-rate forces equal the general closed form with theta_dd = 0, for an arm with
    /// a payload and unequal inertias, over a spread of configurations and rates.
    #[test]
    fn steady_forces_equal_the_general_closed_form() {
        let arm = Arm {
            payload: 0.7,
            ..Arm::default()
        };
        let omega = 1.3;
        let steady = SteadyForces::new(&arm, omega);
        for (i, phi) in [0.1f64, 0.6, 1.2, 1.5].into_iter().enumerate() {
            let (s, c) = phi.sin_cos();
            let l = 0.7 + 0.2 * i as f64;
            let (pd, ld, pdd, ldd) = (0.4 - 0.3 * i as f64, -0.2, 1.7, -2.5 + i as f64);
            let want = arm.forces_sc(s, c, l, [omega, pd, ld], [0.0, pdd, ldd]);
            let v = f64x4::splat;
            let got = steady.forces(v(s), v(c), v(l), [v(pd), v(ld)], [v(pdd), v(ldd)]);
            for (g, w) in got.iter().zip(want) {
                let g = g.to_array()[0];
                assert!((g - w).abs() <= 1e-14 * (1.0 + w.abs()), "{g} vs {w}");
            }
        }
    }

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

    /// Sets of 2 to 12 via-points from a fixed-seed generator: open and closed, both radial
    /// laws, pchip and a C2 rule, sample counts that put quads across every knot.
    fn path_plan() -> (Plan, Vec<usize>) {
        use crate::{RadialLaw, Rules, TangentRule, TimeLaw, ViaPoints};
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            // xorshift64*: only a spread of inputs, nothing statistical.
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut plan = Plan::default();
        let mut samples = Vec::new();
        for i in 0..48 {
            let n = 2 + i % 11;
            let closed = i % 4 == 3 && n >= 3;
            let steps: Vec<f64> = (1..n).map(|_| 0.2 + 1.2 * next()).collect();
            // A closed loop's steps are scaled to one turn.
            let scale = if closed {
                std::f64::consts::TAU / steps.iter().sum::<f64>()
            } else {
                1.0
            };
            let mut theta = vec![-1.0 + 2.0 * next()];
            for s in steps {
                theta.push(theta.last().unwrap() + s * scale);
            }
            let mut phi: Vec<f64> = (0..n).map(|_| 0.05 + 1.25 * next()).collect();
            let mut l: Vec<f64> = (0..n).map(|_| 0.6 + 0.8 * next()).collect();
            if closed {
                theta[n - 1] = theta[0] + std::f64::consts::TAU;
                phi[n - 1] = phi[0];
                l[n - 1] = l[0];
            }
            let via = ViaPoints::new(theta, phi, l).unwrap();
            let rule = if i % 2 == 0 {
                TangentRule::Pchip
            } else {
                TangentRule::Natural
            };
            // A C2 rule is refused under radial law phi (docs/model.md §4).
            let law = if i % 2 == 1 || i % 3 == 0 {
                RadialLaw::Theta
            } else {
                RadialLaw::Phi
            };
            let omega = 0.3 + 2.0 * next();
            let set = plan.push(
                &via,
                &Rules::both(rule),
                law,
                TimeLaw::ConstantRate { omega },
            );
            assert!(
                plan.status(set).is_none(),
                "set {i}: {:?}",
                plan.status(set)
            );
            samples.push([2, 3, 5, 8, 17, 101, 997][i % 7]);
        }
        (plan, samples)
    }

    /// The AVX2 path and the baseline path are the same arithmetic in a different order
    /// (fused multiply-adds on one): their summaries and dense rows agree to rounding. Where
    /// this CPU lacks AVX2 the AVX2 path is refused inside `summary_on` (the baseline runs):
    /// the figures are then equal bit for bit, which is checked too (`tests/cpu_guard.rs`
    /// compares the two paths under emulated CPUs, whatever the host).
    #[test]
    fn both_cpu_paths_give_one_summary_and_one_set_of_rows() {
        let (plan, counts) = path_plan();
        let arm = Arm {
            payload: 0.4,
            ..Arm::default()
        };
        let mut differ = 0usize;
        let close = |a: f64, b: f64, what: &str, set: usize| {
            let tol = 1e-13 * (1.0 + a.abs().max(b.abs()));
            assert!(
                a == b || (a.is_nan() && b.is_nan()) || (a - b).abs() <= tol,
                "set {set} {what}: avx2 {a}, baseline {b}"
            );
            usize::from(a != b && !(a.is_nan() && b.is_nan()))
        };
        for (set, &samples) in counts.iter().enumerate() {
            let fast = summary_on(Path::Avx2Fma, &plan, set, &arm, samples);
            let base = summary_on(Path::Baseline, &plan, set, &arm, samples);
            assert!(
                base.energy.is_finite() && base.energy > 0.0,
                "set {set} is evaluated"
            );
            for ((name, a), (_, b)) in fast.fields().into_iter().zip(base.fields()) {
                match (a, b) {
                    (crate::output::Value::Real(a), crate::output::Value::Real(b)) => {
                        differ += close(a, b, name, set);
                    }
                    (a, b) => assert_eq!(a, b, "set {set} {name}"),
                }
            }
            let mut fast_rows = vec![Sample::default(); samples];
            let mut base_rows = vec![Sample::default(); samples];
            assert!(rows_on(
                Path::Avx2Fma,
                &plan,
                set,
                &arm,
                samples,
                0,
                &mut fast_rows
            ));
            assert!(rows_on(
                Path::Baseline,
                &plan,
                set,
                &arm,
                samples,
                0,
                &mut base_rows
            ));
            for (k, (a, b)) in fast_rows.iter().zip(&base_rows).enumerate() {
                let (a, b): (&[f64; 25], &[f64; 25]) =
                    (bytemuck::cast_ref(a), bytemuck::cast_ref(b));
                for (c, (&x, &y)) in a.iter().zip(b).enumerate() {
                    differ += close(x, y, &format!("row {k} column {c}"), set);
                }
            }
        }
        if Path::Avx2Fma.available() {
            assert!(
                differ > 0,
                "bit-equal everywhere: the two paths were not both run"
            );
        } else {
            assert_eq!(differ, 0, "without AVX2 both calls run the baseline");
        }
    }
}

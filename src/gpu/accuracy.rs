//! How accurate the f32 GPU path can be for a given set, as factors on the stated tolerances
//! (docs/model.md §10): the conditioning of phi and l in the local coordinate u, and the
//! cancellation between the terms of the acceleration and of the forces.

use crate::arm::Arm;
use crate::layout::Plan;
use crate::output::{Sample, Summary, Value};

/// The largest `|d^k phi / du^k|` and `|d^k l / du^k|`, k = 0..3, over the segments of a set
/// (per unit of the local coordinate u to the k; sampled at 33 points a segment and where R
/// crosses 0 or turns).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UDerivatives {
    /// Peaks of |d^k phi / du^k|, k = 0..3.
    pub phi: [f64; 4],
    /// Peaks of |d^k l / du^k|, k = 0..3.
    pub l: [f64; 4],
}

/// The [`UDerivatives`] of set `set`: how strongly phi, l and their derivatives react to an
/// error in u. The GPU forms u in f32, so it carries an error of a few ulps; where phi turns
/// fast through small R (a steep zigzag to 89 deg and back, or R passing through 0 when phi
/// leaves [0, pi/2)), or l(phi) is steep on a short phi interval, that error is what limits
/// the GPU's accuracy.
pub fn u_derivatives(plan: &Plan, set: usize) -> UDerivatives {
    let mut peak = UDerivatives::default();
    if plan.status(set).is_some() {
        return peak;
    }
    let plane = plan.headers[set].plane;
    for seg in plan.segments_of(set) {
        let [c0, c1, c2, c3] = seg.r;
        let [e0, e1, e2, e3] = seg.l;
        for u in probe_points(seg.r) {
            // R and its u-derivatives; phi = phi_i + atan2((R - R_i) L, L^2 + R R_i), whose
            // derivatives in u are those of atan(R / L).
            let r = c0 + u * (c1 + u * (c2 + u * c3));
            let r1 = c1 + u * (2.0 * c2 + 3.0 * c3 * u);
            let r2 = 2.0 * c2 + 6.0 * c3 * u;
            let r3 = 6.0 * c3;
            let d = plane * plane + r * r;
            let n = r2 * d - 2.0 * r * r1 * r1;
            let n1 = r3 * d - 2.0 * r * r1 * r2 - 2.0 * r1 * r1 * r1;
            let dphi = ((r - c0) * plane).atan2(plane * plane + r * c0);
            let phi = [
                seg.phi_start + dphi,
                plane * r1 / d,
                plane * n / (d * d),
                plane * (n1 * d - 4.0 * r * r1 * n) / (d * d * d),
            ];
            // l = cubic(w): w = u, or w = (phi - phi_i) / h_phi (radial law phi), by the chain
            // rule up to the third derivative.
            let w = if seg.l_in_theta != 0 {
                [u, 1.0, 0.0, 0.0]
            } else {
                [
                    dphi / seg.h_phi,
                    phi[1] / seg.h_phi,
                    phi[2] / seg.h_phi,
                    phi[3] / seg.h_phi,
                ]
            };
            let x = w[0];
            let (l0, l1, l2, l3) = (
                e0 + x * (e1 + x * (e2 + x * e3)),
                e1 + x * (2.0 * e2 + 3.0 * e3 * x),
                2.0 * e2 + 6.0 * e3 * x,
                6.0 * e3,
            );
            let l = [
                l0,
                l1 * w[1],
                l2 * w[1] * w[1] + l1 * w[2],
                l3 * w[1] * w[1] * w[1] + 3.0 * l2 * w[1] * w[2] + l1 * w[3],
            ];
            for k in 0..4 {
                peak.phi[k] = peak.phi[k].max(phi[k].abs());
                peak.l[k] = peak.l[k].max(l[k].abs());
            }
        }
    }
    peak
}

/// Where to look on a segment: 33 uniform points of u, and where R crosses 0 or turns (roots of
/// R and R' in [0, 1]), since phi's u-derivatives peak sharply there (a spike of width about
/// L / |R'| that a uniform grid can miss).
fn probe_points(c: [f64; 4]) -> Vec<f64> {
    let r = |u: f64| c[0] + u * (c[1] + u * (c[2] + u * c[3]));
    let mut points: Vec<f64> = (0..=32).map(|i| i as f64 / 32.0).collect();
    for i in 0..32 {
        let (mut a, mut b) = (i as f64 / 32.0, (i + 1) as f64 / 32.0);
        if r(a) * r(b) < 0.0 {
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if r(a) * r(m) <= 0.0 {
                    b = m;
                } else {
                    a = m;
                }
            }
            points.push(0.5 * (a + b));
        }
    }
    // R' = c1 + 2 c2 u + 3 c3 u^2 = 0.
    let (qa, qb, qc) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let disc = qb * qb - 4.0 * qa * qc;
    if qa != 0.0 && disc >= 0.0 {
        for sign in [-1.0, 1.0] {
            points.push((-qb + sign * disc.sqrt()) / (2.0 * qa));
        }
    } else if qa == 0.0 && qb != 0.0 {
        points.push(-qc / qb);
    }
    points.retain(|u| (0.0..=1.0).contains(u));
    points
}

/// The factor (>= 1) by which the GPU's stated tolerances widen for set `set`: 1 unless phi or
/// l change so fast in u that a few f32 ulps of the local coordinate cost more than a target
/// (docs/model.md §10). An error `du` moves the k-th u-derivative of phi or l by about the
/// (k+1)-th times `du`; with `du = 8 * 2^-24`, the factor is the worst, over phi and l, of
/// `du max|f_u| / (2e-6 max|f|)` (q), `du max|f_uu| / (1e-5 max|f_u|)` (v) and
/// `du max|f_uuu| / (1e-5 max|f_uu|)` (a and Q).
pub fn tolerance_factor(plan: &Plan, set: usize) -> f64 {
    let d = u_derivatives(plan, set);
    let du = 8.0 * f32::EPSILON as f64 / 2.0;
    let ratio = |num: f64, den: f64, tol: f64| {
        if den > 0.0 {
            du * num / (tol * den)
        } else {
            0.0
        }
    };
    [d.phi, d.l]
        .iter()
        .flat_map(|f| {
            [
                ratio(f[1], f[0].max(1e-3), 2e-6),
                ratio(f[2], f[1], 1e-5),
                ratio(f[3], f[2], 1e-5),
            ]
        })
        .fold(1.0, f64::max)
}

/// How much the terms of a set's outputs cancel, over its samples: for the acceleration and each
/// generalized force, `max (sum of |terms|) / max |output|` (>= 1). An f32 evaluation errs in
/// proportion to the terms, so the tolerances of `a` and `Q` (and of the summary fields built
/// on them) scale by these ratios where a large term is cancelled by another (a fast axial
/// acceleration against the centripetal pull).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cancellation {
    /// For |a|.
    pub accel: f64,
    /// For Q1, Q2, Q3.
    pub force: [f64; 3],
}

/// [`Cancellation`] from a set's (reference) samples.
pub fn cancellation(arm: &Arm, rows: &[Sample]) -> Cancellation {
    let (mut a_terms, mut a_peak) = (0.0f64, 0.0f64);
    let (mut q_terms, mut q_peak) = ([0.0f64; 3], [0.0f64; 3]);
    for r in rows {
        let [_, phi, l] = r.q;
        let [td, pd, ld] = r.qd;
        let [tdd, pdd, ldd] = r.qdd;
        let (s, c) = phi.sin_cos();
        // docs/model.md §6: a in (e_r, e_phi, e_theta), term by term.
        let radial = ldd.abs() + (l * pd * pd).abs() + (l * td * td * s * s).abs();
        let polar = (l * pdd).abs() + (2.0 * ld * pd).abs() + (l * td * td * s * c).abs();
        let azimuthal =
            (l * tdd * s).abs() + (2.0 * ld * td * s).abs() + (2.0 * l * td * pd * c).abs();
        a_terms = a_terms.max((radial * radial + polar * polar + azimuthal * azimuthal).sqrt());
        a_peak = a_peak.max((r.a[0] * r.a[0] + r.a[1] * r.a[1] + r.a[2] * r.a[2]).sqrt());
        let terms = arm.force_term_magnitudes(r.q, r.qd, r.qdd);
        for i in 0..3 {
            q_terms[i] = q_terms[i].max(terms[i]);
            q_peak[i] = q_peak[i].max(r.force[i].abs());
        }
    }
    let ratio = |t: f64, p: f64| if p > 0.0 { (t / p).max(1.0) } else { 1.0 };
    Cancellation {
        accel: ratio(a_terms, a_peak),
        force: std::array::from_fn(|i| ratio(q_terms[i], q_peak[i])),
    }
}

/// The GPU's stated accuracy on a dense column ([`crate::contract::SAMPLE_COLUMNS`] index):
/// the largest error relative to that column's largest magnitude in the set (docs/model.md
/// §10), before the set's [`tolerance_factor`] and [`cancellation`] widen it.
pub fn sample_tolerance(column: usize) -> f64 {
    use crate::contract::dense;
    match column {
        c if c < dense::QD => 2e-6,                         // t, q
        c if (dense::P..dense::V).contains(&c) => 2e-6,     // tip position
        c if (dense::QDD..dense::P).contains(&c) => 1e-4,   // joint accelerations
        c if (dense::J..dense::FORCE).contains(&c) => 1e-4, // jerk
        _ => 1e-5, // rates, tip velocity and acceleration, Q
    }
}

/// The GPU's stated accuracy on a summary field (a name of [`crate::Summary::fields`]),
/// relative to the reference's value (for l_min and l_max: to the larger of their
/// magnitudes), before the set's factors widen it. Peak power and energy sum the three
/// products of `Q . q_d`, which can cancel (gravity's work against the motors'): 5e-5.
pub fn summary_tolerance(field: &str) -> f64 {
    match field {
        "duration" => 1e-6,
        "l_min" | "l_max" => 2e-6,
        "peak_jerk" | "peak_theta_dd" | "peak_phi_dd" | "peak_l_dd" => 1e-4,
        // The worst of the limited peaks over its limit: the widest of their tolerances.
        "limit_ratio" => 1e-4,
        "peak_power" | "energy" => 5e-5,
        // Relative to the larger of the value and its root (times the unit: l for the reach),
        // since an error of the excess enters a mean of its squares once.
        "reach_excess" | "phi_excess" | "limit_excess" => 1e-4,
        _ => 1e-5,
    }
}

/// The cancellation ratio that widens a summary field's tolerance (1 for fields not built on
/// a or Q).
pub fn summary_cancellation(field: &str, c: &Cancellation) -> f64 {
    let q = |i: usize| c.force[i];
    match field {
        "peak_accel" => c.accel,
        "limit_ratio" => q(0).max(q(1)).max(q(2)),
        "peak_q1" | "rms_q1" => q(0),
        "peak_q2" | "rms_q2" => q(1),
        "peak_q3" | "rms_q3" => q(2),
        "peak_power" | "energy" => q(0).max(q(1)).max(q(2)),
        _ => 1.0,
    }
}

/// Sets whose l overshoots its via-points far (an overshooting rule extrapolating l(phi)
/// beyond its knot interval, docs/model.md §4) are ill-conditioned in f32: l(w) is evaluated
/// far from w in [0, 1], where the cubic's slope multiplies the rounding of w, and forces of
/// thousands of N m come from cancelling terms of J ~ l^2. A set whose l leaves its
/// via-points' range by more than a quarter of the slider's stroke l2 has its bound widened
/// by this factor.
pub const RUNAWAY_FACTOR: f64 = 10.0;

/// Whether set `set`, whose l spans `l_min..l_max`, overshoots its via-points' l range by
/// more than a quarter of the stroke (see [`RUNAWAY_FACTOR`]).
pub fn runaway(plan: &Plan, set: usize, l_min: f64, l_max: f64, arm: &Arm) -> bool {
    let h = plan.header(set);
    let margin = 0.25 * arm.l2;
    l_min < h.l_via_min - margin || l_max > h.l_via_max + margin
}

/// Upper bounds of a set's [`Cancellation`] from its summary alone: the peaks of the terms of
/// a and Q bounded by the products of their factors' peaks (`Arm::force_term_bounds`), over
/// the peaks of a and Q. Never below the ratios the samples give, at the cost of the f64
/// samples that [`cancellation`] needs.
pub fn cancellation_bound(arm: &Arm, s: &Summary) -> Cancellation {
    let [td, pd, ld] = s.peak_rate;
    let [tdd, pdd, ldd] = s.peak_joint_accel;
    let l = s.l_min.abs().max(s.l_max.abs());
    // docs/model.md §6: the terms of a in (e_r, e_phi, e_theta), each at its factors' peaks.
    let radial = ldd + l * pd * pd + l * td * td;
    let polar = l * pdd + 2.0 * ld * pd + 0.5 * l * td * td;
    let azimuthal = l * tdd + 2.0 * ld * td + 2.0 * l * td * pd;
    let a_terms = (radial * radial + polar * polar + azimuthal * azimuthal).sqrt();
    let q_terms = arm.force_term_bounds((s.l_min, s.l_max), s.peak_rate, s.peak_joint_accel);
    let ratio = |t: f64, p: f64| if p > 0.0 { (t / p).max(1.0) } else { 1.0 };
    Cancellation {
        accel: ratio(a_terms, s.peak_accel),
        force: std::array::from_fn(|i| ratio(q_terms[i], s.peak_force[i])),
    }
}

/// The relative error bound of an f32 GPU summary row of set `set` (its `error_bound`
/// column): the widest, over the row's float fields, of the field's stated tolerance
/// ([`summary_tolerance`]) times the set's [`tolerance_factor`], its [`cancellation_bound`]
/// for the field, and [`RUNAWAY_FACTOR`] for a set whose l runs away. Each field of the row,
/// and each dense output of the set relative to its largest magnitude, is within it of the
/// f64 reference (docs/model.md §10). NaN for an invalid row.
pub fn row_bound(plan: &Plan, set: usize, arm: &Arm, s: &Summary) -> f64 {
    if s.status != crate::output::Status::Ok {
        return f64::NAN;
    }
    let c = cancellation_bound(arm, s);
    let widest = s
        .fields()
        .iter()
        .filter(|(name, v)| matches!(v, Value::Real(_)) && *name != "error_bound")
        .map(|(name, _)| summary_tolerance(name) * summary_cancellation(name, &c))
        .fold(0.0, f64::max);
    let runaway = if runaway(plan, set, s.l_min, s.l_max, arm) {
        RUNAWAY_FACTOR
    } else {
        1.0
    };
    widest * tolerance_factor(plan, set) * runaway
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::Generator;
    use crate::{RadialLaw, Rules, TangentRule, TimeLaw};

    /// The bound from a summary's peaks is never below the cancellation its own samples show
    /// (each term at each sample is at most the product of its factors' peaks), on random
    /// sets of several rules and both laws, open and closed, and an arm with a payload.
    #[test]
    fn the_summary_s_cancellation_bound_covers_the_samples() {
        let arms = [
            Arm::default(),
            Arm {
                payload: 2.5,
                ..Arm::default()
            },
        ];
        let rules = [
            Rules::default(),
            Rules::both(TangentRule::NotAKnot),
            Rules::both(TangentRule::CatmullRom),
        ];
        let (mut tighter, mut sets) = (0, 0);
        for (k, arm) in arms.iter().enumerate() {
            for i in 0..60u64 {
                let gen = Generator {
                    closed: i % 3 == 0,
                    ..Generator::new(11 + k as u64, 3 + (i as usize % 7), arm)
                };
                let via = gen.set(i).unwrap();
                // A C2 rule (not-a-knot) needs l over theta.
                let law = if i % 2 == 0 && i % 3 != 1 {
                    RadialLaw::Phi
                } else {
                    RadialLaw::Theta
                };
                let time = if i % 4 == 0 {
                    TimeLaw::RestToRest { duration: 3.0 }
                } else {
                    TimeLaw::ConstantRate { omega: 1.3 }
                };
                let plan = Plan::single(&via, &rules[i as usize % 3], law, time).unwrap();
                let rows = crate::eval::samples(&plan, 0, arm, 400).unwrap();
                let summary = crate::eval::summary(&plan, 0, arm, 400);
                let (from_samples, bound) =
                    (cancellation(arm, &rows), cancellation_bound(arm, &summary));
                let ok = |b: f64, s: f64| b >= s * (1.0 - 1e-12);
                assert!(
                    ok(bound.accel, from_samples.accel),
                    "set {i}: {bound:?} < {from_samples:?}"
                );
                for q in 0..3 {
                    assert!(
                        ok(bound.force[q], from_samples.force[q]),
                        "set {i}: {bound:?} < {from_samples:?}"
                    );
                }
                tighter += usize::from(bound.accel < 4.0 * from_samples.accel);
                sets += 1;
            }
        }
        // Not uselessly loose: on most sets within 4x of what the samples show for |a|.
        assert!(tighter * 2 > sets, "{tighter} of {sets}");
    }
}

//! The reverse pass of the gradients (docs/model.md §13): a figure's adjoint with respect to the
//! segments' coefficients and the time law, taken back through the CPU stage (Hermite
//! coefficients, the degenerate fallback, the tangent rules, the secants, the gnomonic radii)
//! to the via-points. O(n) for every rule: the C2 rules take one adjoint solve
//! (`tangent::tangents_vjp`).

use super::samples::{Adjoint, COEFFICIENT_DIRS};
use crate::error::{GnomonError, Interpolant, Result};
use crate::hermite::hermite_coefficients;
use crate::plan::{Interpolants, Plan, RadialLaw, SetInput, DEGENERATE_PHI};
use crate::real::{derivatives, Dual};
use crate::tangent::{tangents, tangents_vjp, Secants, TangentRule};
use crate::time::TimeLaw;

/// What one set was planned from, recomputed once for all its fields.
pub(super) struct Chain {
    pub input: SetInput,
    plane: f64,
    /// Whether L is the set's own `max l_i` (so that dL/dp exists).
    plane_is_max_l: bool,
    interp: Interpolants,
    polar: Secants,
    radial: Secants,
    /// Per segment: l is a function of theta (radial law theta, or degenerate in phi).
    l_in_theta: Vec<bool>,
    /// Via-times: `theta_i - theta_0`, the secants of `(t_i, theta_i - theta_0)` and their
    /// PCHIP slopes.
    pub via_times: Option<(Vec<f64>, Secants, Vec<f64>)>,
    /// Per segment, the Jacobians of its Hermite coefficients ([`segment_jacobians`]), the
    /// same for every field: R(u)'s in `(h, R_i, R_{i+1}, m_i, m_{i+1})`, l's in its own
    /// inputs (5 or, degenerate, 10).
    polar_jac: Vec<PolarJacobian>,
    radial_jac: Vec<RadialJacobian>,
    /// `tan(phi_k)`, for `R_k = L tan(phi_k)`.
    tan_phi: Vec<f64>,
}

/// A segment's four R(u) coefficients' gradients in `(h, R_i, R_{i+1}, m_i, m_{i+1})`.
type PolarJacobian = [[f64; 5]; 4];
/// Its four l coefficients' gradients in their inputs (the first 5, or all 10 on a degenerate
/// segment).
type RadialJacobian = [[f64; 10]; 4];

/// [`Chain`]'s per-segment Jacobians of the Hermite coefficients, computed once a set.
fn segment_jacobians(
    via: &crate::via::ViaPoints,
    interp: &Interpolants,
    law: RadialLaw,
    l_in_theta: &[bool],
    plane: f64,
) -> (Vec<PolarJacobian>, Vec<RadialJacobian>) {
    let (theta, phi, l) = (via.theta(), via.phi(), via.l());
    let (r, mr, ml) = (
        &interp.radii,
        &interp.polar_tangents,
        &interp.radial_tangents,
    );
    let hermite = |[h, y0, y1, m0, m1]: [Dual<5>; 5]| hermite_coefficients(h, y0, y1, m0, m1);
    // Five inputs in the first five columns of ten.
    let widen = |j: [[f64; 5]; 4]| {
        let mut out = [[0.0; 10]; 4];
        for (o, row) in out.iter_mut().zip(j) {
            o[..5].copy_from_slice(&row);
        }
        out
    };
    let mut polar = Vec::with_capacity(l_in_theta.len());
    let mut radial = Vec::with_capacity(l_in_theta.len());
    for (i, &degenerate) in l_in_theta.iter().enumerate() {
        let h = theta[i + 1] - theta[i];
        polar.push(jacobian([h, r[i], r[i + 1], mr[i], mr[i + 1]], hermite));
        radial.push(match (law, degenerate) {
            (RadialLaw::Theta, _) => {
                widen(jacobian([h, l[i], l[i + 1], ml[i], ml[i + 1]], hermite))
            }
            (RadialLaw::Phi, true) => {
                // Degenerate: l over theta with slopes dl/dphi * dphi/dtheta,
                // dphi/dtheta = L m_k / (L^2 + R_k^2) (docs/model.md §4).
                let x = [
                    h,
                    l[i],
                    l[i + 1],
                    ml[i],
                    ml[i + 1],
                    mr[i],
                    mr[i + 1],
                    r[i],
                    r[i + 1],
                    plane,
                ];
                jacobian(x, |[h, y0, y1, s0, s1, m0, m1, r0, r1, pl]| {
                    let rate = |m: Dual<10>, r: Dual<10>| pl * m / (pl * pl + r * r);
                    hermite_coefficients(h, y0, y1, s0 * rate(m0, r0), s1 * rate(m1, r1))
                })
            }
            (RadialLaw::Phi, false) => {
                let h_phi = phi[i + 1] - phi[i];
                widen(jacobian([h_phi, l[i], l[i + 1], ml[i], ml[i + 1]], hermite))
            }
        });
    }
    (polar, radial)
}

/// One field's derivative with respect to the set's parameters.
pub(super) struct ParameterGradient {
    /// Rows `(theta_i, phi_i, l_i)`.
    pub via: Vec<[f64; 3]>,
    /// The time law's parameters: `[d/d omega]`, `[d/d T]` or `[d/d t_i]`.
    pub time: Vec<f64>,
    /// Through the plane L alone (0 to rounding: the trajectory does not depend on L).
    pub plane: f64,
}

/// The Jacobian of `f(x)` (four coefficients) at `x`, row c the gradient of coefficient c.
fn jacobian<const N: usize>(
    x: [f64; N],
    f: impl Fn([Dual<N>; N]) -> [Dual<N>; 4],
) -> [[f64; N]; 4] {
    let duals: [Dual<N>; N] = std::array::from_fn(|k| crate::real::seed(x[k], k));
    f(duals).map(|c| derivatives(&c))
}

impl Chain {
    pub(super) fn new(plan: &Plan, set: usize) -> Result<Self> {
        let Some(input) = plan.input(set) else {
            return Err(no_gradient(
                plan.label(set),
                &TimeLaw::default(),
                "the plan was made without its inputs (Plan::without_inputs): plan it again to \
                 differentiate",
            ));
        };
        let header = &plan.headers[set];
        let via = &input.via;
        let plane = header.plane;
        let interp = Interpolants::with_plane(via, &input.rules, input.law, plane)?;
        let polar = Secants::new(via.theta(), &interp.radii, 0.0);
        let radial = match input.law {
            RadialLaw::Phi => Secants::new(via.phi(), via.l(), DEGENERATE_PHI),
            RadialLaw::Theta => Secants::new(via.theta(), via.l(), 0.0),
        };
        let via_times = match (input.time, via.times()) {
            (TimeLaw::ViaTimes, Some(times)) => {
                let offsets: Vec<f64> = via.theta().iter().map(|t| t - via.theta()[0]).collect();
                let secants = Secants::new(times, &offsets, 0.0);
                let slopes = tangents(&TangentRule::Pchip, &secants, false, Interpolant::Polar)?;
                Some((offsets, secants, slopes))
            }
            _ => None,
        };
        let l_in_theta: Vec<bool> = plan
            .segments_of(set)
            .iter()
            .map(|s| s.l_in_theta != 0)
            .collect();
        let (polar_jac, radial_jac) =
            segment_jacobians(via, &interp, input.law, &l_in_theta, plane);
        Ok(Chain {
            plane_is_max_l: plane == via.plane_distance(),
            tan_phi: via.phi().iter().map(|p| p.tan()).collect(),
            polar_jac,
            radial_jac,
            l_in_theta,
            input,
            plane,
            interp,
            polar,
            radial,
            via_times,
        })
    }

    /// The via-point (and time-law) gradient of a figure with adjoint `adj`; `direct_l` adds
    /// `d/dl_j` of a figure that is a via-point's l itself (an l extreme attained there).
    pub(super) fn gradient(&self, adj: &Adjoint, direct_l: Option<usize>) -> ParameterGradient {
        let via = &self.input.via;
        let n = via.len();
        let l = via.l();
        let (mr, ml) = (&self.interp.polar_tangents, &self.interp.radial_tangents);
        let big_l = self.plane;
        // One allocation for the eight adjoints of length n (a set's gradients are many small
        // passes: separate vectors were a tenth of the time in malloc, perf).
        let mut scratch = vec![0.0; 8 * n];
        let mut rest = &mut scratch[..];
        let mut part = || {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
            rest = tail;
            head
        };
        let (tb, pb, lb) = (part(), part(), part());
        let (rb, mrb, mlb) = (part(), part(), part());
        let (offset_bar, slope_bar) = (part(), part());
        let mut plane_bar = 0.0;
        let mut time = Vec::new();
        let mut times_bar = if self.via_times.is_some() {
            vec![0.0; n]
        } else {
            Vec::new()
        };
        for (i, a) in adj.segments.iter().enumerate() {
            tb[i] += a[0];
            let mut hb = a[1];
            // R(u): Hermite in (h, R_i, R_{i+1}, m_i, m_{i+1}).
            for (c, g) in self.polar_jac[i].iter().enumerate() {
                let w = a[2 + c];
                hb += w * g[0];
                rb[i] += w * g[1];
                rb[i + 1] += w * g[2];
                mrb[i] += w * g[3];
                mrb[i + 1] += w * g[4];
            }
            pb[i] += a[6];
            pb[i + 1] += a[7];
            pb[i] -= a[7];
            let wl = [a[8], a[9], a[10], a[11]];
            let jl = &self.radial_jac[i];
            match (self.input.law, self.l_in_theta[i]) {
                (RadialLaw::Theta, _) => {
                    for (c, g) in jl.iter().enumerate() {
                        hb += wl[c] * g[0];
                        lb[i] += wl[c] * g[1];
                        lb[i + 1] += wl[c] * g[2];
                        mlb[i] += wl[c] * g[3];
                        mlb[i + 1] += wl[c] * g[4];
                    }
                }
                (RadialLaw::Phi, true) => {
                    for (c, g) in jl.iter().enumerate() {
                        let w = wl[c];
                        hb += w * g[0];
                        lb[i] += w * g[1];
                        lb[i + 1] += w * g[2];
                        mlb[i] += w * g[3];
                        mlb[i + 1] += w * g[4];
                        mrb[i] += w * g[5];
                        mrb[i + 1] += w * g[6];
                        rb[i] += w * g[7];
                        rb[i + 1] += w * g[8];
                        plane_bar += w * g[9];
                    }
                }
                (RadialLaw::Phi, false) => {
                    for (c, g) in jl.iter().enumerate() {
                        let w = wl[c];
                        pb[i + 1] += w * g[0];
                        pb[i] -= w * g[0];
                        lb[i] += w * g[1];
                        lb[i + 1] += w * g[2];
                        mlb[i] += w * g[3];
                        mlb[i + 1] += w * g[4];
                    }
                }
            }
            plane_bar += a[12];
            tb[i + 1] += hb;
            tb[i] -= hb;
            if self.via_times.is_some() {
                let p = &a[COEFFICIENT_DIRS..];
                times_bar[i] += p[0];
                times_bar[i + 1] += p[1];
                offset_bar[i] += p[2];
                offset_bar[i + 1] += p[3];
                slope_bar[i] += p[4];
                slope_bar[i + 1] += p[5];
            }
        }
        let closed = self.interp.closed;
        // The tangent rules and the secants they read.
        let (h_bar, d_bar) = tangents_vjp(&self.input.rules.polar, &self.polar, closed, mr, mrb);
        self.polar.vjp(0.0, &h_bar, &d_bar, tb, rb);
        let (h_bar, d_bar) = tangents_vjp(&self.input.rules.radial, &self.radial, closed, ml, mlb);
        match self.input.law {
            RadialLaw::Phi => self.radial.vjp(DEGENERATE_PHI, &h_bar, &d_bar, pb, lb),
            RadialLaw::Theta => self.radial.vjp(0.0, &h_bar, &d_bar, tb, lb),
        }
        // R_k = L tan(phi_k).
        for k in 0..n {
            let t = self.tan_phi[k];
            pb[k] += rb[k] * big_l * (1.0 + t * t);
            plane_bar += rb[k] * t;
        }
        // The set-wide directions.
        let g = &adj.global;
        match &self.via_times {
            None => {
                tb[0] += g[0];
                tb[n - 1] += g[1];
                time.push(g[2]);
            }
            Some((_, secants, slopes)) => {
                tb[0] += g[0];
                times_bar[n - 1] += g[1];
                let (h_bar, d_bar) =
                    tangents_vjp(&TangentRule::Pchip, secants, false, slopes, slope_bar);
                secants.vjp(0.0, &h_bar, &d_bar, &mut times_bar, offset_bar);
                // offset_i = theta_i - theta_0.
                for k in 0..n {
                    tb[k] += offset_bar[k];
                    tb[0] -= offset_bar[k];
                }
                time = times_bar;
            }
        }
        // L = max l_i: its first maximum carries dL (which sums to 0 to rounding).
        if self.plane_is_max_l {
            let top = (0..n).find(|&k| l[k] == big_l).unwrap_or(0);
            lb[top] += plane_bar;
        }
        if let Some(j) = direct_l {
            lb[j] += 1.0;
        }
        let mut rows: Vec<[f64; 3]> = (0..n).map(|k| [tb[k], pb[k], lb[k]]).collect();
        if closed {
            // Via-points 0 and n-1 are one point: moving it moves both (docs/model.md §13).
            let last = rows[n - 1];
            for c in 0..3 {
                rows[0][c] += last[c];
            }
            rows[n - 1] = [0.0; 3];
        }
        ParameterGradient {
            via: rows,
            time,
            plane: plane_bar,
        }
    }
}

/// Whether a set's time law has dense Jacobians, and why not if it has none.
pub(super) fn jacobian_refusal(time: &TimeLaw) -> Option<&'static str> {
    match time {
        TimeLaw::TimeOptimal(_) => Some(
            "dense Jacobians of a time-optimal set (its samples move with the whole profile) \
             are not implemented; its duration has gradients, or plan with a formula law or \
             via-times",
        ),
        _ => None,
    }
}

/// `GnomonError` for a set whose law has no gradients.
pub(super) fn no_gradient(set: usize, time: &TimeLaw, why: &'static str) -> GnomonError {
    GnomonError::Input(crate::error::InputError::NoGradient {
        set,
        law: time.name(),
        why,
    })
}

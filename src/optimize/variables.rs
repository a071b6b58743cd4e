//! What moves in one set's optimisation and the convex set it moves in: the map between the
//! solver's vector `x` and the via-points, its transpose for the gradient, and the constraint
//! set PANOC projects onto.
//!
//! `x = [theta part, free phi, free l]`. The theta part is the gaps between consecutive
//! via-points less the least gap (each >= 0), preceded by theta_0 where the ends move; with the
//! span fixed (the ends fixed, or a closed loop) the gaps keep their sum, a simplex.

use super::{Bounds, Freedom};
use crate::arm::Arm;
use crate::error::Result;
use crate::via::{ViaPoints, PHI_MAX};
use optimization_engine::constraints::{CartesianProduct, NoConstraints, Rectangle, Simplex};
use rand::Rng;

/// One set's variables.
#[derive(Clone, Debug)]
pub struct Variables {
    theta: Vec<f64>,
    phi: Vec<f64>,
    l: Vec<f64>,
    closed: bool,
    min_gap: f64,
    /// How theta moves: not at all, or by its gaps (with theta_0 too where the ends move).
    theta_mode: ThetaMode,
    /// Via-points whose phi (l) moves, and their boxes.
    phi_free: Vec<usize>,
    l_free: Vec<usize>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The gaps' lower bounds (0: each gap's excess over the least gap) where theta is free.
    gap_lower: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum ThetaMode {
    Fixed,
    /// The gaps, their sum `alpha` (less the least gaps) kept.
    Simplex {
        alpha: f64,
        theta0_free: bool,
    },
    /// The gaps, each >= the least gap, and theta_0 (an open set whose ends move).
    Free,
}

impl Variables {
    /// The variables of `via` for `arm` (the reach bounds l): an error message where the set
    /// cannot start (a gap below the least one, an l outside the reach).
    pub fn new(
        via: &ViaPoints,
        arm: &Arm,
        freedom: Freedom,
        bounds: Bounds,
    ) -> std::result::Result<Self, String> {
        let n = via.len();
        let closed = via.is_closed();
        let (theta, phi, l) = (via.theta().to_vec(), via.phi().to_vec(), via.l().to_vec());
        let gaps = n - 1;
        let span = theta[n - 1] - theta[0];
        let min_gap = bounds.min_gap;
        if !(min_gap.is_finite() && min_gap >= 0.0) {
            return Err(format!("the least gap {min_gap} must be finite and >= 0"));
        }
        let theta_mode = if !freedom.theta || n < 3 && !freedom.ends {
            ThetaMode::Fixed
        } else if let Some((i, g)) = theta
            .windows(2)
            .map(|w| w[1] - w[0])
            .enumerate()
            .find(|&(_, g)| g < min_gap)
        {
            return Err(format!(
                "the theta gap after via-point {i} is {g} rad, below the least gap {min_gap}"
            ));
        } else if !freedom.ends || closed {
            ThetaMode::Simplex {
                alpha: span - gaps as f64 * min_gap,
                theta0_free: freedom.ends,
            }
        } else {
            ThetaMode::Free
        };
        // Which via-points' phi and l move: the interior, or all (a closed set's last is its
        // first).
        let movable: Vec<usize> = match (freedom.ends, closed) {
            (false, _) => (1..n - 1).collect(),
            (true, false) => (0..n).collect(),
            (true, true) => (0..n - 1).collect(),
        };
        let (lo_reach, hi_reach) = arm.reach();
        for &i in &movable {
            if freedom.l && !(lo_reach..=hi_reach).contains(&l[i]) {
                return Err(format!(
                    "via-point {i}: l = {} m is outside the reach [{lo_reach}, {hi_reach}]",
                    l[i]
                ));
            }
        }
        let phi_free = if freedom.phi { movable.clone() } else { vec![] };
        let l_free = if freedom.l { movable } else { vec![] };
        let mut v = Variables {
            theta,
            phi,
            l,
            closed,
            min_gap,
            theta_mode,
            phi_free,
            l_free,
            lower: vec![],
            upper: vec![],
            gap_lower: vec![0.0; gaps],
        };
        let step = |s: Option<f64>| s.unwrap_or(f64::INFINITY);
        let range = |r: Option<(f64, f64)>| r.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let (phi_lo, phi_hi) = range(bounds.phi_range);
        let (l_lo, l_hi) = range(bounds.l_range);
        for (name, (lo, hi)) in [("phi", (phi_lo, phi_hi)), ("l", (l_lo, l_hi))] {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(format!("the {name} range [{lo}, {hi}] is empty"));
            }
        }
        for &i in &v.phi_free {
            let s = step(bounds.phi_step);
            v.lower.push((v.phi[i] - s).max(0.0).max(phi_lo));
            v.upper.push((v.phi[i] + s).min(PHI_MAX).min(phi_hi));
        }
        for &i in &v.l_free {
            let s = step(bounds.l_step);
            v.lower.push((v.l[i] - s).max(lo_reach).max(l_lo));
            v.upper.push((v.l[i] + s).min(hi_reach).min(l_hi));
        }
        // A start outside a non-empty box is moved into it by PANOC's first projected step.
        if let Some(k) = (0..v.lower.len()).find(|&k| v.lower[k] > v.upper[k]) {
            return Err(format!(
                "variable {k}'s bounds [{}, {}] are empty (a range that excludes the start by more \
                 than its step)",
                v.lower[k], v.upper[k]
            ));
        }
        Ok(v)
    }

    /// Length of the theta part of `x`.
    fn theta_len(&self) -> usize {
        let gaps = self.theta.len() - 1;
        match self.theta_mode {
            ThetaMode::Fixed => 0,
            ThetaMode::Simplex { theta0_free, .. } => gaps + usize::from(theta0_free),
            ThetaMode::Free => gaps + 1,
        }
    }

    fn theta0_free(&self) -> bool {
        matches!(
            self.theta_mode,
            ThetaMode::Free
                | ThetaMode::Simplex {
                    theta0_free: true,
                    ..
                }
        )
    }

    /// The number of variables.
    pub fn len(&self) -> usize {
        self.theta_len() + self.phi_free.len() + self.l_free.len()
    }

    /// Whether nothing moves.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `x` of the set as given.
    pub fn start(&self) -> Vec<f64> {
        let mut x = Vec::with_capacity(self.len());
        if self.theta_len() > 0 {
            if self.theta0_free() {
                x.push(self.theta[0]);
            }
            x.extend(self.theta.windows(2).map(|w| w[1] - w[0] - self.min_gap));
        }
        x.extend(self.phi_free.iter().map(|&i| self.phi[i]));
        x.extend(self.l_free.iter().map(|&i| self.l[i]));
        x
    }

    /// The via-points at `x`.
    pub fn via(&self, x: &[f64]) -> Result<ViaPoints> {
        let n = self.theta.len();
        let mut theta = self.theta.clone();
        let (mut phi, mut l) = (self.phi.clone(), self.l.clone());
        let t = self.theta_len();
        if t > 0 {
            let first = usize::from(self.theta0_free());
            if first == 1 {
                theta[0] = x[0];
            }
            for j in 0..n - 1 {
                theta[j + 1] = theta[j] + self.min_gap + x[first + j];
            }
            // With the span kept, the last theta is the first's plus the span exactly (the
            // gaps' sum is the span to rounding).
            if matches!(self.theta_mode, ThetaMode::Simplex { .. }) {
                theta[n - 1] = theta[0] + (self.theta[n - 1] - self.theta[0]);
            }
        }
        for (k, &i) in self.phi_free.iter().enumerate() {
            phi[i] = x[t + k];
        }
        let t = t + self.phi_free.len();
        for (k, &i) in self.l_free.iter().enumerate() {
            l[i] = x[t + k];
        }
        if self.closed {
            phi[n - 1] = phi[0];
            l[n - 1] = l[0];
        }
        ViaPoints::new(theta, phi, l)
    }

    /// `dJ/dx` from `dJ/d(theta_i, phi_i, l_i)` (rows as `grad` reports them: a closed set's
    /// shared via-point on row 0).
    pub fn gradient(&self, rows: &[[f64; 3]]) -> Vec<f64> {
        let n = self.theta.len();
        let mut g = Vec::with_capacity(self.len());
        if self.theta_len() > 0 {
            if self.theta0_free() {
                g.push(rows.iter().map(|r| r[0]).sum());
            }
            // Gap j moves theta_{j+1}.. (the last too only where the span moves).
            let moved_last = self.theta_mode == ThetaMode::Free;
            let top = if moved_last { n } else { n - 1 };
            let mut tail = 0.0;
            let mut gaps = vec![0.0; n - 1];
            for j in (0..n - 1).rev() {
                if j + 1 < top {
                    tail += rows[j + 1][0];
                }
                gaps[j] = tail;
            }
            if let ThetaMode::Simplex { .. } = self.theta_mode {
                // The gaps keep their sum: only the part of the gradient along the simplex's
                // plane is defined.
                let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
                gaps.iter_mut().for_each(|x| *x -= mean);
            }
            g.extend(gaps);
        }
        g.extend(self.phi_free.iter().map(|&i| rows[i][1]));
        g.extend(self.l_free.iter().map(|&i| rows[i][2]));
        g
    }

    /// The convex set `x` stays in.
    pub fn constraints(&self) -> CartesianProduct<'_> {
        let mut c = CartesianProduct::new();
        let mut end = 0;
        let gaps = self.theta.len() - 1;
        match self.theta_mode {
            ThetaMode::Fixed => {}
            ThetaMode::Simplex { alpha, theta0_free } => {
                if theta0_free {
                    end += 1;
                    c = c.add_constraint(end, NoConstraints::new());
                }
                end += gaps;
                c = c.add_constraint(end, Simplex::new(alpha));
            }
            ThetaMode::Free => {
                end += 1;
                c = c.add_constraint(end, NoConstraints::new());
                end += gaps;
                c = c.add_constraint(end, Rectangle::new(Some(&self.gap_lower), None));
            }
        }
        if !self.lower.is_empty() {
            end += self.lower.len();
            c = c.add_constraint(end, Rectangle::new(Some(&self.lower), Some(&self.upper)));
        }
        c
    }

    /// A perturbed start: phi and l uniform in their boxes (within 0.1 rad and 0.05 m of the
    /// start where no step bounds them), each gap scaled by a factor in [0.7, 1.3] (then put
    /// back on the simplex), theta_0 moved by up to 0.05 rad.
    pub fn perturb(&self, x: &mut [f64], rng: &mut impl Rng) {
        let t = self.theta_len();
        if t > 0 {
            let first = usize::from(self.theta0_free());
            if first == 1 {
                x[0] += rng.random_range(-0.05..=0.05);
            }
            for g in &mut x[first..t] {
                *g = ((*g + self.min_gap) * rng.random_range(0.7..=1.3) - self.min_gap).max(0.0);
            }
        }
        let box_of = |k: usize, x: f64, reach: f64| {
            let (lo, hi) = (self.lower[k], self.upper[k]);
            let (lo, hi) = (lo.max(x - reach), hi.min(x + reach));
            (lo, hi)
        };
        for k in 0..self.lower.len() {
            let reach = if k < self.phi_free.len() { 0.1 } else { 0.05 };
            let (lo, hi) = box_of(k, x[t + k], reach);
            if lo < hi {
                x[t + k] = rng.random_range(lo..=hi);
            }
        }
        use optimization_engine::constraints::Constraint;
        // Back on the simplex (a projection cannot fail for these finite values).
        let _ = self.constraints().project(x);
    }
}

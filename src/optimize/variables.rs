//! What moves in one set's optimisation and the convex set it moves in: the map between the
//! solver's vector `x` and the via-points, its transpose for the gradient, and the constraint
//! set PANOC projects onto.
//!
//! `x = [theta part, free phi, free l]`. The theta part is the gaps between consecutive
//! via-points less the least gap (each >= 0), in blocks: the gaps between two held thetas
//! (the fixed ends, a `--fix`ed via-point) keep their sum, a simplex; so do a closed loop's
//! gaps around its seam (its span is kept); the others are free (each >= 0). Where no theta is
//! held, theta_0 is a variable of its own and precedes the gaps; else the thetas are summed
//! from the first held one.

use super::{Bounds, Fix, Freedom};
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
    /// How theta moves (None: not at all).
    theta_part: Option<ThetaPart>,
    /// Via-points whose phi (l) moves, and their boxes.
    phi_free: Vec<usize>,
    l_free: Vec<usize>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Zeros, as many as gaps: the free gaps' lower bounds, a closed-up simplex's both bounds.
    zeros: Vec<f64>,
}

/// The theta part of `x`: theta_0 (where no theta is held), then the gaps in `order`, in
/// `blocks`.
#[derive(Clone, Debug, PartialEq)]
struct ThetaPart {
    theta0: bool,
    /// The first held theta, from which the others are summed.
    anchor: Option<usize>,
    /// Held thetas, restored exactly after summing.
    held: Vec<usize>,
    /// Gap indices as `x` holds them.
    order: Vec<usize>,
    /// Consecutive runs of `order`: their length, and their sum (less the least gaps) where
    /// it is kept (a simplex; `Some(0)`: the run cannot move), None where each gap is free.
    blocks: Vec<(usize, Option<f64>)>,
    /// A closed loop's span, kept: theta_{n-1} = theta_0 + span exactly.
    span: Option<f64>,
}

impl ThetaPart {
    /// The theta part of `theta` (closed or not) with `held` thetas (sorted, unique; a closed
    /// loop's 0 and n-1 together).
    fn new(theta: &[f64], closed: bool, held: Vec<usize>, min_gap: f64) -> Self {
        let n = theta.len();
        let gaps = n - 1;
        let excess = |a: usize, b: usize| theta[b] - theta[a] - (b - a) as f64 * min_gap;
        let span = closed.then(|| theta[n - 1] - theta[0]);
        let (mut order, mut blocks) = (vec![], vec![]);
        let Some((&first, &last)) = held.first().zip(held.last()) else {
            // No theta held: theta_0 moves; a closed loop's gaps keep the span.
            order.extend(0..gaps);
            blocks.push((gaps, closed.then(|| excess(0, n - 1))));
            return ThetaPart {
                theta0: true,
                anchor: None,
                held,
                order,
                blocks,
                span,
            };
        };
        for w in held.windows(2) {
            order.extend(w[0]..w[1]);
            blocks.push((w[1] - w[0], Some(excess(w[0], w[1]))));
        }
        // The gaps outside the held ones: around a closed loop's seam (their sum is what the
        // span leaves), or free at an open set's moving ends.
        let outside: Vec<usize> = (last..gaps).chain(0..first).collect();
        if !outside.is_empty() {
            let kept = closed.then(|| {
                theta[n - 1]
                    - theta[0]
                    - (theta[last] - theta[first])
                    - outside.len() as f64 * min_gap
            });
            blocks.push((outside.len(), kept));
            order.extend(outside);
        }
        ThetaPart {
            theta0: false,
            anchor: Some(first),
            held,
            order,
            blocks,
            span,
        }
    }

    fn len(&self) -> usize {
        usize::from(self.theta0) + self.order.len()
    }
}

impl Variables {
    /// The variables of `via` for `arm` (the reach bounds l): an error message where the set
    /// cannot start (a gap below the least one, an l outside the reach, a held via-point that
    /// is not there).
    pub fn new(
        via: &ViaPoints,
        arm: &Arm,
        freedom: &Freedom,
        bounds: Bounds,
    ) -> std::result::Result<Self, String> {
        let n = via.len();
        let closed = via.is_closed();
        let (theta, phi, l) = (via.theta().to_vec(), via.phi().to_vec(), via.l().to_vec());
        let gaps = n - 1;
        let min_gap = bounds.min_gap;
        if !(min_gap.is_finite() && min_gap >= 0.0) {
            return Err(format!("the least gap {min_gap} must be finite and >= 0"));
        }
        // A closed loop's last via-point is its first.
        let point = |k: usize| if closed && k == n - 1 { 0 } else { k };
        if let Some(f) = freedom.fixed.iter().find(|f| f.via_point >= n) {
            return Err(format!(
                "--fix names via-point {}, the set has {n} (0 to {})",
                f.via_point,
                n - 1
            ));
        }
        let held_coord = |c: usize| -> Vec<usize> {
            freedom
                .fixed
                .iter()
                .filter(|f: &&Fix| f.coords[c])
                .map(|f| point(f.via_point))
                .collect()
        };
        let theta_part = if !freedom.theta {
            None
        } else {
            let mut held = held_coord(0);
            if !freedom.ends {
                held.extend([0, n - 1]);
            }
            if closed && held.contains(&0) {
                held.push(n - 1);
            }
            held.sort_unstable();
            held.dedup();
            let part = ThetaPart::new(&theta, closed, held, min_gap);
            // Nothing moves where every gap lies between two held thetas next to each other.
            let moves = part.theta0
                || part
                    .blocks
                    .iter()
                    .any(|&(len, kept)| len > 1 || kept.is_none());
            if let Some((i, g)) = theta
                .windows(2)
                .map(|w| w[1] - w[0])
                .enumerate()
                .find(|&(_, g)| g < min_gap)
                .filter(|_| moves)
            {
                return Err(format!(
                    "the theta gap after via-point {i} is {g} rad, below the least gap {min_gap}"
                ));
            }
            moves.then_some(part)
        };
        // Which via-points' phi and l move: the interior, or all (a closed set's last is its
        // first), less those held.
        let movable: Vec<usize> = match (freedom.ends, closed) {
            (false, _) => (1..n - 1).collect(),
            (true, false) => (0..n).collect(),
            (true, true) => (0..n - 1).collect(),
        };
        let free_of = |on: bool, c: usize| -> Vec<usize> {
            let held = held_coord(c);
            movable
                .iter()
                .copied()
                .filter(|i| on && !held.contains(i))
                .collect()
        };
        let phi_free = free_of(freedom.phi, 1);
        let l_free = free_of(freedom.l, 2);
        let (lo_reach, hi_reach) = arm.reach();
        for &i in &l_free {
            if !(lo_reach..=hi_reach).contains(&l[i]) {
                return Err(format!(
                    "via-point {i}: l = {} m is outside the reach [{lo_reach}, {hi_reach}]",
                    l[i]
                ));
            }
        }
        let mut v = Variables {
            theta,
            phi,
            l,
            closed,
            min_gap,
            theta_part,
            phi_free,
            l_free,
            lower: vec![],
            upper: vec![],
            zeros: vec![0.0; gaps],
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
        self.theta_part.as_ref().map_or(0, ThetaPart::len)
    }

    fn theta0_free(&self) -> bool {
        self.theta_part.as_ref().is_some_and(|p| p.theta0)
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
        if let Some(part) = &self.theta_part {
            if part.theta0 {
                x.push(self.theta[0]);
            }
            let gap = |j: usize| self.theta[j + 1] - self.theta[j] - self.min_gap;
            x.extend(part.order.iter().map(|&j| gap(j)));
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
        if let Some(part) = &self.theta_part {
            let first = usize::from(part.theta0);
            let mut excess = vec![0.0; n - 1];
            for (k, &j) in part.order.iter().enumerate() {
                excess[j] = x[first + k];
            }
            // Summed from theta_0 (a variable) or from the first held theta, both ways.
            let a = part.anchor.unwrap_or(0);
            if part.theta0 {
                theta[0] = x[0];
            }
            for j in a + 1..n {
                theta[j] = theta[j - 1] + self.min_gap + excess[j - 1];
            }
            for j in (0..a).rev() {
                theta[j] = theta[j + 1] - self.min_gap - excess[j];
            }
            // Held thetas and a kept span exactly (the runs' sums are theirs to rounding).
            for &h in &part.held {
                theta[h] = self.theta[h];
            }
            if let Some(span) = part.span {
                theta[n - 1] = theta[0] + span;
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
        if let Some(part) = &self.theta_part {
            if part.theta0 {
                g.push(rows.iter().map(|r| r[0]).sum());
            }
            // As `via` sums them: a gap at or after the anchor moves every theta after it, one
            // before the anchor every theta up to it (the other way).
            let a = part.anchor.unwrap_or(0);
            let mut by_gap = vec![0.0; n - 1];
            let mut tail = 0.0;
            for j in (a..n - 1).rev() {
                tail += rows[j + 1][0];
                by_gap[j] = tail;
            }
            let mut head = 0.0;
            for j in 0..a {
                head += rows[j][0];
                by_gap[j] = -head;
            }
            let mut at = 0;
            for &(len, kept) in &part.blocks {
                let block: Vec<f64> = part.order[at..at + len]
                    .iter()
                    .map(|&j| by_gap[j])
                    .collect();
                at += len;
                // A run that keeps its sum: only the part of the gradient along its plane is
                // defined (what moves a held theta, or the span, is the same for every gap).
                let mean = if kept.is_some() {
                    block.iter().sum::<f64>() / len as f64
                } else {
                    0.0
                };
                g.extend(block.iter().map(|x| x - mean));
            }
        }
        g.extend(self.phi_free.iter().map(|&i| rows[i][1]));
        g.extend(self.l_free.iter().map(|&i| rows[i][2]));
        g
    }

    /// The convex set `x` stays in.
    pub fn constraints(&self) -> CartesianProduct<'_> {
        let mut c = CartesianProduct::new();
        let mut end = 0;
        if let Some(part) = &self.theta_part {
            if part.theta0 {
                end += 1;
                c = c.add_constraint(end, NoConstraints::new());
            }
            for &(len, kept) in &part.blocks {
                end += len;
                let zeros = &self.zeros[..len];
                c = match kept {
                    // A run already at its least gaps cannot move (a simplex needs a sum > 0).
                    Some(alpha) if alpha > 0.0 => c.add_constraint(end, Simplex::new(alpha)),
                    Some(_) => c.add_constraint(end, Rectangle::new(Some(zeros), Some(zeros))),
                    None => c.add_constraint(end, Rectangle::new(Some(zeros), None)),
                };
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
    /// back on its simplex), theta_0 moved by up to 0.05 rad.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::Fix;
    use rand::SeedableRng;

    fn open_set() -> ViaPoints {
        ViaPoints::new(
            vec![0.1, 0.6, 1.3, 1.9, 2.8, 3.2, 4.0],
            vec![0.5, 0.7, 0.6, 0.8, 0.55, 0.65, 0.6],
            vec![1.0, 0.9, 1.1, 1.2, 0.95, 1.05, 1.0],
        )
        .unwrap()
    }

    fn held(points: &[(usize, [bool; 3])]) -> Vec<Fix> {
        points
            .iter()
            .map(|&(via_point, coords)| Fix { via_point, coords })
            .collect()
    }

    /// For a linear J = sum r_i . (theta_i, phi_i, l_i), the change of J between x and a point
    /// x + d of the constraint set is `gradient . d` exactly (to rounding) for every move `d`
    /// that keeps the runs' sums: the gradient is the chain rule through `via`, held
    /// coordinates stay put, and theta stays increasing by the least gap at least.
    #[test]
    fn the_gradient_is_the_chain_rule_through_the_via_points() {
        use optimization_engine::constraints::Constraint;
        let cases: Vec<(ViaPoints, Freedom)> = vec![
            (open_set(), Freedom::default()),
            (
                open_set(),
                Freedom {
                    ends: true,
                    ..Freedom::default()
                },
            ),
            (
                open_set(),
                Freedom {
                    fixed: held(&[(3, [true, false, false]), (5, [false, true, true])]),
                    ..Freedom::default()
                },
            ),
            (
                open_set(),
                Freedom {
                    ends: true,
                    fixed: held(&[(2, [true, true, true])]),
                    ..Freedom::default()
                },
            ),
            (ViaPoints::paper(), Freedom::default()),
            (
                ViaPoints::paper(),
                Freedom {
                    ends: true,
                    ..Freedom::default()
                },
            ),
            (
                ViaPoints::paper(),
                Freedom {
                    ends: true,
                    fixed: held(&[(4, [true, false, false])]),
                    ..Freedom::default()
                },
            ),
            (
                ViaPoints::paper(),
                Freedom {
                    fixed: held(&[(2, [true, false, false]), (5, [true, true, false])]),
                    ..Freedom::default()
                },
            ),
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (case, (via, freedom)) in cases.iter().enumerate() {
            let v = Variables::new(via, &Arm::default(), freedom, Bounds::default()).unwrap();
            let n = via.len();
            let rows: Vec<[f64; 3]> = (0..n)
                .map(|i| {
                    // A closed set reports its shared via-point on row 0 (row n-1 is 0).
                    if via.is_closed() && i == n - 1 {
                        [0.0; 3]
                    } else {
                        std::array::from_fn(|_| rng.random_range(-1.0..1.0))
                    }
                })
                .collect();
            let j = |p: &ViaPoints| -> f64 {
                (0..n)
                    .map(|i| {
                        rows[i][0] * p.theta()[i] + rows[i][1] * p.phi()[i] + rows[i][2] * p.l()[i]
                    })
                    .sum()
            };
            let x0 = v.start();
            let g = v.gradient(&rows);
            assert_eq!(g.len(), v.len(), "case {case}");
            for _ in 0..20 {
                // A random small move, projected onto the constraint set.
                let mut x1: Vec<f64> = x0
                    .iter()
                    .map(|x| x + rng.random_range(-0.01..0.01))
                    .collect();
                v.constraints().project(&mut x1).unwrap();
                let d: Vec<f64> = x1.iter().zip(&x0).map(|(a, b)| a - b).collect();
                let (p0, p1) = (v.via(&x0).unwrap(), v.via(&x1).unwrap());
                let want = j(&p1) - j(&p0);
                let got: f64 = g.iter().zip(&d).map(|(a, b)| a * b).sum();
                assert!((got - want).abs() <= 1e-12, "case {case}: {got} vs {want}");
                // Held coordinates stay put, theta keeps its least gap, a loop stays closed.
                for f in &freedom.fixed {
                    for c in 0..3 {
                        if f.coords[c] {
                            let at = |p: &ViaPoints| [p.theta(), p.phi(), p.l()][c][f.via_point];
                            assert_eq!(at(&p1), at(via), "case {case}: held {f:?}");
                        }
                    }
                }
                assert!(
                    p1.theta().windows(2).all(|w| w[1] - w[0] >= 0.02 - 1e-12),
                    "case {case}"
                );
                assert_eq!(p1.is_closed(), via.is_closed(), "case {case}");
                if !freedom.ends {
                    assert_eq!(p1.theta()[0], via.theta()[0]);
                    assert_eq!(p1.theta()[n - 1], via.theta()[n - 1]);
                }
            }
        }
    }

    #[test]
    fn fix_lists_parse_and_bad_ones_are_named() {
        let f = Fix::parse_list("3, 5:phi,7:theta+l").unwrap();
        assert_eq!(
            f,
            held(&[
                (3, [true; 3]),
                (5, [false, true, false]),
                (7, [true, false, true])
            ])
        );
        for bad in ["x", "2:psi", "-1"] {
            let e = Fix::parse_list(bad).unwrap_err().to_string();
            assert!(e.contains("fix") && e.contains(bad), "{e}");
        }
        // A held via-point past the set cannot start.
        let freedom = Freedom {
            fixed: held(&[(9, [true; 3])]),
            ..Freedom::default()
        };
        let e =
            Variables::new(&open_set(), &Arm::default(), &freedom, Bounds::default()).unwrap_err();
        assert!(e.contains("via-point 9"), "{e}");
    }
}

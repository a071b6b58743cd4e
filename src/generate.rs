//! Random via-point sets for sweeps and benchmarks: set `index` of seed `seed` is a pure
//! function of the two (a ChaCha8 stream per set), so any row of a sweep can be re-created.

use crate::arm::Arm;
use crate::via::ViaPoints;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// What a generated set looks like. Angles in radians, lengths in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Generator {
    /// The seed: set i is a pure function of (seed, i).
    pub seed: u64,
    /// Via-points per set (>= 2; >= 3 for closed loops).
    pub via_points: usize,
    /// Range of each theta step (rad). Ignored for closed loops, whose steps are one turn split
    /// at random.
    pub theta_step: (f64, f64),
    /// Range of phi (rad), inside [0, pi/2).
    pub phi: (f64, f64),
    /// Range of l (m); by default the arm's reach.
    pub l: (f64, f64),
    /// Closed loops (the last via-point repeats the first one turn later).
    pub closed: bool,
}

impl Generator {
    /// Sets of `via_points` points inside the reach of `arm`, theta steps of 20..70 deg,
    /// phi in 10..60 deg.
    pub fn new(seed: u64, via_points: usize, arm: &Arm) -> Self {
        let (lo, hi) = arm.reach();
        Generator {
            seed,
            via_points,
            theta_step: (20f64.to_radians(), 70f64.to_radians()),
            phi: (10f64.to_radians(), 60f64.to_radians()),
            l: (lo, hi),
            closed: false,
        }
    }

    /// Set number `index`. Errors only if the ranges themselves are invalid (phi outside
    /// [0, pi/2), l <= 0, too few points).
    pub fn set(&self, index: u64) -> crate::Result<ViaPoints> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index);
        let n = self.via_points;
        let pick = |rng: &mut ChaCha8Rng, (a, b): (f64, f64)| {
            if b > a {
                rng.random_range(a..b)
            } else {
                a
            }
        };
        let free = if self.closed { n.saturating_sub(1) } else { n };
        let mut phi: Vec<f64> = (0..free).map(|_| pick(&mut rng, self.phi)).collect();
        let mut l: Vec<f64> = (0..free).map(|_| pick(&mut rng, self.l)).collect();
        let theta = if self.closed && n >= 3 {
            let w: Vec<f64> = (0..n - 1).map(|_| rng.random_range(0.5..1.5)).collect();
            let total: f64 = w.iter().sum();
            let mut theta = vec![0.0];
            for x in &w[..n - 2] {
                let last = theta[theta.len() - 1];
                theta.push(last + x / total * TAU);
            }
            theta.push(TAU);
            phi.push(phi[0]);
            l.push(l[0]);
            theta
        } else {
            let mut t = pick(&mut rng, (0.0, TAU));
            (0..n)
                .map(|i| {
                    if i > 0 {
                        t += pick(&mut rng, self.theta_step);
                    }
                    t
                })
                .collect()
        };
        ViaPoints::new(theta, phi, l)
    }
}

/// A smooth open set of `n` via-points (theta steps of 0.01 rad, phi and l on slow waves inside
/// the reach): the long sets of the C2-planning tests and benchmarks.
pub fn long_smooth_set(n: usize) -> crate::Result<ViaPoints> {
    let theta = (0..n).map(|i| i as f64 * 0.01).collect();
    let phi = (0..n)
        .map(|i| 0.4 + 0.2 * (i as f64 * 0.37).sin())
        .collect();
    let l = (0..n)
        .map(|i| 1.0 + 0.2 * (i as f64 * 0.11).cos())
        .collect();
    ViaPoints::new(theta, phi, l)
}

//! Via-points and the gnomonic projection (docs/model.md §2).

use crate::error::{AngleUnit, GnomonError, InputError, Result};
use std::f64::consts::TAU;

/// The largest phi accepted (rad): the largest f32 below pi/2 (1.5707962...). A phi above it
/// rounds to pi/2 or past it in f32, where the GPU cannot evaluate the set; one bound for both
/// backends keeps them accepting the same sets (docs/model.md §10).
pub const PHI_MAX: f64 = f32::from_bits((std::f64::consts::FRAC_PI_2 as f32).to_bits() - 1) as f64;

/// Tolerance on `theta_{n-1} - theta_0 = 2 pi k` for a closed set (docs/model.md §2).
pub const CLOSED_THETA_TOL: f64 = 1e-9;
/// Tolerance on `phi_{n-1} = phi_0` and `l_{n-1} = l_0` for a closed set (round-off of unit conversion).
pub const CLOSED_VALUE_TOL: f64 = 1e-12;

/// A validated via-point set in frame (02): azimuth theta (rad, strictly increasing, unwrapped),
/// polar angle phi from the vertical (rad, in [0, pi/2)), and radius l (m, > 0).
#[derive(Clone, Debug, PartialEq)]
pub struct ViaPoints {
    theta: Vec<f64>,
    phi: Vec<f64>,
    l: Vec<f64>,
    /// Times at the via-points for the via-times law (s), if given.
    times: Option<Vec<f64>>,
}

impl ViaPoints {
    /// Validates and takes the three coordinate lists (radians and metres).
    pub fn new(theta: Vec<f64>, phi: Vec<f64>, l: Vec<f64>) -> Result<Self> {
        if theta.len() != phi.len() || theta.len() != l.len() {
            return Err(GnomonError::Input(InputError::LengthMismatch {
                set: 0,
                theta: theta.len(),
                phi: phi.len(),
                l: l.len(),
            }));
        }
        if theta.len() < 2 {
            return Err(GnomonError::Input(InputError::TooFewViaPoints {
                set: 0,
                count: theta.len(),
            }));
        }
        for (index, ((&t, &p), &r)) in theta.iter().zip(&phi).zip(&l).enumerate() {
            for (field, value) in [("theta", t), ("phi", p), ("l", r)] {
                if !value.is_finite() {
                    return Err(GnomonError::Input(InputError::NonFinite {
                        set: 0,
                        index,
                        field,
                        value,
                    }));
                }
            }
            if index > 0 && t <= theta[index - 1] {
                return Err(GnomonError::Input(InputError::ThetaNotIncreasing {
                    set: 0,
                    index,
                    previous: theta[index - 1],
                    value: t,
                    unit: AngleUnit::Rad,
                }));
            }
            if !(0.0..=PHI_MAX).contains(&p) {
                return Err(GnomonError::Input(InputError::PhiOutOfRange {
                    set: 0,
                    index,
                    value: p,
                    unit: AngleUnit::Rad,
                }));
            }
            if r <= 0.0 {
                return Err(GnomonError::Input(InputError::LengthNotPositive {
                    set: 0,
                    index,
                    value: r,
                }));
            }
        }
        Ok(ViaPoints {
            theta,
            phi,
            l,
            times: None,
        })
    }

    /// As [`ViaPoints::new`], with theta and phi in degrees.
    pub fn from_degrees(theta_deg: &[f64], phi_deg: &[f64], l: &[f64]) -> Result<Self> {
        let rad = |v: &[f64]| v.iter().map(|d| d.to_radians()).collect();
        // Errors quote the values as given, in degrees.
        Self::new(rad(theta_deg), rad(phi_deg), l.to_vec()).map_err(|e| match e {
            GnomonError::Input(InputError::ThetaNotIncreasing { set, index, .. }) => {
                GnomonError::Input(InputError::ThetaNotIncreasing {
                    set,
                    index,
                    previous: theta_deg[index - 1],
                    value: theta_deg[index],
                    unit: AngleUnit::Deg,
                })
            }
            GnomonError::Input(InputError::PhiOutOfRange { set, index, .. }) => {
                GnomonError::Input(InputError::PhiOutOfRange {
                    set,
                    index,
                    value: phi_deg[index],
                    unit: AngleUnit::Deg,
                })
            }
            GnomonError::Input(InputError::NonFinite {
                set, index, field, ..
            }) if field != "l" => GnomonError::Input(InputError::NonFinite {
                set,
                index,
                field,
                value: if field == "theta" {
                    theta_deg[index]
                } else {
                    phi_deg[index]
                },
            }),
            other => other,
        })
    }

    /// The paper example (docs/model.md §9.2).
    pub fn paper() -> Self {
        Self::from_degrees(
            &[20.0, 60.0, 130.0, 170.0, 225.0, 280.0, 335.0, 380.0],
            &[39.0, 51.0, 37.0, 38.0, 28.0, 45.0, 36.0, 39.0],
            &[1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0],
        )
        .expect("the paper example is valid")
    }

    /// Number of via-points (at least 2: a valid set is never empty, so there is no
    /// `is_empty`).
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        self.theta.len()
    }

    /// theta_i (rad).
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// phi_i (rad).
    pub fn phi(&self) -> &[f64] {
        &self.phi
    }

    /// l_i (m).
    pub fn l(&self) -> &[f64] {
        &self.l
    }

    /// The same via-points with times `0 = t_0 < t_1 < ... < t_{n-1}` (s), one per via-point,
    /// for the via-times law (docs/model.md §12).
    pub fn with_times(mut self, times: Vec<f64>) -> Result<Self> {
        let bad = |index: usize, value: f64, why: &'static str| {
            Err(GnomonError::Input(InputError::BadTimes {
                set: 0,
                index,
                value,
                why,
            }))
        };
        if times.len() != self.len() {
            return bad(0, times.len() as f64, "one time per via-point is needed");
        }
        for (i, &t) in times.iter().enumerate() {
            if !t.is_finite() {
                return bad(i, t, "not finite");
            }
            if i == 0 && t != 0.0 {
                return bad(0, t, "the first time must be 0");
            }
            if i > 0 && t <= times[i - 1] {
                return bad(i, t, "times must be strictly increasing");
            }
        }
        // A step that runs theta faster than the whole span in the shortest duration any law
        // accepts (crate::time::MIN_DURATION): the rate and jerk it implies leave every range
        // (1e-12 s for 50 deg is 8.7e11 rad/s), and the step's time is what is wrong.
        let span = self.theta[self.len() - 1] - self.theta[0];
        let fastest = span / crate::time::MIN_DURATION;
        for i in 1..times.len() {
            let step = times[i] - times[i - 1];
            if self.theta[i] - self.theta[i - 1] > fastest * step {
                return bad(
                    i,
                    times[i],
                    "the step from the previous time runs theta faster than the whole span in \
                     1e-3 s (the shortest duration accepted): too short a step",
                );
            }
        }
        self.times = Some(times);
        Ok(self)
    }

    /// The via-point times, if given.
    pub fn times(&self) -> Option<&[f64]> {
        self.times.as_deref()
    }

    /// Distance `L = max l_i` of the projection plane above the pivot.
    pub fn plane_distance(&self) -> f64 {
        self.l.iter().copied().fold(f64::MIN, f64::max)
    }

    /// Gnomonic radii `R_i = L tan(phi_i)` on the plane at distance `plane` (docs/model.md §2).
    pub fn gnomonic_radii(&self, plane: f64) -> Vec<f64> {
        let mut radii = Vec::with_capacity(self.phi.len());
        self.gnomonic_radii_into(plane, &mut radii);
        radii
    }

    /// As [`ViaPoints::gnomonic_radii`], into `out` (replacing what it held).
    pub fn gnomonic_radii_into(&self, plane: f64, out: &mut Vec<f64>) {
        out.clear();
        for four in self.phi.chunks(4) {
            let tan = crate::real::tan4(std::array::from_fn(|k| four[k.min(four.len() - 1)]));
            out.extend(tan[..four.len()].iter().map(|t| plane * t));
        }
    }

    /// Closed loop: theta spans a whole number (>= 1) of turns and phi, l meet at the ends.
    pub fn is_closed(&self) -> bool {
        let n = self.len();
        let span = self.theta[n - 1] - self.theta[0];
        let turns = (span / TAU).round();
        turns >= 1.0
            && (span - turns * TAU).abs() <= CLOSED_THETA_TOL
            && (self.phi[n - 1] - self.phi[0]).abs() <= CLOSED_VALUE_TOL
            && (self.l[n - 1] - self.l[0]).abs() <= CLOSED_VALUE_TOL
    }
}

#[cfg(test)]
mod phi_max_tests {
    use super::*;

    #[test]
    fn the_largest_phi_named_in_messages_is_the_one_accepted() {
        // The figures the refusal quotes, digit for digit (Python: the f32 below pi/2 is
        // struct.unpack('<f', ...) = 1.570796251296997; math.degrees of it 89.999995674289).
        assert_eq!(format!("{PHI_MAX}"), "1.570796251296997");
        assert!(
            ViaPoints::new(vec![0.0, 1.0], vec![1.570796251296997, 0.2], vec![1.0, 1.0]).is_ok()
        );
        let e = ViaPoints::new(vec![0.0, 1.0], vec![1.5707962513, 0.2], vec![1.0, 1.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("1.570796251296997 rad"), "{e}");
    }
}

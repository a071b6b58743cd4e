//! Actuator limits and the feasibility verdict (docs/model.md §11): per joint (theta, phi, l) a
//! velocity, an acceleration and a generalized-force bound, each optional.
//!
//! | list | entries | units |
//! | --- | --- | --- |
//! | `velocity` | theta_d, phi_d, l_d | rad/s, rad/s, m/s |
//! | `acceleration` | theta_dd, phi_dd, l_dd | rad/s^2, rad/s^2, m/s^2 |
//! | `force` | Q1, Q2, Q3 | N m, N m, N |

use crate::error::{GnomonError, InputError, Result};
use serde::{Deserialize, Serialize};

/// The names of the nine limited quantities, in the order of [`Limits::all`] and of the
/// summary's `binding` column (whose `.npz`/`.npy` code is the position here plus one; 0 means
/// no limit was given).
pub const LIMIT_NAMES: [&str; 9] = [
    "theta_d", "phi_d", "l_d", "theta_dd", "phi_dd", "l_dd", "Q1", "Q2", "Q3",
];

/// The arm's limits; `None` is unbounded. [`Limits::default`] has none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "LimitsSpec", into = "LimitsSpec")]
pub struct Limits {
    /// `|q_d,i| <= velocity[i]`.
    pub velocity: [Option<f64>; 3],
    /// `|q_dd,i| <= acceleration[i]`.
    pub acceleration: [Option<f64>; 3],
    /// `|Q_i| <= force[i]`.
    pub force: [Option<f64>; 3],
}

/// The relative tolerance of the limit verdict, the same on every backend: a set is
/// `within_limits` when its `limit_ratio <= 1 + LIMIT_RTOL`, and `binding` names the first
/// limit (in [`LIMIT_NAMES`] order) whose ratio is within `LIMIT_RTOL` of the worst. It is the
/// resolution of a peak that an f32 GPU evaluation gives on a well-conditioned set (its
/// figures to about 1e-6 of their magnitude, docs/model.md §10), so that the CPU and the GPU
/// give one verdict on a profile that meets a limit exactly (the time-optimal law meets one
/// everywhere), and a tie between two limits met together names the same one.
pub const LIMIT_RTOL: f64 = 1e-5;

/// The limits as a job file gives them: each list optional, each entry a number or `null`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// `[vt, vp, vl]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec<Option<f64>>>,
    /// `[at, ap, al]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration: Option<Vec<Option<f64>>>,
    /// `[Q1, Q2, Q3]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<Vec<Option<f64>>>,
}

fn three(name: &'static str, list: Option<Vec<Option<f64>>>) -> Result<[Option<f64>; 3]> {
    match list {
        None => Ok([None; 3]),
        Some(v) => <[Option<f64>; 3]>::try_from(v.as_slice())
            .map_err(|_| GnomonError::Input(InputError::BadLimitList { name, len: v.len() })),
    }
}

impl TryFrom<LimitsSpec> for Limits {
    type Error = GnomonError;
    fn try_from(s: LimitsSpec) -> Result<Self> {
        let limits = Limits {
            velocity: three("velocity", s.velocity)?,
            acceleration: three("acceleration", s.acceleration)?,
            force: three("force", s.force)?,
        };
        limits.validate()?;
        Ok(limits)
    }
}

impl From<Limits> for LimitsSpec {
    fn from(l: Limits) -> Self {
        let list = |a: [Option<f64>; 3]| a.iter().any(Option::is_some).then(|| a.to_vec());
        LimitsSpec {
            velocity: list(l.velocity),
            acceleration: list(l.acceleration),
            force: list(l.force),
        }
    }
}

impl Limits {
    /// No limits.
    pub fn none() -> Self {
        Self::default()
    }

    /// The limits `gnomon paper --time-optimal` uses for the paper's arm (gnomon's own choice;
    /// the paper gives none): velocity 1.5 rad/s, 2 rad/s, 1 m/s; acceleration 3 rad/s^2,
    /// 8 rad/s^2, 4 m/s^2; force 3 N m, 8 N m, 15 N. Chosen so that several different limits
    /// bind along the loop (theta_d on the long arcs, theta_dd, l_d, l_dd and Q2 elsewhere).
    pub fn paper_example() -> Self {
        Limits {
            velocity: [Some(1.5), Some(2.0), Some(1.0)],
            acceleration: [Some(3.0), Some(8.0), Some(4.0)],
            force: [Some(3.0), Some(8.0), Some(15.0)],
        }
    }

    /// The nine bounds in the order of [`LIMIT_NAMES`].
    pub fn all(&self) -> [Option<f64>; 9] {
        let [v, a, f] = [self.velocity, self.acceleration, self.force];
        [v[0], v[1], v[2], a[0], a[1], a[2], f[0], f[1], f[2]]
    }

    /// Whether any limit is given.
    pub fn any(&self) -> bool {
        self.all().iter().any(Option::is_some)
    }

    /// Every given limit finite and > 0.
    pub fn validate(&self) -> Result<()> {
        for (name, list) in [
            ("velocity", self.velocity),
            ("acceleration", self.acceleration),
            ("force", self.force),
        ] {
            for (joint, value) in list.iter().enumerate() {
                if let Some(v) = *value {
                    // A subnormal limit is refused too: a figure over it overflows to inf.
                    if !(v.is_normal() && v > 0.0) {
                        return Err(GnomonError::Input(InputError::BadLimit {
                            name,
                            joint,
                            value: v,
                            why: "must be finite and > 0, at least 2.2e-308 (null for unbounded)",
                        }));
                    }
                }
            }
        }
        Ok(())
    }

    /// The verdict from the peaks of the nine quantities (in [`LIMIT_NAMES`] order):
    /// `(limit_ratio, binding)`, the worst `peak / limit` and the index of the first limit
    /// whose ratio is within [`LIMIT_RTOL`] of it (a tie, up to the figures' precision, names
    /// the same limit on every backend), or `None` without limits. The worst ratio over samples
    /// and limits is the worst over limits of each quantity's peak over the samples, so the
    /// summary needs only the peaks.
    pub fn verdict(&self, peaks: [f64; 9]) -> Option<(f64, usize)> {
        let all = self.all();
        let ratios = all
            .iter()
            .zip(peaks)
            .enumerate()
            .filter_map(|(i, (limit, peak))| limit.map(|l| (i, peak / l)));
        let worst = ratios.clone().map(|(_, r)| r).reduce(f64::max)?;
        let binding = ratios
            .clone()
            .find(|&(_, r)| r >= worst - LIMIT_RTOL * worst.abs())
            .map_or(0, |(i, _)| i);
        Some((worst, binding))
    }

    /// Whether a `limit_ratio` keeps the limits: at most `1 + LIMIT_RTOL` (NaN does not).
    pub fn within(ratio: f64) -> bool {
        ratio <= 1.0 + LIMIT_RTOL
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_file_gives_lists_with_nulls_and_bad_entries_are_typed_errors() {
        let l: Limits =
            serde_json::from_str(r#"{"velocity": [1.5, null, 0.5], "force": [10, 20, 30]}"#)
                .unwrap();
        assert_eq!(l.velocity, [Some(1.5), None, Some(0.5)]);
        assert_eq!(l.acceleration, [None; 3]);
        assert_eq!(l.all()[8], Some(30.0));
        for (bad, what) in [
            (
                r#"{"velocity": [1, 2]}"#,
                "limits.velocity has 2 entries: a list of 3",
            ),
            (r#"{"force": []}"#, "limits.force has 0 entries"),
            (r#"{"force": [3, 2]}"#, "limits.force has 2 entries"),
            (r#"{"force": [1e-320, 1, 1]}"#, "limits.force[0] = 1e-320"),
            (r#"{"force": [1, 0, 2]}"#, "limits.force[1] = 0"),
            (
                r#"{"acceleration": [1, -2, 2]}"#,
                "limits.acceleration[1] = -2",
            ),
            (r#"{"speed": [1, 1, 1]}"#, "unknown field"),
        ] {
            let e = serde_json::from_str::<Limits>(bad).unwrap_err().to_string();
            assert!(e.contains(what), "{bad}: {e}");
        }
        let tiny = Limits {
            force: [Some(1e-320), None, None],
            ..Limits::none()
        };
        assert!(tiny.validate().is_err());
        let nan = Limits {
            force: [Some(f64::NAN), None, None],
            ..Limits::none()
        };
        assert!(matches!(
            nan.validate(),
            Err(GnomonError::Input(InputError::BadLimit { joint: 0, .. }))
        ));
        // Round trip through the job-file form.
        let back: Limits = serde_json::from_str(&serde_json::to_string(&l).unwrap()).unwrap();
        assert_eq!(back, l);
    }

    #[test]
    fn the_verdict_is_the_worst_ratio_over_given_limits() {
        let l = Limits {
            velocity: [Some(2.0), None, None],
            force: [None, Some(4.0), None],
            ..Limits::none()
        };
        // theta_d 1.0 / 2 = 0.5; Q2 3.0 / 4 = 0.75; the unlimited l_d = 100 does not count.
        let peaks = [1.0, 9.0, 100.0, 0.0, 0.0, 0.0, 50.0, 3.0, 0.0];
        assert_eq!(l.verdict(peaks), Some((0.75, 7)));
        assert_eq!(Limits::none().verdict(peaks), None);
    }

    #[test]
    fn a_tie_within_the_tolerance_names_the_first_limit_and_keeps_the_limits() {
        // The issue's case: theta_dd = 3.0000000000000577 against 3 (a rounding above the
        // limit) and theta_d exactly at its limit: within, and binding theta_d, the first.
        let l = Limits::paper_example();
        let peaks = [
            1.5,
            0.1,
            0.1,
            3.000_000_000_000_057_7,
            0.1,
            0.1,
            0.1,
            0.1,
            0.1,
        ];
        let (ratio, binding) = l.verdict(peaks).unwrap();
        assert_eq!(binding, 0);
        assert!(ratio > 1.0 && Limits::within(ratio));
        // A GPU's f32 peak a little below: the same verdict and the same name.
        let mut gpu = peaks;
        gpu[3] = 2.999_998;
        gpu[0] = 1.500_001;
        let (r, b) = l.verdict(gpu).unwrap();
        assert!(Limits::within(r) && b == 0);
        // An excess beyond the tolerance is not within, and the clear worst is named.
        let mut over = peaks;
        over[7] = 8.0 * (1.0 + 3.0 * LIMIT_RTOL);
        let (r, b) = l.verdict(over).unwrap();
        assert!(!Limits::within(r) && b == 7, "{r} {b}");
        assert!(!Limits::within(f64::NAN));
    }
}

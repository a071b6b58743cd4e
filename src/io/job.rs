//! The job file (JSON): arm, method and via-point sets. Unknown fields are rejected, so a typo
//! is an error rather than a silently ignored option; every field but `sets` has a default.

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Interpolant, Result};
use crate::plan::{Plan, RadialLaw, Rules};
use crate::tangent::TangentRule;
use crate::time::TimeLaw;
use crate::via::ViaPoints;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Unit of the via-points' theta and phi (rates, durations and tangents are always SI).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Angles {
    /// Degrees (the default).
    #[default]
    Deg,
    /// Radians.
    Rad,
}

/// `"pchip"` for both interpolants, or `{"polar": "...", "radial": "..."}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TangentsSpec {
    /// One rule for both interpolants.
    Both(String),
    /// A rule per interpolant.
    Each {
        /// The rule for R(theta).
        polar: String,
        /// The rule for l.
        radial: String,
    },
}

impl<'de> Deserialize<'de> for TangentsSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error;
        // Spelled out, so that a half-given pair says what is missing (an untagged enum
        // only says that no variant matched).
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::String(name) => Ok(TangentsSpec::Both(name)),
            serde_json::Value::Object(mut map) => {
                let mut take = |key: &str| match map.remove(key) {
                    Some(serde_json::Value::String(s)) => Ok(s),
                    Some(other) => Err(D::Error::custom(format!(
                        "tangents.{key}: expected a rule name, found {other}"
                    ))),
                    None => Err(D::Error::custom(format!(
                        "tangents: `{key}` is missing (give both `polar` and `radial`, or one name for both)"
                    ))),
                };
                let (polar, radial) = (take("polar")?, take("radial")?);
                if let Some(extra) = map.keys().next() {
                    return Err(D::Error::custom(format!(
                        "tangents: unknown field `{extra}` (only `polar` and `radial`)"
                    )));
                }
                Ok(TangentsSpec::Each { polar, radial })
            }
            other => Err(D::Error::custom(format!(
                "tangents: expected a rule name or {{\"polar\": ..., \"radial\": ...}}, found {other}"
            ))),
        }
    }
}

impl Default for TangentsSpec {
    fn default() -> Self {
        TangentsSpec::Both("pchip".into())
    }
}

impl TangentsSpec {
    /// (polar, radial) rule names.
    pub fn names(&self) -> (&str, &str) {
        match self {
            TangentsSpec::Both(n) => (n, n),
            TangentsSpec::Each { polar, radial } => (polar, radial),
        }
    }
}

/// The radial law by its job-file name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RadialName {
    /// l over phi (the paper).
    #[default]
    Phi,
    /// l over theta.
    Theta,
}

impl From<RadialName> for RadialLaw {
    fn from(r: RadialName) -> Self {
        match r {
            RadialName::Phi => RadialLaw::Phi,
            RadialName::Theta => RadialLaw::Theta,
        }
    }
}

/// `{"law": "constant-rate", "omega": W}`, `{"law": "rest-to-rest", "duration": T}`,
/// `{"law": "via-times"}` (each set carries `times`) or
/// `{"law": "time-optimal", "grid": 1000, "start_rate": 0, "end_rate": 0}` (the arm's limits).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TimeSpec {
    /// theta(t) = theta_0 + omega t.
    ConstantRate {
        /// Rate (rad/s).
        #[serde(default = "one")]
        omega: f64,
    },
    /// The quintic rest-to-rest law.
    RestToRest {
        /// Duration (s).
        duration: f64,
    },
    /// theta(t) through the sets' own via-point times.
    ViaTimes,
    /// The fastest timing under the arm's limits.
    TimeOptimal {
        /// Uniform grid intervals.
        #[serde(default = "default_grid")]
        grid: usize,
        /// theta_d at the start (rad/s).
        #[serde(default)]
        start_rate: f64,
        /// theta_d at the end (rad/s).
        #[serde(default)]
        end_rate: f64,
    },
}

fn one() -> f64 {
    1.0
}

fn default_grid() -> usize {
    crate::time::DEFAULT_GRID
}

impl Default for TimeSpec {
    fn default() -> Self {
        TimeSpec::ConstantRate { omega: 1.0 }
    }
}

impl From<TimeSpec> for TimeLaw {
    fn from(t: TimeSpec) -> Self {
        match t {
            TimeSpec::ConstantRate { omega } => TimeLaw::ConstantRate { omega },
            TimeSpec::RestToRest { duration } => TimeLaw::RestToRest { duration },
            TimeSpec::ViaTimes => TimeLaw::ViaTimes,
            TimeSpec::TimeOptimal {
                grid,
                start_rate,
                end_rate,
            } => TimeLaw::TimeOptimal(crate::time::TimeOptimal {
                grid,
                start_rate,
                end_rate,
            }),
        }
    }
}

/// One via-point set; `polar_tangents` / `radial_tangents` are the end slopes of a `clamped`
/// rule (2 values) or the tangents of a `given` rule (one per via-point), SI units.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSpec {
    /// Via-point azimuths (the job's angle unit).
    pub theta: Vec<f64>,
    /// Via-point polar angles from the vertical (the job's angle unit).
    pub phi: Vec<f64>,
    /// Via-point distances from the pivot (m).
    pub l: Vec<f64>,
    /// dR/dtheta for `clamped` (2) or `given` (one per via-point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polar_tangents: Option<Vec<f64>>,
    /// dl/dphi (or dl/dtheta) for `clamped` or `given`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial_tangents: Option<Vec<f64>>,
    /// The set's number in outputs and errors (default: its index in the job); `gnomon sets`
    /// writes the number the set had in its sweep, so a row can be reproduced under its name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    /// Times at the via-points (s, from 0, strictly increasing) for the via-times law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
}

fn default_samples() -> usize {
    1000
}

/// A whole job file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// The arm (defaults where not given).
    #[serde(default)]
    pub arm: Arm,
    /// Unit of theta and phi.
    #[serde(default)]
    pub angles: Angles,
    /// Tangent rule(s).
    #[serde(default)]
    pub tangents: TangentsSpec,
    /// The radial law.
    #[serde(default)]
    pub radial: RadialName,
    /// Time law.
    #[serde(default)]
    pub time: TimeSpec,
    /// Samples per set.
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// The via-point sets.
    pub sets: Vec<SetSpec>,
}

impl Job {
    /// Reads and checks a job file: malformed JSON, unknown fields, unknown rule names and a bad
    /// arm or time law are errors naming the file (and line/column where serde knows it).
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| GnomonError::io(path, e))?;
        Self::parse(&text).map_err(|e| {
            GnomonError::Input(InputError::JobFile {
                path: path.to_path_buf(),
                source: std::sync::Arc::new(e),
            })
        })
    }

    /// Parses a job from JSON text and checks it.
    pub fn parse(text: &str) -> std::result::Result<Self, JobError> {
        // serde would read a JSON array as a struct's fields in order ("expected struct Arm").
        if !text.trim_start().starts_with('{') {
            return Err(JobError::Shape(
                "a job file is one JSON object: {\"sets\": [{\"theta\": [...], \"phi\": [...], \"l\": [...]}], \
                 ...} with optional arm, angles, tangents, radial, time, samples",
            ));
        }
        let job: Job = serde_json::from_str(text)?;
        job.check_method()?;
        if job.sets.is_empty() {
            return Err(JobError::Shape(
                "`sets` is empty: a job needs at least one via-point set",
            ));
        }
        Ok(job)
    }

    /// Checks what applies to every set: the rule names, the arm, the time law, the sample
    /// count (the sets themselves are checked one by one when planned).
    pub fn check_method(&self) -> Result<()> {
        let (p, r) = self.tangents.names();
        for name in [p, r] {
            TangentRule::check_name(name)?;
        }
        self.arm.validate()?;
        let law = TimeLaw::from(self.time);
        law.validate()?;
        law.check_arm(&self.arm)?;
        if self.samples < 2 {
            return Err(InputError::TooFewSamples {
                value: self.samples,
            }
            .into());
        }
        Ok(())
    }

    /// The radial law.
    pub fn radial_law(&self) -> RadialLaw {
        self.radial.into()
    }

    /// The time law.
    pub fn time_law(&self) -> TimeLaw {
        self.time.into()
    }

    /// The via-points of set `i` in radians, validated, with its times under the via-times
    /// law (times given under another law are an error, not silently ignored).
    pub fn via_points(&self, i: usize) -> Result<ViaPoints> {
        let s = &self.sets[i];
        let via = match self.angles {
            Angles::Deg => ViaPoints::from_degrees(&s.theta, &s.phi, &s.l),
            Angles::Rad => ViaPoints::new(s.theta.clone(), s.phi.clone(), s.l.clone()),
        };
        let via = match (&s.times, self.time) {
            (Some(times), TimeSpec::ViaTimes) => via.and_then(|v| v.with_times(times.clone())),
            (Some(_), _) => Err(GnomonError::Input(InputError::BadTimes {
                set: i,
                index: 0,
                value: f64::NAN,
                why: "`times` are given but the time law is not via-times",
            })),
            (None, _) => via,
        };
        via.map_err(|e| e.in_set(i))
    }

    /// The tangent rules of set `i` (with its clamped / given data).
    pub fn rules(&self, i: usize) -> Result<Rules> {
        let (p, r) = self.tangents.names();
        let s = &self.sets[i];
        let rules = TangentRule::from_name(p, s.polar_tangents.as_deref(), Interpolant::Polar)
            .and_then(|polar| {
                let radial =
                    TangentRule::from_name(r, s.radial_tangents.as_deref(), Interpolant::Radial)?;
                Ok(Rules { polar, radial })
            });
        rules.map_err(|e| e.in_set(i))
    }

    /// Plans every set; invalid sets keep their place with their error.
    pub fn plan(&self) -> Plan {
        self.plan_of(0..self.sets.len())
    }

    /// Plans the sets `sets` (a range of indices into [`Job::sets`]), in order; errors name
    /// each set by its index in the job.
    pub fn plan_of(&self, sets: std::ops::Range<usize>) -> Plan {
        Plan::build_parallel(&self.arm, sets.len(), |plan, j| {
            let i = sets.start + j;
            let label = self.sets[i].id.map_or(i, |id| id as usize);
            match self.via_points(i).and_then(|v| Ok((v, self.rules(i)?))) {
                Ok((via, rules)) => {
                    plan.push_as(label, &via, &rules, self.radial_law(), self.time_law())
                }
                Err(e) => plan.push_invalid_as(label, e.in_set(label)),
            };
        })
    }
}

/// Why a job file's text is not a job.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// Not JSON, or not this schema (serde's message names the line and column).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// JSON of the wrong shape.
    #[error("{0}")]
    Shape(&'static str),
    /// A value the schema allows but the model refuses (a rule name, the arm, the time law).
    #[error(transparent)]
    Invalid(#[from] GnomonError),
}

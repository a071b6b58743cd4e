//! The job schema's fields: the unit of angles, the tangent rules, the radial and time laws,
//! and one via-point set, each with its defaults and its checks on reading.

use crate::plan::RadialLaw;
use crate::time::TimeLaw;
use serde::{Deserialize, Serialize};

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
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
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
    /// theta(t) through the sets' own via-point times. A struct variant with no fields, not a
    /// unit one: so that an unknown key (`{"law": "via-times", "grid": 3}`) is refused as under
    /// every other law (serde ignores the other keys of a unit variant).
    ViaTimes {},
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
        /// The limits kept along the whole motion (`false`: at the grid points only).
        #[serde(default = "yes")]
        certify: bool,
    },
}

fn yes() -> bool {
    true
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
            TimeSpec::ViaTimes {} => TimeLaw::ViaTimes,
            TimeSpec::TimeOptimal {
                grid,
                start_rate,
                end_rate,
                certify,
            } => TimeLaw::TimeOptimal(crate::time::TimeOptimal {
                grid,
                start_rate,
                end_rate,
                certify,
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
    #[serde(deserialize_with = "coordinates")]
    pub theta: Vec<f64>,
    /// Via-point polar angles from the vertical (the job's angle unit).
    #[serde(deserialize_with = "coordinates")]
    pub phi: Vec<f64>,
    /// Via-point distances from the pivot (m).
    #[serde(deserialize_with = "coordinates")]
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

/// A via-point coordinate array, read into room for 8 values from the start. JSON says
/// nothing of an array's length, so a `Vec`'s own visitor starts empty and grows (4, then 8:
/// an allocation and a reallocation an array, three arrays a set). In a 100,000-set
/// `gnomon eval` of 8-via-point sets, the reading thread's share of the CPU time went from
/// 7.6% to 6.9% (perf). Not more than 8: a job parsed whole keeps every set, and room for 16
/// would add 192 bytes to each 8-via-point set (a set of 2 to 4 via-points takes 96 bytes more
/// than before, of 5 or more none).
pub(super) fn coordinates<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    struct Coordinates;
    impl<'de> serde::de::Visitor<'de> for Coordinates {
        type Value = Vec<f64>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            // What a `Vec`'s visitor says, so that errors read the same.
            f.write_str("a sequence")
        }

        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
            // A format that states the length is believed only up to 1 MiB of values (serde's
            // own cap for a `Vec`): the length may come from the input.
            let stated = seq.size_hint().unwrap_or(0).min((1 << 20) / 8);
            let mut values = Vec::with_capacity(stated.max(8));
            while let Some(x) = seq.next_element()? {
                values.push(x);
            }
            Ok(values)
        }
    }
    d.deserialize_seq(Coordinates)
}

pub(super) fn default_samples() -> usize {
    1000
}

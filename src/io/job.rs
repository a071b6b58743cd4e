//! The job file (JSON): arm, method and via-point sets. Unknown fields are rejected, so a typo
//! is an error rather than a silently ignored option; every field but `sets` has a default.

use crate::arm::Arm;
/// Why a job file's text is not a job (defined with the other errors, beneath every module).
pub use crate::error::JobError;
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
fn coordinates<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec<f64>, D::Error> {
    struct Coordinates;
    impl<'de> serde::de::Visitor<'de> for Coordinates {
        type Value = Vec<f64>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            // What a `Vec`'s visitor says, so that errors read the same.
            f.write_str("a sequence")
        }

        fn visit_seq<A: serde::de::SeqAccess<'de>>(
            self,
            mut seq: A,
        ) -> std::result::Result<Vec<f64>, A::Error> {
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

fn default_samples() -> usize {
    1000
}

/// A whole job file. Its `Deserialize` is written out (`JobVisitor`) so that `sets` can
/// be handed on chunk by chunk while the file is still being read ([`Job::parse_streamed`]);
/// it accepts and refuses what `#[derive(Deserialize)]` with `deny_unknown_fields` would, with
/// the same messages.
#[derive(Clone, Debug, PartialEq, Serialize)]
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

/// The fields of a job file, in the order `gnomon sets` writes them.
const JOB_FIELDS: &[&str] = &[
    "arm", "angles", "tangents", "radial", "time", "samples", "sets",
];

/// A job file's keys; any other is an error (`unknown field`, naming the ones there are).
#[derive(Clone, Copy, Deserialize)]
#[serde(field_identifier, rename_all = "lowercase")]
enum JobField {
    Arm,
    Angles,
    Tangents,
    Radial,
    Time,
    Samples,
    Sets,
}

/// Where a streamed parse hands its sets: `chunk` sets at a time, with the job as read up to
/// `sets` (the method; fields after `sets` or not given at their defaults) and the index of
/// the chunk's first set. `each` returning false stops the parse.
struct SetStream<'a> {
    chunk: usize,
    each: &'a mut dyn FnMut(&Job, usize, Vec<SetSpec>) -> bool,
    /// Sets handed on so far.
    count: usize,
    /// Whether the receiver stopped the parse (the parse then ends with serde's error, whose
    /// text nobody reads: [`Job::parse_streamed`] answers [`JobError::Stopped`]).
    stopped: bool,
}

/// The most sets the first chunk of a streamed parse holds (and the tail of its last).
pub const FIRST_CHUNK: usize = 256;

/// The message of the serde error that unwinds a streamed parse its receiver stopped (never
/// shown: the parse answers [`JobError::Stopped`]).
const STOPPED: &str = "stopped by its receiver";

/// The visitor of a job object; with a stream, `sets` goes to it instead of into the job.
struct JobVisitor<'s, 'a> {
    stream: Option<&'s mut SetStream<'a>>,
}

impl<'de> Deserialize<'de> for Job {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_struct("Job", JOB_FIELDS, JobVisitor { stream: None })
    }
}

impl<'de> serde::de::Visitor<'de> for JobVisitor<'_, '_> {
    type Value = Job;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("struct Job")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(
        self,
        mut map: A,
    ) -> std::result::Result<Job, A::Error> {
        use serde::de::Error;
        let mut job = Job {
            arm: Arm::default(),
            angles: Angles::default(),
            tangents: TangentsSpec::default(),
            radial: RadialName::default(),
            time: TimeSpec::default(),
            samples: default_samples(),
            sets: Vec::new(),
        };
        let mut seen = [false; JOB_FIELDS.len()];
        let mut stream = self.stream;
        while let Some(key) = map.next_key::<JobField>()? {
            let k = key as usize;
            if std::mem::replace(&mut seen[k], true) {
                return Err(A::Error::duplicate_field(JOB_FIELDS[k]));
            }
            match key {
                JobField::Arm => job.arm = map.next_value()?,
                JobField::Angles => job.angles = map.next_value()?,
                JobField::Tangents => job.tangents = map.next_value()?,
                JobField::Radial => job.radial = map.next_value()?,
                JobField::Time => job.time = map.next_value()?,
                JobField::Samples => job.samples = map.next_value()?,
                JobField::Sets => match stream.as_deref_mut() {
                    None => job.sets = map.next_value()?,
                    Some(stream) => map.next_value_seed(StreamedSets {
                        method: &job,
                        stream,
                    })?,
                },
            }
        }
        if !seen[JobField::Sets as usize] {
            return Err(A::Error::missing_field("sets"));
        }
        Ok(job)
    }
}

/// The `sets` array of a streamed parse: each set is parsed as [`SetSpec`] (its own derive) and
/// handed on with its chunk.
struct StreamedSets<'j, 's, 'a> {
    method: &'j Job,
    stream: &'s mut SetStream<'a>,
}

impl<'de> serde::de::DeserializeSeed<'de> for StreamedSets<'_, '_, '_> {
    type Value = ();

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> std::result::Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> serde::de::Visitor<'de> for StreamedSets<'_, '_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        // What a `Vec`'s visitor says, so that a non-array `sets` reads the same.
        f.write_str("a sequence")
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<(), A::Error> {
        let chunk = self.stream.chunk.max(1);
        // The first chunk is short, so that its receiver starts soon, and the next ones double
        // up to `chunk`, so that each is read while its receiver is busy with the one before.
        let mut size = chunk.min(FIRST_CHUNK);
        let mut sets = Vec::with_capacity(size);
        loop {
            let next = seq.next_element::<SetSpec>()?;
            let end = next.is_none();
            // Handed on once the next set (or the end) is read, so that the last chunk is known.
            if sets.len() == size || (end && !sets.is_empty()) {
                size = (2 * size).min(chunk);
                let full = std::mem::replace(&mut sets, Vec::with_capacity(size));
                // The file's last chunk goes in two, its tail of at most FIRST_CHUNK sets, so
                // that little is left to its receiver after the one before.
                let tail = if end {
                    full.len().min(FIRST_CHUNK)
                } else {
                    full.len()
                };
                let mut head = full;
                let tail = head.split_off(head.len() - tail);
                for part in [head, tail] {
                    if !part.is_empty() && !self.stream.hand_on(self.method, part) {
                        return Err(serde::de::Error::custom(STOPPED));
                    }
                }
            }
            match next {
                Some(set) => sets.push(set),
                None => return Ok(()),
            }
        }
    }
}

impl SetStream<'_> {
    /// `sets` to the receiver, with the index of the first; false when it stops the parse.
    fn hand_on(&mut self, method: &Job, sets: Vec<SetSpec>) -> bool {
        let first = self.count;
        self.count += sets.len();
        let go_on = (self.each)(method, first, sets);
        self.stopped |= !go_on;
        go_on
    }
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
        Self::parse_slice(text.as_bytes())
    }

    /// [`Job::parse`] of the bytes of a file (UTF-8 is checked inside strings, the only place
    /// where a non-ASCII byte may be).
    pub fn parse_slice(text: &[u8]) -> std::result::Result<Self, JobError> {
        Self::check_object(text)?;
        let job: Job = serde_json::from_slice(text)?;
        job.check_parsed(job.sets.len())?;
        Ok(job)
    }

    /// Parses a job from JSON text, handing its sets to `each` in chunks of up to `chunk` (the
    /// first of at most [`FIRST_CHUNK`], so that a receiver starts soon, the next ones twice
    /// the one before, and the file's last chunk in two, its tail of at most [`FIRST_CHUNK`],
    /// so that a receiver has little left once the file's end is read) while the rest of the
    /// file is read (so that planning and evaluation need not wait for the whole
    /// file): `each(method, first, sets)` gets the job as read up to `sets` (fields that come
    /// after `sets` are not known yet and stand at their defaults), the index of the chunk's
    /// first set and the chunk; it returns false to stop. Returns the job without its sets and
    /// their number, checked as [`Job::parse`] checks it, with the same errors (a file that
    /// `parse` refuses is refused here too, and with the same message, whatever chunks were
    /// handed on before the fault was reached). A caller compares the method it was given with
    /// the one returned, to know whether the chunks' method was the job's.
    pub fn parse_streamed(
        text: &[u8],
        chunk: usize,
        each: &mut dyn FnMut(&Job, usize, Vec<SetSpec>) -> bool,
    ) -> std::result::Result<(Self, usize), JobError> {
        use serde::Deserializer as _;
        Self::check_object(text)?;
        let mut stream = SetStream {
            chunk,
            each,
            count: 0,
            stopped: false,
        };
        let mut de = serde_json::Deserializer::from_slice(text);
        let job = de.deserialize_struct(
            "Job",
            JOB_FIELDS,
            JobVisitor {
                stream: Some(&mut stream),
            },
        );
        if stream.stopped {
            return Err(JobError::Stopped);
        }
        let job = job.and_then(|j| de.end().map(|()| j))?;
        job.check_parsed(stream.count)?;
        Ok((job, stream.count))
    }

    /// The job as JSON text, as `gnomon sets` writes it: the method pretty-printed, then the
    /// sets one to a line (each compact). A set is one line to read or diff, and a file of
    /// 100,000 sets is 51 MB instead of the 76 MB of the all-pretty layout, which parses in
    /// three quarters of the time (185 against 242 ms). [`Job::parse`] reads it back exactly.
    pub fn to_json(&self) -> String {
        let method = Job {
            arm: self.arm,
            angles: self.angles,
            tangents: self.tangents.clone(),
            radial: self.radial,
            time: self.time,
            samples: self.samples,
            sets: Vec::new(),
        };
        let pretty = serde_json::to_string_pretty(&method).expect("a job serializes");
        // `sets` is the last field: the method's text ends with its empty array.
        let Some(head) = pretty.strip_suffix("[]\n}") else {
            return serde_json::to_string_pretty(self).expect("a job serializes");
        };
        let mut out = String::with_capacity(head.len() + self.sets.len() * 512);
        out.push_str(head);
        out.push_str("[\n");
        for (k, set) in self.sets.iter().enumerate() {
            out.push_str("    ");
            out.push_str(&serde_json::to_string(set).expect("a set serializes"));
            out.push_str(if k + 1 < self.sets.len() { ",\n" } else { "\n" });
        }
        out.push_str("  ]\n}");
        out
    }

    /// Whether `e` is a streamed parse stopped by its receiver rather than a fault of the file.
    pub fn is_stopped(e: &JobError) -> bool {
        matches!(e, JobError::Stopped)
    }

    /// The job's fields other than `sets` are the same as `other`'s.
    pub fn same_method(&self, other: &Job) -> bool {
        (
            &self.arm,
            self.angles,
            &self.tangents,
            self.radial,
            self.time,
            self.samples,
        ) == (
            &other.arm,
            other.angles,
            &other.tangents,
            other.radial,
            other.time,
            other.samples,
        )
    }

    fn check_object(text: &[u8]) -> std::result::Result<(), JobError> {
        // serde would read a JSON array as a struct's fields in order ("expected struct Arm").
        if !text.trim_ascii_start().starts_with(b"{") {
            return Err(JobError::Shape(
                "a job file is one JSON object: {\"sets\": [{\"theta\": [...], \"phi\": [...], \"l\": [...]}], \
                 ...} with optional arm, angles, tangents, radial, time, samples",
            ));
        }
        Ok(())
    }

    /// What [`Job::parse`] checks after reading: the method, and at least one set.
    fn check_parsed(&self, sets: usize) -> std::result::Result<(), JobError> {
        self.check_method()?;
        if sets == 0 {
            return Err(JobError::Shape(
                "`sets` is empty: a job needs at least one via-point set",
            ));
        }
        Ok(())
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
            (Some(times), TimeSpec::ViaTimes {}) => via.and_then(|v| v.with_times(times.clone())),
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
        self.plan_numbered(sets, 0)
    }

    /// Plans all of [`Job::sets`], which are sets `first..` of a larger job (a chunk of a
    /// streamed parse): a set without an `id` is named by its index in that job.
    pub fn plan_from(&self, first: usize) -> Plan {
        self.plan_numbered(0..self.sets.len(), first)
    }

    /// [`Job::plan_from`] for a batch that is only evaluated (`gnomon eval`): the plan keeps
    /// no inputs ([`Plan::without_inputs`]).
    pub fn plan_from_without_inputs(&self, first: usize) -> Plan {
        self.plan_with(0..self.sets.len(), first, true)
    }

    fn plan_numbered(&self, sets: std::ops::Range<usize>, first: usize) -> Plan {
        self.plan_with(sets, first, false)
    }

    fn plan_with(&self, sets: std::ops::Range<usize>, first: usize, lean: bool) -> Plan {
        Plan::build_parallel_with(&self.arm, sets.len(), lean, |plan, j| {
            let i = sets.start + j;
            let label = self.sets[i].id.map_or(first + i, |id| id as usize);
            match self.via_points(i).and_then(|v| Ok((v, self.rules(i)?))) {
                Ok((via, rules)) => {
                    plan.push_as(label, &via, &rules, self.radial_law(), self.time_law())
                }
                Err(e) => plan.push_invalid_with(label, e.in_set(label), self.sets[i].theta.len()),
            };
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What `Job` would be with `#[derive(Deserialize)]`: the reference for the hand-written
    /// visitor's behaviour and messages.
    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Derived {
        #[serde(default)]
        arm: Arm,
        #[serde(default)]
        angles: Angles,
        #[serde(default)]
        tangents: TangentsSpec,
        #[serde(default)]
        radial: RadialName,
        #[serde(default)]
        time: TimeSpec,
        #[serde(default = "default_samples")]
        samples: usize,
        sets: Vec<SetSpec>,
    }

    const SET: &str = r#"{"theta": [0, 40, 80], "phi": [30, 40, 35], "l": [0.9, 1.0, 0.95]}"#;

    fn texts() -> Vec<String> {
        let sets = |n: usize| vec![SET; n].join(", ");
        vec![
            format!(r#"{{"sets": [{}]}}"#, sets(5)),
            format!(
                r#"{{"samples": 50, "radial": "theta", "sets": [{}], "angles": "deg"}}"#,
                sets(3)
            ),
            format!(r#"{{"sets": [{}], "arm": {{"l2": 0.8}}}}"#, sets(2)),
            format!(r#"{{"sets": [{}], "tangent": "pchip"}}"#, sets(4)),
            format!(r#"{{"sets": [{}], "samples": 5, "samples": 6}}"#, sets(4)),
            format!(r#"{{"sets": [{}], "sets": []}}"#, sets(1)),
            r#"{"samples": 5}"#.to_string(),
            r#"{"sets": "none"}"#.to_string(),
            r#"{"sets": [1, 2]}"#.to_string(),
            format!(
                r#"{{"sets": [{}, {{"theta": [1], "phi": [2], "l": [3], "x": 1}}]}}"#,
                sets(3)
            ),
            format!(r#"{{"sets": [{}, {{"theta": [1], "phi": [2]}}]}}"#, sets(3)),
            format!(r#"{{"sets": [{}]}} trailing"#, sets(3)),
            format!(r#"{{"sets": [{}],}}"#, sets(3)),
            format!(r#"{{"sets": [{}]"#, sets(3)),
            r#"{"arm": null, "sets": []}"#.to_string(),
            r#"{"time": {"law": "warp"}, "sets": []}"#.to_string(),
        ]
    }

    #[test]
    fn the_visitor_reads_and_refuses_what_the_derive_does() {
        for text in texts() {
            let ours = serde_json::from_str::<Job>(&text);
            let derived = serde_json::from_str::<Derived>(&text);
            match (&ours, &derived) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(
                        (
                            &a.arm,
                            a.angles,
                            &a.tangents,
                            a.radial,
                            a.time,
                            a.samples,
                            &a.sets
                        ),
                        (
                            &b.arm,
                            b.angles,
                            &b.tangents,
                            b.radial,
                            b.time,
                            b.samples,
                            &b.sets
                        ),
                        "{text}"
                    );
                }
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{text}"),
                _ => panic!("{text}: ours {ours:?}, derived {derived:?}"),
            }
        }
    }

    /// What a set's coordinates would be read as by a `Vec`'s own visitor.
    #[derive(Debug, PartialEq, Deserialize)]
    struct DerivedCoordinates {
        theta: Vec<f64>,
    }

    #[test]
    fn coordinates_read_and_refuse_what_a_vec_does_at_any_length() {
        let long: Vec<String> = (0..40).map(|i| format!("{}.25e-1", i * 7)).collect();
        for theta in [
            "[]".to_string(),
            "[1]".to_string(),
            "[0.1, 2e3, -7, 1.7976931348623157e308, 5e-324]".to_string(),
            format!("[{}]", long[..16].join(",")),
            format!("[{}]", long[..17].join(",")),
            format!("[{}]", long.join(",")),
            "\"none\"".to_string(),
            "null".to_string(),
            "[1, \"2\"]".to_string(),
            "[1, [2]]".to_string(),
            "[1, 2".to_string(),
            "{\"a\": 1}".to_string(),
        ] {
            let text = format!(r#"{{"theta": {theta}}}"#);
            #[derive(Debug, Deserialize)]
            struct Ours {
                #[serde(deserialize_with = "coordinates")]
                theta: Vec<f64>,
            }
            let ours = serde_json::from_str::<Ours>(&text);
            let derived = serde_json::from_str::<DerivedCoordinates>(&text);
            match (&ours, &derived) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(a.theta, b.theta, "{text}");
                    // Room for 8 from the start (a `Vec`'s visitor grows from none).
                    assert!(a.theta.capacity() >= a.theta.len().max(8), "{text}");
                    if a.theta.len() <= 8 {
                        assert_eq!(a.theta.capacity(), 8, "{text}");
                    }
                }
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{text}"),
                _ => panic!("{text}: ours {ours:?}, derived {derived:?}"),
            }
        }
    }

    #[test]
    fn coordinates_do_not_believe_a_stated_length_beyond_a_mebibyte() {
        // Two values under a claim of usize::MAX: believed, the room asked for would be a
        // capacity overflow (a panic) or an allocation failure (an abort).
        struct Claims(std::vec::IntoIter<f64>);
        impl Iterator for Claims {
            type Item = f64;
            fn next(&mut self) -> Option<f64> {
                self.0.next()
            }
            fn size_hint(&self) -> (usize, Option<usize>) {
                (usize::MAX, Some(usize::MAX))
            }
        }
        let d = serde::de::value::SeqDeserializer::<_, serde::de::value::Error>::new(Claims(
            vec![1.5, 2.5].into_iter(),
        ));
        let values = coordinates(d).expect("two values");
        assert_eq!(values, [1.5, 2.5]);
        assert!(values.capacity() <= (1 << 20) / 8);
    }

    #[test]
    fn a_streamed_parse_hands_on_every_set_in_order_and_fails_as_parse_does() {
        for text in texts() {
            for chunk in [1, 2, 3, 100] {
                let mut got: Vec<SetSpec> = Vec::new();
                let mut firsts = Vec::new();
                let streamed =
                    Job::parse_streamed(text.as_bytes(), chunk, &mut |_, first, sets| {
                        assert!(sets.len() <= chunk && !sets.is_empty());
                        firsts.push(first);
                        got.extend(sets);
                        true
                    });
                match (Job::parse(&text), streamed) {
                    (Ok(whole), Ok((method, count))) => {
                        assert!(whole.same_method(&method), "{text}");
                        assert!(method.sets.is_empty());
                        assert_eq!((count, &got), (whole.sets.len(), &whole.sets), "{text}");
                        let expected: Vec<usize> = (0..count).step_by(chunk).collect();
                        assert_eq!(firsts, expected);
                    }
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{text}"),
                    (a, b) => panic!("{text}: parse {a:?}, streamed {b:?}"),
                }
            }
        }
    }

    #[test]
    fn a_job_written_as_json_reads_back_exactly_one_set_to_a_line() {
        let text = format!(
            r#"{{"samples": 77, "tangents": {{"polar": "clamped", "radial": "pchip"}}, "sets": [{}]}}"#,
            [
                r#"{"theta": [0.1, 0.30000000000000004, 1e-7], "phi": [0.2, 0.3, 0.4], "l": [1, 1.5, 0.9], "polar_tangents": [0.5, -2.5], "id": 12}"#,
                r#"{"theta": [0, 1], "phi": [0.5, 0.6], "l": [1.25, 0.75]}"#,
            ]
            .join(", ")
        );
        let job = Job::parse(&text).unwrap();
        let written = job.to_json();
        assert_eq!(Job::parse(&written).unwrap(), job);
        let set_lines: Vec<&str> = written
            .lines()
            .filter(|l| l.contains("\"theta\""))
            .collect();
        assert_eq!(set_lines.len(), 2, "{written}");
        assert!(set_lines[0]
            .trim_start()
            .starts_with(r#"{"theta":[0.1,0.30000000000000004,1e-7]"#));
        assert!(written.ends_with("  ]\n}"), "{written}");
    }

    #[test]
    fn a_streamed_parse_starts_short_doubles_its_chunks_and_ends_short() {
        let sizes_of = |sets: usize, chunk: usize| {
            let text = format!(r#"{{"sets": [{}]}}"#, vec![SET; sets].join(","));
            let mut sizes = Vec::new();
            Job::parse_streamed(text.as_bytes(), chunk, &mut |_, first, sets| {
                sizes.push((first, sets.len()));
                true
            })
            .unwrap();
            sizes
        };
        // 256, then 512 capped at 300; the last 144 (under 256) are one chunk.
        assert_eq!(sizes_of(700, 300), vec![(0, 256), (256, 300), (556, 144)]);
        // 256, 512, 1024, then 2048s; the last 1160 as 904 and 256.
        assert_eq!(
            sizes_of(5000, 2048),
            vec![
                (0, 256),
                (256, 512),
                (768, 1024),
                (1792, 2048),
                (3840, 904),
                (4744, 256)
            ]
        );
        assert_eq!(FIRST_CHUNK, 256);
    }

    #[test]
    fn a_streamed_chunk_has_the_method_read_before_sets_and_a_receiver_can_stop_it() {
        let text =
            format!(r#"{{"samples": 50, "sets": [{SET}, {SET}, {SET}], "radial": "theta"}}"#);
        let mut methods = Vec::new();
        let (method, _) = Job::parse_streamed(text.as_bytes(), 2, &mut |m, _, _| {
            methods.push((m.samples, m.radial));
            true
        })
        .unwrap();
        // `radial` comes after `sets`: the chunks saw its default, the job has its value.
        assert_eq!(methods, vec![(50, RadialName::Phi); 2]);
        assert_eq!((method.samples, method.radial), (50, RadialName::Theta));
        let stopped = Job::parse_streamed(text.as_bytes(), 1, &mut |_, _, _| false).unwrap_err();
        assert!(Job::is_stopped(&stopped), "{stopped}");
        assert!(!Job::is_stopped(&Job::parse("{\"sets\": 1}").unwrap_err()));
    }
}

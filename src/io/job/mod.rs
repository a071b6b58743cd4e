//! The job file (JSON): arm, method and via-point sets. Unknown fields are rejected, so a typo
//! is an error rather than a silently ignored option; every field but `sets` has a default.
//!
//! By concern: `schema` (the method's and the sets' fields and their defaults), `stream` (the
//! job's deserializer, which can hand the sets on in chunks as they are read), `planning` (a
//! job's sets as via-points, rules, laws and plans); here the job itself, reading and writing it.

mod planning;
mod schema;
mod stream;

/// Why a job file's text is not a job (defined with the other errors, beneath every module).
pub use crate::error::JobError;
pub use schema::{Angles, RadialName, SetSpec, TangentsSpec, TimeSpec};

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Result};
use crate::tangent::TangentRule;
use crate::time::TimeLaw;
use serde::Serialize;
use std::path::Path;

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

    pub(super) fn check_object(text: &[u8]) -> std::result::Result<(), JobError> {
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
    pub(super) fn check_parsed(&self, sets: usize) -> std::result::Result<(), JobError> {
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
}

#[cfg(test)]
mod tests {
    use super::schema::{coordinates, default_samples};
    use super::*;
    use serde::Deserialize;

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
        assert_eq!(stream::FIRST_CHUNK, 256);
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

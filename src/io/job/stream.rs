//! The job's deserializer: a visitor over its fields that can hand the sets on in chunks as they
//! are read (`Job::parse_streamed`), so that planning starts before the file is through.

use super::schema::default_samples;
use super::{Angles, Job, RadialName, SetSpec, TangentsSpec, TimeSpec};
use crate::arm::Arm;
use crate::error::JobError;
use serde::Deserialize;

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
pub(crate) const FIRST_CHUNK: usize = 256;

/// The message of the serde error that unwinds a streamed parse its receiver stopped (never
/// shown: the parse answers [`JobError::Stopped`]).
const STOPPED: &str = "stopped by its receiver";

/// The visitor of a job object; with a stream, `sets` goes to it instead of into the job.
struct JobVisitor<'s, 'a> {
    stream: Option<&'s mut SetStream<'a>>,
}

impl<'de> Deserialize<'de> for Job {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct("Job", JOB_FIELDS, JobVisitor { stream: None })
    }
}

impl<'de> serde::de::Visitor<'de> for JobVisitor<'_, '_> {
    type Value = Job;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("struct Job")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Job, A::Error> {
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

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> serde::de::Visitor<'de> for StreamedSets<'_, '_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        // What a `Vec`'s visitor says, so that a non-array `sets` reads the same.
        f.write_str("a sequence")
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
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
    /// Parses a job from JSON text, handing its sets to `each` in chunks of up to `chunk` (the
    /// first of at most 256 (`FIRST_CHUNK`), so that a receiver starts soon, the next ones twice
    /// the one before, and the file's last chunk in two, its tail of at most 256 (`FIRST_CHUNK`),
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
    ) -> Result<(Self, usize), JobError> {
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

    /// Whether `e` is a streamed parse stopped by its receiver rather than a fault of the file.
    pub fn is_stopped(e: &JobError) -> bool {
        matches!(e, JobError::Stopped)
    }
}

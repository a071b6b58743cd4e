//! Trajectories as ROS 2 messages in MCAP (`.mcap`, the default ROS 2 bag format, which Foxglove
//! and `ros2 bag` open): one topic per set, `/gnomon/set_<id>/joint_states`
//! (`sensor_msgs/msg/JointState`: names theta, phi, l; positions q, velocities q_d, efforts
//! Q1..Q3) and `/gnomon/set_<id>/tip` (`geometry_msgs/msg/PointStamped`, frame `base`), stamped
//! with the sample times from a start instant (`--start-time`, seconds since the Unix epoch; 0 by
//! default, so the stamps are the times themselves). The schemas are the ROS 2 message definitions (`ros2msg`), the
//! messages CDR (little-endian, with its encapsulation header), so no gnomon is needed to read
//! them. Written as the dense rows come, never held whole.

use super::table::{Batch, Column, Kind, TableWriter, Values};
use super::AtomicFile;
use crate::contract::dense;
use crate::error::{GnomonError, InputError, Result};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The ROS 2 definitions a message with a `std_msgs/Header` depends on, as `ros2msg` schemas
/// append them (one macro, so that both schemas below are literals built from it).
macro_rules! header_definitions {
    () => {
        "================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"
    };
}

const JOINT_STATE: &str = concat!(
    "std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
",
    header_definitions!()
);

const POINT_STAMPED: &str = concat!(
    "std_msgs/Header header
geometry_msgs/Point point
",
    header_definitions!(),
    "================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
"
);

#[derive(Clone, Copy, Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Serialize)]
struct Header<'a> {
    stamp: Time,
    frame_id: &'a str,
}

#[derive(Serialize)]
struct JointState<'a> {
    header: Header<'a>,
    name: Vec<&'a str>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

#[derive(Serialize)]
struct Point {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct PointStamped<'a> {
    header: Header<'a>,
    point: Point,
}

/// A dense sample table as MCAP.
pub(crate) struct McapTable {
    path: PathBuf,
    writer: mcap::Writer<AtomicFile>,
    schemas: (u16, u16),
    channels: HashMap<u64, (u16, u16)>,
    sequence: u32,
    start: StartTime,
}

fn mcap_error(path: &Path, e: impl std::fmt::Display) -> GnomonError {
    GnomonError::io(path, std::io::Error::other(e.to_string()))
}

/// The instant of t = 0 of a trajectory written as MCAP, in nanoseconds since the Unix epoch.
/// ROS 2's `builtin_interfaces/Time` holds its seconds in an `int32`, so a start must leave room
/// before 2^31 s (January 2038) for the motion that follows it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StartTime(u64);

impl StartTime {
    /// The latest start accepted: 2^31 s less a day, so a day of motion still stamps.
    const LATEST_NS: u64 = ((1u64 << 31) - 86_400) * 1_000_000_000;

    /// A start in nanoseconds since the Unix epoch.
    pub fn from_nanos(ns: u64) -> Result<Self> {
        if ns > Self::LATEST_NS {
            return Err(GnomonError::Input(InputError::BadOption {
                option: "start-time",
                message: format!(
                    "{} s is past what a ROS 2 stamp holds (int32 seconds, before 2038): give at most {} s",
                    ns as f64 / 1e9,
                    Self::LATEST_NS / 1_000_000_000
                ),
            }));
        }
        Ok(StartTime(ns))
    }

    /// A start in seconds since the Unix epoch (a float's precision: 1 us around today's
    /// epoch seconds; [`StartTime::parse`] reads a decimal exactly).
    pub fn from_secs(secs: f64) -> Result<Self> {
        if !(secs.is_finite() && secs >= 0.0) {
            return Err(GnomonError::Input(InputError::BadOption {
                option: "start-time",
                message: format!(
                    "{secs} s: give a finite time >= 0 (seconds since the Unix epoch)"
                ),
            }));
        }
        Self::from_nanos((secs * 1e9).round().min(u64::MAX as f64) as u64)
    }

    /// Seconds since the Unix epoch as a decimal (`1734520000` or `1734520000.25`), read to
    /// the nanosecond exactly.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || {
            GnomonError::Input(InputError::BadOption {
                option: "start-time",
                message: format!(
                    "`{text}`: give seconds since the Unix epoch, e.g. 1734520000 or 1734520000.25"
                ),
            })
        };
        let (whole, frac) = text.trim().split_once('.').unwrap_or((text.trim(), ""));
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        if !digits(whole) || !(frac.is_empty() || digits(frac)) || frac.len() > 9 {
            return Err(bad());
        }
        let secs: u64 = whole.parse().map_err(|_| bad())?;
        let nanos: u64 = if frac.is_empty() {
            0
        } else {
            format!("{frac:0<9}").parse().map_err(|_| bad())?
        };
        let ns = secs
            .checked_mul(1_000_000_000)
            .and_then(|s| s.checked_add(nanos))
            .ok_or_else(bad)?;
        Self::from_nanos(ns)
    }

    /// The nanoseconds since the Unix epoch.
    pub fn nanos(self) -> u64 {
        self.0
    }

    /// Sample time `t` (s from the start) as a ROS time and as nanoseconds since the epoch
    /// (times before 0 are clamped to the start; the stamp's seconds saturate at int32).
    fn stamp(self, t: f64) -> (Time, u64) {
        let offset = (t.max(0.0) * 1e9).round().min(u64::MAX as f64) as u64;
        let ns = self.0.saturating_add(offset);
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        (
            Time {
                sec,
                nanosec: (ns % 1_000_000_000) as u32,
            },
            ns,
        )
    }
}

impl McapTable {
    pub(crate) fn new(path: &Path, schema: &[Column], start: StartTime) -> Result<Self> {
        let dense_f64 = schema.len() == dense::COUNT + 1
            && schema[0].kind == Kind::U64
            && schema[1..].iter().all(|c| c.kind == Kind::F64);
        if !dense_f64 {
            return Err(GnomonError::Input(InputError::Job {
                path: path.to_path_buf(),
                message: "an .mcap file holds trajectories: dense samples in f64 (`eval --out`), \
                          not summaries or f32 rows"
                    .into(),
            }));
        }
        let file = AtomicFile::create(path)?;
        let mut writer = mcap::Writer::new(file).map_err(|e| mcap_error(path, e))?;
        let joint = writer
            .add_schema(
                "sensor_msgs/msg/JointState",
                "ros2msg",
                JOINT_STATE.as_bytes(),
            )
            .map_err(|e| mcap_error(path, e))?;
        let tip = writer
            .add_schema(
                "geometry_msgs/msg/PointStamped",
                "ros2msg",
                POINT_STAMPED.as_bytes(),
            )
            .map_err(|e| mcap_error(path, e))?;
        Ok(McapTable {
            path: path.to_path_buf(),
            writer,
            schemas: (joint, tip),
            channels: HashMap::new(),
            sequence: 0,
            start,
        })
    }

    fn channels_of(&mut self, set: u64) -> Result<(u16, u16)> {
        if let Some(&c) = self.channels.get(&set) {
            return Ok(c);
        }
        let none = BTreeMap::new();
        let path = self.path.clone();
        let joint = self
            .writer
            .add_channel(
                self.schemas.0,
                &format!("/gnomon/set_{set}/joint_states"),
                "cdr",
                &none,
            )
            .map_err(|e| mcap_error(&path, e))?;
        let tip = self
            .writer
            .add_channel(
                self.schemas.1,
                &format!("/gnomon/set_{set}/tip"),
                "cdr",
                &none,
            )
            .map_err(|e| mcap_error(&path, e))?;
        self.channels.insert(set, (joint, tip));
        Ok((joint, tip))
    }

    fn message(&mut self, channel: u16, time: u64, data: &[u8]) -> Result<()> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        let path = self.path.clone();
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_error(&path, e))
    }
}

fn cdr<T: Serialize>(value: &T) -> Vec<u8> {
    cdr::serialize::<_, _, cdr::CdrLe>(value, cdr::Infinite).expect("a message serializes")
}

impl TableWriter for McapTable {
    fn write(&mut self, batch: &Batch) -> Result<()> {
        let (Values::U64(sets), columns) = (&batch.columns[0], &batch.columns[1..]) else {
            return Ok(());
        };
        let col = |c: usize| match &columns[c] {
            Values::F64(v) => v.as_slice(),
            _ => &[],
        };
        let three =
            |first: usize, k: usize| vec![col(first)[k], col(first + 1)[k], col(first + 2)[k]];
        for (k, &set) in sets.iter().enumerate() {
            let (joint, tip) = self.channels_of(set)?;
            let (time, ns) = self.start.stamp(col(dense::T)[k]);
            let js = JointState {
                header: Header {
                    stamp: time,
                    frame_id: "",
                },
                name: vec!["theta", "phi", "l"],
                position: three(dense::Q, k),
                velocity: three(dense::QD, k),
                effort: three(dense::FORCE, k),
            };
            self.message(joint, ns, &cdr(&js))?;
            let p = three(dense::P, k);
            let ps = PointStamped {
                header: Header {
                    stamp: time,
                    frame_id: "base",
                },
                point: Point {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
            };
            self.message(tip, ns, &cdr(&ps))?;
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        let path = self.path.clone();
        self.writer.finish().map_err(|e| mcap_error(&path, e))?;
        self.writer.into_inner().commit()
    }
}

#[cfg(test)]
mod tests {
    use super::StartTime;

    #[test]
    fn a_start_time_reads_to_the_nanosecond_and_refuses_what_a_stamp_cannot_hold() {
        let ns = |s: &str| StartTime::parse(s).map(StartTime::nanos).ok();
        assert_eq!(ns("1734520000"), Some(1_734_520_000_000_000_000));
        assert_eq!(ns("1734520000.25"), Some(1_734_520_000_250_000_000));
        assert_eq!(ns("0.000000001"), Some(1));
        assert_eq!(ns("1.123456789"), Some(1_123_456_789));
        for bad in ["", "-1", "1e9", ".5", "1.1234567891", "2147483647", "nan"] {
            assert_eq!(ns(bad), None, "{bad:?}");
        }
        // 2^31 s less a day is the latest start.
        assert_eq!(ns("2147397248"), Some(2_147_397_248_000_000_000));
        assert_eq!(ns("2147397249"), None);
        assert!(StartTime::from_secs(f64::NAN).is_err());
        assert!(StartTime::from_secs(-1.0).is_err());
        assert_eq!(StartTime::from_secs(1.5).unwrap().nanos(), 1_500_000_000);
    }

    #[test]
    fn a_stamp_is_the_start_plus_the_sample_time_split_into_seconds_and_nanoseconds() {
        let start = StartTime::parse("100.75").unwrap();
        let (time, ns) = start.stamp(1.5);
        assert_eq!(ns, 102_250_000_000);
        assert_eq!((time.sec, time.nanosec), (102, 250_000_000));
        // Before 0 is the start itself.
        assert_eq!(start.stamp(-3.0).1, start.nanos());
    }
}

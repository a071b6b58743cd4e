//! Trajectories as ROS 2 messages in MCAP (`.mcap`, the default ROS 2 bag format, which Foxglove
//! and `ros2 bag` open): one topic per set, `/gnomon/set_<id>/joint_states`
//! (`sensor_msgs/msg/JointState`: names theta, phi, l; positions q, velocities q_d, efforts
//! Q1..Q3) and `/gnomon/set_<id>/tip` (`geometry_msgs/msg/PointStamped`, frame `base`), stamped
//! with the sample times. The schemas are the ROS 2 message definitions (`ros2msg`), the
//! messages CDR (little-endian, with its encapsulation header), so no gnomon is needed to read
//! them. Written as the dense rows come, never held whole.

use super::table::{Batch, Column, Kind, TableWriter, Values};
use super::AtomicFile;
use crate::contract::dense;
use crate::error::{GnomonError, InputError, Result};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

const JOINT_STATE: &str = "std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

const POINT_STAMPED: &str = "std_msgs/Header header
geometry_msgs/Point point
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
";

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
}

fn mcap_error(path: &Path, e: impl std::fmt::Display) -> GnomonError {
    GnomonError::io(path, std::io::Error::other(e.to_string()))
}

/// A time in s as a ROS time and as nanoseconds (times before 0 or past 2^63 ns are clamped:
/// gnomon's durations are at most 1e9 s).
fn stamp(t: f64) -> (Time, u64) {
    let ns = (t.max(0.0) * 1e9).round().min(u64::MAX as f64) as u64;
    let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
    (
        Time {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        },
        ns,
    )
}

impl McapTable {
    pub(crate) fn new(path: &Path, schema: &[Column]) -> Result<Self> {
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
            let (time, ns) = stamp(col(dense::T)[k]);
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

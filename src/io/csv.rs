//! CSV writers for samples and summaries. Numbers use the shortest representation that
//! round-trips f64 (ryu).

use crate::error::{GnomonError, Result};
use crate::eval::{Sample, Status, Summary, Value};
use std::io::Write;

/// Sample columns, in order (SI units, radians; x, y, z in frame 0; q1..q3 the generalized forces).
pub const SAMPLE_COLUMNS: [&str; 26] = [
    "set", "t", "theta", "phi", "l", "theta_d", "phi_d", "l_d", "theta_dd", "phi_dd", "l_dd", "x",
    "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "q1", "q2", "q3",
];

/// The 25 numbers of a sample after `set`, in [`SAMPLE_COLUMNS`] order.
pub fn sample_values(s: &Sample) -> [f64; 25] {
    let mut out = [0.0; 25];
    out[0] = s.t;
    for (k, v) in [s.q, s.qd, s.qdd, s.p, s.v, s.a, s.j, s.force]
        .iter()
        .enumerate()
    {
        out[1 + 3 * k..4 + 3 * k].copy_from_slice(v);
    }
    out
}

fn csv_err<P: AsRef<std::path::Path>>(path: P) -> impl Fn(csv::Error) -> GnomonError {
    move |e| {
        let io = match e.into_kind() {
            csv::ErrorKind::Io(io) => io,
            other => std::io::Error::other(format!("{other:?}")),
        };
        GnomonError::io(path.as_ref(), io)
    }
}

/// Writes sample rows to any writer.
pub struct SampleWriter<W: Write> {
    csv: csv::Writer<W>,
    path: std::path::PathBuf,
}

impl<W: Write> SampleWriter<W> {
    pub fn new(inner: W, path: &std::path::Path) -> Result<Self> {
        let mut csv = csv::Writer::from_writer(inner);
        csv.write_record(SAMPLE_COLUMNS).map_err(csv_err(path))?;
        Ok(SampleWriter {
            csv,
            path: path.to_path_buf(),
        })
    }

    pub fn write(&mut self, set: usize, samples: &[Sample]) -> Result<()> {
        let mut buf = ryu::Buffer::new();
        let set_field = set.to_string();
        for s in samples {
            self.csv
                .write_field(&set_field)
                .map_err(csv_err(&self.path))?;
            for v in sample_values(s) {
                self.csv
                    .write_field(buf.format(v))
                    .map_err(csv_err(&self.path))?;
            }
            self.csv
                .write_record(None::<&[u8]>)
                .map_err(csv_err(&self.path))?;
        }
        Ok(())
    }

    pub fn into_inner(self) -> Result<W> {
        let path = self.path;
        self.csv
            .into_inner()
            .map_err(|e| GnomonError::io(&path, std::io::Error::other(e.to_string())))
    }
}

/// Summary columns: `set, status`, the numeric fields of [`Summary::fields`], then `message`.
pub fn summary_columns() -> Vec<&'static str> {
    let blank = Summary::invalid(&GnomonError::TooFewSamples { value: 0 });
    let mut cols = vec!["set", "status"];
    cols.extend(blank.fields().iter().map(|(n, _)| *n));
    cols.push("message");
    cols
}

pub struct SummaryWriter<W: Write> {
    csv: csv::Writer<W>,
    path: std::path::PathBuf,
}

impl<W: Write> SummaryWriter<W> {
    pub fn new(inner: W, path: &std::path::Path) -> Result<Self> {
        let mut csv = csv::Writer::from_writer(inner);
        csv.write_record(summary_columns()).map_err(csv_err(path))?;
        Ok(SummaryWriter {
            csv,
            path: path.to_path_buf(),
        })
    }

    pub fn write(&mut self, set: usize, s: &Summary) -> Result<()> {
        let mut buf = ryu::Buffer::new();
        let err = csv_err(&self.path);
        self.csv.write_field(set.to_string()).map_err(&err)?;
        self.csv.write_field(s.status.label()).map_err(&err)?;
        for (_, v) in s.fields() {
            match v {
                Value::Count(c) => self.csv.write_field(c.to_string()),
                Value::Flag(b) => self.csv.write_field(if b { "true" } else { "false" }),
                Value::Real(x) => self.csv.write_field(buf.format(x)),
            }
            .map_err(&err)?;
        }
        let message = match &s.status {
            Status::Ok => "",
            Status::Invalid { message, .. } => message,
        };
        self.csv.write_field(message).map_err(&err)?;
        self.csv.write_record(None::<&[u8]>).map_err(&err)?;
        Ok(())
    }

    pub fn into_inner(self) -> Result<W> {
        let path = self.path;
        self.csv
            .into_inner()
            .map_err(|e| GnomonError::io(&path, std::io::Error::other(e.to_string())))
    }
}

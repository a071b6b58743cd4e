//! Tables of samples and summaries, written as CSV, Parquet or NumPy `.npz` by the output
//! file's extension, batch by batch (never held whole in memory), and always through a
//! temporary file renamed on success, so a failed or interrupted write leaves nothing that
//! looks complete.
//!
//! | extension | layout |
//! | --- | --- |
//! | `.csv` | header row, one row per record; floats in the shortest form that round-trips f64 |
//! | `.parquet` | one column per field (UInt64, Float64, Boolean, Utf8), row groups of 65,536 rows, Snappy |
//! | `.npz` | one `.npy` array per column, named after it (`np.load(f)["energy"]`); text columns become `<name>_code` (uint8, see [`status_code`]) |
//! | `.npy` | one structured array, one field per column (`np.load(f)["energy"]`), the same names and types as `.npz` |

// The writer of a path: defined beside the writers (`crate::io`), named here too.
pub use super::{create, create_stamped, StartTime};
use crate::contract::{dense, SAMPLE_COLUMNS};
use crate::error::{GnomonError, InputError, Result};
use crate::eval::{Sample, Status, Summary, Value};
use std::path::Path;

/// The type of a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Unsigned integers.
    U64,
    /// Floats (NaN: missing).
    F64,
    /// Booleans.
    Bool,
    /// Text.
    Str,
    /// Single-precision floats (dense samples written with `--precision f32`).
    F32,
    /// A list of floats per row (a set's via-points): `list<float64>` in Parquet, `;`-joined in
    /// CSV; not representable in NumPy tables.
    F64List,
}

/// A column: name and type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    /// Its name.
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
}

/// One column's values in a batch.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Unsigned integers.
    U64(Vec<u64>),
    /// Floats (NaN: missing).
    F64(Vec<f64>),
    /// Booleans.
    Bool(Vec<bool>),
    /// Text.
    Str(Vec<String>),
    /// Single-precision floats.
    F32(Vec<f32>),
    /// Lists of floats.
    F64List(Vec<Vec<f64>>),
}

impl Values {
    fn empty(kind: Kind) -> Self {
        match kind {
            Kind::U64 => Values::U64(vec![]),
            Kind::F64 => Values::F64(vec![]),
            Kind::Bool => Values::Bool(vec![]),
            Kind::Str => Values::Str(vec![]),
            Kind::F32 => Values::F32(vec![]),
            Kind::F64List => Values::F64List(vec![]),
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Values::U64(v) => v.len(),
            Values::F64(v) => v.len(),
            Values::Bool(v) => v.len(),
            Values::Str(v) => v.len(),
            Values::F32(v) => v.len(),
            Values::F64List(v) => v.len(),
        }
    }

    /// No values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Rows in columnar form, in the order of a schema.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// One entry per column of the schema.
    pub columns: Vec<Values>,
}

impl Batch {
    /// An empty batch for `schema`.
    pub fn new(schema: &[Column]) -> Self {
        Batch {
            columns: schema.iter().map(|c| Values::empty(c.kind)).collect(),
        }
    }

    /// An empty batch for `schema` with room for `rows` rows (no column grows while they are
    /// pushed).
    pub fn with_capacity(schema: &[Column], rows: usize) -> Self {
        let mut batch = Batch::new(schema);
        for c in &mut batch.columns {
            match c {
                Values::U64(v) => v.reserve(rows),
                Values::F64(v) => v.reserve(rows),
                Values::Bool(v) => v.reserve(rows),
                Values::Str(v) => v.reserve(rows),
                Values::F32(v) => v.reserve(rows),
                Values::F64List(v) => v.reserve(rows),
            }
        }
        batch
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Values::len)
    }
}

/// The summary table: `set`, `status`, the [`Summary::fields`], `message`.
pub fn summary_schema() -> Vec<Column> {
    let blank = Summary::invalid(&GnomonError::Input(InputError::TooFewSamples { value: 0 }));
    let mut cols = vec![
        Column {
            name: "set",
            kind: Kind::U64,
        },
        Column {
            name: "status",
            kind: Kind::Str,
        },
    ];
    cols.extend(blank.fields().iter().map(|(name, v)| Column {
        name,
        kind: match v {
            Value::Count(_) => Kind::U64,
            Value::Flag(_) => Kind::Bool,
            Value::Real(_) => Kind::F64,
            Value::Text(_) => Kind::Str,
        },
    }));
    cols.push(Column {
        name: "message",
        kind: Kind::Str,
    });
    cols
}

/// The via-point columns a sweep's summary rows can carry: `theta`, `phi`, `l` (radians, m).
pub const POINT_COLUMNS: [&str; 3] = ["theta", "phi", "l"];

/// The summary table with the via-points of each set as list columns at the end.
pub fn summary_schema_with_points() -> Vec<Column> {
    let mut cols = summary_schema();
    cols.extend(POINT_COLUMNS.iter().map(|&name| Column {
        name,
        kind: Kind::F64List,
    }));
    cols
}

/// Appends one row's via-points to the list columns of a [`summary_schema_with_points`] batch.
pub fn push_points(batch: &mut Batch, points: [&[f64]; 3]) {
    let n = batch.columns.len();
    for (col, values) in batch.columns[n - 3..].iter_mut().zip(points) {
        if let Values::F64List(v) = col {
            v.push(values.to_vec());
        }
    }
}

/// The sample table with its floats in f32 (half the size; the GPU computes in f32 anyway).
pub fn sample_schema_f32() -> Vec<Column> {
    let mut cols = sample_schema();
    for c in &mut cols[1..] {
        c.kind = Kind::F32;
    }
    cols
}

/// The sample table: `set` and the columns of [`crate::contract::SAMPLE_COLUMNS`].
pub fn sample_schema() -> Vec<Column> {
    let set = Column {
        name: "set",
        kind: Kind::U64,
    };
    std::iter::once(set)
        .chain(SAMPLE_COLUMNS.iter().map(|c| Column {
            name: c.name,
            kind: Kind::F64,
        }))
        .collect()
}

/// Appends one summary row.
pub fn push_summary(batch: &mut Batch, set: u64, s: &Summary) {
    let mut cols = batch.columns.iter_mut();
    if let Some(Values::U64(v)) = cols.next() {
        v.push(set);
    }
    if let Some(Values::Str(v)) = cols.next() {
        v.push(s.status.label().to_string());
    }
    for ((_, value), col) in s.fields().iter().zip(&mut cols) {
        match (value, col) {
            (Value::Count(c), Values::U64(v)) => v.push(*c),
            (Value::Flag(b), Values::Bool(v)) => v.push(*b),
            (Value::Real(x), Values::F64(v)) => v.push(*x),
            (Value::Text(t), Values::Str(v)) => v.push((*t).to_string()),
            _ => unreachable!("summary_schema matches Summary::fields"),
        }
    }
    if let Some(Values::Str(v)) = cols.next() {
        v.push(match &s.status {
            Status::Ok => String::new(),
            Status::Invalid { message, .. } => message.clone(),
        });
    }
}

/// Appends one set's sample rows.
pub fn push_samples(batch: &mut Batch, set: u64, rows: &[Sample]) {
    if let Values::U64(v) = &mut batch.columns[0] {
        v.extend(std::iter::repeat_n(set, rows.len()));
    }
    let field = |r: &Sample, c: usize| bytemuck::cast_ref::<Sample, [f64; dense::COUNT]>(r)[c];
    for (c, col) in batch.columns[1..].iter_mut().enumerate() {
        match col {
            Values::F64(v) => v.extend(rows.iter().map(|r| field(r, c))),
            // Rounded to the nearest f32 (the schema of `sample_schema_f32`).
            Values::F32(v) => v.extend(rows.iter().map(|r| field(r, c) as f32)),
            _ => {}
        }
    }
}

/// The numeric code of a status name in `.npz`/`.npy` output: 0 for `ok`, then the position in
/// [`InputError::KINDS`] plus one; a name not there gets the code of `error`.
pub fn status_code(label: &str) -> u8 {
    if label == "ok" {
        return 0;
    }
    let position = |name: &str| InputError::KINDS.iter().position(|s| *s == name);
    let code = position(label).or_else(|| position("error")).unwrap_or(0);
    (code + 1) as u8
}

/// The numeric code of a text column's value in `.npz`/`.npy` output: [`status_code`] for
/// `status`, the position in [`crate::limits::LIMIT_NAMES`] plus one for `binding` (0: none).
pub fn text_code(column: &str, label: &str) -> u8 {
    if column == "binding" {
        let position = crate::limits::LIMIT_NAMES.iter().position(|n| *n == label);
        return position.map_or(0, |p| p as u8 + 1);
    }
    status_code(label)
}

/// Whether `label` is a status a summary row can have.
pub fn is_status(label: &str) -> bool {
    label == "ok" || InputError::KINDS.contains(&label)
}

/// Output formats, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.csv`.
    Csv,
    /// `.parquet`.
    Parquet,
    /// `.npz`.
    Npz,
    /// `.npy`.
    Npy,
    /// `.mcap`: dense samples as ROS 2 messages (`io::mcap`).
    Mcap,
}

impl Format {
    /// The cargo feature that writes this format.
    pub fn feature(self) -> &'static str {
        match self {
            Format::Csv => "default",
            Format::Parquet => "parquet",
            Format::Npz | Format::Npy => "npy",
            Format::Mcap => "default",
        }
    }

    /// The format of `path`, by its extension.
    pub fn of(path: &Path) -> Result<Format> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Ok(Format::Csv),
            Some("parquet") => Ok(Format::Parquet),
            Some("npz") => Ok(Format::Npz),
            Some("npy") => Ok(Format::Npy),
            Some("mcap") => Ok(Format::Mcap),
            other => Err(GnomonError::Input(InputError::Job {
                path: path.to_path_buf(),
                message: format!(
                    "unknown output format {:?}: use .csv, .parquet, .npz, .npy or .mcap (dense samples)",
                    other.unwrap_or("")
                ),
            })),
        }
    }
}

/// Writes batches of one schema to one file.
pub trait TableWriter: Send {
    /// Appends a batch.
    fn write(&mut self, batch: &Batch) -> Result<()>;
    /// Appends summary rows (a table of [`summary_schema`]): set `labels[i]` with `sums[i]`.
    /// A CSV table formats them straight from the summaries; the others take a batch.
    fn write_summaries(&mut self, labels: &[u64], sums: &[Summary]) -> Result<()> {
        let mut batch = Batch::with_capacity(&summary_schema(), sums.len());
        for (&label, s) in labels.iter().zip(sums) {
            push_summary(&mut batch, label, s);
        }
        self.write(&batch)
    }
    /// Completes the file and moves it into place.
    fn finish(self: Box<Self>) -> Result<()>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_codes_of_earlier_releases_never_change() {
        // The codes 0.1 wrote into .npz/.npy status columns, in order.
        let v01 = [
            "ok",
            "non-finite-input",
            "too-few-via-points",
            "length-mismatch",
            "theta-not-increasing",
            "phi-out-of-range",
            "l-not-positive",
            "periodic-on-open-set",
            "c2-rule-under-radial-phi",
            "tangent-count",
            "tangent-not-finite",
            "non-finite-result",
            "unknown-rule",
            "error",
            "tangents-ignored",
            "duration-out-of-range",
            "singular-spline",
            "out-of-f32-range",
        ];
        for (code, name) in v01.iter().enumerate() {
            assert_eq!(status_code(name) as usize, code, "{name}");
        }
        assert_eq!(status_code("no-such-status"), 13);
        assert!(is_status("too-few-samples") && !is_status("no-such-status"));
    }
}

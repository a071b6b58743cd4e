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

use super::AtomicFile;
use crate::contract::{dense, SAMPLE_COLUMNS};
use crate::error::{GnomonError, Result};
use crate::eval::{Sample, Status, Summary, Value};
use std::io::{BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The type of a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    U64,
    F64,
    Bool,
    Str,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    pub name: &'static str,
    pub kind: Kind,
}

/// One column's values in a batch.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    U64(Vec<u64>),
    F64(Vec<f64>),
    Bool(Vec<bool>),
    Str(Vec<String>),
}

impl Values {
    fn empty(kind: Kind) -> Self {
        match kind {
            Kind::U64 => Values::U64(vec![]),
            Kind::F64 => Values::F64(vec![]),
            Kind::Bool => Values::Bool(vec![]),
            Kind::Str => Values::Str(vec![]),
        }
    }

    pub fn len(&self) -> usize {
        match self {
            Values::U64(v) => v.len(),
            Values::F64(v) => v.len(),
            Values::Bool(v) => v.len(),
            Values::Str(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Rows in columnar form, in the order of a schema.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    pub columns: Vec<Values>,
}

impl Batch {
    pub fn new(schema: &[Column]) -> Self {
        Batch {
            columns: schema.iter().map(|c| Values::empty(c.kind)).collect(),
        }
    }

    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Values::len)
    }
}

/// The summary table: `set`, `status`, the [`Summary::fields`], `message`.
pub fn summary_schema() -> Vec<Column> {
    let blank = Summary::invalid(&GnomonError::TooFewSamples { value: 0 });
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
        },
    }));
    cols.push(Column {
        name: "message",
        kind: Kind::Str,
    });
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
    for (c, col) in batch.columns[1..].iter_mut().enumerate() {
        if let Values::F64(v) = col {
            v.extend(
                rows.iter()
                    .map(|r| bytemuck::cast_ref::<Sample, [f64; dense::COUNT]>(r)[c]),
            );
        }
    }
}

/// Stable numeric codes of the `status` column in `.npz` output: 0 is `ok`, then the error
/// classes of [`GnomonError::kind`] in this order.
/// Codes are appended, never renumbered; an unknown label gets the code of `error`.
pub const STATUS_CODES: [&str; 18] = [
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

pub fn status_code(label: &str) -> u8 {
    STATUS_CODES.iter().position(|s| *s == label).unwrap_or(13) as u8
}

/// Output formats, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Parquet,
    Npz,
    Npy,
}

impl Format {
    pub fn of(path: &Path) -> Result<Format> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Ok(Format::Csv),
            Some("parquet") => Ok(Format::Parquet),
            Some("npz") => Ok(Format::Npz),
            Some("npy") => Ok(Format::Npy),
            other => Err(GnomonError::Job {
                path: path.to_path_buf(),
                message: format!(
                    "unknown output format {:?}: use .csv, .parquet, .npz or .npy",
                    other.unwrap_or("")
                ),
            }),
        }
    }
}

/// Writes batches of one schema to one file.
pub trait TableWriter {
    fn write(&mut self, batch: &Batch) -> Result<()>;
    /// Completes the file and moves it into place.
    fn finish(self: Box<Self>) -> Result<()>;
}

/// A writer for `path`, its format chosen by the extension.
pub fn create(path: &Path, schema: &[Column]) -> Result<Box<dyn TableWriter>> {
    Ok(match Format::of(path)? {
        Format::Csv => Box::new(CsvTable::new(path, schema)?),
        Format::Parquet => Box::new(ParquetTable::new(path, schema)?),
        Format::Npz => Box::new(NpzTable::new(path, schema)?),
        Format::Npy => Box::new(NpyTable::new(path, schema)?),
    })
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> GnomonError + '_ {
    move |e| GnomonError::io(path, e)
}

// ---- CSV ----

pub struct CsvTable {
    csv: csv::Writer<AtomicFile>,
    path: PathBuf,
}

impl CsvTable {
    pub fn new(path: &Path, schema: &[Column]) -> Result<Self> {
        let mut csv = csv::Writer::from_writer(AtomicFile::create(path)?);
        csv.write_record(schema.iter().map(|c| c.name))
            .map_err(|e| csv_error(path, e))?;
        Ok(CsvTable {
            csv,
            path: path.to_path_buf(),
        })
    }
}

fn csv_error(path: &Path, e: csv::Error) -> GnomonError {
    match e.into_kind() {
        csv::ErrorKind::Io(io) => GnomonError::io(path, io),
        other => GnomonError::io(path, std::io::Error::other(format!("{other:?}"))),
    }
}

/// Writes the rows of `batch` as CSV records.
pub fn write_csv_rows<W: Write>(csv: &mut csv::Writer<W>, batch: &Batch) -> csv::Result<()> {
    let mut buf = ryu::Buffer::new();
    for r in 0..batch.rows() {
        for col in &batch.columns {
            match col {
                Values::U64(v) => csv.write_field(v[r].to_string())?,
                // NaN only stands for a missing value (an invalid set's figures): empty.
                Values::F64(v) if v[r].is_nan() => csv.write_field("")?,
                Values::F64(v) => csv.write_field(buf.format(v[r]))?,
                Values::Bool(v) => csv.write_field(if v[r] { "true" } else { "false" })?,
                Values::Str(v) => csv.write_field(&v[r])?,
            }
        }
        csv.write_record(None::<&[u8]>)?;
    }
    Ok(())
}

impl TableWriter for CsvTable {
    fn write(&mut self, batch: &Batch) -> Result<()> {
        write_csv_rows(&mut self.csv, batch).map_err(|e| csv_error(&self.path, e))
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let path = self.path;
        self.csv
            .into_inner()
            .map_err(|e| GnomonError::io(&path, std::io::Error::other(e.to_string())))?
            .commit()
    }
}

// ---- Parquet ----

pub struct ParquetTable {
    writer: parquet::arrow::ArrowWriter<AtomicFile>,
    schema: Arc<arrow_schema::Schema>,
    path: PathBuf,
}

fn arrow_schema(schema: &[Column]) -> Arc<arrow_schema::Schema> {
    use arrow_schema::{DataType, Field};
    Arc::new(arrow_schema::Schema::new(
        schema
            .iter()
            .map(|c| {
                let t = match c.kind {
                    Kind::U64 => DataType::UInt64,
                    Kind::F64 => DataType::Float64,
                    Kind::Bool => DataType::Boolean,
                    Kind::Str => DataType::Utf8,
                };
                // Floats are nullable: an invalid set's figures are null, not 0.
                Field::new(c.name, t, c.kind == Kind::F64)
            })
            .collect::<Vec<_>>(),
    ))
}

impl ParquetTable {
    pub fn new(path: &Path, schema: &[Column]) -> Result<Self> {
        let arrow = arrow_schema(schema);
        let props = parquet::file::properties::WriterProperties::builder()
            .set_max_row_group_row_count(Some(65_536))
            .set_compression(parquet::basic::Compression::SNAPPY)
            .build();
        let writer = parquet::arrow::ArrowWriter::try_new(
            AtomicFile::create(path)?,
            arrow.clone(),
            Some(props),
        )
        .map_err(|e| parquet_error(path, e))?;
        Ok(ParquetTable {
            writer,
            schema: arrow,
            path: path.to_path_buf(),
        })
    }
}

fn parquet_error(path: &Path, e: impl std::fmt::Display) -> GnomonError {
    GnomonError::io(path, std::io::Error::other(e.to_string()))
}

impl TableWriter for ParquetTable {
    fn write(&mut self, batch: &Batch) -> Result<()> {
        use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
        let arrays: Vec<ArrayRef> = batch
            .columns
            .iter()
            .map(|c| -> ArrayRef {
                match c {
                    Values::U64(v) => Arc::new(UInt64Array::from(v.clone())),
                    Values::F64(v) => Arc::new(Float64Array::from_iter(
                        v.iter().map(|&x| (!x.is_nan()).then_some(x)),
                    )),
                    Values::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
                    Values::Str(v) => Arc::new(StringArray::from(v.clone())),
                }
            })
            .collect();
        let rb = arrow_array::RecordBatch::try_new(self.schema.clone(), arrays)
            .map_err(|e| parquet_error(&self.path, e))?;
        self.writer
            .write(&rb)
            .map_err(|e| parquet_error(&self.path, e))
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let path = self.path;
        self.writer
            .into_inner()
            .map_err(|e| parquet_error(&path, e))?
            .commit()
    }
}

// ---- NumPy .npz ----

/// Spills each column to a raw temporary file while batches come in; `finish` writes one
/// `.npy` per column into the zip (the row count is known only then).
pub struct NpzTable {
    path: PathBuf,
    schema: Vec<Column>,
    spills: Vec<BufWriter<std::fs::File>>,
    _dir: tempfile::TempDir,
    _registered: super::Registered,
    rows: u64,
}

impl NpzTable {
    pub fn new(path: &Path, schema: &[Column]) -> Result<Self> {
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let dir = tempfile::Builder::new()
            .prefix(".gnomon-npz-")
            .tempdir_in(parent)
            .map_err(io_err(path))?;
        let spills = (0..schema.len())
            .map(|i| std::fs::File::create(dir.path().join(format!("{i}.raw"))).map(BufWriter::new))
            .collect::<std::io::Result<Vec<_>>>()
            .map_err(io_err(path))?;
        Ok(NpzTable {
            path: path.to_path_buf(),
            schema: schema.to_vec(),
            spills,
            _registered: super::Registered::new(dir.path()),
            _dir: dir,
            rows: 0,
        })
    }
}

impl TableWriter for NpzTable {
    fn write(&mut self, batch: &Batch) -> Result<()> {
        for (col, w) in batch.columns.iter().zip(&mut self.spills) {
            let r = match col {
                Values::U64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
                Values::F64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
                Values::Bool(v) => v.iter().try_for_each(|x| w.write_all(&[*x as u8])),
                Values::Str(v) => v.iter().try_for_each(|x| w.write_all(&[status_code(x)])),
            };
            r.map_err(io_err(&self.path))?;
        }
        self.rows += batch.rows() as u64;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let NpzTable {
            path,
            schema,
            spills,
            _dir,
            _registered,
            rows,
        } = *self;
        let err = io_err(&path);
        let mut zip = zip::ZipWriter::new(AtomicFile::create(&path)?);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .large_file(true);
        for ((col, spill), i) in schema.iter().zip(spills).zip(0..) {
            // Text columns (status, message) are stored as status codes; the message
            // column is left out of .npz (it is in .csv and .parquet).
            if col.name == "message" {
                continue;
            }
            let mut file = spill.into_inner().map_err(|e| err(e.into_error()))?;
            file.flush().map_err(&err)?;
            drop(file);
            let mut raw = std::io::BufReader::new(
                std::fs::File::open(_dir.path().join(format!("{i}.raw"))).map_err(&err)?,
            );
            let name = match col.kind {
                Kind::Str => format!("{}_code.npy", col.name),
                _ => format!("{}.npy", col.name),
            };
            zip.start_file(name, options)
                .map_err(|e| err(std::io::Error::other(e)))?;
            write_npy(&mut zip, col.kind, rows, &mut raw).map_err(&err)?;
        }
        zip.finish()
            .map_err(|e| err(std::io::Error::other(e)))?
            .commit()
    }
}

/// One `.npy` of `rows` values of `kind` read back from its raw little-endian spill.
fn write_npy<W: Write, R: Read>(
    out: &mut W,
    kind: Kind,
    rows: u64,
    raw: &mut R,
) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    let shape = [rows];
    macro_rules! column {
        ($t:ty, $n:expr, $from:expr) => {{
            let mut w = npyz::WriteOptions::<$t>::new()
                .default_dtype()
                .shape(&shape)
                .writer(&mut *out)
                .begin_nd()?;
            let mut buf = [0u8; $n];
            for _ in 0..rows {
                raw.read_exact(&mut buf)?;
                w.push(&$from(buf))?;
            }
            w.finish()
        }};
    }
    match kind {
        Kind::U64 => column!(u64, 8, u64::from_le_bytes),
        Kind::F64 => column!(f64, 8, f64::from_le_bytes),
        Kind::Bool => column!(bool, 1, |b: [u8; 1]| b[0] != 0),
        Kind::Str => column!(u8, 1, |b: [u8; 1]| b[0]),
    }
}

// ---- NumPy .npy (structured) ----

/// Rows are laid out little-endian in field order and spilled to a temporary file; `finish`
/// writes the header (npyz, record dtype) and the rows, the row count being known then.
pub struct NpyTable {
    path: PathBuf,
    dtype: npyz::DType,
    /// (column index, byte width) of the stored columns; `message` is not stored.
    layout: Vec<(usize, usize)>,
    spill: BufWriter<tempfile::NamedTempFile>,
    _registered: super::Registered,
    rows: u64,
}

/// npy field of a column: name and type string.
fn npy_field(c: &Column) -> Option<(String, &'static str, usize)> {
    match c.kind {
        Kind::U64 => Some((c.name.to_string(), "<u8", 8)),
        Kind::F64 => Some((c.name.to_string(), "<f8", 8)),
        Kind::Bool => Some((c.name.to_string(), "|b1", 1)),
        Kind::Str if c.name == "message" => None,
        Kind::Str => Some((format!("{}_code", c.name), "|u1", 1)),
    }
}

impl NpyTable {
    pub fn new(path: &Path, schema: &[Column]) -> Result<Self> {
        let mut descr = String::from("[");
        let mut layout = vec![];
        for (i, c) in schema.iter().enumerate() {
            if let Some((name, ty, width)) = npy_field(c) {
                descr.push_str(&format!("('{name}', '{ty}'), "));
                layout.push((i, width));
            }
        }
        descr.push(']');
        let dtype = npyz::DType::parse(&descr).map_err(io_err(path))?;
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let spill = tempfile::Builder::new()
            .prefix(".gnomon-npy-")
            .tempfile_in(parent)
            .map_err(io_err(path))?;
        Ok(NpyTable {
            path: path.to_path_buf(),
            dtype,
            layout,
            _registered: super::Registered::new(spill.path()),
            spill: BufWriter::new(spill),
            rows: 0,
        })
    }
}

impl TableWriter for NpyTable {
    fn write(&mut self, batch: &Batch) -> Result<()> {
        let err = io_err(&self.path);
        for r in 0..batch.rows() {
            for &(c, _) in &self.layout {
                let w = &mut self.spill;
                match &batch.columns[c] {
                    Values::U64(v) => w.write_all(&v[r].to_le_bytes()),
                    Values::F64(v) => w.write_all(&v[r].to_le_bytes()),
                    Values::Bool(v) => w.write_all(&[v[r] as u8]),
                    Values::Str(v) => w.write_all(&[status_code(&v[r])]),
                }
                .map_err(&err)?;
            }
        }
        self.rows += batch.rows() as u64;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        use npyz::WriterBuilder;
        let NpyTable {
            path,
            dtype,
            layout,
            spill,
            _registered,
            rows,
        } = *self;
        let err = io_err(&path);
        let spill = spill.into_inner().map_err(|e| err(e.into_error()))?;
        let mut raw = std::io::BufReader::new(spill.reopen().map_err(&err)?);
        let width: usize = layout.iter().map(|&(_, w)| w).sum();
        let mut out = AtomicFile::create(&path)?;
        {
            let mut w = npyz::WriteOptions::<RecordBytes>::new()
                .dtype(dtype)
                .shape(&[rows])
                .writer(&mut out)
                .begin_nd()
                .map_err(&err)?;
            let mut row = RecordBytes(vec![0u8; width]);
            for _ in 0..rows {
                raw.read_exact(&mut row.0).map_err(&err)?;
                w.push(&row).map_err(&err)?;
            }
            w.finish().map_err(&err)?;
        }
        out.commit()
    }
}

/// One record already laid out in its dtype's byte order.
struct RecordBytes(Vec<u8>);

struct RecordWriter;

impl npyz::TypeWrite for RecordWriter {
    type Value = RecordBytes;
    fn write_one<W: Write>(&self, mut writer: W, value: &RecordBytes) -> std::io::Result<()> {
        writer.write_all(&value.0)
    }
}

impl npyz::Serialize for RecordBytes {
    type TypeWriter = RecordWriter;
    fn writer(dtype: &npyz::DType) -> std::result::Result<RecordWriter, npyz::DTypeError> {
        match dtype {
            npyz::DType::Record(_) => Ok(RecordWriter),
            _ => Err(npyz::DTypeError::custom("a record dtype is needed")),
        }
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.seek_inner(pos)
    }
}

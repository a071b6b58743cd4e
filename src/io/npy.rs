//! NumPy tables: `.npz` (one `.npy` a column) and `.npy` (one structured array). Columns are
//! spilled to temporary files while rows arrive, since a `.npy` header needs the row count.

use super::table::text_code;
use super::table::{Batch, Column, Kind, TableWriter, Values};
use super::{io_err, AtomicFile};
use crate::error::{GnomonError, OutputError, Result};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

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
    /// Starts the table at `path` (through temporary files).
    pub fn new(path: &Path, schema: &[Column]) -> Result<Self> {
        refuse_lists(path, schema)?;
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
        for ((col, w), column) in batch.columns.iter().zip(&mut self.spills).zip(&self.schema) {
            let r = match col {
                Values::U64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
                Values::F64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
                Values::Bool(v) => v.iter().try_for_each(|x| w.write_all(&[*x as u8])),
                Values::Str(v) => v
                    .iter()
                    .try_for_each(|x| w.write_all(&[text_code(column.name, x)])),
                Values::F32(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
                Values::F64List(_) => unreachable!("refused by NpzTable::new"),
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
            zip.start_file(name, options).map_err(zip_err(&path))?;
            write_npy(&mut zip, col.kind, rows, &mut raw).map_err(&err)?;
        }
        zip.finish().map_err(zip_err(&path))?.commit()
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
        Kind::F32 => column!(f32, 4, f32::from_le_bytes),
        Kind::F64List => unreachable!("refused by NpzTable::new"),
    }
}

// ---- NumPy .npy (structured) ----

/// Rows are laid out little-endian in field order and spilled to a temporary file; `finish`
/// writes the header (npyz, record dtype) and the rows, the row count being known then.
pub struct NpyTable {
    path: PathBuf,
    dtype: npyz::DType,
    /// (column index, byte width) of the stored columns; `message` is not stored.
    layout: Vec<(usize, usize, &'static str)>,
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
        Kind::F32 => Some((c.name.to_string(), "<f4", 4)),
        Kind::F64List => None, // refused by NpyTable::new
    }
}

impl NpyTable {
    /// Starts the table at `path` (through temporary files).
    pub fn new(path: &Path, schema: &[Column]) -> Result<Self> {
        refuse_lists(path, schema)?;
        let mut descr = String::from("[");
        let mut layout = vec![];
        for (i, c) in schema.iter().enumerate() {
            if let Some((name, ty, width)) = npy_field(c) {
                descr.push_str(&format!("('{name}', '{ty}'), "));
                layout.push((i, width, c.name));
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
            for &(c, _, name) in &self.layout {
                let w = &mut self.spill;
                match &batch.columns[c] {
                    Values::U64(v) => w.write_all(&v[r].to_le_bytes()),
                    Values::F64(v) => w.write_all(&v[r].to_le_bytes()),
                    Values::Bool(v) => w.write_all(&[v[r] as u8]),
                    Values::Str(v) => w.write_all(&[text_code(name, &v[r])]),
                    Values::F32(v) => w.write_all(&v[r].to_le_bytes()),
                    Values::F64List(_) => unreachable!("refused by NpyTable::new"),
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
        let width: usize = layout.iter().map(|&(_, w, _)| w).sum();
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

fn zip_err(path: &Path) -> impl Fn(zip::result::ZipError) -> GnomonError + '_ {
    move |e| {
        OutputError::Zip {
            path: path.to_path_buf(),
            source: std::sync::Arc::new(e),
        }
        .into()
    }
}

/// NumPy tables hold fixed-size fields: list columns (via-points) are refused up front.
fn refuse_lists(path: &Path, schema: &[Column]) -> Result<()> {
    match schema.iter().find(|c| c.kind == Kind::F64List) {
        Some(c) => Err(crate::error::InputError::Job {
            path: path.to_path_buf(),
            message: format!(
                "column `{}` holds lists (the via-points), which .npy/.npz cannot: use .parquet or .csv, or leave the points out (sweep --no-points, merge --no-points)",
                c.name
            ),
        }
        .into()),
        None => Ok(()),
    }
}

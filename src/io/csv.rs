//! CSV tables: a header row, one record a row; floats in the shortest form that round-trips
//! f64, a missing value (NaN) empty.

use super::table::{Batch, Column, TableWriter, Values};
use super::AtomicFile;
use crate::error::{GnomonError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A CSV table being written.
pub struct CsvTable {
    csv: csv::Writer<AtomicFile>,
    path: PathBuf,
}

impl CsvTable {
    /// Starts the table at `path` (through a temporary file) with its header.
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
    GnomonError::csv(path, e)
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
                Values::F32(v) if v[r].is_nan() => csv.write_field("")?,
                Values::F32(v) => csv.write_field(buf.format(v[r]))?,
                Values::F64List(v) => {
                    let joined = v[r]
                        .iter()
                        .map(|&x| buf.format(x).to_string())
                        .collect::<Vec<_>>()
                        .join(";");
                    csv.write_field(joined)?;
                }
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
            .map_err(|e| GnomonError::io(&path, e.into_error()))?
            .commit()
    }
}

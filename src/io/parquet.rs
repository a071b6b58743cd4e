//! Parquet tables: one column per field (UInt64, Float64 nullable, Boolean, Utf8), row groups of
//! 65,536 rows, Snappy.

use super::table::{Batch, Column, Kind, TableWriter, Values};
use super::AtomicFile;
use crate::error::{GnomonError, OutputError, Result};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A Parquet table being written.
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
    /// Starts the table at `path` (through a temporary file).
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

fn parquet_error(path: &Path, e: parquet::errors::ParquetError) -> GnomonError {
    OutputError::Parquet {
        path: path.to_path_buf(),
        source: Arc::new(e),
    }
    .into()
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
            .map_err(|e| parquet_error(&self.path, e.into()))?;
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

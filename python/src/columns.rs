//! Results as Python sees them: tables as dicts of NumPy arrays that own the Rust buffers
//! they were filled in, evaluated chunk by chunk with the GIL released and a check for
//! signals between chunks (Ctrl-C raises `KeyboardInterrupt` within one chunk).

use crate::args::text_array;
use crate::errors::to_py;
use gnomon::contract::{dense, SAMPLE_COLUMNS};
use gnomon::error::InputError as RsInputError;
use gnomon::eval::Sample;
use gnomon::io::table::{self, Batch, Values};
use gnomon::{Evaluator, GnomonError, Plan};
use numpy::PyArray1;
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Sets evaluated between two checks for signals (about 10 ms of work on one core at 1,000
/// samples a set for summaries).
pub const CHUNK_SETS: usize = 4096;

/// One table's columns as a dict of NumPy arrays (text columns as arrays of str).
pub fn batch_to_dict<'py>(
    py: Python<'py>,
    schema: &[table::Column],
    batch: Batch,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (col, values) in schema.iter().zip(batch.columns) {
        match values {
            Values::U64(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::F64(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::Bool(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::Str(v) => dict.set_item(col.name, text_array(py, v)?)?,
            Values::F32(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::F64List(v) => {
                let arrays: Vec<_> = v.into_iter().map(|l| PyArray1::from_vec(py, l)).collect();
                dict.set_item(col.name, PyList::new(py, arrays)?)?;
            }
        }
    }
    Ok(dict)
}

/// Summaries of `sets` of `plan`, chunk by chunk with the GIL released, as a dict.
pub fn summaries_dict<'py>(
    py: Python<'py>,
    evaluator: &Evaluator,
    plan: &Plan,
    sets: &[usize],
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let schema = table::summary_schema();
    let mut batch = Batch::new(&schema);
    // Chunk i's rows go into the table on a second thread while chunk i + 1 is evaluated (in
    // turn, the table work left the cores idle for 7% of a large call); a call of one chunk
    // spawns no thread.
    let mut previous: Option<(&[usize], Vec<gnomon::eval::Summary>)> = None;
    for chunk in sets.chunks(CHUNK_SETS) {
        let done = previous.take();
        let rows = &mut batch;
        let sums = py
            .detach(|| match done {
                None => evaluator.summaries_of(plan, chunk, samples),
                Some((done_chunk, done_sums)) => std::thread::scope(|scope| {
                    let writer =
                        scope.spawn(move || push_summaries(rows, plan, done_chunk, &done_sums));
                    let sums = evaluator.summaries_of(plan, chunk, samples);
                    if let Err(panic) = writer.join() {
                        std::panic::resume_unwind(panic);
                    }
                    sums
                }),
            })
            .map_err(|e| to_py(py, e))?;
        previous = Some((chunk, sums));
        py.check_signals()?;
    }
    if let Some((chunk, sums)) = previous {
        push_summaries(&mut batch, plan, chunk, &sums);
    }
    batch_to_dict(py, &schema, batch)
}

/// The rows of `sums`, the summaries of `chunk`'s sets, appended to `batch`.
fn push_summaries(batch: &mut Batch, plan: &Plan, chunk: &[usize], sums: &[gnomon::eval::Summary]) {
    for (&set, s) in chunk.iter().zip(sums) {
        table::push_summary(batch, plan.label(set) as u64, s);
    }
}

/// Dense samples of `sets` of `plan`, set-major, one 1-D array per column (`set` and the
/// sample columns), filled chunk by chunk with the GIL released.
pub fn samples_dict<'py>(
    py: Python<'py>,
    evaluator: &Evaluator,
    plan: &Plan,
    sets: &[usize],
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    if samples < 2 {
        return Err(to_py(
            py,
            RsInputError::TooFewSamples { value: samples }.into(),
        ));
    }
    plan.check_sets(sets).map_err(|e| to_py(py, e))?;
    let total = sets.len().checked_mul(samples).ok_or_else(|| {
        to_py(
            py,
            GnomonError::OutOfMemory {
                bytes: usize::MAX,
                what: "sample columns",
            },
        )
    })?;
    let mut set_col: Vec<u64> = Vec::new();
    let mut cols: Vec<Vec<f64>> = (0..dense::COUNT).map(|_| Vec::new()).collect();
    let reserved = set_col.try_reserve_exact(total).is_ok()
        && cols.iter_mut().all(|c| c.try_reserve_exact(total).is_ok());
    if !reserved {
        return Err(PyMemoryError::new_err(format!(
            "{total} samples of {} columns do not fit in memory",
            dense::COUNT + 1
        )));
    }
    let per_chunk = (CHUNK_SETS * 1000 / samples).clamp(1, CHUNK_SETS);
    // Fallible, as the columns are: a chunk of one long set is samples x 200 bytes, which a
    // plain allocation would abort the interpreter on failing to get.
    let room = per_chunk.min(sets.len()) * samples;
    let mut rows: Vec<Sample> = Vec::new();
    if rows.try_reserve_exact(room).is_err() {
        return Err(PyMemoryError::new_err(format!(
            "{room} samples of working memory ({} MB) do not fit in memory",
            (room * std::mem::size_of::<Sample>()) >> 20
        )));
    }
    rows.resize(room, Sample::default());
    for chunk in sets.chunks(per_chunk) {
        let rows = &mut rows[..chunk.len() * samples];
        py.detach(|| -> gnomon::Result<()> {
            // A set that fails has NaN rows (never zeros, which read as a motion); its error
            // is its summary's status.
            let outcomes = evaluator.samples_into(plan, chunk, samples, rows)?;
            for ((&set, set_rows), failed) in
                chunk.iter().zip(rows.chunks(samples)).zip(outcomes.iter())
            {
                set_col.extend(std::iter::repeat_n(plan.label(set) as u64, samples));
                for (c, col) in cols.iter_mut().enumerate() {
                    if failed.is_some() {
                        col.extend(std::iter::repeat_n(f64::NAN, samples));
                        continue;
                    }
                    col.extend(
                        set_rows
                            .iter()
                            .map(|r| bytemuck::cast_ref::<Sample, [f64; dense::COUNT]>(r)[c]),
                    );
                }
            }
            Ok(())
        })
        .map_err(|e| to_py(py, e))?;
        py.check_signals()?;
    }
    let dict = PyDict::new(py);
    dict.set_item("set", PyArray1::from_vec(py, set_col))?;
    for (col, values) in SAMPLE_COLUMNS.iter().zip(cols) {
        dict.set_item(col.name, PyArray1::from_vec(py, values))?;
    }
    Ok(dict)
}

/// The dense samples of every valid set of `plan` into the table at `path` (any format of
/// `eval --out`, `.mcap` included), set by set; committed only when all are written.
pub fn write_samples(
    evaluator: &Evaluator,
    plan: &Plan,
    samples: usize,
    path: &std::path::Path,
    start: table::StartTime,
) -> gnomon::Result<()> {
    let schema = table::sample_schema();
    let mut w = table::create_stamped(path, &schema, start)?;
    let mut rows = vec![Sample::default(); samples];
    for set in 0..plan.len() {
        if plan.status(set).is_some() {
            continue;
        }
        evaluator
            .samples_into(plan, &[set], samples, &mut rows)?
            .check()?;
        let mut batch = Batch::with_capacity(&schema, samples);
        table::push_samples(&mut batch, plan.label(set) as u64, &rows);
        w.write(&batch)?;
    }
    w.finish()
}

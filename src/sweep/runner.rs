//! Running a sweep: planning chunk i+1 while chunk i is evaluated, appending each finished
//! chunk to the partial file, and converting it into the output when every set is done.

use super::partial::{identity_path, io, partial_path, push_record, recover};
use super::rank::{Ranked, Ranking, TopK};
use super::Sweep;
use crate::error::{GnomonError, InputError, Result};
use crate::evaluator::Evaluator;
use crate::io::table::{self, Batch};
use crate::plan::Plan;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// How a run ended.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    /// All sets done; the output is in place. `resumed` of the rows came from an earlier run.
    Complete {
        /// Rows written.
        rows: u64,
        /// Of them, rows from an earlier run.
        resumed: u64,
    },
    /// Stopped (Ctrl-C) after `rows` rows; the partial file holds them.
    Interrupted {
        /// Rows in the partial file.
        rows: u64,
        /// The partial file.
        partial: PathBuf,
    },
}

/// How to run a sweep.
pub struct RunOptions<'a> {
    /// Continue a partial file instead of refusing it.
    pub resume: bool,
    /// Sets per chunk (the unit of progress and of durability).
    pub chunk: usize,
    /// Set by a Ctrl-C handler: stop after the current chunk.
    pub interrupted: &'a AtomicBool,
    /// Called with the number of rows done after each chunk.
    pub progress: &'a mut dyn FnMut(u64),
    /// Stop as if interrupted after this many chunks (tests).
    pub stop_after_chunks: Option<usize>,
}

/// Runs (or resumes) a sweep into `out`; returns how it ended and, when complete and `top` is
/// given, the best rows it asks for.
pub fn run(
    sweep: &Sweep,
    evaluator: &Evaluator,
    out: &Path,
    opts: RunOptions<'_>,
    top: Option<&TopK>,
) -> Result<(Outcome, Vec<Ranked>)> {
    table::Format::of(out)?;
    let schema = if sweep.points {
        table::summary_schema_with_points()
    } else {
        table::summary_schema()
    };
    let header = schema.iter().map(|c| c.name).collect::<Vec<_>>().join(",");
    if let Some(top) = top {
        top.column(&schema, out)?;
    }
    let partial = partial_path(out);
    let identity = identity_path(out);
    let me = serde_json::to_string_pretty(&sweep.identity()).expect("a sweep serializes");
    let done = if partial.exists() {
        if !opts.resume {
            return Err(GnomonError::Input(InputError::Job {
                path: partial.clone(),
                message: "a partial sweep is here: add --resume to continue it, or remove it"
                    .into(),
            }));
        }
        let theirs = std::fs::read_to_string(&identity).map_err(io(&identity))?;
        if theirs != me {
            let field = super::partial::first_difference(&theirs, &me);
            return Err(GnomonError::Input(InputError::Job {
                path: partial.clone(),
                message: format!(
                    "it belongs to a different sweep: its {field} differs from this run's \
                     (remove it to start over, or run the sweep it belongs to)"
                ),
            }));
        }
        recover(&partial, sweep, &schema)?
    } else {
        std::fs::write(&identity, &me).map_err(io(&identity))?;
        let mut f = std::fs::File::create(&partial).map_err(io(&partial))?;
        writeln!(f, "{header}").map_err(io(&partial))?;
        f.sync_all().map_err(io(&partial))?;
        0
    };
    (opts.progress)(done);

    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&partial)
        .map_err(io(&partial))?;
    let mut rows = done;
    // Two stages: a thread plans chunk i+1 while chunk i is evaluated and written, so the
    // host's share of a GPU sweep overlaps the device's. Indices are made chunk by chunk, so
    // memory stays bounded however many sets the sweep has. Dropping the receiver stops it.
    let chunk = opts.chunk.max(1).min(sweep.chunk_cap());
    let stopped = std::thread::scope(|scope| -> Result<bool> {
        let (tx, planned) = std::sync::mpsc::sync_channel::<(Vec<u64>, Plan)>(1);
        scope.spawn(move || {
            let mut pending = sweep.indices().skip(done as usize).peekable();
            while pending.peek().is_some() {
                let ids: Vec<u64> = pending.by_ref().take(chunk).collect();
                let plan = sweep.plan(&ids);
                if tx.send((ids, plan)).is_err() {
                    break;
                }
            }
        });
        for (n, (ids, plan)) in planned.into_iter().enumerate() {
            if opts.interrupted.load(Ordering::SeqCst) || opts.stop_after_chunks == Some(n) {
                return Ok(true);
            }
            let sums = evaluator.summaries(&plan, sweep.samples)?;
            let mut batch = Batch::new(&schema);
            for (&i, s) in ids.iter().zip(&sums) {
                table::push_summary(&mut batch, sweep.id(i), s);
                if sweep.points {
                    let p = sweep.set_spec(i)?;
                    table::push_points(&mut batch, [&p.theta, &p.phi, &p.l]);
                }
            }
            // One write of whole lines, then to disk: a kill leaves at worst a torn last line.
            let mut buf = csv::Writer::from_writer(Vec::new());
            crate::io::csv::write_csv_rows(&mut buf, &batch)
                .map_err(|e| GnomonError::csv(&partial, e))?;
            let bytes = buf.into_inner().expect("a Vec never fails");
            file.write_all(&bytes).map_err(io(&partial))?;
            file.sync_data().map_err(io(&partial))?;
            rows += ids.len() as u64;
            (opts.progress)(rows);
        }
        Ok(false)
    })?;
    if stopped {
        return Ok((Outcome::Interrupted { rows, partial }, vec![]));
    }
    drop(file);
    let best = finish(&partial, out, &schema, top)?;
    // The identity stays beside the output (OUT.sweep.json): `gnomon merge` checks shards by it.
    std::fs::rename(&identity, super::partial::sweep_identity_path(out)).map_err(io(&identity))?;
    Ok((
        Outcome::Complete {
            rows,
            resumed: done,
        },
        best,
    ))
}

/// Converts the complete partial file into `out` (by extension), ranks, and cleans up.
fn finish(
    partial: &Path,
    out: &Path,
    schema: &[table::Column],
    top: Option<&TopK>,
) -> Result<Vec<Ranked>> {
    let by = match top {
        Some(t) => Some(t.column(schema, out)?),
        None => None,
    };
    let mut ranking = top.map(Ranking::new);
    let status_col = 1;
    let convert = table::Format::of(out)? != table::Format::Csv;
    let mut writer = if convert {
        Some(table::create(out, schema)?)
    } else {
        None
    };
    if convert || by.is_some() {
        let mut reader =
            csv::Reader::from_path(partial).map_err(|e| GnomonError::csv(partial, e))?;
        let mut batch = Batch::new(schema);
        for (line, rec) in reader.records().enumerate() {
            let rec = rec.map_err(|e| {
                GnomonError::Input(InputError::Job {
                    path: partial.to_path_buf(),
                    message: format!("line {}: {e}", line + 2),
                })
            })?;
            if let (Some(c), Some(r)) = (by, ranking.as_mut()) {
                if &rec[status_col] == "ok" {
                    let set: u64 = rec[0].parse().unwrap_or(0);
                    r.offer(set, rec[c].parse().unwrap_or(f64::NAN));
                }
            }
            if let Some(w) = writer.as_mut() {
                push_record(&mut batch, &rec, partial, line)?;
                if batch.rows() == 65_536 {
                    w.write(&batch)?;
                    batch = Batch::new(schema);
                }
            }
        }
        if let Some(mut w) = writer {
            if batch.rows() > 0 {
                w.write(&batch)?;
            }
            w.finish()?;
        }
    }
    if convert {
        std::fs::remove_file(partial).map_err(io(partial))?;
    } else {
        std::fs::rename(partial, out).map_err(io(out))?;
    }
    Ok(ranking.map(Ranking::into_best).unwrap_or_default())
}

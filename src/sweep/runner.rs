//! Running a sweep: planning chunk i+1 while chunk i is evaluated and chunk i-1 is written
//! (appended to the durable partial file, streamed into the output's own format, ranked); when
//! every set is done the output is completed and the partial file goes.

use super::partial::{identity_path, io, partial_path, push_record, recover};
use super::rank::{Ranked, Ranking, TopK};
use super::Sweep;
use crate::error::{GnomonError, InputError, Result};
use crate::eval::Summary;
use crate::evaluator::Evaluator;
use crate::io::table::{self, Batch};
use crate::plan::Plan;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Sets the CPU plans and evaluates at a time, in a sweep (a chunk goes through in pieces of
/// this size; a GPU takes a chunk at once) and in `gnomon eval` (a job's chunks as read).
/// Public with [`WRITES_AHEAD`] for the `gnomon` binary, a crate of its own, whose `eval`
/// pipeline shares the sweep's tuning; neither is an API to build on.
pub const CPU_PIECE: usize = 2048;

/// Evaluated pieces that may wait for the writer. A sync of the file can take the disk 20 ms
/// or more; with room for one piece, the evaluation then waited with both cores idle (seen
/// once in a 100,000-set `gnomon eval`, as 20 ms). Eight pieces' summaries are 4 MB (248 bytes
/// a set).
pub const WRITES_AHEAD: usize = 8;

/// Sets of a run's first piece (planned before anything is evaluated) and at most of its last
/// (written after everything is evaluated).
const FIRST_PIECE: usize = 256;

/// Set indices, what was made of them, and whether they end their chunk.
type Piece<T> = (Vec<u64>, T, bool);

/// A planned piece on its way through the evaluator.
struct Planned {
    ids: Vec<u64>,
    plan: Plan,
    ends_chunk: bool,
}

impl std::borrow::Borrow<Plan> for Planned {
    fn borrow(&self) -> &Plan {
        &self.plan
    }
}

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
    /// `--resume` of a sweep already finished into `out` with this identity: left alone.
    AlreadyComplete {
        /// The sets the finished sweep holds.
        rows: u64,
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
    if let Some(top) = top {
        top.column(&schema, out)?;
    }
    let partial = partial_path(out);
    let identity = identity_path(out);
    let me = serde_json::to_string_pretty(&sweep.identity()).expect("a sweep serializes");
    // A finished sweep with this identity is left as it is (a batch script that always passes
    // --resume reruns nothing); one whose top rows are asked for is ranked again from scratch.
    let finished = || {
        let side = super::partial::sweep_identity_path(out);
        out.exists() && std::fs::read_to_string(side).is_ok_and(|theirs| theirs == me)
    };
    if opts.resume && top.is_none() && !partial.exists() && finished() {
        return Ok((Outcome::AlreadyComplete { rows: sweep.len() }, vec![]));
    }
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
        // Synced with the first chunk's rows (a sync here costs as much as a small sweep).
        f.write_all(&crate::io::csv::header(&schema))
            .map_err(io(&partial))?;
        0
    };
    (opts.progress)(done);

    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(&partial)
        .map_err(io(&partial))?;
    let by = top.map(|t| t.column(&schema, out)).transpose()?;
    let convert = table::Format::of(out)? != table::Format::Csv;
    // Three stages: a thread plans the next piece while this one evaluates the current one,
    // and another writes what is evaluated (the durable partial file, the output in its own
    // format, the ranking), so the host's share of a GPU sweep overlaps the device's and the
    // CPU path runs at its kernel's rate. A chunk (the unit of durability, progress and
    // interruption) goes through as pieces of at most [`CPU_PIECE`] sets on the CPU, so that
    // the first evaluation starts after a short planning and the last rows are formatted soon
    // after their evaluation (on the GPU a piece is the whole chunk: one dispatch each). Indices
    // are made chunk by chunk, so memory stays bounded however many sets the sweep has.
    // Dropping a channel's receiver stops its sender.
    let chunk = opts.chunk.max(1).min(sweep.chunk_cap());
    let piece = if evaluator.is_gpu() {
        chunk
    } else {
        chunk.min(CPU_PIECE)
    };
    let mut writer = Rows {
        partial: &partial,
        file,
        output: if convert {
            Some(table::create(out, &schema)?)
        } else {
            None
        },
        ranking: top.map(Ranking::new),
        by,
        rows: done,
    };
    if done > 0 && (convert || by.is_some()) {
        writer.preload(&schema)?;
    }
    let (stopped, writer) = std::thread::scope(|scope| -> Result<(bool, Rows<'_>)> {
        let (tx, planned) = std::sync::mpsc::sync_channel::<Piece<Plan>>(1);
        let on_gpu = evaluator.is_gpu();
        scope.spawn(move || {
            let mut pending = sweep.indices().skip(done as usize).peekable();
            let mut first_piece = true;
            while pending.peek().is_some() {
                let ids: Vec<u64> = pending.by_ref().take(chunk).collect();
                // The run's first piece is short, so that the evaluation starts soon.
                let first = if first_piece {
                    piece.min(FIRST_PIECE)
                } else {
                    piece
                };
                first_piece = false;
                let (head, rest) = ids.split_at(first.min(ids.len()));
                let mut parts: Vec<&[u64]> = std::iter::once(head)
                    .chain(rest.chunks(piece))
                    .filter(|p| !p.is_empty())
                    .collect();
                // The run's last piece is short too: its rows are formatted and synced after
                // every evaluation is done, with the cores idle.
                if pending.peek().is_none() {
                    if let Some(last) = parts.pop() {
                        let (a, b) = last.split_at(last.len().saturating_sub(FIRST_PIECE));
                        parts.extend([a, b].into_iter().filter(|p| !p.is_empty()));
                    }
                }
                let mut parts = parts.into_iter().peekable();
                while let Some(part) = parts.next() {
                    let plan = sweep.plan_for(part, on_gpu);
                    let last = parts.peek().is_none();
                    if tx.send((part.to_vec(), plan, last)).is_err() {
                        return;
                    }
                }
            }
        });
        // The writer also turns summaries into rows, so that this thread goes straight on
        // to the next piece.
        let (to_writer, evaluated) =
            std::sync::mpsc::sync_channel::<Piece<Vec<Summary>>>(WRITES_AHEAD);
        let (written_tx, written) = std::sync::mpsc::channel::<u64>();
        let schema = &schema;
        let writing = scope.spawn(move || -> Result<Rows<'_>> {
            // Rows that go only to the partial file (a CSV sweep without --top and without
            // via-points) are formatted straight from the summaries.
            let direct = writer.output.is_none() && writer.by.is_none() && !sweep.points;
            for (ids, sums, ends_chunk) in evaluated {
                if direct {
                    let labels: Vec<u64> = ids.iter().map(|&i| sweep.id(i)).collect();
                    let pieces = crate::io::csv::summary_pieces(&labels, &sums);
                    writer.append(&pieces, ids.len())?;
                } else {
                    let mut batch = Batch::with_capacity(schema, ids.len());
                    for (&i, s) in ids.iter().zip(&sums) {
                        table::push_summary(&mut batch, sweep.id(i), s);
                        if sweep.points {
                            let p = sweep.set_spec(i)?;
                            table::push_points(&mut batch, [&p.theta, &p.phi, &p.l]);
                        }
                    }
                    writer.write(&batch)?;
                }
                if ends_chunk && written_tx.send(writer.rows).is_err() {
                    break;
                }
            }
            Ok(writer)
        });
        // Pieces in order until a stop, which is checked before a chunk's first piece: what
        // is in flight (a GPU holds two pieces' chunks) is of chunks that go on to the end.
        let mut stopped = false;
        let (mut chunks, mut chunk_start) = (0, true);
        let pieces = planned.into_iter().map_while(|(ids, plan, ends_chunk)| {
            if chunk_start
                && (opts.interrupted.load(Ordering::SeqCst)
                    || opts.stop_after_chunks == Some(chunks))
            {
                stopped = true;
                return None;
            }
            chunks += usize::from(ends_chunk);
            chunk_start = ends_chunk;
            Some(Ok(Planned {
                ids,
                plan,
                ends_chunk,
            }))
        });
        let mut writer_gone = false;
        let progress = &mut *opts.progress;
        let evaluated = evaluator.summaries_stream(pieces, sweep.samples, |piece, sums| {
            if to_writer.send((piece.ids, sums, piece.ends_chunk)).is_err() {
                // The writer failed: its error is returned below; this one only stops.
                writer_gone = true;
                return Err(GnomonError::Interrupted);
            }
            written.try_iter().for_each(&mut *progress);
            Ok(())
        });
        let failure = match evaluated {
            Err(_) if writer_gone => None,
            Err(e) => Some(e),
            Ok(()) => None,
        };
        drop(to_writer);
        let writer = writing.join().expect("the writer thread does not panic")?;
        written.try_iter().for_each(&mut *progress);
        match failure {
            Some(e) => Err(e),
            None => Ok((stopped, writer)),
        }
    })?;
    let rows = writer.rows;
    if stopped {
        // The output's temporary goes; the partial file keeps every finished chunk.
        drop(writer);
        return Ok((Outcome::Interrupted { rows, partial }, vec![]));
    }
    let best = writer.finish(out)?;
    // The identity stays beside the output (OUT.sweep.json): `gnomon merge` checks shards by it.
    std::fs::rename(&identity, super::partial::sweep_identity_path(out)).map_err(io(&identity))?;
    if done > 0 {
        // Resumed: a killed run may have left its output's temporary behind.
        crate::io::remove_stale_temporaries(out);
    }
    Ok((
        Outcome::Complete {
            rows,
            resumed: done,
        },
        best,
    ))
}

/// Where a sweep's rows go, chunk by chunk: the partial file (durable, appended whole lines
/// and synced), the output in its own format when it is not CSV (streamed into its
/// temporary file), and the ranking.
struct Rows<'a> {
    partial: &'a Path,
    file: std::fs::File,
    output: Option<Box<dyn table::TableWriter>>,
    ranking: Option<Ranking<'a>>,
    /// The ranked column.
    by: Option<usize>,
    /// Rows in the partial file.
    rows: u64,
}

impl Rows<'_> {
    /// One piece's rows, in order: appended to the partial file in writes of whole lines and
    /// synced (a kill leaves at worst a torn last line), then given to the output and the
    /// ranking. Each piece is synced as it comes, so that what is left to sync when the last
    /// evaluation ends is one piece, not a chunk (at 10,000 sets a chunk's sync was 4% of the
    /// run).
    fn write(&mut self, batch: &Batch) -> Result<()> {
        self.append(&crate::io::csv::csv_pieces(batch), batch.rows())?;
        self.take(batch)
    }

    /// `rows` records (in pieces of whole lines) appended to the partial file and synced.
    fn append(&mut self, pieces: &[Vec<u8>], rows: usize) -> Result<()> {
        for piece in pieces {
            self.file.write_all(piece).map_err(io(self.partial))?;
        }
        self.file.sync_data().map_err(io(self.partial))?;
        self.rows += rows as u64;
        Ok(())
    }

    /// The rows an earlier run left in the partial file, into the output and the ranking.
    fn preload(&mut self, schema: &[table::Column]) -> Result<()> {
        let partial = self.partial;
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
            push_record(&mut batch, &rec, partial, line)?;
            if batch.rows() == 65_536 {
                self.take(&batch)?;
                batch = Batch::new(schema);
            }
        }
        self.take(&batch)
    }

    /// Rows already in the partial file, into the output and the ranking only.
    fn take(&mut self, batch: &Batch) -> Result<()> {
        if let Some(w) = self.output.as_mut() {
            w.write(batch)?;
        }
        if let (Some(c), Some(r)) = (self.by, self.ranking.as_mut()) {
            offer_batch(r, batch, c);
        }
        Ok(())
    }

    /// Completes the output (the partial file becomes it, or goes when the output has its
    /// own format) and returns the best rows.
    fn finish(self, out: &Path) -> Result<Vec<Ranked>> {
        drop(self.file);
        match self.output {
            Some(w) => {
                w.finish()?;
                std::fs::remove_file(self.partial).map_err(io(self.partial))?;
            }
            None => std::fs::rename(self.partial, out).map_err(io(out))?,
        }
        Ok(self.ranking.map(Ranking::into_best).unwrap_or_default())
    }
}

impl TopK {
    /// The best `k` of the summary rows `sums` of the sets keyed `sets`, ranked as a sweep ranks
    /// its rows (ok rows only, flags true first, ties by key): a GPU sweep's f64 recheck of its
    /// screened best.
    pub fn best_of(&self, sets: &[u64], sums: &[Summary]) -> Result<Vec<Ranked>> {
        let schema = table::summary_schema();
        let c = self.column(&schema, Path::new("--by"))?;
        let mut batch = Batch::with_capacity(&schema, sums.len());
        for (&set, s) in sets.iter().zip(sums) {
            table::push_summary(&mut batch, set, s);
        }
        let mut ranking = Ranking::new(self);
        offer_batch(&mut ranking, &batch, c);
        Ok(ranking.into_best())
    }
}

/// Offers the ok rows of `batch` to the ranking by column `c`.
fn offer_batch(r: &mut Ranking<'_>, batch: &Batch, c: usize) {
    use crate::io::table::Values;
    let (Values::U64(sets), Values::Str(status)) = (&batch.columns[0], &batch.columns[1]) else {
        return;
    };
    for (row, (&set, status)) in sets.iter().zip(status).enumerate() {
        if status != "ok" {
            continue;
        }
        let value = match &batch.columns[c] {
            Values::F64(v) => v[row],
            Values::U64(v) => v[row] as f64,
            // A flag ranks true first (true is the good answer of every flag column:
            // within_limits, l_in_reach, phi_in_range; `--desc` puts false first).
            Values::Bool(v) => f64::from(u8::from(!v[row])),
            Values::F32(v) => f64::from(v[row]),
            Values::Str(_) | Values::F64List(_) => f64::NAN,
        };
        r.offer(set, value);
    }
}

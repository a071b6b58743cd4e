//! `gnomon eval`: the sets of a job file, evaluated.
//!
//! Three stages overlap, so that the command runs near the kernel's rate: a thread reads the
//! file and plans each chunk of sets as soon as it is read ([`Job::parse_streamed`]), this
//! thread evaluates chunk after chunk, and another writes the summary rows. What the command
//! answers is what it answered when it read the whole file first: a fault of the file is
//! reported whatever was evaluated before it was reached, and nothing is left at an output
//! path unless the command succeeds. An invalid set (bad input, or a failed evaluation) is a
//! summary row with its status and no samples, counted and named on stderr; a job none of
//! whose sets is valid fails. Under `--strict` the first invalid set fails the job instead:
//! the first chunk's before a backend is chosen, then later chunks', then a failed
//! evaluation.

use super::{interrupted, report, write_dense, DenseOut, EvalArgs};
use gnomon::error::InputError;
use gnomon::eval::{self, Summary};
use gnomon::io::job::{Job, JobError, SetSpec};
use gnomon::io::refuse_same_paths;
use gnomon::io::table::{self, TableWriter};
use gnomon::{Evaluator, GnomonError, Plan, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};

// Sets the CPU plans and evaluates at a time, as a sweep does (a GPU takes chunks of up to
// 65,536 sets, gathered from these).
use gnomon::sweep::{CPU_PIECE, WRITES_AHEAD};

/// A planned chunk and the method it was planned with.
struct Chunk {
    plan: Plan,
    arm: gnomon::Arm,
    samples: usize,
    /// The most sets a GPU dispatch takes under this time law (a time-optimal set carries its
    /// profile: [`gnomon::TimeLaw::sets_within`]).
    gpu_sets: usize,
}

/// How a run ended.
enum Ran {
    Done,
    /// A field after `sets` changed the method the chunks were planned with: the file's
    /// text, to read again.
    MethodChanged(Vec<u8>),
}

/// Where the sets come from.
#[derive(Clone, Copy)]
enum Source {
    /// Handed on while the file is read.
    Streamed,
    /// From the whole job, read first (when a field after `sets` changes the method).
    Whole,
}

pub(super) fn eval_job(a: EvalArgs) -> Result<()> {
    // Unknown output formats and outputs that would overwrite an input, or each other, fail
    // before any work.
    for p in a.out.iter().chain(&a.summary) {
        table::Format::of(p)?;
    }
    refuse_same_paths(&[
        ("--job", Some(&a.job)),
        ("--out", a.out.as_ref()),
        ("--summary", a.summary.as_ref()),
    ])?;
    // Bytes: UTF-8 is checked by the parser inside strings, not in a pass of its own.
    let text = gnomon::io::read_file(&a.job).map_err(|e| GnomonError::io(&a.job, e))?;
    let announced = AtomicBool::new(false);
    match run(&a, text, Source::Streamed, &announced)? {
        Ran::Done => Ok(()),
        Ran::MethodChanged(text) => run(&a, text, Source::Whole, &announced).map(|_| ()),
    }
}

fn job_file_error(a: &EvalArgs, e: JobError) -> GnomonError {
    GnomonError::Input(InputError::JobFile {
        path: a.job.clone(),
        source: std::sync::Arc::new(e),
    })
}

/// Reads `text` from `source`, handing its sets on in chunks to `each`; returns the job
/// without its sets.
fn read(
    text: &[u8],
    source: Source,
    each: &mut dyn FnMut(&Job, usize, Vec<SetSpec>) -> bool,
) -> std::result::Result<Job, JobError> {
    match source {
        Source::Streamed => Job::parse_streamed(text, CPU_PIECE, each).map(|(job, _)| job),
        Source::Whole => {
            let mut job = Job::parse_slice(text)?;
            let sets = std::mem::take(&mut job.sets);
            for (k, chunk) in sets.chunks(CPU_PIECE).enumerate() {
                if !each(&job, k * CPU_PIECE, chunk.to_vec()) {
                    break;
                }
            }
            Ok(job)
        }
    }
}

/// One run of the three stages; see the module's comment for what it answers.
fn run(a: &EvalArgs, text: Vec<u8>, source: Source, announced: &AtomicBool) -> Result<Ran> {
    let read_as_planned = AtomicBool::new(false);
    let (parsed, method, text, outcome) = std::thread::scope(|scope| {
        // Room for one planned chunk. Room for four let the reader run further ahead (less
        // idle in perf timelines of a 10,000-set eval), but the wall time stayed inside the
        // machine's noise (medians of 25 interleaved runs: 195.4 against 197.1 ms), and a
        // chunk is 2,048 sets however long they are: four chunks of 1,000-via-point sets are
        // about 1 GB of plans.
        let (tx, planned) = sync_channel::<Chunk>(1);
        let read = &read_as_planned;
        let reader = scope.spawn(move || plan_while_reading(text, source, tx, read));
        // Which backend runs is said once the file is read whole: a fault of the file stays
        // a one-line error, as when the file was read before any evaluation.
        let announce = |evaluator: &Evaluator| {
            if read_as_planned.load(Ordering::SeqCst) && !announced.swap(true, Ordering::SeqCst) {
                eprintln!("gnomon: {}", evaluator.describe());
            }
        };
        let outcome = evaluate(a, planned, &announce, &read_as_planned);
        let (parsed, method, text) = reader.join().expect("the reader does not panic");
        (parsed, method, text, outcome)
    });
    // Stopped by a Ctrl-C (the reader stops too, at its next chunk).
    if interrupted() || parsed.as_ref().is_err_and(Job::is_stopped) {
        return Err(GnomonError::Interrupted);
    }
    let job = parsed.map_err(|e| job_file_error(a, e))?;
    // Streamed chunks were planned with the fields read before `sets`; the whole job's
    // method is the job's by construction.
    let streamed = matches!(source, Source::Streamed);
    if streamed && !method.is_some_and(|m| m.same_method(&job)) {
        return Ok(Ran::MethodChanged(text.expect("kept to be read again")));
    }
    outcome?.finish()?;
    Ok(Ran::Done)
}

/// The reader's stage: every chunk read is planned (on a one-thread pool of its own, or on
/// every core under the time-optimal law; in pieces small enough for the time law) and sent
/// on. Once the evaluation has stopped, or the method is not valid, the
/// file is still read to its end, unplanned, so that a fault further on is the answer. Returns
/// the job without its sets, the method the chunks were planned with, and the text when it
/// is to be read again (the method changed after the sets).
fn plan_while_reading(
    text: Vec<u8>,
    source: Source,
    tx: SyncSender<Chunk>,
    read_as_planned: &AtomicBool,
) -> (
    std::result::Result<Job, JobError>,
    Option<Job>,
    Option<Vec<u8>>,
) {
    let mut method: Option<Job> = None;
    let mut tx = Some(tx);
    let own = rayon::ThreadPoolBuilder::new().num_threads(1).build().ok();
    let parsed = read(&text, source, &mut |m, first, sets| {
        if interrupted() {
            return false;
        }
        if method.is_none() {
            method = Some(m.clone());
            if m.check_method().is_err() {
                tx = None; // the parse's own check reports it
            }
        }
        let Some(sender) = &tx else {
            return true;
        };
        let law = m.time_law();
        let gpu_sets = law.sets_within(gnomon::sweep::CHUNK_PIECES).min(65_536);
        let piece = gpu_sets.min(CPU_PIECE);
        let mut chunk = m.clone();
        let mut sets = sets.into_iter();
        for k in 0.. {
            chunk.sets = sets.by_ref().take(piece).collect();
            if chunk.sets.is_empty() {
                break;
            }
            // Planning on all cores would queue behind the evaluation's work and leave it
            // waiting for its next chunk; on this thread it keeps ahead (a tenth of the
            // kernel's time). A time-optimal set's profile costs more than its evaluation, so
            // that law is planned on every core.
            let plan = match (&own, law) {
                (Some(pool), law) if !matches!(law, gnomon::TimeLaw::TimeOptimal(_)) => {
                    pool.install(|| chunk.plan_from_without_inputs(first + k * piece))
                }
                _ => chunk.plan_from_without_inputs(first + k * piece),
            };
            let sent = sender.send(Chunk {
                plan,
                arm: m.arm,
                samples: m.samples,
                gpu_sets,
            });
            if sent.is_err() {
                tx = None;
                break;
            }
        }
        true
    });
    // Before `tx` goes: the evaluation, seeing the end of the chunks, sees this too, and
    // commits nothing unless the file was read to its end and its method is the one the
    // chunks were planned with.
    let as_planned = match (&parsed, source) {
        (Ok(job), Source::Streamed) => method.as_ref().is_some_and(|m| m.same_method(job)),
        (Ok(_), Source::Whole) => true,
        (Err(_), _) => false,
    };
    read_as_planned.store(as_planned, Ordering::SeqCst);
    drop(tx);
    // Freed here, while the evaluation goes on, rather than when the command ends (unmapping
    // is work too, and at the end nothing else runs beside it).
    let again = (parsed.is_ok() && !as_planned).then_some(text);
    (parsed, method, again)
}

/// What the evaluation leaves to do once the reader's answer is known.
enum Evaluated {
    /// Summary rows written into a table not yet in place.
    Table(Box<dyn TableWriter>),
    /// Summaries to print (no output file was asked for).
    Print(Vec<Summary>),
    /// Nothing left: dense samples (and maybe summaries) were written and committed as they
    /// finished, or nothing was planned (the reader's answer is the answer).
    Written,
}

impl Evaluated {
    fn finish(self) -> Result<()> {
        match self {
            Evaluated::Table(w) => w.finish(),
            Evaluated::Print(rows) => {
                if let [one] = &rows[..] {
                    report::summary(one);
                } else {
                    report::summary_table(&rows);
                }
                Ok(())
            }
            Evaluated::Written => Ok(()),
        }
    }
}

/// The first bad input of a chunk, under `--strict` (an infeasible timing is an answer when
/// only summaries are asked for: its row says so).
fn bad_input(a: &EvalArgs, plan: &Plan) -> Option<GnomonError> {
    let infeasible = |e: &GnomonError| e.kind() == "infeasible" && a.out.is_none();
    (0..plan.len()).find_map(|i| plan.status(i).filter(|e| !infeasible(e)).cloned())
}

/// The invalid sets a batch met: how many of how many, and the first few with their reasons
/// (what stderr says once the outputs are in place).
#[derive(Default)]
struct Tally {
    sets: usize,
    invalid: usize,
    first: Vec<String>,
    /// The first invalid set's error: the answer when every set is invalid.
    error: Option<GnomonError>,
}

/// How many invalid sets stderr names.
const NAMED: usize = 5;

impl Tally {
    fn count(&mut self, sets: usize) {
        self.sets += sets;
    }

    fn invalid(&mut self, label: usize, e: impl FnOnce() -> GnomonError) {
        self.invalid_said(label, None, e);
    }

    /// [`Tally::invalid`], said as `message` where the error's own words are not the ones to
    /// show (a failed evaluation's error wraps its row's status).
    fn invalid_said(
        &mut self,
        label: usize,
        message: Option<&str>,
        e: impl FnOnce() -> GnomonError,
    ) {
        self.invalid += 1;
        if self.first.len() < NAMED {
            let e = e();
            // Most messages name their set already.
            let message = message.map_or_else(|| e.to_string(), str::to_string);
            let named = message.starts_with(&format!("set {label}"));
            self.first.push(match named {
                true => message,
                false => format!("set {label}: {message}"),
            });
            self.error.get_or_insert(e);
        }
    }

    /// The summaries' invalid rows (`job`: the file, which a failed evaluation's error names).
    fn summaries(&mut self, plan: &Plan, sums: &[Summary], job: &std::path::Path) {
        self.count(sums.len());
        for (i, s) in sums.iter().enumerate() {
            if s.status != eval::Status::Ok {
                let label = plan.label(i);
                let said = plan.status(i).is_none().then(|| s.status.message());
                self.invalid_said(label, said, || match plan.status(i) {
                    Some(e) => e.clone(),
                    None => GnomonError::Input(InputError::Job {
                        path: job.to_path_buf(),
                        message: format!("evaluation failed: {}", s.status.message()),
                    }),
                });
            }
        }
    }

    /// A job none of whose sets is valid fails (exit 2, nothing written); else stderr counts
    /// and names the invalid ones.
    fn verdict(self) -> Result<()> {
        if self.invalid == 0 {
            return Ok(());
        }
        if self.invalid == self.sets {
            if let Some(e) = self.error {
                return Err(e);
            }
        }
        eprintln!(
            "gnomon: {} of {} sets invalid (each has its summary row, with its status, and no \
             samples); {}:",
            self.invalid,
            self.sets,
            if self.invalid > self.first.len() {
                "the first"
            } else {
                "they are"
            }
        );
        for why in &self.first {
            eprintln!("  {why}");
        }
        Ok(())
    }
}

/// This thread's stage: the first chunk's bad input before the backend is chosen (under
/// `--strict`), then every chunk evaluated (on a GPU, gathered into calls of up to `gpu_sets`
/// sets, the device fed across them: [`Evaluator::summaries_stream`]).
fn evaluate(
    a: &EvalArgs,
    planned: Receiver<Chunk>,
    announce: &dyn Fn(&Evaluator),
    read_as_planned: &AtomicBool,
) -> Result<Evaluated> {
    let mut planned = planned.into_iter().peekable();
    let Some(first) = planned.peek() else {
        // The reader planned nothing: its answer (a fault of the file) is the answer.
        return Ok(Evaluated::Written);
    };
    let strict = |plan: &Plan| match a.strict.then(|| bad_input(a, plan)).flatten() {
        Some(e) => Err(e),
        None => Ok(()),
    };
    strict(&first.plan)?;
    // Which backend runs is said once a valid set is met: a job none of whose sets is valid
    // fails with its one-line error alone.
    let any_valid = AtomicBool::new(false);
    let valid = |plan: &Plan| {
        if (0..plan.len()).any(|i| plan.status(i).is_none()) {
            any_valid.store(true, Ordering::SeqCst);
        }
    };
    let announce = |e: &Evaluator| {
        if any_valid.load(Ordering::SeqCst) {
            announce(e);
        }
    };
    valid(&first.plan);
    let (arm, n, gpu_sets) = (first.arm, first.samples, first.gpu_sets);
    let evaluator = Evaluator::new(a.backend.into(), arm)?;
    let gather = if evaluator.is_gpu() { gpu_sets } else { 1 };
    let plans = gathered(planned.map(|c| c.plan), gather, &arm).map(|plan| {
        valid(&plan);
        announce(&evaluator);
        if interrupted() {
            return Err(GnomonError::Interrupted);
        }
        strict(&plan).map(|()| plan)
    });
    // Once the chunks end, a file that did not read through (or whose method came after its
    // sets) ends the evaluation with an error, so that no output is committed: the reader's
    // answer is what the command answers (this error is never shown).
    let unread =
        || (!read_as_planned.load(Ordering::SeqCst)).then_some(Err(GnomonError::Interrupted));
    let plans = plans.chain(std::iter::once_with(unread).flatten());
    // Under --strict a failed evaluation fails the job (an infeasible row is an answer).
    let failed =
        |s: &Summary| a.strict && s.status != eval::Status::Ok && s.status.label() != "infeasible";
    let evaluation_failed = |s: &Summary| {
        GnomonError::Input(InputError::Job {
            path: a.job.clone(),
            message: format!("evaluation failed: {}", s.status.message()),
        })
    };
    let mut tally = Tally::default();
    if let Some(path) = &a.out {
        // The summary rows are the summary kernel's (the same bits as `--summary` alone).
        let mut summaries: Vec<(Vec<u64>, Vec<Summary>)> = vec![];
        let mut failure = None;
        let out = DenseOut {
            path,
            f32_output: a.precision == "f32",
            start: a.start_time.unwrap_or_default(),
        };
        let dense_failed = write_dense(&evaluator, plans, n, out, |plan| {
            if a.summary.is_some() {
                let sums = evaluator.summaries(plan, n)?;
                if failure.is_none() {
                    failure = sums.iter().find(|s| failed(s)).map(evaluation_failed);
                }
                if let Some(e) = failure.take() {
                    return Err(e);
                }
                tally.summaries(plan, &sums, &a.job);
                let labels = (0..sums.len()).map(|i| plan.label(i) as u64).collect();
                summaries.push((labels, sums));
            } else {
                tally.count(plan.len());
                for i in 0..plan.len() {
                    if let Some(e) = plan.status(i) {
                        tally.invalid(plan.label(i), || e.clone());
                    }
                }
            }
            Ok(())
        });
        // The uncommitted output is gone with its writer: a failure is the answer.
        let (dense, dense_failed) = dense_failed?;
        announce(&evaluator);
        if let Some((_, e)) = dense_failed.iter().find(|_| a.strict) {
            return Err(e.clone());
        }
        if a.summary.is_none() {
            for (label, e) in dense_failed {
                tally.invalid(label, || e);
            }
        }
        if tally.invalid == tally.sets && tally.sets > 0 {
            // Every set invalid: nothing is committed (the writer's temporary goes with it).
            drop(dense);
            return tally.verdict().map(|()| Evaluated::Written);
        }
        if let Some(sp) = &a.summary {
            let schema = table::summary_schema();
            let mut w = table::create(sp, &schema)?;
            for (labels, sums) in &summaries {
                w.write_summaries(labels, sums)?;
            }
            // The samples are committed once the summary is in place (a failed summary
            // leaves neither).
            w.finish()?;
        }
        dense.finish()?;
        tally.verdict()?;
        return Ok(Evaluated::Written);
    }
    std::thread::scope(|scope| {
        let (to_writer, rows) = sync_channel::<(Vec<u64>, Vec<Summary>)>(WRITES_AHEAD);
        let writer = scope.spawn(move || write_summaries(a, rows));
        // A failed evaluation is reported once every chunk is planned: bad input further on
        // is the answer before it.
        let mut failure = None;
        let mut writer_gone = false;
        let evaluated = evaluator.summaries_stream(plans, n, |plan, sums| {
            if failure.is_none() {
                failure = sums.iter().find(|s| failed(s)).map(evaluation_failed);
            }
            tally.summaries(&plan, &sums, &a.job);
            let labels = (0..sums.len()).map(|i| plan.label(i) as u64).collect();
            if to_writer.send((labels, sums)).is_err() {
                // The writer failed: its error is returned below; this one only stops.
                writer_gone = true;
                return Err(GnomonError::Interrupted);
            }
            Ok(())
        });
        match evaluated {
            Err(_) if writer_gone => {}
            Err(e) => return Err(e),
            Ok(()) => {}
        }
        drop(to_writer);
        announce(&evaluator);
        let written = writer.join().expect("the writer does not panic")?;
        if let Some(e) = failure {
            return Err(e);
        }
        tally.verdict().map(|()| written)
    })
}

/// The writer's stage: each chunk's summary rows into the table (or kept, to print).
fn write_summaries(a: &EvalArgs, rows: Receiver<(Vec<u64>, Vec<Summary>)>) -> Result<Evaluated> {
    let Some(path) = &a.summary else {
        return Ok(Evaluated::Print(
            rows.into_iter().flat_map(|(_, s)| s).collect(),
        ));
    };
    let schema = table::summary_schema();
    let mut w = table::create(path, &schema)?;
    for (labels, sums) in rows {
        w.write_summaries(&labels, &sums)?;
    }
    Ok(Evaluated::Table(w))
}

/// `plans` joined, in order, into plans of at most `sets` sets (or one plan, when it alone has
/// more); with `sets` 1, the plans as they come.
fn gathered<'a>(
    plans: impl Iterator<Item = Plan> + 'a,
    sets: usize,
    arm: &'a gnomon::Arm,
) -> impl Iterator<Item = Plan> + 'a {
    let mut plans = plans.peekable();
    std::iter::from_fn(move || {
        let mut parts = vec![plans.next()?];
        let mut held = parts[0].len();
        // Full already: no peek, which would wait for the next plan before this one goes.
        while held < sets {
            let Some(next) = plans.next_if(|p| held + p.len() <= sets) else {
                break;
            };
            held += next.len();
            parts.push(next);
        }
        Some(if parts.len() == 1 {
            parts.pop().expect("one part")
        } else {
            Plan::concat(Some(arm), parts)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    fn plan_of(sets: usize) -> Plan {
        let mut plan = Plan::new();
        for _ in 0..sets {
            plan.push(
                &gnomon::ViaPoints::paper(),
                &gnomon::Rules::default(),
                gnomon::RadialLaw::Phi,
                gnomon::TimeLaw::ConstantRate { omega: 1.0 },
            );
        }
        plan
    }

    #[test]
    fn plans_go_on_as_they_come_without_waiting_for_the_next_one() {
        // On the CPU (sets 1) a plan is handed on before the next is asked for: the next one
        // may still be being read and planned.
        let pulled = Cell::new(0);
        let arm = gnomon::Arm::default();
        let plans = (0..3).map(|_| {
            pulled.set(pulled.get() + 1);
            plan_of(2)
        });
        let mut out = gathered(plans, 1, &arm);
        assert_eq!(out.next().map(|p| p.len()), Some(2));
        assert_eq!(pulled.get(), 1);
        assert_eq!(out.map(|p| p.len()).collect::<Vec<_>>(), vec![2, 2]);
        assert_eq!(pulled.get(), 3);
    }

    #[test]
    fn plans_are_gathered_up_to_the_sets_a_gpu_call_takes() {
        let arm = gnomon::Arm::default();
        let sizes = |sets| {
            let plans = [3, 2, 4, 1, 5].map(plan_of).into_iter();
            gathered(plans, sets, &arm)
                .map(|p| p.len())
                .collect::<Vec<_>>()
        };
        assert_eq!(sizes(5), vec![5, 5, 5]);
        // A plan that fills a call, or alone has more, goes on its own.
        assert_eq!(sizes(4), vec![3, 2, 4, 1, 5]);
        assert_eq!(sizes(100), vec![15]);
    }
}

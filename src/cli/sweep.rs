//! `gnomon sweep`: summaries of many candidate sets, generated from a seed or read from a file.

use super::method::BackendArg;
use clap::Args;
use gnomon::error::InputError;
use gnomon::io::job::Job;
use gnomon::sweep::{self, Outcome, RunOptions, SetsFrom, Sweep};
use gnomon::{Arm, Evaluator, GnomonError, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Where the sets come from: a seeded generator, or a file (shared by `sweep` and `sets`).
#[derive(Args)]
pub(super) struct GeneratorArgs {
    /// Number of generated sets (with --seed); set i is a pure function of (seed, i).
    #[arg(long, conflicts_with = "input")]
    pub(super) sets: Option<u64>,
    /// Seed of the generated sets.
    #[arg(long, default_value_t = 1)]
    pub(super) seed: u64,
    /// Via-points per generated set.
    #[arg(long, default_value_t = 8)]
    pub(super) via: usize,
    /// Range of each theta step of a generated set, degrees (MIN:MAX).
    #[arg(long, default_value = "20:70", value_parser = range)]
    pub(super) theta_step: (f64, f64),
    /// Range of phi of a generated set, degrees (MIN:MAX, inside [0, 90)).
    #[arg(long, default_value = "10:60", value_parser = range)]
    pub(super) phi: (f64, f64),
    /// Range of l of a generated set, metres (MIN:MAX); default the arm's reach [l3, l2 + l3].
    #[arg(long, value_parser = range)]
    pub(super) l: Option<(f64, f64)>,
    /// Generated sets are closed loops (one turn; the last via-point repeats the first).
    #[arg(long)]
    pub(super) closed: bool,
    /// Sets from a file instead: a job (.json, with its own arm and method) or a via-point
    /// table (.csv or .parquet with columns set, theta, phi, l).
    #[arg(long)]
    pub(super) input: Option<PathBuf>,
    /// Unit of theta and phi in a via-point table.
    #[arg(long, default_value = "deg", value_parser = ["deg", "rad"])]
    pub(super) angles: String,
    /// The arm, method (tangents, radial law, time law) and sample count from this job file,
    /// instead of the method flags and the default arm; its sets are ignored (sweep a job's
    /// own sets with --input JOB.json).
    #[arg(long, conflicts_with = "input")]
    pub(super) job: Option<PathBuf>,
    /// The arm from this JSON file (the job file's `arm` object: lengths, masses, inertias).
    #[arg(long, conflicts_with = "job")]
    pub(super) arm: Option<PathBuf>,
    /// The method of generated sets and via-point tables (a job file brings its own).
    #[command(flatten)]
    pub(super) method: super::method::MethodArgs,
}

#[derive(Args)]
pub(super) struct SweepArgs {
    #[command(flatten)]
    from: GeneratorArgs,
    /// cpu: the f64 reference; gpu: the f32 GPU path (a software adapter too; each summary
    /// row with its error_bound); gpu64: the GPU's f64 kernels (adapters with f64 shaders);
    /// auto: a hardware GPU if there is one, else the CPU.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    /// Summary output: .csv, .parquet, .npz or .npy (the best sets' trajectories go to
    /// --trajectories).
    #[arg(long)]
    out: PathBuf,
    /// Evaluate only the sets with index % N == K (K/N).
    #[arg(long, value_parser = parse_shard, default_value = "0/1")]
    shard: (u64, u64),
    /// Continue an interrupted sweep from OUT.partial.csv.
    #[arg(long)]
    resume: bool,
    /// Print the best K sets (by --by) at the end.
    #[arg(long)]
    top: Option<usize>,
    /// With --top K: the best K sets' trajectories (dense samples at the sweep's sample count,
    /// computed by the f64 CPU reference) into this file: .mcap (ROS 2 messages), .csv,
    /// .parquet, .npz or .npy.
    #[arg(long, requires = "top")]
    trajectories: Option<PathBuf>,
    /// The instant of t = 0 in an .mcap trajectory file's stamps, seconds since the Unix epoch.
    #[arg(long, value_parser = super::start_time, requires = "trajectories")]
    start_time: Option<gnomon::io::table::StartTime>,
    /// On a GPU (f32), print and write the best K as screened, without re-evaluating them on the
    /// f64 CPU reference.
    #[arg(long, requires = "top")]
    no_recheck: bool,
    /// Summary column to rank by (ascending unless --desc).
    #[arg(long, default_value = "energy")]
    by: String,
    /// Rank descending.
    #[arg(long)]
    desc: bool,
    /// Sets per chunk (the unit of progress and of what an interruption keeps).
    #[arg(long, default_value_t = 16384)]
    chunk: usize,
    /// Rows carry their via-points (`theta`, `phi`, `l` list columns; the default for .parquet).
    #[arg(long, conflicts_with = "no_points")]
    points: bool,
    /// Rows without their via-points.
    #[arg(long)]
    no_points: bool,
    /// No progress at all (no bar on a terminal, no progress lines in a log).
    #[arg(long)]
    quiet: bool,
    /// When stderr is not a terminal (a Slurm or Ray log), a progress line at most this often
    /// (seconds; at the end of a chunk).
    #[arg(long, default_value_t = 10.0)]
    progress_every: f64,
    /// Stop after N chunks as if interrupted (for tests of --resume).
    #[arg(long, hide = true)]
    stop_after_chunks: Option<usize>,
}

fn range(s: &str) -> std::result::Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("`{s}`: give MIN:MAX"))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: MIN is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: MAX is not a number"))?;
    if !(a.is_finite() && b.is_finite() && a <= b) {
        return Err(format!("`{s}`: need finite MIN <= MAX"));
    }
    Ok((a, b))
}

/// The sweep the flags describe: its sets, arm and method (`backend` is left empty; the
/// caller fills it in once it knows which evaluator runs). Input is read and checked here,
/// before any device work, so bad input fails fast with exit 2.
pub(super) fn describe(g: &GeneratorArgs, shard: (u64, u64)) -> Result<Sweep> {
    // The method: a --job file's, or the flags' with --arm.
    let method = match g.job.as_deref().map(Job::read).transpose()? {
        Some(job) => job,
        None => {
            let (tangents, radial, time) = g.method.spec()?;
            Job {
                arm: match &g.arm {
                    Some(path) => read_arm(path)?,
                    None => Arm::default(),
                },
                angles: gnomon::io::job::Angles::Rad,
                tangents,
                radial,
                time,
                samples: g.method.samples,
                sets: vec![],
            }
        }
    };
    let from = match (&g.input, g.sets) {
        (Some(path), _) => SetsFrom::Input {
            path: path.clone(),
            radians: g.angles == "rad",
        },
        (None, Some(count)) => SetsFrom::Generated {
            count,
            seed: g.seed,
            via_points: g.via,
            theta_step: (g.theta_step.0.to_radians(), g.theta_step.1.to_radians()),
            phi: (g.phi.0.to_radians(), g.phi.1.to_radians()),
            l: g.l,
            closed: g.closed,
        },
        (None, None) => {
            return Err(GnomonError::Input(InputError::BadOption {
                option: "sets",
                message: "give --sets N (generated, with --seed) or --input FILE".into(),
            }))
        }
    };
    // The one resolver the Python package uses too.
    Sweep::resolve(from, &method, shard)
}

pub(super) fn run(a: SweepArgs) -> Result<()> {
    let partial = sweep::partial_path(&a.out);
    gnomon::io::refuse_same_paths(&[
        ("--input", a.from.input.as_ref()),
        ("--out", Some(&a.out)),
        ("--out's partial file", Some(&partial)),
        ("--trajectories", a.trajectories.as_ref()),
    ])?;
    if gnomon::io::table::Format::of(&a.out)? == gnomon::io::table::Format::Mcap {
        return Err(GnomonError::Input(InputError::BadOption {
            option: "out",
            message: "a sweep's --out is its summary table (.csv, .parquet, .npz or .npy); \
                      write the best sets' trajectories as MCAP with --top K --trajectories best.mcap"
                .into(),
        }));
    }
    if let Some(path) = &a.trajectories {
        gnomon::io::table::Format::of(path)?;
    }
    let mut sweep = describe(&a.from, a.shard)?;
    let evaluator = Evaluator::new(a.backend.into(), sweep.arm)?;
    eprintln!("gnomon: {}", evaluator.describe());
    sweep.backend = evaluator.backend_name().into();
    // Points on by default where the format has list columns (Parquet), off for CSV (where
    // they are `;`-joined if asked for); NumPy tables cannot hold them.
    let parquet = a.out.extension().and_then(|e| e.to_str()) == Some("parquet");
    sweep.points = a.points || (parquet && !a.no_points);
    let numpy = matches!(
        a.out.extension().and_then(|e| e.to_str()),
        Some("npz" | "npy")
    );
    if sweep.points && numpy {
        return Err(GnomonError::Input(InputError::BadOption {
            option: "points",
            message: "NumPy tables cannot hold the via-point lists: use .parquet or .csv".into(),
        }));
    }

    let interrupted = Arc::new(AtomicBool::new(false));
    let flag = interrupted.clone();
    // First Ctrl-C: finish the chunk in hand, keep everything done, and stop.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    let bar = ProgressBar::with_draw_target(
        Some(sweep.len()),
        if std::io::stderr().is_terminal() && !a.quiet {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    let log_lines = !std::io::stderr().is_terminal() && !a.quiet;
    let total = sweep.len();
    let started = std::time::Instant::now();
    let mut last_line: Option<std::time::Instant> = None;
    let mut first_done: Option<u64> = None;
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {human_pos}/{human_len} sets  {rate} sets/s  ETA {eta}",
        )
        .expect("a valid template")
        .with_key(
            "rate",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0}", s.per_sec());
            },
        )
        .progress_chars("=> "),
    );
    let mut progress = |done: u64| {
        bar.set_position(done);
        let resumed = *first_done.get_or_insert(done);
        let due = last_line.is_none_or(|t| t.elapsed().as_secs_f64() >= a.progress_every);
        if log_lines && done > resumed && due {
            last_line = Some(std::time::Instant::now());
            eprintln!(
                "{}",
                progress_line(done, resumed, total, started.elapsed().as_secs_f64())
            );
        }
    };
    // A GPU's figures are f32: its best K are taken from a pool of the best screened rows
    // re-evaluated by the f64 reference, so that what is printed and written is the f64 top K.
    let recheck = evaluator.is_f32() && !a.no_recheck;
    let top = a.top.map(|k| sweep::TopK {
        by: a.by.clone(),
        k: if recheck { recheck_pool(k) } else { k },
        descending: a.desc,
    });
    let (outcome, best) = sweep::run(
        &sweep,
        &evaluator,
        &a.out,
        RunOptions {
            resume: a.resume,
            chunk: a.chunk,
            interrupted: &interrupted,
            progress: &mut progress,
            stop_after_chunks: a.stop_after_chunks,
        },
        top.as_ref(),
    )?;
    bar.finish_and_clear();
    let best = match (&outcome, a.top) {
        (Outcome::Complete { .. }, Some(k)) if recheck => {
            let screened = best.len();
            let (best, moved) = recheck_f64(&sweep, &best, k, &a.by, a.desc)?;
            eprintln!(
                "gnomon: the best {} of {screened} screened on the GPU (f32) re-evaluated on the CPU \
                 reference (f64): {moved} of the f32 top {} left it (--no-recheck: as screened)",
                best.len(),
                k.min(screened),
            );
            best
        }
        _ => best,
    };
    match outcome {
        Outcome::Complete { rows, resumed } => {
            // The rate counts only the sets this run evaluated.
            let secs = bar.elapsed().as_secs_f64();
            let fresh = rows - resumed;
            let kept = if resumed > 0 {
                format!(" ({resumed} kept from the partial file)")
            } else {
                String::new()
            };
            eprintln!(
                "gnomon: {fresh} sets in {secs:.2} s ({:.0} sets/s, {:.2} M samples/s){kept} -> {}",
                fresh as f64 / secs,
                fresh as f64 * sweep.samples as f64 / secs / 1e6,
                a.out.display()
            );
            if a.top.is_some() && best.is_empty() {
                println!(
                    "best 0 by {}: none of the {rows} rows is valid (see their status)",
                    a.by
                );
            } else if a.top.is_some() {
                println!(
                    "best {} by {}{}:",
                    best.len(),
                    a.by,
                    if a.desc { " (descending)" } else { "" }
                );
                println!("  {:>10}  {:>16}", "set", a.by);
                // A flag column ranks by `!flag` (true first): shown as the flag.
                let flag = gnomon::io::table::summary_schema()
                    .iter()
                    .any(|c| c.name == a.by && c.kind == gnomon::io::table::Kind::Bool);
                for r in &best {
                    if flag {
                        println!("  {:>10}  {:>16}", r.set, r.value == 0.0);
                    } else {
                        println!("  {:>10}  {:>16.6}", r.set, r.value);
                    }
                }
            }
            if let Some(path) = &a.trajectories {
                let start = a.start_time.unwrap_or_default();
                write_trajectories(&sweep, &best, path, start)?;
                eprintln!(
                    "gnomon: the trajectories of the best {} sets -> {}",
                    best.len(),
                    path.display()
                );
            }
            Ok(())
        }
        Outcome::AlreadyComplete { rows } => {
            eprintln!(
                "gnomon: {} already holds this sweep, finished ({rows} sets): left as it is",
                a.out.display()
            );
            Ok(())
        }
        Outcome::Interrupted { rows, partial } => {
            eprintln!(
                "gnomon: interrupted after {rows} sets; they are in {} (run again with --resume)",
                partial.display()
            );
            std::process::exit(130);
        }
    }
}

/// How many of the best screened rows a GPU sweep re-evaluates in f64 for a top `k`: twice as
/// many and 16 more, so that rows whose f32 figures ranked them just outside the top k (within
/// the GPU's bound, docs/gpu.md) are in the pool.
fn recheck_pool(k: usize) -> usize {
    k.saturating_mul(2).saturating_add(16)
}

/// The f64 top `k` of the `screened` rows of `sweep`: their summaries by the CPU reference,
/// ranked by `by` as the sweep ranks (`desc` largest first, flags true first, invalid rows
/// never), and how many of the screened top `k` are not in it.
fn recheck_f64(
    sweep: &Sweep,
    screened: &[sweep::Ranked],
    k: usize,
    by: &str,
    desc: bool,
) -> Result<(Vec<sweep::Ranked>, usize)> {
    let plan = plan_of_ranked(sweep, screened)?;
    let cpu = Evaluator::new(gnomon::BackendChoice::Cpu, sweep.arm)?;
    let sums = cpu.summaries(&plan, sweep.samples)?;
    let sets: Vec<u64> = screened.iter().map(|r| r.set).collect();
    let top = sweep::TopK {
        by: by.into(),
        k,
        descending: desc,
    };
    let rows = top.best_of(&sets, &sums)?;
    let moved = screened
        .iter()
        .take(k)
        .filter(|r| !rows.iter().any(|b| b.set == r.set))
        .count();
    Ok((rows, moved))
}

/// The plan of the sets of `rows` (ranked rows of `sweep`), in their order, planned again from
/// the sweep's own sets and method.
fn plan_of_ranked(sweep: &Sweep, rows: &[sweep::Ranked]) -> Result<gnomon::Plan> {
    let indices: Vec<u64> = rows
        .iter()
        .map(|r| {
            sweep
                .index_of(r.set)
                .expect("a ranked row is one of the sweep's sets")
        })
        .collect();
    Ok(sweep.job_of(&indices)?.plan())
}

/// The dense samples of the `best` rows of `sweep`, in their ranked order, into `path`: planned
/// again from the sweep's own sets and method, evaluated by the f64 CPU reference (a few sets;
/// the figures `gnomon eval` of the same sets gives). Rows are labelled with the sets' keys.
fn write_trajectories(
    sweep: &Sweep,
    best: &[sweep::Ranked],
    path: &std::path::Path,
    start: gnomon::io::table::StartTime,
) -> Result<()> {
    let plan = plan_of_ranked(sweep, best)?;
    let evaluator = Evaluator::new(gnomon::BackendChoice::Cpu, sweep.arm)?;
    let out = super::DenseOut {
        path,
        f32_output: false,
        start,
    };
    let (w, failed) = super::write_dense(
        &evaluator,
        std::iter::once(Ok(&plan)),
        sweep.samples,
        out,
        |_| Ok(()),
    )?;
    // A ranked row is a valid set whose summary was evaluated: its samples are too.
    if let Some((_, e)) = failed.into_iter().next() {
        return Err(e);
    }
    w.finish()
}

/// One line of progress for a log: sets done of the total, the rate of this run, the ETA.
fn progress_line(done: u64, resumed: u64, total: u64, secs: f64) -> String {
    let rate = (done - resumed) as f64 / secs.max(1e-9);
    let left = total.saturating_sub(done) as f64 / rate.max(1e-9);
    format!(
        "gnomon: progress {done}/{total} sets ({:.1}%), {rate:.0} sets/s, ETA {}",
        100.0 * done as f64 / total.max(1) as f64,
        clock(left)
    )
}

/// Seconds as `1h02m03s`, `2m03s` or `3s`.
fn clock(secs: f64) -> String {
    let s = secs.round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m{s:02}s"),
        (h, m, s) => format!("{h}h{m:02}m{s:02}s"),
    }
}

/// An arm from a JSON file holding the job schema's `arm` object.
fn read_arm(path: &std::path::Path) -> Result<Arm> {
    let text = std::fs::read_to_string(path).map_err(|e| GnomonError::io(path, e))?;
    let spec: gnomon::arm::ArmSpec = serde_json::from_str(&text).map_err(|e| {
        GnomonError::Input(InputError::Job {
            path: path.to_path_buf(),
            message: format!("not an arm: {e}"),
        })
    })?;
    let arm = Arm::from(spec);
    arm.validate()?;
    Ok(arm)
}

/// Parses `K/N` with `0 <= K < N`.
pub(super) fn parse_shard(s: &str) -> std::result::Result<(u64, u64), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: a shard is K/N, e.g. 0/8"))?;
    let k: u64 = k
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: K is not a number"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: N is not a number"))?;
    if n == 0 || k >= n {
        return Err(format!("`{s}`: need 0 <= K < N"));
    }
    Ok((k, n))
}

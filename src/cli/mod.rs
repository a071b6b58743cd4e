//! Subcommands: `paper`, `eval`, `optimize`, `jacobians`, `bench`, `sweep`, `sets`, `merge`, `plot`, `arm`, `info`.

mod arm;
mod bench;
mod evaluate;
mod jacobians;
mod method;
mod optimize;
mod report;
mod sets;
mod sweep;

use clap::{Args, Parser, Subcommand};
use gnomon::error::InputError;
use gnomon::io::table::{self, Batch};
use gnomon::io::Job;
use gnomon::{eval, Arm, Evaluator, GnomonError, Plan, Result, ViaPoints};
use method::BackendArg;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the signal handler of `eval`, `paper` and `plot`: stop, remove temporaries, exit 130.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

#[derive(Parser)]
#[command(
    name = "gnomon",
    version,
    about = "Trajectories of a rotating extensible (R-R-P) arm: gnomonic projection + polar Hermite interpolants + Lagrange dynamics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct MergeArgs {
    /// The shards' outputs, in any order.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// The merged output (.csv, .parquet, .npz or .npy).
    #[arg(long)]
    out: PathBuf,
    /// Leave the parts' via-point columns out of the output (needed for .npz and .npy, which
    /// cannot hold lists).
    #[arg(long)]
    no_points: bool,
}

#[derive(Subcommand)]
enum Command {
    /// The paper example (docs/model.md §9.2) with the defaults: via-points, options and summary.
    Paper(PaperArgs),
    /// Evaluates a job file into sample and/or summary files (.csv, .parquet, .npz, .npy).
    Eval(EvalArgs),
    /// Moves each set's via-points to minimise summary fields (exact gradients, PANOC), under
    /// bounds; writes the optimised sets as a job and, optionally, their summaries.
    Optimize(optimize::OptimizeArgs),
    /// The dense Jacobians of chosen sets of a job: d(q, P, Q at each sample)/d(via-points),
    /// one row per set, sample and via-point (.csv, .parquet, .npz or .npy).
    Jacobians(jacobians::JacobiansArgs),
    /// Throughput of the CPU reference and the GPU, dense and summary-only, in samples/s.
    Bench(bench::BenchArgs),
    /// Summaries of many candidate sets (generated or from a file): resumable, shardable.
    Sweep(sweep::SweepArgs),
    /// Via-point sets out (generated or read), as a job file or a via-point table: the sets a
    /// sweep evaluated, by the numbers it printed (--index), for `eval`, `plot` or `sweep --input`.
    Sets(sets::SetsArgs),
    /// Merges the outputs of a sharded sweep (shards 0/N .. N-1/N, .csv or .parquet, each with
    /// its OUT.sweep.json) into one file ordered by set, streaming; checks they are the shards
    /// of one sweep, each once, none missing.
    Merge(MergeArgs),
    /// The arm as a robot description: URDF (Pinocchio, Drake, RViz) and MJCF (MuJoCo), with
    /// gnomon's joints, masses and inertias exactly.
    Arm(arm::ArmArgs),
    /// Version, the GPU adapter in use and its relevant limits, and the CPU thread count.
    Info,
    /// Pictures of one set of a job: gnomonic plane, 3D trajectory, time plots (SVG and PNG).
    Plot(PlotArgs),
}

#[derive(Args)]
struct PlotArgs {
    /// The job file (JSON).
    #[arg(long, required_unless_present = "sweep", conflicts_with = "sweep")]
    job: Option<PathBuf>,
    /// A sweep's output instead (with its OUT.sweep.json): draws the set numbered --set.
    #[arg(long)]
    sweep: Option<PathBuf>,
    /// Which set: its index in the job, or its number in the sweep.
    #[arg(long, default_value_t = 0)]
    set: usize,
    /// Directory for the pictures.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct PaperArgs {
    /// Write the samples to this file (.csv, .parquet or .npz).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    method: method::MethodArgs,
    /// cpu: the f64 reference; gpu: the f32 GPU path (a software adapter too; each summary
    /// row with its error_bound); gpu64: the GPU's f64 kernels (adapters with f64 shaders);
    /// auto: a hardware GPU if there is one, else the CPU.
    #[arg(long, value_enum, default_value_t = BackendArg::Cpu)]
    backend: BackendArg,
    /// Draw the figures (gnomonic plane, 3D trajectory, time plots) into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// The fastest timing under the paper arm's default limits (gnomon::Limits::paper_example):
    /// prints the minimal duration and the limits that bind; with --plots also the TOPP phase
    /// plane (theta_d against theta with the limit curves). Same as --law time-optimal.
    #[arg(long)]
    time_optimal: bool,
}

#[derive(Args)]
struct EvalArgs {
    /// The job file (JSON).
    #[arg(long)]
    job: PathBuf,
    /// Per-sample output (.csv, .parquet, .npz, .npy, or .mcap: ROS 2 messages).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Per-set summary output (.csv, .parquet, .npz or .npy).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// The instant of t = 0 in an .mcap output's stamps, seconds since the Unix epoch
    /// (default 0: the stamps are the sample times).
    #[arg(long, value_parser = start_time, requires = "out")]
    start_time: Option<table::StartTime>,
    /// cpu: the f64 reference; gpu: the f32 GPU path (a software adapter too; each summary
    /// row with its error_bound); gpu64: the GPU's f64 kernels (adapters with f64 shaders);
    /// auto: a hardware GPU if there is one, else the CPU.
    #[arg(long, value_enum, default_value_t = BackendArg::Cpu)]
    backend: BackendArg,
    /// Precision of the per-sample output's floats: f64, or f32 (half the size; the GPU
    /// computes in f32, so its samples lose nothing). Summaries stay f64.
    #[arg(long, default_value = "f64", value_parser = ["f64", "f32"])]
    precision: String,
    /// All or nothing: the first invalid set (bad input, or a failed evaluation) stops the
    /// job with exit 2 and nothing is written. Without it, every valid set's samples and every
    /// set's summary row are written, the invalid ones counted and named on stderr.
    #[arg(long)]
    strict: bool,
}

/// Runs the CLI and returns the exit code: 0 on success, 2 on bad input or a failed write.
pub(crate) fn run() -> i32 {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Sweep(_)) {
        // SIGINT, SIGTERM, SIGHUP: the work stops at the next window and every temporary is
        // removed on the way out (a sweep installs its own handler, which keeps its partial).
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                // A second signal: leave now, removing what is registered.
                gnomon::io::remove_temporaries();
                std::process::exit(130);
            }
        });
    }
    let result = match cli.command {
        Command::Paper(a) => paper(a),
        Command::Eval(a) => evaluate::eval_job(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Jacobians(a) => jacobians::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Sets(a) => sets::run(a),
        Command::Merge(a) => merge(a),
        Command::Arm(a) => arm::run(a),
        Command::Info => info(),
        Command::Plot(a) => plot(a),
    };
    match result {
        Ok(()) => 0,
        Err(GnomonError::Interrupted) => {
            eprintln!("gnomon: interrupted; nothing was written");
            130
        }
        Err(e) => {
            eprintln!("gnomon: {e}");
            2
        }
    }
}

fn plot(a: PlotArgs) -> Result<()> {
    let (job, index) = match (&a.job, &a.sweep) {
        (Some(path), _) => {
            let job = Job::read(path)?;
            if a.set >= job.sets.len() {
                return Err(GnomonError::Input(InputError::Job {
                    path: path.clone(),
                    message: format!("--set {}: the job has {} set(s)", a.set, job.sets.len()),
                }));
            }
            (job, a.set)
        }
        (None, Some(sweep)) => (gnomon::sweep::job_for_set(sweep, a.set as u64)?, 0),
        (None, None) => unreachable!("clap requires --job or --sweep"),
    };
    let label = job.sets[index].id.map_or(index, |id| id as usize);
    let via = job.via_points(index)?;
    let mut plan = Plan::with_arm(&job.arm);
    plan.try_push(&via, &job.rules(index)?, job.radial_law(), job.time_law())
        .map_err(|e| e.in_set(label))?;
    let samples = eval::samples(&plan, 0, &job.arm, job.samples.max(200))?;
    let fig = gnomon::plot::Figure::new(&via, &plan, 0, &samples, &job.arm);
    let mut files = gnomon::plot::write_all(&fig, &a.out)?;
    if let gnomon::TimeLaw::TimeOptimal(_) = job.time_law() {
        let p = plan.profile(0)?;
        let stem = a.out.join("phase_plane");
        files.extend(gnomon::plot::phase_plane(&stem, &plan, 0, &job.arm, &p)?);
    }
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}

fn merge(a: MergeArgs) -> Result<()> {
    let named: Vec<(&'static str, Option<&PathBuf>)> = a
        .parts
        .iter()
        .map(|p| ("a part", Some(p)))
        .chain([("--out", Some(&a.out))])
        .collect();
    gnomon::io::refuse_same_paths(&named)?;
    let m = gnomon::sweep::merge_with(&a.parts, &a.out, !a.no_points)?;
    eprintln!(
        "gnomon: {} rows of {} shards -> {}",
        m.rows,
        m.shards,
        a.out.display()
    );
    Ok(())
}

fn info() -> Result<()> {
    println!("gnomon {}", env!("CARGO_PKG_VERSION"));
    println!("CPU threads: {}", rayon::current_num_threads());
    let path = gnomon::cpu::Path::current();
    let forced = std::env::var("GNOMON_CPU").is_ok_and(|v| !v.trim().is_empty());
    println!(
        "CPU path of the f64 kernels: {path} ({}; this CPU's best: {})",
        if forced {
            "forced by GNOMON_CPU"
        } else {
            "detected"
        },
        gnomon::cpu::Path::detected()
    );
    if !gnomon::cpu::EXTENSIONS.is_empty() {
        println!(
            "CPU extensions this build uses (checked at start): {}",
            gnomon::cpu::EXTENSIONS.replace(',', ", ")
        );
    }
    match gnomon::gpu::GpuEvaluator::new(Default::default()) {
        Ok(g) => {
            let a = g.adapter();
            println!("GPU adapter: {}", a.name);
            println!("  backend: {}", a.backend);
            println!(
                "  type: {} ({})",
                a.device_type,
                if a.software { "software" } else { "hardware" }
            );
            if !a.driver.is_empty() {
                println!("  driver: {}", a.driver);
            }
            println!(
                "  max storage buffer binding: {} MiB",
                a.max_storage_binding >> 20
            );
            println!(
                "  max workgroups per dimension: {}",
                a.max_workgroups_per_dim
            );
            println!(
                "  timestamp queries: {}",
                if a.timestamps { "yes" } else { "no" }
            );
            println!(
                "  f64 shaders (--backend gpu64): {}",
                if a.f64 {
                    "yes"
                } else {
                    "no (gpu64 refused; gpu is f32 with per-row error bounds)"
                }
            );
            println!("  workgroup size in use: {}", g.workgroup_size());
            if a.software {
                println!("  --backend auto uses the CPU reference (a software adapter is slower)");
            }
        }
        Err(e) => println!("GPU adapter: none ({e}); --backend auto uses the CPU"),
    }
    Ok(())
}

fn paper(mut a: PaperArgs) -> Result<()> {
    let via = ViaPoints::paper();
    if a.time_optimal {
        a.method.law = Some("time-optimal".into());
    }
    let (rules, law, time) = a.method.method()?;
    let n = a.method.samples;
    if let Some(p) = &a.out {
        table::Format::of(p)?;
    }
    let optimal = a.method.is_time_optimal();
    let limits = if optimal {
        gnomon::Limits::paper_example()
    } else {
        gnomon::Limits::none()
    };
    let evaluator = Evaluator::new(
        a.backend.into(),
        Arm {
            limits,
            ..Arm::default()
        },
    )?;
    let arm = *evaluator.arm();
    let mut plan = Plan::with_arm(&arm);
    plan.try_push(&via, &rules, law, time)?;
    // Samples stream to the file (bounded memory for any --samples); the summary is the
    // summary kernel's, the same figures whatever else is asked for.
    let summary = evaluator.summaries(&plan, n)?.remove(0);
    if let Some(path) = &a.out {
        let (w, failed) = write_dense(
            &evaluator,
            std::iter::once(Ok(&plan)),
            n,
            DenseOut {
                path,
                f32_output: false,
                start: table::StartTime::default(),
            },
            |_| Ok(()),
        )?;
        if let Some((_, e)) = failed.into_iter().next() {
            return Err(e);
        }
        w.finish()?;
    }
    report::via_points(&via);
    println!(
        "\noptions: tangents {} (both), radial law {}, {}, {} samples, L = {} m",
        a.method.tangents,
        a.method.radial,
        a.method.describe_time(),
        n,
        via.plane_distance()
    );
    println!(
        "arm: l1 = {} m, l2 = {} m, l3 = {} m, reach [{}, {}] m; masses: gnomon's defaults (docs/model.md §7)",
        arm.l1,
        arm.l2,
        arm.l3,
        arm.reach().0,
        arm.reach().1
    );
    if optimal {
        println!(
            "limits: {} (gnomon's defaults for the paper's arm)",
            report::limits(&arm.limits)
        );
    }
    println!("backend: {}\n", evaluator.describe());
    report::summary(&summary);
    let profile = match time {
        gnomon::TimeLaw::TimeOptimal(o) => {
            let p = plan.profile(0)?;
            report::time_optimal(&plan, &arm, &p, o.certify)?;
            Some(p)
        }
        _ => None,
    };
    if let Some(path) = &a.out {
        println!("\nsamples written to {}", path.display());
    }
    if let Some(dir) = a.plots {
        // Pictures need the samples in memory: at most PLOT_SAMPLES of them.
        let samples = eval::samples(&plan, 0, &arm, n.clamp(200, PLOT_SAMPLES))?;
        let fig = gnomon::plot::Figure::new(&via, &plan, 0, &samples, &arm);
        let mut files = gnomon::plot::write_all(&fig, &dir)?;
        if let Some(p) = &profile {
            files.extend(gnomon::plot::phase_plane(
                &dir.join("phase_plane"),
                &plan,
                0,
                &arm,
                p,
            )?);
        }
        for f in files {
            println!("picture: {}", f.display());
        }
    }
    Ok(())
}

/// Samples a picture draws at most (a line has no more pixels than that).
const PLOT_SAMPLES: usize = 20_000;

/// Streams the dense samples of every valid set of `plans` (one chunk after another) into
/// `path` (by extension); `each` sees every plan first (the caller's summaries). A set whose
/// evaluation fails before any of its samples is written is left out and returned with its
/// error (label, error), in order; one that fails later fails the whole output. Memory is
/// bounded whatever the sample count; the writer is returned uncommitted (`finish` puts the
/// file in place), and on any error nothing is left at `path` (the temporary is removed).
#[allow(clippy::type_complexity)]
/// Parses `--start-time` (seconds since the Unix epoch, read to the nanosecond).
fn start_time(s: &str) -> std::result::Result<table::StartTime, String> {
    table::StartTime::parse(s).map_err(|e| match e {
        GnomonError::Input(InputError::BadOption { message, .. }) => message,
        other => other.to_string(),
    })
}

/// Where and how dense samples are written: the path, f32 floats or f64, and the start instant
/// of a stamped format's times.
struct DenseOut<'a> {
    path: &'a Path,
    f32_output: bool,
    start: table::StartTime,
}

/// A dense table written but not yet committed, and the sets left out of it with their errors.
type Written = (Box<dyn table::TableWriter>, Vec<(usize, GnomonError)>);

fn write_dense<P: std::borrow::Borrow<Plan>>(
    evaluator: &Evaluator,
    plans: impl Iterator<Item = Result<P>>,
    n: usize,
    out: DenseOut<'_>,
    mut each: impl FnMut(&Plan) -> Result<()>,
) -> Result<Written> {
    let schema = if out.f32_output {
        table::sample_schema_f32()
    } else {
        table::sample_schema()
    };
    let mut w = table::create_stamped(out.path, &schema, out.start)?;
    let mut batch = Batch::new(&schema);
    let mut failed = vec![];
    for plan in plans {
        let plan = plan?;
        each(plan.borrow())?;
        write_plan(
            evaluator,
            plan.borrow(),
            n,
            (&mut *w, &mut batch, &schema),
            &mut failed,
        )?;
    }
    w.write(&batch)?;
    Ok((w, failed))
}

/// [`write_dense`] of one plan: the samples of its valid sets into the writer's batches; the
/// sets whose evaluation failed before their first sample into `failed`.
fn write_plan(
    evaluator: &Evaluator,
    plan: &Plan,
    n: usize,
    (w, batch, schema): (&mut dyn table::TableWriter, &mut Batch, &[table::Column]),
    failed: &mut Vec<(usize, GnomonError)>,
) -> Result<()> {
    let mut failure = None;
    let sets: Vec<usize> = (0..plan.len())
        .filter(|&i| plan.status(i).is_none())
        .collect();
    evaluator.samples_for_each(plan, &sets, n, |set, first, rows, result| {
        if failure.is_some() || interrupted() {
            return;
        }
        match result {
            // Nothing of the set written yet: the set alone is left out.
            Err(e) if first == 0 => {
                failed.push((plan.label(set), e));
                return;
            }
            Err(e) => {
                failure = Some(e);
                return;
            }
            Ok(()) => {}
        }
        table::push_samples(batch, plan.label(set) as u64, rows);
        if batch.rows() >= 65_536 {
            if let Err(e) = w.write(batch) {
                failure = Some(e);
            }
            *batch = Batch::new(schema);
        }
    })?;
    if interrupted() {
        return Err(GnomonError::Interrupted);
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

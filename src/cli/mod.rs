//! Subcommands: `paper`, `eval`, `bench`, `sweep`, `plot`, `info`.

mod bench;
mod method;
mod report;
mod sweep;

use clap::{Args, Parser, Subcommand};
use gnomon::io::table::{self, Batch};
use gnomon::io::Job;
use gnomon::{eval, Arm, BackendChoice, Evaluator, GnomonError, Plan, Result, ViaPoints};
use std::path::PathBuf;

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

#[derive(Subcommand)]
enum Command {
    /// The paper example (MODEL §9.2) with the defaults: via-points, options and summary.
    Paper(PaperArgs),
    /// Evaluates a job file into sample and/or summary files (.csv, .parquet, .npz, .npy).
    Eval(EvalArgs),
    /// Throughput of the CPU reference and the GPU, dense and summary-only, in samples/s.
    Bench(bench::BenchArgs),
    /// Summaries of many candidate sets (generated or from a file): resumable, shardable.
    Sweep(sweep::SweepArgs),
    /// Version, the GPU adapter in use and its relevant limits, and the CPU thread count.
    Info,
    /// Pictures of one set of a job: gnomonic plane, 3D trajectory, time plots (SVG and PNG).
    Plot(PlotArgs),
}

#[derive(Args)]
struct PlotArgs {
    /// The job file (JSON).
    #[arg(long)]
    job: PathBuf,
    /// Which set of the job.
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
    /// cpu: the f64 reference; gpu: the f32 GPU path; auto: GPU if any adapter, else CPU.
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
    /// Draw the figures (gnomonic plane, 3D trajectory, time plots) into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
}

#[derive(Args)]
struct EvalArgs {
    /// The job file (JSON).
    #[arg(long)]
    job: PathBuf,
    /// Per-sample output (.csv, .parquet, .npz or .npy).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Per-set summary output (.csv, .parquet, .npz or .npy).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// cpu: the f64 reference; gpu: the f32 GPU path; auto: GPU if any adapter, else CPU.
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
}

/// Runs the CLI and returns the exit code: 0 on success, 2 on bad input or a failed write.
pub fn run() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Paper(a) => paper(a),
        Command::Eval(a) => eval_job(a),
        Command::Bench(a) => bench::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Info => info(),
        Command::Plot(a) => plot(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("gnomon: {e}");
            2
        }
    }
}

fn plot(a: PlotArgs) -> Result<()> {
    let job = Job::read(&a.job)?;
    if a.set >= job.sets.len() {
        return Err(GnomonError::Job {
            path: a.job.clone(),
            message: format!("--set {}: the job has {} set(s)", a.set, job.sets.len()),
        });
    }
    let via = job.via_points(a.set)?;
    let plan = Plan::single(&via, &job.rules(a.set)?, job.radial_law(), job.time_law())
        .map_err(|e| e.in_set(a.set))?;
    let samples = eval::samples(&plan, 0, &job.arm, job.samples.max(200))?;
    let fig = gnomon::plot::Figure::new(&via, &plan, 0, &samples, &job.arm);
    for f in gnomon::plot::write_all(&fig, &a.out)? {
        println!("{}", f.display());
    }
    Ok(())
}

fn info() -> Result<()> {
    println!("gnomon {}", env!("CARGO_PKG_VERSION"));
    println!("CPU threads: {}", rayon::current_num_threads());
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
            println!("  workgroup size in use: {}", g.workgroup_size());
        }
        Err(e) => println!("GPU adapter: none ({e}); --backend auto uses the CPU"),
    }
    Ok(())
}

fn paper(a: PaperArgs) -> Result<()> {
    let via = ViaPoints::paper();
    let (rules, law, time) = a.method.method()?;
    let n = a.method.samples;
    let evaluator = Evaluator::new(a.backend, Arm::default())?;
    let arm = *evaluator.arm();
    let plan = Plan::single(&via, &rules, law, time)?;
    let mut samples = vec![eval::Sample::default(); n];
    evaluator
        .samples_into(&plan, &[0], n, &mut samples)?
        .remove(0)?;
    let summary = eval::Summary::from_samples(&plan, 0, &arm, &samples);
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
        "arm: l1 = {} m, l2 = {} m, l3 = {} m, reach [{}, {}] m; masses: gnomon's defaults (MODEL §7)",
        arm.l1,
        arm.l2,
        arm.l3,
        arm.reach().0,
        arm.reach().1
    );
    println!("backend: {}\n", evaluator.describe());
    report::summary(&summary);
    if let Some(path) = a.out {
        let schema = table::sample_schema();
        let mut w = table::create(&path, &schema)?;
        let mut batch = Batch::new(&schema);
        table::push_samples(&mut batch, 0, &samples);
        w.write(&batch)?;
        w.finish()?;
        println!("\nsamples written to {}", path.display());
    }
    if let Some(dir) = a.plots {
        let fig = gnomon::plot::Figure::new(&via, &plan, 0, &samples, &arm);
        for f in gnomon::plot::write_all(&fig, &dir)? {
            println!("picture: {}", f.display());
        }
    }
    Ok(())
}

fn eval_job(a: EvalArgs) -> Result<()> {
    if a.out.is_none() && a.summary.is_none() {
        return Err(GnomonError::Job {
            path: a.job.clone(),
            message: "nothing to write: give --out SAMPLES.csv and/or --summary SUMMARY.csv".into(),
        });
    }
    // Unknown output formats fail before any work.
    for p in a.out.iter().chain(&a.summary) {
        table::Format::of(p)?;
    }
    let job = Job::read(&a.job)?;
    let plan = job.plan();
    // Bad input stops `eval` before anything is written (a sweep records it instead).
    if let Some(e) = (0..plan.len()).find_map(|i| plan.status(i)) {
        return Err(e.clone());
    }
    let evaluator = Evaluator::new(a.backend, job.arm)?;
    eprintln!("gnomon: {}", evaluator.describe());
    let arm = job.arm;
    let n = job.samples;
    let summaries = match &a.out {
        Some(path) => {
            // Dense, streamed set by set into the table; summaries from the same samples.
            let schema = table::sample_schema();
            let mut w = table::create(path, &schema)?;
            let mut batch = Batch::new(&schema);
            let mut sums = Vec::with_capacity(plan.len());
            let mut failure = None;
            let sets: Vec<usize> = (0..plan.len()).collect();
            evaluator.samples_for_each(&plan, &sets, n, |set, rows, result| {
                if failure.is_some() {
                    return;
                }
                if let Err(e) = result {
                    failure = Some(e);
                    return;
                }
                table::push_samples(&mut batch, set as u64, rows);
                if batch.rows() >= 65_536 {
                    if let Err(e) = w.write(&batch) {
                        failure = Some(e);
                    }
                    batch = Batch::new(&schema);
                }
                sums.push(eval::Summary::from_samples(&plan, set, &arm, rows));
            })?;
            if let Some(e) = failure {
                return Err(e);
            }
            w.write(&batch)?;
            w.finish()?;
            sums
        }
        None => evaluator.summaries(&plan, n)?,
    };
    if let Some(sp) = &a.summary {
        if let Some(s) = summaries.iter().find(|s| s.status != eval::Status::Ok) {
            return Err(GnomonError::Job {
                path: a.job.clone(),
                message: format!("evaluation failed: {:?}", s.status),
            });
        }
        let schema = table::summary_schema();
        let mut w = table::create(sp, &schema)?;
        let mut batch = Batch::new(&schema);
        for (i, s) in summaries.iter().enumerate() {
            table::push_summary(&mut batch, i as u64, s);
        }
        w.write(&batch)?;
        w.finish()?;
    }
    Ok(())
}

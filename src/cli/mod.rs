//! Subcommands: `paper`, `eval`.

mod report;

use clap::{Args, Parser, Subcommand};
use gnomon::error::Interpolant;
use gnomon::io::csv::{SampleWriter, SummaryWriter};
use gnomon::io::{AtomicFile, Job};
use gnomon::{
    eval, Arm, GnomonError, Plan, RadialLaw, Result, Rules, TangentRule, TimeLaw, ViaPoints,
};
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
    /// Evaluates a job file into sample and/or summary CSVs.
    Eval(EvalArgs),
}

#[derive(Args)]
struct PaperArgs {
    /// Write the samples to this CSV.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Samples, uniform in time, both ends included.
    #[arg(long, default_value_t = 1000)]
    samples: usize,
    /// Tangent rule for both interpolants (pchip, catmull-rom, akima, makima, natural,
    /// not-a-knot, periodic; C2 rules need --radial theta).
    #[arg(long, default_value = "pchip")]
    tangents: String,
    /// Radial law: l over phi (the paper's) or over theta.
    #[arg(long, default_value = "phi", value_parser = ["phi", "theta"])]
    radial: String,
    /// Constant rate of the base joint (rad/s).
    #[arg(long, default_value_t = 1.0)]
    omega: f64,
}

#[derive(Args)]
struct EvalArgs {
    /// The job file (JSON).
    #[arg(long)]
    job: PathBuf,
    /// Per-sample CSV.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Per-set summary CSV.
    #[arg(long)]
    summary: Option<PathBuf>,
}

/// Runs the CLI and returns the exit code: 0 on success, 2 on bad input or a failed write.
pub fn run() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Paper(a) => paper(a),
        Command::Eval(a) => eval_job(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("gnomon: {e}");
            2
        }
    }
}

fn paper(a: PaperArgs) -> Result<()> {
    let via = ViaPoints::paper();
    let rule = TangentRule::from_name(&a.tangents, None, Interpolant::Polar)?;
    let law = if a.radial == "theta" {
        RadialLaw::Theta
    } else {
        RadialLaw::Phi
    };
    let time = TimeLaw::ConstantRate { omega: a.omega };
    let arm = Arm::default();
    let plan = Plan::single(&via, &Rules::both(rule), law, time)?;
    let samples = eval::samples(&plan, 0, &arm, a.samples)?;
    let summary = eval::Summary::from_samples(&plan, 0, &arm, &samples);
    report::via_points(&via);
    println!(
        "\noptions: tangents {} (both), radial law {}, constant rate omega = {} rad/s, {} samples, L = {} m",
        a.tangents, a.radial, a.omega, a.samples, via.plane_distance()
    );
    println!(
        "arm: l1 = {} m, l2 = {} m, l3 = {} m, reach [{}, {}] m; masses: gnomon's defaults (MODEL §7)\n",
        arm.l1, arm.l2, arm.l3, arm.reach().0, arm.reach().1
    );
    report::summary(&summary);
    if let Some(path) = a.out {
        write_samples(&path, &[(0, &samples[..])])?;
        println!("\nsamples written to {}", path.display());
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
    let job = Job::read(&a.job)?;
    let plan = job.plan();
    if let Some(e) = (0..plan.len()).find_map(|i| plan.status(i)) {
        return Err(e.clone());
    }
    let arm = job.arm;
    let n = job.samples;
    match &a.out {
        Some(path) => {
            // Dense: evaluate all sets (all cores), summarise from the same samples.
            let mut rows = vec![eval::Sample::default(); plan.len() * n];
            for r in eval::batch_samples_into(&plan, &arm, n, &mut rows)? {
                r?;
            }
            let sets: Vec<(usize, &[eval::Sample])> = rows.chunks(n).enumerate().collect();
            if let Some(sp) = &a.summary {
                let sums: Vec<_> = sets
                    .iter()
                    .map(|(i, s)| eval::Summary::from_samples(&plan, *i, &arm, s))
                    .collect();
                write_summaries(sp, &sums)?;
            }
            write_samples(path, &sets)?;
        }
        None => {
            let sums = eval::summaries(&plan, &arm, n)?;
            if let Some(Some(e)) = sums
                .iter()
                .enumerate()
                .find_map(|(i, s)| (s.status != eval::Status::Ok).then(|| plan.status(i).cloned()))
            {
                return Err(e);
            }
            write_summaries(a.summary.as_ref().unwrap(), &sums)?;
        }
    }
    Ok(())
}

fn write_samples(path: &std::path::Path, sets: &[(usize, &[eval::Sample])]) -> Result<()> {
    let mut w = SampleWriter::new(AtomicFile::create(path)?, path)?;
    for (i, s) in sets {
        w.write(*i, s)?;
    }
    w.into_inner()?.commit()
}

fn write_summaries(path: &std::path::Path, sums: &[eval::Summary]) -> Result<()> {
    let mut w = SummaryWriter::new(AtomicFile::create(path)?, path)?;
    for (i, s) in sums.iter().enumerate() {
        w.write(i, s)?;
    }
    w.into_inner()?.commit()
}

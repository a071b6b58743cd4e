//! `gnomon optimize`: every set of a job is a start; the optimised sets come out as a job that
//! `gnomon eval` evaluates to exactly the summary written beside it (docs/model.md §13,
//! `gnomon::optimize`).

use clap::{Args, ValueEnum};
use gnomon::error::InputError;
use gnomon::io::job::Angles;
use gnomon::io::{table, AtomicFile, Job};
use gnomon::optimize::{
    self, Bounds, Fix, Freedom, LimitHandling, Objective, Optimized, Outcome, Settings,
};
use gnomon::{Evaluator, GnomonError, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

#[derive(Args)]
pub(super) struct OptimizeArgs {
    /// The job file (JSON): its sets are the starts, its method (rules, laws, arm, samples)
    /// the problem's.
    #[arg(long)]
    job: PathBuf,
    /// What to minimise: summary fields with weights, `field[:weight],...` (e.g.
    /// `energy,rms_q2:0.1`), plus the penalties (--penalty).
    #[arg(long)]
    minimize: String,
    /// The optimised sets, as a job file (the input job's method, its sets moved).
    #[arg(long)]
    out: PathBuf,
    /// The optimised sets' summaries (.csv, .parquet, .npz or .npy): what `gnomon eval`
    /// gives for --out.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// One row per set: its status, the objective before and after, iterations, evaluations.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Perturbed starts per set besides the set itself; each set's best is kept.
    #[arg(long, default_value_t = 0)]
    starts: usize,
    /// Seed of the perturbed starts.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The coordinates that move (of the interior via-points, and of the ends with
    /// --free-ends).
    #[arg(long, value_delimiter = ',', default_value = "theta,phi,l", value_parser = ["theta", "phi", "l"])]
    free: Vec<String>,
    /// Move the first and last via-points too (a closed loop's shared point; theta_0 and the
    /// span of an open set).
    #[arg(long)]
    free_ends: bool,
    /// Hold single coordinates at their start, on top of --free: `K` (all of via-point K,
    /// 0-based) or `K:coord[+coord]`, comma separated (e.g. `3,5:phi,7:theta+l`). A held
    /// interior theta splits the gaps into runs that keep their sums.
    #[arg(long)]
    fix: Option<String>,
    /// theta within its start +- this (the job's angle unit). theta moves through its gaps,
    /// so its bounds are a penalty (with --penalty's weight; held under --limits constraint).
    #[arg(long)]
    theta_step: Option<f64>,
    /// theta within LO,HI too (the job's angle unit), as --theta-step.
    #[arg(long, value_delimiter = ',', num_args = 2)]
    theta_range: Option<Vec<f64>>,
    /// phi within its start +- this (the job's angle unit).
    #[arg(long)]
    phi_step: Option<f64>,
    /// l within its start +- this (m).
    #[arg(long)]
    l_step: Option<f64>,
    /// phi within LO,HI too (the job's angle unit).
    #[arg(long, value_delimiter = ',', num_args = 2)]
    phi_range: Option<Vec<f64>>,
    /// l within LO,HI too (m).
    #[arg(long, value_delimiter = ',', num_args = 2)]
    l_range: Option<Vec<f64>>,
    /// The least theta gap between consecutive via-points (the job's angle unit; default
    /// 0.02 rad).
    #[arg(long)]
    min_gap: Option<f64>,
    /// Weight of the penalties reach_excess + phi_excess + limit_excess in the objective.
    #[arg(long, default_value_t = 1e3)]
    penalty: f64,
    /// How the limits, the reach and phi's range are held: a weighted penalty, or
    /// constraints (the penalty method: the weight grows until they hold).
    #[arg(long, value_enum, default_value_t = LimitsArg::Penalty)]
    limits: LimitsArg,
    /// PANOC's iteration limit per start.
    #[arg(long, default_value_t = 100)]
    max_iter: usize,
    /// PANOC's tolerance on its fixed-point residual.
    #[arg(long, default_value_t = 1e-4)]
    tolerance: f64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum LimitsArg {
    Penalty,
    Constraint,
}

pub(super) fn run(a: OptimizeArgs) -> Result<()> {
    gnomon::io::refuse_same_paths(&[
        ("--job", Some(&a.job)),
        ("--out", Some(&a.out)),
        ("--summary", a.summary.as_ref()),
        ("--report", a.report.as_ref()),
    ])?;
    if let Some(p) = &a.summary {
        table::Format::of(p)?;
    }
    let job = Job::read(&a.job)?;
    job.check_method()?;
    let limits = match a.limits {
        LimitsArg::Penalty => LimitHandling::Penalty,
        LimitsArg::Constraint => LimitHandling::Constraint,
    };
    let objective = Objective::parse(&a.minimize, a.penalty, limits)?;
    let angle = |x: f64| match job.angles {
        Angles::Deg => x.to_radians(),
        Angles::Rad => x,
    };
    let freedom = Freedom {
        theta: a.free.iter().any(|f| f == "theta"),
        phi: a.free.iter().any(|f| f == "phi"),
        l: a.free.iter().any(|f| f == "l"),
        ends: a.free_ends,
        fixed: a
            .fix
            .as_deref()
            .map(Fix::parse_list)
            .transpose()?
            .unwrap_or_default(),
    };
    let bounds = Bounds {
        theta_step: a.theta_step.map(angle),
        theta_range: a.theta_range.as_deref().map(|r| (angle(r[0]), angle(r[1]))),
        phi_step: a.phi_step.map(angle),
        l_step: a.l_step,
        phi_range: a.phi_range.as_deref().map(|r| (angle(r[0]), angle(r[1]))),
        l_range: a.l_range.as_deref().map(|r| (r[0], r[1])),
        min_gap: a.min_gap.map_or(Bounds::default().min_gap, angle),
    };
    let settings = Settings {
        samples: job.samples,
        max_iterations: a.max_iter,
        tolerance: a.tolerance,
        starts: a.starts,
        seed: a.seed,
    };
    if !(a.tolerance.is_finite() && a.tolerance > 0.0) {
        return Err(bad(
            "tolerance",
            format!("{} must be finite and > 0", a.tolerance),
        ));
    }
    let plan = job.plan();
    let bar = progress_bar(plan.len() as u64, a.quiet);
    let results = optimize::optimize_each(
        &plan,
        &job.arm,
        (&objective, &freedom, bounds, settings),
        |_| bar.inc(1),
    );
    bar.finish_and_clear();
    let out_job = optimised_job(&job, &results);
    // The summaries of the job as written: what `gnomon eval --job OUT` gives.
    let written = Job::parse(&out_job.to_json()).map_err(|e| bad("out", e.to_string()))?;
    let written_plan = written.plan();
    let summaries = Evaluator::cpu(written.arm).summaries(&written_plan, written.samples)?;
    let mut file = AtomicFile::create(&a.out)?;
    writeln!(file, "{}", out_job.to_json()).map_err(|e| GnomonError::io(&a.out, e))?;
    if let Some(path) = &a.summary {
        let mut w = table::create(path, &table::summary_schema())?;
        let labels: Vec<u64> = (0..written_plan.len())
            .map(|i| written_plan.label(i) as u64)
            .collect();
        w.write_summaries(&labels, &summaries)?;
        w.finish()?;
    }
    if let Some(path) = &a.report {
        write_report(path, &plan, &results)?;
    }
    file.commit()?;
    print_outcomes(&plan, &results);
    let failed = results
        .iter()
        .filter(|r| !matches!(r, Ok(o) if !matches!(o.outcome, Outcome::InfeasibleStart(_))))
        .count();
    if failed == results.len() && !results.is_empty() {
        return Err(bad("job", "no set could be optimised (see above)".into()));
    }
    Ok(())
}

fn bad(option: &'static str, message: String) -> GnomonError {
    InputError::BadOption { option, message }.into()
}

fn progress_bar(sets: u64, quiet: bool) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() && !quiet {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(sets), target);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} sets optimised  ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

/// The job with each optimised set's via-points in the job's angle unit (a set that could
/// not start keeps its own).
fn optimised_job(job: &Job, results: &[Result<Optimized>]) -> Job {
    let mut out = job.clone();
    for (spec, r) in out.sets.iter_mut().zip(results) {
        if let Ok(o) = r {
            if matches!(o.outcome, Outcome::InfeasibleStart(_)) {
                continue;
            }
            let unit = |x: &[f64]| match job.angles {
                Angles::Deg => x.iter().map(|v| v.to_degrees()).collect(),
                Angles::Rad => x.to_vec(),
            };
            spec.theta = unit(o.via.theta());
            spec.phi = unit(o.via.phi());
            spec.l = o.via.l().to_vec();
        }
    }
    out
}

fn outcome_row(r: &Result<Optimized>) -> (String, f64, f64, usize, usize, String) {
    match r {
        Ok(o) => {
            let why = match &o.outcome {
                Outcome::InfeasibleStart(m) => m.clone(),
                _ => String::new(),
            };
            (
                o.outcome.name().into(),
                o.start_objective,
                o.objective,
                o.iterations,
                o.evaluations,
                why,
            )
        }
        Err(e) => ("invalid".into(), f64::NAN, f64::NAN, 0, 0, e.to_string()),
    }
}

fn print_outcomes(plan: &gnomon::Plan, results: &[Result<Optimized>]) {
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for (i, r) in results.iter().enumerate() {
        let (status, before, after, it, ev, why) = outcome_row(r);
        if results.len() <= 20 {
            let tail = if why.is_empty() {
                String::new()
            } else {
                format!(": {why}")
            };
            println!(
                "set {}: {status}, objective {before:.6} -> {after:.6} ({it} iterations, {ev} evaluations){tail}",
                plan.label(i)
            );
        }
        *counts.entry(status).or_default() += 1;
    }
    let list: Vec<String> = counts.iter().map(|(k, v)| format!("{v} {k}")).collect();
    println!("{} sets: {}", results.len(), list.join(", "));
}

fn write_report(
    path: &std::path::Path,
    plan: &gnomon::Plan,
    results: &[Result<Optimized>],
) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    let mut text =
        String::from("set,status,start_objective,objective,iterations,evaluations,message\n");
    for (i, r) in results.iter().enumerate() {
        let (status, before, after, it, ev, why) = outcome_row(r);
        let num = |x: f64| {
            if x.is_nan() {
                String::new()
            } else {
                format!("{x:e}")
            }
        };
        let why = why.replace('"', "\"\"");
        text.push_str(&format!(
            "{},{status},{},{},{it},{ev},\"{why}\"\n",
            plan.label(i),
            num(before),
            num(after)
        ));
    }
    file.write_all(text.as_bytes())
        .map_err(|e| GnomonError::io(path, e))?;
    file.commit()
}

//! `gnomon bench`: throughput of every path on random sets of the same shape as the criterion
//! benchmark (8 via-points, pchip, radial law phi, constant rate), in samples/s.

use clap::Args;
use gnomon::eval;
use gnomon::generate::Generator;
use gnomon::gpu::{GpuEvaluator, GpuOptions, Precision};
use gnomon::{Arm, Plan, RadialLaw, Result, Rules, TimeLaw};
use std::time::Instant;

#[derive(Args, Clone)]
pub(super) struct BenchArgs {
    /// Batch sizes (sets), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1000,100000")]
    sets: Vec<usize>,
    /// Samples per set.
    #[arg(long, default_value_t = 1000)]
    samples: usize,
    /// Via-points per set.
    #[arg(long, default_value_t = 8)]
    via: usize,
    /// Skip the GPU rows.
    #[arg(long)]
    cpu_only: bool,
    /// Skip the one-thread CPU rows (slow at large sizes).
    #[arg(long)]
    no_single_thread: bool,
    /// Skip the f64 GPU rows (`gpu64`, run where the adapter has f64 shaders).
    #[arg(long)]
    no_gpu64: bool,
    /// GPU workgroup size (power of two, 32..=128; at most 64 for the f64 rows, which take
    /// the smaller of the two).
    #[arg(long, default_value_t = 64)]
    workgroup: u32,
    /// Bench the sets, method and sample count of this job file instead of generated sets
    /// (the default arm's forces; the job's time law and rules).
    #[arg(long)]
    job: Option<std::path::PathBuf>,
    /// Print every row as JSON (an array of objects: path, sets, samples, samples/s end to end
    /// and kernel-only, backend, adapter, driver, software) instead of the table.
    #[arg(long)]
    json: bool,
}

fn plan(sets: usize, via: usize, arm: &Arm) -> Plan {
    let g = Generator::new(1, via, arm);
    let via_points: Vec<gnomon::ViaPoints> = (0..sets as u64)
        .map(|i| g.set(i).expect("generator ranges are valid"))
        .collect();
    plan_of(&via_points, arm)
}

/// The CPU stage on all cores (what the `cpu plan` row times).
fn plan_of(via: &[gnomon::ViaPoints], arm: &Arm) -> Plan {
    Plan::build_parallel(arm, via.len(), |p, i| {
        p.push(
            &via[i],
            &Rules::default(),
            RadialLaw::Phi,
            TimeLaw::default(),
        );
    })
}

fn rate(samples: f64, seconds: f64) -> String {
    format!("{:>10.2} M/s", samples / seconds / 1e6)
}

pub(super) fn run(a: BenchArgs) -> Result<()> {
    let arm = Arm::default();
    // The f32 kernels, then the f64 ones where the adapter has f64 shaders.
    let mut gpus: Vec<(&str, GpuEvaluator)> = vec![];
    if !a.cpu_only {
        let f32 = GpuEvaluator::new(GpuOptions {
            workgroup_size: a.workgroup,
            ..GpuOptions::default()
        })?;
        let f64 = f32.adapter().f64 && !a.no_gpu64;
        gpus.push(("gpu", f32));
        if f64 {
            let most = gnomon::gpu::max_workgroup(Precision::F64.bytes());
            gpus.push((
                "gpu64",
                GpuEvaluator::new(GpuOptions {
                    workgroup_size: a.workgroup.min(most),
                    precision: Precision::F64,
                    ..GpuOptions::default()
                })?,
            ));
        }
    }
    if !a.json {
        println!("CPU threads: {}", rayon::current_num_threads());
        for (name, g) in &gpus {
            println!(
                "{name}: {} (workgroup {}, {})",
                g.adapter(),
                g.workgroup_size(),
                g.precision().name()
            );
        }
        println!(
            "{:<12} {:<28} {:>14} {:>14}",
            "sets", "path", "end-to-end", "kernel-only"
        );
    }
    let mut json_rows: Vec<serde_json::Value> = vec![];
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread");
    let job = a
        .job
        .as_deref()
        .map(gnomon::io::job::Job::read)
        .transpose()?;
    let batches: Vec<(usize, Plan, usize)> = match &job {
        Some(j) => vec![(j.sets.len(), j.plan(), j.samples)],
        None => a
            .sets
            .iter()
            .map(|&sets| (sets, plan(sets, a.via, &arm), a.samples))
            .collect(),
    };
    for (sets, p, samples) in batches {
        let a = BenchArgs {
            samples,
            sets: vec![],
            job: None,
            ..a.clone()
        };
        let total = (sets * a.samples) as f64;
        let mut row = |path: &str, secs: f64, kernel: Option<f64>| {
            if a.json {
                let planning = path.starts_with("cpu plan");
                let backend = path.split_whitespace().next().unwrap_or("cpu");
                let on_gpu = backend.starts_with("gpu");
                let adapter = gpus.first().filter(|_| on_gpu).map(|(_, g)| g.adapter());
                json_rows.push(serde_json::json!({
                    "path": path,
                    "sets": sets,
                    "samples": a.samples,
                    "samples_per_s": total / secs,
                    "sets_per_s": planning.then(|| sets as f64 / secs),
                    "kernel_samples_per_s": kernel.map(|k| total / k),
                    "backend": backend,
                    "threads": if path.contains("1 thread") { 1 } else { rayon::current_num_threads() },
                    "adapter": adapter.map(|d| d.name.clone()),
                    "adapter_backend": adapter.map(|d| d.backend.clone()),
                    "driver": adapter.map(|d| d.driver.clone()),
                    "software": adapter.map(|d| d.software),
                }));
                return;
            }
            println!(
                "{:<12} {:<28} {:>14} {:>14}",
                sets,
                path,
                rate(total, secs),
                kernel.map_or("-".to_string(), |k| rate(total, k))
            );
        };
        // The median of as many runs as fit in half a second (one at least): a single run
        // of a short row (planning 10,000 sets takes 10 ms) is at the mercy of the scheduler.
        let time = |f: &mut dyn FnMut()| {
            let start = Instant::now();
            let mut runs = Vec::new();
            while runs.is_empty() || start.elapsed().as_secs_f64() < 0.5 {
                let t = Instant::now();
                f();
                runs.push(t.elapsed().as_secs_f64());
            }
            runs.sort_by(f64::total_cmp);
            runs[runs.len() / 2]
        };
        if job.is_none() {
            // The CPU stage alone (tangents, coefficients, segment tables), its rate in
            // samples/s of the batch it plans (and sets/s in --json), so that end to end is
            // 1 / (1 / plan + 1 / evaluation).
            let g = Generator::new(1, a.via, &arm);
            let via: Vec<gnomon::ViaPoints> = (0..sets as u64)
                .map(|i| g.set(i).expect("generator ranges are valid"))
                .collect();
            let s = time(&mut || drop(plan_of(&via, &arm)));
            row("cpu plan, all threads", s, None);
        }
        if !a.no_single_thread {
            let s = time(&mut || {
                one.install(|| eval::summaries(&p, &arm, a.samples).map(drop))
                    .ok();
            });
            row("cpu summary, 1 thread", s, None);
        }
        let s = time(&mut || {
            eval::summaries(&p, &arm, a.samples).map(drop).ok();
        });
        row("cpu summary, all threads", s, None);
        let cpu = gnomon::Evaluator::cpu(arm);
        let all: Vec<usize> = (0..sets).collect();
        let s = time(&mut || {
            cpu.samples_for_each(&p, &all, a.samples, |_, _, _, _| {})
                .ok();
        });
        row("cpu dense, all threads", s, None);
        if !a.no_single_thread {
            let s = time(&mut || {
                one.install(|| cpu.samples_for_each(&p, &all, a.samples, |_, _, _, _| {}))
                    .ok();
            });
            row("cpu dense, 1 thread", s, None);
        }
        for (name, g) in &gpus {
            // Warm-up: the first dispatch of each kernel compiles its shader.
            let warm = plan(4, a.via, &arm);
            g.summaries(&warm, &arm, a.samples)?;
            g.samples_for_each(&warm, &[0, 1, 2, 3], &arm, a.samples, |_, _, _, _| {})?;
            let s = time(&mut || {
                g.summaries(&p, &arm, a.samples).map(drop).ok();
            });
            row(&format!("{name} summary"), s, g.last_kernel_seconds());
            let s = time(&mut || {
                g.samples_for_each(&p, &all, &arm, a.samples, |_, _, _, _| {})
                    .ok();
            });
            row(
                &format!("{name} dense (readback to f64)"),
                s,
                g.last_kernel_seconds(),
            );
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json_rows).expect("rows serialize")
        );
    }
    Ok(())
}

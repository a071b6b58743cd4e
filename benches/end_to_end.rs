//! End to end against the kernel, side by side, in samples/s ("elements"): the commands a user
//! runs (`gnomon sweep --backend cpu` to CSV; `gnomon eval --summary` of the same sets as a job
//! file), each a whole process (start, reading, planning, evaluation, writing, sync), and the
//! kernel they wrap (`eval::summaries` of the planned sets, all threads), for 10,000 and
//! 100,000 sets x 1,000 samples of 8 via-points (pchip, radial law phi, constant rate). The
//! issue's target: each command at >= 90% of the kernel's rate.
//!
//! `cargo bench --bench end_to_end`
#![allow(missing_docs)] // criterion_group! defines an undocumented pub fn

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use gnomon::eval;
use gnomon::generate::Generator;
use gnomon::{Arm, Plan, RadialLaw, Rules, TimeLaw};
use std::process::Command;
use std::time::Duration;

const SAMPLES: usize = 1000;

fn gnomon(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_gnomon"))
        .args(args)
        .output()
        .expect("the gnomon binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The sweep's sets (seed 1), planned as the sweep plans them.
fn plan(sets: usize) -> Plan {
    let arm = Arm::default();
    let g = Generator::new(1, 8, &arm);
    let via: Vec<_> = (0..sets as u64).map(|i| g.set(i).unwrap()).collect();
    Plan::build_parallel(&arm, sets, |p, i| {
        p.push(
            &via[i],
            &Rules::default(),
            RadialLaw::Phi,
            TimeLaw::default(),
        );
    })
}

fn end_to_end(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let arm = Arm::default();
    for sets in [10_000usize, 100_000] {
        let n = sets.to_string();
        let job = dir.path().join(format!("job{sets}.json"));
        let (job, csv, summary) = (
            job.to_str().unwrap().to_string(),
            dir.path().join("sweep.csv"),
            dir.path().join("summary.csv"),
        );
        gnomon(&["sets", "--sets", &n, "--out", &job]);
        let plan = plan(sets);
        let mut g = c.benchmark_group(format!("end-to-end/{sets}-sets"));
        g.throughput(Throughput::Elements((sets * SAMPLES) as u64));
        g.sample_size(10);
        g.measurement_time(Duration::from_secs(if sets > 10_000 { 25 } else { 5 }));
        g.bench_function("kernel", |b| {
            b.iter(|| eval::summaries(&plan, &arm, SAMPLES).unwrap());
        });
        // Each run writes a new file (the last one's output removed, untimed): replacing a
        // file makes the file system free the old one's blocks inside the command (15-40 ms
        // for 40 MB on this project's machine, whose disk is mounted with `discard`).
        let fresh = |paths: &[&std::path::Path]| {
            for p in paths {
                let _ = std::fs::remove_file(p);
            }
        };
        let identity = dir.path().join("sweep.csv.sweep.json");
        g.bench_function("sweep-csv", |b| {
            b.iter_batched(
                || fresh(&[&csv, &identity]),
                |()| {
                    let out = csv.to_str().unwrap();
                    gnomon(&[
                        "sweep",
                        "--sets",
                        &n,
                        "--seed",
                        "1",
                        "--out",
                        out,
                        "--backend",
                        "cpu",
                        "--quiet",
                    ]);
                },
                BatchSize::PerIteration,
            );
        });
        g.bench_function("eval-summary-csv", |b| {
            b.iter_batched(
                || fresh(&[&summary]),
                |()| {
                    gnomon(&[
                        "eval",
                        "--job",
                        &job,
                        "--summary",
                        summary.to_str().unwrap(),
                        "--backend",
                        "cpu",
                    ]);
                },
                BatchSize::PerIteration,
            );
        });
        g.finish();
    }
}

/// What the stages around the kernel cost a set, each on one thread, in sets/s: the budget
/// that 90% leaves them is a tenth of the kernel's CPU time a set (2 cores x 150 ms / 10,000
/// sets = 30 us here, so 3.3 us), and `eval` spends its parse, its planning and its row
/// formatting of every set, the sweep its generation, planning and formatting.
fn stages(c: &mut Criterion) {
    const SETS: usize = 10_000;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("job.json");
    gnomon(&[
        "sets",
        "--sets",
        &SETS.to_string(),
        "--out",
        path.to_str().unwrap(),
    ]);
    let text = std::fs::read(&path).unwrap();
    let job = gnomon::io::Job::parse_slice(&text).unwrap();
    let arm = Arm::default();
    let sums = eval::summaries(&job.plan(), &arm, SAMPLES).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group(format!("stages/{SETS}-sets/1-thread"));
    g.throughput(Throughput::Elements(SETS as u64));
    g.sample_size(20);
    g.bench_function("parse-job", |b| {
        b.iter(|| gnomon::io::Job::parse_slice(&text).unwrap());
    });
    g.bench_function("plan-job", |b| b.iter(|| one.install(|| job.plan())));
    g.bench_function("generate-and-plan", |b| {
        b.iter(|| one.install(|| plan(SETS)));
    });
    g.bench_function("format-summary-rows", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(SETS * 400);
            let rows = (0..SETS as u64).zip(&sums);
            gnomon::io::csv::append_summary_records(rows, &mut out);
            out
        });
    });
    g.finish();
}

criterion_group!(benches, end_to_end, stages);
criterion_main!(benches);

//! Throughput in samples/s ("elements"): the CPU reference (one thread, all threads) and the
//! GPU (end to end: upload, compute, readback), dense samples and summary-only, for 1,000 and
//! 100,000 sets x 1,000 samples of 8 via-points (pchip, radial law phi, constant rate).
//!
//! `WGPU_BACKEND=vulkan cargo bench --bench throughput` (GPU rows need an adapter; kernel-only
//! GPU times come from `gnomon bench`, which reads the timestamp queries).
#![allow(missing_docs)] // criterion_group! defines an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gnomon::eval::{self, Sample};
use gnomon::generate::Generator;
use gnomon::{Arm, Plan, RadialLaw, Rules, TimeLaw};

const SETS: usize = 1000;
const SAMPLES: usize = 1000;

fn plan(sets: usize) -> Plan {
    let arm = Arm::default();
    let g = Generator::new(1, 8, &arm);
    let mut plan = Plan::new();
    for i in 0..sets as u64 {
        plan.try_push(
            &g.set(i).unwrap(),
            &Rules::default(),
            RadialLaw::Phi,
            TimeLaw::default(),
        )
        .unwrap();
    }
    plan
}

fn cpu(c: &mut Criterion) {
    let arm = Arm::default();
    let plan = plan(SETS);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut rows = vec![Sample::default(); SETS * SAMPLES];
    let mut g = c.benchmark_group("cpu");
    g.throughput(Throughput::Elements((SETS * SAMPLES) as u64));
    g.sample_size(10);
    g.bench_function("summary/1-thread", |b| {
        b.iter(|| one.install(|| eval::summaries(&plan, &arm, SAMPLES).unwrap()));
    });
    g.bench_function("summary/all-threads", |b| {
        b.iter(|| eval::summaries(&plan, &arm, SAMPLES).unwrap());
    });
    g.bench_function("dense/1-thread", |b| {
        b.iter(|| {
            one.install(|| eval::batch_samples_into(&plan, &arm, SAMPLES, &mut rows).unwrap())
        });
    });
    g.bench_function("dense/all-threads", |b| {
        b.iter(|| eval::batch_samples_into(&plan, &arm, SAMPLES, &mut rows).unwrap());
    });
    g.finish();
}

fn gpu(c: &mut Criterion) {
    let Ok(g) = gnomon::gpu::GpuEvaluator::new(Default::default()) else {
        eprintln!("no GPU adapter: the gpu group is left out");
        return;
    };
    eprintln!("GPU: {}", g.adapter());
    let arm = Arm::default();
    for sets in [1_000, 100_000] {
        let plan = plan(sets);
        let all: Vec<usize> = (0..sets).collect();
        let mut group = c.benchmark_group(format!("gpu/{sets}-sets"));
        group.throughput(Throughput::Elements((sets * SAMPLES) as u64));
        group.sample_size(10);
        group.bench_function("summary", |b| {
            b.iter(|| g.summaries(&plan, &arm, SAMPLES).unwrap());
        });
        group.bench_function("dense", |b| {
            b.iter(|| {
                g.samples_for_each(&plan, &all, &arm, SAMPLES, |_, _, _, _| {})
                    .unwrap();
            });
        });
        group.finish();
    }
}

fn cpu_large(c: &mut Criterion) {
    let arm = Arm::default();
    let plan = plan(100_000);
    let mut g = c.benchmark_group("cpu/100000-sets");
    g.throughput(Throughput::Elements((100_000 * SAMPLES) as u64));
    g.sample_size(10);
    g.bench_function("summary/all-threads", |b| {
        b.iter(|| eval::summaries(&plan, &arm, SAMPLES).unwrap());
    });
    g.finish();
}

/// Planning one set of 6,000 via-points under a C2 rule: the banded solve is O(n) (a dense LU
/// took 136 s and 288 MB here).
fn c2_planning(c: &mut Criterion) {
    let n = 6000;
    let via = gnomon::generate::long_smooth_set(n).unwrap();
    let mut g = c.benchmark_group("c2 planning");
    g.throughput(Throughput::Elements(n as u64));
    for rule in [gnomon::TangentRule::Natural, gnomon::TangentRule::NotAKnot] {
        g.bench_function(format!("{} theta, 6000 via-points", rule.name()), |b| {
            b.iter(|| {
                Plan::single(
                    &via,
                    &Rules::both(rule.clone()),
                    RadialLaw::Theta,
                    TimeLaw::default(),
                )
                .unwrap()
            });
        });
    }
    g.finish();
}

/// The CPU stage on all cores: 10,000 sets of 8 via-points planned (tangents, coefficients,
/// segment tables), in sets per second (every GPU sweep is bounded by it on a fast device).
fn planning(c: &mut Criterion) {
    let arm = Arm::default();
    let g = Generator::new(1, 8, &arm);
    let via: Vec<gnomon::ViaPoints> = (0..10_000u64).map(|i| g.set(i).unwrap()).collect();
    let mut group = c.benchmark_group("plan");
    group.throughput(Throughput::Elements(via.len() as u64));
    group.sample_size(20);
    group.bench_function("10000-sets/all-threads", |b| {
        b.iter(|| {
            Plan::build_parallel(&arm, via.len(), |p, i| {
                p.push(
                    &via[i],
                    &Rules::default(),
                    RadialLaw::Phi,
                    TimeLaw::default(),
                );
            })
        });
    });
    group.finish();
}

criterion_group!(benches, cpu, cpu_large, planning, gpu, c2_planning);
criterion_main!(benches);

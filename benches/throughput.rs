//! CPU reference throughput (and, in `gpu.rs`'s bench group, the GPU): 1,000 sets x 1,000
//! samples of 8 via-points, dense samples and summary-only, one thread and all threads.
//!
//! `cargo bench --bench throughput` ; throughput is reported in samples/s ("elements").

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
        plan.push(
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
        b.iter(|| one.install(|| eval::summaries(&plan, &arm, SAMPLES).unwrap()))
    });
    g.bench_function("summary/all-threads", |b| {
        b.iter(|| eval::summaries(&plan, &arm, SAMPLES).unwrap())
    });
    g.bench_function("dense/1-thread", |b| {
        b.iter(|| {
            one.install(|| eval::batch_samples_into(&plan, &arm, SAMPLES, &mut rows).unwrap())
        })
    });
    g.bench_function("dense/all-threads", |b| {
        b.iter(|| eval::batch_samples_into(&plan, &arm, SAMPLES, &mut rows).unwrap())
    });
    g.finish();
}

criterion_group!(benches, cpu);
criterion_main!(benches);

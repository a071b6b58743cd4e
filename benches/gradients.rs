//! Gradients (docs/model.md §13) in samples/s: 10,000 generated sets of 8 via-points (pchip, radial law
//! phi, constant rate, the default arm), 1,000 samples each, the fields of the target
//! (energy, path length, the three RMS and three peak torques, the three penalties) together,
//! on all cores; and the CPU summary of the same sets beside it, for the ratio. Then the same
//! fields under rest-to-rest (the jet pass).
//!
//! `cargo bench --bench gradients`; the JAX peer is `scripts/grad_compare.sh`.
#![allow(missing_docs)] // criterion_group! defines an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gnomon::generate::Generator;
use gnomon::grad::{self, Field};
use gnomon::{Arm, Evaluator, Plan, RadialLaw, Rules, TimeLaw};

const SAMPLES: usize = 1000;

/// The fields the speed target names.
pub const TARGET_FIELDS: [Field; 11] = [
    Field::Energy,
    Field::PathLength,
    Field::RmsQ(0),
    Field::RmsQ(1),
    Field::RmsQ(2),
    Field::PeakQ(0),
    Field::PeakQ(1),
    Field::PeakQ(2),
    Field::ReachExcess,
    Field::PhiExcess,
    Field::LimitExcess,
];

fn plan(arm: &Arm, sets: usize, time: TimeLaw) -> Plan {
    let g = Generator::new(7, 8, arm);
    Plan::build_parallel(arm, sets, |p, i| {
        let via = g.set(i as u64).unwrap();
        p.push(&via, &Rules::default(), RadialLaw::Phi, time);
    })
}

fn gradients(c: &mut Criterion) {
    let arm = Arm::default();
    let sets = 10_000;
    let steady = plan(&arm, sets, TimeLaw::default());
    let mut g = c.benchmark_group("gradients");
    g.sample_size(10);
    g.throughput(Throughput::Elements((sets * SAMPLES) as u64));
    g.bench_function("cpu/all-threads/11-fields", |b| {
        b.iter(|| grad::gradients(&steady, &arm, SAMPLES, &TARGET_FIELDS).unwrap());
    });
    let cpu = Evaluator::cpu(arm);
    g.bench_function("cpu/all-threads/summary", |b| {
        b.iter(|| cpu.summaries(&steady, SAMPLES).unwrap());
    });
    // The other formula law takes the jet pass (`grad::samples`), as do |a| and |jerk|.
    let rest = plan(&arm, sets, TimeLaw::RestToRest { duration: 10.0 });
    g.bench_function("cpu/all-threads/11-fields/rest-to-rest", |b| {
        b.iter(|| grad::gradients(&rest, &arm, SAMPLES, &TARGET_FIELDS).unwrap());
    });
    g.finish();
}

criterion_group!(benches, gradients);
criterion_main!(benches);

//! Time-optimal planning (TOPP-RA, docs/model.md §12) in sets/s ("elements"): generated sets of
//! 8 via-points (pchip, radial law phi) under [`limits`] (every set feasible), on one thread and on all,
//! against the grid size (250, 1000, 4000) and the batch size (250, 1000, 4000 sets), so the
//! cost can be seen to be linear in both; and the grid-only profile (`certify: false`) beside
//! the default certified one, for what keeping the limits between grid points costs; and the
//! duration's gradient of 100 of the sets.
//!
//! `cargo bench --bench time_optimal`; the side-by-side comparison with the `toppra` package
//! is `scripts/toppra_compare.py`.
#![allow(missing_docs)] // criterion_group! defines an undocumented pub fn

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use gnomon::generate::Generator;
use gnomon::grad::{self, Field};
use gnomon::time::TimeOptimal;
use gnomon::{Arm, Limits, Plan, RadialLaw, Rules, TimeLaw, ViaPoints};

/// `Limits::paper_example` with Q2 raised to 15 N m: the generated sets tilt further than
/// the paper's loop, and under 8 N m most could not be held against gravity (infeasible sets
/// stop early and would flatter the figure).
pub fn limits() -> Limits {
    Limits {
        force: [Some(3.0), Some(15.0), Some(15.0)],
        ..Limits::paper_example()
    }
}

fn sets(count: usize, arm: &Arm) -> Vec<ViaPoints> {
    let g = Generator::new(7, 8, arm);
    (0..count as u64).map(|i| g.set(i).unwrap()).collect()
}

fn plan(arm: &Arm, via: &[ViaPoints], grid: usize) -> Plan {
    plan_with(arm, via, grid, true)
}

/// `certify` false: the classic grid-only TOPP-RA, for what certification costs.
fn plan_with(arm: &Arm, via: &[ViaPoints], grid: usize, certify: bool) -> Plan {
    let law = TimeLaw::TimeOptimal(TimeOptimal {
        grid,
        certify,
        ..TimeOptimal::default()
    });
    Plan::build_parallel(arm, via.len(), |p, i| {
        p.push(&via[i], &Rules::default(), RadialLaw::Phi, law);
    })
}

fn time_optimal(c: &mut Criterion) {
    let arm = Arm {
        limits: limits(),
        ..Arm::default()
    };
    let check = plan(&arm, &sets(1000, &arm), 1000);
    assert!((0..check.len()).all(|i| check.status(i).is_none()));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("time-optimal");
    g.sample_size(10);
    let via = sets(1000, &arm);
    for grid in [250, 1000, 4000] {
        g.throughput(Throughput::Elements(via.len() as u64));
        g.bench_with_input(
            BenchmarkId::new("grid/all-threads", grid),
            &grid,
            |b, &grid| {
                b.iter(|| plan(&arm, &via, grid));
            },
        );
    }
    g.bench_function("grid-only/all-threads/1000", |b| {
        b.iter(|| plan_with(&arm, &via, 1000, false));
    });
    g.bench_function("grid/1-thread/1000", |b| {
        b.iter(|| one.install(|| plan(&arm, &via, 1000)));
    });
    for count in [250, 4000] {
        let via = sets(count, &arm);
        g.throughput(Throughput::Elements(count as u64));
        g.bench_with_input(
            BenchmarkId::new("sets/all-threads", count),
            &count,
            |b, _| {
                b.iter(|| plan(&arm, &via, 1000));
            },
        );
    }
    // The duration's gradient (docs/model.md §13): the certified solve again on duals, in
    // chunks of 8 of the 25 parameters (8 via-points and L).
    let few = plan(&arm, &via[..100], 1000);
    g.throughput(Throughput::Elements(100));
    g.bench_function("duration-gradient/all-threads/1000", |b| {
        b.iter(|| grad::gradients(&few, &arm, 2, &[Field::Duration]).unwrap());
    });
    g.finish();
}

criterion_group!(benches, time_optimal);
criterion_main!(benches);

//! The GPU evaluator against the f64 reference, on whatever adapter wgpu finds (lavapipe in CI,
//! installed by `.ci/run`). Without an adapter these tests fail; none of them is skipped.
//!
//! Tolerances (docs/model.md §10, issue 3), each relative to that output's largest magnitude in its set:
//! q and P 2e-6; v, a, Q (and q_d) 1e-5; jerk (and q_dd) 1e-4. Summaries: the same per field
//! class, and 5e-5 for peak power and energy (Q . q_d can cancel). Sets whose l runs away far
//! outside the reach get 10x (see `RUNAWAY_FACTOR`). Measured errors are printed
//! (`cargo test --release --test gpu -- --nocapture`).

mod common;

use common::parity::*;
use common::*;
use gnomon::eval::{self, Sample, Status, Summary};
use gnomon::generate::Generator;
use gnomon::gpu::{GpuEvaluator, GpuOptions};
use gnomon::{Arm, Plan, RadialLaw, Rules, TangentRule, TimeLaw, ViaPoints};

/// The shared evaluator; every test has returned early (`skip_without_gpu`) if there is none.
fn gpu() -> &'static GpuEvaluator {
    common::gpu().expect("checked by skip_without_gpu")
}

/// Dense parity of every set of `plan`; returns the worst errors.
fn dense_parity(g: &GpuEvaluator, plan: &Plan, arm: &Arm, samples: usize, what: &str) -> Errors {
    let sets: Vec<usize> = (0..plan.len()).collect();
    let mut rows = vec![Sample::default(); sets.len() * samples];
    let res = g
        .samples_into(plan, &sets, arm, samples, &mut rows)
        .unwrap();
    let mut w = Errors::default();
    for (i, r) in res.iter().enumerate() {
        let cpu = eval::samples(plan, i, arm, samples);
        match (r, cpu) {
            (None, Ok(cpu)) => {
                let gpu = &rows[i * samples..(i + 1) * samples];
                for (g, c) in gpu.iter().zip(&cpu) {
                    assert!((g.t - c.t).abs() <= 1e-6 * c.t.abs().max(1.0), "{what}: t");
                }
                let e = errors(gpu, &cpu);
                if runaway(plan, i, &cpu, arm) {
                    assert_within_factor(e, &format!("{what}, runaway set {i}"), RUNAWAY_FACTOR);
                } else {
                    assert_within(e, &format!("{what}, set {i}"));
                    w = worst(w, e);
                }
            }
            (Some(ge), Err(ce)) => assert_eq!(ge.kind(), ce.kind(), "{what}: set {i}"),
            (g, c) => panic!("{what}: set {i}: GPU {g:?}, CPU {:?}", c.map(|_| ())),
        }
    }
    w
}

/// Summary parity of every set; returns the worst relative error over all numeric fields.
fn summary_parity(g: &GpuEvaluator, plan: &Plan, arm: &Arm, samples: usize, what: &str) -> f64 {
    let gs = g.summaries(plan, arm, samples).unwrap();
    let cs = eval::summaries(plan, arm, samples).unwrap();
    assert_eq!(gs.len(), cs.len());
    let mut worst_err: f64 = 0.0;
    let mut runaways = 0;
    for (i, (gsum, csum)) in gs.iter().zip(&cs).enumerate() {
        let ctx = format!("{what}, set {i}");
        assert_eq!(gsum.status, csum.status, "{ctx}");
        if csum.status != Status::Ok {
            continue;
        }
        let factor = if runaway_l(plan, i, csum.l_min, csum.l_max, arm) {
            RUNAWAY_FACTOR
        } else {
            1.0
        };
        let e = compare_summaries_factor(gsum, csum, &ctx, factor);
        if factor == 1.0 {
            worst_err = worst_err.max(e);
        } else {
            runaways += 1;
        }
    }
    if runaways > 0 {
        eprintln!(
            "{what}: {runaways} of {} sets overshoot (held to {RUNAWAY_FACTOR}x)",
            cs.len()
        );
    }
    worst_err
}

const RATE: TimeLaw = TimeLaw::ConstantRate { omega: 1.0 };
const REST: TimeLaw = TimeLaw::RestToRest { duration: 5.0 };

fn all_rules() -> Vec<(Rules, RadialLaw, bool)> {
    // (rules, law, needs a closed set)
    let mut out = vec![];
    for r in local_rules() {
        out.push((Rules::both(r.clone()), RadialLaw::Phi, false));
        out.push((Rules::both(r), RadialLaw::Theta, false));
    }
    for r in c2_rules() {
        out.push((Rules::both(r.clone()), RadialLaw::Theta, false));
        out.push((
            Rules {
                polar: r,
                radial: TangentRule::Pchip,
            },
            RadialLaw::Phi,
            false,
        ));
    }
    out.push((Rules::both(TangentRule::Periodic), RadialLaw::Theta, true));
    out.push((
        Rules {
            polar: TangentRule::Periodic,
            radial: TangentRule::Makima,
        },
        RadialLaw::Phi,
        true,
    ));
    let given = |n: usize| TangentRule::Given((0..n).map(|i| 0.1 * i as f64 - 0.2).collect());
    out.push((
        Rules {
            polar: given(8),
            radial: given(8),
        },
        RadialLaw::Phi,
        true,
    ));
    out
}

#[test]
fn dense_and_summary_match_the_reference_for_every_rule_law_and_time_law() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let mut w = Errors::default();
    let mut ws: f64 = 0.0;
    for (rules, law, closed_only) in all_rules() {
        for time in [RATE, REST] {
            let mut plan = Plan::new();
            plan.try_push(&ViaPoints::paper(), &rules, law, time)
                .unwrap();
            if !closed_only {
                plan.try_push(&open_example(), &rules, law, time).unwrap();
            }
            let what = format!("{rules:?} {law:?} {time:?}");
            w = worst(w, dense_parity(g, &plan, &arm, 1000, &what));
            ws = ws.max(summary_parity(g, &plan, &arm, 1000, &what));
        }
    }
    eprintln!("worst dense errors over all rules: {w:?}\nworst summary error: {ws:e}");
}

#[test]
fn via_times_and_time_optimal_laws_match_the_reference() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm {
        limits: gnomon::Limits::paper_example(),
        ..Arm::default()
    };
    let optimal = |grid, start_rate, end_rate| {
        TimeLaw::TimeOptimal(gnomon::time::TimeOptimal {
            grid,
            start_rate,
            end_rate,
            certify: true,
        })
    };
    let mut plan = Plan::with_arm(&arm);
    for via in [ViaPoints::paper(), open_example()] {
        // Uneven times: slow and fast pieces, theta_dd jumping at every knot.
        let times: Vec<f64> = (0..via.len())
            .map(|i| (0..i).map(|j| 0.6 + 0.5 * (j % 3) as f64).sum())
            .collect();
        let timed = via.clone().with_times(times).unwrap();
        let rules = Rules::default();
        plan.try_push(&timed, &rules, RadialLaw::Phi, TimeLaw::ViaTimes)
            .unwrap();
        plan.try_push(&via, &rules, RadialLaw::Phi, optimal(1000, 0.0, 0.0))
            .unwrap();
        plan.try_push(&via, &rules, RadialLaw::Theta, optimal(300, 0.4, 0.0))
            .unwrap();
    }
    for samples in [1000, 4099] {
        let what = format!("via-times and time-optimal, {samples} samples");
        let e = dense_parity(g, &plan, &arm, samples, &what);
        let s = summary_parity(g, &plan, &arm, samples, &what);
        eprintln!("{what}: dense {e:?}, summary {s:e}");
    }
    // The verdict agrees: the certified optimum meets its limits and keeps them along the
    // whole motion, one verdict and one binding limit on both backends (ties included).
    let tie = ViaPoints::from_degrees(&[20.0, 60.0, 130.0], &[39.0, 51.0, 37.0], &[1.0, 0.65, 0.9])
        .unwrap();
    plan.try_push(
        &tie,
        &Rules::default(),
        RadialLaw::Phi,
        optimal(1000, 0.0, 0.0),
    )
    .unwrap();
    let gpu = g.summaries(&plan, &arm, 4099).unwrap();
    let cpu = eval::summaries(&plan, &arm, 4099).unwrap();
    for (i, (s, c)) in gpu.iter().zip(&cpu).enumerate() {
        // Sets 0 and 3 are via-times (no limits met); 6 is the tie set.
        if i % 3 != 0 || i == 6 {
            assert!(
                s.limit_ratio > 0.999 && s.limit_ratio < 1.0 + 1e-5,
                "set {i}: {s:?}"
            );
            assert!(c.limit_ratio <= 1.0 + 1e-9, "set {i}: {c:?}");
            assert!(s.within_limits && c.within_limits, "set {i}");
            assert_eq!(s.binding, c.binding, "set {i}");
        }
    }
}

#[test]
fn paper_example_summary_on_the_gpu() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let plan = Plan::single(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, RATE).unwrap();
    let s = &g.summaries(&plan, &arm, 1000).unwrap()[0];
    // The reference's values (docs/model.md §9.2 with the defaults), within the summary tolerances.
    assert!(s.l_in_reach && s.closed && s.phi_in_range);
    assert!(
        (s.l_min - 0.65).abs() < 2e-6 && (s.l_max - 1.3).abs() < 2e-6,
        "{s:?}"
    );
    let c = eval::summary(&plan, 0, &arm, 1000);
    compare_summaries(s, &c, "paper");
}

#[test]
fn degenerate_segments_match() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let via = ViaPoints::from_degrees(
        &[0.0, 50.0, 100.0, 160.0, 220.0],
        &[30.0, 40.0, 40.0, 25.0, 25.0],
        &[0.8, 1.0, 1.2, 0.9, 1.1],
    )
    .unwrap();
    let mut plan = Plan::new();
    for r in local_rules() {
        plan.try_push(&via, &Rules::both(r), RadialLaw::Phi, RATE)
            .unwrap();
    }
    assert!(plan.headers().iter().all(|h| h.degenerate == 2));
    dense_parity(g, &plan, &arm, 700, "degenerate");
    summary_parity(g, &plan, &arm, 700, "degenerate");
    assert!(g
        .summaries(&plan, &arm, 700)
        .unwrap()
        .iter()
        .all(|s| s.degenerate_segments == 2));
}

/// Ragged sets of 2..=64 via-points, every rule family, with invalid sets in between.
fn ragged_plan(sets: usize, seed: u64) -> Plan {
    let arm = Arm::default();
    let mut plan = Plan::new();
    let rules = [
        Rules::default(),
        Rules::both(TangentRule::Makima),
        Rules::both(TangentRule::NotAKnot),
        Rules::both(TangentRule::CatmullRom),
    ];
    for i in 0..sets {
        if i % 17 == 5 {
            plan.push_invalid(
                ViaPoints::new(vec![0.0, -1.0], vec![0.1, 0.2], vec![1.0, 1.0]).unwrap_err(),
            );
            continue;
        }
        let n = 2 + (i * 7919) % 63;
        let gen = Generator {
            closed: i % 3 == 0 && n >= 3,
            ..Generator::new(seed, n, &arm)
        };
        let via = gen.set(i as u64).unwrap();
        let r = &rules[i % rules.len()];
        let law = if r.radial.is_c2() || i % 2 == 0 {
            RadialLaw::Theta
        } else {
            RadialLaw::Phi
        };
        let time = if i % 5 == 0 { REST } else { RATE };
        plan.push(&via, r, law, time);
    }
    plan
}

#[test]
fn ragged_batches_with_invalid_sets_match() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let plan = ragged_plan(120, 7);
    assert!((0..plan.len()).any(|i| plan.status(i).is_some()));
    let w = dense_parity(g, &plan, &arm, 333, "ragged");
    let ws = summary_parity(g, &plan, &arm, 333, "ragged");
    eprintln!("ragged: worst dense {w:?}, summary {ws:e}");
}

#[test]
fn random_sweep_matches() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let gen = Generator::new(42, 8, &arm);
    let mut plan = Plan::new();
    for i in 0..300 {
        plan.try_push(
            &gen.set(i).unwrap(),
            &Rules::default(),
            RadialLaw::Phi,
            RATE,
        )
        .unwrap();
    }
    let w = dense_parity(g, &plan, &arm, 1000, "sweep");
    let ws = summary_parity(g, &plan, &arm, 1000, "sweep");
    eprintln!("random sweep (300 x 1000, pchip): worst dense {w:?}, summary {ws:e}");
}

/// An evaluator of 64 KiB chunks, so that small batches take several.
fn small_chunks() -> GpuEvaluator {
    GpuEvaluator::new(GpuOptions {
        max_chunk_bytes: 64 << 10,
        ..GpuOptions::default()
    })
    .unwrap()
}

#[test]
fn batches_larger_than_one_chunk_match() {
    if skip_without_gpu() {
        return;
    }
    // 64 KiB chunks: the dense output of one set of 200 samples is 20 KB, so 3 sets a chunk.
    let g = small_chunks();
    let arm = Arm::default();
    let plan = ragged_plan(40, 3);
    dense_parity(&g, &plan, &arm, 200, "chunked dense");
    // Summaries: 68 B a set, 64 KiB a chunk: 963 sets a chunk; 2,500 sets make 3 chunks.
    let plan = ragged_plan(2500, 4);
    summary_parity(&g, &plan, &arm, 64, "chunked summary");
}

#[test]
fn a_stream_of_plans_gives_each_plan_what_a_call_of_its_own_does() {
    if skip_without_gpu() {
        return;
    }
    // 963 sets a chunk (64 KiB chunks, 64 samples): the stream's chunks cross plans, and
    // the empty plan and the plan of one chunk's worth sit in between.
    let g = small_chunks();
    let arm = Arm::default();
    let plans = [
        ragged_plan(700, 1),
        Plan::new(),
        ragged_plan(1500, 2),
        ragged_plan(963, 3),
        ragged_plan(5, 4),
    ];
    let expected: Vec<Vec<Summary>> = plans
        .iter()
        .map(|p| g.summaries(p, &arm, 64).unwrap())
        .collect();
    let mut got = Vec::new();
    g.summaries_stream(plans.iter().map(Ok), &arm, 64, |plan, sums| {
        got.push((plan.len(), sums));
        Ok(())
    })
    .unwrap();
    assert_eq!(got.len(), plans.len());
    for (k, ((len, sums), want)) in got.into_iter().zip(&expected).enumerate() {
        assert_eq!(len, plans[k].len(), "plan {k} handed on in order");
        assert!(sums == *want, "plan {k}: the stream's summaries differ");
    }
    // An error from the plans, or from the receiver, stops the stream and is the answer.
    let bad = [
        Ok(&plans[0]),
        Err(gnomon::GnomonError::Interrupted),
        Ok(&plans[2]),
    ];
    let mut seen = 0;
    let e = g
        .summaries_stream(bad.into_iter(), &arm, 64, |_, _| {
            seen += 1;
            Ok(())
        })
        .unwrap_err();
    assert!(matches!(e, gnomon::GnomonError::Interrupted), "{e}");
    assert!(seen <= 1);
    let e = g
        .summaries_stream(plans.iter().map(Ok), &arm, 64, |plan, _| {
            if plan.len() == 1500 {
                return Err(gnomon::GnomonError::Interrupted);
            }
            Ok(())
        })
        .unwrap_err();
    assert!(matches!(e, gnomon::GnomonError::Interrupted), "{e}");
    // The evaluator still works after a stream was dropped half-way.
    assert!(g.summaries(&plans[4], &arm, 64).unwrap() == expected[4]);
}

#[test]
fn dispatch_larger_than_65535_workgroups_is_folded() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let gen = Generator::new(9, 4, &arm);
    let mut plan = Plan::new();
    for i in 0..70_000 {
        plan.try_push(
            &gen.set(i).unwrap(),
            &Rules::default(),
            RadialLaw::Theta,
            RATE,
        )
        .unwrap();
    }
    // One workgroup per set: 70,000 workgroups > 65,535 per dimension.
    summary_parity(g, &plan, &arm, 8, "folded summary");
}

#[test]
fn chosen_sets_go_into_caller_buffers_in_order() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let plan = ragged_plan(30, 11);
    let chosen = [29, 3, 17];
    let mut rows = vec![Sample::default(); chosen.len() * 100];
    let res = g
        .samples_into(&plan, &chosen, &arm, 100, &mut rows)
        .unwrap();
    for (slot, &set) in chosen.iter().enumerate() {
        let cpu = eval::samples(&plan, set, &arm, 100);
        assert_eq!(res.is_ok(slot), cpu.is_ok());
        if let Ok(cpu) = cpu {
            assert_within(
                errors(&rows[slot * 100..(slot + 1) * 100], &cpu),
                &format!("set {set}"),
            );
        }
    }
    // Wrong buffer size is an error, not a panic.
    assert!(g
        .samples_into(&plan, &chosen, &arm, 100, &mut rows[..10])
        .is_err());
}

#[test]
fn cli_eval_gpu_csv_matches_cpu_csv() {
    if skip_without_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.json");
    std::fs::write(
        &job,
        r#"{"tangents": {"polar": "makima", "radial": "pchip"}, "samples": 300,
            "sets": [{"theta": [20, 60, 130, 170, 225, 280, 335, 380], "phi": [39, 51, 37, 38, 28, 45, 36, 39],
                      "l": [1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0]},
                     {"theta": [0, 50, 120], "phi": [20, 35, 30], "l": [0.7, 1.2, 0.9]}]}"#,
    )
    .unwrap();
    let run = |backend: &str| {
        let out = dir.path().join(format!("{backend}.csv"));
        let sum = dir.path().join(format!("{backend}-summary.csv"));
        let o = bin::command()
            .args(["eval", "--job", job.to_str().unwrap(), "--backend", backend])
            .args([
                "--out",
                out.to_str().unwrap(),
                "--summary",
                sum.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let parse = |p: &std::path::Path| -> Vec<Vec<String>> {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .map(|l| l.split(',').map(str::to_string).collect())
                .collect()
        };
        (
            parse(&out),
            parse(&sum),
            String::from_utf8(o.stderr).unwrap(),
        )
    };
    let (cpu, cpu_sum, _) = run("cpu");
    let (gpu, gpu_sum, note) = run("gpu");
    let (gpu64, gpu64_sum, note64) = run("gpu64");
    assert!(note.contains("GPU (f32)"), "{note}");
    assert!(note64.contains("GPU (f64)"), "{note64}");
    // The f32 rows carry their error bound, the f64 ones (CPU, gpu64) none.
    let bound = cpu_sum[0].iter().position(|c| c == "error_bound").unwrap();
    for row in &gpu_sum[1..] {
        assert!(row[bound].parse::<f64>().unwrap() >= 1e-4, "{row:?}");
    }
    for row in cpu_sum[1..].iter().chain(&gpu64_sum[1..]) {
        assert!(row[bound].is_empty(), "{row:?}");
    }
    // gpu64's samples are the reference's to 1e-12 of each column's largest magnitude.
    assert_eq!(cpu[0], gpu64[0]);
    for (col, name) in cpu[0].iter().enumerate().skip(1) {
        let value = |t: &Vec<Vec<String>>, r: usize| -> f64 { t[r][col].parse().unwrap() };
        let scale = (1..cpu.len())
            .map(|r| value(&cpu, r).abs())
            .fold(1e-30, f64::max);
        let diff = (1..cpu.len())
            .map(|r| (value(&cpu, r) - value(&gpu64, r)).abs())
            .fold(0.0, f64::max);
        assert!(
            diff <= 1e-12 * scale,
            "gpu64 column {name}: {diff:e} / {scale:e}"
        );
    }
    assert_eq!(cpu[0], gpu[0], "same header");
    assert_eq!(cpu.len(), 1 + 600);
    // Each column relative to its largest magnitude in the set (the library's table).
    let tol = |name: &str| {
        let column = gnomon::contract::SAMPLE_COLUMNS
            .iter()
            .position(|c| c.name == name)
            .expect("a sample column");
        gnomon::gpu::sample_tolerance(column)
    };
    for set in ["0", "1"] {
        let rows = |t: &Vec<Vec<String>>| -> Vec<Vec<f64>> {
            t[1..]
                .iter()
                .filter(|r| r[0] == set)
                .map(|r| r[1..].iter().map(|v| v.parse().unwrap()).collect())
                .collect()
        };
        let (c, g) = (rows(&cpu), rows(&gpu));
        for (col, name) in cpu[0][1..].iter().enumerate() {
            let scale = c.iter().map(|r| r[col].abs()).fold(1e-30, f64::max);
            let diff = c
                .iter()
                .zip(&g)
                .map(|(a, b)| (a[col] - b[col]).abs())
                .fold(0.0, f64::max);
            // Per column (stricter than per vector); columns that are ~0 throughout
            // (theta_dd at constant rate) are skipped.
            if scale > 1e-9 {
                assert!(
                    diff / scale <= tol(name),
                    "set {set} column {name}: {diff:e} / {scale:e}"
                );
            }
        }
    }
    assert_eq!(cpu_sum.len(), gpu_sum.len());
    for (c, g) in cpu_sum[1..].iter().zip(&gpu_sum[1..]) {
        assert_eq!(
            c[..5],
            g[..5],
            "set, status, via_points, closed, degenerate"
        );
    }
}

#[test]
fn no_adapter_is_a_typed_error_and_auto_falls_back_to_the_cpu() {
    if skip_without_gpu() {
        return;
    }
    // WGPU_BACKEND=metal selects a backend this Linux build does not have: no adapter at all.
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.json");
    std::fs::write(
        &job,
        r#"{"samples": 20, "sets": [{"theta": [0, 50], "phi": [20, 35], "l": [0.7, 1.2]}]}"#,
    )
    .unwrap();
    let sum = dir.path().join("s.csv");
    let run = |backend: &str| {
        bin::command()
            .env("WGPU_BACKEND", "metal")
            .args([
                "eval",
                "--job",
                job.to_str().unwrap(),
                "--summary",
                sum.to_str().unwrap(),
                "--backend",
                backend,
            ])
            .output()
            .unwrap()
    };
    let o = run("gpu");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("no GPU adapter") && err.contains("--backend cpu"),
        "{err}"
    );
    assert!(!sum.exists());
    let o = run("auto");
    assert!(o.status.success());
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("CPU reference") && err.contains("auto: no GPU"),
        "{err}"
    );
    assert!(sum.exists());
}

#[test]
fn bad_gpu_options_are_errors_not_panics() {
    if skip_without_gpu() {
        return;
    }
    for wg in [0, 48, 256] {
        let e = GpuEvaluator::new(GpuOptions {
            workgroup_size: wg,
            ..GpuOptions::default()
        });
        assert!(
            matches!(
                e,
                Err(gnomon::GnomonError::Gpu(
                    gnomon::error::GpuError::Failed { .. }
                ))
            ),
            "workgroup {wg}"
        );
    }
    // The f64 kernels' shared arrays take 64 invocations at most (16 KB of workgroup memory).
    let e = GpuEvaluator::new(GpuOptions {
        workgroup_size: 128,
        precision: gnomon::gpu::Precision::F64,
        ..GpuOptions::default()
    });
    assert!(
        matches!(&e, Err(gnomon::GnomonError::Gpu(gnomon::error::GpuError::Failed { message, .. })) if message.contains("32..=64 (f64")),
        "{:?}",
        e.err()
    );
    let plan = Plan::single(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, RATE).unwrap();
    assert!(gpu().summaries(&plan, &Arm::default(), 1).is_err());
    // An adapter without f64 shaders (none here: lavapipe has them) is refused with its name
    // and what to use instead, under its own status.
    let e = gnomon::GnomonError::Gpu(gnomon::error::GpuError::NoF64 {
        adapter: "some GPU".into(),
    });
    let text = e.to_string();
    assert!(
        text.contains("some GPU") && text.contains("gpu64") && text.contains("--backend gpu"),
        "{text}"
    );
    assert_eq!(e.kind(), "gpu-no-f64");
}

/// A set whose dense samples do not fit one chunk is evaluated in windows (64 KiB chunks hold
/// 652 samples: 10,000 samples are 16 windows), equal to the reference within tolerance; and
/// summaries of very long sets (2e6 samples, where one workgroup per set lost samples) agree.
#[test]
fn long_sets_are_windowed_and_summarised_correctly() {
    if skip_without_gpu() {
        return;
    }
    let small = small_chunks();
    let arm = Arm::default();
    let plan = Plan::single(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, RATE).unwrap();
    let e = dense_parity(&small, &plan, &arm, 10_000, "windowed dense");
    eprintln!("windowed dense: {e:?}");
    let mut windows = 0;
    small
        .samples_for_each(&plan, &[0], &arm, 10_000, |_, first, rows, r| {
            assert!(r.is_ok() && first % 4 == 0 && !rows.is_empty());
            windows += 1;
        })
        .unwrap();
    assert!(windows > 10, "{windows} windows");
    for samples in [1_397_889, 2_000_000] {
        let gs = &gpu().summaries(&plan, &arm, samples).unwrap()[0];
        let cs = eval::summary(&plan, 0, &arm, samples);
        compare_summaries(gs, &cs, &format!("{samples} samples"));
    }
}

/// `auto` takes a hardware adapter and never a software one (lavapipe is slower than the CPU
/// reference on the same cores).
#[test]
fn auto_takes_the_cpu_over_a_software_adapter() {
    if skip_without_gpu() {
        return;
    }
    let software = gpu().adapter().software;
    let e = gnomon::Evaluator::new(gnomon::BackendChoice::Auto, Arm::default()).unwrap();
    assert_eq!(e.is_gpu(), !software, "{}", e.describe());
    if software {
        assert!(
            e.describe().contains("software rasterizer"),
            "{}",
            e.describe()
        );
    }
}

/// Sets that stay in reach but look far sideways (phi up to 89 deg) or zigzag in phi. There the
/// gnomonic radius R = L tan(phi) is large (57 L at 89 deg), and forming R near 0 from
/// coefficients of that size cost 8e-6 rad of phi (5e-6 relative) before the GPU anchored each
/// segment at its end with the smaller |R| (docs/model.md §10). What remains is the f32
/// rounding of the local coordinate u where phi turns fastest: the tolerances widen by
/// `gpu::tolerance_factor`, derived from the set's `max |dphi/du|` (1 for ordinary sets; the
/// 89/2/89/2 set of the report went from q 5.2e-6 to 7.2e-7; the worst random zigzag here
/// needs a factor of about 26).
#[test]
fn steep_and_zigzag_sets_stay_within_their_conditioning_bound() {
    if skip_without_gpu() {
        return;
    }
    use rand::{Rng, SeedableRng};
    let g = gpu();
    let arm = Arm::default();
    let mut cases: Vec<(String, Vec<f64>, Vec<f64>)> = vec![
        (
            "89/2/89/2".into(),
            vec![89.0, 2.0, 89.0, 2.0, 89.0],
            vec![0.8, 1.0, 1.2, 0.9, 1.1],
        ),
        (
            "zigzag 10/80".into(),
            vec![10.0, 80.0, 10.0, 80.0, 10.0, 80.0],
            vec![0.7, 1.2, 0.8, 1.1, 0.9, 1.0],
        ),
        (
            "85 flat".into(),
            vec![85.0, 86.0, 84.0, 85.5, 85.0],
            vec![1.0, 1.1, 0.9, 1.0, 1.2],
        ),
    ];
    // Random zigzags between [0, 5] and [80, 89.9] deg, l inside the reach.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for c in 0..40 {
        let n = rng.random_range(3..10);
        let phi = (0..n)
            .map(|i| {
                if (i + c) % 2 == 0 {
                    rng.random_range(0.0..5.0)
                } else {
                    rng.random_range(80.0..89.9)
                }
            })
            .collect();
        let l = (0..n).map(|_| rng.random_range(0.7..1.25)).collect();
        cases.push((format!("random zigzag {c}"), phi, l));
    }
    let mut worst_case = Errors::default();
    let (mut widened, mut checked) = (0, 0);
    for (name, phi, l) in cases {
        let theta: Vec<f64> = (0..phi.len()).map(|i| 40.0 * i as f64).collect();
        let via = ViaPoints::from_degrees(&theta, &phi, &l).unwrap();
        for (rules, law) in [
            (Rules::default(), RadialLaw::Phi),
            (Rules::default(), RadialLaw::Theta),
        ] {
            for time in [RATE, REST] {
                let plan = Plan::single(&via, &rules, law, time).unwrap();
                let cpu = eval::samples(&plan, 0, &arm, 2000).unwrap();
                if runaway(&plan, 0, &cpu, &arm) {
                    continue; // pchip does not overshoot: never taken, kept for other rules
                }
                let mut rows = vec![Sample::default(); 2000];
                g.samples_into(&plan, &[0], &arm, 2000, &mut rows)
                    .unwrap()
                    .check()
                    .unwrap();
                let e = errors(&rows, &cpu);
                // The ordinary targets, widened by the set's conditioning where phi turns fast
                // through small R (gpu::tolerance_factor: 1 for ordinary sets).
                let f = gnomon::gpu::tolerance_factor(&plan, 0);
                assert_within_factor(e, &format!("{name} {law:?} {time:?} (factor {f:.2})"), f);
                widened += usize::from(f > 1.0);
                checked += 1;
                worst_case = worst(worst_case, e);
                let gs = &g.summaries(&plan, &arm, 2000).unwrap()[0];
                compare_summaries_factor(gs, &eval::summary(&plan, 0, &arm, 2000), &name, f);
            }
        }
    }
    // R passing through 0 (phi leaves [0, pi/2) between via-points, l in reach): a closed
    // periodic set the soak found 2.4x over the targets before the factor covered phi's
    // higher u-derivatives (scripts/soak.sh, set 134061 of its mix).
    let theta = [
        0.0,
        0.8470315880730871,
        2.171894607116344,
        2.8000609061916766,
        4.176953149901679,
        5.155878146569186,
        std::f64::consts::TAU,
    ];
    let phi = [
        9.79798925990351,
        29.91836455328543,
        79.44380169850865,
        89.43799653834967,
        52.38253257292616,
        61.70878322438851,
        9.79798925990351,
    ];
    let l = [
        1.1709341026724285,
        1.1003040152812191,
        1.1003254389953943,
        1.222584685367899,
        1.2165201091416324,
        1.01324912454337,
        1.1709341026724285,
    ];
    let phi_rad: Vec<f64> = phi.iter().map(|p: &f64| p.to_radians()).collect();
    let via = ViaPoints::new(theta.to_vec(), phi_rad, l.to_vec()).unwrap();
    let plan = Plan::single(
        &via,
        &Rules::both(TangentRule::Periodic),
        RadialLaw::Theta,
        TimeLaw::RestToRest { duration: 3.0 },
    )
    .unwrap();
    let f = gnomon::gpu::tolerance_factor(&plan, 0);
    let cpu = eval::samples(&plan, 0, &arm, 200).unwrap();
    let mut rows = vec![Sample::default(); 200];
    g.samples_into(&plan, &[0], &arm, 200, &mut rows)
        .unwrap()
        .check()
        .unwrap();
    assert_within_factor(
        errors(&rows, &cpu),
        &format!("R through 0 (factor {f:.1})"),
        f,
    );
    let cs = eval::summary(&plan, 0, &arm, 200);
    assert!(cs.l_in_reach && !cs.phi_in_range);
    compare_summaries_factor(
        &g.summaries(&plan, &arm, 200).unwrap()[0],
        &cs,
        "R through 0",
        f,
    );
    eprintln!("steep and zigzag sets, worst: {worst_case:?}; {widened} of {checked} widened");
    // The fixed sets of the issue need no widening since the end anchoring.
    assert!(widened < checked);
}

/// A set whose l runs away to -6e9 m (l(phi) extrapolated 4,600 intervals past a knot interval
/// of 1.4e-4 rad): its squared forces overflow f32, so the GPU could not evaluate it while the
/// CPU gave absurd but finite figures. Both backends now refuse it the same way, naming the
/// set by its label (the soak found it as set 10320 of its mix).
#[test]
fn figures_beyond_f32_range_are_refused_by_both_backends() {
    if skip_without_gpu() {
        return;
    }
    let theta = vec![
        0.0,
        1.5023078895797601,
        4.259674169202766,
        std::f64::consts::TAU,
    ];
    let phi = [
        80.11070104818847,
        40.225629001553,
        40.21763405514281,
        80.11070104818847,
    ];
    let l = vec![
        1.0018439231017644,
        1.424706600250984,
        1.4550805365888881,
        1.0018439231017644,
    ];
    let via = ViaPoints::new(theta, phi.iter().map(|p: &f64| p.to_radians()).collect(), l).unwrap();
    let mut plan = Plan::new();
    let set = plan.push_as(
        10320,
        &via,
        &Rules::both(TangentRule::Makima),
        RadialLaw::Phi,
        TimeLaw::RestToRest { duration: 3.0 },
    );
    plan.result(set).unwrap();
    let arm = Arm::default();
    let c = eval::summary(&plan, 0, &arm, 200);
    let g = &gpu().summaries(&plan, &arm, 200).unwrap()[0];
    for s in [&c, g] {
        assert_eq!(
            s.status.label(),
            "out-of-f32-range",
            "{}",
            s.status.message()
        );
        assert!(
            s.status.message().starts_with("set 10320:"),
            "{}",
            s.status.message()
        );
    }
}

/// A set whose axial force cancels: m l_dd (about 2,400 N) against the centripetal pull leaves
/// a peak |Q3| of 667 N, so f32's error, relative to the terms, is 3.6 times larger relative to
/// Q3. The soak found it 1.8x over the plain target (set 211118 of its mix); the tolerances of
/// a and Q scale by the set's `gpu::cancellation` ratios, and hold.
#[test]
fn cancelling_forces_are_held_to_their_terms() {
    if skip_without_gpu() {
        return;
    }
    let theta = vec![
        4.378305399539597,
        5.617751396922062,
        6.950644873931708,
        7.101380787128957,
        8.452825319492776,
        8.771846618645911,
    ];
    let phi: [f64; 6] = [
        53.454964991865936,
        0.5613795958773495,
        88.03059419228713,
        50.40541176616974,
        8.507479378734997,
        54.499144577930636,
    ];
    let l = vec![
        1.1540945801635825,
        1.2430453347573371,
        1.1966383749746676,
        0.9073280542999831,
        1.1624483545580149,
        0.7795752513915615,
    ];
    let via = ViaPoints::new(theta, phi.iter().map(|p| p.to_radians()).collect(), l).unwrap();
    let plan = Plan::single(
        &via,
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::RestToRest { duration: 3.0 },
    )
    .unwrap();
    let arm = Arm::default();
    let n = 200;
    let cpu = eval::samples(&plan, 0, &arm, n).unwrap();
    let widen = Widen::of(&plan, 0, &arm, &cpu);
    assert!(widen.force[2] > 3.0, "{widen:?}");
    let mut rows = vec![Sample::default(); n];
    gpu()
        .samples_into(&plan, &[0], &arm, n, &mut rows)
        .unwrap()
        .check()
        .unwrap();
    assert_within_widened(errors(&rows, &cpu), "cancelling Q3", widen);
    let cs = eval::summary(&plan, 0, &arm, n);
    assert!(cs.l_in_reach && cs.phi_in_range);
    compare_summaries_widened(
        &gpu().summaries(&plan, &arm, n).unwrap()[0],
        &cs,
        "cancelling Q3",
        widen,
    );
}

#[test]
fn trajectory_view_on_the_gpu_matches_the_reference() {
    if skip_without_gpu() {
        return;
    }
    let arm = Arm::default();
    let mut plan = Plan::new();
    plan.push(&open_example(), &Rules::default(), RadialLaw::Phi, REST);
    let set = plan.push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, RATE);
    let ev = gnomon::Evaluator::gpu(arm, GpuOptions::default()).unwrap();
    let tr = plan.trajectory(set).unwrap();
    let rows = tr.samples(&ev, 500).unwrap();
    let cpu = eval::samples(&plan, set, &arm, 500).unwrap();
    assert_parity(
        &rows,
        &cpu,
        Widen::of(&plan, set, &arm, &cpu),
        "trajectory samples",
    );
    let g = tr.summary(&ev, 500).unwrap();
    let c = eval::summary(&plan, set, &arm, 500);
    compare_summaries_widened(
        &g,
        &c,
        "trajectory summary",
        Widen::of(&plan, set, &arm, &cpu),
    );
}

/// The penalties (docs/model.md §13) on sets that leave the reach, tilt past phi = 0 and exceed
/// every limit: the GPU against the reference, and the reference against the trapezoid rule
/// over its own dense samples, computed here by hand.
#[test]
fn penalties_match_the_reference_and_the_trapezoid_rule() {
    let arm = Arm {
        limits: gnomon::Limits {
            velocity: [Some(0.5), Some(0.3), Some(0.2)],
            acceleration: [Some(0.4), Some(0.5), Some(0.3)],
            force: [Some(1.0), Some(3.0), Some(8.0)],
        },
        ..Arm::default()
    };
    let sets = [
        // Catmull-Rom overshoots: l past the reach (l2 + l3 = 1.3 m) between two via-points
        // at 1.3 m, phi below 0 between two at 0.
        (
            &[0.0, 0.8, 1.6, 2.4][..],
            &[0.3, 0.5, 0.4, 0.6][..],
            &[1.0, 1.3, 1.3, 1.0][..],
        ),
        (
            &[0.0, 0.5, 1.2, 2.0][..],
            &[0.4, 0.0, 0.0, 0.4][..],
            &[0.9, 1.0, 1.1, 1.0][..],
        ),
        (
            &[0.0, 1.0, 2.5][..],
            &[0.2, 0.9, 0.4][..],
            &[0.8, 1.0, 0.9][..],
        ),
    ];
    let mut plan = Plan::new();
    for (t, p, l) in sets {
        let via = ViaPoints::new(t.to_vec(), p.to_vec(), l.to_vec()).unwrap();
        let rules = Rules::both(TangentRule::CatmullRom);
        plan.try_push(&via, &rules, RadialLaw::Theta, RATE).unwrap();
    }
    let samples = 2001;
    let cs = eval::summaries(&plan, &arm, samples).unwrap();
    let (lo, hi) = arm.reach();
    let limits = arm.limits.all();
    let sq = |x: f64| x.max(0.0).powi(2);
    for (i, c) in cs.iter().enumerate() {
        let rows = eval::samples(&plan, i, &arm, samples).unwrap();
        let dt = c.duration / (samples - 1) as f64;
        let mut sums = [0.0; 3];
        for (k, s) in rows.iter().enumerate() {
            let w = if k == 0 || k + 1 == samples {
                0.5 * dt
            } else {
                dt
            };
            let (phi, l) = (s.q[1], s.q[2]);
            sums[0] += w * (sq(l - hi) + sq(lo - l));
            sums[1] += w * (sq(-phi) + sq(phi - gnomon::via::PHI_MAX));
            let x = [s.qd, s.qdd, s.force].concat();
            sums[2] += w * x
                .iter()
                .zip(limits)
                .map(|(x, lim)| lim.map_or(0.0, |lim| sq(x.abs() / lim - 1.0)))
                .sum::<f64>();
        }
        for (got, want) in [c.reach_excess, c.phi_excess, c.limit_excess]
            .iter()
            .zip(sums.map(|s| s / c.duration))
        {
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1e-12),
                "set {i}: {got} vs {want}"
            );
        }
    }
    assert!(cs[0].reach_excess > 0.0 && !cs[0].l_in_reach, "{:?}", cs[0]);
    assert!(cs[1].phi_excess > 0.0 && !cs[1].phi_in_range, "{:?}", cs[1]);
    assert!(cs.iter().all(|c| c.limit_excess > 0.0 && !c.within_limits));
    assert!(cs[2].reach_excess == 0.0 && cs[2].l_in_reach && cs[2].phi_excess == 0.0);
    if skip_without_gpu() {
        return;
    }
    summary_parity(gpu(), &plan, &arm, samples, "penalties");
}

/// A GPU sweep's best K are the f64 reference's: re-evaluated from a pool of the best screened
/// rows, they print the CPU sweep's ranking (the same sets, the same figures to the digit), and
/// stderr says so; `--no-recheck` prints the screening as it is.
#[test]
fn a_gpu_sweeps_top_k_is_rechecked_in_f64() {
    if skip_without_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = |backend: &str, extra: &[&str]| {
        let o = bin::command()
            .args([
                "sweep",
                "--sets",
                "400",
                "--seed",
                "3",
                "--samples",
                "200",
                "--top",
                "4",
            ])
            .args(["--by", "peak_q2", "--quiet", "--backend", backend, "--out"])
            .arg(dir.path().join(format!("{backend}{}.csv", extra.len())))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", bin::stderr(&o));
        let said = bin::stderr(&o);
        (String::from_utf8(o.stdout).unwrap(), said)
    };
    let (cpu, _) = run("cpu", &[]);
    let (gpu, said) = run("gpu", &[]);
    assert_eq!(gpu, cpu, "the rechecked ranking is the f64 one");
    assert!(
        said.contains("re-evaluated on the CPU reference (f64)"),
        "{said}"
    );
    let (_, said) = run("gpu", &["--no-recheck"]);
    assert!(!said.contains("re-evaluated"), "{said}");
}

/// Every f32 row carries its `error_bound` (gpu::row_bound), and every figure of the row and
/// every dense output of its set is within it of the f64 reference: on the held-out set of
/// issue 24 (outside the fixed figures: q 8.8e-6, P 1.1e-5, v 4.0e-5 before), steep and
/// zigzag sets, a set whose R passes through 0, and a random soak of every rule and both
/// laws. Reference rows carry none (NaN, an empty cell).
#[test]
fn every_gpu_row_is_within_its_own_error_bound() {
    if skip_without_gpu() {
        return;
    }
    let g = gpu();
    let arm = Arm::default();
    let mut plan = Plan::new();
    let fixed = steep_sets();
    for via in &fixed {
        plan.push(via, &Rules::default(), RadialLaw::Phi, RATE);
        plan.push(via, &Rules::default(), RadialLaw::Theta, REST);
    }
    let soak = ragged_plan(120, 24);
    let (mut checked, mut worst_share) = (0, 0.0f64);
    for (plan, what) in [(&plan, "hard sets"), (&soak, "soak")] {
        let (rows, share) = hold_to_reference(g, plan, &arm, 2000, what, |i, gsum| {
            let bound = gsum.error_bound;
            assert!(
                bound.is_finite() && bound >= 1e-4,
                "{what} {i}: bound {bound}"
            );
            if what == "hard sets" {
                let cpu = eval::samples(plan, i, &arm, 2000).unwrap();
                eprintln!(
                    "{what} {i}: bound {bound:.3e}, factor {:.2}, cancellation bound {:?}, from samples {:?}",
                    gnomon::gpu::tolerance_factor(plan, i),
                    gnomon::gpu::cancellation_bound(&arm, gsum),
                    gnomon::gpu::cancellation(&arm, &cpu)
                );
            }
            bound
        });
        checked += rows;
        worst_share = worst_share.max(share);
    }
    eprintln!(
        "{checked} rows within their bounds; the worst error is {worst_share:.3} of its bound"
    );
    assert!(checked > 100);
}

/// The f64 kernels (`gpu64`, one WGSL source with the f32 ones, their sin, cos and atan
/// written in WGSL) equal the f64 reference to 1e-12 of each output's largest magnitude, dense
/// and summaries: on issue 24's held-out set, the steep and zigzag sets, every rule under both
/// radial laws and three time laws, and a ragged soak. Their rows carry no error bound.
#[test]
fn gpu64_equals_the_reference_to_1e_12() {
    let Some(g) = gpu64() else {
        return;
    };
    assert_eq!(g.precision(), gnomon::gpu::Precision::F64);
    let arm = Arm::default();
    let mut plan = Plan::new();
    let [held_out, zigzag, _] = steep_sets();
    for via in [held_out, zigzag, ViaPoints::paper()] {
        for time in [RATE, REST, TimeLaw::ConstantRate { omega: 2.5 }] {
            plan.push(&via, &Rules::default(), RadialLaw::Phi, time);
            plan.push(&via, &Rules::default(), RadialLaw::Theta, time);
        }
    }
    for (rules, law, closed) in all_rules() {
        let via = if closed {
            ViaPoints::paper()
        } else {
            open_example()
        };
        plan.push(&via, &rules, law, REST);
    }
    let soak = ragged_plan(60, 64);
    let (mut rows, mut worst) = (0, 0.0f64);
    for (plan, what) in [(&plan, "gpu64 sets"), (&soak, "gpu64 soak")] {
        let (n, share) = hold_to_reference(g, plan, &arm, 1500, what, |i, gsum| {
            assert!(
                gsum.error_bound.is_nan(),
                "{what} {i}: an f64 row carries no bound"
            );
            1e-12
        });
        rows += n;
        worst = worst.max(share * 1e-12);
    }
    eprintln!("gpu64: {rows} sets, the worst output or summary field off by {worst:.2e}");
    assert!(rows > 80);
}

/// Holds every valid set of `plan` on `g` to the f64 reference: statuses equal, every summary
/// field (scaled as `compare_summaries` scales it) and every dense output (relative to its
/// largest magnitude in the set) within `bound(i, row)` of it. Reference rows carry no bound,
/// nor do invalid rows. Returns the sets checked and the worst error as a share of its bound.
fn hold_to_reference(
    g: &GpuEvaluator,
    plan: &Plan,
    arm: &Arm,
    samples: usize,
    what: &str,
    mut bound: impl FnMut(usize, &Summary) -> f64,
) -> (usize, f64) {
    let gs = g.summaries(plan, arm, samples).unwrap();
    let cs = eval::summaries(plan, arm, samples).unwrap();
    let sets: Vec<usize> = (0..plan.len()).collect();
    let mut dense = vec![Sample::default(); sets.len() * samples];
    let outcomes = g
        .samples_into(plan, &sets, arm, samples, &mut dense)
        .unwrap();
    let (mut checked, mut worst) = (0, 0.0f64);
    for (i, (gsum, csum)) in gs.iter().zip(&cs).enumerate() {
        let ctx = format!("{what} {i}");
        assert_eq!(gsum.status, csum.status, "{ctx}");
        assert!(
            csum.error_bound.is_nan(),
            "{ctx}: a reference row has no bound"
        );
        if csum.status != Status::Ok {
            assert!(
                gsum.error_bound.is_nan(),
                "{ctx}: an invalid row has no bound"
            );
            continue;
        }
        let bound = bound(i, gsum);
        // No field tolerance of its own here, only the bound (counts and flags equal).
        let field = compare_summaries_widened(gsum, csum, &ctx, Widen::uniform(f64::INFINITY));
        assert!(
            field <= bound,
            "{ctx}: a summary field is off by {field:e} > {bound:e}"
        );
        assert!(outcomes.is_ok(i), "{ctx}: the GPU failed a valid set");
        let cpu = eval::samples(plan, i, arm, samples).unwrap();
        let e = errors(&dense[i * samples..(i + 1) * samples], &cpu);
        for (name, got) in [
            ("q", e.q),
            ("P", e.p),
            ("v", e.v),
            ("a", e.a),
            ("Q", e.force),
            ("q_d", e.qd),
            ("q_dd", e.qdd),
            ("jerk", e.j),
        ] {
            assert!(got <= bound, "{ctx}: {name} off by {got:e} > {bound:e}");
            worst = worst.max(got / bound);
        }
        worst = worst.max(field / bound);
        checked += 1;
    }
    (checked, worst)
}

/// Issue 24's held-out set (theta 20/35/50/65, phi 89/2/89/2 deg: outside the fixed f32
/// figures before the end anchoring), a longer 89/2 zigzag, and a 10/80 zigzag.
fn steep_sets() -> [ViaPoints; 3] {
    let deg = |t: &[f64], p: &[f64], l: &[f64]| ViaPoints::from_degrees(t, p, l).unwrap();
    [
        deg(
            &[20.0, 35.0, 50.0, 65.0],
            &[89.0, 2.0, 89.0, 2.0],
            &[1.0, 0.8, 1.2, 0.9],
        ),
        deg(
            &[0.0, 40.0, 80.0, 120.0, 160.0],
            &[89.0, 2.0, 89.0, 2.0, 89.0],
            &[0.8, 1.0, 1.2, 0.9, 1.1],
        ),
        deg(
            &[0.0, 40.0, 80.0, 120.0, 160.0, 200.0],
            &[10.0, 80.0, 10.0, 80.0, 10.0, 80.0],
            &[0.7, 1.2, 0.8, 1.1, 0.9, 1.0],
        ),
    ]
}

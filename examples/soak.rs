//! Soak run (scripts/soak.sh; not in CI): many generated sets of 200 samples through the CPU and
//! the GPU summary paths with mixed rules, radial laws, time laws, open and closed sets, wide
//! phi and l ranges (so some sets are invalid or leave the reach). Prints the counts of
//! non-finite values in ok rows, panics, invalid rows by class, and the worst CPU/GPU
//! disagreement per field (relative to the CPU value, in units of the field's tolerance times
//! the set's `gpu::tolerance_factor` and, for fields built on a or Q, its `gpu::cancellation`).
//!
//! `cargo run --release --example soak -- [SETS]` (default 1,000,000).

use gnomon::eval::{Status, Summary, Value};
use gnomon::generate::Generator;
use gnomon::{Arm, Evaluator, Plan, RadialLaw, Rules, TangentRule, TimeLaw};
use std::collections::BTreeMap;

const SAMPLES: usize = 200;
const CHUNK: u64 = 10_000;

/// (rules, radial law, time law, closed) of chunk `c`.
fn method(c: u64) -> (Rules, RadialLaw, TimeLaw, bool) {
    let rules = [
        (TangentRule::Pchip, RadialLaw::Phi),
        (TangentRule::Makima, RadialLaw::Phi),
        (TangentRule::Akima, RadialLaw::Theta),
        (TangentRule::CatmullRom, RadialLaw::Phi),
        (TangentRule::Natural, RadialLaw::Theta),
        (TangentRule::NotAKnot, RadialLaw::Theta),
        (TangentRule::Periodic, RadialLaw::Theta),
    ];
    let (rule, law) = rules[(c % rules.len() as u64) as usize].clone();
    let closed = matches!(rule, TangentRule::Periodic) || c % 3 == 1;
    let time = if c.is_multiple_of(2) {
        TimeLaw::ConstantRate {
            omega: 0.5 + (c % 5) as f64 * 0.4,
        }
    } else {
        TimeLaw::RestToRest {
            duration: 2.0 + (c % 4) as f64,
        }
    };
    (Rules::both(rule), law, time, closed)
}

fn main() {
    let sets: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let arm = Arm::default();
    let cpu = Evaluator::cpu(arm);
    let gpu = Evaluator::new(gnomon::BackendChoice::Gpu, arm).expect("a GPU adapter");
    println!(
        "soak: {sets} sets x {SAMPLES} samples; GPU: {}",
        gpu.describe()
    );
    let (mut nan_rows, mut panics, mut ok, mut widened) = (0u64, 0u64, 0u64, 0u64);
    let mut invalid: BTreeMap<String, u64> = BTreeMap::new();
    let mut worst: BTreeMap<&'static str, (f64, u64)> = BTreeMap::new();
    let t0 = std::time::Instant::now();
    for c in 0..sets.div_ceil(CHUNK) {
        let (rules, law, time, closed) = method(c);
        let g = Generator {
            seed: 11,
            via_points: 3 + (c % 9) as usize,
            theta_step: (5f64.to_radians(), 80f64.to_radians()),
            phi: (0.0, 89.5f64.to_radians()),
            l: (0.5, 1.5),
            closed,
        };
        let ids: Vec<u64> = (c * CHUNK..((c + 1) * CHUNK).min(sets)).collect();
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut plan = Plan::new();
            for &i in &ids {
                match g.set(i) {
                    Ok(v) => plan.push_as(i as usize, &v, &rules, law, time),
                    Err(e) => plan.push_invalid_as(i as usize, e),
                };
            }
            let c = cpu.summaries(&plan, SAMPLES).unwrap();
            let g = gpu.summaries(&plan, SAMPLES).unwrap();
            (plan, c, g)
        }));
        let Ok((plan, cs, gs)) = run else {
            panics += 1;
            continue;
        };
        for (k, (c, g)) in cs.iter().zip(&gs).enumerate() {
            if c.status.label() != g.status.label() {
                let e = invalid
                    .entry(format!(
                        "cpu {} / gpu {}",
                        c.status.label(),
                        g.status.label()
                    ))
                    .or_default();
                if *e == 0 {
                    println!(
                        "first status mismatch: set {} ({:?} {:?} {:?}): cpu {}, gpu {}",
                        ids[k],
                        rules.polar,
                        law,
                        time,
                        c.status.message(),
                        g.status.message()
                    );
                }
                *e += 1;
                continue;
            }
            if let Status::Invalid { kind, .. } = &c.status {
                *invalid.entry(kind.to_string()).or_default() += 1;
                continue;
            }
            ok += 1;
            if !finite(c) || !finite(g) {
                nan_rows += 1;
            }
            let f = gnomon::gpu::tolerance_factor(&plan, k);
            let rows = gnomon::eval::samples(&plan, k, &arm, SAMPLES).expect("an ok set");
            let cancel = gnomon::gpu::cancellation(&arm, &rows);
            widened += u64::from(f > 1.0);
            for ((name, cv), (_, gv)) in c.fields().iter().zip(g.fields().iter()) {
                if let (Value::Real(a), Value::Real(b)) = (cv, gv) {
                    // l_min, l_max relative to the set's largest |l| (as the GPU tests).
                    let scale = if name.starts_with("l_") {
                        c.l_min.abs().max(c.l_max.abs())
                    } else {
                        a.abs()
                    };
                    let e = (a - b).abs()
                        / scale.max(1e-12)
                        / (gnomon::gpu::summary_tolerance(name)
                            * f
                            * gnomon::gpu::summary_cancellation(name, &cancel));
                    // Sets whose l stays in reach (what the GPU targets promise) and the rest;
                    // phi leaving [0, pi/2) is reported separately.
                    let key: &'static str = if c.l_in_reach && c.phi_in_range {
                        name
                    } else if c.l_in_reach {
                        Box::leak(format!("{name} (phi out of range)").into_boxed_str())
                    } else if false {
                        name
                    } else {
                        Box::leak(format!("{name} (l out of reach)").into_boxed_str())
                    };
                    let w = worst.entry(key).or_insert((0.0, 0));
                    if e > w.0 {
                        *w = (e, ids[k]);
                    }
                }
            }
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    println!("{sets} sets in {secs:.1} s: {ok} ok, {panics} panicked chunks, {nan_rows} ok rows with a non-finite value");
    println!("GPU tolerances widened by the conditioning factor on {widened} ok sets");
    println!("invalid by class:");
    for (k, n) in &invalid {
        println!("  {k:<28} {n}");
    }
    println!("worst CPU/GPU disagreement (relative, in units of the tolerance; <= 1 is within):");
    for (k, (e, set)) in &worst {
        println!("  {k:<14} {e:>8.3}  (set {set})");
    }
}

/// Every figure finite, but `limit_ratio`, which is missing (NaN) by definition for an arm
/// without limits (as the soak's arm is).
fn finite(s: &Summary) -> bool {
    s.fields().iter().all(|(name, v)| {
        *name == "limit_ratio" && s.binding.is_empty()
            || !matches!(v, Value::Real(x) if !x.is_finite())
    })
}

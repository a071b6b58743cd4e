//! The GPU-against-reference parity checks every GPU test uses: per-output errors of dense
//! samples and of summaries, judged against the library's tolerance table
//! (`gnomon::gpu::sample_tolerance`, `summary_tolerance`), widened by a set's own factors.
#![allow(dead_code)]

use gnomon::contract::dense;
use gnomon::eval::{Sample, Summary, Value};
use gnomon::gpu::{sample_tolerance, summary_cancellation, summary_tolerance, Cancellation};
use gnomon::{Arm, Plan};

/// Worst relative error of each output group over a set's samples.
#[derive(Debug, Default, Clone, Copy)]
pub struct Errors {
    pub q: f64,
    pub qd: f64,
    pub qdd: f64,
    pub p: f64,
    pub v: f64,
    pub a: f64,
    pub j: f64,
    pub force: f64,
}

pub fn vec_err(gpu: &[Sample], cpu: &[Sample], f: impl Fn(&Sample) -> [f64; 3]) -> f64 {
    let scale = cpu.iter().map(|s| norm(f(s))).fold(1e-30, f64::max);
    let diff = gpu
        .iter()
        .zip(cpu)
        .map(|(g, c)| norm(std::array::from_fn::<f64, 3, _>(|i| f(g)[i] - f(c)[i])))
        .fold(0.0, f64::max);
    diff / scale
}

/// Per component (theta, phi, l are different outputs; so are Q1, Q2, Q3).
pub fn comp_err(gpu: &[Sample], cpu: &[Sample], f: impl Fn(&Sample) -> [f64; 3]) -> f64 {
    (0..3)
        .map(|i| {
            let scale = cpu.iter().map(|s| f(s)[i].abs()).fold(1e-30, f64::max);
            let diff = gpu
                .iter()
                .zip(cpu)
                .map(|(g, c)| (f(g)[i] - f(c)[i]).abs())
                .fold(0.0, f64::max);
            // Components that are identically ~0 in the reference (theta_dd at constant rate)
            // are judged against the group's other components.
            let e = if scale < 1e-9 { diff } else { diff / scale };
            if std::env::var("GNOMON_DEBUG").is_ok() && e > 5e-6 {
                eprintln!("component {i}: diff {diff:e} scale {scale:e}");
            }
            e
        })
        .fold(0.0, f64::max)
}

pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

pub fn errors(gpu: &[Sample], cpu: &[Sample]) -> Errors {
    Errors {
        q: comp_err(gpu, cpu, |s| s.q),
        qd: comp_err(gpu, cpu, |s| s.qd),
        qdd: comp_err(gpu, cpu, |s| s.qdd),
        p: vec_err(gpu, cpu, |s| s.p),
        v: vec_err(gpu, cpu, |s| s.v),
        a: vec_err(gpu, cpu, |s| s.a),
        j: vec_err(gpu, cpu, |s| s.j),
        force: comp_err(gpu, cpu, |s| s.force),
    }
}

pub fn worst(a: Errors, b: Errors) -> Errors {
    Errors {
        q: a.q.max(b.q),
        qd: a.qd.max(b.qd),
        qdd: a.qdd.max(b.qdd),
        p: a.p.max(b.p),
        v: a.v.max(b.v),
        a: a.a.max(b.a),
        j: a.j.max(b.j),
        force: a.force.max(b.force),
    }
}

/// Sets whose l overshoots its via-points far are held to `RUNAWAY_FACTOR` times the
/// tolerances (the library's `gpu::runaway`, docs/model.md §10); every other set to the
/// tolerances themselves.
pub const RUNAWAY_FACTOR: f64 = gnomon::gpu::RUNAWAY_FACTOR;

pub fn runaway_l(plan: &Plan, set: usize, l_min: f64, l_max: f64, arm: &Arm) -> bool {
    gnomon::gpu::runaway(plan, set, l_min, l_max, arm)
}

pub fn runaway(plan: &Plan, set: usize, cpu: &[Sample], arm: &Arm) -> bool {
    let (lo, hi) = cpu.iter().fold((f64::MAX, f64::MIN), |(a, b), s| {
        (a.min(s.q[2]), b.max(s.q[2]))
    });
    runaway_l(plan, set, lo, hi, arm)
}

pub fn assert_within(e: Errors, what: &str) {
    assert_within_factor(e, what, 1.0);
}

/// Factors on the tolerances: `all` on every output (the set's `gpu::tolerance_factor`, or the
/// runaway factor), and on top of it the set's `gpu::cancellation` ratios for a and Q.
#[derive(Clone, Copy, Debug)]
pub struct Widen {
    pub all: f64,
    pub accel: f64,
    pub force: [f64; 3],
}

impl Widen {
    pub fn uniform(all: f64) -> Self {
        Widen {
            all,
            accel: 1.0,
            force: [1.0; 3],
        }
    }

    /// From the set's conditioning and its reference samples.
    pub fn of(plan: &Plan, set: usize, arm: &Arm, cpu: &[Sample]) -> Self {
        let c = gnomon::gpu::cancellation(arm, cpu);
        Widen {
            all: gnomon::gpu::tolerance_factor(plan, set),
            accel: c.accel,
            force: c.force,
        }
    }

    /// From a set's cancellation ratios alone.
    pub fn cancelling(all: f64, c: Cancellation) -> Self {
        Widen {
            all,
            accel: c.accel,
            force: c.force,
        }
    }

    /// The factor on one summary field (its cancellation ratio; 1 for the others).
    pub fn of_field(&self, field: &str) -> f64 {
        summary_cancellation(
            field,
            &Cancellation {
                accel: self.accel,
                force: self.force,
            },
        )
    }

    pub fn max_force(&self) -> f64 {
        self.force.iter().fold(1.0, |a, &b| a.max(b))
    }
}

pub fn assert_within_factor(e: Errors, what: &str, factor: f64) {
    assert_within_widened(e, what, Widen::uniform(factor));
}

pub fn assert_within_widened(e: Errors, what: &str, w: Widen) {
    let t = sample_tolerance;
    let checks = [
        ("q", e.q, t(dense::Q)),
        ("P", e.p, t(dense::P)),
        ("v", e.v, t(dense::V)),
        ("a", e.a, t(dense::A) * w.accel),
        ("Q", e.force, t(dense::FORCE) * w.max_force()),
        ("q_d", e.qd, t(dense::QD)),
        ("q_dd", e.qdd, t(dense::QDD)),
        ("jerk", e.j, t(dense::J)),
    ];
    for (name, got, tol) in checks {
        let tol = tol * w.all;
        assert!(
            got <= tol,
            "{what}: {name} relative error {got:e} > {tol:e} ({e:?}, {w:?})"
        );
    }
}

pub fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-30)
}

pub fn compare_summaries(g: &Summary, c: &Summary, ctx: &str) -> f64 {
    compare_summaries_factor(g, c, ctx, 1.0)
}

pub fn compare_summaries_factor(g: &Summary, c: &Summary, ctx: &str, factor: f64) -> f64 {
    compare_summaries_widened(g, c, ctx, Widen::uniform(factor))
}

/// Summary parity: counts and flags equal, every float field within its tolerance from the
/// library's table (`gpu::summary_tolerance`), widened by the set's factors; returns the worst
/// relative error.
pub fn compare_summaries_widened(g: &Summary, c: &Summary, ctx: &str, widen: Widen) -> f64 {
    let l_scale = c.l_min.abs().max(c.l_max.abs());
    let mut worst: f64 = 0.0;
    for ((name, gv), (_, cv)) in g.fields().iter().zip(c.fields()) {
        if *name == "error_bound" {
            continue; // the GPU row's bound itself, not a figure of the motion
        }
        match (gv, cv) {
            // Missing on both (limit_ratio without limits).
            (Value::Real(a), Value::Real(b)) if a.is_nan() && b.is_nan() => {}
            (Value::Real(a), Value::Real(b)) => {
                let scale = if name.starts_with("l_") {
                    l_scale
                } else if name.ends_with("_excess") {
                    // A penalty is a mean of squared excesses: its error, from an error
                    // of the excess, is relative to its root, and near 0 to the unit's square.
                    let unit = if *name == "reach_excess" {
                        l_scale
                    } else {
                        1.0
                    };
                    b.abs().max(b.abs().sqrt() * unit).max(1e-6 * unit * unit)
                } else {
                    b.abs()
                };
                let e = rel(*a, b, scale);
                let tol = summary_tolerance(name) * widen.of_field(name) * widen.all;
                assert!(
                    e <= tol,
                    "{ctx}: {name} {a} vs {b}: relative error {e:e} > {tol:e}"
                );
                worst = worst.max(e);
            }
            // Two limits can tie to within the f32 tolerance; then either may bind (the
            // ratio itself is compared above).
            (Value::Text(a), Value::Text(b)) if *name == "binding" && *a != b => {
                let tol = summary_tolerance("limit_ratio") * widen.all * 10.0;
                assert!(
                    rel(g.limit_ratio, c.limit_ratio, c.limit_ratio.abs()) <= tol,
                    "{ctx}: binding {a} vs {b}"
                );
            }
            (a, b) => assert_eq!(*a, b, "{ctx}: {name} ({} / {})", c.l_min, c.l_max),
        }
    }
    worst
}

/// Dense parity: the GPU's rows against the reference's, every output within its tolerance
/// (the library's table) times `widen`; returns the errors measured.
pub fn assert_parity(gpu: &[Sample], cpu: &[Sample], widen: Widen, what: &str) -> Errors {
    let e = errors(gpu, cpu);
    assert_within_widened(e, what, widen);
    e
}

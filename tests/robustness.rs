//! C2 spline systems solved in O(n) (checked against a dense solve), and fuzzing on stable
//! Rust: the job parser and the CPU stage fed arbitrary bytes, JSON and f64 values never panic,
//! answer with a typed error or a result, and return (a hang would show as the test never
//! finishing, not as a clock that a busy machine can overrun).

use gnomon::error::Interpolant;
use gnomon::tangent::{tangents, Secants, TangentRule};
use gnomon::{io::Job, Plan, RadialLaw, Rules, TimeLaw, ViaPoints};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// The C2 system of a rule, built densely from its definition (docs/model.md §5): interior rows
/// `h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i d_{i-1} + h_{i-1} d_i)` and the
/// rule's end rows; solved by LU.
fn dense(rule: &TangentRule, s: &Secants) -> Vec<f64> {
    let (h, d) = (&s.h, &s.delta);
    let k = h.len();
    if matches!(rule, TangentRule::Periodic) {
        let mut a = DMatrix::zeros(k, k);
        let mut b = DVector::zeros(k);
        for i in 0..k {
            let p = (i + k - 1) % k;
            a[(i, p)] += h[i];
            a[(i, i)] += 2.0 * (h[p] + h[i]);
            a[(i, (i + 1) % k)] += h[p];
            b[i] = 3.0 * (h[i] * d[p] + h[p] * d[i]);
        }
        let mut m: Vec<f64> = a.lu().solve(&b).unwrap().iter().copied().collect();
        m.push(m[0]);
        return m;
    }
    let n = k + 1;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    for i in 1..k {
        a[(i, i - 1)] = h[i];
        a[(i, i)] = 2.0 * (h[i - 1] + h[i]);
        a[(i, i + 1)] = h[i - 1];
        b[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    }
    match rule {
        TangentRule::Natural => {
            (a[(0, 0)], a[(0, 1)], b[0]) = (2.0, 1.0, 3.0 * d[0]);
            (a[(k, k - 1)], a[(k, k)], b[k]) = (1.0, 2.0, 3.0 * d[k - 1]);
        }
        TangentRule::Clamped { start, end } => {
            (a[(0, 0)], b[0]) = (1.0, *start);
            (a[(k, k)], b[k]) = (1.0, *end);
        }
        TangentRule::NotAKnot => {
            let w = h[0] + h[1];
            (a[(0, 0)], a[(0, 1)]) = (h[1], w);
            b[0] = ((h[0] + 2.0 * w) * h[1] * d[0] + h[0] * h[0] * d[1]) / w;
            let w = h[k - 1] + h[k - 2];
            (a[(k, k - 1)], a[(k, k)]) = (w, h[k - 2]);
            b[k] =
                (h[k - 1] * h[k - 1] * d[k - 2] + (2.0 * w + h[k - 1]) * h[k - 2] * d[k - 1]) / w;
        }
        _ => unreachable!(),
    }
    a.lu().solve(&b).unwrap().iter().copied().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// The banded solves (tridiagonal with pivoting; Sherman-Morrison for the cyclic system)
    /// equal a dense LU solve of the same equations.
    #[test]
    fn banded_spline_solves_equal_a_dense_solve(
        steps in prop::collection::vec(0.01f64..3.0, 3..40),
        ys in prop::collection::vec(-5.0f64..5.0, 41),
        rule in 0usize..4,
    ) {
        let mut x = vec![0.0];
        for h in &steps {
            x.push(x.last().unwrap() + h);
        }
        let mut y = ys[..x.len()].to_vec();
        let rule = [TangentRule::Natural, TangentRule::NotAKnot, TangentRule::Clamped { start: 0.3, end: -1.2 }, TangentRule::Periodic][rule].clone();
        let closed = matches!(rule, TangentRule::Periodic);
        if closed {
            let n = y.len();
            y[n - 1] = y[0];
        }
        let s = Secants::new(&x, &y, 0.0);
        let fast = tangents(&rule, &s, closed, Interpolant::Polar).unwrap();
        let slow = dense(&rule, &s);
        let scale = slow.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for (f, d) in fast.iter().zip(&slow) {
            prop_assert!((f - d).abs() <= 1e-10 * scale, "{:?}: {} vs {}", rule, f, d);
        }
    }
}

#[test]
fn a_singular_spline_system_is_an_error_not_zero_tangents() {
    // Steps +1, -1 make the natural system [[2,1,0],[-1,0,1],[0,1,2]] singular (det 0).
    let s = Secants {
        h: vec![1.0, -1.0],
        delta: vec![1.0, 2.0],
    };
    let e = tangents(&TangentRule::Natural, &s, false, Interpolant::Radial).unwrap_err();
    assert_eq!(e.kind(), "singular-spline", "{e}");
}

#[test]
fn a_natural_spline_through_100_000_via_points_is_planned() {
    // A dense solve would need 80 GB here; the banded one is O(n).
    let n = 100_000;
    let via = gnomon::generate::long_smooth_set(n).unwrap();
    let plan = Plan::single(
        &via,
        &Rules::both(TangentRule::Natural),
        RadialLaw::Theta,
        TimeLaw::default(),
    )
    .unwrap();
    assert_eq!(plan.segments_of(0).len(), n - 1);
}

/// An arbitrary JSON value, up to a few levels deep.
fn json() -> impl Strategy<Value = serde_json::Value> {
    let leaf = prop_oneof![
        Just(serde_json::Value::Null),
        any::<bool>().prop_map(serde_json::Value::Bool),
        any::<f64>()
            .prop_filter("JSON numbers are finite", |x| x.is_finite())
            .prop_map(|x| serde_json::json!(x)),
        any::<i64>().prop_map(|x| serde_json::json!(x)),
        "[a-z_]{0,8}".prop_map(serde_json::Value::String),
        prop::sample::select(vec![
            "pchip",
            "natural",
            "deg",
            "rad",
            "constant-rate",
            "rest-to-rest",
            "theta",
            "phi"
        ])
        .prop_map(|s| serde_json::Value::String(s.into())),
    ];
    leaf.prop_recursive(4, 64, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(serde_json::Value::Array),
            prop::collection::btree_map(
                prop::sample::select(vec![
                    "arm",
                    "angles",
                    "tangents",
                    "radial",
                    "time",
                    "samples",
                    "sets",
                    "theta",
                    "phi",
                    "l",
                    "law",
                    "omega",
                    "duration",
                    "polar",
                    "radial_tangents",
                    "polar_tangents",
                    "guide",
                    "mass",
                    "ixx",
                    "l2"
                ])
                .prop_map(str::to_string),
                inner,
                0..6,
            )
            .prop_map(|m| serde_json::Value::Object(m.into_iter().collect())),
        ]
    })
}

/// Any f64, the awkward ones often: subnormal, huge, infinite, NaN, zero, near pi/2.
fn awkward() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        prop::sample::select(vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE / 4.0,
            1e-300,
            1e300,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2 - 1e-16,
            gnomon::via::PHI_MAX,
            1.0,
            0.5,
        ]),
        -10.0f64..10.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    #[test]
    fn the_job_parser_survives_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = Job::parse(&text); // Ok or Err, never a panic
    }

    #[test]
    fn the_job_parser_and_planner_survive_arbitrary_json(v in json()) {
        if let Ok(job) = Job::parse(&v.to_string()) {
            let plan = job.plan();
            prop_assert_eq!(plan.len(), job.sets.len());
            let s = gnomon::eval::summaries(&plan, &job.arm, 20).unwrap();
            prop_assert_eq!(s.len(), job.sets.len());
        }
    }

    /// The CPU stage and the evaluator on arbitrary coordinates: a typed error, or a plan whose
    /// summary is ok with finite figures or invalid with its status; never a panic.
    #[test]
    fn the_cpu_stage_survives_arbitrary_f64(
        theta in prop::collection::vec(awkward(), 0..7),
        phi in prop::collection::vec(awkward(), 0..7),
        l in prop::collection::vec(awkward(), 0..7),
        sorted in any::<bool>(),
        rule in 0usize..5,
        omega in awkward(),
    ) {
        let mut theta = theta;
        if sorted {
            theta.sort_by(f64::total_cmp);
        }
        let rules = [TangentRule::Pchip, TangentRule::Akima, TangentRule::Makima, TangentRule::CatmullRom, TangentRule::Natural][rule].clone();
        let law = if rule == 4 { RadialLaw::Theta } else { RadialLaw::Phi };
        if let Ok(via) = ViaPoints::new(theta, phi, l) {
            let mut plan = Plan::new();
            plan.push(&via, &Rules::both(rules), law, TimeLaw::ConstantRate { omega });
            let s = &gnomon::eval::summaries(&plan, &gnomon::Arm::default(), 64).unwrap()[0];
            if s.status == gnomon::eval::Status::Ok {
                prop_assert!(s.energy.is_finite() && s.peak_jerk.is_finite() && s.duration > 0.0);
            } else {
                prop_assert!(s.energy.is_nan());
            }
        }
    }
}

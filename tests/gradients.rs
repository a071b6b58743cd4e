//! Gradients of the summary with respect to the via-points (docs/model.md §13), held to
//! central finite differences of the summary itself (4th order, at two steps; an entry where the
//! two steps disagree is one where a sample crosses a knot within the step, and is counted and
//! left out), on every rule, both radial laws and every formula law, hand-made and random sets;
//! and first principles: the
//! plane L contributes nothing, a closed set's seam, linear cost in n for a C2 rule.

mod common;

use common::open_example;
use gnomon::eval::Status;
use gnomon::grad::{self, Field, SetGradient};
use gnomon::limits::Limits;
use gnomon::{Arm, Evaluator, Plan, RadialLaw, Rules, TangentRule, TimeLaw, ViaPoints};

/// No sample lies on a knot of the cases' sets (the paper loop's knots are 40, 110, 150, ...
/// degrees past theta_0, its samples 360/310 degrees apart): at a knot the derivative is the one
/// of the segment the sample takes (one-sided), which a central difference averages with the
/// other side's.
const SAMPLES: usize = 311;

fn arm() -> Arm {
    Arm {
        limits: Limits::paper_example(),
        ..Arm::default()
    }
}

/// One case: a set and how it is planned.
#[derive(Clone)]
struct Case {
    via: ViaPoints,
    rules: Rules,
    law: RadialLaw,
    time: TimeLaw,
}

impl Case {
    fn plan(&self, via: &ViaPoints) -> Plan {
        let mut plan = Plan::with_arm(&arm());
        plan.try_push(via, &self.rules, self.law, self.time)
            .expect("a valid case");
        plan
    }

    /// Every field's value at these via-points: the summary's own fields from the CPU
    /// evaluator, the penalties from the gradients' forward pass.
    fn values(&self, via: &ViaPoints) -> Vec<f64> {
        let plan = self.plan(via);
        let summary = &Evaluator::cpu(arm()).summaries(&plan, SAMPLES).unwrap()[0];
        let own = grad::set_gradient(&plan, 0, &arm(), SAMPLES, &Field::ALL);
        let fields = summary.fields();
        Field::ALL
            .iter()
            .zip(&own.values)
            .map(|(f, &v)| {
                fields
                    .iter()
                    .find(|(n, _)| *n == f.name())
                    .map_or(v, |(_, value)| match value {
                        gnomon::eval::Value::Real(x) => *x,
                        _ => unreachable!("a float field"),
                    })
            })
            .collect()
    }

    /// `via` with coordinate `c` of via-point `i` moved by `step` (a closed set's shared
    /// point moves at both ends).
    fn moved(&self, i: usize, c: usize, step: f64) -> ViaPoints {
        let mut cols = [
            self.via.theta().to_vec(),
            self.via.phi().to_vec(),
            self.via.l().to_vec(),
        ];
        let n = cols[0].len();
        cols[c][i] += step;
        if self.via.is_closed() && i == 0 {
            cols[c][n - 1] += step;
        }
        let [t, p, l] = cols;
        let v = ViaPoints::new(t, p, l).unwrap();
        match self.via.times() {
            Some(times) => v.with_times(times.to_vec()).unwrap(),
            None => v,
        }
    }

    fn gradient(&self) -> SetGradient {
        let g = grad::set_gradient(&self.plan(&self.via), 0, &arm(), SAMPLES, &Field::ALL);
        assert_eq!(g.status, Status::Ok, "{}", self.name());
        g
    }

    fn name(&self) -> String {
        format!(
            "{}/{} {:?} {}",
            self.rules.polar.name(),
            self.rules.radial.name(),
            self.law,
            self.time.name()
        )
    }
}

/// 4th-order central difference of every field along one coordinate.
fn central(case: &Case, i: usize, c: usize, h: f64) -> Vec<f64> {
    let f = |k: f64| case.values(&case.moved(i, c, k * h));
    let (p1, m1, p2, m2) = (f(1.0), f(-1.0), f(2.0), f(-2.0));
    (0..p1.len())
        .map(|k| (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h))
        .collect()
}

/// Holds every entry of the case's gradient to the finite differences; returns how many
/// entries were compared and how many left out (the two steps disagreeing).
fn check(case: &Case) -> (usize, usize) {
    let g = case.gradient();
    let n = case.via.len();
    let fields = Field::ALL.len();
    let rows = if case.via.is_closed() { n - 1 } else { n };
    let mut fd = vec![vec![[0.0; 3]; n]; fields];
    let mut skip = vec![vec![[false; 3]; n]; fields];
    for i in 0..rows {
        for c in 0..3 {
            let a = central(case, i, c, 1e-5);
            let b = central(case, i, c, 2e-6);
            for f in 0..fields {
                fd[f][i][c] = b[f];
                let scale = a[f].abs().max(b[f].abs()).max(1e-3);
                skip[f][i][c] = (a[f] - b[f]).abs() > 1e-6 * scale;
            }
        }
    }
    let (mut compared, mut left) = (0, 0);
    for (f, field) in Field::ALL.iter().enumerate() {
        if g.values[f].is_nan() {
            continue;
        }
        let largest = g.via[f]
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(1e-12);
        for i in 0..n {
            for c in 0..3 {
                let got = g.via[f][i][c];
                if i >= rows {
                    assert_eq!(got, 0.0, "{}: a closed set's last row is 0", case.name());
                    continue;
                }
                if skip[f][i][c] {
                    left += 1;
                    continue;
                }
                compared += 1;
                let want = fd[f][i][c];
                assert!(
                    (got - want).abs() <= 1e-6 * largest + 1e-9,
                    "{} {}: d/d{}_{i} = {got:e}, finite difference {want:e} (largest {largest:e})",
                    case.name(),
                    field.name(),
                    ["theta", "phi", "l"][c],
                );
            }
        }
    }
    (compared, left)
}

fn cases() -> Vec<Case> {
    let open = open_example();
    let paper = ViaPoints::paper();
    let mut out = vec![];
    let times: Vec<f64> = (0..open.len())
        .map(|i| 1.3 * i as f64 + 0.1 * (i * i) as f64)
        .collect();
    for rule in [
        TangentRule::Pchip,
        TangentRule::CatmullRom,
        TangentRule::Akima,
        TangentRule::Makima,
    ] {
        out.push(Case {
            via: open.clone(),
            rules: Rules::both(rule.clone()),
            law: RadialLaw::Phi,
            time: TimeLaw::ConstantRate { omega: 0.7 },
        });
        out.push(Case {
            via: paper.clone(),
            rules: Rules::both(rule),
            law: RadialLaw::Phi,
            time: TimeLaw::RestToRest { duration: 9.0 },
        });
    }
    for rule in [
        TangentRule::Natural,
        TangentRule::NotAKnot,
        TangentRule::Clamped {
            start: 0.2,
            end: -0.1,
        },
    ] {
        out.push(Case {
            via: open.clone(),
            rules: Rules::both(rule),
            law: RadialLaw::Theta,
            time: TimeLaw::ConstantRate { omega: 1.1 },
        });
    }
    out.insert(
        0,
        Case {
            via: paper.clone(),
            rules: Rules::both(TangentRule::Pchip),
            law: RadialLaw::Phi,
            time: TimeLaw::ConstantRate { omega: 1.0 },
        },
    );
    out.insert(
        0,
        Case {
            via: paper.clone(),
            rules: Rules::both(TangentRule::Pchip),
            law: RadialLaw::Theta,
            time: TimeLaw::RestToRest { duration: 9.0 },
        },
    );
    out.push(below_the_plane());
    out.push(Case {
        via: paper.clone(),
        rules: Rules::both(TangentRule::Periodic),
        law: RadialLaw::Theta,
        time: TimeLaw::ConstantRate { omega: 1.0 },
    });
    out.push(Case {
        via: open.clone().with_times(times).unwrap(),
        rules: Rules {
            polar: TangentRule::Akima,
            radial: TangentRule::Pchip,
        },
        law: RadialLaw::Phi,
        time: TimeLaw::ViaTimes,
    });
    out
}

/// A constant-rate set whose path dips below phi = 0 between via-points (Catmull-Rom
/// overshoots): its phi penalty is not 0, and moves with each segment's phi_i. The knots sit
/// off the samples' fractions of the span: a sample exactly on a knot (a knot at half the span,
/// with 311 samples) takes one side of the kink there, which no central difference sees.
fn below_the_plane() -> Case {
    Case {
        via: ViaPoints::from_degrees(
            &[20.0, 57.0, 101.0, 143.0, 180.0],
            &[40.0, 4.0, 1.0, 30.0, 45.0],
            &[1.0, 0.9, 1.3, 0.85, 1.0],
        )
        .unwrap(),
        rules: Rules::both(TangentRule::CatmullRom),
        law: RadialLaw::Theta,
        time: TimeLaw::ConstantRate { omega: 0.8 },
    }
}

/// A constant-rate set with a degenerate segment (phi_1 = phi_2: l follows theta there,
/// docs/model.md §4), and the same under rest-to-rest (the jet pass).
fn degenerate(time: TimeLaw) -> Case {
    Case {
        via: ViaPoints::from_degrees(
            &[10.0, 52.0, 97.0, 149.0, 203.0],
            &[35.0, 44.0, 44.0, 30.0, 41.0],
            &[1.0, 0.8, 1.2, 0.9, 1.1],
        )
        .unwrap(),
        rules: Rules::both(TangentRule::Pchip),
        law: RadialLaw::Phi,
        time,
    }
}

/// The degenerate fallback is differentiated (docs/model.md §13): every entry but the two phi's
/// that end the degeneracy when they move is held to central differences, under both passes.
#[test]
fn a_degenerate_segment_is_differentiated() {
    for time in [
        TimeLaw::ConstantRate { omega: 0.9 },
        TimeLaw::RestToRest { duration: 6.0 },
    ] {
        let case = degenerate(time);
        let plan = case.plan(&case.via);
        assert_eq!(plan.headers()[0].degenerate, 1, "{}", case.name());
        let (compared, left) = check(&case);
        // Left out: about the two phi's of each field (moving one ends the degeneracy, a jump
        // the two steps see), and the odd knot crossing.
        let fields = Field::ALL.len();
        assert!(left <= 2 * fields + 5, "{}: {left} left out", case.name());
        assert!(
            compared > 5 * left,
            "{}: {compared} compared, {left} left out",
            case.name()
        );
    }
}

/// The case above does exercise the phi penalty (the checks of `cases()` then hold it).
#[test]
fn the_phi_penalty_case_has_a_phi_penalty() {
    let case = below_the_plane();
    let g = grad::set_gradient(
        &case.plan(&case.via),
        0,
        &arm(),
        SAMPLES,
        &[Field::PhiExcess],
    );
    assert!(g.values[0] > 1e-5, "phi_excess {}", g.values[0]);
    let phi_share: f64 = g.via[0].iter().map(|r| r[1].abs()).sum();
    assert!(phi_share > 0.0, "{:?}", g.via[0]);
}

/// Under limits that the set breaks everywhere, the constant-rate pass (which takes the
/// penalties' omega shares from the sample's values, not from a dual direction) agrees with
/// the jet pass on the limit penalty and the fields around it, via-points and omega.
#[test]
fn the_limit_penalty_agrees_between_the_two_passes() {
    let tight = Arm {
        limits: Limits {
            velocity: [Some(0.5), Some(0.3), Some(0.2)],
            acceleration: [Some(0.2), Some(0.5), Some(0.5)],
            force: [Some(0.5), Some(3.0), Some(8.0)],
        },
        ..Arm::default()
    };
    let case = below_the_plane();
    let plan = case.plan(&case.via);
    let fields = [
        Field::LimitExcess,
        Field::Energy,
        Field::RmsQ(1),
        Field::PhiExcess,
    ];
    let mut with_jerk = fields.to_vec();
    with_jerk.push(Field::PeakJerk);
    let fast = grad::set_gradient(&plan, 0, &tight, SAMPLES, &fields);
    let jets = grad::set_gradient(&plan, 0, &tight, SAMPLES, &with_jerk);
    assert!(fast.values[0] > 1e-3, "limit_excess {}", fast.values[0]);
    for (k, field) in fields.iter().enumerate() {
        let value = jets.values[k];
        assert!(
            (fast.values[k] - value).abs() <= 1e-12 * value.abs(),
            "{}",
            field.name()
        );
        let mut got: Vec<f64> = fast.via[k].iter().flatten().copied().collect();
        let mut want: Vec<f64> = jets.via[k].iter().flatten().copied().collect();
        got.push(fast.time[k][0]);
        want.push(jets.time[k][0]);
        let largest = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(largest > 0.0, "{}", field.name());
        for (i, (x, y)) in got.iter().zip(&want).enumerate() {
            let what = field.name();
            assert!((x - y).abs() <= 1e-9 * largest, "{what} #{i}: {x} vs {y}");
        }
    }
}

/// Random sets (`gnomon::generate`, seeded) of every open-set rule under every law but the
/// time-optimal one, held to central differences like the hand-made cases. A random set can put
/// a sample within a step of a knot, so the left-out entries are bounded over all of them, not
/// per set.
#[test]
fn gradients_match_central_differences_on_random_sets() {
    let arm = arm();
    let n = 6;
    let rules = [
        (TangentRule::Pchip, RadialLaw::Phi),
        (TangentRule::CatmullRom, RadialLaw::Phi),
        (TangentRule::Akima, RadialLaw::Phi),
        (TangentRule::Makima, RadialLaw::Theta),
        (TangentRule::Given(vec![0.1; n]), RadialLaw::Phi),
        (TangentRule::Natural, RadialLaw::Theta),
        (TangentRule::NotAKnot, RadialLaw::Theta),
        (
            TangentRule::Clamped {
                start: -0.2,
                end: 0.3,
            },
            RadialLaw::Theta,
        ),
    ];
    let (mut compared, mut left) = (0, 0);
    for (r, (rule, law)) in rules.into_iter().enumerate() {
        let generator = gnomon::generate::Generator::new(40 + r as u64, n, &arm);
        for (k, time) in [
            TimeLaw::ConstantRate { omega: 0.8 },
            TimeLaw::RestToRest { duration: 7.0 },
            TimeLaw::ViaTimes,
        ]
        .into_iter()
        .enumerate()
        {
            let mut via = generator.set(k as u64).unwrap();
            if time == TimeLaw::ViaTimes {
                let t0 = via.theta()[0];
                // Not proportional to theta: a straight theta(t) would make every sample tie
                // for the peak of theta_d, a point where the peak is not differentiable.
                let times = (via.theta().iter().enumerate())
                    .map(|(i, t)| 1.3 * (t - t0) + 0.2 * (i * i) as f64)
                    .collect();
                via = via.with_times(times).unwrap();
            }
            let case = Case {
                via,
                rules: Rules::both(rule.clone()),
                law,
                time,
            };
            let (c, l) = check(&case);
            compared += c;
            left += l;
        }
    }
    eprintln!("random sets: compared {compared} entries, left out {left}");
    assert!(compared > 20 * left, "compared {compared}, left out {left}");
}

#[test]
fn gradients_match_central_differences_on_every_rule_and_law() {
    let mut total = (0, 0);
    for case in cases() {
        let (c, l) = check(&case);
        assert!(c > 10 * l, "{}: {c} compared, {l} left out", case.name());
        total = (total.0 + c, total.1 + l);
    }
    eprintln!("compared {} entries, left out {}", total.0, total.1);
}

/// The time laws' own parameters: d/d omega, d/d T and d/d t_i against central differences.
#[test]
fn time_law_derivatives_match_central_differences() {
    let open = open_example();
    let times: Vec<f64> = (0..open.len())
        .map(|i| 1.1 * i as f64 + 0.07 * (i * i) as f64)
        .collect();
    let rules = Rules::default();
    let value = |via: &ViaPoints, time: TimeLaw| -> Vec<f64> {
        let mut plan = Plan::with_arm(&arm());
        plan.try_push(via, &rules, RadialLaw::Phi, time).unwrap();
        grad::set_gradient(&plan, 0, &arm(), SAMPLES, &Field::ALL).values
    };
    let d = |f: &dyn Fn(f64) -> Vec<f64>, h: f64| -> Vec<f64> {
        let (p1, m1, p2, m2) = (f(h), f(-h), f(2.0 * h), f(-2.0 * h));
        (0..p1.len())
            .map(|k| (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h))
            .collect()
    };
    // Relative to each field's largest time-law entry.
    let largest = |g: &SetGradient| -> Vec<f64> {
        g.time
            .iter()
            .map(|t| t.iter().fold(1e-6f64, |m, x| m.max(x.abs())))
            .collect()
    };
    let compare = |what: &str, got: &[f64], fd: &[f64], largest: &[f64]| {
        for (k, field) in Field::ALL.iter().enumerate() {
            if got[k].is_nan() {
                continue;
            }
            let scale = largest[k];
            // (An absolute floor for the differences' rounding, 1e-16 / h.)
            assert!(
                (got[k] - fd[k]).abs() <= 1e-6 * scale + 1e-8,
                "{what} {}: {} vs {}",
                field.name(),
                got[k],
                fd[k]
            );
        }
    };
    for (law, make) in [
        (
            TimeLaw::ConstantRate { omega: 0.8 },
            (|x| TimeLaw::ConstantRate { omega: 0.8 + x }) as fn(f64) -> TimeLaw,
        ),
        (TimeLaw::RestToRest { duration: 8.0 }, |x| {
            TimeLaw::RestToRest { duration: 8.0 + x }
        }),
    ] {
        let mut plan = Plan::with_arm(&arm());
        plan.try_push(&open, &rules, RadialLaw::Phi, law).unwrap();
        let g = grad::set_gradient(&plan, 0, &arm(), SAMPLES, &Field::ALL);
        let got: Vec<f64> = g.time.iter().map(|t| t[0]).collect();
        compare(
            law.name(),
            &got,
            &d(&|x| value(&open, make(x)), 1e-5),
            &largest(&g),
        );
    }
    let timed = open.clone().with_times(times.clone()).unwrap();
    let mut plan = Plan::with_arm(&arm());
    plan.try_push(&timed, &rules, RadialLaw::Phi, TimeLaw::ViaTimes)
        .unwrap();
    let g = grad::set_gradient(&plan, 0, &arm(), SAMPLES, &Field::ALL);
    // (t_0 is 0 by definition: the law takes no other.)
    for i in 1..times.len() {
        let moved = |x: f64| {
            let mut t = times.clone();
            t[i] += x;
            value(&open.clone().with_times(t).unwrap(), TimeLaw::ViaTimes)
        };
        let got: Vec<f64> = g.time.iter().map(|t| t[i]).collect();
        compare(
            &format!("via-times t_{i}"),
            &got,
            &d(&moved, 1e-6),
            &largest(&g),
        );
    }
}

/// L cancels (docs/model.md §2): the derivative through the plane alone is 0 to rounding, and a
/// set planned on another plane has the same gradients. Both constant-rate passes: the jet
/// pass (asked for every field) carries L as a direction; the pass in path coordinates
/// (without |a| and |jerk|) takes L's share from Euler's relation.
#[test]
fn the_plane_contributes_nothing() {
    let path_fields: Vec<Field> = Field::ALL
        .iter()
        .copied()
        .filter(|f| !matches!(f, Field::PeakAccel | Field::PeakJerk))
        .collect();
    for fields in [&Field::ALL[..], &path_fields[..]] {
        plane_contributes_nothing(fields);
    }
}

fn plane_contributes_nothing(fields: &[Field]) {
    let via = open_example();
    let rules = Rules::default();
    let at = |plane: Option<f64>| {
        let mut plan = Plan::with_arm(&arm());
        let law = TimeLaw::ConstantRate { omega: 1.0 };
        match plane {
            None => plan.push(&via, &rules, RadialLaw::Phi, law),
            Some(p) => plan.push_with_plane(&via, &rules, RadialLaw::Phi, law, p),
        };
        grad::set_gradient(&plan, 0, &arm(), SAMPLES, fields)
    };
    let (own, far) = (at(None), at(Some(3.7)));
    for (k, field) in fields.iter().enumerate() {
        let largest = own.via[k]
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            own.plane[k].abs() <= 1e-12 * largest.max(1.0),
            "{}: dF/dL = {}",
            field.name(),
            own.plane[k]
        );
        for (a, b) in own.via[k].iter().flatten().zip(far.via[k].iter().flatten()) {
            assert!(
                (a - b).abs() <= 1e-10 * largest.max(1.0),
                "{}: {a} vs {b} on L = 3.7",
                field.name()
            );
        }
    }
}

/// A C2 rule on 10,000 via-points: one adjoint solve, not a dense Jacobian; entries across the
/// set against central differences.
#[test]
fn a_c2_rule_on_ten_thousand_via_points() {
    let via = gnomon::generate::long_smooth_set(10_000).unwrap();
    let case = Case {
        via,
        rules: Rules::both(TangentRule::Natural),
        law: RadialLaw::Theta,
        time: TimeLaw::ConstantRate { omega: 1.0 },
    };
    let samples = 40_003;
    let fields = [Field::Energy, Field::PathLength, Field::RmsQ(1)];
    let value =
        |via: &ViaPoints| grad::set_gradient(&case.plan(via), 0, &arm(), samples, &fields).values;
    let g = grad::set_gradient(&case.plan(&case.via), 0, &arm(), samples, &fields);
    for (i, c) in [(0, 1), (2_500, 2), (5_001, 1), (9_999, 2), (7_777, 0)] {
        let h = 1e-5;
        let f = |k: f64| value(&case.moved(i, c, k * h));
        let (p1, m1, p2, m2) = (f(1.0), f(-1.0), f(2.0), f(-2.0));
        for k in 0..fields.len() {
            let fd = (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h);
            let got = g.via[k][i][c];
            // Relative to the field's largest entry (the measure): the differences
            // of values in the hundreds or thousands carry their rounding (1e-13) divided by
            // the step, which is more than 1e-6 of the smallest entries.
            let largest = g.via[k]
                .iter()
                .flatten()
                .fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(
                (got - fd).abs() <= 1e-6 * largest,
                "{} at ({i}, {c}): {got} vs {fd} (largest {largest})",
                fields[k].name()
            );
        }
    }
}

/// An invalid set keeps its place with its status and NaN gradients; a time-optimal set asked
/// for a field other than its duration is refused with its own status.
#[test]
fn sets_without_gradients_say_why() {
    let mut plan = Plan::with_arm(&arm());
    plan.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    );
    plan.push(
        &ViaPoints::paper(),
        &Rules::both(TangentRule::Natural),
        RadialLaw::Phi,
        TimeLaw::default(),
    );
    plan.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::TimeOptimal(gnomon::time::TimeOptimal::default()),
    );
    let g = grad::gradients(&plan, &arm(), 200, &[Field::Energy]).unwrap();
    assert_eq!(g[0].status, Status::Ok);
    for (i, kind) in [(1, "c2-rule-under-radial-phi"), (2, "no-gradient")] {
        match &g[i].status {
            Status::Invalid { kind: k, message } => {
                assert_eq!(*k, kind, "{message}");
                assert!(message.contains(&format!("set {i}")), "{message}");
            }
            Status::Ok => panic!("set {i} has gradients"),
        }
        assert!(g[i].values[0].is_nan() && g[i].via[0].iter().flatten().all(|x| x.is_nan()));
        assert_eq!(g[i].via[0].len(), 8, "the set's via-point rows are kept");
    }
    assert!(matches!(
        grad::gradients(&plan, &arm(), 1, &[Field::Energy]),
        Err(gnomon::GnomonError::Input(
            gnomon::error::InputError::TooFewSamples { .. }
        ))
    ));
}

/// The dense Jacobians of q, P and Q at every sample against central differences of the dense
/// samples themselves (two steps; entries where they disagree, a sample crossing a knot, are
/// left out and counted).
#[test]
fn dense_jacobians_match_central_differences_of_the_samples() {
    let open = open_example();
    let times: Vec<f64> = (0..open.len())
        .map(|i| 1.2 * i as f64 + 0.05 * (i * i) as f64)
        .collect();
    let cases = [
        Case {
            via: open.clone(),
            rules: Rules::default(),
            law: RadialLaw::Phi,
            time: TimeLaw::ConstantRate { omega: 0.9 },
        },
        Case {
            via: ViaPoints::paper(),
            rules: Rules::both(TangentRule::Natural),
            law: RadialLaw::Theta,
            time: TimeLaw::RestToRest { duration: 7.0 },
        },
        Case {
            via: open.clone().with_times(times).unwrap(),
            rules: Rules::default(),
            law: RadialLaw::Phi,
            time: TimeLaw::ViaTimes,
        },
    ];
    let samples = 97;
    let columns = |via: &ViaPoints, case: &Case| -> Vec<[f64; 9]> {
        let plan = case.plan(via);
        gnomon::eval::samples(&plan, 0, &arm(), samples)
            .unwrap()
            .iter()
            .map(|s| {
                [
                    s.q[0], s.q[1], s.q[2], s.p[0], s.p[1], s.p[2], s.force[0], s.force[1],
                    s.force[2],
                ]
            })
            .collect()
    };
    for case in &cases {
        let j = grad::sample_jacobians(&case.plan(&case.via), 0, &arm(), samples).unwrap();
        let base = columns(&case.via, case);
        for (got, want) in j.values.iter().flatten().zip(base.iter().flatten()) {
            assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0));
        }
        let n = case.via.len();
        let rows = if case.via.is_closed() { n - 1 } else { n };
        let (mut compared, mut left) = (0, 0);
        for i in 0..rows {
            for coord in 0..3 {
                let fd = |h: f64| -> Vec<[f64; 9]> {
                    let f = |s: f64| columns(&case.moved(i, coord, s * h), case);
                    let (p1, m1, p2, m2) = (f(1.0), f(-1.0), f(2.0), f(-2.0));
                    (0..samples)
                        .map(|k| {
                            std::array::from_fn(|c| {
                                (8.0 * (p1[k][c] - m1[k][c]) - (p2[k][c] - m2[k][c])) / (12.0 * h)
                            })
                        })
                        .collect()
                };
                let (a, b) = (fd(1e-5), fd(2e-6));
                for k in 0..samples {
                    for c in 0..9 {
                        let scale = (0..samples)
                            .map(|q| base[q][c].abs())
                            .fold(1.0f64, f64::max);
                        if (a[k][c] - b[k][c]).abs() > 1e-6 * scale {
                            left += 1;
                            continue;
                        }
                        compared += 1;
                        let got = j.at(k, c, i)[coord];
                        assert!(
                            (got - b[k][c]).abs() <= 1e-6 * scale,
                            "{}: d{}[{k}]/d({i}, {coord}) = {got} vs {}",
                            case.name(),
                            grad::JACOBIAN_COLUMNS[c],
                            b[k][c]
                        );
                    }
                }
            }
        }
        assert!(
            compared > 20 * left,
            "{}: {compared} compared, {left} left out",
            case.name()
        );
    }
}

/// Constant-rate sets take the pass in path coordinates unless |a| or |jerk| peaks are asked
/// for: asked with and without peak_jerk, every rule's values and gradients agree.
#[test]
fn the_path_coordinate_pass_agrees_with_the_jet_pass() {
    let fields: Vec<Field> = Field::ALL
        .iter()
        .copied()
        .filter(|f| !matches!(f, Field::PeakAccel | Field::PeakJerk))
        .collect();
    let mut with_jerk = fields.clone();
    with_jerk.push(Field::PeakJerk);
    // SAMPLES, and counts that leave segments with fewer than four samples, or none (the pass
    // visits a segment's samples four at a time, padding the last group). Not 2: both samples
    // are ends, where l's rate is 0 to rounding and so are its peak's gradients.
    for samples in [SAMPLES, 3, 6, 13] {
        for case in cases()
            .into_iter()
            .filter(|c| matches!(c.time, TimeLaw::ConstantRate { .. }))
        {
            passes_agree(&case, samples, &fields, &with_jerk);
        }
    }
}

fn passes_agree(case: &Case, samples: usize, fields: &[Field], with_jerk: &[Field]) {
    let plan = case.plan(&case.via);
    let fast = grad::set_gradient(&plan, 0, &arm(), samples, fields);
    let jets = grad::set_gradient(&plan, 0, &arm(), samples, with_jerk);
    for (k, field) in fields.iter().enumerate() {
        let (a, b) = (fast.values[k], jets.values[k]);
        assert!(
            (a - b).abs() <= 1e-12 * b.abs().max(1e-12) || (a.is_nan() && b.is_nan()),
            "{} {}: {a} vs {b}",
            case.name(),
            field.name()
        );
        let largest = jets.via[k]
            .iter()
            .flatten()
            .fold(1e-300f64, |m, x| m.max(x.abs()));
        for (x, y) in fast.via[k]
            .iter()
            .flatten()
            .zip(jets.via[k].iter().flatten())
        {
            // Entries that are rounding next to the field's value (a via-point gradient
            // of peak |theta_d|, which is omega) count as 0.
            assert!(
                (x - y).abs() <= 1e-9 * largest + 1e-14 * b.abs(),
                "{} {} at {samples} samples: {x} vs {y} (largest {largest}, value {b})",
                case.name(),
                field.name()
            );
        }
        // d/d omega, relative to the field's own size (some do not depend on omega: 0 to
        // rounding).
        let (x, y) = (fast.time[k][0], jets.time[k][0]);
        assert!(
            (x - y).abs() <= 1e-9 * (y.abs() + b.abs()) || b.is_nan(),
            "{} {} d/d omega: {x} vs {y}",
            case.name(),
            field.name()
        );
    }
}

/// A plan made without its inputs (a sweep's) has no gradients, and says so.
#[test]
fn a_plan_without_inputs_refuses_gradients() {
    let mut plan = Plan::with_arm(&arm()).without_inputs();
    plan.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    );
    assert!(plan.input(0).is_none());
    let g = grad::set_gradient(&plan, 0, &arm(), 100, &[Field::Energy]);
    match g.status {
        Status::Invalid { kind, message } => {
            assert_eq!(kind, "no-gradient");
            assert!(message.contains("without its inputs"), "{message}");
        }
        Status::Ok => panic!("gradients of a plan without inputs"),
    }
}

/// The time-optimal duration's derivative (docs/model.md §13, "Time-optimal law") against
/// central differences of the duration the evaluator reports, certified and grid-only, open
/// and closed, local and C2 rules: entries where the two steps disagree (the active set
/// switches within the step) are left out and counted, and must stay few.
#[test]
fn time_optimal_durations_match_central_differences() {
    use gnomon::time::TimeOptimal;
    let certified = TimeLaw::TimeOptimal(TimeOptimal {
        grid: 199,
        ..TimeOptimal::default()
    });
    let grid_only = TimeLaw::TimeOptimal(TimeOptimal {
        grid: 199,
        certify: false,
        ..TimeOptimal::default()
    });
    let paper = ViaPoints::paper();
    let open = ViaPoints::new(
        paper.theta()[..6].to_vec(),
        paper.phi()[..6].to_vec(),
        paper.l()[..6].to_vec(),
    )
    .unwrap();
    let mut closed = [
        paper.theta()[..6].to_vec(),
        paper.phi()[..6].to_vec(),
        paper.l()[..6].to_vec(),
    ];
    for (col, x) in closed.iter_mut().zip([
        paper.theta()[0] + std::f64::consts::TAU,
        paper.phi()[0],
        paper.l()[0],
    ]) {
        col.push(x);
    }
    let [t, p, l] = closed;
    let closed = ViaPoints::new(t, p, l).unwrap();
    assert!(closed.is_closed());
    let cases = [
        (paper.clone(), Rules::default(), RadialLaw::Phi, certified),
        (closed, Rules::default(), RadialLaw::Phi, certified),
        (paper.clone(), Rules::default(), RadialLaw::Phi, grid_only),
        (open.clone(), Rules::default(), RadialLaw::Phi, certified),
        (
            open,
            Rules::both(TangentRule::Natural),
            RadialLaw::Theta,
            certified,
        ),
    ];
    let (mut compared, mut left) = (0, 0);
    for (via, rules, law, time) in cases {
        let case = Case {
            via,
            rules,
            law,
            time,
        };
        let duration = |v: &ViaPoints| {
            let plan = case.plan(v);
            let s = &Evaluator::cpu(arm()).summaries(&plan, SAMPLES).unwrap()[0];
            s.duration
        };
        let g = grad::set_gradient(
            &case.plan(&case.via),
            0,
            &arm(),
            SAMPLES,
            &[Field::Duration],
        );
        assert_eq!(g.status, Status::Ok, "{}", case.name());
        assert_eq!(g.values[0], duration(&case.via), "{}", case.name());
        let central = |i: usize, c: usize, h: f64| {
            let f = |k: f64| duration(&case.moved(i, c, k * h));
            (8.0 * (f(1.0) - f(-1.0)) - (f(2.0) - f(-2.0))) / (12.0 * h)
        };
        let n = case.via.len();
        let rows = if case.via.is_closed() { n - 1 } else { n };
        let largest = g.via[0]
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(largest > 0.0, "{}", case.name());
        for i in 0..rows {
            for c in 0..3 {
                let (a, b) = (central(i, c, 1e-5), central(i, c, 2e-6));
                let got = g.via[0][i][c];
                if (a - b).abs() > 1e-6 * a.abs().max(b.abs()).max(1e-3) {
                    left += 1;
                    eprintln!(
                        "{} d/d{c}_{i}: left out ({a:e} {b:e}; got {got:e})",
                        case.name()
                    );
                    continue;
                }
                compared += 1;
                assert!(
                    (got - b).abs() <= 1e-6 * largest + 1e-9,
                    "{}: d/d{}_{i} = {got:e}, finite difference {b:e} (largest {largest:e})",
                    case.name(),
                    ["theta", "phi", "l"][c],
                );
            }
        }
        // L alone: 0 to rounding.
        assert!(
            g.plane[0].abs() <= 1e-9 * largest,
            "{}: {}",
            case.name(),
            g.plane[0]
        );
    }
    eprintln!("time-optimal: {compared} entries compared, {left} left out");
    assert!(
        left * 5 <= compared,
        "{left} left out of {}",
        compared + left
    );
}

/// The time-optimal law's own parameters: d/d start_rate and d/d end_rate of the duration,
/// against central differences away from 0 and a one-sided difference at rest (where the
/// duration moves with the rate itself, not its square).
#[test]
fn time_optimal_rates_match_differences() {
    use gnomon::time::TimeOptimal;
    let paper = ViaPoints::paper();
    let via = ViaPoints::new(
        paper.theta()[..6].to_vec(),
        paper.phi()[..6].to_vec(),
        paper.l()[..6].to_vec(),
    )
    .unwrap();
    let duration = |start_rate: f64, end_rate: f64| {
        let law = TimeLaw::TimeOptimal(TimeOptimal {
            grid: 199,
            start_rate,
            end_rate,
            ..TimeOptimal::default()
        });
        let mut plan = Plan::with_arm(&arm());
        plan.try_push(&via, &Rules::default(), RadialLaw::Phi, law)
            .unwrap();
        let g = grad::set_gradient(&plan, 0, &arm(), 2, &[Field::Duration]);
        assert_eq!(g.status, Status::Ok);
        (g.values[0], g.time[0].clone())
    };
    for (start, end) in [(0.3, 0.2), (0.0, 0.0)] {
        let (t0, dt) = duration(start, end);
        assert_eq!(dt.len(), 2);
        let fd = if start > 0.0 {
            let h = 1e-6;
            [
                (duration(start + h, end).0 - duration(start - h, end).0) / (2.0 * h),
                (duration(start, end + h).0 - duration(start, end - h).0) / (2.0 * h),
            ]
        } else {
            let h = 1e-8;
            [
                (duration(h, end).0 - t0) / h,
                (duration(start, h).0 - t0) / h,
            ]
        };
        for (got, want) in dt.iter().zip(fd) {
            assert!(want.abs() > 1e-3, "the rate moves the duration: {want}");
            assert!(
                (got - want).abs() <= 1e-5 * want.abs(),
                "rates ({start}, {end}): {got:e} against {want:e}"
            );
        }
    }
}

/// A time-optimal set of more via-points than its gradient is computed for is refused with its
/// status, not left to run out of memory; one at the bound is differentiated.
#[test]
fn a_large_time_optimal_set_is_refused_by_its_size() {
    use gnomon::time::TimeOptimal;
    let law = TimeLaw::TimeOptimal(TimeOptimal {
        grid: 50,
        ..TimeOptimal::default()
    });
    // Rates and accelerations only: a long generated set is then feasible everywhere.
    let arm = Arm {
        limits: Limits {
            force: [None; 3],
            ..Limits::paper_example()
        },
        ..Arm::default()
    };
    let mut plan = Plan::with_arm(&arm);
    for n in [200, 201] {
        let via = gnomon::generate::Generator::new(7, n, &arm).set(0).unwrap();
        plan.try_push(&via, &Rules::default(), RadialLaw::Phi, law)
            .unwrap();
    }
    let g = grad::gradients(&plan, &arm, 2, &[Field::Duration]).unwrap();
    assert_eq!(g[0].status, Status::Ok);
    assert!(g[0].via[0].iter().flatten().all(|x| x.is_finite()));
    match &g[1].status {
        Status::Invalid { kind, message } => {
            assert_eq!(*kind, "no-gradient");
            assert!(
                message.contains("set 1") && message.contains("200"),
                "{message}"
            );
        }
        Status::Ok => panic!("201 via-points were differentiated"),
    }
}

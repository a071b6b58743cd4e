//! The batched optimiser (`gnomon::optimize`): the paper loop's energy against differential
//! evolution's result, bounds kept, closed loops kept closed, statuses.

use gnomon::grad::Field;
use gnomon::optimize::{self, Bounds, Freedom, LimitHandling, Objective, Outcome, Settings};
use gnomon::{Arm, Evaluator, Plan, RadialLaw, Rules, TimeLaw, ViaPoints};

/// An open set of eight via-points whose thetas the energy moves.
fn open_eight() -> ViaPoints {
    ViaPoints::from_degrees(
        &[0.0, 40.0, 95.0, 150.0, 200.0, 260.0, 300.0, 350.0],
        &[30.0, 50.0, 35.0, 42.0, 20.0, 33.0, 47.0, 25.0],
        &[0.9, 0.7, 1.2, 1.0, 0.8, 1.25, 0.66, 1.1],
    )
    .unwrap()
}

fn paper_plan() -> Plan {
    let mut plan = Plan::with_arm(&Arm::default());
    plan.try_push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    )
    .unwrap();
    plan
}

/// python/examples/optimize.py's bounds: interior phi +- 0.15 rad, l +- 0.1 m in reach, theta
/// and the closing via-point fixed.
fn example_bounds() -> (Freedom, Bounds) {
    (
        Freedom {
            theta: false,
            ..Freedom::default()
        },
        Bounds {
            phi_step: Some(0.15),
            l_step: Some(0.1),
            ..Bounds::default()
        },
    )
}

#[test]
fn the_paper_loops_energy_beats_differential_evolution_with_a_tenth_of_its_evaluations() {
    let plan = paper_plan();
    let arm = Arm::default();
    let objective = Objective::parse("energy", 1e3, LimitHandling::Penalty).unwrap();
    let (freedom, bounds) = example_bounds();
    let settings = Settings {
        starts: 3,
        ..Settings::default()
    };
    let r = optimize::optimize(&plan, &arm, &objective, &freedom, bounds, settings);
    let r = r[0].as_ref().unwrap();
    eprintln!(
        "energy {} -> {} J, {:?} after {} iterations, {} evaluations (start {})",
        r.start_objective, r.objective, r.outcome, r.iterations, r.evaluations, r.start
    );
    let s = &Evaluator::cpu(arm)
        .summaries(
            &Plan::single(
                &r.via,
                &Rules::default(),
                RadialLaw::Phi,
                TimeLaw::default(),
            )
            .unwrap(),
            1000,
        )
        .unwrap()[0];
    assert!(s.energy <= 8.05, "{}", s.energy);
    assert!(s.l_in_reach);
    assert!(r.evaluations <= 787, "{}", r.evaluations);
    // The bounds: theta and the ends unmoved, phi and l within their steps.
    let p = ViaPoints::paper();
    assert_eq!(r.via.theta(), p.theta());
    for i in [0, 7] {
        assert_eq!((r.via.phi()[i], r.via.l()[i]), (p.phi()[i], p.l()[i]));
    }
    for i in 1..7 {
        assert!((r.via.phi()[i] - p.phi()[i]).abs() <= 0.15 + 1e-12);
        assert!((r.via.l()[i] - p.l()[i]).abs() <= 0.1 + 1e-12);
    }
    let _ = Field::Energy;
    assert!(matches!(
        r.outcome,
        Outcome::Converged | Outcome::IterationLimit
    ));
}

fn summary_of(via: &ViaPoints, arm: &Arm, time: TimeLaw) -> gnomon::Summary {
    let mut plan = Plan::with_arm(arm);
    plan.try_push(via, &Rules::default(), RadialLaw::Phi, time)
        .unwrap();
    Evaluator::cpu(*arm)
        .summaries(&plan, 1000)
        .unwrap()
        .remove(0)
}

#[test]
fn free_theta_keeps_its_order_its_least_gap_and_its_span() {
    let via = open_eight();
    let arm = Arm::default();
    let mut plan = Plan::with_arm(&arm);
    plan.try_push(&via, &Rules::default(), RadialLaw::Phi, TimeLaw::default())
        .unwrap();
    let bounds = Bounds {
        min_gap: 0.3,
        ..Bounds::default()
    };
    let objective = Objective::parse("energy,rms_q2:0.1", 1e3, LimitHandling::Penalty).unwrap();
    let r = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &Freedom::default(),
        bounds,
        Settings::default(),
    );
    let r = r[0].as_ref().unwrap();
    assert!(
        r.objective < r.start_objective,
        "{} -> {}",
        r.start_objective,
        r.objective
    );
    let t = r.via.theta();
    assert_eq!(
        (t[0], t[7]),
        (via.theta()[0], via.theta()[7]),
        "the ends stay"
    );
    assert!(t.windows(2).all(|w| w[1] - w[0] >= 0.3 - 1e-12), "{t:?}");
    assert!(
        t[1..7].iter().zip(&via.theta()[1..7]).any(|(a, b)| a != b),
        "theta moved"
    );
    // The reported objective is what the set evaluates to.
    let s = summary_of(&r.via, &arm, TimeLaw::default());
    let want =
        s.energy + 0.1 * s.rms_force[1] + 1e3 * (s.reach_excess + s.phi_excess + s.limit_excess);
    assert!(
        (r.objective - want).abs() <= 1e-9 * want,
        "{} vs {want}",
        r.objective
    );
}

#[test]
fn a_closed_loop_stays_closed_when_its_ends_move() {
    let plan = paper_plan();
    let arm = Arm::default();
    let freedom = Freedom {
        ends: true,
        ..Freedom::default()
    };
    let objective = Objective::parse("energy", 1e3, LimitHandling::Penalty).unwrap();
    let r = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &freedom,
        Bounds::default(),
        Settings::default(),
    );
    let r = r[0].as_ref().unwrap();
    assert!(r.via.is_closed());
    let (p, l) = (r.via.phi(), r.via.l());
    assert_eq!((p[0], l[0]), (p[7], l[7]));
    assert!(
        p[0] != ViaPoints::paper().phi()[0] || l[0] != ViaPoints::paper().l()[0],
        "the shared point moved"
    );
    assert!(r.objective < r.start_objective);
}

#[test]
fn limits_as_constraints_are_kept() {
    let arm = Arm {
        limits: gnomon::Limits {
            force: [None, Some(7.0), None],
            ..gnomon::Limits::default()
        },
        ..Arm::default()
    };
    let start = summary_of(&ViaPoints::paper(), &arm, TimeLaw::default());
    assert!(
        !start.within_limits,
        "the start exceeds Q2's limit: {}",
        start.limit_ratio
    );
    let mut plan = Plan::with_arm(&arm);
    plan.try_push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    )
    .unwrap();
    let objective = Objective::parse("path_length", 1.0, LimitHandling::Constraint).unwrap();
    let r = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &Freedom::default(),
        Bounds::default(),
        Settings::default(),
    );
    let r = r[0].as_ref().unwrap();
    let s = summary_of(&r.via, &arm, TimeLaw::default());
    eprintln!(
        "limit ratio {} -> {}, excess {:e}",
        start.limit_ratio, s.limit_ratio, s.limit_excess
    );
    assert!(s.limit_ratio < 1.0 + 1e-4, "{}", s.limit_ratio);
}

#[test]
fn sets_that_cannot_start_say_why() {
    let arm = Arm::default();
    let mut plan = Plan::with_arm(&Arm {
        limits: gnomon::Limits::paper_example(),
        ..arm
    });
    let out_of_reach = ViaPoints::new(
        vec![0.0, 1.0, 2.0],
        vec![0.3, 0.4, 0.5],
        vec![1.0, 1.35, 1.0],
    )
    .unwrap();
    plan.push(
        &out_of_reach,
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    );
    plan.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::TimeOptimal(gnomon::time::TimeOptimal::default()),
    );
    plan.push(
        &ViaPoints::paper(),
        &Rules::both(gnomon::TangentRule::Natural),
        RadialLaw::Phi,
        TimeLaw::default(),
    );
    let objective = Objective::parse("energy", 1.0, LimitHandling::Penalty).unwrap();
    let arm = *plan.arm().unwrap();
    let r = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &Freedom::default(),
        Bounds::default(),
        Settings::default(),
    );
    for (i, why) in [(0, "outside the reach"), (1, "time-optimal")] {
        match &r[i].as_ref().unwrap().outcome {
            Outcome::InfeasibleStart(m) => assert!(m.contains(why), "set {i}: {m}"),
            o => panic!("set {i}: {o:?}"),
        }
    }
    let e = r[2].as_ref().unwrap_err();
    assert_eq!(e.kind(), "c2-rule-under-radial-phi");
    assert!(e.to_string().contains("set 2"), "{e}");
}

#[test]
fn absolute_ranges_bound_phi_and_l() {
    let plan = paper_plan();
    let arm = Arm::default();
    let bounds = Bounds {
        phi_range: Some((0.55, 0.75)),
        l_range: Some((0.8, 1.2)),
        ..Bounds::default()
    };
    let objective = Objective::parse("energy", 1e3, LimitHandling::Penalty).unwrap();
    let freedom = Freedom {
        theta: false,
        ..Freedom::default()
    };
    let r = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &freedom,
        bounds,
        Settings::default(),
    );
    let r = r[0].as_ref().unwrap();
    for i in 1..7 {
        assert!((0.55..=0.75).contains(&r.via.phi()[i]), "{:?}", r.via.phi());
        assert!((0.8..=1.2).contains(&r.via.l()[i]), "{:?}", r.via.l());
    }
    // An empty range cannot start.
    let empty = Bounds {
        l_range: Some((1.2, 0.8)),
        ..Bounds::default()
    };
    let r = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &freedom,
        empty,
        Settings::default(),
    );
    assert!(
        matches!(&r[0].as_ref().unwrap().outcome, Outcome::InfeasibleStart(m) if m.contains("empty"))
    );
}

/// theta's box (`Bounds::theta_step`): a penalty, since theta moves through its gaps, which the
/// penalty method (`LimitHandling::Constraint`) grows until it holds. Without it the paper loop's
/// thetas move by more than the step; with it every theta stays within the step (to the
/// method's 1e-12 on the squared excess, 1e-6 rad), and the energy still falls.
#[test]
fn a_theta_step_bounds_every_theta() {
    let start = open_eight();
    let arm = Arm::default();
    let mut plan = Plan::with_arm(&arm);
    plan.try_push(
        &start,
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    )
    .unwrap();
    let objective = Objective::parse("energy,rms_q2:0.1", 1e3, LimitHandling::Constraint).unwrap();
    // theta alone moves, so that its bound is what holds it.
    let theta_only = Freedom {
        phi: false,
        l: false,
        ..Freedom::default()
    };
    let run = |bounds: Bounds| {
        let r = optimize::optimize(
            &plan,
            &arm,
            &objective,
            &theta_only,
            bounds,
            Settings::default(),
        );
        let r = r[0].as_ref().unwrap().clone();
        eprintln!(
            "{:?}: {} -> {} J, theta {:?}",
            r.outcome,
            r.start_objective,
            r.objective,
            r.via.theta()
        );
        r
    };
    let moved = |via: &ViaPoints| {
        via.theta()
            .iter()
            .zip(start.theta())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let free = run(Bounds::default());
    assert!(
        moved(&free.via) > 0.1,
        "unbounded, theta moved {}",
        moved(&free.via)
    );
    let bounded = run(Bounds {
        theta_step: Some(0.05),
        ..Bounds::default()
    });
    assert!(
        moved(&bounded.via) <= 0.05 + 1e-6,
        "theta moved {}",
        moved(&bounded.via)
    );
    assert!(bounded.objective < bounded.start_objective);
    // A range that holds no theta cannot start.
    let none = optimize::optimize(
        &plan,
        &arm,
        &objective,
        &Freedom::default(),
        Bounds {
            theta_range: Some((2.0, 1.0)),
            ..Bounds::default()
        },
        Settings::default(),
    );
    assert!(
        matches!(&none[0].as_ref().unwrap().outcome, Outcome::InfeasibleStart(m) if m.contains("theta"))
    );
}

//! The model from first principles: via-points hit, continuity, L invariance, finite differences
//! of P, the Euler–Lagrange equations of an independent Lagrangian, power balance, hand-worked
//! cases, the paper example, and property tests.
#![allow(clippy::needless_range_loop)] // component loops index q, the reference and its tolerance together

mod common;

use common::*;
use gnomon::error::InputError;
use gnomon::eval::{self, Sample};
use gnomon::plan::{Plan, RadialLaw, Rules};
use gnomon::{Arm, GnomonError, TangentRule, TimeLaw, ViaPoints};
use proptest::prelude::*;

const RATE: TimeLaw = TimeLaw::ConstantRate { omega: 1.0 };

/// A valid set at time t.
fn at(plan: &Plan, set: usize, arm: &Arm, t: f64) -> Sample {
    eval::at(plan, set, arm, t).unwrap()
}

/// Evaluates set 0 on segment `seg` at time t (so a knot can be read from either side).
fn on_segment(plan: &Plan, seg: usize, arm: &Arm, t: f64) -> Sample {
    eval::evaluate(plan.header(0), &plan.segments_of(0)[seg], arm, t)
}

/// Every (rules, law) pair the model allows on an open set, and on a closed one.
fn combos(closed: bool) -> Vec<(Rules, RadialLaw)> {
    let mut out = vec![];
    for r in local_rules() {
        out.push((Rules::both(r.clone()), RadialLaw::Phi));
        out.push((Rules::both(r), RadialLaw::Theta));
    }
    let mut c2 = c2_rules();
    if closed {
        c2.push(TangentRule::Periodic);
    }
    for r in c2 {
        out.push((Rules::both(r.clone()), RadialLaw::Theta));
        out.push((
            Rules {
                polar: r,
                radial: TangentRule::Pchip,
            },
            RadialLaw::Phi,
        ));
    }
    out
}

fn check_via_points_hit(via: &ViaPoints, rules: &Rules, law: RadialLaw) {
    let arm = Arm::default();
    let plan = plan(via, rules.clone(), law, RATE);
    for (i, t) in knot_times(via, 1.0).into_iter().enumerate() {
        let s = at(&plan, 0, &arm, t);
        let want = [via.theta()[i], via.phi()[i], via.l()[i]];
        for k in 0..3 {
            assert_close(
                s.q[k],
                want[k],
                1e-12,
                &format!("{rules:?} {law:?} knot {i} q{k}"),
            );
        }
    }
}

fn paper_like_open() -> ViaPoints {
    ViaPoints::from_degrees(
        &[0.0, 40.0, 95.0, 150.0, 200.0],
        &[30.0, 50.0, 35.0, 42.0, 20.0],
        &[0.9, 0.7, 1.2, 1.0, 0.8],
    )
    .unwrap()
}

#[test]
fn via_points_are_hit_exactly_for_every_rule_and_law() {
    for (rules, law) in combos(false) {
        check_via_points_hit(&paper_like_open(), &rules, law);
    }
    for (rules, law) in combos(true) {
        check_via_points_hit(&ViaPoints::paper(), &rules, law);
    }
}

/// Left and right limits of q_d (and q_dd where `c2`) at each interior knot.
fn check_continuity(via: &ViaPoints, rules: &Rules, law: RadialLaw, c2: bool) {
    let arm = Arm::default();
    let plan = plan(via, rules.clone(), law, RATE);
    let times = knot_times(via, 1.0);
    for i in 1..via.len() - 1 {
        let left = on_segment(&plan, i - 1, &arm, times[i]);
        let right = on_segment(&plan, i, &arm, times[i]);
        for k in 0..3 {
            assert_close(
                left.q[k],
                right.q[k],
                1e-12,
                &format!("{rules:?} C0 knot {i} q{k}"),
            );
            assert_close(
                left.qd[k],
                right.qd[k],
                1e-10,
                &format!("{rules:?} {law:?} C1 knot {i} qd{k}"),
            );
            if c2 {
                assert_close(
                    left.qdd[k],
                    right.qdd[k],
                    1e-9,
                    &format!("{rules:?} C2 knot {i} qdd{k}"),
                );
            }
        }
    }
}

#[test]
fn c1_at_every_knot_for_every_rule() {
    for (rules, law) in combos(false) {
        check_continuity(&paper_like_open(), &rules, law, false);
    }
}

#[test]
fn c2_at_every_knot_for_spline_rules_under_radial_theta() {
    for r in c2_rules() {
        check_continuity(&paper_like_open(), &Rules::both(r), RadialLaw::Theta, true);
    }
    check_continuity(
        &ViaPoints::paper(),
        &Rules::both(TangentRule::Periodic),
        RadialLaw::Theta,
        true,
    );
}

#[test]
fn closed_sets_are_c1_across_the_seam_and_periodic_c2() {
    let arm = Arm::default();
    let via = ViaPoints::paper();
    let period = via.theta()[7] - via.theta()[0];
    for (rules, law) in combos(true) {
        let c2 = rules.polar == TangentRule::Periodic && law == RadialLaw::Theta;
        if rules.polar.is_c2() && !c2 {
            continue; // natural / not-a-knot / clamped do not know the seam
        }
        let plan = plan(&via, rules.clone(), law, RATE);
        let start = at(&plan, 0, &arm, 0.0);
        let end = at(&plan, 0, &arm, period);
        for k in 0..3 {
            assert_close(
                start.qd[k],
                end.qd[k],
                1e-10,
                &format!("{rules:?} {law:?} seam qd{k}"),
            );
            if c2 {
                assert_close(
                    start.qdd[k],
                    end.qdd[k],
                    1e-9,
                    &format!("{rules:?} seam qdd{k}"),
                );
            }
        }
    }
}

#[test]
fn trajectory_does_not_depend_on_the_projection_plane() {
    let arm = Arm::default();
    let via = paper_like_open();
    for (rules, law) in combos(false) {
        if matches!(rules.polar, TangentRule::Clamped { .. }) {
            continue; // given end slopes dR/dtheta are tied to the plane they were given for
        }
        let mut a = Plan::new();
        a.try_push(&via, &rules, law, RATE).unwrap();
        let mut b = Plan::new();
        let set = b.push_with_plane(&via, &rules, law, RATE, 3.7);
        b.result(set).unwrap();
        for k in 0..=40 {
            let t = f64::from(k) * a.header(0).duration / 40.0;
            let (sa, sb) = (at(&a, 0, &arm, t), at(&b, 0, &arm, t));
            for i in 0..3 {
                assert_close(sa.p[i], sb.p[i], 1e-12, &format!("{rules:?} P{i} t={t}"));
                assert_close(sa.a[i], sb.a[i], 1e-9, &format!("{rules:?} a{i} t={t}"));
            }
        }
    }
}

/// Times strictly inside segments (away from the knots where a and j jump).
fn interior_times(via: &ViaPoints, omega: f64) -> Vec<f64> {
    let kt = knot_times(via, omega);
    kt.windows(2)
        .flat_map(|w| [0.3, 0.55, 0.8].map(|f| w[0] + f * (w[1] - w[0])))
        .collect()
}

#[test]
fn velocity_acceleration_and_jerk_match_finite_differences_of_p() {
    let arm = Arm::default();
    let via = paper_like_open();
    for time in [RATE, TimeLaw::RestToRest { duration: 4.0 }] {
        for (rules, law) in combos(false) {
            let plan = plan(&via, rules.clone(), law, time);
            let h = 1e-4;
            let dur = plan.header(0).duration;
            // Interior times of the theta segments, mapped through the time law by bisection.
            let offset =
                |t: f64| gnomon::time::theta_offset(time.code(), plan.header(0).span, dur, t).v;
            for target in interior_times(&via, 1.0) {
                let (mut lo, mut hi) = (0.0, dur);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if offset(mid) < target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let t = 0.5 * (lo + hi);
                if t < 2.0 * h || t > dur - 2.0 * h {
                    continue;
                }
                let s = |dt: f64| at(&plan, 0, &arm, t + dt);
                let (m2, m1, c, p1, p2) = (s(-2.0 * h), s(-h), s(0.0), s(h), s(2.0 * h));
                let scale_v = 1.0 + max_abs(c.v);
                let scale_a = 1.0 + max_abs(c.a);
                let scale_j = 1.0 + max_abs(c.j);
                for i in 0..3 {
                    let v = (p1.p[i] - m1.p[i]) / (2.0 * h);
                    let a = (p1.p[i] - 2.0 * c.p[i] + m1.p[i]) / (h * h);
                    let j = (p2.p[i] - 2.0 * p1.p[i] + 2.0 * m1.p[i] - m2.p[i]) / (2.0 * h * h * h);
                    let ja = (p1.a[i] - m1.a[i]) / (2.0 * h);
                    let ctx = format!("{rules:?} {law:?} {time:?} t={t} axis {i}");
                    assert_close(c.v[i], v, 1e-6 * scale_v, &format!("v {ctx}"));
                    assert_close(c.a[i], a, 1e-4 * scale_a, &format!("a {ctx}"));
                    assert_close(c.j[i], ja, 1e-5 * scale_j, &format!("j (from a) {ctx}"));
                    assert_close(c.j[i], j, 2e-2 * scale_j, &format!("j (from P) {ctx}"));
                    // q derivatives too
                    let qd = (p1.q[i] - m1.q[i]) / (2.0 * h);
                    assert_close(
                        c.qd[i],
                        qd,
                        1e-6 * (1.0 + c.qd[i].abs()),
                        &format!("qd {ctx}"),
                    );
                }
            }
        }
    }
}

#[test]
fn forces_match_euler_lagrange_of_an_independent_lagrangian() {
    let mut arm = Arm::default();
    let via = paper_like_open();
    for payload in [0.0, 0.7] {
        arm.payload = payload;
        for (rules, law) in combos(false) {
            let plan = plan(
                &via,
                rules.clone(),
                law,
                TimeLaw::RestToRest { duration: 3.0 },
            );
            for k in 1..30 {
                let t = f64::from(k) * 0.1;
                let s = at(&plan, 0, &arm, t);
                let want = lagrange_forces(&arm, s.q, s.qd, s.qdd);
                let scale = 1.0 + max_abs(want);
                for i in 0..3 {
                    assert_close(
                        s.force[i],
                        want[i],
                        1e-6 * scale,
                        &format!("Q{} {rules:?} t={t} mp={payload}", i + 1),
                    );
                }
            }
        }
    }
}

#[test]
fn power_balance_q_dot_qd_equals_de_dt() {
    let arm = Arm {
        payload: 0.3,
        ..Arm::default()
    };
    let via = paper_like_open();
    for (rules, law) in combos(false) {
        let plan = plan(&via, rules.clone(), law, RATE);
        let energy = |t: f64| {
            let s = at(&plan, 0, &arm, t);
            kinetic(&arm, s.q, s.qd) + potential(&arm, s.q)
        };
        for t in interior_times(&via, 1.0) {
            let h = 1e-5;
            let de_dt = (energy(t + h) - energy(t - h)) / (2.0 * h);
            let s = at(&plan, 0, &arm, t);
            let p = s.power();
            assert_close(
                p,
                de_dt,
                1e-6 * (1.0 + p.abs()),
                &format!("{rules:?} {law:?} t={t}"),
            );
        }
    }
}

#[test]
fn two_point_set_worked_by_hand() {
    // theta 0 -> 1 rad, phi 0 -> 45 deg, l = 1, 1: L = 1, R = tan(phi) = 0 -> 1. With two knots every
    // local rule gives the line R(theta) = theta, so phi = atan(theta) and l = 1 (flat).
    let via = ViaPoints::new(
        vec![0.0, 1.0],
        vec![0.0, std::f64::consts::FRAC_PI_4],
        vec![1.0, 1.0],
    )
    .unwrap();
    let arm = Arm::default();
    for r in [
        TangentRule::Pchip,
        TangentRule::CatmullRom,
        TangentRule::Akima,
    ] {
        let plan = plan(&via, Rules::both(r), RadialLaw::Phi, RATE);
        let s = at(&plan, 0, &arm, 0.5);
        let phi = 0.5f64.atan();
        assert_close(s.q[1], phi, 1e-15, "phi");
        assert_close(s.qd[1], 1.0 / 1.25, 1e-15, "phi_d = 1/(1+theta^2)");
        assert_close(s.qdd[1], -2.0 * 0.5 / (1.25 * 1.25), 1e-15, "phi_dd");
        assert_close(s.q[2], 1.0, 1e-15, "l");
        let want = [
            phi.sin() * 0.5f64.cos(),
            phi.sin() * 0.5f64.sin(),
            0.05 + phi.cos(),
        ];
        for i in 0..3 {
            assert_close(s.p[i], want[i], 1e-15, "P");
        }
    }
}

#[test]
fn static_forces_are_gravity_alone_at_rest() {
    // Rest-to-rest at t = 0: every velocity and acceleration is 0, so Q1 = 0,
    // Q2 = -g (m2 l2/2 + m3 (l - l3/2)) sin(phi), Q3 = g m3 cos(phi).
    let via = paper_like_open();
    let arm = Arm::default();
    let plan = plan(
        &via,
        Rules::default(),
        RadialLaw::Phi,
        TimeLaw::RestToRest { duration: 5.0 },
    );
    let s = at(&plan, 0, &arm, 0.0);
    let (phi, l) = (30f64.to_radians(), 0.9);
    assert_close(s.force[0], 0.0, 1e-15, "Q1");
    assert_close(
        s.force[1],
        -9.81 * (1.2 * 0.325 + 0.9 * (l - 0.325)) * phi.sin(),
        1e-12,
        "Q2",
    );
    assert_close(s.force[2], 9.81 * 0.9 * phi.cos(), 1e-12, "Q3");
    let end = at(&plan, 0, &arm, 5.0);
    assert!(
        max_abs(end.qd) < 1e-12 && max_abs(end.v) < 1e-12,
        "ends at rest"
    );
}

#[test]
fn paper_example_pchip_stays_in_reach_and_stops_polar_motion() {
    let arm = Arm::default();
    let via = ViaPoints::paper();
    let plan = plan(&via, Rules::default(), RadialLaw::Phi, RATE);
    let sum = eval::summary(&plan, 0, &arm, 4001);
    assert!(sum.closed && sum.l_in_reach && sum.phi_in_range, "{sum:?}");
    assert_close(sum.l_min, 0.65, 1e-12, "l_min touches l3");
    assert_close(sum.l_max, 1.30, 1e-12, "l_max touches l2 + l3");
    assert_close(
        sum.duration,
        2.0 * std::f64::consts::PI,
        1e-12,
        "T = 2 pi / omega",
    );
    // R zig-zags, so every interior pchip tangent is 0: phi_d = 0 at interior via-points.
    for (i, t) in knot_times(&via, 1.0)
        .into_iter()
        .enumerate()
        .skip(1)
        .take(6)
    {
        let s = at(&plan, 0, &arm, t);
        assert!(
            s.qd[1].abs() < 1e-14,
            "phi_d at via-point {i} = {}",
            s.qd[1]
        );
    }
}

#[test]
fn paper_example_periodic_in_theta_leaves_the_reach() {
    // docs/model.md §5: periodic R with periodic l(theta) is C2 and closed but reaches l = 0.60 m.
    let arm = Arm::default();
    let plan = plan(
        &ViaPoints::paper(),
        Rules::both(TangentRule::Periodic),
        RadialLaw::Theta,
        RATE,
    );
    let sum = eval::summary(&plan, 0, &arm, 4001);
    assert!(!sum.l_in_reach, "{sum:?}");
    assert!((sum.l_min - 0.60).abs() < 0.005, "l_min = {}", sum.l_min);
}

#[test]
fn degenerate_segment_falls_back_to_theta_and_stays_c1() {
    let arm = Arm::default();
    let via = ViaPoints::from_degrees(
        &[0.0, 50.0, 100.0, 160.0],
        &[30.0, 40.0, 40.0, 25.0],
        &[0.8, 1.0, 1.2, 0.9],
    )
    .unwrap();
    for r in local_rules() {
        let plan = plan(&via, Rules::both(r.clone()), RadialLaw::Phi, RATE);
        assert_eq!(plan.header(0).degenerate, 1);
        check_via_points_hit(&via, &Rules::both(r.clone()), RadialLaw::Phi);
        check_continuity(&via, &Rules::both(r.clone()), RadialLaw::Phi, false);
        let sum = eval::summary(&plan, 0, &arm, 500);
        assert_eq!(sum.degenerate_segments, 1);
        assert!(sum.status == eval::Status::Ok);
    }
}

#[test]
fn summary_integrals_match_hand_quadrature() {
    // Constant rate, phi constant (R constant), l constant: the tip runs on a circle of radius
    // l sin(phi) at speed l sin(phi) omega. Path length = l sin(phi) * span.
    let via = ViaPoints::from_degrees(&[0.0, 120.0, 240.0], &[30.0, 30.0, 30.0], &[1.0, 1.0, 1.0])
        .unwrap();
    let arm = Arm::default();
    let plan = plan(
        &via,
        Rules::default(),
        RadialLaw::Theta,
        TimeLaw::ConstantRate { omega: 2.0 },
    );
    let sum = eval::summary(&plan, 0, &arm, 101);
    let span = 240f64.to_radians();
    assert_close(sum.duration, span / 2.0, 1e-15, "T");
    assert_close(sum.path_length, 0.5 * span, 1e-12, "path");
    assert_close(sum.peak_speed, 0.5 * 2.0, 1e-12, "speed");
    assert_close(
        sum.peak_accel,
        0.5 * 4.0,
        1e-12,
        "centripetal a = r omega^2",
    );
    assert_close(sum.peak_jerk, 0.5 * 8.0, 1e-12, "jerk = r omega^3");
    // theta_dd = 0 and phi, l fixed: Q1 = 0; Q3 = -(Jl/2) s^2 omega^2 + g m3 c, constant.
    let d3 = 1.0 - 0.325;
    let (s, c) = (0.5f64, 30f64.to_radians().cos());
    let q3 = -(0.9 * d3) * s * s * 4.0 + 9.81 * 0.9 * c;
    assert_close(sum.peak_force[2], q3.abs(), 1e-12, "Q3");
    assert_close(sum.rms_force[2], q3.abs(), 1e-12, "rms Q3 of a constant");
    assert!(
        sum.energy.abs() < 1e-12 && sum.peak_power < 1e-12,
        "no work: {sum:?}"
    );
}

#[test]
fn every_bad_input_class_has_its_own_error() {
    let ok_phi = vec![0.5, 0.6];
    let ok_l = vec![1.0, 1.1];
    let e = |r: gnomon::Result<ViaPoints>| r.unwrap_err();
    assert!(matches!(
        e(ViaPoints::new(vec![0.0], vec![0.5], vec![1.0])),
        GnomonError::Input(InputError::TooFewViaPoints { count: 1, .. })
    ));
    assert!(matches!(
        e(ViaPoints::new(vec![0.0, 1.0], vec![0.5], ok_l.clone())),
        GnomonError::Input(InputError::LengthMismatch { .. })
    ));
    assert!(matches!(
        e(ViaPoints::new(
            vec![0.0, f64::NAN],
            ok_phi.clone(),
            ok_l.clone()
        )),
        GnomonError::Input(InputError::NonFinite {
            index: 1,
            field: "theta",
            ..
        })
    ));
    assert!(matches!(
        e(ViaPoints::new(
            vec![0.0, 1.0],
            vec![0.5, f64::INFINITY],
            ok_l.clone()
        )),
        GnomonError::Input(InputError::NonFinite {
            index: 1,
            field: "phi",
            ..
        })
    ));
    assert!(matches!(
        e(ViaPoints::new(vec![1.0, 1.0], ok_phi.clone(), ok_l.clone())),
        GnomonError::Input(InputError::ThetaNotIncreasing {
            index: 1,
            previous: 1.0,
            value: 1.0,
            ..
        })
    ));
    assert!(matches!(
        e(ViaPoints::new(vec![0.0, 1.0], vec![0.5, 1.6], ok_l.clone())),
        GnomonError::Input(InputError::PhiOutOfRange {
            index: 1,
            value: 1.6,
            ..
        })
    ));
    assert!(matches!(
        e(ViaPoints::new(
            vec![0.0, 1.0],
            vec![-0.1, 0.5],
            ok_l.clone()
        )),
        GnomonError::Input(InputError::PhiOutOfRange { index: 0, .. })
    ));
    assert!(matches!(
        e(ViaPoints::new(
            vec![0.0, 1.0],
            ok_phi.clone(),
            vec![1.0, 0.0]
        )),
        GnomonError::Input(InputError::LengthNotPositive { index: 1, .. })
    ));
    let via = ViaPoints::new(
        vec![0.0, 1.0, 2.0],
        vec![0.5, 0.6, 0.4],
        vec![1.0, 1.1, 0.9],
    )
    .unwrap();
    let push = |rules: Rules, law, time| Plan::single(&via, &rules, law, time).unwrap_err();
    assert!(matches!(
        push(Rules::both(TangentRule::Periodic), RadialLaw::Theta, RATE),
        GnomonError::Input(InputError::PeriodicOnOpenSet { .. })
    ));
    assert!(matches!(
        push(
            Rules {
                polar: TangentRule::Pchip,
                radial: TangentRule::Natural
            },
            RadialLaw::Phi,
            RATE
        ),
        GnomonError::Input(InputError::C2RuleUnderRadialPhi {
            rule: "natural",
            ..
        })
    ));
    assert!(matches!(
        push(
            Rules::default(),
            RadialLaw::Phi,
            TimeLaw::ConstantRate { omega: 0.0 }
        ),
        GnomonError::Input(InputError::BadOmega { .. })
    ));
    assert!(matches!(
        push(
            Rules::default(),
            RadialLaw::Phi,
            TimeLaw::RestToRest { duration: -1.0 }
        ),
        GnomonError::Input(InputError::BadDuration { .. })
    ));
    let plan = Plan::single(&via, &Rules::default(), RadialLaw::Phi, RATE).unwrap();
    assert!(matches!(
        eval::samples(&plan, 0, &Arm::default(), 1),
        Err(GnomonError::Input(InputError::TooFewSamples { value: 1 }))
    ));
    let mut arm = Arm::default();
    arm.guide.izz = 1.0;
    assert!(matches!(
        arm.validate(),
        Err(GnomonError::Input(InputError::InertiaTriangle {
            body: "guide",
            ..
        }))
    ));
    let mut arm = Arm::default();
    arm.slider.mass = -1.0;
    assert!(matches!(
        arm.validate(),
        Err(GnomonError::Input(InputError::NegativeMass {
            body: "slider",
            ..
        }))
    ));
    let arm = Arm {
        l2: 0.0,
        ..Arm::default()
    };
    assert!(matches!(
        arm.validate(),
        Err(GnomonError::Input(InputError::BadArmParameter {
            name: "l2",
            ..
        }))
    ));
    assert!(Arm::default().validate().is_ok());
    // The message names the set, the via-point and the value.
    let msg = GnomonError::Input(InputError::PhiOutOfRange {
        set: 0,
        index: 3,
        value: 1.7,
        unit: gnomon::error::AngleUnit::Rad,
    })
    .in_set(12)
    .to_string();
    assert!(
        msg.contains("set 12") && msg.contains("via-point 3") && msg.contains("1.7"),
        "{msg}"
    );
}

#[test]
fn invalid_sets_keep_their_place_in_a_batch() {
    let arm = Arm::default();
    let mut plan = Plan::new();
    plan.try_push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, RATE)
        .unwrap();
    plan.push_invalid(ViaPoints::new(vec![0.0], vec![0.1], vec![1.0]).unwrap_err());
    plan.try_push(
        &ViaPoints::paper(),
        &Rules::both(TangentRule::Periodic),
        RadialLaw::Phi,
        RATE,
    )
    .unwrap_err();
    plan.try_push(&paper_like_open(), &Rules::default(), RadialLaw::Phi, RATE)
        .unwrap();
    let sums = eval::summaries(&plan, &arm, 200).unwrap();
    let labels: Vec<&str> = sums.iter().map(|s| s.status.label()).collect();
    assert_eq!(
        labels,
        ["ok", "too-few-via-points", "c2-rule-under-radial-phi", "ok"]
    );
    assert!(plan.status(2).unwrap().to_string().contains("set 2"));
    let mut rows = vec![Sample::default(); 4 * 50];
    let res = eval::batch_samples_into(&plan, &arm, 50, &mut rows).unwrap();
    assert!(res.is_ok(0) && !res.is_ok(1) && !res.is_ok(2) && res.is_ok(3));
    // Set 3 starts at its first via-point (theta 0, phi 30 deg, l 0.9); set 1's rows stay zero.
    assert_close(
        rows[3 * 50].q[1],
        30f64.to_radians(),
        1e-15,
        "set 3 row 0 phi",
    );
    assert_close(rows[3 * 50].q[2], 0.9, 1e-15, "set 3 row 0 l");
    assert!(rows[50..100].iter().all(|r| *r == Sample::default()));
}

/// The path-coordinate kernel of a constant-rate set (derivatives in the segment coordinate,
/// the tip in the frame that turns with theta) against the general jet path (time jets,
/// Cartesian components): the dense rows column by column to `PATHS_AGREE` of the largest value of
/// its triple (each of q, q_d, q_dd, p, v, a, jerk and Q as a whole: a component can be 0 to
/// rounding where the others are not, e.g. near the axis), the summary field by field to
/// `PATHS_AGREE` of each figure's size (at least that much absolute), flags and counts exactly.
/// How closely the two kernels agree: both are f64, by different formulas (the turning frame
/// against Cartesian jets, atan2 of a difference against a difference of atans); on random sets
/// with tip accelerations of thousands of m/s^2 they part at about 1.1e-11 (found with
/// `PROPTEST_CASES=50000`), so 1e-10.
const PATHS_AGREE: f64 = 1e-10;

fn assert_summary_paths_agree(plan: &Plan, set: usize, arm: &Arm, samples: usize) {
    let mut dense = vec![Sample::default(); samples];
    eval::jet_samples_into(plan, set, arm, &mut dense).unwrap();
    let fast = eval::samples(plan, set, arm, samples).unwrap();
    let flat = |rows: &[Sample]| -> Vec<f64> { bytemuck::cast_slice(rows).to_vec() };
    let (want, got) = (flat(&dense), flat(&fast));
    use gnomon::contract::dense::{COUNT as width, Q};
    let column = |v: &[f64], c: usize| v.iter().skip(c).step_by(width).copied().collect::<Vec<_>>();
    for c in 0..width {
        let (w, g) = (column(&want, c), column(&got, c));
        // Each triple (q, q_d, q_dd, the tip's p, v, a, jerk, Q) scaled by the whole triple.
        let group = if c >= Q {
            let first = Q + (c - Q) / 3 * 3;
            (first..first + 3).collect()
        } else {
            vec![c]
        };
        let scale = group
            .iter()
            .map(|&i| max_abs(column(&want, i)))
            .fold(1e-3, f64::max);
        for (k, (a, b)) in w.iter().zip(&g).enumerate() {
            assert!(
                (a - b).abs() <= PATHS_AGREE * scale,
                "column {c} sample {k} of {samples}: jets {a}, path coordinates {b}"
            );
        }
    }
    let from_dense = eval::Summary::from_samples(plan, set, arm, &dense);
    let direct = eval::summary(plan, set, arm, samples);
    // The kind, not the message: an invalid set's message quotes figures each path rounds its
    // own way (an out-of-range l to 17 digits).
    assert_eq!(direct.status.label(), from_dense.status.label());
    // The dense check above holds Q and q_d to PATHS_AGREE of their triples' largest values, so
    // the power Q . q_d is held to what that allows: 3 terms, each off by that of |Q| |q_d| twice.
    let largest = |f: fn(&Sample) -> [f64; 3]| max_abs(dense.iter().flat_map(f));
    let power_terms = 6.0 * largest(|r| r.force) * largest(|r| r.qd);
    let duration = dense.last().map_or(0.0, |r| r.t);
    for ((name, a), (_, b)) in direct.fields().iter().zip(from_dense.fields().iter()) {
        match (a, b) {
            (eval::Value::Real(x), eval::Value::Real(y)) => {
                // At least PATHS_AGREE absolute (J, W, N, m): a figure that is 0 to rounding (the
                // peak power of two samples at rest) is the rounding of terms of order 1.
                // Each figure to PATHS_AGREE of the columns it is made of, as the dense check holds
                // them.
                let size = match *name {
                    "peak_power" => power_terms,
                    "energy" => power_terms * duration,
                    "path_length" => largest(|r| r.v) * duration,
                    "peak_speed" => largest(|r| r.v),
                    "peak_accel" => largest(|r| r.a),
                    "peak_jerk" => largest(|r| r.j),
                    n if n.starts_with("peak_q") || n.starts_with("rms_q") => largest(|r| r.force),
                    n if n.ends_with("_dd") => largest(|r| r.qdd),
                    n if n.ends_with("_d") => largest(|r| r.qd),
                    // mean(e^2) moves by 2 e de.
                    n if n.ends_with("_excess") => {
                        2.0 * largest(|r| r.q) * x.abs().max(y.abs()).sqrt()
                    }
                    _ => 0.0,
                };
                let tol = PATHS_AGREE * x.abs().max(y.abs()).max(size).max(1.0);
                assert!(
                    (x - y).abs() <= tol || (x.is_nan() && y.is_nan()),
                    "{name} ({samples} samples): summary {x}, dense {y}"
                );
            }
            _ => assert_eq!(a, b, "{name}"),
        }
    }
}

#[test]
fn path_coordinate_kernel_agrees_with_the_jets() {
    let arm = Arm::default();
    for law in [RadialLaw::Phi, RadialLaw::Theta] {
        let plan = plan(&ViaPoints::paper(), Rules::default(), law, RATE);
        // Every tail length (samples % 4) and a set shorter than one group of four.
        for samples in [2, 3, 5, 6, 7, 777, 1000] {
            assert_summary_paths_agree(&plan, 0, &arm, samples);
        }
    }
    // With limits, the verdict fields too.
    let limited = Arm {
        limits: gnomon::limits::Limits::paper_example(),
        ..Arm::default()
    };
    let plan = plan(&ViaPoints::paper(), Rules::default(), RadialLaw::Phi, RATE);
    assert_summary_paths_agree(&plan, 0, &limited, 501);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn path_coordinate_kernel_agrees_with_the_jets_on_random_sets(
        via in open_set(12),
        closed in closed_set(10),
        rule in 0usize..4,
        theta_law in any::<bool>(),
        samples in 2usize..400,
        omega in 0.2f64..5.0,
    ) {
        let r = local_rules()[rule].clone();
        let law = if theta_law { RadialLaw::Theta } else { RadialLaw::Phi };
        let time = TimeLaw::ConstantRate { omega };
        let arm = Arm::default();
        for set in [&via, &closed] {
            let p = plan(set, Rules::both(r.clone()), law, time);
            assert_summary_paths_agree(&p, 0, &arm, samples);
        }
    }

    #[test]
    fn random_open_sets_hit_via_points_and_stay_finite(via in open_set(12), rule in 0usize..4, theta_law in any::<bool>()) {
        let r = local_rules()[rule].clone();
        let law = if theta_law { RadialLaw::Theta } else { RadialLaw::Phi };
        check_via_points_hit(&via, &Rules::both(r.clone()), law);
        let plan = plan(&via, Rules::both(r), law, RATE);
        // `samples` refuses any non-finite row, so Ok is the finiteness check; the ends must
        // also be the first and last via-points.
        let rows = eval::samples(&plan, 0, &Arm::default(), 300);
        prop_assert!(rows.is_ok(), "{:?}", rows.err());
        let rows = rows.unwrap();
        let n = via.len() - 1;
        prop_assert!((rows[0].q[2] - via.l()[0]).abs() < 1e-9 && (rows[299].q[2] - via.l()[n]).abs() < 1e-9);
        prop_assert!((rows[299].q[1] - via.phi()[n]).abs() < 1e-9);
        let s = eval::summary(&plan, 0, &Arm::default(), 300);
        // Two nearly equal phi make l(phi) a steep cubic over a tiny phi step (docs/model.md
        // §4): l can run away by orders of magnitude between such via-points, and then the
        // figures leave the f32 range and the set is refused by both backends, as documented.
        let l_peak = rows.iter().map(|r| r.q[2].abs()).fold(0.0, f64::max);
        let runaway = l_peak > 1e3 * via.plane_distance();
        prop_assert!(
            s.status == eval::Status::Ok || (runaway && s.status.label() == "out-of-f32-range"),
            "{:?} (l up to {})", s.status, l_peak
        );
    }

    #[test]
    fn random_closed_sets_are_c1_at_the_seam(via in closed_set(10), rule in 0usize..4) {
        prop_assert!(via.is_closed());
        let arm = Arm::default();
        let plan = plan(&via, Rules::both(local_rules()[rule].clone()), RadialLaw::Phi, RATE);
        let (a, b) = (at(&plan, 0, &arm, 0.0), at(&plan, 0, &arm, plan.header(0).duration));
        // The two ends are evaluated on different segments (u = 0 of the first, u = 1 of the
        // last), so their rounding is relative to the rates' size along the set, which a steep
        // l(phi) (phi from 45 deg to 3 deg between knots) makes well above 1.
        let rows = eval::samples(&plan, 0, &arm, 2000).unwrap();
        for k in 0..3 {
            let scale = rows.iter().map(|r| r.qd[k].abs()).fold(1.0, f64::max);
            let tol = 1e-9 * scale;
            prop_assert!((a.qd[k] - b.qd[k]).abs() < tol, "qd{} {} vs {} (scale {})", k, a.qd[k], b.qd[k], scale);
        }
    }

    #[test]
    fn random_spline_sets_never_produce_nan(via in open_set(10), rule in 0usize..3) {
        let plan = plan(&via, Rules::both(c2_rules()[rule].clone()), RadialLaw::Theta, TimeLaw::RestToRest { duration: 2.0 });
        // Ok means every row is finite (`samples` refuses a non-finite one); rest to rest
        // also starts and ends at rest.
        let rows = eval::samples(&plan, 0, &Arm::default(), 200);
        prop_assert!(rows.is_ok(), "{:?}", rows.err());
        let rows = rows.unwrap();
        prop_assert!(rows[0].qd.iter().chain(&rows[199].qd).all(|v| v.abs() < 1e-12));
    }
}

#[test]
fn misuse_of_the_evaluator_is_an_error_not_a_panic() {
    let arm = Arm::default();
    let mut plan = Plan::new();
    plan.push_invalid(ViaPoints::new(vec![0.0], vec![0.1], vec![1.0]).unwrap_err());
    plan.try_push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, RATE)
        .unwrap();
    assert!(matches!(
        eval::at(&plan, 0, &arm, 0.5),
        Err(GnomonError::Input(InputError::TooFewViaPoints { .. }))
    ));
    assert!(
        eval::at(&plan, 1, &arm, -1.0).is_ok(),
        "outside [0, T] extrapolates"
    );
    for n in [0, 1] {
        assert_eq!(
            eval::summary(&plan, 1, &arm, n).status.label(),
            "too-few-samples"
        );
        let rows = vec![Sample::default(); n];
        assert_eq!(
            eval::Summary::from_samples(&plan, 1, &arm, &rows)
                .status
                .label(),
            "too-few-samples"
        );
    }
    assert!(eval::summaries(&plan, &arm, 1).is_err());
    let mut rows = vec![Sample::default(); 7];
    assert!(matches!(
        eval::batch_samples_into(&plan, &arm, 4, &mut rows),
        Err(GnomonError::Input(InputError::BufferSize {
            expected: 8,
            got: 7
        }))
    ));
    // A set the plan does not have: an error naming it, from every dense and summary call.
    let ev = gnomon::Evaluator::cpu(arm);
    let no_such = |r: gnomon::Result<()>| {
        matches!(
            r,
            Err(GnomonError::Input(InputError::NoSuchSet {
                set: 5,
                sets: 2
            }))
        )
    };
    let mut rows = vec![Sample::default(); 4];
    assert!(no_such(
        ev.samples_into(&plan, &[5], 4, &mut rows).map(drop)
    ));
    assert!(no_such(ev.samples_for_each(
        &plan,
        &[1, 5],
        4,
        |_, _, _, _| {}
    )));
    assert!(no_such(ev.summaries_of(&plan, &[5], 4).map(drop)));
}

#[test]
fn plans_joined_from_pieces_equal_one_plan() {
    let arm = Arm::default();
    let g = gnomon::generate::Generator::new(4, 6, &arm);
    let sets: Vec<ViaPoints> = (0..30).map(|i| g.set(i).unwrap()).collect();
    let build = |range: std::ops::Range<usize>| {
        let mut p = Plan::new();
        for i in range {
            if i % 7 == 3 {
                p.push_invalid_as(
                    i,
                    GnomonError::Input(InputError::TooFewViaPoints { set: 0, count: 1 }),
                );
            } else {
                let set = p.push_as(i, &sets[i], &Rules::default(), RadialLaw::Phi, RATE);
                assert_eq!(p.result(set).unwrap(), set);
            }
        }
        p
    };
    let whole = build(0..30);
    let mut joined = build(0..11);
    joined.append(build(11..30));
    assert_eq!(whole.headers(), joined.headers());
    assert_eq!(whole.segments(), joined.segments());
    for i in 0..30 {
        assert_eq!(
            whole.status(i).map(ToString::to_string),
            joined.status(i).map(ToString::to_string)
        );
    }
    // Debug text: an invalid row's NaN figures compare equal there.
    assert_eq!(
        format!("{:?}", eval::summaries(&whole, &arm, 50).unwrap()),
        format!("{:?}", eval::summaries(&joined, &arm, 50).unwrap())
    );
}

#[test]
fn a_plan_built_in_parallel_or_on_one_thread_equals_one_built_set_by_set() {
    // build_parallel plans pieces on all cores and joins them, and on a one-thread pool
    // builds the tables in place: both must be what pushing the sets in order gives.
    let arm = Arm::default();
    let g = gnomon::generate::Generator::new(5, 7, &arm);
    let sets: Vec<ViaPoints> = (0..300).map(|i| g.set(i).unwrap()).collect();
    let push = |p: &mut Plan, i: usize| {
        if i % 11 == 4 {
            p.push_invalid_as(
                i,
                GnomonError::Input(InputError::TooFewViaPoints { set: 0, count: 1 }),
            );
        } else {
            p.push_as(i, &sets[i], &Rules::default(), RadialLaw::Phi, RATE);
        }
    };
    let mut one_by_one = Plan::with_arm(&arm);
    (0..sets.len()).for_each(|i| push(&mut one_by_one, i));
    let parallel = Plan::build_parallel(&arm, sets.len(), push);
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| Plan::build_parallel(&arm, sets.len(), push));
    for plan in [&parallel, &one_thread] {
        assert_eq!(plan.headers(), one_by_one.headers());
        assert_eq!(plan.segments(), one_by_one.segments());
        assert_eq!(plan.len(), 300);
        for i in 0..300 {
            assert_eq!(plan.label(i), i);
            assert_eq!(
                plan.status(i).map(ToString::to_string),
                one_by_one.status(i).map(ToString::to_string)
            );
        }
    }
}

#[test]
fn trajectory_view_gives_duration_knots_and_state() {
    let arm = Arm::default();
    let via = ViaPoints::paper();
    let mut plan = Plan::new();
    plan.push_invalid(ViaPoints::new(vec![0.0], vec![0.1], vec![1.0]).unwrap_err());
    let omega = 0.5;
    let set = plan.push(
        &via,
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::ConstantRate { omega },
    );
    let rest = plan.push(
        &via,
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::RestToRest { duration: 4.0 },
    );
    let tr = plan.trajectory(set).unwrap();
    // Constant rate: T = span / omega and the knots at (theta_i - theta_0) / omega, by hand.
    let theta = via.theta();
    let span = theta[theta.len() - 1] - theta[0];
    assert_close(tr.duration().unwrap(), span / omega, 1e-12, "duration");
    let knots = tr.knots().unwrap();
    assert_eq!(knots.len(), theta.len());
    for (k, th) in knots.iter().zip(theta) {
        assert_close(*k, (th - theta[0]) / omega, 1e-9, "knot time");
    }
    assert_eq!(tr.theta_knots().unwrap(), theta.to_vec());
    // Rest to rest: at each knot time the arm is at its via-point.
    let tr = plan.trajectory(rest).unwrap();
    for ((k, th), (p, l)) in tr
        .knots()
        .unwrap()
        .iter()
        .zip(theta)
        .zip(via.phi().iter().zip(via.l()))
    {
        let s = tr.at(&arm, *k).unwrap();
        assert_close(s.q[0], *th, 1e-9, "theta at knot");
        assert_close(s.q[1], *p, 1e-9, "phi at knot");
        assert_close(s.q[2], *l, 1e-9, "l at knot");
    }
    // Samples and summary on the evaluator equal the reference's.
    let ev = gnomon::Evaluator::cpu(arm);
    let rows = tr.samples(&ev, 50).unwrap();
    assert_eq!(rows, eval::samples(&plan, rest, &arm, 50).unwrap());
    assert_eq!(
        tr.summary(&ev, 50).unwrap(),
        eval::summary(&plan, rest, &arm, 50)
    );
    // An invalid set has its status; a set past the end is an error, not a panic.
    let bad = plan.trajectory(0).unwrap();
    assert!(bad.status().is_some() && bad.duration().is_err() && bad.knots().is_err());
    assert!(matches!(
        plan.trajectory(3),
        Err(GnomonError::Input(InputError::NoSuchSet {
            set: 3,
            sets: 3
        }))
    ));
}

#[test]
fn windows_of_a_set_join_bit_for_bit() {
    // Windows starting at multiples of 4 (seeds of the theta rotation at 32-sample points and
    // segment starts, and windows that start between them) give the rows of the whole set.
    let arm = Arm::default();
    for time in [RATE, TimeLaw::RestToRest { duration: 5.0 }] {
        let plan = plan(&ViaPoints::paper(), Rules::default(), RadialLaw::Phi, time);
        let samples = 1001;
        let whole = eval::samples(&plan, 0, &arm, samples).unwrap();
        let mut joined = Vec::new();
        let mut first = 0;
        for len in [36, 4, 100, 12, 260, 8].iter().cycle() {
            let n = (*len).min(samples - first);
            let mut rows = vec![Sample::default(); n];
            eval::samples_window_into(&plan, 0, &arm, samples, first, &mut rows).unwrap();
            joined.extend(rows);
            first += n;
            if first == samples {
                break;
            }
            // Only the last window may end off a multiple of 4.
            assert_eq!(first % 4, 0);
        }
        assert!(
            joined == whole,
            "{time:?}: windows differ from the whole set"
        );
    }
}

#[test]
fn constant_rate_segment_starts_are_the_bisections() {
    // The estimate-and-walk for constant rate finds what bisection finds, for every sample
    // count (knots landing on, just before and just after samples).
    let mut plan = plan(&ViaPoints::paper(), Rules::default(), RadialLaw::Phi, RATE);
    let open = open_example();
    plan.try_push(&open, &Rules::default(), RadialLaw::Phi, RATE)
        .unwrap();
    for set in 0..plan.len() {
        let timing = plan.timing(set);
        for samples in (2..300).chain([997, 1000, 1001, 4096]) {
            let mut starts = Vec::new();
            eval::segment_starts(&plan, set, samples, &mut starts);
            for (seg, &got) in plan.segments_of(set).iter().zip(&starts).skip(1) {
                let want = eval::first_sample(samples, |k| {
                    timing.sample_offset(k, samples).v >= seg.theta_start
                });
                assert_eq!(got, want, "set {set}, {samples} samples");
            }
        }
    }
}

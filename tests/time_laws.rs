//! The via-times and time-optimal laws (docs/model.md §12) and the limits verdict (§11),
//! checked from first principles: hand-worked profiles, scaling laws, grid convergence, a
//! brute-force constant-rate search that must not beat the optimum, SciPy's PCHIP.

mod common;

use common::open_example;
use gnomon::error::InputError;
use gnomon::eval::{self, Sample, Status};
use gnomon::limits::Limits;
use gnomon::time::TimeOptimal;
use gnomon::topp::{self, Profile};
use gnomon::{Arm, GnomonError, Plan, RadialLaw, Rules, TimeLaw, ViaPoints};

fn arm_with(limits: Limits) -> Arm {
    Arm {
        limits,
        ..Arm::default()
    }
}

/// The classic grid-only TOPP-RA (`certify: false`), the one toppra computes.
fn optimal(grid: usize, start: f64, end: f64) -> TimeLaw {
    TimeLaw::TimeOptimal(TimeOptimal {
        grid,
        start_rate: start,
        end_rate: end,
        certify: false,
    })
}

/// The default time-optimal law: the limits kept along the whole motion.
fn certified(grid: usize, start: f64, end: f64) -> TimeLaw {
    TimeLaw::TimeOptimal(TimeOptimal {
        grid,
        start_rate: start,
        end_rate: end,
        certify: true,
    })
}

/// Plans `via` under `law` for `arm`, and the TOPP profile of the time-optimal law.
fn plan(via: &ViaPoints, radial: RadialLaw, arm: &Arm, law: TimeLaw) -> (Plan, Option<Profile>) {
    let mut plan = Plan::with_arm(arm);
    plan.try_push(via, &Rules::default(), radial, law).unwrap();
    let profile = match law {
        TimeLaw::TimeOptimal(o) => {
            Some(topp::profile(plan.header(0), plan.segments_of(0), arm, &o).unwrap())
        }
        _ => None,
    };
    (plan, profile)
}

/// The nine limited quantities of a sample, in `LIMIT_NAMES` order.
fn limited(s: &Sample) -> [f64; 9] {
    let (v, a, f) = (s.qd, s.qdd, s.force);
    [v[0], v[1], v[2], a[0], a[1], a[2], f[0], f[1], f[2]].map(f64::abs)
}

/// The worst `|value| / limit` of a sample.
fn ratio(s: &Sample, limits: &Limits) -> f64 {
    limits
        .all()
        .iter()
        .zip(limited(s))
        .filter_map(|(l, v)| l.map(|l| v / l))
        .fold(0.0, f64::max)
}

#[test]
fn every_limit_holds_at_both_ends_of_every_interval_to_1e_9() {
    for (name, via) in [("paper", ViaPoints::paper()), ("open", open_example())] {
        let arm = arm_with(Limits::paper_example());
        let (plan, profile) = plan(&via, RadialLaw::Phi, &arm, optimal(1000, 0.0, 0.0));
        let p = profile.unwrap();
        let mut worst: f64 = 0.0;
        let mut binds = std::collections::BTreeSet::new();
        for k in 0..p.grid.len() - 1 {
            // The evaluator's own samples at the interval's two ends, on its piece: the
            // right limit at t_k, the left limit at t_{k+1}.
            let start = eval::at(&plan, 0, &arm, p.t[k]).unwrap();
            let end = eval::at_left(&plan, 0, &arm, p.t[k + 1]).unwrap();
            for s in [start, end] {
                worst = worst.max(ratio(&s, &arm.limits));
                for (i, (l, v)) in arm.limits.all().iter().zip(limited(&s)).enumerate() {
                    if v >= l.unwrap() * (1.0 - 1e-9) {
                        binds.insert(gnomon::limits::LIMIT_NAMES[i]);
                    }
                }
            }
            // theta(t_{k+1}) on piece k is the next grid point.
            let theta = end.q[0] - plan.header(0).theta0;
            assert!((theta - p.grid[k + 1]).abs() <= 1e-12, "{name}: k {k}");
        }
        eprintln!("{name}: worst ratio at the grid {worst}, binding {binds:?}");
        assert!(worst <= 1.0 + 1e-9, "{name}: {worst}");
        // The paper's default limits are chosen so that different limits bind.
        assert!(binds.len() >= 2, "{name}: {binds:?}");
        assert!(binds.contains("theta_d"), "{name}: {binds:?}");
    }
}

#[test]
fn between_grid_points_the_limits_are_exceeded_by_second_order_only() {
    let arm = arm_with(Limits::paper_example());
    let excess = |grid: usize| {
        let (plan, _) = plan(
            &ViaPoints::paper(),
            RadialLaw::Phi,
            &arm,
            optimal(grid, 0.0, 0.0),
        );
        let s = eval::summary(&plan, 0, &arm, 40_000);
        assert_eq!(s.status, Status::Ok);
        (s.limit_ratio - 1.0).max(0.0)
    };
    let (e250, e1000, e4000) = (excess(250), excess(1000), excess(4000));
    eprintln!(
        "limit_ratio - 1 on 40,000 samples: grid 250 {e250:e}, 1000 {e1000:e}, 4000 {e4000:e}"
    );
    assert!(e1000 < 0.01, "{e1000}");
    // Second order: a 4x finer grid cuts the excess by about 16 (at least 6 here).
    assert!(
        e1000 * 6.0 < e250 && e4000 * 6.0 < e1000,
        "{e250} {e1000} {e4000}"
    );
}

#[test]
fn a_lone_velocity_limit_gives_the_constant_rate_at_that_limit() {
    let v = 0.8;
    let arm = arm_with(Limits {
        velocity: [Some(v), None, None],
        ..Limits::none()
    });
    let via = ViaPoints::paper();
    let span = via.theta()[7] - via.theta()[0];
    let (plan, _) = plan(&via, RadialLaw::Phi, &arm, optimal(1000, v, v));
    let s = eval::summary(&plan, 0, &arm, 1000);
    assert!(
        (s.duration - span / v).abs() <= 1e-12 * s.duration,
        "{}",
        s.duration
    );
    for r in eval::samples(&plan, 0, &arm, 500).unwrap() {
        assert!(
            (r.qd[0] - v).abs() <= 1e-12 && r.qdd[0].abs() <= 1e-9,
            "{r:?}"
        );
    }
    assert_eq!(
        (s.limit_ratio, s.binding, s.within_limits),
        (1.0, "theta_d", true)
    );
}

#[test]
fn rest_to_rest_with_theta_limits_is_the_trapezoid_worked_by_hand() {
    // |theta_d| <= v, |theta_dd| <= a, from rest to rest over span S >= v^2 / a: accelerate
    // at a to v (time v / a, angle v^2 / 2a), cruise, brake symmetrically: T = S / v + v / a.
    let (v, a) = (1.2, 0.9);
    let arm = arm_with(Limits {
        velocity: [Some(v), None, None],
        acceleration: [Some(a), None, None],
        ..Limits::none()
    });
    let via = open_example();
    let span = via.theta()[7] - via.theta()[0];
    let want = span / v + v / a;
    for grid in [1000, 4000] {
        let (plan, p) = plan(&via, RadialLaw::Phi, &arm, optimal(grid, 0.0, 0.0));
        let t = plan.header(0).duration;
        // The ramps end between grid points: the discrete optimum is slower by less than
        // the time of two grid steps at cruise.
        let step = span / grid as f64;
        assert!(
            t >= want - 1e-9 && t - want <= 2.0 * step / v,
            "grid {grid}: {t} vs {want}"
        );
        let p = p.unwrap();
        // On the ramps x = 2 a s exactly (u = a), at cruise x = v^2.
        let k = grid / 20;
        assert!(
            (p.x[k] - 2.0 * a * p.grid[k]).abs() <= 1e-12,
            "{} {}",
            p.x[k],
            p.grid[k]
        );
        let mid = p.grid.len() / 2;
        assert!((p.x[mid] - v * v).abs() <= 1e-12 && p.u[mid].abs() <= 1e-9);
    }
}

#[test]
fn scaling_a_limit_scales_the_time_as_it_should() {
    let via = open_example();
    let zero_g = |limits: Limits| Arm {
        gravity: 0.0,
        ..arm_with(limits)
    };
    let duration =
        |arm: &Arm, law: TimeLaw| plan(&via, RadialLaw::Phi, arm, law).0.header(0).duration;
    let far = Some(1e6); // a theta rate limit that never binds
    let k = 2.7;
    // Forces only, no gravity: Q = a u + b x scales with x, so T scales as 1 / sqrt(k).
    let force = |f: f64| Limits {
        velocity: [far, None, None],
        force: [Some(0.5 * f), Some(1.0 * f), Some(2.0 * f)],
        ..Limits::none()
    };
    let law = optimal(500, 0.0, 0.0);
    let (t1, tk) = (
        duration(&zero_g(force(1.0)), law),
        duration(&zero_g(force(k)), law),
    );
    assert!((tk * k.sqrt() / t1 - 1.0).abs() <= 1e-9, "{t1} {tk}");
    // Accelerations only: the same, 1 / sqrt(k).
    let accel = |f: f64| Limits {
        velocity: [far, None, None],
        acceleration: [Some(f), Some(2.0 * f), Some(0.5 * f)],
        ..Limits::none()
    };
    let (t1, tk) = (
        duration(&zero_g(accel(1.0)), law),
        duration(&zero_g(accel(k)), law),
    );
    assert!((tk * k.sqrt() / t1 - 1.0).abs() <= 1e-9, "{t1} {tk}");
    // Velocities only (rest to rest; u is free, so x jumps to the velocity bound): 1 / k.
    let vel = |f: f64| Limits {
        velocity: [Some(f), Some(0.6 * f), Some(0.3 * f)],
        ..Limits::none()
    };
    let (t1, tk) = (
        duration(&zero_g(vel(1.0)), law),
        duration(&zero_g(vel(k)), law),
    );
    assert!((tk * k / t1 - 1.0).abs() <= 1e-9, "{t1} {tk}");
}

#[test]
fn the_duration_converges_as_the_grid_is_refined() {
    let arm = arm_with(Limits::paper_example());
    let t = |grid| {
        plan(
            &ViaPoints::paper(),
            RadialLaw::Phi,
            &arm,
            optimal(grid, 0.0, 0.0),
        )
        .0
        .header(0)
        .duration
    };
    let (t250, t1000, t4000) = (t(250), t(1000), t(4000));
    eprintln!("durations: grid 250 {t250}, 1000 {t1000}, 4000 {t4000}");
    let (d1, d2) = ((t250 - t1000).abs(), (t1000 - t4000).abs());
    assert!(d2 < 0.5 * d1 && d2 < 2e-3 * t4000, "{d1} {d2}");
}

/// Whether the constant rate `omega` keeps every limit at the grid points of `p` (at both
/// sides of every knot), evaluated by a constant-rate plan of the same path.
fn constant_rate_keeps_limits(via: &ViaPoints, arm: &Arm, p: &Profile, omega: f64) -> bool {
    let (plan, _) = plan(via, RadialLaw::Phi, arm, TimeLaw::ConstantRate { omega });
    p.grid.iter().all(|&s| {
        let t = s / omega;
        let right = eval::at(&plan, 0, arm, t).unwrap();
        let left = eval::at_left(&plan, 0, arm, t).unwrap();
        ratio(&right, &arm.limits) <= 1.0 && ratio(&left, &arm.limits) <= 1.0
    })
}

#[test]
fn no_constant_rate_that_keeps_the_limits_is_faster() {
    let arm = arm_with(Limits::paper_example());
    let via = ViaPoints::paper();
    let span = via.theta()[7] - via.theta()[0];
    let (_, p) = plan(&via, RadialLaw::Phi, &arm, optimal(1000, 0.0, 0.0));
    let p = p.unwrap();
    // Bisection for the fastest constant rate that keeps the limits at the grid points.
    let (mut lo, mut hi) = (1e-3, 10.0);
    assert!(constant_rate_keeps_limits(&via, &arm, &p, lo));
    assert!(!constant_rate_keeps_limits(&via, &arm, &p, hi));
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if constant_rate_keeps_limits(&via, &arm, &p, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // That constant rate is a candidate of the problem started and ended at it; the optimum
    // of that problem is at least as fast.
    let (fast, _) = plan(&via, RadialLaw::Phi, &arm, optimal(1000, lo, lo));
    let t_opt = fast.header(0).duration;
    eprintln!(
        "best constant rate {lo} rad/s: {} s; time-optimal at that rate {t_opt} s",
        span / lo
    );
    assert!(
        t_opt <= span / lo * (1.0 + 1e-9),
        "{t_opt} vs {}",
        span / lo
    );
    // And from rest it still beats the constant rate by a margin on this loop.
    assert!(
        plan(&via, RadialLaw::Phi, &arm, optimal(1000, 0.0, 0.0))
            .0
            .header(0)
            .duration
            < span / lo
    );
}

#[test]
fn a_force_limit_below_the_gravity_torque_is_infeasible_where_the_torque_exceeds_it() {
    // phi constant: phi' = 0, so Q2 = -(K s c x + G s) with no u in it and |Q2| >= G s,
    // G = g (m2 l2 / 2 + m3 (l - l3 / 2)): every timing breaks a limit Q2max < G(l) sin(phi)
    // wherever l > l* = (Q2max / (g sin phi) - m2 l2 / 2) / m3 + l3 / 2.
    let phi = 40f64.to_radians();
    let via = ViaPoints::new(
        vec![0.0, 1.0, 2.0, 3.0, 4.0],
        vec![phi; 5],
        vec![0.8, 0.9, 1.25, 0.9, 0.8],
    )
    .unwrap();
    let base = Arm::default();
    let (g, m2, m3, l2, l3) = (
        base.gravity,
        base.guide.mass,
        base.slider.mass,
        base.l2,
        base.l3,
    );
    let l_star = 1.2;
    let q2max = g * (m2 * l2 / 2.0 + m3 * (l_star - l3 / 2.0)) * phi.sin();
    let arm = arm_with(Limits {
        velocity: [Some(1.0), None, None],
        force: [None, Some(q2max), None],
        ..Limits::none()
    });
    // Where l falls back through l* after the peak (bisection on a constant-rate plan's l).
    let (cr, _) = plan(
        &via,
        RadialLaw::Theta,
        &arm,
        TimeLaw::ConstantRate { omega: 1.0 },
    );
    let l_at = |theta: f64| eval::at(&cr, 0, &arm, theta).unwrap().q[2];
    let (mut lo, mut hi) = (2.0, 3.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if l_at(mid) > l_star {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let grid = 400;
    let mut p = Plan::with_arm(&arm);
    let e = p
        .try_push(
            &via,
            &Rules::default(),
            RadialLaw::Theta,
            optimal(grid, 0.0, 0.0),
        )
        .unwrap_err();
    let GnomonError::Input(InputError::Infeasible {
        theta, at_start, ..
    }) = e
    else {
        panic!("{e:?}")
    };
    assert!(!at_start);
    // The last grid point where l > l*: at most one grid step before the crossing.
    let step = 4.0 / grid as f64;
    assert!(
        theta <= lo + 1e-12 && lo - theta <= step,
        "{theta} vs crossing {lo}"
    );
    let s = eval::summary(&p, 0, &arm, 100);
    assert_eq!(s.status.label(), "infeasible");
    // A start rate beyond the theta limit is refused at the start.
    let loose = arm_with(Limits {
        velocity: [Some(1.0), None, None],
        ..Limits::none()
    });
    let mut p = Plan::with_arm(&loose);
    let e = p
        .try_push(
            &via,
            &Rules::default(),
            RadialLaw::Theta,
            optimal(grid, 1.5, 0.0),
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            GnomonError::Input(InputError::Infeasible { at_start: true, .. })
        ),
        "{e}"
    );
}

#[test]
fn the_time_optimal_law_needs_an_arm_with_a_theta_rate_limit() {
    let law = optimal(100, 0.0, 0.0);
    let mut p = Plan::new();
    let e = p.try_push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, law);
    assert!(matches!(
        e,
        Err(GnomonError::Input(InputError::BadTimeOptimal { .. }))
    ));
    let mut p = Plan::with_arm(&Arm::default());
    let e = p.try_push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, law);
    assert!(e
        .unwrap_err()
        .to_string()
        .contains("velocity limit on theta"));
    for bad in [
        optimal(0, 0.0, 0.0),
        optimal(10, -1.0, 0.0),
        optimal(10, 0.0, f64::NAN),
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
}

fn scipy_via() -> ViaPoints {
    let theta0 = 0.3;
    let offsets = [0.0, 0.5, 2.5, 2.6, 4.0];
    ViaPoints::new(
        offsets.iter().map(|o| theta0 + o).collect(),
        vec![0.5, 0.7, 0.4, 0.6, 0.5],
        vec![1.0, 0.8, 1.1, 0.9, 1.0],
    )
    .unwrap()
}

#[test]
fn via_times_follow_scipy_pchip_through_the_times() {
    // scipy 1.x: PchipInterpolator([0, 1, 3, 3.5, 6], [0, 0.5, 2.5, 2.6, 4.0]); p(x), p(x, 1),
    // p(x, 2) at x = 0.5, 2.0, 3.2, 5.0.
    let want = [
        (
            0.5,
            0.2113095238095238,
            0.5059523809523809,
            0.3095238095238094,
        ),
        (
            2.0,
            1.5871848739495797,
            1.2657563025210083,
            -0.1743697478991595,
        ),
        (
            3.2,
            2.5435764705882353,
            0.16737254901960796,
            -0.24784313725490137,
        ),
        (
            5.0,
            3.2616000000000005,
            0.6178666666666666,
            0.2389333333333331,
        ),
    ];
    let via = scipy_via()
        .with_times(vec![0.0, 1.0, 3.0, 3.5, 6.0])
        .unwrap();
    let arm = Arm::default();
    let (plan, _) = plan(&via, RadialLaw::Phi, &arm, TimeLaw::ViaTimes);
    assert_eq!(plan.header(0).duration, 6.0);
    for (t, th, td, tdd) in want {
        let s = eval::at(&plan, 0, &arm, t).unwrap();
        assert!(
            (s.q[0] - 0.3 - th).abs() <= 1e-14,
            "{t}: {} vs {th}",
            s.q[0] - 0.3
        );
        assert!(
            (s.qd[0] - td).abs() <= 1e-13 && (s.qdd[0] - tdd).abs() <= 1e-12,
            "{t}"
        );
    }
    // Through the via-points at their times.
    for (i, &t) in [0.0, 1.0, 3.0, 3.5, 6.0].iter().enumerate() {
        let s = eval::at(&plan, 0, &arm, t).unwrap();
        assert!((s.q[0] - via.theta()[i]).abs() <= 1e-14);
    }
}

#[test]
fn via_times_proportional_to_theta_are_the_constant_rate() {
    let via = open_example();
    let omega = 0.7;
    let times: Vec<f64> = via
        .theta()
        .iter()
        .map(|t| (t - via.theta()[0]) / omega)
        .collect();
    let arm = Arm::default();
    let (a, _) = plan(
        &via.clone().with_times(times).unwrap(),
        RadialLaw::Phi,
        &arm,
        TimeLaw::ViaTimes,
    );
    let (b, _) = plan(&via, RadialLaw::Phi, &arm, TimeLaw::ConstantRate { omega });
    let (sa, sb) = (
        eval::samples(&a, 0, &arm, 777).unwrap(),
        eval::samples(&b, 0, &arm, 777).unwrap(),
    );
    for (x, y) in sa.iter().zip(&sb) {
        let fx: &[f64; 25] = bytemuck::cast_ref(x);
        let fy: &[f64; 25] = bytemuck::cast_ref(y);
        for (p, q) in fx.iter().zip(fy) {
            assert!((p - q).abs() <= 1e-9 * (1.0 + q.abs()), "{x:?}\n{y:?}");
        }
    }
}

#[test]
fn bad_or_missing_times_are_typed_errors() {
    let via = scipy_via();
    for (times, index, why) in [
        (vec![0.0, 1.0, 2.0], 0, "one time per via-point"),
        (vec![0.5, 1.0, 2.0, 3.0, 4.0], 0, "first time must be 0"),
        (vec![0.0, 1.0, 1.0, 3.0, 4.0], 2, "strictly increasing"),
        (vec![0.0, 1.0, f64::NAN, 3.0, 4.0], 2, "not finite"),
        // The steps of 1e-12 s and 1e-300 s: the time is to blame, not l.
        (vec![0.0, 1e-12, 2.0, 3.0, 4.0], 1, "too short a step"),
        (vec![0.0, 1e-300, 2.0, 3.0, 4.0], 1, "too short a step"),
    ] {
        let e = via.clone().with_times(times).unwrap_err();
        let GnomonError::Input(InputError::BadTimes { index: i, .. }) = &e else {
            panic!("{e:?}")
        };
        assert_eq!(*i, index);
        assert!(e.to_string().contains(why), "{e}");
    }
    let mut p = Plan::new();
    let e = p
        .try_push(&via, &Rules::default(), RadialLaw::Phi, TimeLaw::ViaTimes)
        .unwrap_err();
    assert!(e.to_string().contains("needs `times`"), "{e}");
    // Missing times show no made-up value.
    assert!(!e.to_string().contains("NaN"), "{e}");
    assert_eq!(
        eval::summary(&p, 0, &Arm::default(), 10).status.label(),
        "bad-times"
    );
}

#[test]
fn the_verdict_of_a_formula_law_is_its_worst_sample_over_its_limits() {
    // The paper's loop at 1 rad/s: theta_d = 1 everywhere; with a theta rate limit of 0.5 the
    // ratio is exactly 2, bound by theta_d.
    let arm = arm_with(Limits {
        velocity: [Some(0.5), None, None],
        force: [None, None, Some(1e3)],
        ..Limits::none()
    });
    let (plan, _) = plan(
        &ViaPoints::paper(),
        RadialLaw::Phi,
        &arm,
        TimeLaw::default(),
    );
    let s = eval::summary(&plan, 0, &arm, 1000);
    assert_eq!(
        (s.limit_ratio, s.binding, s.within_limits),
        (2.0, "theta_d", false)
    );
    assert_eq!(s.peak_rate[0], 1.0);
    // The peaks are those of the dense samples (to rounding: the summary differentiates in the
    // segment's coordinate, the dense path in time).
    let rows = eval::samples(&plan, 0, &arm, 1000).unwrap();
    let peak = |f: fn(&Sample) -> f64| rows.iter().map(f).fold(0.0, f64::max);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs();
    assert!(close(s.peak_rate[1], peak(|r| r.qd[1].abs())));
    assert!(close(s.peak_joint_accel[2], peak(|r| r.qdd[2].abs())));
    // Without limits: within, no ratio, no binding.
    let free = eval::summary(&plan, 0, &Arm::default(), 1000);
    assert!(free.within_limits && free.limit_ratio.is_nan() && free.binding.is_empty());
}

#[test]
fn with_forces_above_the_static_load_every_set_is_feasible() {
    // If gravity alone is strictly within the force limits everywhere, then at rest (x = 0)
    // every limit holds with slack and some u > 0 keeps them: every path has a timing. 1000
    // generated sets: at rest Q1 = 0, |Q2| = G sin(phi) <= g (m2 l2 / 2 + m3 (1.3 - l3 / 2))
    // = 12.4 N m and Q3 = g m3 cos(phi) <= 8.9 N for l within reach, all below 15. None may
    // come out infeasible (the two-variable LPs' rounding once made 3% of them so).
    let arm = arm_with(Limits {
        force: [Some(3.0), Some(15.0), Some(15.0)],
        ..Limits::paper_example()
    });
    let plan = generated(&arm, 8, 1000, optimal(1000, 0.0, 0.0));
    for i in 0..plan.len() {
        assert!(plan.status(i).is_none(), "set {i}: {:?}", plan.status(i));
    }
}

/// `sets` generated sets of `via` via-points (seed 7), planned under `law`.
fn generated(arm: &Arm, via: usize, sets: usize, law: TimeLaw) -> Plan {
    let g = gnomon::generate::Generator::new(7, via, arm);
    Plan::build_parallel(arm, sets, |p, i| {
        p.push(
            &g.set(i as u64).unwrap(),
            &Rules::default(),
            RadialLaw::Phi,
            law,
        );
    })
}

#[test]
fn on_coarse_grids_over_many_segments_the_certified_law_keeps_its_limits() {
    // 20 generated sets of 40 and of 60 via-points at grid 50: most segments then hold no
    // uniform grid point, and an interval that is a whole segment has no neighbour for the
    // certification's cubic fit (a quadratic through three points missed bumps: 2 and 6 of
    // the 20 came out certified with a sampled limit ratio up to 1.74; split into four, 1 and 1
    // up to 1.017). Every segment is now split into at least eight intervals; at 2,000 samples
    // every limit holds to 1e-9.
    let arm = arm_with(Limits {
        force: [None; 3],
        ..Limits::paper_example()
    });
    for via in [40, 60] {
        let plan = generated(&arm, via, 20, certified(50, 0.0, 0.0));
        for i in 0..plan.len() {
            let s = eval::summary(&plan, i, &arm, 2000);
            assert_eq!(s.status, Status::Ok, "{via} via-points, set {i}");
            assert!(
                s.limit_ratio <= 1.0 + 1e-9,
                "{via} via-points, set {i}: {}",
                s.limit_ratio
            );
        }
    }
}

#[test]
fn with_rate_and_acceleration_limits_alone_every_certified_set_is_feasible() {
    // Slowly enough every rate and acceleration limit holds with slack (at x -> 0 the
    // accelerations q' u + q'' x go to 0 with u), so every path has a timing, however many
    // via-points and however coarse the grid. A certification round once scaled a winding
    // interval's limits to 0 (its linear step past the excess went below 0), which no timing
    // crosses: all 20 of these came out infeasible under both settings.
    let arm = arm_with(Limits {
        force: [None; 3],
        ..Limits::paper_example()
    });
    for (via, grid) in [(25, 50), (100, 1000)] {
        let plan = generated(&arm, via, 20, certified(grid, 0.0, 0.0));
        for i in 0..plan.len() {
            assert!(
                plan.status(i).is_none(),
                "{via} via-points, grid {grid}, set {i}: {:?}",
                plan.status(i)
            );
        }
    }
}

#[test]
fn the_duration_agrees_with_the_toppra_package_on_a_c2_path() {
    // toppra 0.6.10, seidel solver, interpolation discretization, on gnomon's grid and path
    // (scripts/toppra_compare.py's `toppra_duration`): this open set, tangents natural, radial
    // law theta (q'' continuous, so one value per grid point is the whole path), grid 200
    // (207 points with the via-points), velocity [1.5, 2, 1], acceleration [3, 8, 4], force
    // [3, 15, 15], rest to rest: 4.899145779873658 s. toppra's own tolerances are ~1e-8.
    let arm = arm_with(Limits {
        force: [Some(3.0), Some(15.0), Some(15.0)],
        ..Limits::paper_example()
    });
    let mut plan = Plan::with_arm(&arm);
    let rules = Rules::both(gnomon::TangentRule::Natural);
    plan.try_push(
        &open_example(),
        &rules,
        RadialLaw::Theta,
        optimal(200, 0.0, 0.0),
    )
    .unwrap();
    let t = plan.header(0).duration;
    assert!((t / 4.899145779873658 - 1.0).abs() < 1e-7, "{t}");
}

#[test]
fn extreme_limits_and_grids_give_a_timing_or_a_typed_error_never_a_panic() {
    let via = open_example();
    for (limits, grid) in [
        (
            Limits {
                velocity: [Some(1e300), Some(1e300), Some(1e300)],
                ..Limits::none()
            },
            10,
        ),
        (
            Limits {
                velocity: [Some(1e-300), None, None],
                ..Limits::none()
            },
            10,
        ),
        (
            Limits {
                velocity: [Some(1.0), None, None],
                force: [Some(1e300), Some(1e-300), None],
                ..Limits::none()
            },
            3,
        ),
        (
            Limits {
                velocity: [Some(1.0), None, None],
                acceleration: [Some(1e-300), None, None],
                ..Limits::none()
            },
            1,
        ),
        (Limits::paper_example(), gnomon::time::MAX_GRID),
    ] {
        let arm = arm_with(limits);
        let mut p = Plan::with_arm(&arm);
        let r = p.try_push(
            &via,
            &Rules::default(),
            RadialLaw::Phi,
            optimal(grid, 0.0, 0.0),
        );
        let s = eval::summary(&p, 0, &arm, 100);
        match r {
            Ok(_) => {
                assert_eq!(s.status, Status::Ok, "{limits:?}");
                assert!(s.duration.is_finite() && s.limit_ratio.is_finite(), "{s:?}");
            }
            Err(e) => {
                assert!(
                    ["infeasible", "duration-out-of-range"].contains(&e.kind()),
                    "{limits:?}: {e}"
                );
                assert_eq!(s.status.label(), e.kind());
            }
        }
    }
    assert!(optimal(gnomon::time::MAX_GRID + 1, 0.0, 0.0)
        .validate()
        .is_err());
}

/// The sets the certification tests run: the paper loop, the open example, the tie
/// set (three via-points of the paper loop, on which the grid-only profile's theta_dd sits a
/// rounding above its limit) and generated sets, each under `limits`.
fn certification_sets(limits: Limits, generated: u64) -> (Arm, Vec<ViaPoints>) {
    let arm = arm_with(limits);
    let g = gnomon::generate::Generator::new(11, 8, &arm);
    let mut sets = vec![ViaPoints::paper(), open_example()];
    sets.push(
        ViaPoints::from_degrees(&[20.0, 60.0, 130.0], &[39.0, 51.0, 37.0], &[1.0, 0.65, 0.9])
            .unwrap(),
    );
    sets.extend((0..generated).map(|i| g.set(i).unwrap()));
    (arm, sets)
}

#[test]
fn the_certified_law_keeps_every_limit_along_the_whole_motion_at_any_sample_count() {
    // At 100,000 samples a set (100 samples in every grid interval) the worst |value| / limit
    // over the motion is at most 1 + 1e-9; the grid-only profile of the same sets breaks a
    // limit between grid points (by 1e-4 to 1e-3 at grid 1000), so the check can fail.
    // Certification costs a little time, never saves any: grid-only <= certified <= 1.001x.
    let limits = Limits {
        force: [Some(3.0), Some(15.0), Some(15.0)],
        ..Limits::paper_example()
    };
    for (limits, generated) in [(Limits::paper_example(), 0), (limits, 12)] {
        let (arm, sets) = certification_sets(limits, generated);
        let mut grid_only_worst: f64 = 0.0;
        let (mut cost, mut tightest) = (0.0f64, 1.0f64);
        for (i, via) in sets.iter().enumerate() {
            let (certified_plan, p) = plan(via, RadialLaw::Phi, &arm, certified(1000, 0.0, 0.0));
            let (classic_plan, _) = plan(via, RadialLaw::Phi, &arm, optimal(1000, 0.0, 0.0));
            let s = eval::summary(&certified_plan, 0, &arm, 100_000);
            let c = eval::summary(&classic_plan, 0, &arm, 100_000);
            assert_eq!(s.status, Status::Ok, "set {i}");
            assert!(s.limit_ratio <= 1.0 + 1e-9, "set {i}: {}", s.limit_ratio);
            assert!(s.within_limits, "set {i}");
            // The profile meets a limit somewhere (it is still the fastest, not a slow one).
            assert!(s.limit_ratio >= 1.0 - 1e-6, "set {i}: {}", s.limit_ratio);
            let p = p.unwrap();
            let least = p.scale.iter().copied().fold(1.0, f64::min);
            assert!(
                least > 0.9 && p.scale.iter().all(|&k| k <= 1.0),
                "set {i}: {least}"
            );
            let (tc, tg) = (s.duration, c.duration);
            assert!(tg <= tc && tc <= tg * 1.001, "set {i}: {tg} {tc}");
            grid_only_worst = grid_only_worst.max(c.limit_ratio);
            cost = cost.max(tc / tg - 1.0);
            tightest = tightest.min(least);
        }
        eprintln!("{} sets: duration cost at most {cost:e}, tightest interval {tightest}, grid-only worst {grid_only_worst}", sets.len());
        assert!(grid_only_worst > 1.0 + 1e-5, "{grid_only_worst}");
    }
}

#[test]
fn the_certified_law_gives_one_verdict_and_one_binding_limit_on_both_backends_grid_ties() {
    // The tie of the issue: the grid-only profile's u = theta_dd is 3.0000000000000577
    // against 3 and its theta_d sits at 1.5 exactly: CPU and GPU each within, both naming
    // theta_d (the first of the tied limits). The GPU's side is tests/gpu.rs; here the CPU
    // verdict for both profiles.
    let (arm, sets) = certification_sets(Limits::paper_example(), 0);
    for law in [certified(1000, 0.0, 0.0), optimal(1000, 0.0, 0.0)] {
        let (plan, _) = plan(&sets[2], RadialLaw::Phi, &arm, law);
        let s = eval::summary(&plan, 0, &arm, 1000);
        assert!(s.within_limits, "{law:?}: {}", s.limit_ratio);
        assert_eq!(s.binding, "theta_d", "{law:?}");
    }
}

#[test]
fn the_bound_sees_a_quantity_that_turns_inside_an_interval() {
    // Two sets found by a stress run (1,940 feasible sets, 3 limit sets, 4 rules, 3 rate pairs,
    // grid 500): their phi_dd turns inside an interval (a minimum at a quarter, a maximum at
    // 0.85 of it), which a quadratic through its ends and midpoint missed, and the certified
    // profile broke the limit by 4e-7 (and by 3.5e-7). The cubic through a fourth grid point
    // sees it.
    let cases = [
        (
            Limits {
                force: [Some(3.0), Some(15.0), Some(15.0)],
                ..Limits::paper_example()
            },
            7,
        ),
        (
            Limits {
                velocity: [Some(1.0), Some(0.5), Some(0.3)],
                acceleration: [Some(2.0), None, Some(1.0)],
                force: [None, Some(14.0), None],
            },
            24,
        ),
    ];
    for (seed, (limits, set)) in [100, 101].into_iter().zip(cases) {
        let arm = arm_with(limits);
        let via = gnomon::generate::Generator::new(seed, 8, &arm)
            .set(set)
            .unwrap();
        let (plan, _) = plan(&via, RadialLaw::Phi, &arm, certified(500, 0.0, 0.0));
        let s = eval::summary(&plan, 0, &arm, 20_000);
        assert_eq!(s.status, Status::Ok);
        assert!(
            s.limit_ratio <= 1.0 + 1e-9,
            "seed {seed} set {set}: {}",
            s.limit_ratio
        );
    }
}

/// `Plan::profile` is the profile the set was timed with: its duration is the plan's, its
/// pieces the plan's pieces; a set under another law, an invalid set, and a plan without its
/// inputs or its arm are refused by name.
#[test]
fn a_plans_profile_is_the_one_its_timing_came_from() {
    let arm = arm_with(Limits::paper_example());
    let mut plan = Plan::with_arm(&arm);
    plan.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        certified(400, 0.0, 0.0),
    );
    plan.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        TimeLaw::default(),
    );
    plan.push_invalid(GnomonError::Input(InputError::NoSuchSet {
        set: 9,
        sets: 1,
    }));
    let p = plan.profile(0).unwrap();
    let gnomon::time::Timing::Table { pieces, duration } = plan.timing(0) else {
        panic!("a tabulated law")
    };
    assert_eq!(p.duration, duration);
    assert_eq!(p.pieces.len(), pieces.len());
    assert!(p.pieces.iter().zip(pieces).all(|(a, b)| a == b));
    let said = |set: usize| plan.profile(set).unwrap_err().to_string();
    assert!(said(1).contains("not time-optimal"), "{}", said(1));
    assert!(said(2).contains("9"), "{}", said(2));
    assert!(plan.profile(3).is_err());
    let lean = plan.without_inputs();
    assert!(lean
        .profile(0)
        .unwrap_err()
        .to_string()
        .contains("without its inputs"));
    let mut armless = Plan::new();
    armless.push(
        &ViaPoints::paper(),
        &Rules::default(),
        RadialLaw::Phi,
        certified(50, 0.0, 0.0),
    );
    assert!(armless.profile(0).is_err());
}

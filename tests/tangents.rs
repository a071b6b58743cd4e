//! Tangent rules against values worked out independently: SciPy 1.17.1 literals (the call that
//! made each is in its comment) and hand-worked cases.

use gnomon::error::{GnomonError, InputError, Interpolant};
use gnomon::tangent::{tangents, Secants, TangentRule};

const X: [f64; 5] = [0.0, 1.0, 2.5, 3.0, 5.0];
const Y: [f64; 5] = [1.0, 3.0, 2.0, 2.5, 0.5];

fn rule(rule: TangentRule, x: &[f64], y: &[f64], closed: bool) -> Vec<f64> {
    tangents(&rule, &Secants::new(x, y, 0.0), closed, Interpolant::Polar).unwrap()
}

fn assert_all(got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "knot {i}: {g} vs {w}");
    }
}

#[test]
fn pchip_matches_scipy_on_zigzag_data() {
    // PchipInterpolator(x, y).derivative()(x)
    let want = [3.066666666666667, 0.0, 0.0, 0.0, -2.6];
    assert_all(&rule(TangentRule::Pchip, &X, &Y, false), &want, 1e-14);
}

#[test]
fn pchip_matches_scipy_on_monotone_data() {
    // PchipInterpolator(x, [0, 0.5, 2, 2.1, 4]).derivative()(x)
    let y = [0.0, 0.5, 2.0, 2.1, 4.0];
    let want = [
        0.3,
        0.6521739130434783,
        0.3000000000000002,
        0.29230769230769255,
        1.5499999999999996,
    ];
    assert_all(&rule(TangentRule::Pchip, &X, &y, false), &want, 1e-14);
}

#[test]
fn akima_and_makima_match_scipy() {
    // Akima1DInterpolator(x, y, method="akima").derivative()(x)
    let akima = [
        3.3333333333333335,
        0.35897435897435903,
        0.2857142857142858,
        0.09090909090909094,
        -2.0,
    ];
    assert_all(&rule(TangentRule::Akima, &X, &Y, false), &akima, 1e-14);
    // Akima1DInterpolator(x, y, method="makima").derivative()(x)
    let makima = [
        2.7407407407407405,
        -0.04255319148936154,
        0.3749999999999999,
        0.37142857142857144,
        -1.4999999999999996,
    ];
    assert_all(&rule(TangentRule::Makima, &X, &Y, false), &makima, 1e-14);
}

#[test]
fn c2_splines_match_scipy_cubic_spline() {
    // CubicSpline(x, y, bc_type="natural").derivative()(x)
    let natural = [
        2.761904761904762,
        0.47619047619047616,
        0.4761904761904762,
        0.9047619047619048,
        -1.9523809523809517,
    ];
    assert_all(&rule(TangentRule::Natural, &X, &Y, false), &natural, 1e-13);
    // CubicSpline(x, y).derivative()(x)   (not-a-knot)
    let nak = [
        4.810256410256409,
        -0.1128205128205125,
        0.3487179487179486,
        1.4410256410256412,
        -6.805128205128206,
    ];
    assert_all(&rule(TangentRule::NotAKnot, &X, &Y, false), &nak, 1e-13);
    // CubicSpline(x, y, bc_type=((1, 0.3), (1, -0.7))).derivative()(x)
    let clamped = [
        0.3,
        1.2257575757575758,
        0.4212121212121212,
        0.8015151515151515,
        -0.7,
    ];
    let got = rule(
        TangentRule::Clamped {
            start: 0.3,
            end: -0.7,
        },
        &X,
        &Y,
        false,
    );
    assert_all(&got, &clamped, 1e-13);
    // CubicSpline(x, [1, 3, 2, 2.5, 1], bc_type="periodic").derivative()(x)
    let yp = [1.0, 3.0, 2.0, 2.5, 1.0];
    let periodic = [
        1.205072463768116,
        0.9355072463768116,
        0.514855072463768,
        0.6485507246376812,
        1.205072463768116,
    ];
    assert_all(
        &rule(TangentRule::Periodic, &X, &yp, true),
        &periodic,
        1e-13,
    );
}

#[test]
fn not_a_knot_on_three_knots_is_the_parabola() {
    // CubicSpline([0, 1, 3], [1, 2, 0]).derivative()(x); by hand: p = 1 + x - (2/3) x (x - 1).
    let want = [1.666666666666667, 0.33333333333333337, -2.3333333333333335];
    assert_all(
        &rule(
            TangentRule::NotAKnot,
            &[0.0, 1.0, 3.0],
            &[1.0, 2.0, 0.0],
            false,
        ),
        &want,
        1e-14,
    );
}

#[test]
fn catmull_rom_by_hand() {
    // interior: (y[i+1] - y[i-1]) / (x[i+1] - x[i-1]); ends: the end secants.
    let want = [
        2.0,
        (2.0 - 1.0) / 2.5,
        (2.5 - 3.0) / 2.0,
        (0.5 - 2.0) / 2.5,
        (0.5 - 2.5) / 2.0,
    ];
    assert_all(&rule(TangentRule::CatmullRom, &X, &Y, false), &want, 1e-15);
}

#[test]
fn two_knots_give_the_line_for_every_local_rule() {
    for r in [
        TangentRule::Pchip,
        TangentRule::CatmullRom,
        TangentRule::Akima,
        TangentRule::Makima,
        TangentRule::Natural,
        TangentRule::NotAKnot,
    ] {
        assert_all(
            &rule(r.clone(), &[1.0, 3.0], &[2.0, 5.0], false),
            &[1.5, 1.5],
            1e-15,
        );
    }
}

#[test]
fn closed_pchip_looks_across_the_seam() {
    // Knot 0 = knot 4; its neighbours are segment 3 (secant (1 - 2.5)/2 = -0.75) and
    // segment 0 (secant 2): opposite signs, so 0. Data with same-signed seam secants:
    let y = [1.0, 3.0, 2.0, 0.5, 1.0];
    let m = rule(TangentRule::Pchip, &X, &[1.0, 3.0, 2.0, 2.5, 1.0], true);
    assert_eq!(m[0], 0.0);
    assert_eq!(m[4], 0.0);
    // secants: 2, -1, -3, 0.25; seam: h_prev = 2, d_prev = 0.25, h_next = 1, d_next = 2.
    let m = rule(TangentRule::Pchip, &X, &y, true);
    let (w1, w2) = (2.0 * 1.0 + 2.0, 1.0 + 2.0 * 2.0);
    let want = (w1 + w2) / (w1 / 0.25 + w2 / 2.0);
    assert!((m[0] - want).abs() < 1e-15 && m[4] == m[0], "{m:?}");
}

#[test]
fn closed_catmull_rom_and_akima_are_equal_at_both_ends() {
    let y = [1.0, 3.0, 2.0, 0.5, 1.0];
    let cr = rule(TangentRule::CatmullRom, &X, &y, true);
    // (y[1] - y[3]) / (h0 + h3) across the seam
    assert!((cr[0] - (3.0 - 0.5) / (1.0 + 2.0)).abs() < 1e-15);
    assert_eq!(cr[0], cr[4]);
    for r in [TangentRule::Akima, TangentRule::Makima] {
        let m = rule(r, &X, &y, true);
        assert!((m[0] - m[4]).abs() < 1e-15);
    }
}

#[test]
fn reversed_knots_give_the_same_slopes() {
    // Signed steps: the same curve read with x descending has the same dy/dx at each point.
    let xr: Vec<f64> = X.iter().rev().map(|x| -x).collect();
    let yr: Vec<f64> = Y.iter().rev().copied().collect();
    for r in [TangentRule::Pchip, TangentRule::CatmullRom] {
        let fwd = rule(r.clone(), &X, &Y, false);
        // x -> -x flips every slope; reversing the order then reverses the list.
        let back: Vec<f64> = rule(r, &xr, &yr, false).iter().rev().map(|m| -m).collect();
        assert_all(&back, &fwd, 1e-14);
    }
}

#[test]
fn degenerate_step_counts_as_zero_secant() {
    // x = 0, 1, 1 + 1e-12, 2 (the middle step is degenerate at tolerance 1e-9)
    let x = [0.0, 1.0, 1.0 + 1e-12, 2.0];
    let y = [0.0, 1.0, 5.0, 6.0];
    let sec = Secants::new(&x, &y, 1e-9);
    assert_eq!(sec.delta, vec![1.0, 0.0, (6.0 - 5.0) / (1.0 - 1e-12)]);
    let m = tangents(&TangentRule::Pchip, &sec, false, Interpolant::Radial).unwrap();
    assert!(m.iter().all(|v| v.is_finite()));
    assert_eq!(m[1], 0.0);
    assert_eq!(m[2], 0.0);
}

#[test]
fn periodic_on_open_data_and_bad_given_are_errors() {
    let sec = Secants::new(&X, &Y, 0.0);
    assert!(matches!(
        tangents(&TangentRule::Periodic, &sec, false, Interpolant::Polar),
        Err(GnomonError::Input(InputError::PeriodicOnOpenSet { .. }))
    ));
    assert!(matches!(
        tangents(
            &TangentRule::Given(vec![1.0; 3]),
            &sec,
            false,
            Interpolant::Radial
        ),
        Err(GnomonError::Input(InputError::TangentCount {
            expected: 5,
            got: 3,
            interpolant: Interpolant::Radial,
            ..
        }))
    ));
    assert!(matches!(
        tangents(
            &TangentRule::Given(vec![1.0, 2.0, f64::NAN, 0.0, 0.0]),
            &sec,
            false,
            Interpolant::Polar
        ),
        Err(GnomonError::Input(InputError::TangentNotFinite {
            index: 2,
            ..
        }))
    ));
    let given = tangents(
        &TangentRule::Given(vec![1.0, 2.0, 3.0, 4.0, 5.0]),
        &sec,
        false,
        Interpolant::Polar,
    )
    .unwrap();
    assert_eq!(given, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
}

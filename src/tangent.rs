//! Tangent rules (MODEL §5): the slopes `m_i = dy/dx` at the knots of a piecewise cubic Hermite
//! interpolant.
//!
//! The knots may run backwards (l over phi, where phi reverses along the via-points): secants use
//! the signed step, weights use `|h|`, and a degenerate step (`|h| <= zero_step`) has secant 0.

use crate::error::{GnomonError, Interpolant, Result};
use nalgebra::{DMatrix, DVector};

/// How the tangents of one interpolant are chosen.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum TangentRule {
    /// Fritsch–Carlson/Butland, shape preserving, SciPy's `PchipInterpolator` (the default).
    #[default]
    Pchip,
    /// `m_i = (y_{i+1} - y_{i-1}) / (x_{i+1} - x_{i-1})`, ends one-sided.
    CatmullRom,
    /// SciPy `Akima1DInterpolator(method="akima")`.
    Akima,
    /// SciPy `Akima1DInterpolator(method="makima")`.
    Makima,
    /// C2 spline, zero second derivative at both ends.
    Natural,
    /// C2 spline, third derivative continuous at the second and second-to-last knots (SciPy default).
    NotAKnot,
    /// C2 spline with the given first derivatives at the ends.
    Clamped { start: f64, end: f64 },
    /// C2 periodic spline; closed sets only.
    Periodic,
    /// Tangents supplied by the caller, one per knot.
    Given(Vec<f64>),
}

/// Rule names as the CLI and job file spell them.
pub const RULE_NAMES: [&str; 9] = [
    "pchip",
    "catmull-rom",
    "akima",
    "makima",
    "natural",
    "not-a-knot",
    "clamped",
    "periodic",
    "given",
];

impl TangentRule {
    pub fn name(&self) -> &'static str {
        match self {
            TangentRule::Pchip => "pchip",
            TangentRule::CatmullRom => "catmull-rom",
            TangentRule::Akima => "akima",
            TangentRule::Makima => "makima",
            TangentRule::Natural => "natural",
            TangentRule::NotAKnot => "not-a-knot",
            TangentRule::Clamped { .. } => "clamped",
            TangentRule::Periodic => "periodic",
            TangentRule::Given(_) => "given",
        }
    }

    /// The rules whose interpolant is C2 (a global tridiagonal-type solve).
    pub fn is_c2(&self) -> bool {
        matches!(
            self,
            TangentRule::Natural
                | TangentRule::NotAKnot
                | TangentRule::Clamped { .. }
                | TangentRule::Periodic
        )
    }

    /// Parses a rule name; `clamped` takes its 2 end slopes and `given` one tangent per
    /// via-point from `values` (counted again against the set when it is planned).
    pub fn from_name(name: &str, values: Option<&[f64]>, which: Interpolant) -> Result<Self> {
        Ok(match name {
            "pchip" => TangentRule::Pchip,
            "catmull-rom" => TangentRule::CatmullRom,
            "akima" => TangentRule::Akima,
            "makima" => TangentRule::Makima,
            "natural" => TangentRule::Natural,
            "not-a-knot" => TangentRule::NotAKnot,
            "periodic" => TangentRule::Periodic,
            "clamped" => match values.unwrap_or_default() {
                &[start, end] => TangentRule::Clamped { start, end },
                v => {
                    return Err(GnomonError::TangentCount {
                        set: 0,
                        interpolant: which,
                        rule: "clamped",
                        expected: 2,
                        got: v.len(),
                    })
                }
            },
            "given" => TangentRule::Given(values.unwrap_or_default().to_vec()),
            _ => {
                return Err(GnomonError::UnknownRule {
                    name: name.to_string(),
                    known: RULE_NAMES.join(", "),
                })
            }
        })
    }
}

/// Knot steps and secants of one interpolant's data.
#[derive(Clone, Debug)]
pub struct Secants {
    /// Signed steps `x_{i+1} - x_i`.
    pub h: Vec<f64>,
    /// `(y_{i+1} - y_i) / h_i`, or 0 on a degenerate step.
    pub delta: Vec<f64>,
}

impl Secants {
    /// Steps with `|h| <= zero_step` are degenerate: their secant counts as 0.
    pub fn new(x: &[f64], y: &[f64], zero_step: f64) -> Self {
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let delta = h
            .iter()
            .zip(y.windows(2))
            .map(|(&h, w)| {
                if h.abs() <= zero_step {
                    0.0
                } else {
                    (w[1] - w[0]) / h
                }
            })
            .collect();
        Secants { h, delta }
    }

    fn segments(&self) -> usize {
        self.h.len()
    }
}

/// Tangents `m_0..m_{n-1}` for the data with these secants under `rule`. `closed` joins the last
/// knot to the first (they are the same point): local rules look across the seam and the periodic
/// spline is allowed. `which` only labels errors.
pub fn tangents(
    rule: &TangentRule,
    sec: &Secants,
    closed: bool,
    which: Interpolant,
) -> Result<Vec<f64>> {
    let n = sec.segments() + 1;
    let m = match rule {
        TangentRule::Pchip => local(sec, closed, pchip_interior, pchip_end),
        TangentRule::CatmullRom => local(sec, closed, catmull_rom_interior, |_, _, d0, _| d0),
        TangentRule::Akima => akima(sec, closed, false),
        TangentRule::Makima => akima(sec, closed, true),
        TangentRule::Natural => spline(sec, EndCondition::Natural),
        TangentRule::NotAKnot => not_a_knot(sec),
        TangentRule::Clamped { start, end } => {
            for (index, value) in [(0, *start), (n - 1, *end)] {
                if !value.is_finite() {
                    return Err(GnomonError::TangentNotFinite {
                        set: 0,
                        index,
                        interpolant: which,
                        value,
                    });
                }
            }
            spline(sec, EndCondition::Clamped(*start, *end))
        }
        TangentRule::Periodic => {
            if !closed {
                return Err(GnomonError::PeriodicOnOpenSet {
                    set: 0,
                    span: sec.h.iter().sum(),
                });
            }
            periodic(sec)
        }
        TangentRule::Given(values) => {
            if values.len() != n {
                return Err(GnomonError::TangentCount {
                    set: 0,
                    interpolant: which,
                    rule: "given",
                    expected: n,
                    got: values.len(),
                });
            }
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(GnomonError::TangentNotFinite {
                    set: 0,
                    index,
                    interpolant: which,
                    value,
                });
            }
            values.clone()
        }
    };
    Ok(m)
}

/// A local rule: `interior(h_prev, d_prev, h_next, d_next)` at knots with two neighbours,
/// `end(h_end, h_neighbour, d_end, d_neighbour)` at the ends of an open set.
fn local(
    sec: &Secants,
    closed: bool,
    interior: fn(f64, f64, f64, f64) -> f64,
    end: fn(f64, f64, f64, f64) -> f64,
) -> Vec<f64> {
    let (h, d) = (&sec.h, &sec.delta);
    let segs = h.len();
    let n = segs + 1;
    let mut m = vec![0.0; n];
    for i in 1..n - 1 {
        m[i] = interior(h[i - 1], d[i - 1], h[i], d[i]);
    }
    if closed {
        // Knot 0 and knot n-1 are one point: its neighbours are segment n-2 and segment 0.
        m[0] = interior(h[segs - 1], d[segs - 1], h[0], d[0]);
        m[n - 1] = m[0];
    } else if segs == 1 {
        // Two via-points: the line through them (as SciPy does).
        m[0] = d[0];
        m[1] = d[0];
    } else {
        m[0] = end(h[0], h[1], d[0], d[1]);
        m[n - 1] = end(h[segs - 1], h[segs - 2], d[segs - 1], d[segs - 2]);
    }
    m
}

/// Fritsch–Carlson/Butland: weighted harmonic mean of same-signed secants, else 0.
fn pchip_interior(h_prev: f64, d_prev: f64, h_next: f64, d_next: f64) -> f64 {
    if d_prev * d_next <= 0.0 {
        return 0.0;
    }
    let (hp, hn) = (h_prev.abs(), h_next.abs());
    let w1 = 2.0 * hn + hp;
    let w2 = hn + 2.0 * hp;
    (w1 + w2) / (w1 / d_prev + w2 / d_next)
}

/// SciPy's `PchipInterpolator._edge_case`: the three-point formula, kept shape preserving.
fn pchip_end(h0: f64, h1: f64, d0: f64, d1: f64) -> f64 {
    let (h0, h1) = (h0.abs(), h1.abs());
    if h0 + h1 == 0.0 {
        return 0.0;
    }
    let m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if sign(m) != sign(d0) {
        0.0
    } else if sign(d0) != sign(d1) && m.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        m
    }
}

fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// `|h|`-weighted mean of the neighbouring secants; for increasing knots this is exactly
/// `(y_{i+1} - y_{i-1}) / (x_{i+1} - x_{i-1})`.
fn catmull_rom_interior(h_prev: f64, d_prev: f64, h_next: f64, d_next: f64) -> f64 {
    let (wp, wn) = (h_prev.abs(), h_next.abs());
    if wp + wn == 0.0 {
        0.0
    } else {
        (wp * d_prev + wn * d_next) / (wp + wn)
    }
}

/// SciPy's `Akima1DInterpolator` (akima / makima), with the two extra secants at each end
/// extrapolated linearly on an open set and taken across the seam on a closed one.
fn akima(sec: &Secants, closed: bool, modified: bool) -> Vec<f64> {
    let d = &sec.delta;
    let segs = d.len();
    let n = segs + 1;
    if segs == 1 {
        return vec![d[0]; 2];
    }
    // mm[k + 2] = delta_k, k in -2 ..= n (n + 3 entries).
    let mut mm = vec![0.0; n + 3];
    mm[2..n + 1].copy_from_slice(d);
    if closed {
        let cyc = |k: isize| d[k.rem_euclid(segs as isize) as usize];
        mm[1] = cyc(-1);
        mm[0] = cyc(-2);
        mm[n + 1] = cyc(0);
        mm[n + 2] = cyc(1);
    } else {
        mm[1] = 2.0 * mm[2] - mm[3];
        mm[0] = 2.0 * mm[1] - mm[2];
        mm[n + 1] = 2.0 * mm[n] - mm[n - 1];
        mm[n + 2] = 2.0 * mm[n + 1] - mm[n];
    }
    let dm: Vec<f64> = mm.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let weight = |k: usize| {
        if modified {
            dm[k] + 0.5 * (mm[k + 1] + mm[k]).abs()
        } else {
            dm[k]
        }
    };
    let f1: Vec<f64> = (0..n).map(|i| weight(i + 2)).collect();
    let f2: Vec<f64> = (0..n).map(weight).collect();
    let f12_max = f1
        .iter()
        .zip(&f2)
        .map(|(a, b)| a + b)
        .fold(f64::NEG_INFINITY, f64::max);
    (0..n)
        .map(|i| {
            let f12 = f1[i] + f2[i];
            if f12 > 1e-9 * f12_max {
                (f1[i] * mm[i + 1] + f2[i] * mm[i + 2]) / f12
            } else {
                // Slope undefined (m1 == m2 != m3 == m4): SciPy's fill value.
                0.5 * (mm[i + 3] + mm[i])
            }
        })
        .collect()
}

enum EndCondition {
    Natural,
    Clamped(f64, f64),
}

/// The interior rows of every C2 spline:
/// `h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i d_{i-1} + h_{i-1} d_i)`.
fn interior_rows(sec: &Secants, a: &mut DMatrix<f64>, b: &mut DVector<f64>) {
    let (h, d) = (&sec.h, &sec.delta);
    for i in 1..h.len() {
        a[(i, i - 1)] = h[i];
        a[(i, i)] = 2.0 * (h[i - 1] + h[i]);
        a[(i, i + 1)] = h[i - 1];
        b[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    }
}

fn solve(a: DMatrix<f64>, b: DVector<f64>) -> Vec<f64> {
    // The systems are strictly diagonally dominant (natural, clamped, periodic) or SciPy's
    // well-posed not-a-knot rows, so LU does not fail for strictly increasing knots.
    a.lu()
        .solve(&b)
        .map(|x| x.iter().copied().collect())
        .unwrap_or_else(|| vec![0.0; b.len()])
}

fn spline(sec: &Secants, ends: EndCondition) -> Vec<f64> {
    let n = sec.segments() + 1;
    let d = &sec.delta;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    interior_rows(sec, &mut a, &mut b);
    match ends {
        EndCondition::Natural => {
            // y'' = 0 at both ends.
            a[(0, 0)] = 2.0;
            a[(0, 1)] = 1.0;
            b[0] = 3.0 * d[0];
            a[(n - 1, n - 2)] = 1.0;
            a[(n - 1, n - 1)] = 2.0;
            b[n - 1] = 3.0 * d[n - 2];
        }
        EndCondition::Clamped(start, end) => {
            a[(0, 0)] = 1.0;
            b[0] = start;
            a[(n - 1, n - 1)] = 1.0;
            b[n - 1] = end;
        }
    }
    solve(a, b)
}

/// SciPy's `CubicSpline(bc_type="not-a-knot")`, with its special cases: two knots give the line,
/// three the parabola through them.
fn not_a_knot(sec: &Secants) -> Vec<f64> {
    let (h, d) = (&sec.h, &sec.delta);
    let segs = h.len();
    let n = segs + 1;
    match segs {
        1 => return vec![d[0]; 2],
        2 => {
            let c = (d[1] - d[0]) / (h[0] + h[1]);
            return vec![d[0] - c * h[0], d[0] + c * h[0], d[1] + c * h[1]];
        }
        _ => {}
    }
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    interior_rows(sec, &mut a, &mut b);
    let w = h[0] + h[1];
    a[(0, 0)] = h[1];
    a[(0, 1)] = w;
    b[0] = ((h[0] + 2.0 * w) * h[1] * d[0] + h[0] * h[0] * d[1]) / w;
    let w = h[segs - 1] + h[segs - 2];
    a[(n - 1, n - 2)] = w;
    a[(n - 1, n - 1)] = h[segs - 2];
    b[n - 1] = (h[segs - 1] * h[segs - 1] * d[segs - 2]
        + (2.0 * w + h[segs - 1]) * h[segs - 2] * d[segs - 1])
        / w;
    solve(a, b)
}

/// Periodic C2 spline: knot n-1 is knot 0, so the unknowns are m_0..m_{n-2} and every row is an
/// interior row with cyclic neighbours (a cyclic tridiagonal system).
fn periodic(sec: &Secants) -> Vec<f64> {
    let (h, d) = (&sec.h, &sec.delta);
    let k = h.len();
    let mut a = DMatrix::zeros(k, k);
    let mut b = DVector::zeros(k);
    for i in 0..k {
        let p = (i + k - 1) % k;
        let nx = (i + 1) % k;
        a[(i, p)] += h[i];
        a[(i, i)] += 2.0 * (h[p] + h[i]);
        a[(i, nx)] += h[p];
        b[i] = 3.0 * (h[i] * d[p] + h[p] * d[i]);
    }
    let mut m = solve(a, b);
    m.push(m[0]);
    m
}

//! Tangent rules (docs/model.md §5): the slopes `m_i = dy/dx` at the knots of a piecewise cubic Hermite
//! interpolant.
//!
//! The knots may run backwards (l over phi, where phi reverses along the via-points): secants use
//! the signed step, weights use `|h|`, and a degenerate step (`|h| <= zero_step`) has secant 0.

use crate::error::{GnomonError, InputError, Interpolant, Result};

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
    Clamped {
        /// Slope at the first knot.
        start: f64,
        /// Slope at the last knot.
        end: f64,
    },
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
    /// The rule's name in job files and on the command line.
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
    /// Checks that `name` is a rule's name (one of [`RULE_NAMES`]) and returns it.
    pub fn check_name(name: &str) -> Result<&'static str> {
        RULE_NAMES
            .iter()
            .find(|&&r| r == name)
            .copied()
            .ok_or_else(|| {
                GnomonError::Input(InputError::UnknownRule {
                    name: name.to_string(),
                    known: RULE_NAMES.join(", "),
                })
            })
    }

    /// Whether the rule of this name is a C2 spline (natural, not-a-knot, clamped, periodic).
    pub fn is_c2_name(name: &str) -> bool {
        matches!(name, "natural" | "not-a-knot" | "clamped" | "periodic")
    }

    /// The rule named `name`; `values` are its tangent data (clamped: 2 end slopes, given:
    /// one per via-point), refused for a rule that does not use them.
    pub fn from_name(name: &str, values: Option<&[f64]>, which: Interpolant) -> Result<Self> {
        if values.is_some() && !matches!(name, "clamped" | "given") {
            if let Some(&rule) = RULE_NAMES.iter().find(|&&r| r == name) {
                return Err(GnomonError::Input(InputError::TangentsIgnored {
                    set: 0,
                    interpolant: which,
                    rule,
                }));
            }
        }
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
                    return Err(GnomonError::Input(InputError::TangentCount {
                        set: 0,
                        interpolant: which,
                        rule: "clamped",
                        expected: 2,
                        got: v.len(),
                    }))
                }
            },
            "given" => TangentRule::Given(values.unwrap_or_default().to_vec()),
            _ => {
                return Err(GnomonError::Input(InputError::UnknownRule {
                    name: name.to_string(),
                    known: RULE_NAMES.join(", "),
                }))
            }
        })
    }
}

/// Knot steps and secants of one interpolant's data.
#[derive(Clone, Debug, Default)]
pub struct Secants {
    /// Signed steps `x_{i+1} - x_i`.
    pub h: Vec<f64>,
    /// `(y_{i+1} - y_i) / h_i`, or 0 on a degenerate step.
    pub delta: Vec<f64>,
}

impl Secants {
    /// Steps with `|h| <= zero_step` are degenerate: their secant counts as 0.
    pub fn new(x: &[f64], y: &[f64], zero_step: f64) -> Self {
        let mut s = Secants {
            h: Vec::new(),
            delta: Vec::new(),
        };
        s.refill(x, y, zero_step);
        s
    }

    /// As [`Secants::new`], in place (the CPU stage reuses one per thread).
    pub fn refill(&mut self, x: &[f64], y: &[f64], zero_step: f64) {
        self.h.clear();
        self.h.extend(x.windows(2).map(|w| w[1] - w[0]));
        self.delta.clear();
        self.delta
            .extend(self.h.iter().zip(y.windows(2)).map(|(&h, w)| {
                if h.abs() <= zero_step {
                    0.0
                } else {
                    (w[1] - w[0]) / h
                }
            }));
    }

    fn segments(&self) -> usize {
        self.h.len()
    }
}

/// A spline system without a solution is an error naming the rule, never zero tangents.
fn singular(
    m: std::result::Result<Vec<f64>, Singular>,
    rule: &TangentRule,
    which: Interpolant,
) -> Result<Vec<f64>> {
    m.map_err(|Singular| {
        GnomonError::Input(InputError::SingularSpline {
            set: 0,
            interpolant: which,
            rule: rule.name(),
        })
    })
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
    let mut m = Vec::new();
    tangents_into(rule, sec, closed, which, &mut m)?;
    Ok(m)
}

/// As [`tangents`], into `out` (its allocation reused for the local rules: the CPU stage
/// plans with one per thread).
pub fn tangents_into(
    rule: &TangentRule,
    sec: &Secants,
    closed: bool,
    which: Interpolant,
    out: &mut Vec<f64>,
) -> Result<()> {
    let n = sec.segments() + 1;
    let m = match rule {
        TangentRule::Pchip => {
            local(sec, closed, pchip_interior, pchip_end, out);
            return Ok(());
        }
        TangentRule::CatmullRom => {
            local(sec, closed, catmull_rom_interior, |_, _, d0, _| d0, out);
            return Ok(());
        }
        TangentRule::Akima => akima(sec, closed, false),
        TangentRule::Makima => akima(sec, closed, true),
        TangentRule::Natural => singular(spline(sec, EndCondition::Natural), rule, which)?,
        TangentRule::NotAKnot => singular(not_a_knot(sec), rule, which)?,
        TangentRule::Clamped { start, end } => {
            for (index, value) in [(0, *start), (n - 1, *end)] {
                if !value.is_finite() {
                    return Err(GnomonError::Input(InputError::TangentNotFinite {
                        set: 0,
                        index,
                        interpolant: which,
                        value,
                    }));
                }
            }
            singular(
                spline(sec, EndCondition::Clamped(*start, *end)),
                rule,
                which,
            )?
        }
        TangentRule::Periodic => {
            if !closed {
                return Err(GnomonError::Input(InputError::PeriodicOnOpenSet {
                    set: 0,
                    span: sec.h.iter().sum(),
                }));
            }
            singular(periodic(sec), rule, which)?
        }
        TangentRule::Given(values) => {
            if values.len() != n {
                return Err(GnomonError::Input(InputError::TangentCount {
                    set: 0,
                    interpolant: which,
                    rule: "given",
                    expected: n,
                    got: values.len(),
                }));
            }
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(GnomonError::Input(InputError::TangentNotFinite {
                    set: 0,
                    index,
                    interpolant: which,
                    value,
                }));
            }
            values.clone()
        }
    };
    *out = m;
    Ok(())
}

/// A local rule: `interior(h_prev, d_prev, h_next, d_next)` at knots with two neighbours,
/// `end(h_end, h_neighbour, d_end, d_neighbour)` at the ends of an open set.
fn local(
    sec: &Secants,
    closed: bool,
    interior: fn(f64, f64, f64, f64) -> f64,
    end: fn(f64, f64, f64, f64) -> f64,
    m: &mut Vec<f64>,
) {
    let (h, d) = (&sec.h, &sec.delta);
    let segs = h.len();
    let n = segs + 1;
    m.clear();
    m.resize(n, 0.0);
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
        #[allow(clippy::cast_possible_wrap)] // segs is a via-point count, far below isize::MAX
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

/// A tridiagonal matrix: row i is `lower[i] x_{i-1} + diag[i] x_i + upper[i] x_{i+1}`
/// (`lower[0]` and `upper[n-1]` unused). Solves in O(n) time and memory.
struct Tridiagonal {
    lower: Vec<f64>,
    diag: Vec<f64>,
    upper: Vec<f64>,
}

/// Why a spline system has no solution (a pivot that is zero or not finite).
#[derive(Debug)]
struct Singular;

impl Tridiagonal {
    fn zeros(n: usize) -> Self {
        Tridiagonal {
            lower: vec![0.0; n],
            diag: vec![0.0; n],
            upper: vec![0.0; n],
        }
    }

    /// Gaussian elimination with partial pivoting (LAPACK's `dgtsv`): a row swap brings in a
    /// second superdiagonal, so it also solves SciPy's not-a-knot end rows, which are not
    /// diagonally dominant.
    fn solve(&self, rhs: &[f64]) -> std::result::Result<Vec<f64>, Singular> {
        let lower = &self.lower;
        let (mut diag, mut upper, mut rhs) = (self.diag.clone(), self.upper.clone(), rhs.to_vec());
        let n = diag.len();
        let mut upper2 = vec![0.0; n];
        // Row i of the eliminated system is diag[i], upper[i], upper2[i] on columns i, i+1, i+2.
        for i in 0..n.saturating_sub(1) {
            let below = lower[i + 1];
            if diag[i].abs() >= below.abs() {
                if diag[i] == 0.0 {
                    return Err(Singular);
                }
                let f = below / diag[i];
                diag[i + 1] -= f * upper[i];
                rhs[i + 1] -= f * rhs[i];
            } else {
                // Swap rows i and i+1.
                let f = diag[i] / below;
                diag[i] = below;
                let (u_i, d_next) = (upper[i], diag[i + 1]);
                upper[i] = d_next;
                diag[i + 1] = u_i - f * d_next;
                if i + 2 < n {
                    upper2[i] = upper[i + 1];
                    upper[i + 1] = -f * upper2[i];
                }
                rhs.swap(i, i + 1);
                rhs[i + 1] -= f * rhs[i];
            }
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            let mut v = rhs[i];
            if i + 1 < n {
                v -= upper[i] * x[i + 1];
            }
            if i + 2 < n {
                v -= upper2[i] * x[i + 2];
            }
            if diag[i] == 0.0 {
                return Err(Singular);
            }
            x[i] = v / diag[i];
        }
        if x.iter().all(|v| v.is_finite()) {
            Ok(x)
        } else {
            Err(Singular)
        }
    }
}

/// The interior rows of every C2 spline:
/// `h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i d_{i-1} + h_{i-1} d_i)`.
fn interior_rows(sec: &Secants, t: &mut Tridiagonal, rhs: &mut [f64]) {
    let (h, d) = (&sec.h, &sec.delta);
    for i in 1..h.len() {
        t.lower[i] = h[i];
        t.diag[i] = 2.0 * (h[i - 1] + h[i]);
        t.upper[i] = h[i - 1];
        rhs[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    }
}

fn spline(sec: &Secants, ends: EndCondition) -> std::result::Result<Vec<f64>, Singular> {
    let n = sec.segments() + 1;
    let d = &sec.delta;
    let mut t = Tridiagonal::zeros(n);
    let mut rhs = vec![0.0; n];
    interior_rows(sec, &mut t, &mut rhs);
    match ends {
        EndCondition::Natural => {
            // y'' = 0 at both ends.
            t.diag[0] = 2.0;
            t.upper[0] = 1.0;
            rhs[0] = 3.0 * d[0];
            t.lower[n - 1] = 1.0;
            t.diag[n - 1] = 2.0;
            rhs[n - 1] = 3.0 * d[n - 2];
        }
        EndCondition::Clamped(start, end) => {
            t.diag[0] = 1.0;
            rhs[0] = start;
            t.diag[n - 1] = 1.0;
            rhs[n - 1] = end;
        }
    }
    t.solve(&rhs)
}

/// SciPy's `CubicSpline(bc_type="not-a-knot")`, with its special cases: two knots give the line,
/// three the parabola through them.
fn not_a_knot(sec: &Secants) -> std::result::Result<Vec<f64>, Singular> {
    let (h, d) = (&sec.h, &sec.delta);
    let segs = h.len();
    let n = segs + 1;
    match segs {
        1 => return Ok(vec![d[0]; 2]),
        2 => {
            let c = (d[1] - d[0]) / (h[0] + h[1]);
            return Ok(vec![d[0] - c * h[0], d[0] + c * h[0], d[1] + c * h[1]]);
        }
        _ => {}
    }
    let mut t = Tridiagonal::zeros(n);
    let mut rhs = vec![0.0; n];
    interior_rows(sec, &mut t, &mut rhs);
    let w = h[0] + h[1];
    t.diag[0] = h[1];
    t.upper[0] = w;
    rhs[0] = ((h[0] + 2.0 * w) * h[1] * d[0] + h[0] * h[0] * d[1]) / w;
    let w = h[segs - 1] + h[segs - 2];
    t.lower[n - 1] = w;
    t.diag[n - 1] = h[segs - 2];
    rhs[n - 1] = (h[segs - 1] * h[segs - 1] * d[segs - 2]
        + (2.0 * w + h[segs - 1]) * h[segs - 2] * d[segs - 1])
        / w;
    t.solve(&rhs)
}

/// Periodic C2 spline: knot n-1 is knot 0, so the unknowns are m_0..m_{n-2} and every row is an
/// interior row with cyclic neighbours: a cyclic tridiagonal system, solved in O(n) by the
/// Sherman-Morrison formula around one tridiagonal solve pair.
fn periodic(sec: &Secants) -> std::result::Result<Vec<f64>, Singular> {
    let (h, d) = (&sec.h, &sec.delta);
    let k = h.len();
    let mut t = Tridiagonal::zeros(k);
    let mut rhs = vec![0.0; k];
    // Corner coefficients: row 0 on m_{k-1}, row k-1 on m_0.
    let (mut corner_lo, mut corner_hi) = (0.0, 0.0);
    for i in 0..k {
        let p = (i + k - 1) % k;
        t.diag[i] += 2.0 * (h[p] + h[i]);
        rhs[i] = 3.0 * (h[i] * d[p] + h[p] * d[i]);
        // Coefficients of m_p (h_i) and m_{i+1} (h_p); with k <= 2 the cyclic neighbours are
        // ordinary ones (or the knot itself), so they fold into the band.
        for (col, coef) in [(p, h[i]), ((i + 1) % k, h[p])] {
            match col {
                c if c == i => t.diag[i] += coef,
                c if c + 1 == i => t.lower[i] += coef,
                c if c == i + 1 => t.upper[i] += coef,
                _ if i == 0 => corner_hi += coef,
                _ => corner_lo += coef,
            }
        }
    }
    let mut m = if corner_hi == 0.0 && corner_lo == 0.0 {
        t.solve(&rhs)?
    } else {
        // A = T' + u v^T with T' = T less the corner terms' diagonal share,
        // u = (gamma, 0.., corner_lo), v = (1, 0.., corner_hi / gamma).
        let gamma = -t.diag[0];
        t.diag[0] -= gamma;
        t.diag[k - 1] -= corner_lo * corner_hi / gamma;
        let mut u = vec![0.0; k];
        u[0] = gamma;
        u[k - 1] = corner_lo;
        let y = t.solve(&rhs)?;
        let z = t.solve(&u)?;
        let vy = y[0] + corner_hi / gamma * y[k - 1];
        let vz = z[0] + corner_hi / gamma * z[k - 1];
        let denom = 1.0 + vz;
        if denom == 0.0 || !denom.is_finite() {
            return Err(Singular);
        }
        let f = vy / denom;
        y.iter().zip(&z).map(|(a, b)| a - f * b).collect()
    };
    m.push(m[0]);
    Ok(m)
}

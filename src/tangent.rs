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
            local::<PchipFormula>(sec, closed, out);
            return Ok(());
        }
        TangentRule::CatmullRom => {
            local::<CatmullRomFormula>(sec, closed, out);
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

/// The scalar a rule's formulas are written in: `f64` for the plan, a dual number for the
/// gradients (docs/model.md §13), which differentiate the very formulas the plan evaluates.
pub(crate) trait Scalar: num_dual::DualNum<f64> + Copy {}
impl<D: num_dual::DualNum<f64> + Copy> Scalar for D {}

/// A local rule's formula at one knot, from the two secants around it (or, at an open end,
/// the end secant and its neighbour), generic in the scalar.
trait LocalFormula {
    fn interior<D: Scalar>(h_prev: D, d_prev: D, h_next: D, d_next: D) -> D;
    fn end<D: Scalar>(h_end: D, h_next: D, d_end: D, d_next: D) -> D;
}

/// Fritsch–Carlson/Butland inside, SciPy's three-point edge case at the ends.
struct PchipFormula;
/// The `|h|`-weighted mean of the neighbouring secants, the end secant at the ends.
struct CatmullRomFormula;

impl LocalFormula for PchipFormula {
    fn interior<D: Scalar>(h_prev: D, d_prev: D, h_next: D, d_next: D) -> D {
        pchip_interior(h_prev, d_prev, h_next, d_next)
    }
    fn end<D: Scalar>(h_end: D, h_next: D, d_end: D, d_next: D) -> D {
        pchip_end(h_end, h_next, d_end, d_next)
    }
}

impl LocalFormula for CatmullRomFormula {
    fn interior<D: Scalar>(h_prev: D, d_prev: D, h_next: D, d_next: D) -> D {
        catmull_rom_interior(h_prev, d_prev, h_next, d_next)
    }
    fn end<D: Scalar>(_: D, _: D, d_end: D, _: D) -> D {
        d_end
    }
}

/// Which secants (segment indices) knot `i` of a local rule reads, in the order of its
/// formula's arguments `(prev, next)`; `None` for the two-knot line (it reads segment 0 only).
fn local_stencil(i: usize, segs: usize, closed: bool) -> Option<(usize, usize)> {
    let n = segs + 1;
    if i > 0 && i < n - 1 {
        Some((i - 1, i))
    } else if closed {
        // Knot 0 and knot n-1 are one point: its neighbours are segment n-2 and segment 0.
        Some((segs - 1, 0))
    } else if segs == 1 {
        None
    } else if i == 0 {
        Some((0, 1))
    } else {
        Some((segs - 1, segs - 2))
    }
}

/// The tangent of knot `i` under a local rule, from the secants as scalars `h(j)`, `d(j)`.
fn local_at<F: LocalFormula, D: Scalar>(
    i: usize,
    segs: usize,
    closed: bool,
    h: impl Fn(usize) -> D,
    d: impl Fn(usize) -> D,
) -> D {
    let n = segs + 1;
    match local_stencil(i, segs, closed) {
        // Two via-points: the line through them (as SciPy does).
        None => d(0),
        Some((a, b)) if closed || (i > 0 && i < n - 1) => F::interior(h(a), d(a), h(b), d(b)),
        Some((a, b)) => F::end(h(a), h(b), d(a), d(b)),
    }
}

/// A local rule over all knots.
fn local<F: LocalFormula>(sec: &Secants, closed: bool, m: &mut Vec<f64>) {
    let (h, d) = (&sec.h, &sec.delta);
    let segs = h.len();
    m.clear();
    m.resize(segs + 1, 0.0);
    // The interior knots in one tight loop (the planning hot path), the ends by their stencil.
    for i in 1..segs {
        m[i] = F::interior(h[i - 1], d[i - 1], h[i], d[i]);
    }
    for i in [0, segs] {
        m[i] = local_at::<F, f64>(i, segs, closed, |j| h[j], |j| d[j]);
    }
}

/// Fritsch–Carlson/Butland: weighted harmonic mean of same-signed secants, else 0.
fn pchip_interior<D: Scalar>(h_prev: D, d_prev: D, h_next: D, d_next: D) -> D {
    if d_prev * d_next <= 0.0 {
        return D::from(0.0);
    }
    let (hp, hn) = (h_prev.abs(), h_next.abs());
    let w1 = hn * 2.0 + hp;
    let w2 = hn + hp * 2.0;
    (w1 + w2) / (w1 / d_prev + w2 / d_next)
}

/// SciPy's `PchipInterpolator._edge_case`: the three-point formula, kept shape preserving.
fn pchip_end<D: Scalar>(h0: D, h1: D, d0: D, d1: D) -> D {
    let (h0, h1) = (h0.abs(), h1.abs());
    if h0 + h1 == 0.0 {
        return D::from(0.0);
    }
    let m = ((h0 * 2.0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if sign(m.re()) != sign(d0.re()) {
        D::from(0.0)
    } else if sign(d0.re()) != sign(d1.re()) && m.abs() > d0.abs() * 3.0 {
        d0 * 3.0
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
fn catmull_rom_interior<D: Scalar>(h_prev: D, d_prev: D, h_next: D, d_next: D) -> D {
    let (wp, wn) = (h_prev.abs(), h_next.abs());
    if wp + wn == 0.0 {
        D::from(0.0)
    } else {
        (wp * d_prev + wn * d_next) / (wp + wn)
    }
}

/// The secants extended by two at each end, `mm[k + 2] = delta_k` for k in -2 ..= n (n + 3
/// entries): extrapolated linearly on an open set, taken across the seam on a closed one.
fn akima_extended(d: &[f64], closed: bool) -> Vec<f64> {
    let segs = d.len();
    let n = segs + 1;
    let mut mm = vec![0.0; n + 3];
    mm[2..n + 1].copy_from_slice(d);
    if closed {
        mm[1] = d[akima_cyclic(-1, segs)];
        mm[0] = d[akima_cyclic(-2, segs)];
        mm[n + 1] = d[akima_cyclic(0, segs)];
        mm[n + 2] = d[akima_cyclic(1, segs)];
    } else {
        mm[1] = 2.0 * mm[2] - mm[3];
        mm[0] = 2.0 * mm[1] - mm[2];
        mm[n + 1] = 2.0 * mm[n] - mm[n - 1];
        mm[n + 2] = 2.0 * mm[n + 1] - mm[n];
    }
    mm
}

/// The secant index of extended index `k` across a closed set's seam.
fn akima_cyclic(k: isize, segs: usize) -> usize {
    #[allow(clippy::cast_possible_wrap)] // segs is a via-point count, far below isize::MAX
    let s = segs as isize;
    k.rem_euclid(s) as usize
}

/// The transpose of [`akima_extended`] (a linear map): the secants' share of `mm_bar`.
fn akima_extended_vjp(mut mm_bar: Vec<f64>, segs: usize, closed: bool) -> Vec<f64> {
    let n = segs + 1;
    let mut d_bar = vec![0.0; segs];
    if closed {
        for (k, e) in [(-1, 1), (-2, 0), (0, n + 1), (1, n + 2)] {
            d_bar[akima_cyclic(k, segs)] += mm_bar[e];
        }
    } else {
        // In the reverse order of the assignments.
        let b = mm_bar[n + 2];
        mm_bar[n + 1] += 2.0 * b;
        mm_bar[n] -= b;
        let b = mm_bar[n + 1];
        mm_bar[n] += 2.0 * b;
        mm_bar[n - 1] -= b;
        let b = mm_bar[0];
        mm_bar[1] += 2.0 * b;
        mm_bar[2] -= b;
        let b = mm_bar[1];
        mm_bar[2] += 2.0 * b;
        mm_bar[3] -= b;
    }
    for (k, db) in d_bar.iter_mut().enumerate() {
        *db += mm_bar[k + 2];
    }
    d_bar
}

/// Akima's weights `(f1, f2)` of knot i from its window `mm[i..i + 4]`.
fn akima_weights<D: Scalar>(w: &[D; 4], modified: bool) -> (D, D) {
    let weight = |a: D, b: D| {
        if modified {
            (b - a).abs() + (b + a).abs() * 0.5
        } else {
            (b - a).abs()
        }
    };
    (weight(w[2], w[3]), weight(w[0], w[1]))
}

/// Akima's slope at knot i from its window `mm[i..i + 4]`; `floor` is `1e-9` of the largest
/// weight sum of the set, below which the slope is undefined.
fn akima_slope<D: Scalar>(w: &[D; 4], modified: bool, floor: f64) -> D {
    let (f1, f2) = akima_weights(w, modified);
    let f12 = f1 + f2;
    if f12 > floor {
        (f1 * w[1] + f2 * w[2]) / f12
    } else {
        // Slope undefined (m1 == m2 != m3 == m4): SciPy's fill value.
        (w[3] + w[0]) * 0.5
    }
}

/// Knot i's window of the extended secants, and the floor of [`akima_slope`].
fn akima_windows(mm: &[f64], n: usize, modified: bool) -> (impl Fn(usize) -> [f64; 4] + '_, f64) {
    let window = |i: usize| [mm[i], mm[i + 1], mm[i + 2], mm[i + 3]];
    let f12_max = (0..n)
        .map(|i| {
            let (f1, f2) = akima_weights(&window(i), modified);
            f1 + f2
        })
        .fold(f64::NEG_INFINITY, f64::max);
    (window, 1e-9 * f12_max)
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
    let mm = akima_extended(d, closed);
    let (window, floor) = akima_windows(&mm, n, modified);
    (0..n)
        .map(|i| akima_slope(&window(i), modified, floor))
        .collect()
}

enum EndCondition {
    Natural,
    Clamped(f64, f64),
}

/// A tridiagonal matrix: row i is `lower[i] x_{i-1} + diag[i] x_i + upper[i] x_{i+1}`
/// (`lower[0]` and `upper[n-1]` unused). Solves in O(n) time and memory.
#[derive(Clone)]
struct Tridiagonal<D = f64> {
    lower: Vec<D>,
    diag: Vec<D>,
    upper: Vec<D>,
}

/// Why a spline system has no solution (a pivot that is zero or not finite).
#[derive(Debug)]
struct Singular;

impl<D: Scalar> Tridiagonal<D> {
    fn zeros(n: usize) -> Self {
        let z = D::from(0.0);
        Tridiagonal {
            lower: vec![z; n],
            diag: vec![z; n],
            upper: vec![z; n],
        }
    }
}

impl Tridiagonal {
    /// The transposed matrix: row i of A^T is column i of A.
    fn transposed(&self) -> Self {
        let n = self.diag.len();
        let mut t = Tridiagonal::zeros(n);
        t.diag.copy_from_slice(&self.diag);
        for i in 1..n {
            t.lower[i] = self.upper[i - 1];
            t.upper[i - 1] = self.lower[i];
        }
        t
    }

    /// Gaussian elimination with partial pivoting (one row swap at most per step, so the upper
    /// factor has two bands): stable for any nonsingular system.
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

/// A C2 rule's linear system `A m = r`: tridiagonal, with the two corner entries of a periodic
/// spline (row 0 on the last unknown, the last row on the first), generic in the scalar so
/// that the gradients differentiate the very assembly the plan solves (docs/model.md §13).
struct System<D = f64> {
    band: Tridiagonal<D>,
    rhs: Vec<D>,
    /// `(row k-1 on m_0, row 0 on m_{k-1})`; zero but for a periodic spline of 3+ unknowns.
    corners: (D, D),
}

impl<D: Scalar> System<D> {
    fn zeros(n: usize) -> Self {
        System {
            band: Tridiagonal::zeros(n),
            rhs: vec![D::from(0.0); n],
            corners: (D::from(0.0), D::from(0.0)),
        }
    }

    /// `r - A m` for given unknowns `m` (constants): what the adjoint differentiates.
    fn residual(&self, m: &[f64]) -> Vec<D> {
        let n = self.rhs.len();
        let t = &self.band;
        (0..n)
            .map(|i| {
                let mut a = t.diag[i] * m[i];
                if i > 0 {
                    a += t.lower[i] * m[i - 1];
                }
                if i + 1 < n {
                    a += t.upper[i] * m[i + 1];
                }
                if i == 0 && n > 1 {
                    a += self.corners.1 * m[n - 1];
                }
                if i + 1 == n && n > 1 {
                    a += self.corners.0 * m[0];
                }
                self.rhs[i] - a
            })
            .collect()
    }
}

impl System {
    /// The solution of `A m = rhs` (the system's own right-hand side unless `rhs` is given).
    fn solve_with(&self, rhs: &[f64]) -> std::result::Result<Vec<f64>, Singular> {
        let (corner_lo, corner_hi) = self.corners;
        let mut t = self.band.clone();
        if corner_hi == 0.0 && corner_lo == 0.0 {
            return t.solve(rhs);
        }
        let k = rhs.len();
        // A = T' + u v^T with T' = T less the corner terms' diagonal share,
        // u = (gamma, 0.., corner_lo), v = (1, 0.., corner_hi / gamma).
        let gamma = -t.diag[0];
        t.diag[0] -= gamma;
        t.diag[k - 1] -= corner_lo * corner_hi / gamma;
        let mut u = vec![0.0; k];
        u[0] = gamma;
        u[k - 1] = corner_lo;
        let y = t.solve(rhs)?;
        let z = t.solve(&u)?;
        let vy = y[0] + corner_hi / gamma * y[k - 1];
        let vz = z[0] + corner_hi / gamma * z[k - 1];
        let denom = 1.0 + vz;
        if denom == 0.0 || !denom.is_finite() {
            return Err(Singular);
        }
        let f = vy / denom;
        Ok(y.iter().zip(&z).map(|(a, b)| a - f * b).collect())
    }

    fn solve(&self) -> std::result::Result<Vec<f64>, Singular> {
        self.solve_with(&self.rhs)
    }

    /// `A^T` with the same right-hand side slot (for the adjoint solve).
    fn transposed(&self) -> Self {
        System {
            band: self.band.transposed(),
            rhs: self.rhs.clone(),
            corners: (self.corners.1, self.corners.0),
        }
    }
}

/// The interior rows of every C2 spline:
/// `h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i d_{i-1} + h_{i-1} d_i)`.
fn interior_rows<D: Scalar>(h: &[D], d: &[D], sys: &mut System<D>) {
    let t = &mut sys.band;
    for i in 1..h.len() {
        t.lower[i] = h[i];
        t.diag[i] = (h[i - 1] + h[i]) * 2.0;
        t.upper[i] = h[i - 1];
        sys.rhs[i] = (h[i] * d[i - 1] + h[i - 1] * d[i]) * 3.0;
    }
}

/// The natural or clamped spline's system.
fn spline_system<D: Scalar>(h: &[D], d: &[D], ends: &EndCondition) -> System<D> {
    let n = h.len() + 1;
    let mut sys = System::zeros(n);
    interior_rows(h, d, &mut sys);
    let (one, two) = (D::from(1.0), D::from(2.0));
    let t = &mut sys.band;
    match *ends {
        EndCondition::Natural => {
            // y'' = 0 at both ends.
            t.diag[0] = two;
            t.upper[0] = one;
            sys.rhs[0] = d[0] * 3.0;
            t.lower[n - 1] = one;
            t.diag[n - 1] = two;
            sys.rhs[n - 1] = d[n - 2] * 3.0;
        }
        EndCondition::Clamped(start, end) => {
            t.diag[0] = one;
            sys.rhs[0] = D::from(start);
            t.diag[n - 1] = one;
            sys.rhs[n - 1] = D::from(end);
        }
    }
    sys
}

fn spline(sec: &Secants, ends: EndCondition) -> std::result::Result<Vec<f64>, Singular> {
    spline_system(&sec.h, &sec.delta, &ends).solve()
}

/// Not-a-knot with two or three knots: the line, or the parabola through them (no system).
fn not_a_knot_small<D: Scalar>(h: &[D], d: &[D]) -> Vec<D> {
    if h.len() == 1 {
        return vec![d[0]; 2];
    }
    let c = (d[1] - d[0]) / (h[0] + h[1]);
    vec![d[0] - c * h[0], d[0] + c * h[0], d[1] + c * h[1]]
}

/// The not-a-knot system (four or more knots): the third derivative continuous across the
/// second and the second-to-last knots.
fn not_a_knot_system<D: Scalar>(h: &[D], d: &[D]) -> System<D> {
    let segs = h.len();
    let n = segs + 1;
    let mut sys = System::zeros(n);
    interior_rows(h, d, &mut sys);
    let w = h[0] + h[1];
    sys.band.diag[0] = h[1];
    sys.band.upper[0] = w;
    sys.rhs[0] = ((h[0] + w * 2.0) * h[1] * d[0] + h[0] * h[0] * d[1]) / w;
    let w = h[segs - 1] + h[segs - 2];
    sys.band.lower[n - 1] = w;
    sys.band.diag[n - 1] = h[segs - 2];
    sys.rhs[n - 1] = (h[segs - 1] * h[segs - 1] * d[segs - 2]
        + (w * 2.0 + h[segs - 1]) * h[segs - 2] * d[segs - 1])
        / w;
    sys
}

/// SciPy's `CubicSpline(bc_type="not-a-knot")`, with its special cases: two knots give the line,
/// three the parabola through them.
fn not_a_knot(sec: &Secants) -> std::result::Result<Vec<f64>, Singular> {
    if sec.segments() <= 2 {
        return Ok(not_a_knot_small(&sec.h, &sec.delta));
    }
    not_a_knot_system(&sec.h, &sec.delta).solve()
}

/// The periodic spline's system: knot n-1 is knot 0, so the unknowns are m_0..m_{n-2} and every
/// row is an interior row with cyclic neighbours.
fn periodic_system<D: Scalar>(h: &[D], d: &[D]) -> System<D> {
    let k = h.len();
    let mut sys = System::zeros(k);
    let zero = D::from(0.0);
    let (mut corner_lo, mut corner_hi) = (zero, zero);
    let t = &mut sys.band;
    for i in 0..k {
        let p = (i + k - 1) % k;
        t.diag[i] += (h[p] + h[i]) * 2.0;
        sys.rhs[i] = (h[i] * d[p] + h[p] * d[i]) * 3.0;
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
    sys.corners = (corner_lo, corner_hi);
    sys
}

/// Periodic C2 spline: a cyclic tridiagonal system, solved in O(n) by the Sherman-Morrison
/// formula around one tridiagonal solve pair.
fn periodic(sec: &Secants) -> std::result::Result<Vec<f64>, Singular> {
    let mut m = periodic_system(&sec.h, &sec.delta).solve()?;
    m.push(m[0]);
    Ok(m)
}

// ---------------------------------------------------------------------------------------------
// Derivatives (docs/model.md §13): the transpose of each rule's Jacobian, applied to the
// tangents' adjoint `m_bar`, in O(n) for every rule. Local rules and Akima differentiate their
// per-knot formulas with dual numbers over the few secants each reads; C2 rules take one adjoint
// solve `A^T lambda = m_bar` and differentiate the residual `r - A m` of their own assembly.

use crate::real::{derivatives, seed, Dual};

/// `(f, df/dx_k)` of a dual number.
fn split<const N: usize>(x: Dual<N>) -> (f64, [f64; N]) {
    (x.re, derivatives(&x))
}

/// The adjoint of the secants `(h_bar, delta_bar)` given the adjoint `m_bar` of the tangents
/// `m` that `tangents(rule, sec, closed, ..)` returned.
pub(crate) fn tangents_vjp(
    rule: &TangentRule,
    sec: &Secants,
    closed: bool,
    m: &[f64],
    m_bar: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let segs = sec.segments();
    let mut h_bar = vec![0.0; segs];
    let mut d_bar = vec![0.0; segs];
    match rule {
        TangentRule::Pchip => local_vjp::<PchipFormula>(sec, closed, m_bar, &mut h_bar, &mut d_bar),
        TangentRule::CatmullRom => {
            local_vjp::<CatmullRomFormula>(sec, closed, m_bar, &mut h_bar, &mut d_bar);
        }
        TangentRule::Akima => d_bar = akima_vjp(sec, closed, false, m_bar),
        TangentRule::Makima => d_bar = akima_vjp(sec, closed, true, m_bar),
        TangentRule::Given(_) => {}
        TangentRule::NotAKnot if segs <= 2 => {
            let (h, d) = (&sec.h, &sec.delta);
            let hd: Vec<Dual<4>> = (0..segs).map(|j| seed(h[j], 2 * j)).collect();
            let dd: Vec<Dual<4>> = (0..segs).map(|j| seed(d[j], 2 * j + 1)).collect();
            for (mi, &mb) in not_a_knot_small(&hd, &dd).into_iter().zip(m_bar) {
                let (_, g) = split(mi);
                for j in 0..segs {
                    h_bar[j] += mb * g[2 * j];
                    d_bar[j] += mb * g[2 * j + 1];
                }
            }
        }
        TangentRule::Natural
        | TangentRule::NotAKnot
        | TangentRule::Clamped { .. }
        | TangentRule::Periodic => c2_vjp(rule, sec, m, m_bar, &mut h_bar, &mut d_bar),
    }
    (h_bar, d_bar)
}

fn local_vjp<F: LocalFormula>(
    sec: &Secants,
    closed: bool,
    m_bar: &[f64],
    h_bar: &mut [f64],
    d_bar: &mut [f64],
) {
    let (h, d) = (&sec.h, &sec.delta);
    let segs = h.len();
    for (i, &mb) in m_bar.iter().enumerate() {
        if mb == 0.0 {
            continue;
        }
        let Some((a, b)) = local_stencil(i, segs, closed) else {
            d_bar[0] += mb; // the line: m = delta_0
            continue;
        };
        // Variables: h_a, d_a, h_b, d_b.
        let var = |j: usize, k_h: usize, k_d: usize| -> (Dual<4>, Dual<4>) {
            (seed(h[j], k_h), seed(d[j], k_d))
        };
        let ((ha, da), (hb, db)) = (var(a, 0, 1), var(b, 2, 3));
        let pick = |j: usize| if j == a { (ha, da) } else { (hb, db) };
        let (_, g) = split(local_at::<F, Dual<4>>(
            i,
            segs,
            closed,
            |j| pick(j).0,
            |j| pick(j).1,
        ));
        h_bar[a] += mb * g[0];
        d_bar[a] += mb * g[1];
        h_bar[b] += mb * g[2];
        d_bar[b] += mb * g[3];
    }
}

fn akima_vjp(sec: &Secants, closed: bool, modified: bool, m_bar: &[f64]) -> Vec<f64> {
    let d = &sec.delta;
    let segs = d.len();
    let n = segs + 1;
    if segs == 1 {
        return vec![m_bar[0] + m_bar[1]];
    }
    let mm = akima_extended(d, closed);
    let (window, floor) = akima_windows(&mm, n, modified);
    let mut mm_bar = vec![0.0; mm.len()];
    for (i, &mb) in m_bar.iter().enumerate() {
        let w = window(i);
        let wd: [Dual<4>; 4] = std::array::from_fn(|k| seed(w[k], k));
        let (_, g) = split(akima_slope(&wd, modified, floor));
        for k in 0..4 {
            mm_bar[i + k] += mb * g[k];
        }
    }
    akima_extended_vjp(mm_bar, segs, closed)
}

/// A C2 rule's system from its secants, in any scalar.
fn c2_system<D: Scalar>(rule: &TangentRule, h: &[D], d: &[D]) -> System<D> {
    match rule {
        TangentRule::Natural => spline_system(h, d, &EndCondition::Natural),
        TangentRule::Clamped { start, end } => {
            spline_system(h, d, &EndCondition::Clamped(*start, *end))
        }
        TangentRule::NotAKnot => not_a_knot_system(h, d),
        _ => periodic_system(h, d),
    }
}

/// The segments row `i` of a C2 rule's system reads (its h and delta).
fn c2_stencil(rule: &TangentRule, i: usize, rows: usize, segs: usize) -> Vec<usize> {
    match rule {
        TangentRule::Periodic => {
            let p = (i + segs - 1) % segs;
            if p == i {
                vec![i]
            } else {
                vec![p, i]
            }
        }
        _ if i > 0 && i + 1 < rows => vec![i - 1, i],
        TangentRule::Natural if i == 0 => vec![0],
        TangentRule::Natural => vec![segs - 1],
        TangentRule::NotAKnot if i == 0 => vec![0, 1],
        TangentRule::NotAKnot => vec![segs - 1, segs - 2],
        _ => vec![],
    }
}

/// One adjoint solve and the residual's derivative, with the secants coloured so that no row
/// reads two segments of one colour: `j mod 3`, and colour 3 for the last segment (the seam of
/// a periodic spline). Four colours, each an h and a delta: eight dual directions, whatever n.
fn c2_vjp(
    rule: &TangentRule,
    sec: &Secants,
    m: &[f64],
    m_bar: &[f64],
    h_bar: &mut [f64],
    d_bar: &mut [f64],
) {
    let segs = sec.segments();
    let colour = |j: usize| if j + 1 == segs { 3 } else { j % 3 };
    let periodic = matches!(rule, TangentRule::Periodic);
    let rows = if periodic { segs } else { segs + 1 };
    let mut rhs = m_bar[..rows].to_vec();
    if periodic {
        rhs[0] += m_bar[segs]; // m_{n-1} is m_0
    }
    // The forward solve succeeded, so A (and A^T) is nonsingular.
    let Ok(lambda) = c2_system(rule, &sec.h, &sec.delta)
        .transposed()
        .solve_with(&rhs)
    else {
        return;
    };
    let h: Vec<Dual<8>> = (0..segs).map(|j| seed(sec.h[j], colour(j))).collect();
    let d: Vec<Dual<8>> = (0..segs)
        .map(|j| seed(sec.delta[j], 4 + colour(j)))
        .collect();
    let residual = c2_system(rule, &h, &d).residual(&m[..rows]);
    for (i, (r, &l)) in residual.into_iter().zip(&lambda).enumerate() {
        let (_, g) = split(r);
        for j in c2_stencil(rule, i, rows, segs) {
            h_bar[j] += l * g[colour(j)];
            d_bar[j] += l * g[4 + colour(j)];
        }
    }
}

impl Secants {
    /// The adjoint of the knots `(x_bar, y_bar)` given that of the steps and secants, for the
    /// data `x`, `y` these secants were made from with `zero_step`.
    pub(crate) fn vjp(
        &self,
        zero_step: f64,
        h_bar: &[f64],
        d_bar: &[f64],
        x_bar: &mut [f64],
        y_bar: &mut [f64],
    ) {
        for j in 0..self.segments() {
            let h = self.h[j];
            let mut hb = h_bar[j];
            if h.abs() > zero_step {
                let g = d_bar[j] / h;
                y_bar[j + 1] += g;
                y_bar[j] -= g;
                hb -= self.delta[j] * g;
            }
            x_bar[j + 1] += hb;
            x_bar[j] -= hb;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `m_bar . dm/d(h, delta)` by central differences of the rule itself.
    fn fd_vjp(
        rule: &TangentRule,
        sec: &Secants,
        closed: bool,
        m_bar: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let f = |s: &Secants| -> f64 {
            let m = tangents(rule, s, closed, Interpolant::Polar).unwrap();
            m.iter().zip(m_bar).map(|(a, b)| a * b).sum()
        };
        let step = 1e-6;
        let mut out = (vec![0.0; sec.h.len()], vec![0.0; sec.h.len()]);
        for j in 0..sec.h.len() {
            for which in 0..2 {
                let mut p = sec.clone();
                let mut q = sec.clone();
                let (a, b) = if which == 0 {
                    (&mut p.h[j], &mut q.h[j])
                } else {
                    (&mut p.delta[j], &mut q.delta[j])
                };
                *a += step;
                *b -= step;
                let g = (f(&p) - f(&q)) / (2.0 * step);
                if which == 0 {
                    out.0[j] = g;
                } else {
                    out.1[j] = g;
                }
            }
        }
        out
    }

    #[test]
    fn every_rules_vjp_is_the_transpose_of_its_jacobian() {
        let x = [0.0, 0.7, 1.5, 2.1, 3.2, 4.0, 5.1, std::f64::consts::TAU];
        let y = [0.3, 0.9, 0.4, 0.5, 1.2, 0.8, 0.2, 0.3];
        for closed in [false, true] {
            for rule in [
                TangentRule::Pchip,
                TangentRule::CatmullRom,
                TangentRule::Akima,
                TangentRule::Makima,
                TangentRule::Natural,
                TangentRule::NotAKnot,
                TangentRule::Clamped {
                    start: 0.2,
                    end: -0.4,
                },
                TangentRule::Periodic,
            ] {
                if matches!(rule, TangentRule::Periodic) && !closed {
                    continue;
                }
                for n in [2, 3, 4, 8] {
                    if closed && n < 3 {
                        continue;
                    }
                    let (xs, mut ys) = (x[..n].to_vec(), y[..n].to_vec());
                    if closed {
                        ys[n - 1] = ys[0];
                    }
                    let sec = Secants::new(&xs, &ys, 0.0);
                    let m = tangents(&rule, &sec, closed, Interpolant::Polar).unwrap();
                    let m_bar: Vec<f64> = (0..n).map(|i| 1.0 + 0.37 * i as f64).collect();
                    let (hb, db) = tangents_vjp(&rule, &sec, closed, &m, &m_bar);
                    let (fh, fdd) = fd_vjp(&rule, &sec, closed, &m_bar);
                    for j in 0..n - 1 {
                        assert!(
                            (hb[j] - fh[j]).abs() < 1e-6 && (db[j] - fdd[j]).abs() < 1e-6,
                            "{} n={n} closed={closed} segment {j}: ({}, {}) vs ({}, {})",
                            rule.name(),
                            hb[j],
                            db[j],
                            fh[j],
                            fdd[j]
                        );
                    }
                }
            }
        }
    }
}

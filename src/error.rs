//! The one error type of the crate.
//!
//! Every variant carries the numbers that explain it. Errors about one via-point set carry the
//! set's index in the batch (`set`, 0 for a lone set) and, where one is to blame, the via-point's
//! index; [`GnomonError::in_set`] re-labels an error when a batch assembles sets.

use std::path::PathBuf;
use std::sync::Arc;

/// Which interpolant a tangent-rule error is about (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolant {
    /// `R(theta)`, the left/right motion.
    Polar,
    /// `l(phi)` or `l(theta)`, the up/down motion.
    Radial,
}

impl std::fmt::Display for Interpolant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Interpolant::Polar => "polar",
            Interpolant::Radial => "radial",
        })
    }
}

/// The unit an angle was given in (errors quote values in the input's unit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AngleUnit {
    #[default]
    Rad,
    Deg,
}

impl std::fmt::Display for AngleUnit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AngleUnit::Rad => "rad",
            AngleUnit::Deg => "deg",
        })
    }
}

/// A number in a message: the shortest round-trip form for ordinary magnitudes, scientific
/// notation (`1e308`, not 309 digits) for very large or very small ones.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Why a phi is refused: no gnomonic image, or too close to pi/2 for f32.
fn phi_why(value: f64, unit: AngleUnit) -> &'static str {
    let rad = match unit {
        AngleUnit::Rad => value,
        AngleUnit::Deg => value.to_radians(),
    };
    if (0.0..std::f64::consts::FRAC_PI_2).contains(&rad) {
        "within one f32 step of 90 deg, where the GPU cannot evaluate it (the largest phi accepted \
         is 1.5707962513 rad, the largest f32 below pi/2)"
    } else {
        "the point has no gnomonic image"
    }
}

/// Everything that can go wrong in gnomon, with the offending values.
#[derive(Clone, Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GnomonError {
    #[error("set {set}, via-point {index}: {field} = {} is not a finite number", num(*value))]
    NonFinite {
        set: usize,
        index: usize,
        field: &'static str,
        value: f64,
    },
    #[error("set {set}: {count} via-point(s) given, at least 2 are needed")]
    TooFewViaPoints { set: usize, count: usize },
    #[error("set {set}: theta, phi and l have different lengths ({theta}, {phi}, {l})")]
    LengthMismatch {
        set: usize,
        theta: usize,
        phi: usize,
        l: usize,
    },
    #[error(
        "set {set}, via-point {index}: theta = {} {unit} is not greater than the previous {} {unit} \
         (theta must increase strictly; unwrap loops, e.g. 20, ..., 380 deg)",
        num(*value), num(*previous)
    )]
    ThetaNotIncreasing {
        set: usize,
        index: usize,
        previous: f64,
        value: f64,
        /// The unit of `previous` and `value`: the input's.
        unit: AngleUnit,
    },
    #[error(
        "set {set}, via-point {index}: phi = {} {unit} is outside [0, 90) deg: {}",
        num(*value),
        phi_why(*value, *unit)
    )]
    PhiOutOfRange {
        set: usize,
        index: usize,
        value: f64,
        /// The unit of `value`: the input's.
        unit: AngleUnit,
    },
    #[error("set {set}, via-point {index}: l = {} m is not positive", num(*value))]
    LengthNotPositive {
        set: usize,
        index: usize,
        value: f64,
    },
    #[error(
        "set {set}: the periodic rule needs a closed set (theta span {span} rad is not a multiple of 2 pi, \
         or phi/l differ at the ends)"
    )]
    PeriodicOnOpenSet { set: usize, span: f64 },
    #[error(
        "set {set}: the C2 rule `{rule}` is ill-posed for l under radial law `phi` (phi reverses along the \
         via-points); use radial law `theta` to get a C2 l"
    )]
    C2RuleUnderRadialPhi { set: usize, rule: &'static str },
    #[error(
        "set {set}: the {interpolant} rule `{rule}` needs {expected} tangent value(s), {got} given"
    )]
    TangentCount {
        set: usize,
        interpolant: Interpolant,
        rule: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("unknown tangent rule `{name}` (one of: {known})")]
    UnknownRule { name: String, known: String },
    #[error(
        "set {set}: the {interpolant} C2 spline system of rule `{rule}` is singular (knot steps too \
         uneven or not finite)"
    )]
    SingularSpline {
        set: usize,
        interpolant: Interpolant,
        rule: &'static str,
    },
    #[error(
        "set {set}: {interpolant}_tangents are given but the {interpolant} rule `{rule}` does not use them \
         (only `clamped` and `given` do)"
    )]
    TangentsIgnored {
        set: usize,
        interpolant: Interpolant,
        rule: &'static str,
    },
    #[error(
        "set {set}: the duration {} s is outside [{}, {}] s (the f32 range of the GPU's rates and jerks; \
         check omega or the duration)",
        num(*duration), crate::time::MIN_DURATION, crate::time::MAX_DURATION
    )]
    DurationOutOfRange { set: usize, duration: f64 },
    #[error("set {set}, via-point {index}: the {interpolant} tangent {} is not finite", num(*value))]
    TangentNotFinite {
        set: usize,
        index: usize,
        interpolant: Interpolant,
        value: f64,
    },
    #[error("set {set}: evaluation produced a non-finite {what} at t = {} s (input too large?)", num(*t))]
    NonFiniteResult {
        set: usize,
        what: &'static str,
        t: f64,
    },
    #[error(
        "set {set}: its figures leave the f32 range of the GPU (above 3.4e38; l runs to {} .. {} m, \
         far outside its via-points): not evaluated on either backend",
        num(*l_min), num(*l_max)
    )]
    OutOfF32Range { set: usize, l_min: f64, l_max: f64 },
    #[error("arm: {name} = {} is invalid ({why})", num(*value))]
    BadArmParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("arm: {body} mass = {} kg is negative", num(*value))]
    NegativeMass { body: &'static str, value: f64 },
    #[error(
        "arm: the {body} inertias ({ixx}, {iyy}, {izz}) kg m^2 violate the triangle inequality \
         (each must be at most the sum of the other two, all >= 0)"
    )]
    InertiaTriangle {
        body: &'static str,
        ixx: f64,
        iyy: f64,
        izz: f64,
    },
    #[error("time law: omega = {} rad/s must be finite and > 0", num(*value))]
    BadOmega { value: f64 },
    #[error("time law: duration = {} s must be finite and > 0", num(*value))]
    BadDuration { value: f64 },
    #[error("samples = {value}: at least 2 samples per set are needed (both ends are included)")]
    TooFewSamples { value: usize },
    #[error("--{option}: {message}")]
    BadOption {
        option: &'static str,
        message: String,
    },
    #[error("{path}: {message}")]
    Job { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: Arc<std::io::Error>,
    },
    #[error("no GPU adapter found ({hint})")]
    NoAdapter { hint: String },
    #[error("GPU device request failed: {message} ({hint})")]
    DeviceRequest { message: String, hint: String },
    #[error("GPU out of memory while {while_doing} ({hint})")]
    GpuOutOfMemory {
        while_doing: &'static str,
        hint: String,
    },
    #[error("GPU error while {while_doing}: {message}")]
    Gpu {
        while_doing: &'static str,
        message: String,
    },
    #[error("GPU device lost: {message}")]
    DeviceLost { message: String },
    #[error("interrupted by a signal; nothing was written")]
    Interrupted,
    #[error("out of memory: {bytes} bytes of {what} could not be allocated")]
    OutOfMemory { bytes: usize, what: &'static str },
    #[error("buffer of {got} samples given, {expected} needed")]
    BufferSize { expected: usize, got: usize },
}

impl GnomonError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        GnomonError::Io {
            path: path.into(),
            source: Arc::new(source),
        }
    }

    /// The same error, labelled with the batch index `set` (for errors about one set).
    pub fn in_set(mut self, set_index: usize) -> Self {
        use GnomonError::*;
        match &mut self {
            NonFinite { set, .. }
            | TooFewViaPoints { set, .. }
            | LengthMismatch { set, .. }
            | ThetaNotIncreasing { set, .. }
            | PhiOutOfRange { set, .. }
            | LengthNotPositive { set, .. }
            | PeriodicOnOpenSet { set, .. }
            | C2RuleUnderRadialPhi { set, .. }
            | TangentCount { set, .. }
            | TangentNotFinite { set, .. }
            | TangentsIgnored { set, .. }
            | SingularSpline { set, .. }
            | OutOfF32Range { set, .. }
            | DurationOutOfRange { set, .. }
            | NonFiniteResult { set, .. } => *set = set_index,
            _ => {}
        }
        self
    }

    /// A short machine-friendly name of the error class, used as the `status` column of summaries.
    pub fn kind(&self) -> &'static str {
        use GnomonError::*;
        match self {
            NonFinite { .. } => "non-finite-input",
            TooFewViaPoints { .. } => "too-few-via-points",
            LengthMismatch { .. } => "length-mismatch",
            ThetaNotIncreasing { .. } => "theta-not-increasing",
            PhiOutOfRange { .. } => "phi-out-of-range",
            LengthNotPositive { .. } => "l-not-positive",
            PeriodicOnOpenSet { .. } => "periodic-on-open-set",
            C2RuleUnderRadialPhi { .. } => "c2-rule-under-radial-phi",
            TangentCount { .. } => "tangent-count",
            TangentNotFinite { .. } => "tangent-not-finite",
            TangentsIgnored { .. } => "tangents-ignored",
            SingularSpline { .. } => "singular-spline",
            OutOfF32Range { .. } => "out-of-f32-range",
            DurationOutOfRange { .. } => "duration-out-of-range",
            NonFiniteResult { .. } => "non-finite-result",
            UnknownRule { .. } => "unknown-rule",
            _ => "error",
        }
    }
}

pub type Result<T, E = GnomonError> = std::result::Result<T, E>;

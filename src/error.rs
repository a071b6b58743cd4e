//! The one error type of the crate.
//!
//! Every variant carries the numbers that explain it. Errors about one via-point set carry the
//! set's index in the batch (`set`, 0 for a lone set) and, where one is to blame, the via-point's
//! index; [`GnomonError::in_set`] re-labels an error when a batch assembles sets.

use std::path::PathBuf;
use std::sync::Arc;

/// Which interpolant a tangent-rule error is about (MODEL §4).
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

/// Everything that can go wrong in gnomon, with the offending values.
#[derive(Clone, Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GnomonError {
    #[error("set {set}, via-point {index}: {field} = {value} is not a finite number")]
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
        "set {set}, via-point {index}: theta = {value} rad is not greater than the previous {previous} rad \
         (theta must increase strictly; unwrap loops, e.g. 20, ..., 380 deg)"
    )]
    ThetaNotIncreasing {
        set: usize,
        index: usize,
        previous: f64,
        value: f64,
    },
    #[error(
        "set {set}, via-point {index}: phi = {value} rad ({deg:.4} deg) is outside [0, pi/2): \
         the point has no gnomonic image",
        deg = value.to_degrees()
    )]
    PhiOutOfRange {
        set: usize,
        index: usize,
        value: f64,
    },
    #[error("set {set}, via-point {index}: l = {value} m is not positive")]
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
    #[error("set {set}, via-point {index}: the {interpolant} tangent {value} is not finite")]
    TangentNotFinite {
        set: usize,
        index: usize,
        interpolant: Interpolant,
        value: f64,
    },
    #[error("set {set}: evaluation produced a non-finite {what} at t = {t} s (input too large?)")]
    NonFiniteResult {
        set: usize,
        what: &'static str,
        t: f64,
    },
    #[error("arm: {name} = {value} is invalid ({why})")]
    BadArmParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("arm: {body} mass = {value} kg is negative")]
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
    #[error("time law: omega = {value} rad/s must be finite and > 0")]
    BadOmega { value: f64 },
    #[error("time law: duration = {value} s must be finite and > 0")]
    BadDuration { value: f64 },
    #[error("samples = {value}: at least 2 samples per set are needed (both ends are included)")]
    TooFewSamples { value: usize },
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
            NonFiniteResult { .. } => "non-finite-result",
            UnknownRule { .. } => "unknown-rule",
            _ => "error",
        }
    }
}

pub type Result<T, E = GnomonError> = std::result::Result<T, E>;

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
    /// Radians.
    #[default]
    Rad,
    /// Degrees.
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
         is 1.570796251296997 rad = 89.999995674289 deg, the largest f32 below pi/2)"
    } else {
        "the point has no gnomonic image"
    }
}

/// Bad input: a via-point set, a method, an arm, an option or the content of an input file.
/// The errors of one set carry the set's index in the batch (`set`, 0 for a lone set) and,
/// where one is to blame, the via-point's index; [`InputError::in_set`] re-labels them when a
/// batch assembles sets. [`InputError::KINDS`] is the one list of the status names a summary's
/// `status` column can hold.
#[derive(Clone, Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// A via-point value is NaN or infinite.
    #[error("set {set}, via-point {index}: {field} = {} is not a finite number", num(*value))]
    NonFinite {
        /// The set's index in the batch.
        set: usize,
        /// The via-point's index in its set.
        index: usize,
        /// Which value: `theta`, `phi` or `l`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A set has fewer than two via-points.
    #[error("set {set}: {count} via-point(s) given, at least 2 are needed")]
    TooFewViaPoints {
        /// The set's index in the batch.
        set: usize,
        /// How many were given.
        count: usize,
    },
    /// theta, phi and l of a set differ in length.
    #[error("set {set}: theta, phi and l have different lengths ({theta}, {phi}, {l})")]
    LengthMismatch {
        /// The set's index in the batch.
        set: usize,
        /// Length of theta.
        theta: usize,
        /// Length of phi.
        phi: usize,
        /// Length of l.
        l: usize,
    },
    /// theta does not increase strictly.
    #[error(
        "set {set}, via-point {index}: theta = {} {unit} is not greater than the previous {} {unit} \
         (theta must increase strictly; unwrap loops, e.g. 20, ..., 380 deg)",
        num(*value), num(*previous)
    )]
    ThetaNotIncreasing {
        /// The set's index in the batch.
        set: usize,
        /// The via-point's index in its set.
        index: usize,
        /// The previous via-point's theta.
        previous: f64,
        /// The value given.
        value: f64,
        /// The unit of `previous` and `value`: the input's.
        unit: AngleUnit,
    },
    /// phi is outside `[0, pi/2)` (or too close to pi/2 for f32).
    #[error(
        "set {set}, via-point {index}: phi = {} {unit} is outside [0, 90) deg: {}",
        num(*value),
        phi_why(*value, *unit)
    )]
    PhiOutOfRange {
        /// The set's index in the batch.
        set: usize,
        /// The via-point's index in its set.
        index: usize,
        /// The value given.
        value: f64,
        /// The unit of `value`: the input's.
        unit: AngleUnit,
    },
    /// l is not positive.
    #[error("set {set}, via-point {index}: l = {} m is not positive", num(*value))]
    LengthNotPositive {
        /// The set's index in the batch.
        set: usize,
        /// The via-point's index in its set.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// The periodic rule was asked for on a set that is not closed.
    #[error(
        "set {set}: the periodic rule needs a closed set (theta span {span} rad is not a multiple of 2 pi, \
         or phi/l differ at the ends)"
    )]
    PeriodicOnOpenSet {
        /// The set's index in the batch.
        set: usize,
        /// The set's theta span (rad).
        span: f64,
    },
    /// A C2 rule was asked for l under radial law phi.
    #[error(
        "set {set}: the C2 rule `{rule}` is ill-posed for l under radial law `phi` (phi reverses along the \
         via-points); use radial law `theta` to get a C2 l"
    )]
    C2RuleUnderRadialPhi {
        /// The set's index in the batch.
        set: usize,
        /// The rule's name.
        rule: &'static str,
    },
    /// The wrong number of given tangents.
    #[error(
        "set {set}: the {interpolant} rule `{rule}` needs {expected} tangent value(s), {got} given"
    )]
    TangentCount {
        /// The set's index in the batch.
        set: usize,
        /// Which interpolant.
        interpolant: Interpolant,
        /// The rule's name.
        rule: &'static str,
        /// How many are needed.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// A tangent rule name gnomon does not know.
    #[error("unknown tangent rule `{name}` (one of: {known})")]
    UnknownRule {
        /// The name given.
        name: String,
        /// The names gnomon knows.
        known: String,
    },
    /// A summary field name that has no gradient (or does not exist).
    #[error("unknown gradient field `{name}` (one of: {known})")]
    UnknownField {
        /// The name given.
        name: String,
        /// The fields that have gradients.
        known: String,
    },
    /// Gradients were asked of a set whose time law has none (docs/model.md §13).
    #[error("set {set}: no gradients for the {law} law: {why}")]
    NoGradient {
        /// The set.
        set: usize,
        /// The law's name.
        law: &'static str,
        /// Why.
        why: &'static str,
    },
    /// A C2 spline system is singular.
    #[error(
        "set {set}: the {interpolant} C2 spline system of rule `{rule}` is singular (knot steps too \
         uneven or not finite)"
    )]
    SingularSpline {
        /// The set's index in the batch.
        set: usize,
        /// Which interpolant.
        interpolant: Interpolant,
        /// The rule's name.
        rule: &'static str,
    },
    /// Tangents were given to a rule that does not use them.
    #[error(
        "set {set}: {interpolant}_tangents are given but the {interpolant} rule `{rule}` does not use them \
         (only `clamped` and `given` do)"
    )]
    TangentsIgnored {
        /// The set's index in the batch.
        set: usize,
        /// Which interpolant.
        interpolant: Interpolant,
        /// The rule's name.
        rule: &'static str,
    },
    /// A set's duration is outside the range both backends evaluate.
    #[error(
        "set {set}: the duration {} s is outside [{}, {}] s (the f32 range of the GPU's rates and jerks); \
         under the {law} law {}",
        num(*duration), crate::contract::MIN_DURATION, crate::contract::MAX_DURATION,
        duration_hint(law)
    )]
    DurationOutOfRange {
        /// The set's index in the batch.
        set: usize,
        /// The duration (s).
        duration: f64,
        /// The time law that gave it ([`crate::TimeLaw::name`]).
        law: &'static str,
    },
    /// A given tangent is NaN or infinite.
    #[error("set {set}, via-point {index}: the {interpolant} tangent {} is not finite", num(*value))]
    TangentNotFinite {
        /// The set's index in the batch.
        set: usize,
        /// The via-point's index in its set.
        index: usize,
        /// Which interpolant.
        interpolant: Interpolant,
        /// The value given.
        value: f64,
    },
    /// The evaluation of a set produced a non-finite number.
    #[error("set {set}: evaluation produced a non-finite {what} at t = {} s (input too large?)", num(*t))]
    NonFiniteResult {
        /// The set's index in the batch.
        set: usize,
        /// What was being computed or allocated.
        what: &'static str,
        /// The sample time (s).
        t: f64,
    },
    /// A set's figures pass the f32 range of the GPU.
    #[error(
        "set {set}: its figures leave the f32 range of the GPU (above 3.4e38; l runs to {} .. {} m, \
         far outside its via-points): not evaluated on either backend",
        num(*l_min), num(*l_max)
    )]
    OutOfF32Range {
        /// The set's index in the batch.
        set: usize,
        /// The lowest l reached (m).
        l_min: f64,
        /// The highest l reached (m).
        l_max: f64,
    },
    /// An arm parameter is not finite or out of its range.
    #[error("arm: {name} = {} is invalid ({why})", num(*value))]
    BadArmParameter {
        /// The name given.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is refused.
        why: &'static str,
    },
    /// A body mass is negative.
    #[error("arm: {body} mass = {} kg is negative", num(*value))]
    NegativeMass {
        /// Which body.
        body: &'static str,
        /// The value given.
        value: f64,
    },
    /// A body's inertias violate the triangle inequality.
    #[error(
        "arm: the {body} inertias ({ixx}, {iyy}, {izz}) kg m^2 violate the triangle inequality \
         (each must be at most the sum of the other two, all >= 0)"
    )]
    InertiaTriangle {
        /// Which body.
        body: &'static str,
        /// Ixx (kg m^2).
        ixx: f64,
        /// Iyy (kg m^2).
        iyy: f64,
        /// Izz (kg m^2).
        izz: f64,
    },
    /// The constant rate is not finite and positive.
    #[error("time law: omega = {} rad/s must be finite and > 0", num(*value))]
    BadOmega {
        /// The value given.
        value: f64,
    },
    /// The rest-to-rest duration is not finite and positive.
    #[error("time law: duration = {} s must be finite and > 0", num(*value))]
    BadDuration {
        /// The value given.
        value: f64,
    },
    /// An actuator limit's list does not have 3 entries.
    #[error(
        "arm: limits.{name} has {len} entries: a list of 3 is needed, one per joint (theta, \
         phi, l), null for unbounded"
    )]
    BadLimitList {
        /// Which list: `velocity`, `acceleration` or `force`.
        name: &'static str,
        /// The entries given.
        len: usize,
    },
    /// An actuator limit is zero, negative or not finite.
    #[error("arm: limits.{name}[{joint}] = {} is invalid ({why})", num(*value))]
    BadLimit {
        /// Which list: `velocity`, `acceleration` or `force`.
        name: &'static str,
        /// The entry (0: theta / Q1, 1: phi / Q2, 2: l / Q3; the length for a wrong length).
        joint: usize,
        /// The value given (the list's length for a wrong length).
        value: f64,
        /// Why it is refused.
        why: &'static str,
    },
    /// A via-times set lacks its times, or they are not `0 = t_0 < t_1 < ...`, one per via-point.
    #[error(
        "set {set}, via-point {index}: times: {why}{}",
        if value.is_nan() { String::new() } else { format!(" (value {})", num(*value)) }
    )]
    BadTimes {
        /// The set's index in the batch.
        set: usize,
        /// The via-point whose time is wrong (0 when the list is missing or of the wrong length).
        index: usize,
        /// The value given (the list's length for a wrong length, NaN when missing).
        value: f64,
        /// What is wrong.
        why: &'static str,
    },
    /// The time-optimal law's parameters are out of range, or the arm has no velocity limit on theta.
    #[error("time law time-optimal: {why}")]
    BadTimeOptimal {
        /// What is wrong.
        why: String,
    },
    /// The plan was made for one arm and the evaluator for another: a plan owns its arm (its
    /// limits and masses planned the time-optimal law), so the evaluator refuses to give it
    /// the forces of another.
    #[error(
        "the plan is for one arm and the evaluator for another ({what} differ): build the \
         evaluator without an arm (it takes the plan's), or with the plan's"
    )]
    ArmMismatch {
        /// Which of the arm's values differ.
        what: &'static str,
    },
    /// No timing of the path keeps the arm's limits (docs/model.md §12).
    #[error(
        "set {set}: infeasible: no timing keeps the limits at theta = {} rad ({} deg){}",
        num(*theta), num(theta.to_degrees()), if *at_start { " (the start rate is too high)" } else { "" }
    )]
    Infeasible {
        /// The set's index in the batch.
        set: usize,
        /// Where it failed (rad).
        theta: f64,
        /// Whether it is the given start rate that cannot be kept.
        at_start: bool,
    },
    /// Fewer than two samples per set were asked for.
    #[error("samples = {value}: at least 2 samples per set are needed (both ends are included)")]
    TooFewSamples {
        /// The value given.
        value: usize,
    },
    /// A command-line option (or a Python argument) has a bad value.
    #[error("{}{message}", option_label(option))]
    BadOption {
        /// The option, without its dashes (a name with a space, or empty, is not a flag and is
        /// shown as it is: `merge parts`; empty: the message alone).
        option: &'static str,
        /// What is wrong, in words.
        message: String,
    },
    /// An input file (job or via-point table) has bad content.
    #[error("{path}: {message}")]
    Job {
        /// The file.
        path: PathBuf,
        /// What is wrong, in words.
        message: String,
    },
    /// A job file that is not a valid job.
    #[error("{path}: {source}")]
    JobFile {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: Arc<JobError>,
    },
    /// A caller-owned buffer has the wrong size.
    #[error("buffer of {got} samples given, {expected} needed")]
    BufferSize {
        /// How many are needed.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// A set index past the end of the plan.
    #[error("set {set} asked for, the plan has {sets} set(s)")]
    NoSuchSet {
        /// The set's index in the batch.
        set: usize,
        /// How many sets the plan has.
        sets: usize,
    },
}

/// The GPU could not be set up or failed while working.
#[derive(Clone, Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GpuError {
    /// wgpu found no adapter.
    #[error("no GPU adapter found ({hint})")]
    NoAdapter {
        /// What to try.
        hint: String,
    },
    /// The adapter refused the device request.
    #[error("GPU device request failed: {message} ({hint})")]
    DeviceRequest {
        /// What is wrong, in words.
        message: String,
        /// What to try.
        hint: String,
    },
    /// The device ran out of memory.
    #[error("GPU out of memory while {while_doing} ({hint})")]
    OutOfMemory {
        /// What gnomon was doing.
        while_doing: &'static str,
        /// What to try.
        hint: String,
    },
    /// wgpu reported an error.
    #[error("GPU error while {while_doing}: {message}")]
    Failed {
        /// What gnomon was doing.
        while_doing: &'static str,
        /// What is wrong, in words.
        message: String,
    },
    /// The device was lost.
    #[error("GPU device lost: {message}")]
    DeviceLost {
        /// What is wrong, in words.
        message: String,
    },
    /// f64 kernels were asked of an adapter without `SHADER_F64`.
    #[error(
        "the adapter {adapter} has no f64 shaders (SHADER_F64), which the gpu64 backend needs; \
         use --backend gpu (f32, each row with its error bound) or cpu (f64)"
    )]
    NoF64 {
        /// The adapter's name.
        adapter: String,
    },
}

/// A file could not be read or written; the cause is kept as the error's source.
#[derive(Clone, Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The operating system refused.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: Arc<std::io::Error>,
    },
    /// The CSV reader or writer failed.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: Arc<csv::Error>,
    },
    /// The Parquet writer failed.
    #[cfg(feature = "parquet")]
    #[error("{path}: {source}")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: Arc<parquet::errors::ParquetError>,
    },
    /// The `.npz` archive could not be written.
    #[cfg(feature = "npy")]
    #[error("{path}: {source}")]
    Zip {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: Arc<zip::result::ZipError>,
    },
    /// A picture could not be drawn or saved.
    #[error("{path}: {message}")]
    Plot {
        /// The file.
        path: PathBuf,
        /// What the plotting library said (its error type is generic over the drawing backend).
        message: String,
    },
}

/// Everything that can go wrong in gnomon: one of three layers, each carrying its cause, or a
/// stop the caller asked for.
#[derive(Clone, Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GnomonError {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The GPU could not be set up or failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A file could not be read or written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Stopped by a signal (SIGINT, SIGTERM, SIGHUP).
    #[error("interrupted by a signal; nothing was written")]
    Interrupted,
    /// The device ran out of memory.
    #[error("out of memory: {bytes} bytes of {what} could not be allocated")]
    OutOfMemory {
        /// How many bytes were asked for.
        bytes: usize,
        /// What was being computed or allocated.
        what: &'static str,
    },
}

impl GnomonError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        OutputError::Io {
            path: path.into(),
            source: Arc::new(source),
        }
        .into()
    }

    /// A CSV error on `path` (an I/O error inside it is kept as such).
    pub fn csv(path: impl Into<PathBuf>, source: csv::Error) -> Self {
        OutputError::Csv {
            path: path.into(),
            source: Arc::new(source),
        }
        .into()
    }

    /// The same error, labelled with the batch index `set` (for errors about one set).
    pub fn in_set(self, set_index: usize) -> Self {
        match self {
            GnomonError::Input(e) => GnomonError::Input(e.in_set(set_index)),
            other => other,
        }
    }

    /// A short machine-friendly name of the error's class: the `status` of an invalid set in
    /// a summary (one of [`InputError::KINDS`]), and a name for every other error too.
    pub fn kind(&self) -> &'static str {
        match self {
            GnomonError::Input(e) => e.kind(),
            GnomonError::Gpu(e) => match e {
                GpuError::NoAdapter { .. } => "no-gpu-adapter",
                GpuError::DeviceRequest { .. } => "gpu-device-request",
                GpuError::OutOfMemory { .. } => "gpu-out-of-memory",
                GpuError::Failed { .. } => "gpu-error",
                GpuError::DeviceLost { .. } => "gpu-device-lost",
                GpuError::NoF64 { .. } => "gpu-no-f64",
            },
            GnomonError::Output(e) => match e {
                OutputError::Io { .. } => "io-error",
                OutputError::Csv { .. } => "csv-error",
                #[cfg(feature = "parquet")]
                OutputError::Parquet { .. } => "parquet-error",
                #[cfg(feature = "npy")]
                OutputError::Zip { .. } => "zip-error",
                OutputError::Plot { .. } => "plot-error",
            },
            GnomonError::Interrupted => "interrupted",
            GnomonError::OutOfMemory { .. } => "out-of-memory",
        }
    }
}

/// Matches the variants about one set, binding their `set` field: `$some` for those, `$none`
/// for the others (one list for [`InputError::set`] and [`InputError::in_set`]).
macro_rules! with_set {
    ($e:expr, $set:ident => $some:expr, $none:expr) => {{
        use InputError::*;
        match $e {
            NonFinite { $set, .. }
            | TooFewViaPoints { $set, .. }
            | LengthMismatch { $set, .. }
            | ThetaNotIncreasing { $set, .. }
            | PhiOutOfRange { $set, .. }
            | LengthNotPositive { $set, .. }
            | PeriodicOnOpenSet { $set, .. }
            | C2RuleUnderRadialPhi { $set, .. }
            | TangentCount { $set, .. }
            | TangentNotFinite { $set, .. }
            | TangentsIgnored { $set, .. }
            | SingularSpline { $set, .. }
            | OutOfF32Range { $set, .. }
            | DurationOutOfRange { $set, .. }
            | BadTimes { $set, .. }
            | Infeasible { $set, .. }
            | NoGradient { $set, .. }
            | NonFiniteResult { $set, .. } => $some,
            _ => $none,
        }
    }};
}

/// How a [`InputError::BadOption`] names its option: `--flag: `, or a name that is not a flag
/// as it is, or nothing.
fn option_label(option: &str) -> String {
    match option {
        "" => String::new(),
        o if o.contains(' ') => format!("{o}: "),
        o => format!("--{o}: "),
    }
}

/// What sets a duration under each law: the input to look at.
fn duration_hint(law: &str) -> &'static str {
    match law {
        "constant-rate" => "it is the theta span over omega: check omega",
        "rest-to-rest" => "it is the given duration",
        "via-times" => "it is the last via-point time: check the times",
        _ => "it is the fastest the limits allow: check the velocity and acceleration limits",
    }
}

impl InputError {
    /// Every status name an invalid set can have, in the order of their stable numeric codes
    /// (`.npz`/`.npy` status columns: 0 is `ok`, then these from 1). Names are appended, never
    /// renumbered; `error` (code 13) stands for any error that has no name here.
    pub const KINDS: [&'static str; 31] = [
        "non-finite-input",
        "too-few-via-points",
        "length-mismatch",
        "theta-not-increasing",
        "phi-out-of-range",
        "l-not-positive",
        "periodic-on-open-set",
        "c2-rule-under-radial-phi",
        "tangent-count",
        "tangent-not-finite",
        "non-finite-result",
        "unknown-rule",
        "error",
        "tangents-ignored",
        "duration-out-of-range",
        "singular-spline",
        "out-of-f32-range",
        "bad-arm-parameter",
        "negative-mass",
        "inertia-triangle",
        "bad-time-law",
        "too-few-samples",
        "bad-option",
        "bad-input-file",
        "buffer-size",
        "no-such-set",
        "bad-limit",
        "bad-times",
        "infeasible",
        "unknown-field",
        "no-gradient",
    ];

    /// The status name of this error (one of [`InputError::KINDS`]).
    pub fn kind(&self) -> &'static str {
        use InputError::*;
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
            UnknownField { .. } => "unknown-field",
            NoGradient { .. } => "no-gradient",
            BadArmParameter { .. } => "bad-arm-parameter",
            NegativeMass { .. } => "negative-mass",
            InertiaTriangle { .. } => "inertia-triangle",
            BadOmega { .. } | BadDuration { .. } => "bad-time-law",
            TooFewSamples { .. } => "too-few-samples",
            BadOption { .. } => "bad-option",
            Job { .. } | JobFile { .. } => "bad-input-file",
            BufferSize { .. } => "buffer-size",
            NoSuchSet { .. } => "no-such-set",
            BadLimit { .. } | BadLimitList { .. } => "bad-limit",
            BadTimes { .. } => "bad-times",
            BadTimeOptimal { .. } => "bad-time-law",
            ArmMismatch { .. } => "arm-mismatch",
            Infeasible { .. } => "infeasible",
        }
    }

    /// The set the error is about, if it is about one.
    pub fn set(&self) -> Option<usize> {
        match self {
            InputError::NoSuchSet { set, .. } => Some(*set),
            _ => with_set!(self, set => Some(*set), None),
        }
    }

    /// The via-point the error is about, if one is to blame.
    pub fn via_point(&self) -> Option<usize> {
        use InputError::*;
        match self {
            NonFinite { index, .. }
            | ThetaNotIncreasing { index, .. }
            | PhiOutOfRange { index, .. }
            | LengthNotPositive { index, .. }
            | TangentNotFinite { index, .. }
            | BadTimes { index, .. } => Some(*index),
            _ => None,
        }
    }

    /// The same error, labelled with the batch index `set` (for errors about one set).
    pub fn in_set(mut self, set_index: usize) -> Self {
        with_set!(&mut self, set => *set = set_index, ());
        self
    }
}

/// The crate's result type.
pub type Result<T, E = GnomonError> = std::result::Result<T, E>;

/// Why a job file's text is not a job (`crate::io::job` reads it).
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// Not JSON, or not this schema (serde's message names the line and column).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// JSON of the wrong shape.
    #[error("{0}")]
    Shape(&'static str),
    /// A value the schema allows but the model refuses (a rule name, the arm, the time law).
    #[error(transparent)]
    Invalid(#[from] GnomonError),
    /// A streamed parse its receiver stopped (not a fault of the file).
    #[error("the parse was stopped by its receiver")]
    Stopped,
}

//! The method flags shared by `paper` and `sweep`: tangent rule, radial law, time law, samples.

use clap::Args;
use gnomon::error::{InputError, Interpolant};
use gnomon::io::job::{RadialName, TangentsSpec, TimeSpec};
use gnomon::{GnomonError, RadialLaw, Result, Rules, TangentRule, TimeLaw};

#[derive(Args)]
pub(super) struct MethodArgs {
    /// Tangent rule for both interpolants: pchip, catmull-rom, akima, makima, natural,
    /// not-a-knot, periodic (closed sets; the C2 rules need --radial theta).
    #[arg(long, default_value = "pchip")]
    pub tangents: String,
    /// Radial law: l over phi (the paper's) or over theta.
    #[arg(long, default_value = "phi", value_parser = ["phi", "theta"])]
    pub radial: String,
    /// Constant rate of the base joint, rad/s (the default time law; default 1).
    #[arg(long)]
    pub omega: Option<f64>,
    /// Rest-to-rest quintic time law of this duration (s) instead of the constant rate.
    #[arg(long)]
    pub duration: Option<f64>,
    /// The time law: constant-rate (the default, --omega), rest-to-rest (--duration) or
    /// time-optimal (the fastest under the arm's limits, which need a theta rate limit;
    /// --grid, --start-rate, --end-rate). via-times takes per-set times: job files only.
    #[arg(long, value_parser = ["constant-rate", "rest-to-rest", "time-optimal"])]
    pub law: Option<String>,
    /// time-optimal: uniform intervals of the theta grid (the via-points are added, a segment
    /// holds at least 8 intervals; default 1000).
    #[arg(long)]
    pub grid: Option<usize>,
    /// time-optimal: theta_d at the start, rad/s (default 0).
    #[arg(long)]
    pub start_rate: Option<f64>,
    /// time-optimal: theta_d at the end, rad/s (default 0).
    #[arg(long)]
    pub end_rate: Option<f64>,
    /// time-optimal: impose the limits at the grid points only (classic TOPP-RA, as toppra
    /// does), not along the whole motion.
    #[arg(long)]
    pub no_certify: bool,
    /// Samples per set, uniform in time, both ends included.
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,
}

impl MethodArgs {
    /// The method as a job file spells it, checked.
    pub(super) fn spec(&self) -> Result<(TangentsSpec, RadialName, TimeSpec)> {
        let rule = TangentRule::check_name(&self.tangents)?;
        if matches!(rule, "clamped" | "given") {
            return Err(GnomonError::Input(InputError::BadOption {
                option: "tangents",
                message: format!(
                    "`{rule}` needs tangent data for each set, which only a job file carries \
                     (`polar_tangents`, `radial_tangents`)"
                ),
            }));
        }
        let radial = if self.radial == "theta" {
            RadialName::Theta
        } else {
            RadialName::Phi
        };
        if radial == RadialName::Phi && TangentRule::is_c2_name(rule) {
            return Err(GnomonError::Input(InputError::BadOption {
                option: "tangents",
                message: format!(
                    "the C2 rule `{rule}` is ill-posed for l under radial law phi (phi reverses \
                     along the via-points); add --radial theta to get a C2 l"
                ),
            }));
        }
        let time = self.time_spec()?;
        TimeLaw::from(time).validate()?;
        if self.samples < 2 {
            return Err(GnomonError::Input(InputError::TooFewSamples {
                value: self.samples,
            }));
        }
        Ok((TangentsSpec::Both(self.tangents.clone()), radial, time))
    }

    /// The method as the library takes it (one rule for both interpolants, no tangent data).
    pub(super) fn method(&self) -> Result<(Rules, RadialLaw, TimeLaw)> {
        let (_, radial, time) = self.spec()?;
        let rule = TangentRule::from_name(&self.tangents, None, Interpolant::Polar)?;
        Ok((Rules::both(rule), radial.into(), time.into()))
    }

    /// The time law the flags name.
    fn time_spec(&self) -> Result<TimeSpec> {
        let bad = |message: String| {
            Err(GnomonError::Input(InputError::BadOption {
                option: "law",
                message,
            }))
        };
        let law = match (self.law.as_deref(), self.duration) {
            (Some(law), _) => law,
            (None, Some(_)) => "rest-to-rest",
            (None, None) => "constant-rate",
        };
        // A flag of another law is refused, not ignored: (flag, given, the law it belongs to).
        let flags = [
            ("--omega", self.omega.is_some(), "constant-rate"),
            ("--grid", self.grid.is_some(), "time-optimal"),
            ("--start-rate", self.start_rate.is_some(), "time-optimal"),
            ("--end-rate", self.end_rate.is_some(), "time-optimal"),
            ("--no-certify", self.no_certify, "time-optimal"),
        ];
        if let Some((flag, _, owner)) = flags
            .iter()
            .find(|(_, given, owner)| *given && *owner != law)
        {
            return bad(format!("{flag} belongs to the {owner} law, not {law}"));
        }
        match (self.law.as_deref(), self.duration) {
            (Some("time-optimal"), None) => Ok(TimeSpec::TimeOptimal {
                grid: self.grid.unwrap_or(gnomon::time::DEFAULT_GRID),
                start_rate: self.start_rate.unwrap_or(0.0),
                end_rate: self.end_rate.unwrap_or(0.0),
                certify: !self.no_certify,
            }),
            (Some("rest-to-rest") | None, Some(duration)) => Ok(TimeSpec::RestToRest { duration }),
            (Some("rest-to-rest"), None) => bad("rest-to-rest needs --duration".into()),
            (Some("constant-rate") | None, None) => Ok(TimeSpec::ConstantRate {
                omega: self.omega.unwrap_or(1.0),
            }),
            (Some(law), Some(_)) => bad(format!("--duration belongs to rest-to-rest, not {law}")),
            (Some(law), None) => bad(format!("unknown law {law}")),
        }
    }

    /// Whether the flags ask for the time-optimal law.
    pub(super) fn is_time_optimal(&self) -> bool {
        self.law.as_deref() == Some("time-optimal")
    }

    /// The time law in words.
    pub(super) fn describe_time(&self) -> String {
        match self.time_spec() {
            Ok(TimeSpec::RestToRest { duration }) => format!("rest-to-rest in {duration} s"),
            Ok(TimeSpec::TimeOptimal {
                grid,
                start_rate,
                end_rate,
                certify,
            }) => format!(
                "time-optimal under the arm's limits (grid {grid}, start rate {start_rate}, \
                 end rate {end_rate} rad/s, {})",
                if certify {
                    "limits kept along the whole motion"
                } else {
                    "limits at the grid points only"
                }
            ),
            _ => format!("constant rate omega = {} rad/s", self.omega.unwrap_or(1.0)),
        }
    }
}

/// `--backend`: which evaluator runs (the library's [`gnomon::BackendChoice`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// The f64 reference on all cores.
    Cpu,
    /// The GPU evaluator (f32, each summary row with its error bound), software adapters
    /// included.
    Gpu,
    /// The GPU's f64 kernels, on an adapter with f64 shaders: the reference's figures.
    #[value(name = "gpu64")]
    Gpu64,
    /// A hardware GPU if there is one, else the CPU reference.
    Auto,
}

impl From<BackendArg> for gnomon::BackendChoice {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Cpu => gnomon::BackendChoice::Cpu,
            BackendArg::Gpu => gnomon::BackendChoice::Gpu,
            BackendArg::Gpu64 => gnomon::BackendChoice::GpuF64,
            BackendArg::Auto => gnomon::BackendChoice::Auto,
        }
    }
}

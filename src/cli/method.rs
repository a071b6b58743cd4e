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
    /// Constant rate of the base joint, rad/s (the default time law).
    #[arg(long, default_value_t = 1.0)]
    pub omega: f64,
    /// Rest-to-rest quintic time law of this duration (s) instead of the constant rate.
    #[arg(long)]
    pub duration: Option<f64>,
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
        let time = match self.duration {
            Some(duration) => TimeSpec::RestToRest { duration },
            None => TimeSpec::ConstantRate { omega: self.omega },
        };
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

    /// The time law in words.
    pub(super) fn describe_time(&self) -> String {
        match self.duration {
            Some(d) => format!("rest-to-rest in {d} s"),
            None => format!("constant rate omega = {} rad/s", self.omega),
        }
    }
}

/// `--backend`: which evaluator runs (the library's [`gnomon::BackendChoice`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// The f64 reference on all cores.
    Cpu,
    /// The GPU evaluator, software adapters included.
    Gpu,
    /// A hardware GPU if there is one, else the CPU reference.
    Auto,
}

impl From<BackendArg> for gnomon::BackendChoice {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Cpu => gnomon::BackendChoice::Cpu,
            BackendArg::Gpu => gnomon::BackendChoice::Gpu,
            BackendArg::Auto => gnomon::BackendChoice::Auto,
        }
    }
}

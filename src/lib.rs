//! gnomon: bulk trajectory planning and evaluation for a rotating extensible (R-R-P) arm.

pub mod arm;
pub mod error;
pub mod eval;
pub mod generate;
pub mod gpu;
pub mod hermite;
pub mod io;
pub mod jet;
pub mod plan;
pub mod tangent;
pub mod time;
pub mod via;

pub use arm::Arm;
pub use error::{GnomonError, Result};
pub use eval::{Sample, Summary};
pub use plan::{Plan, RadialLaw, Rules};
pub use tangent::TangentRule;
pub use time::TimeLaw;
pub use via::ViaPoints;

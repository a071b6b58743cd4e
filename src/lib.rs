//! # gnomon
//!
//! Plans and evaluates trajectories of a rotating extensible manipulator (R-R-P: a turning
//! column, a tilting guide, a sliding link) in bulk: via-points are projected gnomonically
//! onto a plane above the pivot, a piecewise cubic Hermite interpolant of the projected radius
//! over theta gives the left/right motion, and a second one gives the radial length (up/down
//! motion); with a time law this yields q(t), the end-effector's motion and, through Lagrange's
//! equations, the two joint torques and the axial force. The mathematics, with every formula,
//! its derivation and the f32 error analysis, is [`model`] (`docs/model.md`; the code cites it as
//! "docs/model.md §n").
//!
//! ## Conventions
//!
//! | quantity | convention |
//! | --- | --- |
//! | units | SI throughout: m, s, kg, rad, N, N m, W, J (degrees only in job files with `"angles": "deg"`) |
//! | frame (0) | origin at the base, z0 up; gravity `-g z0` |
//! | pivot O2 | `(0, 0, l1)`, the top of the column |
//! | q | `(theta, phi, l)`: azimuth about z0, polar angle of the arm from z0 (0 = up), distance O2 to P |
//! | via-points | theta strictly increasing (unwrapped), `0 <= phi < pi/2`, `l > 0`; closed loop when theta spans `2 pi k` and phi, l repeat |
//! | projection | plane `z = L`, `L = max l_i`; `R = L tan(phi)` (the trajectory does not depend on L) |
//! | Q | `(Q1, Q2, Q3)`: base torque about z0, pin torque about e_theta, axial force along e_r |
//! | samples | `S` uniform in time, both ends included, `t_k = k T / (S - 1)`; a sample on a knot takes the segment that starts there |
//! | packed layout | [`plan::SetHeader`] per set, [`plan::Segment`] per segment, `#[repr(C)]`, coefficients in the segment's local coordinate `u in [0, 1]` |
//! | GPU, f32 (`gpu`) | checked against the f64 reference: each summary row carries its set's `error_bound` ([`gpu::row_bound`]), within which every figure of the row and every dense output of the set (relative to its largest magnitude) lies; on well-conditioned sets (factor 1, no cancellation) that is q, P to 2e-6, v, a, Q to 1e-5, jerk to 1e-4 |
//! | GPU, f64 (`gpu64`, adapters with `SHADER_F64`) | the same kernels in f64 ([`gpu::Precision::F64`]): the reference's figures to 1e-12 of each output's largest magnitude |
//!
//! ## Pipeline
//!
//! 1. [`ViaPoints`] validates a set; [`Rules`] picks the [`TangentRule`] of each interpolant
//!    and [`RadialLaw`] whether l follows phi (the paper) or theta; [`TimeLaw`] gives theta(t).
//! 2. [`Plan`] (the CPU stage, f64) computes per-segment Hermite coefficients for many sets into
//!    one packed table; invalid sets keep their place with their error.
//! 3. [`Evaluator`] evaluates a plan on the CPU reference ([`eval`], all cores) or the GPU
//!    ([`gpu`], WGSL in `shaders/`): dense [`Sample`]s for chosen sets, or one [`Summary`] per set.
//! 4. [`Plan::trajectory`] gives one set as a [`Trajectory`]: duration, knots, the state at any
//!    time, samples and summary on either backend.
//! 5. [`grad`] differentiates every summary field (and, per sample, q, P and Q) with respect to
//!    the via-points, exactly for the figure as computed; [`optimize`] moves each set's
//!    via-points to minimise summary fields on those gradients (PANOC).
//!
//! The CPU/GPU contract (sample columns, summary slots, the generated WGSL constants) is
//! [`contract`]; errors come in layers ([`error::InputError`], [`error::GpuError`],
//! [`error::OutputError`]) under [`GnomonError`]; [`sweep`] runs, resumes and merges sweeps.
//!
//! ```
//! use gnomon::{Arm, BackendChoice, Evaluator, Plan, RadialLaw, Rules, TimeLaw, ViaPoints};
//! use gnomon::eval::Sample;
//!
//! let evaluator = Evaluator::new(BackendChoice::Cpu, Arm::default())?;
//! let mut plan = Plan::new();
//! plan.try_push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, TimeLaw::default())?;
//! let summary = &evaluator.summaries(&plan, 1000)?[0];
//! assert!(summary.l_in_reach && (summary.l_max - 1.3).abs() < 1e-12);
//!
//! let mut rows = vec![Sample::default(); 1000]; // caller-owned, reusable
//! evaluator.samples_into(&plan, &[0], 1000, &mut rows)?.check()?;
//! assert_eq!(rows[0].q[2], 1.0); // starts at the first via-point, l = 1.0 m
//! # Ok::<(), gnomon::GnomonError>(())
//! ```

pub mod arm;
pub mod contract;
pub mod cpu;
pub mod error;
pub mod eval;
pub mod evaluator;
pub mod generate;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod grad;
mod hermite;
pub mod io;
mod jet;
mod lanes;
pub mod layout;
pub mod limits;
pub mod optimize;
pub mod output;
#[doc = include_str!("../docs/model.md")]
pub mod model {}

// The Rust snippets of the README and the guide are compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
mod readme {}
#[cfg(doctest)]
#[doc = include_str!("../docs/guide.md")]
mod guide {}
pub mod plan;
#[cfg(feature = "plot")]
pub mod plot;
mod real;
pub mod robot;
pub mod sampling;
pub mod sweep;
pub mod tangent;
pub mod time;
pub mod topp;
pub mod trajectory;
pub mod via;

pub use arm::Arm;
pub use error::{GnomonError, Result};
pub use eval::{Sample, Summary};
pub use evaluator::{Backend, BackendChoice, Evaluator};
pub use limits::Limits;
pub use plan::{Plan, RadialLaw, Rules};
pub use tangent::TangentRule;
pub use time::TimeLaw;
pub use trajectory::Trajectory;
pub use via::ViaPoints;

//! What an evaluation produces, whichever backend runs it: dense [`Sample`]s with each set's
//! outcome, and per-set [`Summary`] rows from the contract's slots. This module sits beside
//! [`crate::contract`], beneath both the f64 reference (`crate::eval`) and the GPU
//! (`crate::gpu`), so that the GPU path fills the same types without leaning on the reference
//! it is checked against.

mod sample;
mod summary;

pub use sample::{reject_non_finite, Sample, SetOutcomes};
pub use summary::{Slots, Status, Summary, Value, REACH_TOL};

//! One evaluated sample, and what a dense call did with each of its sets: filled alike by the
//! f64 reference and the GPU.

use crate::contract::dense;
use crate::error::{GnomonError, InputError, Result};

/// One evaluated sample: time, joint coordinates and their derivatives, the end-effector in
/// frame (0), and the generalized forces. SI units, radians. Its 25 `f64` fields are in the
/// order of the sample CSV's columns after `set` (and of the GPU's dense output columns).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Sample {
    /// s
    pub t: f64,
    /// (theta, phi, l): rad, rad, m
    pub q: [f64; 3],
    /// Joint rates (rad/s, rad/s, m/s).
    pub qd: [f64; 3],
    /// Joint accelerations (rad/s^2, rad/s^2, m/s^2).
    pub qdd: [f64; 3],
    /// End-effector position, velocity, acceleration, jerk (m, m/s, m/s², m/s³).
    pub p: [f64; 3],
    /// Tip velocity (m/s).
    pub v: [f64; 3],
    /// Tip acceleration (m/s^2).
    pub a: [f64; 3],
    /// Tip jerk (m/s^3).
    pub j: [f64; 3],
    /// (Q1, Q2, Q3): base torque N m, pin torque N m, axial force N.
    pub force: [f64; 3],
}

// The sample struct is the contract's columns in order, f64 each.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<Sample>() == dense::COUNT * 8);
    assert!(offset_of!(Sample, t) == dense::T * 8);
    assert!(offset_of!(Sample, q) == dense::Q * 8);
    assert!(offset_of!(Sample, qd) == dense::QD * 8);
    assert!(offset_of!(Sample, qdd) == dense::QDD * 8);
    assert!(offset_of!(Sample, p) == dense::P * 8);
    assert!(offset_of!(Sample, v) == dense::V * 8);
    assert!(offset_of!(Sample, a) == dense::A * 8);
    assert!(offset_of!(Sample, j) == dense::J * 8);
    assert!(offset_of!(Sample, force) == dense::FORCE * 8);
};

impl Sample {
    /// Mechanical power `Q . q_d` (W).
    pub fn power(&self) -> f64 {
        self.force
            .iter()
            .zip(&self.qd)
            .map(|(f, v)| f * v)
            .sum::<f64>()
    }

    /// Every field finite (an OR over the fields, which the compiler vectorizes).
    pub fn is_finite(&self) -> bool {
        let fields: &[f64; dense::COUNT] = bytemuck::cast_ref(self);
        !fields.iter().fold(false, |bad, x| bad | !x.is_finite())
    }
}

/// Never a NaN in output: rows with a non-finite value (only from absurd input magnitudes) are
/// zeroed and the set gets an error naming the first such time.
pub fn reject_non_finite(set: usize, rows: &mut [Sample], what: &'static str) -> Result<()> {
    match rows.iter().find(|s| !s.is_finite()) {
        Some(bad) => {
            let t = bad.t;
            rows.fill(Sample::default());
            Err(GnomonError::Input(InputError::NonFiniteResult {
                set,
                what,
                t,
            }))
        }
        None => Ok(()),
    }
}

/// What a dense call did with each of its sets, in the order of the call: `None` where the
/// set's rows were written, else the set's error (its rows are zeroed, the others unaffected).
#[derive(Clone, Debug, Default)]
pub struct SetOutcomes(Vec<Option<GnomonError>>);

impl SetOutcomes {
    /// The number of sets.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// No sets at all.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The error of the `i`-th set of the call, if it failed.
    pub fn error(&self, i: usize) -> Option<&GnomonError> {
        self.0[i].as_ref()
    }

    /// Whether the `i`-th set's rows were written.
    pub fn is_ok(&self, i: usize) -> bool {
        self.0[i].is_none()
    }

    /// `Ok` if every set's rows were written, else the first error.
    pub fn check(&self) -> Result<()> {
        match self.0.iter().flatten().next() {
            None => Ok(()),
            Some(e) => Err(e.clone()),
        }
    }

    /// Each set's error, in order.
    pub fn iter(&self) -> impl Iterator<Item = Option<&GnomonError>> {
        self.0.iter().map(Option::as_ref)
    }
}

impl From<Vec<Result<()>>> for SetOutcomes {
    fn from(results: Vec<Result<()>>) -> Self {
        SetOutcomes(results.into_iter().map(Result::err).collect())
    }
}

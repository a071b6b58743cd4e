//! `gnomon.Plan`: via-point sets planned with one method (the CPU stage, done once).

use crate::args;
use crate::columns::CHUNK_SETS;
use crate::errors::{input_error, named_error, to_py};
use gnomon::contract::{dense, SAMPLE_COLUMNS};
use gnomon::eval::Sample;
use gnomon::io::job::{Job, SetSpec};
use gnomon::{GnomonError, Plan};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Via-point sets planned with one method (the CPU stage: tangents and segment tables).
///
/// theta, phi, l: 2-D arrays (sets x via-points) or sequences of 1-D arrays (ragged sets).
/// angles: "rad" or "deg" (theta and phi only). tangents: a rule name for both interpolants or
/// {"polar": ..., "radial": ...}; radial: "phi" (the paper's) or "theta"; time: the job
/// schema's time law, e.g. {"law": "constant-rate", "omega": 1.0},
/// {"law": "rest-to-rest", "duration": 5.0}, {"law": "via-times"} (with `times`) or
/// {"law": "time-optimal", "grid": 1000, "start_rate": 0, "end_rate": 0} (with an `arm` that
/// has limits), or a law's name alone. times: per set, the via-point times (s, from 0,
/// increasing) of the via-times law. arm: the job schema's arm object (lengths, masses,
/// limits), which the time-optimal law plans for; evaluate with an Evaluator of the same arm.
/// polar_tangents / radial_tangents: per set, the slopes the `clamped` (2) and `given` (one
/// per via-point) rules take. An invalid set (or an infeasible one) keeps its place: its
/// summary row carries its status.
#[pyclass(name = "Plan", module = "gnomon", frozen)]
pub struct PyPlan {
    pub plan: Plan,
}

#[pymethods]
impl PyPlan {
    #[new]
    #[pyo3(signature = (theta, phi, l, angles="rad", tangents=args::Tangents::pchip(), radial="phi", time=None, times=None, polar_tangents=None, radial_tangents=None, arm=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        theta: &Bound<'_, PyAny>,
        phi: &Bound<'_, PyAny>,
        l: &Bound<'_, PyAny>,
        angles: &str,
        tangents: args::Tangents<'_>,
        radial: &str,
        time: Option<&Bound<'_, PyAny>>,
        times: Option<&Bound<'_, PyAny>>,
        polar_tangents: Option<&Bound<'_, PyAny>>,
        radial_tangents: Option<&Bound<'_, PyAny>>,
        arm: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let (theta, offsets) = args::sets("theta", theta)?;
        let (phi, phi_offsets) = args::sets("phi", phi)?;
        let (l, l_offsets) = args::sets("l", l)?;
        if offsets != phi_offsets || offsets != l_offsets {
            return Err(input_error(
                py,
                format!(
                    "theta, phi and l: the sets differ in number or in length ({}, {}, {} sets)",
                    offsets.len() - 1,
                    phi_offsets.len() - 1,
                    l_offsets.len() - 1
                ),
            ));
        }
        let mut method = serde_json::json!({
            "angles": args::choice(py, "angles", angles, &["rad", "deg"])?,
            "tangents": tangents.json()?,
            "radial": radial,
            "time": args::time_law(time)?,
            "sets": [],
        });
        if let Some(arm) = arm.filter(|a| !a.is_none()) {
            method["arm"] = args::json_of("arm", arm)?;
        }
        let mut job: Job =
            serde_json::from_value(method).map_err(|e| input_error(py, format!("method: {e}")))?;
        job.check_method().map_err(|e| to_py(py, e))?;
        let n = offsets.len() - 1;
        let polar = args::per_set("polar_tangents", polar_tangents, n)?;
        let radial = args::per_set("radial_tangents", radial_tangents, n)?;
        let times = args::per_set("times", times, n)?;
        let of =
            |t: &Option<Vec<Option<Vec<f64>>>>, i: usize| t.as_ref().and_then(|t| t[i].clone());
        let part = |a: &[f64], i: usize| a[offsets[i]..offsets[i + 1]].to_vec();
        job.sets = (0..n)
            .map(|i| SetSpec {
                theta: part(&theta, i),
                phi: part(&phi, i),
                l: part(&l, i),
                polar_tangents: of(&polar, i),
                radial_tangents: of(&radial, i),
                id: None,
                times: of(&times, i),
            })
            .collect();
        let mut plan = Plan::with_arm(&job.arm);
        for start in (0..n).step_by(CHUNK_SETS * 4) {
            let end = (start + CHUNK_SETS * 4).min(n);
            // Planned on all cores (Job::plan_of), joined in order; Ctrl-C between pieces.
            plan.append(py.detach(|| job.plan_of(start..end)));
            py.check_signals()?;
        }
        Ok(PyPlan { plan })
    }

    /// Set `set` at the times `t` (s) in f64: the sample columns (t, theta, ..., q3), for the
    /// arm `arm` (default: the plan's). Every time must lie in [0, duration]: outside it the
    /// trajectory is not defined (its cubics would extrapolate), so such a time is an
    /// InputError naming it. At a knot, the right limit.
    #[pyo3(signature = (set, t, arm=None))]
    fn at<'py>(
        &self,
        py: Python<'py>,
        set: usize,
        t: &Bound<'py, PyAny>,
        arm: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.plan.check_sets(&[set]).map_err(|e| to_py(py, e))?;
        let arm = match arm.filter(|a| !a.is_none()) {
            Some(a) => args::schema_value("arm", a)?,
            None => self.plan.arm().copied().unwrap_or_default(),
        };
        let times = args::times(t)?;
        let duration = self.duration(set);
        if let Some(&bad) = times.iter().find(|&&t| !(0.0..=duration).contains(&t)) {
            if duration.is_finite() {
                return Err(input_error(
                    py,
                    format!("t = {bad} s is outside set {set}'s motion [0, {duration}] s"),
                ));
            }
        }
        let rows: Vec<Sample> = times
            .iter()
            .map(|&t| gnomon::eval::at(&self.plan, set, &arm, t))
            .collect::<gnomon::Result<_>>()
            .map_err(|e| to_py(py, e))?;
        let dict = PyDict::new(py);
        for (c, col) in SAMPLE_COLUMNS.iter().enumerate() {
            let values: Vec<f64> = rows
                .iter()
                .map(|r| bytemuck::cast_ref::<Sample, [f64; dense::COUNT]>(r)[c])
                .collect();
            dict.set_item(col.name, PyArray1::from_vec(py, values))?;
        }
        Ok(dict)
    }

    /// The time-optimal profile of set `set` (a time-optimal plan): the grid `theta` (rad),
    /// `x` = theta_d^2 there, `u` = theta_dd per interval, `t` (s), `controllable_lo`/`_hi`
    /// (the controllable sets of x) and `duration` (s).
    fn profile<'py>(&self, py: Python<'py>, set: usize) -> PyResult<Bound<'py, PyDict>> {
        let p = self
            .plan
            .profile(set)
            .map_err(|e| named_error(py, "profile", e))?;
        let h = &self.plan.header(set);
        let dict = PyDict::new(py);
        let theta: Vec<f64> = p.grid.iter().map(|s| h.theta0 + s).collect();
        dict.set_item("theta", PyArray1::from_vec(py, theta))?;
        dict.set_item("x", PyArray1::from_vec(py, p.x))?;
        dict.set_item("u", PyArray1::from_vec(py, p.u))?;
        dict.set_item("t", PyArray1::from_vec(py, p.t))?;
        let (lo, hi): (Vec<f64>, Vec<f64>) = p.controllable.iter().map(|k| (k[0], k[1])).unzip();
        dict.set_item("controllable_lo", PyArray1::from_vec(py, lo))?;
        dict.set_item("controllable_hi", PyArray1::from_vec(py, hi))?;
        dict.set_item("duration", p.duration)?;
        Ok(dict)
    }

    /// The number of sets, valid or not.
    fn __len__(&self) -> usize {
        self.plan.len()
    }

    /// None for a valid set, else its status name (as in a summary's `status` column).
    fn status(&self, set: usize) -> PyResult<Option<&'static str>> {
        if set >= self.plan.len() {
            return Err(PyValueError::new_err(format!(
                "set {set} of a plan of {}",
                self.plan.len()
            )));
        }
        Ok(self.plan.status(set).map(GnomonError::kind))
    }

    /// Each set's duration (s); NaN for an invalid set.
    #[getter]
    fn durations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let d: Vec<f64> = (0..self.plan.len()).map(|i| self.duration(i)).collect();
        PyArray1::from_vec(py, d)
    }

    fn __repr__(&self) -> String {
        format!("<gnomon.Plan: {} sets>", self.plan.len())
    }
}

impl PyPlan {
    /// Set `set`'s duration (s), NaN for an invalid set.
    fn duration(&self, set: usize) -> f64 {
        match self.plan.status(set) {
            None => self.plan.header(set).duration,
            Some(_) => f64::NAN,
        }
    }
}

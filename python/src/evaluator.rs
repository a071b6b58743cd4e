//! `gnomon.Evaluator`: plans evaluated on one backend, made once and reused; summaries,
//! dense samples, gradients and dense Jacobians.

use crate::args;
use crate::columns::{samples_dict, summaries_dict, CHUNK_SETS};
use crate::errors::{backend_choice, to_py};
use crate::plan::PyPlan;
use gnomon::grad::{Field, SetGradient};
use gnomon::Evaluator;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

/// Evaluates plans on one backend, made once and reused.
///
/// backend: "cpu" (the f64 reference on all cores), "gpu" (f32 kernels on any adapter,
/// software ones included; each summary row carries its `error_bound`), "gpu64" (the f64
/// kernels, on an adapter with f64 shaders: the reference's figures to 1e-12; a GpuError
/// elsewhere) or "auto" (a hardware GPU if there is one, else the CPU). arm: the job schema's
/// arm object (lengths, masses, inertias; every field optional).
#[pyclass(name = "Evaluator", module = "gnomon", frozen)]
pub struct PyEvaluator {
    evaluator: Evaluator,
}

#[pymethods]
impl PyEvaluator {
    #[new]
    #[pyo3(signature = (backend="auto", arm=None))]
    fn new(py: Python<'_>, backend: &str, arm: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let choice = backend_choice(py, backend)?;
        let arm: gnomon::Arm = match arm.filter(|a| !a.is_none()) {
            None => gnomon::Arm::default(),
            Some(a) => args::schema_value("arm", a)?,
        };
        let evaluator = py
            .detach(|| Evaluator::new(choice, arm))
            .map_err(|e| to_py(py, e))?;
        Ok(PyEvaluator { evaluator })
    }

    /// Which backend runs, in words (and why, for "auto").
    fn describe(&self) -> String {
        self.evaluator.describe().to_string()
    }

    /// Whether this evaluator runs on a GPU.
    #[getter]
    fn is_gpu(&self) -> bool {
        self.evaluator.is_gpu()
    }

    /// One summary row per set: column name -> 1-D array (status, message and binding as
    /// arrays of str).
    #[pyo3(signature = (plan, samples=1000))]
    fn summaries<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: i64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let samples = args::count(py, "samples", samples, 2)?;
        let all: Vec<usize> = (0..plan.plan.len()).collect();
        summaries_dict(py, &self.evaluator, &plan.plan, &all, samples)
    }

    /// Dense samples of the chosen sets (all when None): column -> array of shape
    /// (len(sets), samples), uniform in time, both ends included.
    #[pyo3(signature = (plan, samples=1000, sets=None))]
    fn samples<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: i64,
        sets: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let samples = args::count(py, "samples", samples, 2)?;
        let sets = sets.unwrap_or_else(|| (0..plan.plan.len()).collect());
        let flat = samples_dict(py, &self.evaluator, &plan.plan, &sets, samples)?;
        let shaped = PyDict::new(py);
        for (name, column) in flat.iter() {
            shaped.set_item(
                name,
                column.call_method1("reshape", ((sets.len(), samples),))?,
            )?;
        }
        Ok(shaped)
    }

    /// Exact derivatives of summary fields with respect to every set's via-points
    /// (docs/model.md §13), in f64 on all cores with the GIL released, whatever the backend.
    ///
    /// Returns a dict field -> array of shape (sets, via_points, 3), columns (theta, phi, l) in
    /// rad and m (a list of (via_points, 3) arrays when the sets differ in length). A closed
    /// set reports its shared via-point on row 0 (row n-1 is 0). An invalid set's rows are NaN
    /// (its status is plan.status(set)); a time-optimal set has the duration's alone, and is NaN
    /// in every field when asked for any other. fields: summary column names, or one name (default: every float field that
    /// has one). values=True also returns the fields' values, a dict field -> (sets,) array:
    /// the pair a gradient-based optimiser needs from one call. time=True also returns the
    /// derivatives with respect to the time law's parameters, a dict field -> (sets, k) array:
    /// d/d omega (constant rate, k = 1), d/d T (rest-to-rest), d/d t_i (via-times, k =
    /// via_points), d/d start_rate and d/d end_rate (time-optimal, k = 2), NaN past a set's own
    /// k.
    #[pyo3(signature = (plan, samples=1000, fields=None, values=false, time=false))]
    fn gradients<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: i64,
        fields: Option<&Bound<'py, PyAny>>,
        values: bool,
        time: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let samples = args::count(py, "samples", samples, 2)?;
        let fields = gradient_fields(py, fields)?;
        let plan = &plan.plan;
        let mut all: Vec<SetGradient> = Vec::with_capacity(plan.len());
        let sets: Vec<usize> = (0..plan.len()).collect();
        for chunk in sets.chunks(CHUNK_SETS) {
            let sub = py
                .detach(|| self.evaluator.gradients_of(plan, chunk, samples, &fields))
                .map_err(|e| to_py(py, e))?;
            all.extend(sub);
            py.check_signals()?;
        }
        let grads = via_gradients(py, &fields, &all)?;
        let mut out = vec![grads.into_any()];
        if values {
            let dict = PyDict::new(py);
            for (k, field) in fields.iter().enumerate() {
                let v: Vec<f64> = all.iter().map(|g| g.values[k]).collect();
                dict.set_item(field.name(), PyArray1::from_vec(py, v))?;
            }
            out.push(dict.into_any());
        }
        if time {
            out.push(time_gradients(py, &fields, &all)?.into_any());
        }
        if out.len() == 1 {
            Ok(out.remove(0))
        } else {
            Ok(PyTuple::new(py, out)?.into_any())
        }
    }

    /// Dense Jacobians (docs/model.md §13): the derivative of q (theta, phi, l), P (x, y, z)
    /// and Q (q1, q2, q3) at every sample with respect to every via-point coordinate, for the
    /// chosen sets (all when None), in f64 with the GIL released. Returns a dict column ->
    /// array of shape (len(sets), samples, via_points, 3), columns of the last axis (theta,
    /// phi, l) in rad and m (a list of (samples, via_points, 3) arrays when the sets differ in
    /// length), and "values": (len(sets), samples, 9) of the columns themselves. An invalid
    /// or time-optimal set is an InputError (a set at a time: a Jacobian is large).
    #[pyo3(signature = (plan, samples=1000, sets=None))]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: i64,
        sets: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let samples = args::count(py, "samples", samples, 2)?;
        let plan = &plan.plan;
        let sets = sets.unwrap_or_else(|| (0..plan.len()).collect());
        let columns = gnomon::grad::JACOBIAN_COLUMNS;
        let c = columns.len();
        let mut values: Vec<f64> = Vec::new();
        let mut blocks = Vec::with_capacity(sets.len());
        for &set in &sets {
            let j = py
                .detach(|| {
                    let arm = self.evaluator.arm_for(plan)?;
                    gnomon::grad::sample_jacobians(plan, set, arm, samples)
                })
                .map_err(|e| to_py(py, e))?;
            values.extend(j.values.iter().flatten());
            blocks.push(j);
            py.check_signals()?;
        }
        let out = PyDict::new(py);
        let values = PyArray1::from_vec(py, values).reshape([sets.len(), samples, c])?;
        out.set_item("values", values)?;
        let counts: Vec<usize> = blocks.iter().map(|j| j.via_points).collect();
        let ragged = counts.windows(2).any(|w| w[0] != w[1]);
        for (col, name) in columns.iter().enumerate() {
            // A set's block is samples x columns x via-points x 3: column `col`'s slice of it.
            let part = |j: &gnomon::grad::SampleJacobians| -> Vec<f64> {
                let n = j.via_points;
                (0..samples)
                    .flat_map(|s| {
                        let at = (s * c + col) * n * 3;
                        j.jacobian[at..at + n * 3].iter().copied()
                    })
                    .collect()
            };
            if ragged {
                let list = PyList::empty(py);
                for j in &blocks {
                    list.append(PyArray1::from_vec(py, part(j)).reshape([
                        samples,
                        j.via_points,
                        3,
                    ])?)?;
                }
                out.set_item(*name, list)?;
            } else {
                let n = counts.first().copied().unwrap_or(0);
                let all: Vec<f64> = blocks.iter().flat_map(part).collect();
                let array = PyArray1::from_vec(py, all).reshape([blocks.len(), samples, n, 3])?;
                out.set_item(*name, array)?;
            }
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!("<gnomon.Evaluator: {}>", self.evaluator.describe())
    }
}

/// The `fields` argument: None (every field), one name, or a sequence of names.
fn gradient_fields(py: Python<'_>, fields: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Field>> {
    let names: Vec<String> = match fields.filter(|f| !f.is_none()) {
        None => return Ok(Field::ALL.to_vec()),
        Some(one) if one.cast::<PyString>().is_ok() => vec![one.extract()?],
        Some(many) => many.extract()?,
    };
    names
        .iter()
        .map(|n| Field::from_name(n))
        .collect::<gnomon::Result<_>>()
        .map_err(|e| to_py(py, e))
}

/// Field -> (sets, via_points, 3), or a list of (via_points, 3) arrays for ragged sets.
fn via_gradients<'py>(
    py: Python<'py>,
    fields: &[Field],
    all: &[SetGradient],
) -> PyResult<Bound<'py, PyDict>> {
    let counts: Vec<usize> = all
        .iter()
        .map(|g| g.via.first().map_or(0, Vec::len))
        .collect();
    let ragged = counts.windows(2).any(|w| w[0] != w[1]);
    let dict = PyDict::new(py);
    for (k, field) in fields.iter().enumerate() {
        let rows = |g: &SetGradient| -> Vec<f64> {
            g.via
                .get(k)
                .into_iter()
                .flatten()
                .flatten()
                .copied()
                .collect()
        };
        if ragged {
            let list = PyList::empty(py);
            for (g, &n) in all.iter().zip(&counts) {
                list.append(PyArray1::from_vec(py, rows(g)).reshape([n, 3])?)?;
            }
            dict.set_item(field.name(), list)?;
        } else {
            let n = counts.first().copied().unwrap_or(0);
            let flat: Vec<f64> = all.iter().flat_map(rows).collect();
            dict.set_item(
                field.name(),
                PyArray1::from_vec(py, flat).reshape([all.len(), n, 3])?,
            )?;
        }
    }
    Ok(dict)
}

/// Field -> (sets, k): the derivatives with respect to the time law's parameters, NaN past a
/// set's own count.
fn time_gradients<'py>(
    py: Python<'py>,
    fields: &[Field],
    all: &[SetGradient],
) -> PyResult<Bound<'py, PyDict>> {
    let width = all
        .iter()
        .flat_map(|g| g.time.iter().map(Vec::len))
        .max()
        .unwrap_or(0);
    let dict = PyDict::new(py);
    for (k, field) in fields.iter().enumerate() {
        let flat: Vec<f64> = all
            .iter()
            .flat_map(|g| {
                let own = g.time.get(k);
                (0..width).map(move |j| own.and_then(|t| t.get(j)).copied().unwrap_or(f64::NAN))
            })
            .collect();
        dict.set_item(
            field.name(),
            PyArray1::from_vec(py, flat).reshape([all.len(), width])?,
        )?;
    }
    Ok(dict)
}

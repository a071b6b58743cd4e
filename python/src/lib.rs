//! `gnomon._gnomon`: thin PyO3 bindings over the gnomon library. The Python package `gnomon`
//! (python/gnomon/__init__.py) normalizes arguments and wraps these in the documented API.
//!
//! Every evaluation runs with the GIL released, in chunks of sets; between chunks the GIL is
//! taken back to check for signals, so Ctrl-C raises `KeyboardInterrupt` within one chunk.
//! Results come out as NumPy arrays that own the Rust buffers they were filled in.

use gnomon::contract::{dense, SAMPLE_COLUMNS};
use gnomon::error::InputError as RsInputError;
use gnomon::eval::Sample;
use gnomon::grad::Field;
use gnomon::io::job::{Job, SetSpec};
use gnomon::io::table::{self, Batch, Values};
use gnomon::{BackendChoice, Evaluator, GnomonError, Plan};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{
    PyKeyboardInterrupt, PyMemoryError, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

create_exception!(
    gnomon,
    InputError,
    PyValueError,
    "Bad input: a job, an argument, an arm or a via-point set. Attributes: `kind` (the status \
     name, as in a summary's `status` column), `set` and `via_point` (indices, or None)."
);
create_exception!(
    gnomon,
    GpuError,
    PyRuntimeError,
    "The GPU could not be set up (no adapter, refused device) or failed while working."
);

/// Sets evaluated between two checks for signals (about 10 ms of work on one core at 1,000
/// samples a set for summaries).
const CHUNK_SETS: usize = 4096;

/// The Python exception for a gnomon error: `InputError` (a `ValueError`) with its kind, set
/// and via-point, `GpuError` (a `RuntimeError`), `OSError` for files, `MemoryError`,
/// `KeyboardInterrupt`.
fn to_py(py: Python<'_>, e: GnomonError) -> PyErr {
    let message = e.to_string();
    match &e {
        GnomonError::Input(input) => {
            let err = InputError::new_err(message);
            let value = err.value(py);
            let set = |name: &str, v: Option<usize>| value.setattr(name, v);
            let attrs = value
                .setattr("kind", input.kind())
                .and_then(|()| set("set", input.set()))
                .and_then(|()| set("via_point", input.via_point()));
            match attrs {
                Ok(()) => err,
                Err(e) => e,
            }
        }
        GnomonError::Gpu(_) => GpuError::new_err(message),
        GnomonError::Output(_) => PyOSError::new_err(message),
        GnomonError::Interrupted => PyKeyboardInterrupt::new_err(message),
        GnomonError::OutOfMemory { .. } => PyMemoryError::new_err(message),
        _ => PyRuntimeError::new_err(message),
    }
}

/// `InputError` raised from the bindings' own argument checks.
fn input_error(py: Python<'_>, message: String) -> PyErr {
    to_py(
        py,
        RsInputError::BadOption {
            option: "",
            message,
        }
        .into(),
    )
}

/// `e` as Python sees it, a refused option named by the Python argument `name` (not the CLI
/// flag the Rust error names).
fn named_error(py: Python<'_>, name: &str, e: GnomonError) -> PyErr {
    match e {
        GnomonError::Input(RsInputError::BadOption { message, .. }) => {
            input_error(py, format!("{name}: {message}"))
        }
        other => to_py(py, other),
    }
}

fn backend_choice(py: Python<'_>, backend: &str) -> PyResult<BackendChoice> {
    match backend {
        "cpu" => Ok(BackendChoice::Cpu),
        "gpu" => Ok(BackendChoice::Gpu),
        "auto" => Ok(BackendChoice::Auto),
        other => Err(input_error(
            py,
            format!("backend {other:?}: one of \"cpu\", \"gpu\", \"auto\""),
        )),
    }
}

/// A job from its JSON text (the job-file schema).
fn parse_job(py: Python<'_>, text: &str) -> PyResult<Job> {
    Job::parse(text).map_err(|e| {
        let inner: GnomonError = match e {
            gnomon::io::job::JobError::Invalid(g) => g,
            other => RsInputError::Job {
                path: "job".into(),
                message: other.to_string(),
            }
            .into(),
        };
        to_py(py, inner)
    })
}

/// One table's columns as a dict of NumPy arrays (text columns as lists of str, which the
/// Python layer turns into arrays).
fn batch_to_dict<'py>(
    py: Python<'py>,
    schema: &[table::Column],
    batch: Batch,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (col, values) in schema.iter().zip(batch.columns) {
        match values {
            Values::U64(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::F64(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::Bool(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::Str(v) => dict.set_item(col.name, PyList::new(py, v)?)?,
            Values::F32(v) => dict.set_item(col.name, PyArray1::from_vec(py, v))?,
            Values::F64List(v) => {
                let arrays: Vec<_> = v.into_iter().map(|l| PyArray1::from_vec(py, l)).collect();
                dict.set_item(col.name, PyList::new(py, arrays)?)?;
            }
        }
    }
    Ok(dict)
}

/// Summaries of `sets` of `plan`, chunk by chunk with the GIL released, as a dict.
fn summaries_dict<'py>(
    py: Python<'py>,
    evaluator: &Evaluator,
    plan: &Plan,
    sets: &[usize],
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let schema = table::summary_schema();
    let mut batch = Batch::new(&schema);
    // Chunk i's rows go into the table on a second thread while chunk i + 1 is evaluated (in
    // turn, the table work left the cores idle for 7% of a large call); a call of one chunk
    // spawns no thread.
    let mut previous: Option<(&[usize], Vec<gnomon::eval::Summary>)> = None;
    for chunk in sets.chunks(CHUNK_SETS) {
        let done = previous.take();
        let rows = &mut batch;
        let sums = py
            .detach(|| match done {
                None => evaluator.summaries_of(plan, chunk, samples),
                Some((done_chunk, done_sums)) => std::thread::scope(|scope| {
                    let writer =
                        scope.spawn(move || push_summaries(rows, plan, done_chunk, &done_sums));
                    let sums = evaluator.summaries_of(plan, chunk, samples);
                    if let Err(panic) = writer.join() {
                        std::panic::resume_unwind(panic);
                    }
                    sums
                }),
            })
            .map_err(|e| to_py(py, e))?;
        previous = Some((chunk, sums));
        py.check_signals()?;
    }
    if let Some((chunk, sums)) = previous {
        push_summaries(&mut batch, plan, chunk, &sums);
    }
    batch_to_dict(py, &schema, batch)
}

/// The rows of `sums`, the summaries of `chunk`'s sets, appended to `batch`.
fn push_summaries(batch: &mut Batch, plan: &Plan, chunk: &[usize], sums: &[gnomon::eval::Summary]) {
    for (&set, s) in chunk.iter().zip(sums) {
        table::push_summary(batch, plan.label(set) as u64, s);
    }
}

/// Dense samples of `sets` of `plan`, set-major, one 1-D array per column (`set` and the
/// sample columns), filled chunk by chunk with the GIL released.
fn samples_dict<'py>(
    py: Python<'py>,
    evaluator: &Evaluator,
    plan: &Plan,
    sets: &[usize],
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    if samples < 2 {
        return Err(to_py(
            py,
            RsInputError::TooFewSamples { value: samples }.into(),
        ));
    }
    plan.check_sets(sets).map_err(|e| to_py(py, e))?;
    let total = sets.len().checked_mul(samples).ok_or_else(|| {
        to_py(
            py,
            GnomonError::OutOfMemory {
                bytes: usize::MAX,
                what: "sample columns",
            },
        )
    })?;
    let mut set_col: Vec<u64> = Vec::new();
    let mut cols: Vec<Vec<f64>> = (0..dense::COUNT).map(|_| Vec::new()).collect();
    let reserved = set_col.try_reserve_exact(total).is_ok()
        && cols.iter_mut().all(|c| c.try_reserve_exact(total).is_ok());
    if !reserved {
        return Err(PyMemoryError::new_err(format!(
            "{total} samples of {} columns do not fit in memory",
            dense::COUNT + 1
        )));
    }
    let per_chunk = (CHUNK_SETS * 1000 / samples).clamp(1, CHUNK_SETS);
    // Fallible, as the columns are: a chunk of one long set is samples x 200 bytes, which a
    // plain allocation would abort the interpreter on failing to get.
    let room = per_chunk.min(sets.len()) * samples;
    let mut rows: Vec<Sample> = Vec::new();
    if rows.try_reserve_exact(room).is_err() {
        return Err(PyMemoryError::new_err(format!(
            "{room} samples of working memory ({} MB) do not fit in memory",
            (room * std::mem::size_of::<Sample>()) >> 20
        )));
    }
    rows.resize(room, Sample::default());
    for chunk in sets.chunks(per_chunk) {
        let rows = &mut rows[..chunk.len() * samples];
        py.detach(|| -> gnomon::Result<()> {
            // A set that fails has NaN rows (never zeros, which read as a motion); its error
            // is its summary's status.
            let outcomes = evaluator.samples_into(plan, chunk, samples, rows)?;
            for ((&set, set_rows), failed) in
                chunk.iter().zip(rows.chunks(samples)).zip(outcomes.iter())
            {
                set_col.extend(std::iter::repeat_n(plan.label(set) as u64, samples));
                for (c, col) in cols.iter_mut().enumerate() {
                    if failed.is_some() {
                        col.extend(std::iter::repeat_n(f64::NAN, samples));
                        continue;
                    }
                    col.extend(
                        set_rows
                            .iter()
                            .map(|r| bytemuck::cast_ref::<Sample, [f64; dense::COUNT]>(r)[c]),
                    );
                }
            }
            Ok(())
        })
        .map_err(|e| to_py(py, e))?;
        py.check_signals()?;
    }
    let dict = PyDict::new(py);
    dict.set_item("set", PyArray1::from_vec(py, set_col))?;
    for (col, values) in SAMPLE_COLUMNS.iter().zip(cols) {
        dict.set_item(col.name, PyArray1::from_vec(py, values))?;
    }
    Ok(dict)
}

/// Evaluates a job (its JSON text, or a job file's path): `(summary, samples)`, `samples`
/// None when not asked for; with `out`, its dense samples are also written there (as `gnomon
/// eval --out` writes them), an .mcap's stamps from `start_time` (s since the Unix epoch).
#[pyfunction]
#[pyo3(signature = (job_json, job_path, backend, samples, out=None, start_time=0.0))]
fn run_job<'py>(
    py: Python<'py>,
    job_json: Option<&str>,
    job_path: Option<std::path::PathBuf>,
    backend: &str,
    samples: bool,
    out: Option<std::path::PathBuf>,
    start_time: f64,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
    let start = table::StartTime::from_secs(start_time)
        .map_err(|e| named_error(py, &format!("start_time = {start_time}"), e))?;
    let job = match (job_json, job_path) {
        (Some(text), None) => parse_job(py, text)?,
        (None, Some(path)) => Job::read(&path).map_err(|e| to_py(py, e))?,
        _ => return Err(input_error(py, "give a job dict or a job file path".into())),
    };
    let choice = backend_choice(py, backend)?;
    let arm = job.arm;
    let evaluator = py
        .detach(|| Evaluator::new(choice, arm))
        .map_err(|e| to_py(py, e))?;
    let plan = py.detach(|| job.plan());
    let all: Vec<usize> = (0..plan.len()).collect();
    let summary = summaries_dict(py, &evaluator, &plan, &all, job.samples)?;
    let dense = if samples {
        Some(samples_dict(py, &evaluator, &plan, &all, job.samples)?)
    } else {
        None
    };
    if let Some(path) = out {
        py.detach(|| write_samples(&evaluator, &plan, job.samples, &path, start))
            .map_err(|e| to_py(py, e))?;
    }
    Ok((summary, dense))
}

/// The dense samples of every valid set of `plan` into the table at `path` (any format of
/// `eval --out`, `.mcap` included), set by set; committed only when all are written.
fn write_samples(
    evaluator: &Evaluator,
    plan: &Plan,
    samples: usize,
    path: &std::path::Path,
    start: table::StartTime,
) -> gnomon::Result<()> {
    let schema = table::sample_schema();
    let mut w = table::create_stamped(path, &schema, start)?;
    let mut rows = vec![Sample::default(); samples];
    for set in 0..plan.len() {
        if plan.status(set).is_some() {
            continue;
        }
        evaluator
            .samples_into(plan, &[set], samples, &mut rows)?
            .check()?;
        let mut batch = Batch::with_capacity(&schema, samples);
        table::push_samples(&mut batch, plan.label(set) as u64, &rows);
        w.write(&batch)?;
    }
    w.finish()
}

/// Per-set tangents as the Python layer passes them: values end to end, offsets, and whether
/// each set has any.
type Tangents<'py> = (
    PyReadonlyArray1<'py, f64>,
    PyReadonlyArray1<'py, u64>,
    PyReadonlyArray1<'py, bool>,
);

/// The tangents of each of `n` sets (None where a set has none).
fn tangent_sets(
    py: Python<'_>,
    name: &str,
    (values, offsets, given): Tangents<'_>,
    n: usize,
) -> PyResult<Vec<Option<Vec<f64>>>> {
    let (values, offsets, given) = (values.as_array(), offsets.as_array(), given.as_array());
    if offsets.len() != n + 1 || given.len() != n {
        return Err(input_error(
            py,
            format!("{name} holds {} sets, theta {n}", given.len()),
        ));
    }
    let bad = offsets[0] != 0
        || offsets[n] as usize != values.len()
        || offsets.windows(2).into_iter().any(|w| w[0] > w[1]);
    if bad {
        return Err(input_error(py, format!("{name}: offsets out of order")));
    }
    Ok((0..n)
        .map(|i| {
            given[i].then(|| {
                values
                    .slice(numpy::ndarray::s![
                        offsets[i] as usize..offsets[i + 1] as usize
                    ])
                    .to_vec()
            })
        })
        .collect())
}

/// Via-point sets planned with one method: the CPU stage, done once.
#[pyclass(name = "Plan", module = "gnomon._gnomon", frozen)]
struct PyPlan {
    plan: Plan,
}

#[pymethods]
impl PyPlan {
    /// `theta`, `phi`, `l`: every set's values end to end (float64), set `i` at
    /// `offsets[i]..offsets[i + 1]`; `method_json`: the job schema's `angles`, `tangents`,
    /// `radial` and `time` as a JSON object; tangents per set for the `clamped` and `given`
    /// rules.
    #[new]
    #[pyo3(signature = (theta, phi, l, offsets, method_json, polar_tangents=None, radial_tangents=None, times=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        theta: PyReadonlyArray1<'_, f64>,
        phi: PyReadonlyArray1<'_, f64>,
        l: PyReadonlyArray1<'_, f64>,
        offsets: PyReadonlyArray1<'_, u64>,
        method_json: &str,
        polar_tangents: Option<Tangents<'_>>,
        radial_tangents: Option<Tangents<'_>>,
        times: Option<Tangents<'_>>,
    ) -> PyResult<Self> {
        let (theta, phi, l) = (theta.as_array(), phi.as_array(), l.as_array());
        let offsets: Vec<usize> = offsets.as_array().iter().map(|&o| o as usize).collect();
        let values = theta.len();
        if phi.len() != values || l.len() != values {
            return Err(input_error(
                py,
                format!(
                    "theta, phi and l hold {values}, {} and {} values",
                    phi.len(),
                    l.len()
                ),
            ));
        }
        let ordered = offsets.first() == Some(&0)
            && offsets.last() == Some(&values)
            && offsets.windows(2).all(|w| w[0] <= w[1]);
        if !ordered {
            return Err(input_error(
                py,
                format!("offsets must rise from 0 to {values}"),
            ));
        }
        let n = offsets.len() - 1;
        let polar = polar_tangents
            .map(|t| tangent_sets(py, "polar_tangents", t, n))
            .transpose()?;
        let radial = radial_tangents
            .map(|t| tangent_sets(py, "radial_tangents", t, n))
            .transpose()?;
        let times = times.map(|t| tangent_sets(py, "times", t, n)).transpose()?;
        let mut job: Job = serde_json::from_str(method_json)
            .map_err(|e| input_error(py, format!("method: {e}")))?;
        job.check_method().map_err(|e| to_py(py, e))?;
        let tangents =
            |t: &Option<Vec<Option<Vec<f64>>>>, i: usize| t.as_ref().and_then(|t| t[i].clone());
        let part = |a: &numpy::ndarray::ArrayView1<'_, f64>, i: usize| {
            a.slice(numpy::ndarray::s![offsets[i]..offsets[i + 1]])
                .to_vec()
        };
        job.sets = (0..n)
            .map(|i| SetSpec {
                theta: part(&theta, i),
                phi: part(&phi, i),
                l: part(&l, i),
                polar_tangents: tangents(&polar, i),
                radial_tangents: tangents(&radial, i),
                id: None,
                times: tangents(&times, i),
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

    /// Set `set` at the times `t` (s), in f64 (the right limit at a knot), for the arm of
    /// `arm_json` (default: the plan's): the sample columns as a dict of arrays.
    #[pyo3(signature = (set, t, arm_json=None))]
    fn at<'py>(
        &self,
        py: Python<'py>,
        set: usize,
        t: PyReadonlyArray1<'_, f64>,
        arm_json: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.plan.check_sets(&[set]).map_err(|e| to_py(py, e))?;
        let arm = match arm_json {
            Some(text) => {
                serde_json::from_str(text).map_err(|e| input_error(py, format!("arm: {e}")))?
            }
            None => self.plan.arm().copied().unwrap_or_default(),
        };
        let rows: Vec<Sample> = t
            .as_array()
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

    /// The time-optimal profile of set `set`: `theta` (rad) at the grid points, `x`
    /// (theta_d^2), `u` (theta_dd per interval), `t` (s), `controllable_lo`/`_hi` (the
    /// controllable sets of x), `duration`.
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

    /// Number of sets, valid or not.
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

    /// The duration (s) of each set (NaN for an invalid one), as an array.
    fn durations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let d: Vec<f64> = (0..self.plan.len())
            .map(|i| match self.plan.status(i) {
                None => self.plan.header(i).duration,
                Some(_) => f64::NAN,
            })
            .collect();
        PyArray1::from_vec(py, d)
    }
}

/// An evaluator on one backend, made once and reused.
#[pyclass(name = "Evaluator", module = "gnomon._gnomon", frozen)]
struct PyEvaluator {
    evaluator: Evaluator,
}

#[pymethods]
impl PyEvaluator {
    /// `backend`: "cpu", "gpu" or "auto"; `arm_json`: the job schema's arm object as JSON.
    #[new]
    #[pyo3(signature = (backend="auto", arm_json=None))]
    fn new(py: Python<'_>, backend: &str, arm_json: Option<&str>) -> PyResult<Self> {
        let choice = backend_choice(py, backend)?;
        let arm = match arm_json {
            None => gnomon::Arm::default(),
            Some(text) => {
                serde_json::from_str(text).map_err(|e| input_error(py, format!("arm: {e}")))?
            }
        };
        let evaluator = py
            .detach(|| Evaluator::new(choice, arm))
            .map_err(|e| to_py(py, e))?;
        Ok(PyEvaluator { evaluator })
    }

    /// Which backend runs, in words.
    fn describe(&self) -> String {
        self.evaluator.describe().to_string()
    }

    /// Whether the evaluator runs on a GPU.
    #[getter]
    fn is_gpu(&self) -> bool {
        self.evaluator.is_gpu()
    }

    /// One summary row per set of `plan`, as a dict of arrays.
    #[pyo3(signature = (plan, samples=1000))]
    fn summaries<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let all: Vec<usize> = (0..plan.plan.len()).collect();
        summaries_dict(py, &self.evaluator, &plan.plan, &all, samples)
    }

    /// The gradients of `fields` (summary column names) for every set (docs/model.md §13), in
    /// f64 on all cores with the GIL released, chunk by chunk: a dict of `fields`, `values`
    /// (sets x fields), `via` (via-points of all sets x fields x 3, set after set), `offsets`
    /// (sets + 1, into `via`'s rows), `time` (time-law parameters of all sets x fields) with
    /// `time_offsets`, and `status` (a status name per set).
    #[pyo3(signature = (plan, samples=1000, fields=None))]
    fn gradients<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: usize,
        fields: Option<Vec<String>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let fields: Vec<Field> = match fields {
            None => Field::ALL.to_vec(),
            Some(names) => names
                .iter()
                .map(|n| Field::from_name(n))
                .collect::<gnomon::Result<_>>()
                .map_err(|e| to_py(py, e))?,
        };
        let plan = &plan.plan;
        let mut all: Vec<gnomon::grad::SetGradient> = Vec::with_capacity(plan.len());
        let sets: Vec<usize> = (0..plan.len()).collect();
        for chunk in sets.chunks(CHUNK_SETS) {
            let sub = py
                .detach(|| self.evaluator.gradients_of(plan, chunk, samples, &fields))
                .map_err(|e| to_py(py, e))?;
            all.extend(sub);
            py.check_signals()?;
        }
        let f = fields.len();
        let mut values: Vec<f64> = Vec::with_capacity(all.len() * f);
        let (mut via, mut offsets) = (Vec::new(), vec![0u64]);
        let (mut time, mut time_offsets) = (Vec::new(), vec![0u64]);
        let mut status = Vec::with_capacity(all.len());
        for g in &all {
            values.extend(&g.values);
            let n = g.via.first().map_or(0, Vec::len);
            for i in 0..n {
                for k in 0..f {
                    via.extend(g.via[k][i]);
                }
            }
            offsets.push(offsets.last().unwrap() + n as u64);
            let k_time = g.time.iter().map(Vec::len).max().unwrap_or(0);
            for j in 0..k_time {
                for k in 0..f {
                    time.push(g.time[k].get(j).copied().unwrap_or(f64::NAN));
                }
            }
            time_offsets.push(time_offsets.last().unwrap() + k_time as u64);
            status.push(match &g.status {
                gnomon::eval::Status::Ok => "ok",
                gnomon::eval::Status::Invalid { kind, .. } => kind,
            });
        }
        let dict = PyDict::new(py);
        dict.set_item(
            "fields",
            fields.iter().map(|f| f.name()).collect::<Vec<_>>(),
        )?;
        dict.set_item("values", PyArray1::from_vec(py, values))?;
        dict.set_item("via", PyArray1::from_vec(py, via))?;
        dict.set_item("offsets", PyArray1::from_vec(py, offsets))?;
        dict.set_item("time", PyArray1::from_vec(py, time))?;
        dict.set_item("time_offsets", PyArray1::from_vec(py, time_offsets))?;
        dict.set_item("status", status)?;
        Ok(dict)
    }

    /// The dense Jacobians of q, P and Q (docs/model.md §13) of the chosen sets, with the GIL
    /// released: a dict of `columns` (their names), `values` (samples x 9 per set, set after
    /// set), `jacobian` (samples x 9 x via-points x 3 per set, set after set) and `via_points`
    /// (per set).
    #[pyo3(signature = (plan, samples, sets))]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: usize,
        sets: Vec<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let plan = &plan.plan;
        let (mut values, mut jacobian, mut counts): (Vec<f64>, Vec<f64>, Vec<u64>) =
            (Vec::new(), Vec::new(), Vec::new());
        for &set in &sets {
            let j = py
                .detach(|| {
                    let arm = self.evaluator.arm_for(plan)?;
                    gnomon::grad::sample_jacobians(plan, set, arm, samples)
                })
                .map_err(|e| to_py(py, e))?;
            values.extend(j.values.iter().flatten());
            jacobian.extend(j.jacobian);
            counts.push(j.via_points as u64);
            py.check_signals()?;
        }
        let dict = PyDict::new(py);
        dict.set_item("columns", gnomon::grad::JACOBIAN_COLUMNS.to_vec())?;
        dict.set_item("values", PyArray1::from_vec(py, values))?;
        dict.set_item("jacobian", PyArray1::from_vec(py, jacobian))?;
        dict.set_item("via_points", PyArray1::from_vec(py, counts))?;
        Ok(dict)
    }

    /// Dense samples of the chosen sets (all when None), set-major 1-D arrays.
    #[pyo3(signature = (plan, samples=1000, sets=None))]
    fn samples<'py>(
        &self,
        py: Python<'py>,
        plan: &PyPlan,
        samples: usize,
        sets: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sets = sets.unwrap_or_else(|| (0..plan.plan.len()).collect());
        samples_dict(py, &self.evaluator, &plan.plan, &sets, samples)
    }
}

/// Runs (or resumes) a sweep into `out`, exactly as `gnomon sweep` with the same settings
/// would (the same rows and identity, so CLI and Python shards merge together).
/// `source_json`: `{"Generated": {...}}` (ranges in radians and metres) or `{"Input": path,
/// "angles": "deg"|"rad"}`; `method_json`: a job object (arm, tangents, radial, time, samples;
/// its sets ignored). Returns `(complete, rows, resumed)`.
#[pyfunction]
#[pyo3(signature = (out, source_json, method_json, backend, shard, resume, chunk, points, stop_after_chunks=None))]
#[allow(clippy::too_many_arguments)]
fn run_sweep(
    py: Python<'_>,
    out: std::path::PathBuf,
    source_json: &str,
    method_json: &str,
    backend: &str,
    shard: (u64, u64),
    resume: bool,
    chunk: usize,
    points: Option<bool>,
    stop_after_chunks: Option<usize>,
) -> PyResult<(bool, u64, u64)> {
    use gnomon::sweep::{Outcome, RunOptions, SetsFrom, Sweep};
    use std::sync::atomic::{AtomicBool, Ordering};
    if shard.1 == 0 || shard.0 >= shard.1 {
        return Err(input_error(py, format!("shard {shard:?}: need 0 <= K < N")));
    }
    let method: Job =
        serde_json::from_str(method_json).map_err(|e| input_error(py, format!("method: {e}")))?;
    method.check_method().map_err(|e| to_py(py, e))?;
    let source: serde_json::Value =
        serde_json::from_str(source_json).map_err(|e| input_error(py, format!("source: {e}")))?;
    // The CLI's same-file check: the output over the input is refused before any work.
    let input = source
        .get("Input")
        .and_then(|p| p.as_str())
        .map(std::path::PathBuf::from);
    gnomon::io::refuse_same_paths(&[
        ("input argument", input.as_ref()),
        ("out argument", Some(&out)),
    ])
    .map_err(|e| to_py(py, e))?;
    let from = match input {
        Some(path) => SetsFrom::Input {
            path,
            radians: source.get("angles").and_then(|a| a.as_str()) == Some("rad"),
        },
        // {"Generated": {...}}, l null for the arm's reach (the resolver's default).
        None => {
            serde_json::from_value(source).map_err(|e| input_error(py, format!("source: {e}")))?
        }
    };
    // The CLI's resolver: the same defaults, input detection and refusals, before any work.
    let mut sweep = Sweep::resolve(from, &method, shard).map_err(|e| to_py(py, e))?;
    let choice = backend_choice(py, backend)?;
    let arm = sweep.arm;
    let evaluator = py
        .detach(|| Evaluator::new(choice, arm))
        .map_err(|e| to_py(py, e))?;
    sweep.backend = if evaluator.is_gpu() { "gpu" } else { "cpu" }.into();
    let parquet = out.extension().and_then(|e| e.to_str()) == Some("parquet");
    sweep.points = points.unwrap_or(parquet);
    // The sweep runs on its own thread; this one checks for signals, and a Ctrl-C stops the
    // sweep after its chunk in hand (the partial file keeps every finished chunk).
    let interrupted = AtomicBool::new(false);
    let mut signal = None;
    let outcome = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let mut progress = |_: u64| {};
            gnomon::sweep::run(
                &sweep,
                &evaluator,
                &out,
                RunOptions {
                    resume,
                    chunk,
                    interrupted: &interrupted,
                    progress: &mut progress,
                    stop_after_chunks,
                },
                None,
            )
        });
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(20)));
            if let Err(e) = py.check_signals() {
                interrupted.store(true, Ordering::SeqCst);
                signal.get_or_insert(e);
            }
        }
        worker.join().expect("the sweep thread does not panic")
    });
    if let Some(e) = signal {
        return Err(e);
    }
    match outcome.map_err(|e| to_py(py, e))?.0 {
        Outcome::Complete { rows, resumed } => Ok((true, rows, resumed)),
        Outcome::AlreadyComplete { rows } => Ok((true, rows, rows)),
        Outcome::Interrupted { rows, .. } => Ok((false, rows, 0)),
    }
}

/// Merges the outputs of a sharded sweep into `out` (see `gnomon merge`); returns the rows.
#[pyfunction]
#[pyo3(signature = (parts, out, points=true))]
fn merge(
    py: Python<'_>,
    parts: Vec<std::path::PathBuf>,
    out: std::path::PathBuf,
    points: bool,
) -> PyResult<u64> {
    py.detach(|| gnomon::sweep::merge_with(&parts, &out, points))
        .map(|m| m.rows)
        .map_err(|e| to_py(py, e))
}

/// The status names a summary's `status` column can hold, in the order of their codes.
#[pyfunction]
fn status_names() -> Vec<&'static str> {
    std::iter::once("ok").chain(RsInputError::KINDS).collect()
}

/// For `gnomon/__init__.py`, which calls it through ctypes before this module is
/// initialised: the CPU extensions this build uses that the CPU lacks (`" avx avx2 fma"`), or
/// null. A build for x86-64-v3 on an older CPU would die of an illegal instruction as soon as
/// code compiled for those extensions runs; only C runs to answer (`gnomon::cpu`), so Python
/// can raise ImportError instead.
#[no_mangle]
pub extern "C" fn gnomon_cpu_missing() -> *const std::ffi::c_char {
    gnomon::cpu::missing_raw()
}

/// Optimises every set of `plan` (`gnomon::optimize`, PANOC on the exact gradients) with the
/// GIL released: the optimised sets as a plan of the same method (a set that cannot start
/// keeps its via-points, an invalid one its error), and a report dict (`status`, `message`,
/// `start_objective`, `objective`, `iterations`, `evaluations`, `start`, one entry a set).
/// `minimize`: `field[:weight],...`; `free`: of "theta", "phi", "l".
#[pyfunction]
#[pyo3(signature = (plan, minimize, free, free_ends, phi_step, l_step, phi_range, l_range, min_gap, penalty, constraint, samples, starts, seed, max_iter, tolerance))]
#[allow(clippy::too_many_arguments)]
fn optimize<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    minimize: &str,
    free: Vec<String>,
    free_ends: bool,
    phi_step: Option<f64>,
    l_step: Option<f64>,
    phi_range: Option<(f64, f64)>,
    l_range: Option<(f64, f64)>,
    min_gap: f64,
    penalty: f64,
    constraint: bool,
    samples: usize,
    starts: usize,
    seed: u64,
    max_iter: usize,
    tolerance: f64,
) -> PyResult<(PyPlan, Bound<'py, PyDict>)> {
    use gnomon::optimize::{
        self as opt, Bounds, Freedom, LimitHandling, Objective, Outcome, Settings,
    };
    let limits = if constraint {
        LimitHandling::Constraint
    } else {
        LimitHandling::Penalty
    };
    let objective = Objective::parse(minimize, penalty, limits).map_err(|e| to_py(py, e))?;
    let freedom = Freedom {
        theta: free.iter().any(|f| f == "theta"),
        phi: free.iter().any(|f| f == "phi"),
        l: free.iter().any(|f| f == "l"),
        ends: free_ends,
    };
    let bounds = Bounds {
        phi_step,
        l_step,
        phi_range,
        l_range,
        min_gap,
    };
    let settings = Settings {
        samples,
        max_iterations: max_iter,
        tolerance,
        starts,
        seed,
    };
    let source = &plan.plan;
    let arm = source.arm().copied().unwrap_or_default();
    let results = py.detach(|| opt::optimize(source, &arm, &objective, freedom, bounds, settings));
    py.check_signals()?;
    let mut out = Plan::with_arm(&arm);
    let report = PyDict::new(py);
    let (mut status, mut message) = (Vec::new(), Vec::new());
    let (mut before, mut after) = (Vec::new(), Vec::new());
    let (mut iterations, mut evaluations, mut start) = (Vec::new(), Vec::new(), Vec::new());
    for (set, r) in results.iter().enumerate() {
        let label = source.label(set);
        match (r, source.input(set)) {
            (Ok(o), Some(input)) => {
                out.push_as(label, &o.via, &input.rules, input.law, input.time);
                status.push(o.outcome.name());
                message.push(match &o.outcome {
                    Outcome::InfeasibleStart(m) => m.clone(),
                    _ => String::new(),
                });
                before.push(o.start_objective);
                after.push(o.objective);
                iterations.push(o.iterations as u64);
                evaluations.push(o.evaluations as u64);
                start.push(o.start as u64);
            }
            (r, _) => {
                let e = match r {
                    Err(e) => e.clone(),
                    Ok(_) => source
                        .status(set)
                        .cloned()
                        .expect("an invalid set has its error"),
                };
                status.push("invalid");
                message.push(e.to_string());
                out.push_invalid_with(label, e, source.via_count(set));
                before.push(f64::NAN);
                after.push(f64::NAN);
                iterations.push(0);
                evaluations.push(0);
                start.push(0);
            }
        }
    }
    report.set_item("status", status)?;
    report.set_item("message", message)?;
    report.set_item("start_objective", PyArray1::from_vec(py, before))?;
    report.set_item("objective", PyArray1::from_vec(py, after))?;
    report.set_item("iterations", PyArray1::from_vec(py, iterations))?;
    report.set_item("evaluations", PyArray1::from_vec(py, evaluations))?;
    report.set_item("start", PyArray1::from_vec(py, start))?;
    Ok((PyPlan { plan: out }, report))
}

/// The arm of `arm_json` (the job schema's arm object; default arm when None) as URDF.
#[pyfunction]
#[pyo3(signature = (arm_json=None))]
fn arm_urdf(py: Python<'_>, arm_json: Option<&str>) -> PyResult<String> {
    Ok(gnomon::robot::urdf(&parse_arm(py, arm_json)?))
}

/// The arm of `arm_json` as MJCF (MuJoCo).
#[pyfunction]
#[pyo3(signature = (arm_json=None))]
fn arm_mjcf(py: Python<'_>, arm_json: Option<&str>) -> PyResult<String> {
    Ok(gnomon::robot::mjcf(&parse_arm(py, arm_json)?))
}

fn parse_arm(py: Python<'_>, arm_json: Option<&str>) -> PyResult<gnomon::Arm> {
    let arm: gnomon::Arm = match arm_json {
        None => gnomon::Arm::default(),
        Some(text) => {
            serde_json::from_str(text).map_err(|e| input_error(py, format!("arm: {e}")))?
        }
    };
    arm.validate().map_err(|e| to_py(py, e))?;
    Ok(arm)
}

#[pymodule]
fn _gnomon(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("GpuError", py.get_type::<GpuError>())?;
    m.add_class::<PyPlan>()?;
    m.add_class::<PyEvaluator>()?;
    m.add_function(wrap_pyfunction!(run_job, m)?)?;
    m.add_function(wrap_pyfunction!(status_names, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(arm_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(arm_mjcf, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    let extensions: Vec<&str> = gnomon::cpu::EXTENSIONS
        .split(',')
        .filter(|e| !e.is_empty())
        .collect();
    m.add("CPU_EXTENSIONS", extensions)?;
    Ok(())
}

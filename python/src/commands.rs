//! The package's functions, each the Python face of a `gnomon` command: `run` (eval),
//! `sweep`, `sweep_done`, `merge`, `optimize`, `arm_urdf` and `arm_mjcf` (arm).

use crate::args;
use crate::columns::{samples_dict, summaries_dict, write_samples};
use crate::errors::{backend_choice, input_error, named_error, parse_job, to_py};
use crate::plan::PyPlan;
use gnomon::io::job::Job;
use gnomon::io::table;
use gnomon::{Evaluator, Plan};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};
use std::path::PathBuf;

/// What `run` returns: `summary` (column name -> 1-D array, one entry per set) and `samples`
/// (column name -> 1-D array, set-major; None when not asked for).
#[pyclass(name = "Output", module = "gnomon", frozen)]
pub struct Output {
    #[pyo3(get)]
    summary: Py<PyDict>,
    #[pyo3(get)]
    samples: Option<Py<PyDict>>,
}

#[pymethods]
impl Output {
    #[new]
    #[pyo3(signature = (summary, samples=None))]
    fn new(summary: Py<PyDict>, samples: Option<Py<PyDict>>) -> Self {
        Output { summary, samples }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let rows = |d: &Py<PyDict>, column: &str| -> PyResult<usize> {
            d.bind(py).get_item(column)?.map_or(Ok(0), |c| c.len())
        };
        let dense = match &self.samples {
            None => "no samples".to_string(),
            Some(s) => format!("{} samples", rows(s, "t")?),
        };
        Ok(format!(
            "<gnomon.Output: {} sets, {dense}>",
            rows(&self.summary, "set")?
        ))
    }
}

/// Evaluates a job: a dict in the job-file schema, or the path of a job file.
///
/// `samples=False` computes summaries only, with no per-sample work or memory. The results
/// equal `gnomon eval --job ... --backend ...` bit for bit on the CPU. `out`: also write the
/// dense samples there, as `gnomon eval --out` does (.csv, .parquet, .npz, .npy, or .mcap:
/// ROS 2 JointState and PointStamped messages). `start_time`: the instant of t = 0 in an
/// .mcap's stamps, seconds since the Unix epoch (as `eval --start-time`; a float holds it to
/// about 0.2 us today).
#[pyfunction]
#[pyo3(signature = (job, backend="cpu", samples=true, out=None, start_time=0.0))]
pub fn run(
    py: Python<'_>,
    job: &Bound<'_, PyAny>,
    backend: &str,
    samples: bool,
    out: Option<PathBuf>,
    start_time: f64,
) -> PyResult<Output> {
    let start = table::StartTime::from_secs(start_time)
        .map_err(|e| named_error(py, &format!("start_time = {start_time}"), e))?;
    let job = if job.cast::<PyMapping>().is_ok() {
        parse_job(py, &args::json_text("job", job)?)?
    } else if let Ok(path) = job.extract::<PathBuf>() {
        Job::read(&path).map_err(|e| to_py(py, e))?
    } else {
        let kind = job.get_type().name()?;
        return Err(input_error(
            py,
            format!("job: a dict or a path, not {kind}"),
        ));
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
        Some(samples_dict(py, &evaluator, &plan, &all, job.samples)?.unbind())
    } else {
        None
    };
    if let Some(path) = out {
        py.detach(|| write_samples(&evaluator, &plan, job.samples, &path, start))
            .map_err(|e| to_py(py, e))?;
    }
    Ok(Output {
        summary: summary.unbind(),
        samples: dense,
    })
}

/// What `sweep` did: `complete` (False when interrupted), `rows` in the output or the
/// partial file, `resumed` of them kept from an earlier run, and the output `path`.
#[pyclass(name = "SweepResult", module = "gnomon", frozen)]
pub struct SweepResult {
    #[pyo3(get)]
    complete: bool,
    #[pyo3(get)]
    rows: u64,
    #[pyo3(get)]
    resumed: u64,
    #[pyo3(get)]
    path: String,
}

#[pymethods]
impl SweepResult {
    #[new]
    fn new(complete: bool, rows: u64, resumed: u64, path: String) -> Self {
        SweepResult {
            complete,
            rows,
            resumed,
            path,
        }
    }

    fn __repr__(&self) -> String {
        let state = if self.complete {
            "complete"
        } else {
            "interrupted"
        };
        format!(
            "<gnomon.SweepResult {state}: {} rows ({} resumed) -> {}>",
            self.rows, self.resumed, self.path
        )
    }
}

/// Runs (or, with `resume=True`, continues) a sweep into `out`, exactly as `gnomon sweep`
/// with the same settings: the same rows, the same `OUT.sweep.json` identity, so shards run
/// from Python and from the CLI merge together (`merge`). Generated sets: `sets`, `seed`,
/// `via`, `theta_step` and `phi` ranges in degrees, `l` in metres (default the arm's reach),
/// `closed`. Or `input`: a job (.json, its own arm and method) or a via-point table (.csv,
/// .parquet; `angles` its unit). `shard=(K, N)` takes the sets with index % N == K. A
/// finished chunk is durable: a killed run resumes from its partial file (`resume=True`).
/// Ctrl-C stops the sweep after its chunk in hand, the partial file kept.
#[pyfunction]
#[pyo3(signature = (out, sets=None, seed=1, via=8, theta_step=(20.0, 70.0), phi=(10.0, 60.0), l=None, closed=false, input=None, angles="deg", arm=None, tangents=args::Tangents::pchip(), radial="phi", time=None, samples=1000, backend="auto", shard=(0, 1), resume=false, chunk=16384, points=None, _stop_after_chunks=None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    out: PathBuf,
    sets: Option<u64>,
    seed: u64,
    via: usize,
    theta_step: (f64, f64),
    phi: (f64, f64),
    l: Option<(f64, f64)>,
    closed: bool,
    input: Option<PathBuf>,
    angles: &str,
    arm: Option<&Bound<'_, PyAny>>,
    tangents: args::Tangents<'_>,
    radial: &str,
    time: Option<&Bound<'_, PyAny>>,
    samples: i64,
    backend: &str,
    shard: (u64, u64),
    resume: bool,
    chunk: usize,
    points: Option<bool>,
    _stop_after_chunks: Option<usize>,
) -> PyResult<SweepResult> {
    use gnomon::sweep::{Outcome, RunOptions, SetsFrom, Sweep};
    use std::sync::atomic::{AtomicBool, Ordering};
    if shard.1 == 0 || shard.0 >= shard.1 {
        return Err(input_error(py, format!("shard {shard:?}: need 0 <= K < N")));
    }
    let angles = args::choice(py, "angles", angles, &["rad", "deg"])?;
    let from = match (input, sets) {
        (Some(path), _) => SetsFrom::Input {
            path,
            radians: angles == "rad",
        },
        (None, Some(count)) => SetsFrom::Generated {
            count,
            seed,
            via_points: via,
            theta_step: (theta_step.0.to_radians(), theta_step.1.to_radians()),
            phi: (phi.0.to_radians(), phi.1.to_radians()),
            l,
            closed,
        },
        (None, None) => {
            return Err(input_error(
                py,
                "give sets=N (generated, with seed) or input=FILE".into(),
            ))
        }
    };
    let mut method = serde_json::json!({
        "tangents": tangents.json()?,
        "radial": radial,
        "samples": args::count(py, "samples", samples, 2)?,
        "sets": [],
        "time": args::time_law(time)?,
    });
    if let Some(arm) = arm.filter(|a| !a.is_none()) {
        method["arm"] = args::json_of("arm", arm)?;
    }
    let method: Job =
        serde_json::from_value(method).map_err(|e| input_error(py, format!("method: {e}")))?;
    method.check_method().map_err(|e| to_py(py, e))?;
    // The CLI's same-file check: the output over the input is refused before any work.
    let input = match &from {
        SetsFrom::Input { path, .. } => Some(path.clone()),
        SetsFrom::Generated { .. } => None,
    };
    gnomon::io::refuse_same_paths(&[
        ("input argument", input.as_ref()),
        ("out argument", Some(&out)),
    ])
    .map_err(|e| to_py(py, e))?;
    // The CLI's resolver: the same defaults, input detection and refusals, before any work.
    let mut sweep = Sweep::resolve(from, &method, shard).map_err(|e| to_py(py, e))?;
    let choice = backend_choice(py, backend)?;
    let arm = sweep.arm;
    let evaluator = py
        .detach(|| Evaluator::new(choice, arm))
        .map_err(|e| to_py(py, e))?;
    sweep.backend = evaluator.backend_name().into();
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
                    stop_after_chunks: _stop_after_chunks,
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
    let (complete, rows, resumed) = match outcome.map_err(|e| to_py(py, e))?.0 {
        Outcome::Complete { rows, resumed } => (true, rows, resumed),
        Outcome::AlreadyComplete { rows } => (true, rows, rows),
        Outcome::Interrupted { rows, .. } => (false, rows, 0),
    };
    Ok(SweepResult {
        complete,
        rows,
        resumed,
        path: out.to_string_lossy().into_owned(),
    })
}

/// Whether `out` holds a finished sweep (the output and its `OUT.sweep.json` are there and
/// no partial file is left).
#[pyfunction]
pub fn sweep_done(out: PathBuf) -> bool {
    use gnomon::sweep::{partial_path, sweep_identity_path};
    out.exists() && sweep_identity_path(&out).exists() && !partial_path(&out).exists()
}

/// Merges the outputs of shards 0/N .. N-1/N of one sweep into `out`, ordered by set (the
/// same checks as `gnomon merge`); returns the rows written. `points=False` leaves the parts'
/// via-point columns out (`merge --no-points`: for .npz and .npy outputs).
#[pyfunction]
#[pyo3(signature = (parts, out, points=true))]
pub fn merge(py: Python<'_>, parts: Vec<PathBuf>, out: PathBuf, points: bool) -> PyResult<u64> {
    py.detach(|| gnomon::sweep::merge_with(&parts, &out, points))
        .map(|m| m.rows)
        .map_err(|e| to_py(py, e))
}

/// The `minimize` argument: `"energy,rms_q2:0.1"`, a list of names, or {name: weight}.
#[derive(FromPyObject)]
pub enum Minimize<'py> {
    Spec(String),
    Weights(Bound<'py, PyMapping>),
    Names(Vec<String>),
}

impl Minimize<'_> {
    /// As `gnomon optimize --minimize` reads it, the weights in the mapping's order.
    fn spec(&self) -> PyResult<String> {
        Ok(match self {
            Minimize::Spec(s) => s.clone(),
            Minimize::Weights(w) => {
                let mut terms = Vec::new();
                for item in w.items()?.iter() {
                    let (name, weight): (String, f64) = item.extract()?;
                    terms.push(format!("{name}:{weight:?}"));
                }
                terms.join(",")
            }
            Minimize::Names(n) => n.join(","),
        })
    }
}

/// The coordinates that move: one name or a sequence of them.
#[derive(FromPyObject)]
pub enum Free {
    One(String),
    Many(Vec<String>),
}

impl Free {
    /// Every coordinate (the default).
    pub fn all() -> Self {
        Free::Many(vec!["theta".into(), "phi".into(), "l".into()])
    }
}

/// Moves each set's via-points to minimise summary fields, by PANOC on the exact gradients
/// (gnomon optimize, docs/model.md §13), every set a start, on all cores with the GIL
/// released.
///
/// minimize: "energy", "energy,rms_q2:0.1", a list of names, or {name: weight}; plus
/// `penalty` times reach_excess + phi_excess + limit_excess. free: the coordinates that move
/// (of the interior via-points; of the ends too with free_ends: a closed loop stays closed).
/// fix: single coordinates held at their start, on top of `free`: a list of via-point
/// indices (all three held) and (index, "phi") or (index, ("theta", "l")) pairs, or the CLI's
/// text "3,5:phi,7:theta+l"; a held interior theta splits the gaps into runs that keep their
/// sums. theta_step, theta_range: theta within its start +- theta_step and within (lo, hi)
/// (rad), by a penalty with `penalty`'s weight (held under limits="constraint"), since theta
/// moves through its gaps. phi_step, l_step: phi and l within their start +- these (rad, m), on top of [0, PHI_MAX]
/// and the arm's reach; phi_range, l_range: (lo, hi) boxes for every moving via-point's phi
/// and l; min_gap: the least theta gap (rad), theta stays increasing. limits: "penalty"
/// (weighted) or "constraint" (the penalty method: the weight grows until they hold).
/// starts: perturbed starts per set besides the set itself (seeded by `seed`), the best kept.
/// Returns (Plan of the optimised sets, report dict: status per set of "converged",
/// "iteration-limit", "infeasible-start" or "invalid", message, start_objective, objective,
/// iterations, evaluations, start).
#[pyfunction]
#[pyo3(signature = (plan, minimize, free=Free::all(), free_ends=false, fix=None, theta_step=None, theta_range=None, phi_step=None, l_step=None, phi_range=None, l_range=None, min_gap=0.02, penalty=1e3, limits="penalty", samples=1000, starts=0, seed=0, max_iter=100, tolerance=1e-4))]
#[allow(clippy::too_many_arguments)]
pub fn optimize<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    minimize: Minimize<'py>,
    free: Free,
    free_ends: bool,
    fix: Option<&Bound<'py, PyAny>>,
    theta_step: Option<f64>,
    theta_range: Option<(f64, f64)>,
    phi_step: Option<f64>,
    l_step: Option<f64>,
    phi_range: Option<(f64, f64)>,
    l_range: Option<(f64, f64)>,
    min_gap: f64,
    penalty: f64,
    limits: &str,
    samples: i64,
    starts: i64,
    seed: u64,
    max_iter: i64,
    tolerance: f64,
) -> PyResult<(PyPlan, Bound<'py, PyDict>)> {
    use gnomon::optimize::{
        self as opt, Bounds, Freedom, LimitHandling, Objective, Outcome, Settings,
    };
    let limits = match args::choice(py, "limits", limits, &["penalty", "constraint"])? {
        "constraint" => LimitHandling::Constraint,
        _ => LimitHandling::Penalty,
    };
    let objective = {
        let penalty = args::finite(py, "penalty", penalty)?;
        Objective::parse(&minimize.spec()?, penalty, limits).map_err(|e| to_py(py, e))?
    };
    let free = match free {
        Free::One(one) => vec![one],
        Free::Many(many) => many,
    };
    for f in &free {
        args::choice(py, "free", f, &["theta", "phi", "l"])?;
    }
    let freedom = Freedom {
        theta: free.iter().any(|f| f == "theta"),
        phi: free.iter().any(|f| f == "phi"),
        l: free.iter().any(|f| f == "l"),
        ends: free_ends,
        fixed: fixes(py, fix)?,
    };
    let given = |name: &str, v: Option<f64>| v.map(|v| args::finite(py, name, v)).transpose();
    let range = |name: &str, r: Option<(f64, f64)>| -> PyResult<Option<(f64, f64)>> {
        r.map(|(lo, hi)| Ok((args::finite(py, name, lo)?, args::finite(py, name, hi)?)))
            .transpose()
    };
    let bounds = Bounds {
        theta_step: given("theta_step", theta_step)?,
        theta_range: range("theta_range", theta_range)?,
        phi_step: given("phi_step", phi_step)?,
        l_step: given("l_step", l_step)?,
        phi_range: range("phi_range", phi_range)?,
        l_range: range("l_range", l_range)?,
        min_gap: args::finite(py, "min_gap", min_gap)?,
    };
    let settings = Settings {
        samples: args::count(py, "samples", samples, 2)?,
        max_iterations: args::count(py, "max_iter", max_iter, 1)?,
        tolerance: args::finite(py, "tolerance", tolerance)?,
        starts: args::count(py, "starts", starts, 0)?,
        seed,
    };
    let source = &plan.plan;
    let arm = source.arm().copied().unwrap_or_default();
    let results = py.detach(|| opt::optimize(source, &arm, &objective, &freedom, bounds, settings));
    py.check_signals()?;
    let mut out = Plan::with_arm(&arm);
    let (mut status, mut message) = (Vec::new(), Vec::new());
    let (mut before, mut after) = (Vec::new(), Vec::new());
    let (mut iterations, mut evaluations, mut start) = (Vec::new(), Vec::new(), Vec::new());
    for (set, r) in results.iter().enumerate() {
        let label = source.label(set);
        match (r, source.input(set)) {
            (Ok(o), Some(input)) => {
                out.push_as(label, &o.via, &input.rules, input.law, input.time);
                status.push(o.outcome.name().to_string());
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
                status.push("invalid".to_string());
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
    let report = PyDict::new(py);
    report.set_item("status", args::text_array(py, status)?)?;
    report.set_item("message", message)?;
    report.set_item("start_objective", PyArray1::from_vec(py, before))?;
    report.set_item("objective", PyArray1::from_vec(py, after))?;
    report.set_item("iterations", PyArray1::from_vec(py, iterations))?;
    report.set_item("evaluations", PyArray1::from_vec(py, evaluations))?;
    report.set_item("start", PyArray1::from_vec(py, start))?;
    Ok((PyPlan { plan: out }, report))
}

/// The `fix` argument (see `optimize`).
fn fixes(py: Python<'_>, fix: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<gnomon::optimize::Fix>> {
    use gnomon::optimize::Fix;
    let Some(fix) = fix.filter(|f| !f.is_none()) else {
        return Ok(vec![]);
    };
    if let Ok(text) = fix.extract::<String>() {
        return Fix::parse_list(&text).map_err(|e| named_error(py, "fix", e));
    }
    let mut out = vec![];
    for item in fix.try_iter()? {
        let item = item?;
        let (via_point, coords) = match item.extract::<usize>() {
            Ok(k) => (k, [true; 3]),
            Err(_) => {
                let (k, names): (usize, Bound<'_, PyAny>) = item.extract().map_err(|_| {
                    input_error(
                        py,
                        format!(
                            "fix: {} is not an index or an (index, coordinates) pair",
                            item.repr().map(|r| r.to_string()).unwrap_or_default()
                        ),
                    )
                })?;
                let names: Vec<String> = match names.extract::<String>() {
                    Ok(one) => vec![one],
                    Err(_) => names.extract()?,
                };
                let coords = Fix::coords(names.iter().map(String::as_str))
                    .map_err(|m| input_error(py, format!("fix: via-point {k}: {m}")))?;
                (k, coords)
            }
        };
        out.push(Fix { via_point, coords });
    }
    Ok(out)
}

/// The arm (the job schema's arm object; the default arm when None) as URDF: links base,
/// column, guide, slider, tip; joints theta (revolute about z0), phi (revolute about the pin
/// axis at the pivot, 0 = up), l (prismatic, its value the distance from the pivot to the
/// tip); gnomon's masses, centres of mass and inertias exactly (docs/model.md §1, §7).
#[pyfunction]
#[pyo3(signature = (arm=None))]
pub fn arm_urdf(py: Python<'_>, arm: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    Ok(gnomon::robot::urdf(&valid_arm(py, arm)?))
}

/// The arm as MJCF (MuJoCo): the same tree and inertias as arm_urdf, gravity -g z0, no
/// contacts; the tip is the site "P".
#[pyfunction]
#[pyo3(signature = (arm=None))]
pub fn arm_mjcf(py: Python<'_>, arm: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    Ok(gnomon::robot::mjcf(&valid_arm(py, arm)?))
}

/// The `arm` argument, checked (the default arm when None).
fn valid_arm(py: Python<'_>, arm: Option<&Bound<'_, PyAny>>) -> PyResult<gnomon::Arm> {
    let arm: gnomon::Arm = match arm.filter(|a| !a.is_none()) {
        None => gnomon::Arm::default(),
        Some(a) => args::schema_value("arm", a)?,
    };
    arm.validate().map_err(|e| to_py(py, e))?;
    Ok(arm)
}

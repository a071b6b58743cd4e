"""gnomon: bulk trajectory planning and evaluation for a rotating extensible (R-R-P) arm.

Via-points (theta, phi, l) are spherical coordinates about the pivot on top of the column; a
polar Hermite interpolant of their gnomonic projection gives the left/right motion, a second one
gives l, a time law gives q(t), and Lagrange's equations give the two torques and the axial
force. The model is docs/model.md in the repository.

    import gnomon
    out = gnomon.run(job, backend="cpu")   # job: a dict in the job-file schema, or a path
    out.summary                            # column name -> 1-D NumPy array, one entry per set
    out.samples                            # column name -> 1-D NumPy array, set-major

    ev = gnomon.Evaluator(backend="auto")
    plan = gnomon.Plan(theta, phi, l, angles="rad")   # 2-D arrays, or sequences of 1-D ones
    ev.summaries(plan, samples=1000)
    ev.samples(plan, samples=1000, sets=[0, 5])       # column -> array (len(sets), samples)

Bad input raises `gnomon.InputError` (a ValueError with `kind`, `set`, `via_point`); an
invalid set inside a batch is a row with its `status`, not an exception. GPU problems raise
`gnomon.GpuError` (a RuntimeError). Evaluation releases the GIL and checks for Ctrl-C between
chunks of sets.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt


def _refuse_an_unsupported_cpu() -> None:
    """Raise ImportError on a CPU that lacks an extension the compiled module uses.

    A build for x86-64-v3 (AVX2, FMA) on an older CPU would kill the interpreter with an
    illegal instruction as soon as code compiled for those extensions runs (at import, or at
    the first call). The module's `gnomon_cpu_missing` answers with C compiled for the x86-64
    baseline, and loading the library through ctypes (unlike importing it) runs none of the
    code compiled for the extensions, so it is asked first.
    """
    import ctypes
    import importlib.util

    spec = importlib.util.find_spec(f"{__name__}._gnomon")
    if spec is None or spec.origin is None:
        return  # the import below says what is wrong
    try:
        ask = ctypes.CDLL(spec.origin).gnomon_cpu_missing
    except (OSError, AttributeError):
        return  # not a library ctypes can open here: the import below decides
    ask.restype = ctypes.c_char_p
    lacking = ask()
    if lacking:
        raise ImportError(
            "this build of gnomon uses the CPU extensions "
            + ", ".join(lacking.decode().split())
            + ", which this CPU lacks; rebuild it for this CPU (without -C target-cpu=x86-64-v3:"
            " delete .cargo/config.toml in the source tree)"
        )


_refuse_an_unsupported_cpu()

from . import _gnomon  # noqa: E402  (after the CPU check, on purpose)
from ._gnomon import GpuError, InputError  # noqa: E402

__all__ = ["run", "Output", "Plan", "Evaluator", "sweep", "sweep_done", "merge", "SweepResult", "InputError",
           "GpuError", "STATUS_NAMES", "CPU_EXTENSIONS", "optimize", "arm_urdf", "arm_mjcf", "ArrayLike",
           "Columns"]
__version__ = _gnomon.__version__

#: The CPU extensions beyond the x86-64 baseline this build uses (checked at import).
CPU_EXTENSIONS = tuple(_gnomon.CPU_EXTENSIONS)

#: Every status a summary row can have, in the order of their numeric codes in .npz/.npy files.
STATUS_NAMES = tuple(_gnomon.status_names())

_TEXT_COLUMNS = ("status", "message", "binding")

#: What the array arguments take: a NumPy array or anything `np.asarray` reads.
ArrayLike = npt.ArrayLike
#: A table as the package returns it: column name -> 1-D array.
Columns = Dict[str, np.ndarray]


def _plain(name: str, value: Any) -> Any:
    """`value` with NumPy scalars and arrays as Python numbers and lists, checked finite: what
    the job schema's JSON carries. A NaN or infinity, or a value of another type, is an
    InputError naming the argument, where it sits and the value."""
    if isinstance(value, Mapping):
        return {str(k): _plain(f"{name}.{k}", v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(f"{name}[{i}]", v) for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not np.isfinite(value):
            raise InputError(f"{name} = {value}: must be a finite number (null for none)")
        return value
    raise InputError(f"{name} = {value!r}: not a number, text, list or dict")


def _numpy_default(value: Any) -> Any:
    """json.dumps's fallback: NumPy scalars and arrays as Python numbers and lists."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _json(name: str, value: Any) -> str:
    """`value` as the job schema's JSON, at json.dumps's speed (a large job dict is millions
    of numbers); what it refuses (a NaN, an object) is walked again to name the argument, where
    it sits and the value (`_plain`)."""
    try:
        return json.dumps(value, allow_nan=False, default=_numpy_default)
    except (ValueError, TypeError):
        _plain(name, value)
        raise


def _time_law(time: Any) -> Dict[str, Any]:
    """The `time` argument as the job schema's object: a dict, or a law's name alone."""
    if time is None:
        return {"law": "constant-rate", "omega": 1.0}
    if isinstance(time, str):
        return {"law": time}
    if isinstance(time, Mapping):
        return dict(time)
    raise InputError(f"time = {time!r}: a dict such as {{'law': 'rest-to-rest', 'duration': 4}} "
                     "or a law's name")


def _choice(name: str, value: Any, allowed: Sequence[str]) -> str:
    """A text argument that must be one of `allowed`."""
    if not isinstance(value, str) or value not in allowed:
        raise InputError(f"{name} = {value!r}: one of " + ", ".join(repr(a) for a in allowed))
    return value


def _count(name: str, value: Any, least: int = 0) -> int:
    """A whole number argument (NumPy integers too), at least `least`."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} = {value!r}: must be a whole number")
    if int(value) < least:
        raise InputError(f"{name} = {int(value)}: must be at least {least}")
    return int(value)


def _number(name: str, value: Any) -> float:
    """A finite real number argument (NumPy scalars too)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} = {value!r}: must be a number")
    if not np.isfinite(float(value)):
        raise InputError(f"{name} = {value!r}: must be a finite number")
    return float(value)


def _arrays(columns: Dict[str, Any]) -> Dict[str, np.ndarray]:
    """Text columns come from Rust as lists of str: make them NumPy arrays too."""
    for name in _TEXT_COLUMNS:
        if name in columns and not isinstance(columns[name], np.ndarray):
            columns[name] = np.array(columns[name], dtype=str)
    return columns


class Output:
    """What `run` returns: `summary` (one entry per set) and `samples` (None when not asked)."""

    __slots__ = ("summary", "samples")

    def __init__(self, summary: Dict[str, np.ndarray], samples: Optional[Dict[str, np.ndarray]]):
        self.summary = summary
        self.samples = samples

    def __repr__(self) -> str:
        n = len(self.summary["set"])
        dense = "no samples" if self.samples is None else f"{len(self.samples['t'])} samples"
        return f"<gnomon.Output: {n} sets, {dense}>"


def run(job: Union[Mapping[str, Any], str, "os.PathLike[str]"], backend: str = "cpu",
        samples: bool = True, out: Union[str, "os.PathLike[str]", None] = None,
        start_time: float = 0.0) -> Output:
    """Evaluates a job: a dict in the job-file schema, or the path of a job file.

    `samples=False` computes summaries only, with no per-sample work or memory.
    The results equal `gnomon eval --job ... --backend ...` bit for bit on the CPU.
    `out`: also write the dense samples there, as `gnomon eval --out` does (.csv, .parquet,
    .npz, .npy, or .mcap: ROS 2 JointState and PointStamped messages).
    `start_time`: the instant of t = 0 in an .mcap's stamps, seconds since the Unix epoch (as
    `eval --start-time`; a float holds it to about 0.2 us today).
    """
    dest = None if out is None else os.fspath(out)
    start_time = _number("start_time", start_time)
    if isinstance(job, Mapping):
        summary, dense = _gnomon.run_job(_json("job", job), None, backend, samples, dest, start_time)
    elif isinstance(job, (str, os.PathLike)):
        summary, dense = _gnomon.run_job(None, os.fspath(job), backend, samples, dest, start_time)
    else:
        raise InputError(f"job: a dict or a path, not {type(job).__name__}")
    return Output(_arrays(summary), None if dense is None else _arrays(dense))


def _sets(name: str, values: Any) -> tuple:
    """Via-point values of every set end to end (float64) and where each set starts: a 2-D
    array is used as it is when already contiguous float64 (no copy), a sequence of 1-D arrays
    (ragged sets) is joined."""
    if isinstance(values, np.ndarray) and values.ndim == 2:
        arr = np.ascontiguousarray(values, dtype=np.float64)
        n, m = arr.shape
        if m == 0:
            raise InputError(f"{name}: the sets have no via-points (shape {arr.shape})")
        return arr.reshape(-1), np.arange(0, n * m + 1, m, dtype=np.uint64)
    if hasattr(values, "to_numpy") and not isinstance(values, np.ndarray):
        # A pandas DataFrame (sets as rows) or Series (one entry per set).
        return _sets(name, values.to_numpy())
    if isinstance(values, np.ndarray) and values.ndim == 1 and values.dtype != object:
        raise InputError(f"{name}: one set is a 1-D array; give [array] or a 2-D array (sets x via-points)")
    parts = []
    for i, v in enumerate(values):
        a = np.asarray(v, dtype=np.float64)
        if a.ndim != 1:
            raise InputError(f"{name}: set {i} is not 1-D (shape {a.shape})")
        parts.append(a)
    lengths = np.fromiter((len(a) for a in parts), dtype=np.uint64, count=len(parts))
    offsets = np.concatenate([np.zeros(1, dtype=np.uint64), np.cumsum(lengths, dtype=np.uint64)])
    flat = np.concatenate(parts) if parts else np.zeros(0)
    return np.ascontiguousarray(flat, dtype=np.float64), offsets


def _tangents(name: str, values: Any, n: int) -> Optional[tuple]:
    """Per-set tangents (None for a set without) end to end, their offsets and a mask."""
    if values is None:
        return None
    if isinstance(values, np.ndarray) and values.ndim == 2:
        flat, offsets = _sets(name, values)
        return flat, offsets, np.ones(len(offsets) - 1, dtype=bool)
    items = list(values)
    if len(items) != n:
        raise InputError(f"{name}: {len(items)} sets given, theta has {n}")
    given = np.array([v is not None for v in items], dtype=bool)
    flat, offsets = _sets(name, [np.zeros(0) if v is None else np.ravel(v) for v in items])
    return flat, offsets, given


class Plan:
    """Via-point sets planned with one method (the CPU stage: tangents and segment tables).

    theta, phi, l: 2-D arrays (sets x via-points) or sequences of 1-D arrays (ragged sets).
    angles: "rad" or "deg" (theta and phi only). tangents: a rule name for both interpolants or
    {"polar": ..., "radial": ...}; radial: "phi" (the paper's) or "theta"; time: the job
    schema's time law, e.g. {"law": "constant-rate", "omega": 1.0},
    {"law": "rest-to-rest", "duration": 5.0}, {"law": "via-times"} (with `times`) or
    {"law": "time-optimal", "grid": 1000, "start_rate": 0, "end_rate": 0} (with an `arm` that
    has limits). times: per set, the via-point times (s, from 0, increasing) of the via-times
    law. arm: the job schema's arm object (lengths, masses, limits), which the time-optimal law
    plans for; evaluate with an Evaluator of the same arm. polar_tangents / radial_tangents:
    per set, the slopes the `clamped` (2) and `given` (one per via-point) rules take. An
    invalid set (or an infeasible one) keeps its place: its summary row carries its status.
    """

    def __init__(self, theta: Any, phi: Any, l: Any, angles: str = "rad",
                 tangents: Union[str, Mapping[str, str]] = "pchip", radial: str = "phi",
                 time: Union[str, Mapping[str, Any], None] = None, times: Any = None,
                 polar_tangents: Any = None, radial_tangents: Any = None,
                 arm: Optional[Mapping[str, Any]] = None) -> None:
        (t, ot), (p, op), (ll, ol) = _sets("theta", theta), _sets("phi", phi), _sets("l", l)
        if not (np.array_equal(ot, op) and np.array_equal(ot, ol)):
            raise InputError("theta, phi and l: the sets differ in number or in length "
                             f"({len(ot) - 1}, {len(op) - 1}, {len(ol) - 1} sets)")
        method = {
            "angles": _choice("angles", angles, ("rad", "deg")),
            "tangents": dict(tangents) if isinstance(tangents, Mapping) else tangents,
            "radial": radial,
            "time": _time_law(time),
            "sets": [],
        }
        if arm is not None:
            method["arm"] = arm
        n = len(ot) - 1
        self._plan = _gnomon.Plan(t, p, ll, ot, _json("method", method),
                                  _tangents("polar_tangents", polar_tangents, n),
                                  _tangents("radial_tangents", radial_tangents, n),
                                  _tangents("times", times, n))

    def __len__(self) -> int:
        return len(self._plan)

    def status(self, set: int) -> Optional[str]:
        """None for a valid set, else its status name."""
        return self._plan.status(set)

    @property
    def durations(self) -> np.ndarray:
        """Each set's duration (s); NaN for an invalid set."""
        return self._plan.durations()

    def at(self, set: int, t: Any, arm: Optional[Mapping[str, Any]] = None) -> Dict[str, np.ndarray]:
        """Set `set` at the times `t` (s) in f64: the sample columns (t, theta, ..., q3). Every
        time must lie in [0, duration]: outside it the trajectory is not defined (its cubics
        would extrapolate), so such a time is an InputError naming it."""
        ts = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=np.float64)))
        duration = float(self.durations[_count("set", set)]) if len(self) > int(set) else np.nan
        outside = ~((ts >= 0.0) & (ts <= duration))
        if np.isfinite(duration) and outside.any():
            bad = float(ts[np.argmax(outside)])
            raise InputError(f"t = {bad} s is outside set {int(set)}'s motion [0, {duration}] s")
        return dict(self._plan.at(set, ts, None if arm is None else _json("arm", arm)))

    def profile(self, set: int) -> Dict[str, Any]:
        """The time-optimal profile of set `set` (a time-optimal plan): the grid `theta` (rad),
        `x` = theta_d^2 there, `u` = theta_dd per interval, `t` (s), `controllable_lo`/`_hi`
        (the controllable sets of x) and `duration` (s)."""
        return dict(self._plan.profile(set))

    def __repr__(self) -> str:
        return f"<gnomon.Plan: {len(self)} sets>"


class Evaluator:
    """Evaluates plans on one backend, made once and reused.

    backend: "cpu" (the f64 reference on all cores), "gpu" (any adapter, software ones
    included) or "auto" (a hardware GPU if there is one, else the CPU). arm: the job schema's
    arm object (lengths, masses, inertias; every field optional).
    """

    def __init__(self, backend: str = "auto", arm: Optional[Mapping[str, Any]] = None) -> None:
        self._ev = _gnomon.Evaluator(backend, None if arm is None else _json("arm", arm))

    @property
    def is_gpu(self) -> bool:
        """Whether this evaluator runs on a GPU."""
        return self._ev.is_gpu

    def describe(self) -> str:
        """Which backend runs, in words (and why, for "auto")."""
        return self._ev.describe()

    def summaries(self, plan: Plan, samples: int = 1000) -> Dict[str, np.ndarray]:
        """One summary row per set: column name -> 1-D array (status as str)."""
        return _arrays(self._ev.summaries(plan._plan, _count("samples", samples, 2)))

    def samples(self, plan: Plan, samples: int = 1000,
                sets: Optional[Sequence[int]] = None) -> Dict[str, np.ndarray]:
        """Dense samples of the chosen sets (all when None): column -> array of shape
        (len(sets), samples), uniform in time, both ends included."""
        samples = _count("samples", samples, 2)
        chosen = None if sets is None else [_count("sets[i]", s) for s in sets]
        cols = self._ev.samples(plan._plan, samples, chosen)
        n = len(plan) if chosen is None else len(chosen)
        return {name: a.reshape(n, samples) for name, a in cols.items()}

    def gradients(self, plan: Plan, samples: int = 1000, fields: Optional[Sequence[str]] = None,
                  values: bool = False, time: bool = False) -> Any:
        """Exact derivatives of summary fields with respect to every set's via-points
        (docs/model.md §13), in f64 on all cores with the GIL released, whatever the backend.

        Returns a dict field -> array of shape (sets, via_points, 3), columns (theta, phi, l) in
        rad and m (a list of (via_points, 3) arrays when the sets differ in length). A closed
        set reports its shared via-point on row 0 (row n-1 is 0). An invalid set's rows are NaN
        (its status is plan.status(set)); so are those of a time-optimal set, which has no
        gradients. fields: summary column names (default: every float field that has one).
        values=True also returns the fields' values, a dict field -> (sets,) array: the pair a
        gradient-based optimiser needs from one call. time=True also returns the derivatives
        with respect to the time law's parameters, a dict field -> (sets, k) array: d/d omega
        (constant rate, k = 1), d/d T (rest-to-rest), d/d t_i (via-times, k = via_points).
        """
        names = None if fields is None else [str(f) for f in ([fields] if isinstance(fields, str) else fields)]
        r = self._ev.gradients(plan._plan, _count("samples", samples, 2), names)
        fields_out = list(r["fields"])
        f = len(fields_out)
        sets = len(r["offsets"]) - 1
        offsets, via = r["offsets"], r["via"].reshape(-1, f, 3)
        lengths = np.diff(offsets)
        ragged = len(set(lengths.tolist())) > 1
        grads: Dict[str, Any] = {}
        for k, name in enumerate(fields_out):
            if ragged:
                grads[name] = [via[offsets[i]:offsets[i + 1], k, :].copy() for i in range(sets)]
            else:
                n = int(lengths[0]) if sets else 0
                grads[name] = via[:, k, :].reshape(sets, n, 3).copy()
        out: list = [grads]
        if values:
            vals = r["values"].reshape(sets, f)
            out.append({name: vals[:, k].copy() for k, name in enumerate(fields_out)})
        if time:
            t_off = r["time_offsets"]
            t = r["time"].reshape(-1, f)
            widths = np.diff(t_off)
            width = int(widths.max()) if sets else 0
            times = {}
            for k, name in enumerate(fields_out):
                a = np.full((sets, width), np.nan)
                for i in range(sets):
                    a[i, :widths[i]] = t[t_off[i]:t_off[i + 1], k]
                times[name] = a
            out.append(times)
        return out[0] if len(out) == 1 else tuple(out)

    def jacobians(self, plan: Plan, samples: int = 1000,
                  sets: Optional[Sequence[int]] = None) -> Dict[str, Any]:
        """Dense Jacobians (docs/model.md §13): the derivative of q (theta, phi, l), P (x, y, z)
        and Q (q1, q2, q3) at every sample with respect to every via-point coordinate, for the
        chosen sets (all when None), in f64 with the GIL released. Returns a dict column ->
        array of shape (len(sets), samples, via_points, 3), columns of the last axis (theta,
        phi, l) in rad and m (a list of (samples, via_points, 3) arrays when the sets differ in
        length), and "values": (len(sets), samples, 9) of the columns themselves. An invalid
        or time-optimal set is an InputError (a set at a time: a Jacobian is large)."""
        samples = _count("samples", samples, 2)
        chosen = list(range(len(plan))) if sets is None else [_count("sets[i]", s) for s in sets]
        r = self._ev.jacobians(plan._plan, samples, chosen)
        cols, counts = list(r["columns"]), r["via_points"].astype(np.int64)
        values = r["values"].reshape(len(chosen), samples, len(cols))
        out: Dict[str, Any] = {"values": values}
        blocks, start = [], 0
        for n in counts:
            size = samples * len(cols) * int(n) * 3
            blocks.append(r["jacobian"][start:start + size].reshape(samples, len(cols), int(n), 3))
            start += size
        ragged = len(set(counts.tolist())) > 1
        for c, name in enumerate(cols):
            parts = [b[:, c] for b in blocks]
            out[name] = parts if ragged else (np.stack(parts) if parts else np.zeros((0, samples, 0, 3)))
        return out

    def __repr__(self) -> str:
        return f"<gnomon.Evaluator: {self.describe()}>"


def arm_urdf(arm: Optional[Mapping[str, Any]] = None) -> str:
    """The arm (the job schema's arm object; the default arm when None) as URDF: links base,
    column, guide, slider, tip; joints theta (revolute about z0), phi (revolute about the pin
    axis at the pivot, 0 = up), l (prismatic, its value the distance from the pivot to the tip);
    gnomon's masses, centres of mass and inertias exactly (docs/model.md §1, §7)."""
    return _gnomon.arm_urdf(None if arm is None else _json("arm", arm))


def arm_mjcf(arm: Optional[Mapping[str, Any]] = None) -> str:
    """The arm as MJCF (MuJoCo): the same tree and inertias as arm_urdf, gravity -g z0, no
    contacts; the tip is the site "P"."""
    return _gnomon.arm_mjcf(None if arm is None else _json("arm", arm))


def _range(name: str, value: Any) -> Optional[tuple]:
    if value is None:
        return None
    lo, hi = (float(v) for v in value)
    return (lo, hi)


def optimize(plan: Plan, minimize: Union[str, Mapping[str, float], Sequence[str]],
             free: Sequence[str] = ("theta", "phi", "l"), free_ends: bool = False,
             phi_step: Optional[float] = None, l_step: Optional[float] = None,
             phi_range: Optional[Sequence[float]] = None, l_range: Optional[Sequence[float]] = None,
             min_gap: float = 0.02, penalty: float = 1e3, limits: str = "penalty",
             samples: int = 1000, starts: int = 0, seed: int = 0, max_iter: int = 100,
             tolerance: float = 1e-4) -> tuple:
    """Moves each set's via-points to minimise summary fields, by PANOC on the exact gradients
    (gnomon optimize, docs/model.md §13), every set a start, on all cores with the GIL released.

    minimize: "energy", "energy,rms_q2:0.1", a list of names, or {name: weight}; plus `penalty`
    times reach_excess + phi_excess + limit_excess. free: the coordinates that move (of the
    interior via-points; of the ends too with free_ends: a closed loop stays closed). phi_step,
    l_step: phi and l within their start +- these (rad, m), on top of [0, PHI_MAX] and the
    arm's reach; phi_range, l_range: (lo, hi) boxes for every moving via-point's phi and l; min_gap: the least theta gap (rad), theta stays increasing. limits:
    "penalty" (weighted) or "constraint" (the penalty method: the weight grows until they
    hold). starts: perturbed starts per set besides the set itself (seeded by `seed`), the
    best kept. Returns (Plan of the optimised sets, report dict: status per set of
    "converged", "iteration-limit", "infeasible-start" or "invalid", message,
    start_objective, objective, iterations, evaluations, start).
    """
    if isinstance(minimize, Mapping):
        spec = ",".join(f"{k}:{float(w)!r}" for k, w in minimize.items())
    elif isinstance(minimize, str):
        spec = minimize
    else:
        spec = ",".join(str(k) for k in minimize)
    free = [_choice("free", f, ("theta", "phi", "l")) for f in ([free] if isinstance(free, str) else free)]
    out, report = _gnomon.optimize(
        plan._plan, spec, free, bool(free_ends),
        None if phi_step is None else float(phi_step), None if l_step is None else float(l_step),
        _range("phi_range", phi_range), _range("l_range", l_range),
        float(min_gap), float(penalty), _choice("limits", limits, ("penalty", "constraint")) == "constraint",
        _count("samples", samples, 2), _count("starts", starts), _count("seed", seed),
        _count("max_iter", max_iter, 1), float(tolerance))
    optimised = Plan.__new__(Plan)
    optimised._plan = out
    report = dict(report)
    report["status"] = np.array(report["status"])
    return optimised, report


class SweepResult:
    """What `sweep` did: `complete` (False when interrupted), `rows` in the output or the
    partial file, `resumed` of them kept from an earlier run, and the output `path`."""

    __slots__ = ("complete", "rows", "resumed", "path")

    def __init__(self, complete: bool, rows: int, resumed: int, path: str) -> None:
        self.complete, self.rows, self.resumed, self.path = complete, rows, resumed, path

    def __repr__(self) -> str:
        state = "complete" if self.complete else "interrupted"
        return f"<gnomon.SweepResult {state}: {self.rows} rows ({self.resumed} resumed) -> {self.path}>"


def sweep(out: Union[str, "os.PathLike[str]"], sets: Optional[int] = None, seed: int = 1,
          via: int = 8, theta_step: Sequence[float] = (20.0, 70.0), phi: Sequence[float] = (10.0, 60.0),
          l: Optional[Sequence[float]] = None, closed: bool = False,
          input: Optional[Union[str, "os.PathLike[str]"]] = None, angles: str = "deg",
          arm: Optional[Mapping[str, Any]] = None, tangents: Union[str, Mapping[str, str]] = "pchip",
          radial: str = "phi", time: Union[str, Mapping[str, Any], None] = None, samples: int = 1000,
          backend: str = "auto", shard: Sequence[int] = (0, 1), resume: bool = False,
          chunk: int = 16384, points: Optional[bool] = None, _stop_after_chunks: Optional[int] = None,
          ) -> SweepResult:
    """Runs (or, with `resume=True`, continues) a sweep into `out`, exactly as `gnomon sweep`
    with the same settings: the same rows, the same `OUT.sweep.json` identity, so shards run
    from Python and from the CLI merge together (`merge`). Generated sets: `sets`, `seed`,
    `via`, `theta_step` and `phi` ranges in degrees, `l` in metres (default the arm's reach),
    `closed`. Or `input`: a job (.json, its own arm and method) or a via-point table (.csv,
    .parquet; `angles` its unit). `shard=(K, N)` takes the sets with index % N == K. A finished
    chunk is durable: a killed run resumes from its partial file (`resume=True`)."""
    if input is not None:
        source = {"Input": os.fspath(input), "angles": _choice("angles", angles, ("rad", "deg"))}
    elif sets is not None:
        rad = lambda r: [float(np.radians(r[0])), float(np.radians(r[1]))]  # noqa: E731
        source = {"Generated": {"count": int(sets), "seed": int(seed), "via_points": int(via),
                                "theta_step": rad(theta_step), "phi": rad(phi),
                                "l": None if l is None else [float(l[0]), float(l[1])],
                                "closed": bool(closed)}}
    else:
        raise InputError("give sets=N (generated, with seed) or input=FILE")
    method = {"tangents": dict(tangents) if isinstance(tangents, Mapping) else tangents,
              "radial": radial, "samples": _count("samples", samples, 2), "sets": [],
              "time": _time_law(time)}
    if arm is not None:
        method["arm"] = arm
    complete, rows, resumed = _gnomon.run_sweep(
        os.fspath(out), _json("source", source), _json("method", method), backend,
        (int(shard[0]), int(shard[1])), bool(resume), int(chunk), points, _stop_after_chunks)
    return SweepResult(complete, rows, resumed, os.fspath(out))


def sweep_done(out: Union[str, "os.PathLike[str]"]) -> bool:
    """Whether `out` holds a finished sweep (the output and its `OUT.sweep.json` are there and
    no partial file is left)."""
    out = os.fspath(out)
    return (os.path.exists(out) and os.path.exists(out + ".sweep.json")
            and not os.path.exists(out + ".partial.csv"))


def merge(parts: Sequence[Union[str, "os.PathLike[str]"]], out: Union[str, "os.PathLike[str]"],
          points: bool = True) -> int:
    """Merges the outputs of shards 0/N .. N-1/N of one sweep into `out`, ordered by set (the
    same checks as `gnomon merge`); returns the rows written. `points=False` leaves the parts'
    via-point columns out (`merge --no-points`: for .npz and .npy outputs)."""
    return _gnomon.merge([os.fspath(p) for p in parts], os.fspath(out), bool(points))

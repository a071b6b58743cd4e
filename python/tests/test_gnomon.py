"""gnomon from Python: the same results as the CLI, errors as Python users expect, a good
citizen (GIL released, Ctrl-C, no leaks), and tables that load into pandas and pyarrow."""

import csv
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import gnomon

REPO = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("GNOMON_BIN", REPO / "target" / "release" / "gnomon"))

PAPER = {
    "theta": [20, 60, 130, 170, 225, 280, 335, 380],
    "phi": [39, 51, 37, 38, 28, 45, 36, 39],
    "l": [1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0],
}
OPEN = {"theta": [0, 50, 120, 150], "phi": [20, 35, 30, 10], "l": [0.7, 1.2, 0.9, 1.0]}
BAD = {"theta": [0, 50, 40], "phi": [20, 35, 30], "l": [0.7, 1.2, 0.9]}  # theta decreases


def job(**extra):
    j = {"tangents": {"polar": "makima", "radial": "pchip"}, "samples": 300,
         "time": {"law": "rest-to-rest", "duration": 4.0}, "sets": [PAPER, BAD, OPEN]}
    j.update(extra)
    return j


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def value(text, like):
    """A CSV field as the type of the Python column (empty: a missing float, NaN)."""
    if like.dtype == bool:
        return text == "true"
    if like.dtype.kind in "ui":
        return int(text)
    if like.dtype.kind == "f":
        return math.nan if text == "" else float(text)
    return text


def same(a, b):
    return (a == b) or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def gpu_or_skip():
    try:
        return gnomon.Evaluator("gpu")
    except gnomon.GpuError as e:
        if os.environ.get("CI"):
            raise
        pytest.skip(f"no GPU adapter: {e}")


def cli(tmp_path, j, *outputs):
    path = tmp_path / "job.json"
    path.write_text(json.dumps(j))
    args = [str(BIN), "eval", "--job", str(path), "--backend", "cpu"]
    for flag, name in outputs:
        args += [flag, str(tmp_path / name)]
    subprocess.run(args, check=True)
    return path


def assert_same_table(csv_path, columns):
    header, rows = read_csv(csv_path)
    assert header == list(columns), "same columns in the same order"
    for name, col in columns.items():
        want = [value(row[header.index(name)], col) for row in rows]
        assert len(want) == len(col), name
        for r, (w, g) in enumerate(zip(want, col.tolist())):
            assert same(w, g), (name, r, w, g)


@pytest.mark.skipif(not BIN.exists(), reason="the gnomon binary is not built")
def test_cpu_results_equal_the_cli_bit_for_bit(tmp_path):
    # (`gnomon eval` refuses a job with an invalid set outright; here both sets are valid.)
    valid = job(sets=[PAPER, OPEN])
    path = cli(tmp_path, valid, ("--summary", "s.csv"), ("--out", "d.csv"))
    for out in (gnomon.run(valid, backend="cpu"), gnomon.run(path, backend="cpu")):
        assert_same_table(tmp_path / "s.csv", out.summary)
        assert_same_table(tmp_path / "d.csv", out.samples)


def test_summary_only_and_the_paper_figures():
    out = gnomon.run({"sets": [PAPER]}, samples=False)
    assert out.samples is None
    s = out.summary
    # The paper example with the defaults (README, docs/guide.md): energy 16.2387 J, peak |Q2| 9.0372 N m.
    assert s["status"].tolist() == ["ok"]
    assert abs(s["energy"][0] - 16.2387) < 1e-4 and abs(s["peak_q2"][0] - 9.0372) < 1e-4
    assert abs(s["duration"][0] - 2 * math.pi) < 1e-12


def test_an_invalid_set_is_a_row_not_an_exception():
    out = gnomon.run(job(), samples=False)
    assert out.summary["status"].tolist() == ["ok", "theta-not-increasing", "ok"]
    assert "via-point 2" in out.summary["message"][1]
    assert math.isnan(out.summary["energy"][1]) and out.summary["set"].tolist() == [0, 1, 2]


def test_ragged_and_2d_inputs_give_the_same_rows():
    rng = np.random.default_rng(3)
    theta = np.cumsum(rng.uniform(0.3, 1.0, (20, 6)), axis=1)
    phi = rng.uniform(0.1, 1.2, (20, 6))
    l = rng.uniform(0.7, 1.2, (20, 6))
    ev = gnomon.Evaluator("cpu")
    a = ev.summaries(gnomon.Plan(theta, phi, l), 200)
    b = ev.summaries(gnomon.Plan(list(theta), [list(p) for p in phi], tuple(l)), 200)
    for name in a:
        nan_ok = a[name].dtype.kind == "f"
        assert np.array_equal(a[name], b[name], equal_nan=nan_ok) or name == "message", name
    # Ragged: sets of different lengths in one plan, each equal to itself alone.
    sets = [(theta[i][: 3 + i % 4], phi[i][: 3 + i % 4], l[i][: 3 + i % 4]) for i in range(8)]
    ragged = ev.summaries(gnomon.Plan(*zip(*sets)), 200)
    for i, (t, p, ll) in enumerate(sets):
        alone = ev.summaries(gnomon.Plan([t], [p], [ll]), 200)
        assert ragged["energy"][i] == alone["energy"][0]
        assert ragged["via_points"][i] == len(t)


def test_samples_have_the_shape_asked_for_and_equal_run():
    ev = gnomon.Evaluator("cpu")
    plan = gnomon.Plan([np.radians(PAPER["theta"]), np.radians(OPEN["theta"])],
                       [np.radians(PAPER["phi"]), np.radians(OPEN["phi"])],
                       [PAPER["l"], OPEN["l"]],
                       tangents={"polar": "makima", "radial": "pchip"},
                       time={"law": "rest-to-rest", "duration": 4.0})
    d = ev.samples(plan, samples=300, sets=[1, 0])
    assert d["t"].shape == (2, 300) and d["set"][0, 0] == 1
    out = gnomon.run(job())
    # Set 0 of the plan is set 0 of the job (the paper loop), set 1 the job's set 2; the
    # job's invalid set 1 has NaN rows (never zeros, which read as a motion).
    assert np.array_equal(d["q2"][1], out.samples["q2"][:300])
    assert np.array_equal(d["q2"][0], out.samples["q2"][600:])
    assert np.isnan(out.samples["q2"][300:600]).all()
    assert d["t"][0, -1] == 4.0 and d["theta"][1, 0] == np.radians(20)


def test_every_time_law_and_rule_is_reachable():
    closed = {"theta": PAPER["theta"], "phi": PAPER["phi"], "l": PAPER["l"]}
    for tangents in ["pchip", "catmull-rom", "akima", "makima"]:
        assert gnomon.run({"tangents": tangents, "sets": [closed]}, samples=False).summary["status"][0] == "ok"
    for rule in ["natural", "not-a-knot", "periodic"]:
        s = gnomon.run({"tangents": rule, "radial": "theta", "sets": [closed]}, samples=False)
        assert s.summary["status"][0] == "ok", rule
    given = dict(OPEN, polar_tangents=[0.0, 0.1, 0.1, 0.0])
    s = gnomon.run({"tangents": {"polar": "given", "radial": "pchip"}, "sets": [given]}, samples=False)
    assert s.summary["status"][0] == "ok"
    plan = gnomon.Plan([np.radians(OPEN["theta"])], [np.radians(OPEN["phi"])], [OPEN["l"]],
                       tangents={"polar": "clamped", "radial": "pchip"},
                       polar_tangents=[[0.0, 0.0]], time={"law": "rest-to-rest", "duration": 2.0})
    assert plan.status(0) is None and plan.durations[0] == 2.0


def test_input_errors_carry_kind_set_and_via_point():
    with pytest.raises(gnomon.InputError) as e:
        gnomon.run({"sets": [PAPER], "samples": 1})
    assert isinstance(e.value, ValueError) and e.value.kind == "too-few-samples"
    with pytest.raises(gnomon.InputError) as e:
        gnomon.run({"sets": [PAPER], "tangents": "nope"})
    assert e.value.kind == "unknown-rule" and "nope" in str(e.value)
    with pytest.raises(gnomon.InputError) as e:
        gnomon.run({"sets": [PAPER], "unknown": 1})
    assert e.value.kind == "bad-input-file" and "unknown" in str(e.value)
    with pytest.raises(gnomon.InputError):
        gnomon.Evaluator("tpu")
    with pytest.raises(gnomon.InputError):
        gnomon.Evaluator("cpu", arm={"l2": -1.0})
    with pytest.raises(gnomon.InputError) as e:
        gnomon.Plan([[0, 1]], [[0.1, 0.2]], [[1, 1]], time={"law": "constant-rate", "omega": -1})
    assert e.value.kind == "bad-time-law"
    with pytest.raises(gnomon.InputError):
        gnomon.Evaluator("cpu").samples(gnomon.Plan([[0, 1]], [[0.1, 0.2]], [[1, 1]]), sets=[5])
    # A bad via-point inside a batch: the set's status names it, nothing is raised.
    plan = gnomon.Plan([[0.0, 1.0], [0.0, 1.0]], [[0.1, 0.2], [0.1, 2.0]], [[1, 1], [1, 1]])
    assert plan.status(0) is None and plan.status(1) == "phi-out-of-range"
    s = gnomon.Evaluator("cpu").summaries(plan, 10)
    assert s["status"].tolist() == ["ok", "phi-out-of-range"]
    assert "set 1, via-point 1" in s["message"][1]
    assert set(gnomon.STATUS_NAMES) >= set(s["status"])


def test_no_adapter_is_a_gpu_error():
    code = ("import gnomon\n"
            "try:\n    gnomon.Evaluator('gpu')\nexcept gnomon.GpuError as e:\n"
            "    assert isinstance(e, RuntimeError); print('GpuError')\n")
    env = dict(os.environ, WGPU_BACKEND="metal")  # no Metal adapter on Linux
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "GpuError", out.stderr
    # auto falls back to the CPU and says why.
    code = "import gnomon; e = gnomon.Evaluator('auto'); print(e.is_gpu, e.describe())"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.startswith("False CPU reference"), out.stdout + out.stderr


# The stated GPU tolerances (README, docs/model.md §10), relative to the reference's value.
GPU_TOLERANCE = {"duration": 1e-6, "l_min": 2e-6, "l_max": 2e-6, "peak_jerk": 1e-4,
                 "peak_power": 5e-5, "energy": 5e-5, "peak_theta_dd": 1e-4,
                 "peak_phi_dd": 1e-4, "peak_l_dd": 1e-4, "limit_ratio": 1e-4}


def test_gpu_results_within_the_stated_tolerances():
    gpu = gpu_or_skip()
    cpu = gnomon.Evaluator("cpu")
    rng = np.random.default_rng(7)
    theta = np.cumsum(rng.uniform(0.3, 1.0, (50, 8)), axis=1)
    plan = gnomon.Plan(theta, rng.uniform(0.2, 1.0, (50, 8)), rng.uniform(0.8, 1.1, (50, 8)))
    g, c = gpu.summaries(plan, 500), cpu.summaries(plan, 500)
    assert g["status"].tolist() == c["status"].tolist()
    # Every f32 row carries its error bound (at least the widest stated tolerance, 1e-4);
    # reference rows carry none.
    assert np.isnan(c["error_bound"]).all() and (g["error_bound"] >= 1e-4).all()
    for name, col in c.items():
        if name == "error_bound":
            continue
        if col.dtype.kind == "f" and np.isnan(col).all():
            assert np.isnan(g[name]).all(), name  # limit_ratio without limits
        elif col.dtype.kind == "f":
            tol = GPU_TOLERANCE.get(name, 1e-5)
            err = np.abs(g[name] - col) / np.maximum(np.abs(col), 1e-30)
            assert np.nanmax(err) <= tol, (name, np.nanmax(err))
            assert (err <= g["error_bound"]).all(), name  # each row within its own bound
        else:
            assert np.array_equal(g[name], col), name
    d = gpu.samples(plan, 200, sets=[3])
    e = cpu.samples(plan, 200, sets=[3])
    scale = np.abs(e["q3"]).max()
    assert np.abs(d["q3"] - e["q3"]).max() <= 1e-5 * scale


def test_gpu64_equals_the_cpu_reference():
    try:
        gpu64 = gnomon.Evaluator("gpu64")
    except gnomon.GpuError as e:
        if os.environ.get("CI"):
            raise  # CI's lavapipe has f64 shaders
        pytest.skip(f"no f64 GPU adapter: {e}")
    assert "GPU (f64)" in gpu64.describe() and gpu64.is_gpu
    cpu = gnomon.Evaluator("cpu")
    rng = np.random.default_rng(11)
    theta = np.cumsum(rng.uniform(0.3, 1.0, (40, 6)), axis=1)
    plan = gnomon.Plan(theta, rng.uniform(0.05, 1.5, (40, 6)), rng.uniform(0.8, 1.1, (40, 6)))
    g, c = gpu64.summaries(plan, 700), cpu.summaries(plan, 700)
    assert g["status"].tolist() == c["status"].tolist()
    assert np.isnan(g["error_bound"]).all()  # f64 rows need no bound
    for name, col in c.items():
        if col.dtype.kind == "f" and not np.isnan(col).all():
            err = np.abs(g[name] - col) / np.maximum(np.abs(col), 1e-300)
            assert np.nanmax(err) <= 1e-12, (name, np.nanmax(err))
    d, e = gpu64.samples(plan, 300, sets=[0, 7]), cpu.samples(plan, 300, sets=[0, 7])
    for name in ("theta", "phi", "l", "x", "vz", "az", "jx", "q1", "q2", "q3"):
        scale = np.abs(e[name]).max()
        assert np.abs(d[name] - e[name]).max() <= 1e-12 * scale, name


def test_tables_load_into_pandas_and_pyarrow():
    pd = pytest.importorskip("pandas")
    pa = pytest.importorskip("pyarrow")
    out = gnomon.run(job())
    frame = pd.DataFrame(out.summary)
    assert frame.shape == (3, len(out.summary)) and frame["status"][1] == "theta-not-increasing"
    table = pa.table(out.summary)
    assert table.num_rows == 3 and table.column("energy").type == pa.float64()
    assert pd.DataFrame(out.samples).shape == (900, 26)


def random_plan(sets, seed):
    rng = np.random.default_rng(seed)
    theta = np.cumsum(rng.uniform(0.3, 1.0, (sets, 8)), axis=1)
    return gnomon.Plan(theta, rng.uniform(0.2, 1.0, (sets, 8)), rng.uniform(0.8, 1.1, (sets, 8)))


def test_the_gil_is_released_while_evaluating():
    # Sized by what it must outlast, not by a clock: a call that holds the GIL lets the main
    # thread tick 0 or 1 times however long it runs, so the work grows until the main thread
    # has ticked 10 times during one call (a few tries at most on any machine), and a GIL held
    # through the call fails every try.
    ev = gnomon.Evaluator("cpu")
    samples, ticks = 500, 0
    for _ in range(8):
        plan = random_plan(3000, 1)
        done = threading.Event()
        worker = threading.Thread(target=lambda: (ev.summaries(plan, samples), done.set()))
        ticks = 0
        worker.start()
        while not done.is_set():
            ticks += 1  # pure Python: runs only while the worker does not hold the GIL
            time.sleep(0.001)
        worker.join()
        if ticks >= 10:
            break
        samples *= 4
    assert ticks >= 10, (samples, ticks)


def test_ctrl_c_raises_keyboard_interrupt_between_chunks():
    # The signal is sent once the call has begun (no timer racing the work). What shows that
    # the call stopped between chunks, rather than running to its end and the interrupt being
    # raised after it, is the CPU time it used (not wall time, which load stretches): under a
    # quarter of what the whole call of 20 chunks costs, estimated from a call of 1/200 of it.
    ev = gnomon.Evaluator("cpu")
    plan = random_plan(80000, 2)
    small = random_plan(400, 2)
    c0 = time.process_time()
    ev.summaries(small, 5000)
    whole = (time.process_time() - c0) * 200
    started = threading.Event()

    def interrupt():
        started.wait()
        time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    # Python's own SIGINT handler, whatever this process inherited: a shell starts background
    # jobs with SIGINT ignored, and Python then installs none.
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        sender = threading.Thread(target=interrupt)
        sender.start()
        c0 = time.process_time()
        with pytest.raises(KeyboardInterrupt):
            started.set()
            ev.summaries(plan, 5000)  # 4e8 samples
        used = time.process_time() - c0
        sender.join()
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert used < whole / 4, (used, whole)


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
def test_no_memory_growth_over_repeated_calls():
    ev = gnomon.Evaluator("cpu")
    small = {"samples": 1000, "sets": [PAPER, OPEN]}
    for _ in range(100):
        gnomon.run(small)
    before = rss_bytes()
    for _ in range(1000):
        gnomon.run(small)
        ev.summaries(gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]]), 1000)
    grown = rss_bytes() - before
    assert grown < 8 << 20, f"RSS grew by {grown / 2**20:.1f} MiB over 1,000 calls"


def _first_python_block(path, after):
    """The first ```python block of `path` after the heading `after`, run; its variables."""
    text = (REPO / path).read_text()
    section = text.split(after, 1)[1]
    block = section.split("```python\n", 1)[1].split("```", 1)[0]
    scope = {}
    exec(compile(block, path, "exec"), scope)
    return scope


def test_the_readme_example_runs():
    scope = _first_python_block("README.md", "## From Python\n")
    assert scope["energy"].shape == (10_000,) and np.isfinite(scope["energy"]).all()
    assert scope["grads"].shape == (10_000, 8, 3) and np.isfinite(scope["grads"]).all()


def test_the_python_guide_example_runs():
    scope = _first_python_block("docs/python.md", "# gnomon from Python\n")
    assert scope["rows"]["t"].shape == (1, 1000)
    assert abs(scope["out"].summary["energy"][0] - 16.2387) < 1e-4


@pytest.mark.skipif(not BIN.exists(), reason="the gnomon binary is not built")
def test_a_python_sweep_equals_the_cli_sweep_and_merges_with_it(tmp_path):
    cli_out, py_out = tmp_path / "cli.csv", tmp_path / "py.csv"
    subprocess.run([str(BIN), "sweep", "--sets", "1500", "--seed", "9", "--samples", "100",
                    "--tangents", "makima", "--backend", "cpu", "--out", str(cli_out)],
                   check=True, capture_output=True)
    r = gnomon.sweep(py_out, sets=1500, seed=9, samples=100, tangents="makima", backend="cpu")
    assert r.complete and r.rows == 1500 and gnomon.sweep_done(py_out)
    assert py_out.read_bytes() == cli_out.read_bytes()
    assert (tmp_path / "py.csv.sweep.json").read_text() == (tmp_path / "cli.csv.sweep.json").read_text()
    # Shard 0/2 from Python, 1/2 from the CLI: one sweep, merged to the single run.
    gnomon.sweep(tmp_path / "a.csv", sets=1500, seed=9, samples=100, tangents="makima",
                 backend="cpu", shard=(0, 2))
    subprocess.run([str(BIN), "sweep", "--sets", "1500", "--seed", "9", "--samples", "100",
                    "--tangents", "makima", "--backend", "cpu", "--shard", "1/2",
                    "--out", str(tmp_path / "b.csv")], check=True, capture_output=True)
    assert gnomon.merge([tmp_path / "b.csv", tmp_path / "a.csv"], tmp_path / "m.csv") == 1500
    assert (tmp_path / "m.csv").read_bytes() == cli_out.read_bytes()
    with pytest.raises(gnomon.InputError) as e:
        gnomon.merge([tmp_path / "a.csv"], tmp_path / "x.csv")
    assert "shard 1/2 is missing" in str(e.value)


def test_a_missing_file_is_an_os_error():
    with pytest.raises(OSError):
        gnomon.run("/nonexistent/job.json")


LIMITED_ARM = {"limits": {"velocity": [1.5, 2.0, 1.0], "acceleration": [3, 8, 4], "force": [3, 15, 15]}}


def test_time_optimal_and_via_times_from_python():
    rng = np.random.default_rng(3)
    theta = np.cumsum(rng.uniform(0.4, 1.0, (6, 8)), axis=1)
    phi, l = rng.uniform(0.2, 0.9, (6, 8)), rng.uniform(0.7, 1.2, (6, 8))
    law = {"law": "time-optimal", "grid": 500}
    plan = gnomon.Plan(theta, phi, l, time=law, arm=LIMITED_ARM)
    s = gnomon.Evaluator("cpu", arm=LIMITED_ARM).summaries(plan, 2000)
    assert s["status"].tolist() == ["ok"] * 6
    # The optimum keeps the limits at the grid; dense samples exceed them by O(step^2) only.
    assert np.all(np.abs(s["limit_ratio"] - 1.0) < 0.01), s["limit_ratio"]
    assert set(s["binding"]) <= set(["theta_d", "phi_d", "l_d", "theta_dd", "phi_dd", "l_dd", "Q1", "Q2", "Q3"])
    p = plan.profile(2)
    assert p["duration"] == plan.durations[2] == s["duration"][2]
    # theta_d at the grid times is sqrt(x) of the profile (the evaluator against TOPP-RA).
    rows = plan.at(2, p["t"][:-1])
    assert np.allclose(rows["theta_d"], np.sqrt(p["x"][:-1]), rtol=1e-12, atol=1e-12)
    assert np.allclose(rows["theta"], p["theta"][:-1], rtol=0, atol=1e-12)
    # Via-point times: durations are the last times, theta passes the via-points on time.
    times = np.cumsum(np.c_[np.zeros(6), rng.uniform(0.5, 2.0, (6, 7))], axis=1)
    timed = gnomon.Plan(theta, phi, l, time={"law": "via-times"}, times=times)
    assert np.array_equal(timed.durations, times[:, -1])
    at = timed.at(4, times[4])
    assert np.allclose(at["theta"], theta[4], rtol=0, atol=1e-12)
    # Missing times and a plan without a theta rate limit are errors, typed.
    with pytest.raises(gnomon.InputError):
        gnomon.Plan(theta, phi, l, time={"law": "time-optimal"}, arm={"limits": {"force": [1, 2, 3]}})
    missing = gnomon.Plan(theta, phi, l, time={"law": "via-times"})
    assert missing.status(0) == "bad-times"


def test_an_infeasible_set_keeps_its_place():
    # Held at rest the pin torque is G sin(phi) ~ 10 N m at phi 60 deg, l 1.2 m: above 6 N m.
    arm = {"limits": {"velocity": [1.5, None, None], "force": [None, 6, None]}}
    theta = [np.radians([0, 60, 130]), np.radians([0, 60, 130])]
    phi = [np.radians([20, 25, 20]), np.radians([60, 60, 60])]
    l = [np.array([0.9, 1.0, 0.9]), np.array([1.2, 1.2, 1.2])]
    plan = gnomon.Plan(theta, phi, l, time={"law": "time-optimal", "grid": 300}, arm=arm)
    s = gnomon.Evaluator("cpu", arm=arm).summaries(plan, 100)
    assert s["status"].tolist() == ["ok", "infeasible"]
    assert "no timing keeps the limits" in s["message"][1]
    assert math.isnan(s["duration"][1])


# What each qemu CPU model lacks, from Intel's documentation of those CPUs (not from the check):
# Westmere (2010) has SSE4.2 and POPCNT but no AVX; Haswell (2013) has AVX2 and FMA (all of x86-64-v3).
WESTMERE_LACKS = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "lzcnt", "movbe", "xsave"}


def under_qemu(model, code):
    """`python -c code` under qemu's user-mode emulator on CPU `model`; a skip without qemu,
    except under CI (.ci/run installs qemu-user), where it is a failure."""
    try:
        return subprocess.run(["qemu-x86_64", "-cpu", model, sys.executable, "-c", code],
                              capture_output=True, text=True, timeout=300)
    except FileNotFoundError:
        if os.environ.get("CI"):
            raise
        pytest.skip("qemu-x86_64 is not installed")


@pytest.mark.skipif(os.uname().machine != "x86_64", reason="x86-64 CPU models")
def test_a_cpu_without_the_builds_extensions_gets_an_import_error_naming_them():
    expected = [e for e in gnomon.CPU_EXTENSIONS if e in WESTMERE_LACKS]
    old = under_qemu("Westmere", "import gnomon; print('imported')")
    if not expected:  # a build for the baseline runs there
        assert old.returncode == 0, old.stderr
        return
    assert old.returncode == 1, (old.returncode, old.stderr)  # not -4, SIGILL
    last = old.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: this build of gnomon uses the CPU extensions "), last
    named = last.split("extensions ", 1)[1].split(", which this CPU lacks")[0].split(", ")
    assert named == expected, last
    assert "imported" not in old.stdout
    new = under_qemu("Haswell-noTSX", "import gnomon; print(gnomon.__version__)")
    assert new.returncode == 0, new.stderr
    assert new.stdout.strip() == gnomon.__version__


# A summary's float figures, printed in full: what the two CPU paths are compared on.
PATH_PROBE = """
import gnomon, json, numpy as np
plan = gnomon.Plan([[0.0, 0.7, 1.5, 2.2, 3.0], [0.1, 0.9, 2.0]], [[0.3, 0.9, 0.5, 1.1, 0.4], [0.5, 0.2, 0.8]],
                   [[1.0, 0.8, 1.3, 0.9, 1.1], [0.9, 1.2, 1.0]])
s = gnomon.Evaluator("cpu").summaries(plan, 997)
print(gnomon.CPU_PATH)
print(json.dumps({k: np.asarray(v, dtype=float).tolist() for k, v in s.items() if np.asarray(v).dtype.kind == "f"}))
"""


@pytest.mark.skipif(os.uname().machine != "x86_64", reason="x86-64 CPU models")
def test_the_baseline_path_on_a_cpu_without_avx_gives_the_avx2_paths_figures():
    # Both CPU models emulated, so that the AVX2 path is compared whatever the host has.
    old = under_qemu("Westmere", PATH_PROBE)
    new = under_qemu("Haswell-noTSX", PATH_PROBE)
    for run in (old, new):
        assert run.returncode == 0, run.stderr
    path, figures = old.stdout.strip().splitlines()
    new_path, native = new.stdout.strip().splitlines()
    assert (path, new_path) == ("baseline", "avx2")
    figures, native = json.loads(figures), json.loads(native)
    assert figures.keys() == native.keys() and "energy" in figures
    for name, want in native.items():
        got, want = np.array(figures[name]), np.array(want)
        scale = np.nanmax(np.abs(want)) if np.isfinite(want).any() else 1.0
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * max(scale, 1e-300), err_msg=name)
    # Forcing the AVX2 path where the CPU has no AVX2 is refused at import, by name.
    forced = under_qemu("Westmere", "import os; os.environ['GNOMON_CPU'] = 'avx2'; import gnomon")
    assert forced.returncode == 1, forced.stderr
    assert "GNOMON_CPU=avx2 asks for the avx2 path, but this CPU lacks avx2, fma" in forced.stderr


INFEASIBLE_JOB = {
    "arm": {"limits": {"velocity": [1.5, None, None], "force": [None, 6, None]}},
    "time": {"law": "time-optimal", "grid": 400}, "samples": 50,
    # Set 0 is held against gravity within 6 N m, set 1 (phi 60 deg, l 1.2 m) needs 10.
    "sets": [{"theta": [0, 60, 130], "phi": [60, 60, 60], "l": [1.2, 1.2, 1.2]},
             {"theta": [0, 60, 130], "phi": [20, 25, 20], "l": [0.9, 1.0, 0.9]}],
}


def test_an_invalid_sets_samples_are_nan_never_zeros():
    out = gnomon.run(INFEASIBLE_JOB)
    assert list(out.summary["status"]) == ["infeasible", "ok"]
    bad = out.samples["set"] == 0
    assert bad.sum() == 50
    for name in ("q2", "q3", "theta", "l", "t"):
        assert np.isnan(out.samples[name][bad]).all(), name
        assert np.isfinite(out.samples[name][~bad]).all(), name
    plan = gnomon.Plan([[0.0, 1.0, 2.0], [0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2], [0.1, 2.0, 0.2]],
                       [[1.0, 0.9, 1.1]] * 2)
    assert plan.status(1) == "phi-out-of-range"
    rows = gnomon.Evaluator("cpu").samples(plan, 20)
    assert np.isnan(rows["l"][1]).all() and np.isfinite(rows["l"][0]).all()


def test_a_plan_keeps_its_arm_and_an_evaluator_of_another_arm_refuses_it():
    limits = {"velocity": [1.5, 2, 1], "acceleration": [3, 8, 4], "force": [3, 8, 15]}
    plan = gnomon.Plan([np.radians([20, 60, 130])], [np.radians([39, 51, 37])], [[1.0, 0.65, 0.9]],
                       time={"law": "time-optimal"}, arm={"limits": limits})
    s = gnomon.Evaluator("cpu").summaries(plan, 2000)
    # The plan's limits are the verdict's (they were dropped: within True, ratio NaN).
    assert 0.999 < s["limit_ratio"][0] <= 1 + 1e-9 and s["within_limits"][0]
    heavy = gnomon.Evaluator("cpu", arm={"payload": 2.0})
    with pytest.raises(gnomon.InputError, match="another"):
        heavy.summaries(plan, 100)


def test_arguments_are_checked_and_named():
    ev = gnomon.Evaluator("cpu")
    plan = gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]])
    with pytest.raises(gnomon.InputError, match="samples = -1"):
        ev.summaries(plan, -1)
    with pytest.raises(gnomon.InputError, match="angles = 'grad': one of 'rad', 'deg'"):
        gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]], angles="grad")
    with pytest.raises(gnomon.InputError, match="no via-points"):
        gnomon.Plan(np.zeros((2, 0)), np.zeros((2, 0)), np.zeros((2, 0)))
    with pytest.raises(gnomon.InputError, match=r"arm.limits.force\[0\] = nan"):
        gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]],
                    arm={"limits": {"force": [float("nan"), None, None]}})
    # NumPy scalars are numbers; a law's name alone is a law.
    p = gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]],
                    time={"law": "rest-to-rest", "duration": np.float64(4.0)})
    assert p.durations[0] == 4.0
    q = gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]], time="constant-rate")
    assert q.durations[0] == 2.0
    # A time outside the motion is refused, not extrapolated.
    assert abs(q.at(0, [0.0, 2.0])["t"][1] - 2.0) < 1e-15
    with pytest.raises(gnomon.InputError, match="outside"):
        q.at(0, [3.0])


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs a Unix rlimit")
def test_a_failed_allocation_is_memory_error_not_an_abort():
    # In a child process under a 3 GB address-space limit (so this interpreter is untouched),
    # 1e7 samples of one set need 2 GB of working rows plus 2.2 GB of columns.
    code = (
        "import resource, gnomon\n"
        "resource.setrlimit(resource.RLIMIT_AS, (3_000_000_000, 3_000_000_000))\n"
        "plan = gnomon.Plan([[0.0, 1.0, 2.0]], [[0.1, 0.3, 0.2]], [[1.0, 0.9, 1.1]])\n"
        "try:\n"
        "    gnomon.Evaluator('cpu').samples(plan, 10**7)\n"
        "except MemoryError as e:\n"
        "    print('MemoryError', e)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "MemoryError" in r.stdout, (r.stdout, r.stderr[-2000:])


def test_a_python_sweep_refuses_what_the_cli_refuses(tmp_path):
    out = tmp_path / "x.csv"
    for kwargs, needle in [
        ({"time": {"law": "via-times"}}, "via-times needs `times`"),
        ({"phi": (10, 95)}, "phi must lie inside"),
        ({"via": 1}, "at least 2 via-points"),
        ({"tangents": "periodic"}, "periodic needs closed sets"),
        ({"time": {"law": "time-optimal"}}, "velocity limit on theta"),
    ]:
        with pytest.raises(gnomon.InputError, match=needle):
            gnomon.sweep(out, sets=10, backend="cpu", **kwargs)
        assert not out.exists() and not (tmp_path / "x.csv.partial.csv").exists()


def test_a_python_sweep_refuses_its_input_as_its_output(tmp_path):
    table = tmp_path / "v.csv"
    table.write_text("set,theta,phi,l\n0,0,20,0.7\n0,50,35,1.2\n")
    with pytest.raises(gnomon.InputError, match="given as input argument and as out argument"):
        gnomon.sweep(table, input=table, backend="cpu")
    assert table.read_text().startswith("set,theta")

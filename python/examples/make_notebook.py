"""Writes python/examples/gnomon.ipynb (outputs stripped) from the cells below: edit here, then
    python python/examples/make_notebook.py [OUT.ipynb]   (needs nbformat)
python/tests/test_notebook.py checks that the notebook in git is what this writes.
"""
import pathlib
import sys

import nbformat as nbf
nb = nbf.v4.new_notebook()
md = nbf.v4.new_markdown_cell
code = nbf.v4.new_code_cell
cells = [
md("""# gnomon from a notebook

The paper's loop, a 100,000-set workspace sweep summarised with pandas, the figures with
matplotlib, the fastest timing under actuator limits and its phase plane, and an optimisation of
the via-points on exact gradients. Every number here is computed by the f64 CPU reference
(`backend="cpu"`); `"auto"` takes a hardware GPU where there is one. CI runs this notebook
(`.ci/run`, nbclient) against the installed wheel; its outputs are stripped in git."""),
code("""import numpy as np
import pandas as pd
import matplotlib
import matplotlib.pyplot as plt
import gnomon

plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3})
print(gnomon.__version__, gnomon.Evaluator("cpu").describe())"""),
md("""## The paper's loop

Eight via-points `(theta, phi, l)` in degrees and metres, a closed loop at 1 rad/s: the duration,
the energy and the pin torque Q2 along the motion."""),
code("""paper = {"angles": "deg", "samples": 1000,
         "sets": [{"theta": [20, 60, 130, 170, 225, 280, 335, 380],
                   "phi": [39, 51, 37, 38, 28, 45, 36, 39],
                   "l": [1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0]}]}
out = gnomon.run(paper)
s = pd.DataFrame(out.summary)
print(s[["duration", "path_length", "peak_q2", "energy", "l_in_reach"]].to_string(index=False))
assert abs(s["energy"][0] - 16.2387) < 1e-4

fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
t = out.samples["t"]
axes[0].plot(t, np.degrees(out.samples["phi"]), label="phi (deg)")
axes[0].plot(t, 100 * out.samples["l"], label="l (cm)")
axes[0].set_xlabel("t (s)"); axes[0].legend()
for q, unit in (("q1", "N m"), ("q2", "N m"), ("q3", "N")):
    axes[1].plot(t, out.samples[q], label=f"{q.upper()} ({unit})")
axes[1].set_xlabel("t (s)"); axes[1].legend()
fig.tight_layout()"""),
md("""## A 100,000-set sweep

Generated loops (8 via-points in the arm's reach), one summary row each, written as Parquet by
`gnomon.sweep` exactly as `gnomon sweep` would write it, then read with pandas."""),
code("""import tempfile, pathlib, time
work = pathlib.Path(tempfile.mkdtemp())
start = time.perf_counter()
result = gnomon.sweep(work / "sweep.parquet", sets=100_000, seed=1, closed=True, backend="cpu")
print(result, f"in {time.perf_counter() - start:.1f} s")
sweep = pd.read_parquet(work / "sweep.parquet")
ok = sweep[(sweep["status"] == "ok") & sweep["l_in_reach"]]
print(f"{len(ok)} of {len(sweep)} sets valid and in reach")
ok[["energy", "peak_q2", "peak_q3", "path_length", "peak_speed"]].describe()"""),
code("""fig, ax = plt.subplots(figsize=(6, 4))
h = ax.hexbin(ok["peak_q2"], ok["energy"], gridsize=60, bins="log", cmap="viridis")
fig.colorbar(h, label="sets")
best = ok.nsmallest(5, "energy")
ax.scatter(best["peak_q2"], best["energy"], color="red", s=12, label="least energy")
ax.set_xlabel("peak |Q2| (N m)"); ax.set_ylabel("energy (J)"); ax.legend()
best[["set", "energy", "peak_q2", "duration"]]"""),
md("""## The fastest timing under limits

With rate, acceleration and force limits on the arm, the time-optimal law (TOPP-RA with theta as
the path parameter, every limit kept along the whole motion) times the paper's path. The phase
plane shows theta_d against theta with the controllable sets."""),
code("""limits = {"velocity": [1.5, 2.0, 1.0], "acceleration": [3.0, 8.0, 4.0], "force": [3.0, 8.0, 15.0]}
via = {k: np.radians(paper["sets"][0][k]) if k != "l" else np.array(paper["sets"][0][k]) for k in ("theta", "phi", "l")}
fast = gnomon.Plan([via["theta"]], [via["phi"]], [via["l"]], time={"law": "time-optimal"}, arm={"limits": limits})
print(f"minimal duration {fast.durations[0]:.6f} s against {2 * np.pi:.4f} s at 1 rad/s")
summary = gnomon.Evaluator("cpu").summaries(fast, 20_000)
print("within the limits:", bool(summary["within_limits"][0]), "worst ratio", summary["limit_ratio"][0], "at", summary["binding"][0])
assert summary["limit_ratio"][0] <= 1 + 1e-9

p = fast.profile(0)
fig, ax = plt.subplots(figsize=(7, 3.5))
deg = np.degrees(p["theta"])
ax.fill_between(deg, np.sqrt(p["controllable_lo"]), np.sqrt(p["controllable_hi"]), alpha=0.25, label="controllable")
ax.plot(deg, np.sqrt(p["x"]), label="theta_d of the profile")
ax.set_xlabel("theta (deg)"); ax.set_ylabel("theta_d (rad/s)"); ax.legend()"""),
md("""## Improving a set

`gnomon.optimize` moves the interior via-points (phi within 0.15 rad, l within 0.1 m, in the
reach) to minimise the energy, by PANOC on the exact gradients; SciPy's L-BFGS-B on
`Evaluator.gradients` is the same problem by another solver."""),
code("""start = gnomon.Plan([via["theta"]], [via["phi"]], [via["l"]])
best, report = gnomon.optimize(start, "energy", free=("phi", "l"), phi_step=0.15, l_step=0.1)
print({k: report[k][0] for k in ("status", "start_objective", "objective", "evaluations")})
assert report["objective"][0] < report["start_objective"][0]
print("energy of the optimised set:", gnomon.Evaluator("cpu").summaries(best, 1000)["energy"][0])

ev = gnomon.Evaluator("cpu")
g = ev.gradients(start, 1000, ["energy"])["energy"][0]
print("d energy / d phi_i (J/rad):", np.round(g[:, 1], 3))"""),
]
nb["cells"] = cells
nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
nbf.write(nb, sys.argv[1] if len(sys.argv) > 1 else str(pathlib.Path(__file__).with_name("gnomon.ipynb")))

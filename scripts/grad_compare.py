"""gnomon's gradients against the JAX peer, side by side in one run on one machine: the same sets,
the same eight fields (energy, path length, the three RMS and the three peak torques), the same
model (pchip for R(theta) and l(phi), radial law phi, constant rate 1 rad/s, gnomon's default arm).

    python scripts/grad_compare.py --peer PATH/grad_bench.py --peer-python PY [--sets 10000]

`--peer` is the peers' gradient benchmark (the model in JAX, differentiable from the via-points;
kept outside this repository, its README says how to make its venv), run with `--peer-python`.

1. Accuracy: JAX's `jacrev` of the peer's summary and gnomon's `Evaluator.gradients` on
   `--check-sets` sets of the peer's own drawing (its `make_sets`), every entry, relative to each
   field's largest entry. Two independent programs (different code, different differentiation:
   reverse mode through XLA against gnomon's forward duals and adjoint solves).
2. Speed: the peer's `grad_bench.py --sets N` (value and jacobian, best of its reps), then
   gnomon's gradients of the same fields on N sets of the same drawing, best of three, and the
   ratio.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import gnomon

FIELDS = ["energy", "path_length", "rms_q1", "rms_q2", "rms_q3", "peak_q1", "peak_q2", "peak_q3"]

# Run in the peer's venv: its sets and JAX's jacobian of its summary, into an .npz.
PEER_CHECK = r"""
import sys, numpy as np
sys.argv = ["grad_bench.py", "--samples", "{samples}", "--n", "8", "--seed", "{seed}"]
sys.path.insert(0, "{peer_dir}")
import grad_bench as g
g.set_arm("gnomon")
th, ph, ll = g.make_sets({sets}, 8, {seed})
val, jac = g.build({samples}, 10)
np.savez("{out}", th=th, ph=ph, ll=ll, v=np.asarray(val(th, ph, ll)), g=np.asarray(jac(th, ph, ll)))
"""


def peer_sets(n, seed):
    """The peer's make_sets, for the timing run (NumPy alone: the same draws)."""
    r = np.random.default_rng(seed)
    steps = np.radians(r.uniform(20, 70, (n, 7)))
    th = np.cumsum(np.column_stack([r.uniform(0, 2 * np.pi, n), steps]), 1)
    return th, np.radians(r.uniform(10, 60, (n, 8))), r.uniform(0.65, 1.3, (n, 8))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer", required=True)
    ap.add_argument("--peer-python", default=sys.executable)
    ap.add_argument("--sets", type=int, default=10000)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--check-sets", type=int, default=20)
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args()
    peer_dir = os.path.dirname(os.path.abspath(a.peer))
    ev = gnomon.Evaluator("cpu")

    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "peer.npz")
        code = PEER_CHECK.format(samples=a.samples, seed=a.seed, peer_dir=peer_dir,
                                 sets=a.check_sets, out=out)
        subprocess.run([a.peer_python, "-c", code], check=True)
        peer = np.load(out)
    plan = gnomon.Plan(peer["th"], peer["ph"], peer["ll"])
    g, v = ev.gradients(plan, a.samples, FIELDS, values=True)
    print(f"1. accuracy on {a.check_sets} sets x {a.samples} samples (the peer's sets): gnomon "
          "against JAX jacrev, relative to each field's largest entry in the set")
    for k, name in enumerate(FIELDS):
        jg = peer["g"][:, k]                       # (sets, n, 3)
        scale = np.abs(jg).max(axis=(1, 2), keepdims=True)
        err = np.abs(g[name] - jg) / scale
        verr = np.abs(v[name] - peer["v"][:, k]) / np.abs(peer["v"][:, k])
        print(f"   {name:12s} gradient {err.max():.1e}   value {verr.max():.1e}")

    print(f"\n2. speed, {a.sets} sets x {a.samples} samples x 8 via-points, the 8 fields")
    r = subprocess.run([a.peer_python, a.peer, "--sets", str(a.sets), "--samples", str(a.samples)],
                       check=True, capture_output=True, text=True)
    print("   peer: " + r.stdout.strip().replace("\n", "\n   peer: "))
    jac_rate = float(r.stdout.split("jacobian of the 8 fields")[1].split("sets/s")[1].split("M samples/s")[0])
    th, ph, ll = peer_sets(a.sets, a.seed)
    plan = gnomon.Plan(th, ph, ll)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        ev.gradients(plan, a.samples, FIELDS, values=True)
        times.append(time.perf_counter() - t0)
    rate = a.sets * a.samples / min(times) / 1e6
    print(f"   gnomon {gnomon.__version__}: gradients of the 8 fields (values included) "
          f"{a.sets / min(times):12,.0f} sets/s  {rate:8.2f} M samples/s")
    print(f"   gnomon / JAX jacobian: {rate / jac_rate:.1f}x")
    print(json.dumps({"gnomon_m_samples_s": rate, "jax_jacobian_m_samples_s": jac_rate}))


if __name__ == "__main__":
    main()

"""Time-optimal planning side by side, in one run on one machine: gnomon's batched TOPP-RA
against the `toppra` package (PyPI; seidel solver) on the same sets, the same path, the same
constraints, the same grid and the same discretization.

    python scripts/toppra_compare.py [--sets 2000] [--toppra-sets 40] [--grid 1000]

Sets: 8 via-points, pchip, radial law phi, drawn like `gnomon sweep` draws them (theta steps
20..70 deg, phi 10..60 deg, l in the reach [0.65, 1.3] m). Limits: velocity 1.5 rad/s, 2 rad/s,
1 m/s; acceleration 3 rad/s^2, 8 rad/s^2, 4 m/s^2; force 3 N m, 15 N m, 15 N (every such set
is feasible), rest to rest.

toppra gets gnomon's own path: q, q' = dq/dtheta and q'' at gnomon's grid (the uniform grid
plus the via-points), evaluated by gnomon before the clock starts (toppra's own path
evaluation, a spline, would cost it more), and the closed-form inverse dynamics of the model
(docs/model.md §7) in NumPy. Both use the interpolation discretization (every constraint at
both ends of every interval). toppra's time is its constraint set-up and
`compute_parameterization`; gnomon's is `gnomon.Plan` (tangents, segments and profiles, on all
cores, called from Python). toppra runs on one core; the printed per-core ratio divides gnomon's figure by the
cores it used. The durations of the two are compared set by set: they differ only where the
path's second derivative jumps at a via-point (gnomon imposes the limits there on both sides,
toppra on one value); with `--tangents natural --radial theta` q'' is continuous and they agree
to the solvers' rounding.
"""

import argparse
import os
import time

import numpy as np

import gnomon
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

LIMITS = {"velocity": [1.5, 2.0, 1.0], "acceleration": [3.0, 8.0, 4.0], "force": [3.0, 15.0, 15.0]}
ARM = {"limits": LIMITS}

# The default arm (docs/model.md §7, docs/job-file.md): solid cylinders.
L2 = L3 = 0.65
M2, M3, MP, G = 1.2, 0.9, 0.0, 9.81
I1Z = 2.0 * 0.04**2 / 2
IX2 = IY2 = M2 * (3 * 0.02**2 + L2**2) / 12
IZ2 = M2 * 0.02**2 / 2
IX3 = IY3 = M3 * (3 * 0.02**2 + L3**2) / 12
IZ3 = M3 * 0.02**2 / 2


def inverse_dynamics(q, qd, qdd):
    """Q(q, q_d, q_dd) of docs/model.md §7 (one point)."""
    _, phi, l = q
    s, c = np.sin(phi), np.cos(phi)
    d3 = l - L3 / 2
    j = M2 * (L2 / 2) ** 2 + M3 * d3**2 + MP * l**2
    jl = 2 * M3 * d3 + 2 * MP * l
    ix, iy, iz = IX2 + IX3, IY2 + IY3, IZ2 + IZ3
    a = I1Z + (j + ix) * s * s + iz * c * c
    k = j + ix - iz
    g = G * (M2 * L2 / 2 + M3 * d3 + MP * l)
    td, pd, ld = qd
    q1 = a * qdd[0] + (2 * k * s * c * pd + jl * s * s * ld) * td
    q2 = (j + iy) * qdd[1] + jl * ld * pd - k * s * c * td * td - g * s
    q3 = (M3 + MP) * qdd[2] - 0.5 * jl * (s * s * td * td + pd * pd) + G * (M3 + MP) * c
    return np.array([q1, q2, q3])


class GridPath(ta.interpolator.AbstractGeometricPath):
    """gnomon's path at gnomon's grid: toppra evaluates it only there."""

    def __init__(self, grid, q, qp, qpp):
        self.grid, self.values = grid, (q, qp, qpp)

    def __call__(self, ss, order=0):
        assert np.array_equal(ss, self.grid), "toppra asked off the grid"
        return self.values[order]

    @property
    def dof(self):
        return 3

    @property
    def path_interval(self):
        return np.array([self.grid[0], self.grid[-1]])


def generate(n, seed):
    rng = np.random.default_rng(seed)
    theta = np.cumsum(np.c_[rng.uniform(0, 360, (n, 1)), rng.uniform(20, 70, (n, 7))], axis=1)
    phi = rng.uniform(10, 60, (n, 8))
    l = rng.uniform(0.65, 1.3, (n, 8))
    return np.radians(theta), np.radians(phi), l


def gnomon_rate(theta, phi, l, law, method, repeats=3):
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = gnomon.Plan(theta, phi, l, time=law, arm=ARM, **method)
        best = min(best, time.perf_counter() - t0)
    return plan, len(theta) / best


def toppra_duration(grid, q, qp, qpp):
    """toppra's minimal duration on the given grid and path, and the seconds it took."""
    t0 = time.perf_counter()
    path = GridPath(grid, q, qp, qpp)
    interp = constraint.DiscretizationType.Interpolation
    vel = constraint.JointVelocityConstraint(np.array([[-v, v] for v in LIMITS["velocity"]]))
    acc = constraint.JointAccelerationConstraint(
        np.array([[-a, a] for a in LIMITS["acceleration"]]), discretization_scheme=interp)
    tau = constraint.JointTorqueConstraint(
        inverse_dynamics, np.array([[-f, f] for f in LIMITS["force"]]), np.zeros(3),
        discretization_scheme=interp)
    inst = algo.TOPPRA([vel, acc, tau], path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = inst.compute_parameterization(0, 0)  # (sdd, sd, v)
    dt = time.perf_counter() - t0
    if sd is None:
        return float("nan"), dt
    duration = np.sum(2 * np.diff(grid) / (sd[:-1] + sd[1:]))
    return duration, dt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", type=int, default=2000)
    ap.add_argument("--toppra-sets", type=int, default=40)
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--tangents", default="pchip",
                    help="natural with --radial theta makes q'' continuous at the via-points")
    ap.add_argument("--radial", default="phi")
    a = ap.parse_args()
    law = {"law": "time-optimal", "grid": a.grid}
    method = {"tangents": a.tangents, "radial": a.radial}
    theta, phi, l = generate(a.sets, a.seed)
    plan, rate = gnomon_rate(theta, phi, l, law, method)
    ok = [plan.status(i) is None for i in range(len(plan))]
    cores = os.cpu_count()
    print(f"gnomon: {a.sets} sets ({a.tangents}, radial law {a.radial}), grid {a.grid}: "
          f"{rate:,.0f} sets/s on {cores} cores "
          f"({rate / cores:,.0f} per core); {sum(ok)} feasible")

    toppra_time, diffs = 0.0, []
    for i in range(a.toppra_sets):
        prof = plan.profile(i)
        grid = prof["theta"]
        # gnomon's path at the grid: q' and q'' are the rates and accelerations of the
        # constant rate 1 rad/s, at t = theta - theta_0 (right limits at the via-points).
        unit = gnomon.Plan(theta[i:i + 1], phi[i:i + 1], l[i:i + 1], **method)
        r = unit.at(0, grid - grid[0])
        q = np.c_[r["theta"], r["phi"], r["l"]]
        qp = np.c_[r["theta_d"], r["phi_d"], r["l_d"]]
        qpp = np.c_[r["theta_dd"], r["phi_dd"], r["l_dd"]]
        d, dt = toppra_duration(grid, q, qp, qpp)
        toppra_time += dt
        diffs.append(abs(d - prof["duration"]) / prof["duration"])
    toppra_rate = a.toppra_sets / toppra_time
    print(f"toppra {getattr(ta, '__version__', '0.6')} (seidel): {a.toppra_sets} sets, same grids: "
          f"{toppra_rate:,.1f} sets/s on 1 core")
    print(f"ratio: {rate / toppra_rate:,.0f}x (all cores), {rate / cores / toppra_rate:,.0f}x per core")
    print(f"durations: median relative difference {np.median(diffs):.1e}, max {np.max(diffs):.1e} "
          f"(toppra takes one value of q'' at each via-point)")


if __name__ == "__main__":
    main()

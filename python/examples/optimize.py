"""SciPy moves the paper loop's via-points to minimise the energy integral |Q . q_d| dt while l
stays in reach, evaluating a whole population of candidates in one gnomon call.

    python python/examples/optimize.py [--backend cpu|gpu|auto] [--generations 40]

Differential evolution (scipy.optimize.differential_evolution, vectorized=True) proposes a
population of perturbations of the interior via-points' phi and l each generation; gnomon
evaluates them all at once. Prints the calls/s and the improvement.
"""

import argparse
import time

import numpy as np
from scipy.optimize import differential_evolution

import gnomon

THETA = np.radians([20, 60, 130, 170, 225, 280, 335, 380])
PHI = np.radians([39, 51, 37, 38, 28, 45, 36, 39])
L = np.array([1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0])
INTERIOR = slice(1, 7)  # the loop closes at via-point 0 = 7, which stays fixed
REACH = (0.65, 1.30)  # [l3, l2 + l3] of the default arm (m)


def candidates(x):
    """Rows of x (population x 12: 6 phi offsets in rad, 6 l offsets in m) as via-point sets."""
    n = x.shape[0]
    phi = np.tile(PHI, (n, 1))
    l = np.tile(L, (n, 1))
    phi[:, INTERIOR] += x[:, :6]
    l[:, INTERIOR] = np.clip(l[:, INTERIOR] + x[:, 6:], *REACH)
    return np.tile(THETA, (n, 1)), phi, l


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--samples", type=int, default=1000)
    args = ap.parse_args()
    ev = gnomon.Evaluator(args.backend)
    calls, sets = 0, 0

    def energy(x_t):
        # vectorized=True: x_t is (parameters, population).
        nonlocal calls, sets
        theta, phi, l = candidates(np.atleast_2d(x_t.T))
        s = ev.summaries(gnomon.Plan(theta, phi, l), args.samples)
        calls += 1
        sets += len(theta)
        # Out of reach or not evaluable: a penalty, so the search stays in the workspace.
        bad = (s["status"] != "ok") | ~s["l_in_reach"]
        return np.where(bad, 1e6, s["energy"])

    base = energy(np.zeros((12, 1)))[0]
    bounds = [(-0.15, 0.15)] * 6 + [(-0.1, 0.1)] * 6
    t0 = time.perf_counter()
    result = differential_evolution(energy, bounds, maxiter=args.generations, popsize=16,
                                    seed=1, vectorized=True, updating="deferred", polish=False)
    dt = time.perf_counter() - t0
    print(f"backend: {ev.describe()}")
    print(f"energy of the paper loop: {base:.4f} J; best found: {result.fun:.4f} J "
          f"({100 * (1 - result.fun / base):.1f}% less)")
    print(f"{calls} calls, {sets} sets x {args.samples} samples in {dt:.2f} s: "
          f"{calls / dt:.0f} calls/s, {sets / dt:.0f} sets/s")
    theta, phi, l = candidates(result.x[None, :])
    print("best phi/deg:", np.round(np.degrees(phi[0]), 2).tolist())
    print("best l/m:   ", np.round(l[0], 3).tolist())


if __name__ == "__main__":
    main()

"""Moving via-points to lower the energy integral |Q . q_d| dt while l stays in reach: SciPy's
differential evolution (gnomon evaluates each generation's population in one call) beside the
gradient route (gnomon's exact gradients, docs/model.md §13), side by side in one run.

    python python/examples/optimize.py [--backend cpu|gpu|auto] [--generations 40] [--loop 50]

1. The paper loop, its interior phi +- 0.15 rad and l +- 0.1 m (in reach), theta fixed:
   - differential evolution (scipy.optimize.differential_evolution, vectorized=True);
   - gnomon.optimize: PANOC on the gradients, every start a set, up to 16 starts;
   - scipy.optimize.minimize(jac=True, method="L-BFGS-B") driven by Evaluator.gradients.
   Each prints the energy reached, its set evaluations (a value with its gradient is one) and
   its wall time.
2. A closed loop of --loop via-points (interior theta within a third of its gaps, phi +- 0.15
   rad, l +- 0.1 m: about 150 coordinates for 50 via-points): L-BFGS-B on the gradients, then
   differential evolution given the same wall time.
"""

import argparse
import time

import numpy as np
from scipy.optimize import differential_evolution, minimize

import gnomon

THETA = np.radians([20, 60, 130, 170, 225, 280, 335, 380])
PHI = np.radians([39, 51, 37, 38, 28, 45, 36, 39])
L = np.array([1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0])
REACH = (0.65, 1.30)  # [l3, l2 + l3] of the default arm (m)
PENALTY = 1e3  # weight of reach_excess + phi_excess (m^2, rad^2) in the gradient routes


class Problem:
    """A loop whose interior via-points move: x = [theta offsets (if any), phi offsets, l
    offsets], within boxes; the energy (plus the penalties for the gradient route) of the
    candidates, many at once."""

    def __init__(self, ev, theta, phi, l, samples, theta_moves):
        self.ev, self.samples = ev, samples
        self.theta, self.phi, self.l = theta, phi, l
        self.inner = slice(1, len(theta) - 1)  # the loop closes at via-point 0 = n-1, fixed
        k = len(theta) - 2
        self.k, self.theta_moves = k, theta_moves
        gaps = np.diff(theta)
        room = np.minimum(gaps[:-1], gaps[1:]) / 3  # theta stays increasing
        self.bounds = ([(-r, r) for r in room] if theta_moves else []) + [(-0.15, 0.15)] * k + [
            (max(-0.1, REACH[0] - x), min(0.1, REACH[1] - x)) for x in l[self.inner]]
        self.evaluations = 0

    def sets(self, x):
        """Rows of x (candidates x coordinates) as via-point arrays."""
        x = np.atleast_2d(x)
        n = len(x)
        theta, phi, l = (np.tile(a, (n, 1)) for a in (self.theta, self.phi, self.l))
        k, j = self.k, 0
        if self.theta_moves:
            theta[:, self.inner] += x[:, :k]
            j = k
        phi[:, self.inner] += x[:, j:j + k]
        l[:, self.inner] += x[:, j + k:]
        return theta, phi, l

    def energy(self, x_t):
        """Differential evolution's objective: x_t is (coordinates, population)."""
        theta, phi, l = self.sets(x_t.T)
        s = self.ev.summaries(gnomon.Plan(theta, phi, l), self.samples)
        self.evaluations += len(theta)
        bad = (s["status"] != "ok") | ~s["l_in_reach"]
        return np.where(bad, 1e6, s["energy"])

    def energy_and_gradient(self, x):
        """L-BFGS-B's objective and its gradient, from one gradients call."""
        plan = gnomon.Plan(*self.sets(x))
        g, v = self.ev.gradients(plan, self.samples, ["energy", "reach_excess", "phi_excess"], values=True)
        self.evaluations += 1
        value = v["energy"][0] + PENALTY * (v["reach_excess"][0] + v["phi_excess"][0])
        grad = g["energy"][0] + PENALTY * (g["reach_excess"][0] + g["phi_excess"][0])
        parts = ([grad[self.inner, 0]] if self.theta_moves else []) + [grad[self.inner, 1], grad[self.inner, 2]]
        return value, np.concatenate(parts)

    def plain_energy(self, x):
        theta, phi, l = self.sets(x)
        s = self.ev.summaries(gnomon.Plan(theta, phi, l), self.samples)
        return float(s["energy"][0]), bool(s["l_in_reach"][0])


def evolve(problem, generations, seed=1, seconds=None):
    """Differential evolution, stopped after `seconds` when given."""
    t0 = time.perf_counter()
    stop = None if seconds is None else (lambda *a, **k: time.perf_counter() - t0 > seconds)
    # x0: the start is in the first population, as it is the gradient routes' start.
    r = differential_evolution(problem.energy, problem.bounds, maxiter=generations, popsize=16,
                               seed=seed, vectorized=True, updating="deferred", polish=False,
                               callback=stop, x0=np.zeros(len(problem.bounds)))
    return r.fun, time.perf_counter() - t0


def lbfgsb(problem):
    t0 = time.perf_counter()
    r = minimize(problem.energy_and_gradient, np.zeros(len(problem.bounds)), jac=True,
                 method="L-BFGS-B", bounds=problem.bounds)
    return r.x, time.perf_counter() - t0


def closed_loop(n, seed=5):
    """A closed loop of n via-points over one turn, phi and l on waves with noise."""
    rng = np.random.default_rng(seed)
    theta = np.linspace(0.0, 2 * np.pi, n)
    theta[1:-1] += rng.uniform(-0.2, 0.2, n - 2) * (2 * np.pi / (n - 1))
    phi = 0.6 + 0.25 * np.sin(3 * theta) + rng.uniform(-0.05, 0.05, n)
    l = 1.0 + 0.15 * np.cos(2 * theta) + rng.uniform(-0.05, 0.05, n)
    phi[-1], l[-1] = phi[0], l[0]
    return theta, phi, l


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--loop", type=int, default=50, help="via-points of the closed loop (part 2)")
    ap.add_argument("--starts", type=int, default=15, help="gnomon.optimize's perturbed starts")
    args = ap.parse_args()
    ev = gnomon.Evaluator(args.backend)
    print(f"backend: {ev.describe()} (the gradients run on the CPU reference, f64)")

    print("\n1. The paper loop: interior phi +- 0.15 rad, l +- 0.1 m in reach, theta fixed")
    p = Problem(ev, THETA, PHI, L, args.samples, theta_moves=False)
    base, _ = p.plain_energy(np.zeros(len(p.bounds)))
    print(f"   energy of the paper loop: {base:.4f} J")
    de, dt = evolve(p, args.generations)
    print(f"   differential evolution: {de:.4f} J, {p.evaluations} evaluations, {dt:.2f} s")

    plan = gnomon.Plan(THETA[None], PHI[None], L[None])
    t0 = time.perf_counter()
    best, report = gnomon.optimize(plan, "energy", free=("phi", "l"), phi_step=0.15, l_step=0.1,
                                   penalty=PENALTY, samples=args.samples, starts=args.starts)
    dt = time.perf_counter() - t0
    s = ev.summaries(best, args.samples)
    print(f"   gnomon.optimize (PANOC, {args.starts + 1} starts): {s['energy'][0]:.4f} J, "
          f"{int(report['evaluations'][0])} evaluations, {dt:.2f} s, {report['status'][0]}")

    p = Problem(ev, THETA, PHI, L, args.samples, theta_moves=False)
    x, dt = lbfgsb(p)
    e, reach = p.plain_energy(x)
    print(f"   scipy L-BFGS-B on Evaluator.gradients: {e:.4f} J (in reach: {reach}), "
          f"{p.evaluations} evaluations, {dt:.2f} s")

    theta, phi, l = closed_loop(args.loop)
    p = Problem(ev, theta, phi, l, args.samples, theta_moves=True)
    print(f"\n2. A closed loop of {args.loop} via-points, {len(p.bounds)} coordinates "
          "(interior theta within a third of its gaps, phi +- 0.15 rad, l +- 0.1 m in reach)")
    base, _ = p.plain_energy(np.zeros(len(p.bounds)))
    print(f"   energy at the start: {base:.4f} J")
    x, seconds = lbfgsb(p)
    e, reach = p.plain_energy(x)
    print(f"   scipy L-BFGS-B on Evaluator.gradients: {e:.4f} J (in reach: {reach}), "
          f"{p.evaluations} evaluations, {seconds:.2f} s")
    q = Problem(ev, theta, phi, l, args.samples, theta_moves=True)
    de, dt = evolve(q, 10**6, seconds=seconds)
    print(f"   differential evolution in the same wall time: {de:.4f} J, {q.evaluations} "
          f"evaluations, {dt:.2f} s")


if __name__ == "__main__":
    main()

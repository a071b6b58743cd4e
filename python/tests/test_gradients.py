"""Evaluator.gradients and gnomon.optimize from Python: shapes, NaN rows for sets without
gradients, agreement with central differences of the summaries, SciPy's L-BFGS-B driven by the
gradients, and the batched optimiser on the paper loop."""

import numpy as np
import pytest

import gnomon

THETA = np.radians([20, 60, 130, 170, 225, 280, 335, 380])
PHI = np.radians([39, 51, 37, 38, 28, 45, 36, 39])
L = np.array([1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0])
OPEN = (np.radians([0, 40, 95, 150, 200]), np.radians([30, 50, 35, 42, 20]), np.array([0.9, 0.7, 1.2, 1.0, 0.8]))


def summary(ev, theta, phi, l, field, samples=311):
    return ev.summaries(gnomon.Plan(theta[None], phi[None], l[None]), samples)[field][0]


def test_gradients_have_the_documented_shapes_and_values():
    ev = gnomon.Evaluator("cpu")
    plan = gnomon.Plan(np.stack([THETA, THETA + 0.1]), np.stack([PHI, PHI]), np.stack([L, L]))
    g, v, t = ev.gradients(plan, 311, ["energy", "rms_q2"], values=True, time=True)
    assert set(g) == {"energy", "rms_q2"} and g["energy"].shape == (2, 8, 3)
    s = ev.summaries(plan, 311)
    assert np.allclose(v["energy"], s["energy"], rtol=1e-12)
    assert t["energy"].shape == (2, 1)  # d/d omega under constant rate
    # A closed loop reports its shared via-point on row 0; row n-1 is 0.
    assert np.all(g["energy"][:, 7, :] == 0)
    # Every field by default, the penalties among them.
    every = ev.gradients(plan, 311)
    assert {"energy", "peak_q1", "limit_ratio", "reach_excess", "limit_excess"} <= set(every)


def test_gradients_agree_with_central_differences_of_the_summary():
    ev = gnomon.Evaluator("cpu")
    theta, phi, l = OPEN
    g = ev.gradients(gnomon.Plan(theta[None], phi[None], l[None]), 311, ["energy", "path_length"])
    # Moving a theta moves the samples across the knots, where the energy's integrand jumps
    # under pchip (docs/model.md §13): the energy is checked along phi and l, the path length
    # (whose integrand is continuous) along all three.
    for field, coords in (("energy", (1, 2)), ("path_length", (0, 1, 2))):
        for i in range(5):
            for c in coords:
                h = 1e-6

                def at(step):
                    x = [theta.copy(), phi.copy(), l.copy()]
                    x[c][i] += step
                    return summary(ev, *x, field)

                fd = (at(h) - at(-h)) / (2 * h)
                scale = np.abs(g[field]).max()
                assert abs(g[field][0, i, c] - fd) <= 1e-5 * scale, (field, i, c, g[field][0, i, c], fd)


def test_ragged_plans_give_lists_and_invalid_sets_nan():
    ev = gnomon.Evaluator("cpu")
    theta, phi, l = OPEN
    bad = np.radians([0, 50, 40])  # theta decreases
    plan = gnomon.Plan([theta, THETA, bad], [phi, PHI, np.radians([20, 30, 40])], [l, L, np.array([1.0, 1.0, 1.0])])
    g = ev.gradients(plan, 200, ["energy"])["energy"]
    assert isinstance(g, list) and [a.shape for a in g] == [(5, 3), (8, 3), (3, 3)]
    assert np.isnan(g[2]).all() and plan.status(2) == "theta-not-increasing"
    # A time-optimal set has the duration's gradient alone: asked for more, it is NaN.
    limits = {"limits": {"velocity": [1.5, 2.0, 1.0]}}
    opt = gnomon.Plan(THETA[None], PHI[None], L[None], time={"law": "time-optimal"}, arm=limits)
    g = gnomon.Evaluator("cpu", arm=limits).gradients(opt, 200, ["duration", "energy"])
    assert np.isnan(g["duration"]).all() and np.isnan(g["energy"]).all()
    assert opt.status(0) is None
    with pytest.raises(gnomon.InputError, match="unknown gradient field"):
        ev.gradients(plan, 200, ["energie"])


def test_time_optimal_durations_have_gradients_that_match_central_differences():
    limits = {"limits": {"velocity": [1.5, 2.0, 1.0], "acceleration": [3.0, 4.0, 2.0]}}
    law = {"law": "time-optimal", "grid": 199}  # no uniform grid point on a knot

    def duration(phi):
        return gnomon.Plan(THETA[None], phi[None], L[None], time=law, arm=limits).durations[0]

    plan = gnomon.Plan(THETA[None], PHI[None], L[None], time=law, arm=limits)
    g = gnomon.Evaluator("cpu", arm=limits).gradients(plan, 200, ["duration"])["duration"][0]
    assert np.isfinite(g).all() and np.abs(g).max() > 0
    for i in (2, 4):
        h = 1e-6
        up, down = PHI.copy(), PHI.copy()
        up[i] += h
        down[i] -= h
        fd = (duration(up) - duration(down)) / (2 * h)
        assert abs(g[i, 1] - fd) <= 1e-6 * np.abs(g).max(), (i, g[i, 1], fd)
    # time=True: d/d start_rate and d/d end_rate; at rest against a one-sided difference.
    _, t = gnomon.Evaluator("cpu", arm=limits).gradients(plan, 200, ["duration"], time=True)
    assert t["duration"].shape == (1, 2)
    h = 1e-8
    moved = gnomon.Plan(THETA[None], PHI[None], L[None], time={**law, "start_rate": h}, arm=limits)
    fd = (moved.durations[0] - plan.durations[0]) / h
    assert fd < 0 and abs(t["duration"][0, 0] - fd) <= 1e-5 * abs(fd), (t["duration"], fd)


def test_scipy_lbfgsb_driven_by_the_gradients_lowers_the_energy():
    scipy_optimize = pytest.importorskip("scipy.optimize")
    ev = gnomon.Evaluator("cpu")
    interior = slice(1, 7)

    def energy(x):
        phi, l = PHI.copy(), L.copy()
        phi[interior] += x[:6]
        l[interior] += x[6:]
        plan = gnomon.Plan(THETA[None], phi[None], l[None])
        g, v = ev.gradients(plan, 1000, ["energy", "reach_excess"], values=True)
        value = v["energy"][0] + 1e3 * v["reach_excess"][0]
        grad = g["energy"][0] + 1e3 * g["reach_excess"][0]
        return value, np.concatenate([grad[interior, 1], grad[interior, 2]])

    bounds = [(-0.15, 0.15)] * 6 + [(max(-0.1, 0.65 - x), min(0.1, 1.3 - x)) for x in L[interior]]
    r = scipy_optimize.minimize(energy, np.zeros(12), jac=True, method="L-BFGS-B", bounds=bounds)
    assert r.fun < 8.05, r
    assert r.nfev < 787, r.nfev


def test_optimize_returns_a_plan_and_a_report():
    plan = gnomon.Plan(np.stack([THETA, THETA]), np.stack([PHI, PHI]), np.stack([L, L]))
    opt, report = gnomon.optimize(plan, {"energy": 1.0}, free=("phi", "l"), phi_step=0.15, l_step=0.1,
                                  starts=2, seed=3)
    assert len(opt) == 2 and list(report["status"]) == ["converged", "converged"]
    s = gnomon.Evaluator("cpu").summaries(opt, 1000)
    assert np.all(s["energy"] <= 8.05) and np.all(s["l_in_reach"])
    assert np.allclose(report["objective"], s["energy"] + 1e3 * (s["reach_excess"] + s["phi_excess"] + s["limit_excess"]), rtol=1e-9)
    with pytest.raises(gnomon.InputError, match="limits"):
        gnomon.optimize(plan, "energy", limits="hard")


def test_optimize_holds_the_coordinates_fix_names():
    plan = gnomon.Plan(THETA[None], PHI[None], L[None])
    opt, report = gnomon.optimize(plan, "energy", fix=[3, (5, "phi")], phi_step=0.15, l_step=0.1,
                                  samples=400)
    assert report["status"][0] in ("converged", "iteration-limit")
    assert report["objective"][0] < report["start_objective"][0]
    # At constant rate (1 rad/s) via-point k is passed at t = theta_k - theta_0: there the
    # motion is at the held values (theta_3, phi_3 and l_3 all held, theta_5 not).
    at = opt.at(0, [THETA[3] - THETA[0]])
    assert np.allclose([at["theta"][0], at["phi"][0], at["l"][0]], [THETA[3], PHI[3], L[3]], atol=1e-12)
    with pytest.raises(gnomon.InputError, match="psi"):
        gnomon.optimize(plan, "energy", fix=[(2, "psi")])
    with pytest.raises(gnomon.InputError, match="fix"):
        gnomon.optimize(plan, "energy", fix="x")


def test_the_optimize_example_runs():
    import pathlib
    import subprocess
    import sys
    pytest.importorskip("scipy")
    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "optimize.py"
    out = subprocess.run([sys.executable, str(example), "--generations", "3", "--loop", "12",
                          "--starts", "1", "--samples", "200"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    for line in ("differential evolution:", "gnomon.optimize (PANOC, 2 starts):",
                 "scipy L-BFGS-B on Evaluator.gradients:", "in the same wall time:"):
        assert line in out.stdout, out.stdout


def test_dense_jacobians_match_differences_of_the_samples():
    ev = gnomon.Evaluator("cpu")
    theta, phi, l = OPEN
    plan = gnomon.Plan(theta[None], phi[None], l[None])
    j = ev.jacobians(plan, 50)
    assert j["q2"].shape == (1, 50, 5, 3) and j["values"].shape == (1, 50, 9)
    h = 1e-6
    for i in range(5):
        up, down = phi.copy(), phi.copy()
        up[i] += h
        down[i] -= h
        s1 = ev.samples(gnomon.Plan(theta[None], up[None], l[None]), 50)
        s0 = ev.samples(gnomon.Plan(theta[None], down[None], l[None]), 50)
        for col in ("phi", "z", "q2"):
            fd = (s1[col][0] - s0[col][0]) / (2 * h)
            scale = max(np.abs(j[col]).max(), 1e-9)
            assert np.abs(j[col][0, :, i, 1] - fd).max() <= 1e-5 * scale, col
    with pytest.raises(gnomon.InputError):
        ev.jacobians(gnomon.Plan([np.radians([0, 50, 40])], [np.radians([20, 30, 40])], [np.ones(3)]), 50)

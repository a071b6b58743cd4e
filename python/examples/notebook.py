"""A 100,000-set workspace sweep from Python, summarised and plotted from the dicts.

    python python/examples/notebook.py [--sets 100000] [--backend auto] [--out sweep.png]

Random loops around the column (8 via-points, phi in [10, 60] deg, l in [0.7, 1.25] m) are
planned and evaluated in one call; the summaries go into pandas (if installed) and matplotlib
draws energy against peak |Q2| for the sets that stay in reach.
"""

import argparse
import time

import numpy as np

import gnomon


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=100_000)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--out", default="sweep.png")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.sets
    steps = rng.uniform(0.5, 1.0, (n, 7))
    theta = np.concatenate([np.zeros((n, 1)), np.cumsum(steps, axis=1)], axis=1)
    theta *= 2 * np.pi / theta[:, -1:]  # closed loops: one turn
    phi = rng.uniform(np.radians(10), np.radians(60), (n, 8))
    l = rng.uniform(0.7, 1.25, (n, 8))
    phi[:, -1], l[:, -1] = phi[:, 0], l[:, 0]

    ev = gnomon.Evaluator(args.backend)
    t0 = time.perf_counter()
    plan = gnomon.Plan(theta, phi, l)
    t1 = time.perf_counter()
    s = ev.summaries(plan, args.samples)
    t2 = time.perf_counter()
    print(f"backend: {ev.describe()}")
    print(f"{n} sets: planned in {t1 - t0:.2f} s, evaluated in {t2 - t1:.2f} s "
          f"({n * args.samples / (t2 - t1) / 1e6:.1f} M samples/s)")
    ok = (s["status"] == "ok") & s["l_in_reach"]
    print(f"{ok.sum()} of {n} in reach; least energy {np.nanmin(s['energy'][ok]):.3f} J "
          f"(set {int(s['set'][ok][np.nanargmin(s['energy'][ok])])})")
    try:
        import pandas as pd

        frame = pd.DataFrame(s)
        print(frame[ok][["set", "energy", "peak_q2", "peak_q3", "path_length"]].describe())
    except ImportError:
        pass
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no picture")
        return
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.scatter(s["peak_q2"][ok], s["energy"][ok], s=1, alpha=0.3)
    ax.set_xlabel("peak |Q2| (N m)")
    ax.set_ylabel("energy (J)")
    ax.set_title(f"{ok.sum()} random loops in reach")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

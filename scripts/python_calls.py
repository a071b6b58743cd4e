"""The Python package against the CLI route and against the Rust library, side by side on
this machine, one run.

    python scripts/python_calls.py [--calls 5000] [--sets 100000]

1. Calls/s for one set of 1,000 samples (the paper loop, CPU): through the Python API, and the
   route a Python user had before the package (one `gnomon eval` process per call, CSV read
   back).
2. Large batches: the summaries of the same random sets (8 via-points, pchip, radial law phi,
   constant rate, 1,000 samples) through `Evaluator.summaries` and through the Rust library
   (`gnomon bench --job`, the same job file), Rust before and after Python.
Needs the package installed (pip install ./python) and target/release/gnomon built.
"""

import argparse
import csv
import json
import os
import pathlib
import re
import subprocess
import tempfile
import time

import numpy as np

import gnomon

REPO = pathlib.Path(__file__).resolve().parents[1]
BIN = pathlib.Path(os.environ.get("GNOMON_BIN", REPO / "target" / "release" / "gnomon"))
PAPER = {
    "theta": [20, 60, 130, 170, 225, 280, 335, 380],
    "phi": [39, 51, 37, 38, 28, 45, 36, 39],
    "l": [1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0],
}


def per_second(f, n):
    f()  # warm
    t = time.perf_counter()
    for _ in range(n):
        f()
    return n / (time.perf_counter() - t)


def rust_summary_rate(job_path):
    out = subprocess.run([str(BIN), "bench", "--job", str(job_path), "--cpu-only",
                          "--no-single-thread"], check=True, capture_output=True, text=True).stdout
    m = re.search(r"cpu summary, all threads\s+([\d.]+) M/s", out)
    return float(m.group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--cli-calls", type=int, default=100)
    ap.add_argument("--sets", type=int, default=100_000)
    a = ap.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp())
    ev = gnomon.Evaluator("cpu")
    one = {"samples": 1000, "sets": [PAPER]}
    th, ph, ll = (np.radians([PAPER["theta"]]), np.radians([PAPER["phi"]]), np.array([PAPER["l"]]))
    print(f"gnomon {gnomon.__version__}, {os.cpu_count()} CPUs; one set of 1,000 samples a call")
    rates = {
        "Evaluator.summaries(Plan(...))": per_second(lambda: ev.summaries(gnomon.Plan(th, ph, ll), 1000), a.calls),
        "run(job, samples=False)": per_second(lambda: gnomon.run(one, samples=False), a.calls),
        "run(job) with samples": per_second(lambda: gnomon.run(one), a.calls // 2),
    }
    job = tmp / "one.json"
    job.write_text(json.dumps(one))

    def cli():
        out = tmp / "s.csv"
        subprocess.run([str(BIN), "eval", "--job", str(job), "--backend", "cpu", "--summary", str(out)],
                       check=True, capture_output=True)
        with open(out, newline="") as f:
            list(csv.reader(f))

    rates["CLI: gnomon eval + read CSV"] = per_second(cli, a.cli_calls)
    for name, r in rates.items():
        print(f"  {name:<34} {r:>9.0f} calls/s")
    base = rates["CLI: gnomon eval + read CSV"]
    print(f"  Python API / CLI route: {rates['Evaluator.summaries(Plan(...))'] / base:.0f}x "
          f"(run(job, samples=False): {rates['run(job, samples=False)'] / base:.0f}x)")

    rng = np.random.default_rng(5)
    n = a.sets
    theta = np.cumsum(rng.uniform(0.3, 1.2, (n, 8)), axis=1)
    phi = rng.uniform(0.1, 1.2, (n, 8))
    l = rng.uniform(0.7, 1.25, (n, 8))
    big = tmp / "big.json"
    big.write_text(json.dumps({"angles": "rad", "samples": 1000, "sets": [
        {"theta": t.tolist(), "phi": p.tolist(), "l": x.tolist()} for t, p, x in zip(theta, phi, l)]}))
    rust_before = rust_summary_rate(big)
    plan = gnomon.Plan(theta, phi, l)
    t = time.perf_counter()
    s = ev.summaries(plan, 1000)
    py = n * 1000 / (time.perf_counter() - t) / 1e6
    rust_after = rust_summary_rate(big)
    assert (s["status"] == "ok").all()
    rust = 0.5 * (rust_before + rust_after)
    print(f"{n} sets x 1,000 samples, summaries, all threads:")
    print(f"  Rust (gnomon bench --job) {rust_before:.2f} / {rust_after:.2f} M samples/s, "
          f"Python Evaluator.summaries {py:.2f} M samples/s: {100 * py / rust:.1f}% of Rust")


if __name__ == "__main__":
    main()

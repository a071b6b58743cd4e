"""gnomon's CPU reference against the Numba peer, side by side in one run on one machine:
gnomon, then the peer, then gnomon again (the machine is noisy; the better gnomon run of the two
is quoted, and both are printed).

    python scripts/numba_compare.py --peer PATH/fast_bench.py [--peer-python PY] [--sets 10000]
    python scripts/numba_compare.py            # the end-to-end rows alone

`--peer` is the peers' benchmark script (NumPy, JAX and Numba versions of gnomon's model, kept
outside this repository; its README says how to make its venv), run with `--peer-python` (the
peers' venv's python) as `fast_bench.py --sets N --only numba [--threads 1]`. gnomon is
`target/release/gnomon bench --cpu-only --json` on the same set shape (8 via-points, pchip,
radial law phi, constant rate, 1,000 samples a set). The peer's figures include its CPU stage
(tangents and coefficients); so do gnomon's end-to-end figures here: 1 / (1 / plan + 1 /
evaluation), from its `cpu plan` row. Printed: samples/s of each and the ratios, summary and
dense, one thread and all threads.

Then gnomon's commands end to end against its kernel (`--e2e-sets`, default 10,000 and
100,000): the wall time of `gnomon sweep --sets N --seed 1 --out X.csv --backend cpu` and of
`gnomon eval --job J --summary S.csv --backend cpu` (J written by `gnomon sets --sets N`, the
same sets), the median of three runs each (each into a new file: the last run's output is
removed before the clock starts), as samples/s and as a share of the kernel's rate
(`cpu summary, all threads` of `gnomon bench` at N sets, which leaves out planning; measured
before and after the commands, the faster of the two taken).
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def gnomon_rows(binary, sets):
    out = subprocess.run([binary, "bench", "--cpu-only", "--json", "--sets", str(sets)],
                         check=True, capture_output=True, text=True).stdout
    rows = {r["path"]: r["samples_per_s"] for r in json.loads(out)}
    plan = rows["cpu plan, all threads"]
    end_to_end = {k: 1.0 / (1.0 / v + 1.0 / plan) for k, v in rows.items() if not k.startswith("cpu plan")}
    sets_per_s = next(r["sets_per_s"] for r in json.loads(out) if r["path"].startswith("cpu plan"))
    return end_to_end, rows, sets_per_s


def numba_rows(python, peer, sets, threads):
    cmd = [python, peer, "--sets", str(sets), "--only", "numba"]
    if threads:
        cmd += ["--threads", str(threads)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    if "validation PASSED" not in out:
        sys.exit(f"the peer's validation did not pass:\n{out}")
    rows = {}
    for line in out.splitlines():
        m = re.match(r"\s+(Numba .+?)\s{2,}([\d,]+)\s+[\d.]+\s", line)
        if m:
            rows[m.group(1).strip()] = float(m.group(2).replace(",", ""))
    return rows


def pick(rows, *words):
    for name, v in rows.items():
        if all(w in name.lower() for w in words):
            return name, v
    sys.exit(f"no peer row with {words} in {list(rows)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--peer", help="the peers' fast_bench.py (without it, only the end-to-end rows)")
    ap.add_argument("--peer-python", default=sys.executable)
    ap.add_argument("--sets", type=int, default=10000)
    ap.add_argument("--gnomon", default=os.path.join(ROOT, "target", "release", "gnomon"))
    ap.add_argument("--e2e-sets", default="10000,100000",
                    help="set counts of the end-to-end rows (comma separated; empty: none)")
    a = ap.parse_args()

    sizes = [int(x) for x in a.e2e_sets.split(",") if x]
    if a.peer is None:
        end_to_end(a.gnomon, sizes)
        return
    g1, raw1, plan1 = gnomon_rows(a.gnomon, a.sets)
    nb_all = numba_rows(a.peer_python, a.peer, a.sets, 0)
    nb_one = numba_rows(a.peer_python, a.peer, a.sets, 1)
    g2, raw2, plan2 = gnomon_rows(a.gnomon, a.sets)
    g = {k: max(g1[k], g2[k]) for k in g1}

    print(f"{a.sets} sets x 1000 samples, 8 via-points; samples/s end to end (CPU stage included)")
    print(f"gnomon planning (CPU stage): {plan1:,.0f} and {plan2:,.0f} sets/s")
    print(f"{'':34s} {'gnomon':>12s} {'Numba':>12s} {'ratio':>7s}   (gnomon runs: first, last)")
    for label, ours, words, peer in [
        ("summary, all threads", "cpu summary, all threads", ("summary",), nb_all),
        ("summary, 1 thread", "cpu summary, 1 thread", ("summary",), nb_one),
        ("dense (reused buffers), all threads", "cpu dense, all threads", ("dense", "reuse"), nb_all),
        ("dense (reused buffers), 1 thread", "cpu dense, 1 thread", ("dense", "reuse"), nb_one),
    ]:
        name, theirs = pick(peer, *words)
        print(f"{label:34s} {g[ours] / 1e6:10.2f} M {theirs / 1e6:10.2f} M {g[ours] / theirs:6.2f}x"
              f"   ({g1[ours] / 1e6:.2f}, {g2[ours] / 1e6:.2f}; kernel alone {raw1[ours] / 1e6:.2f} M)"
              f"  [{name}]")
    if sizes:
        end_to_end(a.gnomon, sizes)


def wall(cmd, outputs=(), runs=3):
    """Median wall time of `cmd`. Each run writes new files: the last run's `outputs` are
    removed first, outside the timing (replacing a file makes the file system free the old
    one's blocks inside the command; on this project's machine, mounted with `discard`, that
    is 15-40 ms for a 40 MB table)."""
    times = []
    for _ in range(runs):
        for path in outputs:
            if os.path.exists(path):
                os.remove(path)
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times), times


def end_to_end(binary, sizes):
    print()
    print("end to end against the kernel (1000 samples a set; median of 3 runs; target >= 90%)")
    print(f"{'':44s} {'samples/s':>10s} {'of kernel':>9s}   runs (s)")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            job = os.path.join(tmp, f"job{n}.json")
            subprocess.run([binary, "sets", "--sets", str(n), "--out", job], check=True, capture_output=True)
            before = kernel_rate(binary, n)
            sweep_out, eval_out = os.path.join(tmp, "w.csv"), os.path.join(tmp, "s.csv")
            measured = []
            for label, cmd, outputs in [
                ("sweep --backend cpu, CSV",
                 [binary, "sweep", "--sets", str(n), "--seed", "1", "--out", sweep_out,
                  "--backend", "cpu", "--quiet"], (sweep_out, sweep_out + ".sweep.json")),
                ("eval --summary, CSV",
                 [binary, "eval", "--job", job, "--summary", eval_out, "--backend", "cpu"], (eval_out,)),
            ]:
                measured.append((label, *wall(cmd, outputs)))
            # The kernel measured before and after the commands; the faster of the two is the
            # reference, so that a hiccup of the machine during one kernel measurement cannot
            # flatter the ratios.
            after = kernel_rate(binary, n)
            kernel = max(before, after)
            print(f"{n:>7d} sets: kernel (cpu summary, all threads) {kernel / 1e6:8.2f} M"
                  f"   (before {before / 1e6:.2f} M, after {after / 1e6:.2f} M)")
            for label, median, times in measured:
                rate = n * 1000 / median
                runs = ", ".join(f"{t:.3f}" for t in times)
                print(f"{'':9s}{label:35s} {rate / 1e6:8.2f} M {100 * rate / kernel:8.1f}%   {runs}")


def kernel_rate(binary, n):
    """`gnomon bench`'s `cpu summary, all threads` at `n` sets, in samples/s."""
    rows = json.loads(subprocess.run(
        [binary, "bench", "--cpu-only", "--json", "--no-single-thread", "--sets", str(n)],
        check=True, capture_output=True, text=True).stdout)
    return next(r["samples_per_s"] for r in rows if r["path"] == "cpu summary, all threads")


if __name__ == "__main__":
    main()

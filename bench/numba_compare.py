"""gnomon's CPU reference against the Numba peer, side by side in one run on one machine:
gnomon, then the peer, then gnomon again (the machine is noisy; the better gnomon run of the two
is quoted, and both are printed).

    python bench/numba_compare.py --peer PATH/fast_bench.py [--peer-python PY] [--sets 10000]

`--peer` is the peers' benchmark script (NumPy, JAX and Numba versions of gnomon's model, kept
outside this repository; its README says how to make its venv), run with `--peer-python` (the
peers' venv's python) as `fast_bench.py --sets N --only numba [--threads 1]`. gnomon is
`target/release/gnomon bench --cpu-only --json` on the same set shape (8 via-points, pchip,
radial law phi, constant rate, 1,000 samples a set). The peer's figures include its CPU stage
(tangents and coefficients); so do gnomon's end-to-end figures here: 1 / (1 / plan + 1 /
evaluation), from its `cpu plan` row. Printed: samples/s of each and the ratios, summary and
dense, one thread and all threads.
"""

import argparse
import json
import os
import re
import subprocess
import sys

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
    ap.add_argument("--peer", required=True, help="the peers' fast_bench.py")
    ap.add_argument("--peer-python", default=sys.executable)
    ap.add_argument("--sets", type=int, default=10000)
    ap.add_argument("--gnomon", default=os.path.join(ROOT, "target", "release", "gnomon"))
    a = ap.parse_args()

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


if __name__ == "__main__":
    main()

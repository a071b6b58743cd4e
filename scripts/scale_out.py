"""How a 10^9-set sweep splits over N nodes (or GPUs), estimated from figures measured here.

    python scripts/scale_out.py [--sets 20000] [--shards 4] [--backend auto] [--rate SETS_PER_S]

Measures, on this machine: one shard's sweep rate (sets/s, 8 via-points, pchip, radial law
phi, constant rate, 1,000 samples), the bytes a row takes in the Parquet part (with its
via-points), and the merge rate of `gnomon merge` over `--shards` parts. Then, for a sweep of
10^9 sets over N nodes each running one shard at that rate (`--rate` overrides the measured
one, e.g. with a GPU node's figure from `gnomon bench`), prints the sweep time, the output
size and the merge time (one node, streaming). Assumes shards scale linearly (they share
nothing but the output directory) and the merge is bound by its measured rate.
"""

import argparse
import os
import pathlib
import tempfile
import time

import gnomon

TOTAL = 10**9


def clock(s):
    h, rem = divmod(int(round(s)), 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{sec:02d}s" if m else f"{sec}s")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=20_000, help="sets per measured shard")
    ap.add_argument("--shards", type=int, default=4)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--rate", type=float, default=None, help="sets/s of one node instead of the measured")
    a = ap.parse_args()
    d = pathlib.Path(tempfile.mkdtemp())
    n = a.shards
    total = a.sets * n
    parts, seconds = [], []
    for k in range(n):
        p = d / f"part-{k}.parquet"
        t = time.perf_counter()
        gnomon.sweep(p, sets=total, seed=1, samples=a.samples, backend=a.backend, shard=(k, n))
        seconds.append(time.perf_counter() - t)
        parts.append(p)
    rate = a.sets / (sum(seconds) / n)
    row_bytes = sum(os.path.getsize(p) for p in parts) / total
    t = time.perf_counter()
    gnomon.merge(parts, d / "merged.parquet")
    merge_rate = total / (time.perf_counter() - t)
    node = a.rate or rate
    print(f"measured here ({gnomon.Evaluator(a.backend).describe()}):")
    print(f"  one shard of {a.sets} sets: {rate:.0f} sets/s; Parquet row {row_bytes:.0f} bytes "
          f"(summary + via-points); merge {merge_rate:.0f} rows/s over {n} parts")
    if a.rate:
        print(f"  node rate used below: {node:.0f} sets/s (--rate)")
    size = TOTAL * row_bytes
    print(f"a sweep of 10^9 sets x {a.samples} samples: output {size / 1e9:.0f} GB, "
          f"merge {clock(TOTAL / merge_rate)} on one node")
    print(f"  {'nodes':>6} {'sweep time':>12} {'part each':>12}")
    for nodes in (1, 8, 64, 512):
        print(f"  {nodes:>6} {clock(TOTAL / (nodes * node)):>12} {size / nodes / 1e9:>10.1f} GB")


if __name__ == "__main__":
    main()

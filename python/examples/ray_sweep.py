"""A sweep as N Ray tasks, one shard each, merged at the end.

    python python/examples/ray_sweep.py --sets 1000000 --shards 16 --dir /shared/sweep \\
        [--address auto] [--backend auto]

Each task runs shard K/N through the Python API (`gnomon.sweep(..., shard=(K, N),
resume=True)`), writing its Parquet part to `--dir` (storage every node can reach). A task
whose worker dies is retried by Ray (`max_retries`), and the retry resumes from the part's
durable partial file, so it only redoes the chunk that was in flight. The driver then merges
the parts with `gnomon.merge` (the checks of `gnomon merge`: one sweep, every shard once).
"""

import argparse
import os
import pathlib
import time

import ray

import gnomon


def part_path(k, n, directory):
    return pathlib.Path(directory) / f"part-{k:05d}-of-{n:05d}.parquet"


def shard(k, n, directory, settings):
    """Shard K/N of the sweep into its part (resuming what an earlier attempt left)."""
    path = part_path(k, n, directory)
    if gnomon.sweep_done(path):
        return str(path)  # finished by an earlier attempt
    result = gnomon.sweep(path, shard=(k, n), resume=True, **settings)
    if not result.complete:
        raise RuntimeError(f"shard {k}/{n} was interrupted after {result.rows} rows")
    return str(path)


run_shard = ray.remote(max_retries=5)(shard)


def run(n_shards, directory, settings, out, task=run_shard):
    pathlib.Path(directory).mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    parts = ray.get([task.remote(k, n_shards, directory, settings) for k in range(n_shards)])
    swept = time.perf_counter() - t
    t = time.perf_counter()
    rows = gnomon.merge(parts, out)
    return rows, swept, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--shards", type=int, default=8)
    ap.add_argument("--dir", default="ray-sweep")
    ap.add_argument("--out", default=None)
    ap.add_argument("--address", default=None, help="a running cluster (e.g. auto); default: a local one")
    ap.add_argument("--backend", default="auto")
    a = ap.parse_args()
    ray.init(address=a.address)
    settings = {"sets": a.sets, "seed": a.seed, "samples": a.samples, "backend": a.backend}
    out = a.out or os.path.join(a.dir, "sweep.parquet")
    rows, swept, merged = run(a.shards, a.dir, settings, out)
    print(f"{rows} rows from {a.shards} shards: swept in {swept:.1f} s, merged in {merged:.2f} s -> {out}")


if __name__ == "__main__":
    main()

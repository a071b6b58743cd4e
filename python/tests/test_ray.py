"""The cluster path on an existing engine: a sweep as Ray tasks (python/examples/ray_sweep.py)
on a local two-worker Ray cluster on the loopback address equals the single-process sweep row
for row, and survives a worker killed mid-run (Ray retries the task; the shard resumes from
its partial file)."""

import importlib.util
import os
import pathlib
import signal
import time

import pytest

import gnomon

ray = pytest.importorskip("ray") if not os.environ.get("CI") else __import__("ray")
pq = pytest.importorskip("pyarrow.parquet")

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "ray_sweep.py"
SETTINGS = {"sets": 20_000, "seed": 7, "samples": 200, "backend": "cpu", "chunk": 500}


def load_example():
    spec = importlib.util.spec_from_file_location("ray_sweep", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, _node_ip_address="127.0.0.1", include_dashboard=False,
             log_to_driver=False, runtime_env={"env_vars": {"RAY_DEDUP_LOGS": "0"}})
    yield
    ray.shutdown()


def test_a_ray_sweep_equals_the_single_process_sweep_even_when_a_worker_dies(cluster, tmp_path):
    example = load_example()
    single = tmp_path / "single.parquet"
    assert gnomon.sweep(single, **SETTINGS).complete
    pidfile, marker = tmp_path / "victim.pid", tmp_path / "first-attempt"

    @ray.remote(max_retries=5)
    def task(k, n, directory, settings):
        # Shard 1's first attempt stops after two chunks (its partial file keeps them), then
        # waits to be killed; every other attempt is the example's own task body.
        if k == 1 and not marker.exists():
            marker.write_text("")
            r = gnomon.sweep(example.part_path(k, n, directory), shard=(k, n), resume=True,
                             _stop_after_chunks=2, **settings)
            assert not r.complete and r.rows == 1000
            # Written whole, then renamed: the killer never reads a half-written pid.
            staged = pidfile.with_suffix(".staged")
            staged.write_text(str(os.getpid()))
            os.replace(staged, pidfile)
            time.sleep(600)
        return example.shard(k, n, directory, settings)

    parts_dir = tmp_path / "parts"
    import threading

    run_over, killed = threading.Event(), threading.Event()

    def kill_victim():
        # Waits on the file, not on a clock: the verdict must not depend on the machine's
        # speed. If the run ends first, `killed` stays clear and the test fails below.
        while not pidfile.exists():
            if run_over.wait(0.05):
                return
        os.kill(int(pidfile.read_text()), signal.SIGKILL)
        killed.set()

    killer = threading.Thread(target=kill_victim)
    killer.start()
    out = tmp_path / "merged.parquet"
    try:
        rows, _, _ = example.run(4, parts_dir, SETTINGS, out, task=task)
    finally:
        run_over.set()
        killer.join()
    assert killed.is_set(), "shard 1's first attempt never reached its kill point"
    assert rows == 20_000
    assert pq.read_table(out).equals(pq.read_table(single)), "row for row the single run"
    # The retry resumed shard 1 from its partial file (it had two chunks of 500 rows).
    assert marker.exists() and pidfile.exists()
    # Every part is a finished sweep; a second run of the driver finds them done.
    assert all(gnomon.sweep_done(example.part_path(k, 4, parts_dir)) for k in range(4))

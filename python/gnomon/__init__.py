"""gnomon: bulk trajectory planning and evaluation for a rotating extensible (R-R-P) arm.

Via-points (theta, phi, l) are spherical coordinates about the pivot on top of the column; a
polar Hermite interpolant of their gnomonic projection gives the left/right motion, a second one
gives l, a time law gives q(t), and Lagrange's equations give the two torques and the axial
force. The model is docs/model.md in the repository.

    import gnomon
    out = gnomon.run(job, backend="cpu")   # job: a dict in the job-file schema, or a path
    out.summary                            # column name -> 1-D NumPy array, one entry per set
    out.samples                            # column name -> 1-D NumPy array, set-major

    ev = gnomon.Evaluator(backend="auto")
    plan = gnomon.Plan(theta, phi, l, angles="rad")   # 2-D arrays, or sequences of 1-D ones
    ev.summaries(plan, samples=1000)
    ev.samples(plan, samples=1000, sets=[0, 5])       # column -> array (len(sets), samples)

The classes and functions are those of the compiled module `gnomon._gnomon` (PyO3): each
signature is defined once, in Rust (python/src/), typed in `__init__.pyi`; this file only
checks the CPU before loading it.

Bad input raises `gnomon.InputError` (a ValueError with `kind`, `set`, `via_point`); an
invalid set inside a batch is a row with its `status`, not an exception. GPU problems raise
`gnomon.GpuError` (a RuntimeError). Evaluation releases the GIL and checks for Ctrl-C between
chunks of sets.
"""

from __future__ import annotations

from typing import Dict

import numpy as np
import numpy.typing as npt


def _refuse_an_unsupported_cpu() -> None:
    """Raise ImportError on a CPU that lacks an extension the compiled module uses.

    A build for a CPU model (RUSTFLAGS="-C target-cpu=...") on an older CPU would kill the interpreter with an
    illegal instruction as soon as code compiled for those extensions runs (at import, or at
    the first call). The module's `gnomon_cpu_missing` answers with C compiled for the x86-64
    baseline, and loading the library through ctypes (unlike importing it) runs none of the
    code compiled for the extensions, so it is asked first.
    """
    import ctypes
    import importlib.util

    spec = importlib.util.find_spec(f"{__name__}._gnomon")
    if spec is None or spec.origin is None:
        return  # the import below says what is wrong
    try:
        ask = ctypes.CDLL(spec.origin).gnomon_cpu_missing
    except (OSError, AttributeError):
        return  # not a library ctypes can open here: the import below decides
    ask.restype = ctypes.c_char_p
    lacking = ask()
    if lacking:
        raise ImportError(
            "this build of gnomon uses the CPU extensions "
            + ", ".join(lacking.decode().split())
            + ", which this CPU lacks; rebuild it for this CPU (without -C target-cpu in RUSTFLAGS"
            " or .cargo/config.toml: the default build runs on any x86-64 CPU)"
        )


_refuse_an_unsupported_cpu()

from ._gnomon import (  # noqa: E402  (after the CPU check, on purpose)
    CPU_EXTENSIONS,
    CPU_PATH,
    STATUS_NAMES,
    Evaluator,
    GpuError,
    InputError,
    Output,
    Plan,
    SweepResult,
    __version__,
    arm_mjcf,
    arm_urdf,
    merge,
    optimize,
    run,
    sweep,
    sweep_done,
)

#: What the array arguments take: a NumPy array or anything `np.asarray` reads.
ArrayLike = npt.ArrayLike
#: A table as the package returns it: column name -> 1-D array.
Columns = Dict[str, np.ndarray]

__all__ = ["run", "Output", "Plan", "Evaluator", "sweep", "sweep_done", "merge", "SweepResult", "InputError",
           "GpuError", "STATUS_NAMES", "CPU_EXTENSIONS", "CPU_PATH", "optimize", "arm_urdf", "arm_mjcf", "ArrayLike",
           "Columns"]

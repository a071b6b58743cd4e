"""Type stubs of the gnomon package: the compiled module's classes and functions (python/src/),
checked against it by `python -m mypy.stubtest gnomon` in CI; their docstrings are there."""

import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

__all__ = ["run", "Output", "Plan", "Evaluator", "sweep", "sweep_done", "merge", "SweepResult", "InputError",
           "GpuError", "STATUS_NAMES", "CPU_EXTENSIONS", "CPU_PATH", "optimize", "arm_urdf", "arm_mjcf", "ArrayLike",
           "Columns"]
__version__: str
STATUS_NAMES: Tuple[str, ...]
CPU_EXTENSIONS: Tuple[str, ...]
#: The instructions the f64 kernels run on here: "avx2" or "baseline" (GNOMON_CPU forces one).
CPU_PATH: str

ArrayLike = npt.ArrayLike
Columns = Dict[str, np.ndarray]

class InputError(ValueError):
    """Bad input; `kind` is the status name, `set` and `via_point` the indices (or None)."""
    kind: str
    set: Optional[int]
    via_point: Optional[int]

class GpuError(RuntimeError):
    """The GPU could not be set up or failed while working."""

@final
class Output:
    @property
    def summary(self) -> Columns: ...
    @property
    def samples(self) -> Optional[Columns]: ...
    def __new__(cls, summary: Columns, samples: Optional[Columns] = None) -> Self: ...

def run(
    job: Union[Mapping[str, Any], str, "os.PathLike[str]"],
    backend: str = "cpu",
    samples: bool = True,
    out: Union[str, "os.PathLike[str]", None] = None,
    start_time: float = 0.0,
) -> Output: ...

@final
class Plan:
    def __new__(
        cls,
        theta: Union[ArrayLike, Sequence[ArrayLike]],
        phi: Union[ArrayLike, Sequence[ArrayLike]],
        l: Union[ArrayLike, Sequence[ArrayLike]],
        angles: str = "rad",
        tangents: Union[str, Mapping[str, str]] = ...,  # "pchip"
        radial: str = "phi",
        time: Union[str, Mapping[str, Any], None] = None,
        times: Optional[Sequence[Optional[ArrayLike]]] = None,
        polar_tangents: Optional[Sequence[Optional[ArrayLike]]] = None,
        radial_tangents: Optional[Sequence[Optional[ArrayLike]]] = None,
        arm: Optional[Mapping[str, Any]] = None,
    ) -> Self: ...
    def __len__(self) -> int: ...
    def status(self, set: int) -> Optional[str]: ...
    @property
    def durations(self) -> np.ndarray: ...
    def at(self, set: int, t: ArrayLike, arm: Optional[Mapping[str, Any]] = None) -> Dict[str, np.ndarray]: ...
    def profile(self, set: int) -> Dict[str, Any]: ...

@final
class Evaluator:
    def __new__(cls, backend: str = "auto", arm: Optional[Mapping[str, Any]] = None) -> Self: ...
    @property
    def is_gpu(self) -> bool: ...
    def describe(self) -> str: ...
    def summaries(self, plan: Plan, samples: int = 1000) -> Columns: ...
    def samples(
        self, plan: Plan, samples: int = 1000, sets: Optional[Sequence[int]] = None
    ) -> Columns: ...
    def gradients(
        self,
        plan: Plan,
        samples: int = 1000,
        fields: Union[str, Sequence[str], None] = None,
        values: bool = False,
        time: bool = False,
    ) -> Any: ...
    def jacobians(
        self, plan: Plan, samples: int = 1000, sets: Optional[Sequence[int]] = None
    ) -> Dict[str, Any]: ...

def optimize(
    plan: Plan,
    minimize: Union[str, Mapping[str, float], Sequence[str]],
    free: Union[str, Sequence[str]] = ...,  # ("theta", "phi", "l")
    free_ends: bool = False,
    fix: Union[str, Sequence[Union[int, Tuple[int, Union[str, Sequence[str]]]]], None] = None,
    theta_step: Optional[float] = None,
    theta_range: Optional[Tuple[float, float]] = None,
    phi_step: Optional[float] = None,
    l_step: Optional[float] = None,
    phi_range: Optional[Tuple[float, float]] = None,
    l_range: Optional[Tuple[float, float]] = None,
    min_gap: float = 0.02,
    penalty: float = 1e3,
    limits: str = "penalty",
    samples: int = 1000,
    starts: int = 0,
    seed: int = 0,
    max_iter: int = 100,
    tolerance: float = 1e-4,
) -> Tuple[Plan, Dict[str, Any]]: ...

@final
class SweepResult:
    @property
    def complete(self) -> bool: ...
    @property
    def rows(self) -> int: ...
    @property
    def resumed(self) -> int: ...
    @property
    def path(self) -> str: ...
    def __new__(cls, complete: bool, rows: int, resumed: int, path: str) -> Self: ...

def sweep(
    out: Union[str, "os.PathLike[str]"],
    sets: Optional[int] = None,
    seed: int = 1,
    via: int = 8,
    theta_step: Tuple[float, float] = ...,  # (20.0, 70.0) deg
    phi: Tuple[float, float] = ...,  # (10.0, 60.0) deg
    l: Optional[Tuple[float, float]] = None,
    closed: bool = False,
    input: Optional[Union[str, "os.PathLike[str]"]] = None,
    angles: str = "deg",
    arm: Optional[Mapping[str, Any]] = None,
    tangents: Union[str, Mapping[str, str]] = ...,  # "pchip"
    radial: str = "phi",
    time: Union[str, Mapping[str, Any], None] = None,
    samples: int = 1000,
    backend: str = "auto",
    shard: Tuple[int, int] = ...,  # (0, 1)
    resume: bool = False,
    chunk: int = 16384,
    points: Optional[bool] = None,
    _stop_after_chunks: Optional[int] = None,
) -> SweepResult: ...
def merge(parts: Sequence[Union[str, "os.PathLike[str]"]], out: Union[str, "os.PathLike[str]"],
          points: bool = True) -> int: ...
def sweep_done(out: Union[str, "os.PathLike[str]"]) -> bool: ...

def arm_urdf(arm: Optional[Mapping[str, Any]] = None) -> str: ...
def arm_mjcf(arm: Optional[Mapping[str, Any]] = None) -> str: ...

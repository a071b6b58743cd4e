//! `gnomon`, the Python package: PyO3 bindings over the gnomon library. The classes and
//! functions defined here are the public API (python/gnomon/__init__.py re-exports them
//! after its CPU check; python/gnomon/__init__.pyi types them, checked against this module
//! by `mypy.stubtest` in CI). Every signature is defined once, here.
//!
//! Every evaluation runs with the GIL released, in chunks of sets; between chunks the GIL is
//! taken back to check for signals, so Ctrl-C raises `KeyboardInterrupt` within one chunk.
//! Results come out as NumPy arrays that own the Rust buffers they were filled in.
//!
//! - `args`: Python arguments read as the library's types, refusals named;
//! - `errors`: the exceptions and the map from gnomon's errors to them;
//! - `columns`: tables as dicts of arrays, chunked evaluation;
//! - `plan`, `evaluator`: the two classes; `commands`: the functions.

mod args;
mod columns;
mod commands;
mod errors;
mod evaluator;
mod plan;

use errors::{GpuError, InputError};
use gnomon::error::InputError as RsInputError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// For `gnomon/__init__.py`, which calls it through ctypes before this module is
/// initialised: the CPU extensions this build uses that the CPU lacks (`" avx avx2 fma"`), or
/// null. A build for a CPU model's extensions on an older CPU would die of an illegal instruction as soon as
/// code compiled for those extensions runs; only C runs to answer (`gnomon::cpu`), so Python
/// can raise ImportError instead.
#[no_mangle]
pub extern "C" fn gnomon_cpu_missing() -> *const std::ffi::c_char {
    gnomon::cpu::missing_raw()
}

#[pymodule]
fn _gnomon(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("GpuError", py.get_type::<GpuError>())?;
    m.add_class::<plan::PyPlan>()?;
    m.add_class::<evaluator::PyEvaluator>()?;
    m.add_class::<commands::Output>()?;
    m.add_class::<commands::SweepResult>()?;
    m.add_function(wrap_pyfunction!(commands::run, m)?)?;
    m.add_function(wrap_pyfunction!(commands::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(commands::sweep_done, m)?)?;
    m.add_function(wrap_pyfunction!(commands::merge, m)?)?;
    m.add_function(wrap_pyfunction!(commands::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(commands::arm_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(commands::arm_mjcf, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Every status a summary row can have, in the order of their numeric codes in .npz/.npy.
    let statuses: Vec<&str> = std::iter::once("ok").chain(RsInputError::KINDS).collect();
    m.add("STATUS_NAMES", PyTuple::new(py, statuses)?)?;
    // The CPU extensions beyond the x86-64 baseline this build uses (checked at import).
    let extensions: Vec<&str> = gnomon::cpu::EXTENSIONS
        .split(',')
        .filter(|e| !e.is_empty())
        .collect();
    m.add("CPU_EXTENSIONS", PyTuple::new(py, extensions)?)?;
    // The path the f64 kernels take on this CPU ("avx2" or "baseline"); a GNOMON_CPU it
    // cannot follow fails the import, as it fails the command line at start.
    let path = gnomon::cpu::Path::check()
        .map_err(|e| pyo3::exceptions::PyImportError::new_err(e.to_string()))?;
    m.add("CPU_PATH", path.name())?;
    Ok(())
}

//! The Python exceptions and the map from gnomon's errors to them: `InputError` (a
//! `ValueError`) with its kind, set and via-point; `GpuError` (a `RuntimeError`); `OSError`
//! for files; `MemoryError`; `KeyboardInterrupt`.

use gnomon::error::InputError as RsInputError;
use gnomon::io::job::Job;
use gnomon::{BackendChoice, GnomonError};
use pyo3::create_exception;
use pyo3::exceptions::{
    PyKeyboardInterrupt, PyMemoryError, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;

create_exception!(
    gnomon,
    InputError,
    PyValueError,
    "Bad input: a job, an argument, an arm or a via-point set. Attributes: `kind` (the status \
     name, as in a summary's `status` column), `set` and `via_point` (indices, or None)."
);
create_exception!(
    gnomon,
    GpuError,
    PyRuntimeError,
    "The GPU could not be set up (no adapter, refused device) or failed while working."
);

/// The Python exception for a gnomon error: `InputError` (a `ValueError`) with its kind, set
/// and via-point, `GpuError` (a `RuntimeError`), `OSError` for files, `MemoryError`,
/// `KeyboardInterrupt`.
pub fn to_py(py: Python<'_>, e: GnomonError) -> PyErr {
    let message = e.to_string();
    match &e {
        GnomonError::Input(input) => {
            let err = InputError::new_err(message);
            let value = err.value(py);
            let set = |name: &str, v: Option<usize>| value.setattr(name, v);
            let attrs = value
                .setattr("kind", input.kind())
                .and_then(|()| set("set", input.set()))
                .and_then(|()| set("via_point", input.via_point()));
            match attrs {
                Ok(()) => err,
                Err(e) => e,
            }
        }
        GnomonError::Gpu(_) => GpuError::new_err(message),
        GnomonError::Output(_) => PyOSError::new_err(message),
        GnomonError::Interrupted => PyKeyboardInterrupt::new_err(message),
        GnomonError::OutOfMemory { .. } => PyMemoryError::new_err(message),
        _ => PyRuntimeError::new_err(message),
    }
}

/// `InputError` raised from the bindings' own argument checks.
pub fn input_error(py: Python<'_>, message: String) -> PyErr {
    to_py(
        py,
        RsInputError::BadOption {
            option: "",
            message,
        }
        .into(),
    )
}

/// `e` as Python sees it, a refused option named by the Python argument `name` (not the CLI
/// flag the Rust error names).
pub fn named_error(py: Python<'_>, name: &str, e: GnomonError) -> PyErr {
    match e {
        GnomonError::Input(RsInputError::BadOption { message, .. }) => {
            input_error(py, format!("{name}: {message}"))
        }
        other => to_py(py, other),
    }
}

pub fn backend_choice(py: Python<'_>, backend: &str) -> PyResult<BackendChoice> {
    match backend {
        "cpu" => Ok(BackendChoice::Cpu),
        "gpu" => Ok(BackendChoice::Gpu),
        "gpu64" => Ok(BackendChoice::GpuF64),
        "auto" => Ok(BackendChoice::Auto),
        other => Err(input_error(
            py,
            format!("backend {other:?}: one of \"cpu\", \"gpu\", \"gpu64\", \"auto\""),
        )),
    }
}

/// A job from its JSON text (the job-file schema).
pub fn parse_job(py: Python<'_>, text: &str) -> PyResult<Job> {
    Job::parse(text).map_err(|e| {
        let inner: GnomonError = match e {
            gnomon::io::job::JobError::Invalid(g) => g,
            other => RsInputError::Job {
                path: "job".into(),
                message: other.to_string(),
            }
            .into(),
        };
        to_py(py, inner)
    })
}

//! sc-core errors as Python exceptions.
//!
//! | sc-core error | Python exception |
//! |---|---|
//! | invalid parameters, input spec or option ([`ParamError`], [`InputError`], [`SimError::Option`]) | `ValueError` with sc-core's message, which names the field |
//! | a file that cannot be read (parameter file, `csv:FILE` input) | `FileNotFoundError` / `PermissionError` / `OSError` |
//! | an invalid trace (file contents, arrays), identification option, free set or bounds ([`TraceError`], [`IdentifyError`]) | `ValueError` with sc-core's message (it names the file and line, or the option) |
//! | a trace file that cannot be read | `FileNotFoundError` / `PermissionError` / `OSError` |
//! | a run that fails numerically (non-finite state, chattering friction, step underflow) | `slidercrank.SimulationError` (a `RuntimeError`) |
//!
//! Wrong Python types are rejected with `TypeError` by the argument conversions themselves.

use std::ffi::CString;
use std::io;

use pyo3::exceptions::{
    PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError, PyUserWarning, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::PyString;
use sc_core::identify::IdentifyError;
use sc_core::{InputError, ParamError, SimError, TraceError};

pyo3::create_exception!(
    slidercrank,
    SimulationError,
    PyRuntimeError,
    "A simulation that could not be completed: a fixed RK4 step could not resolve the motion \
     (an exploding run), the state became non-finite, friction events chattered, the step \
     budget ran out, or the adaptive step size underflowed. Invalid arguments raise ValueError \
     instead."
);

/// An OS error with sc-core's message (which names the file).
fn os_error(kind: io::ErrorKind, message: String) -> PyErr {
    match kind {
        io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// Invalid parameters.
pub fn param_error(e: ParamError) -> PyErr {
    match &e {
        ParamError::Io { source, .. } => os_error(source.kind(), e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// An invalid input profile.
pub fn input_error(e: InputError) -> PyErr {
    match &e {
        InputError::Read { source, .. } => os_error(source.kind(), e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A failed simulation.
pub fn sim_error(e: SimError) -> PyErr {
    match e {
        SimError::Params(p) => param_error(p),
        SimError::Option { .. } => PyValueError::new_err(e.to_string()),
        // Numerical failures (and any kind sc-core adds later).
        _ => SimulationError::new_err(e.to_string()),
    }
}

/// An invalid or unreadable trace.
pub fn trace_error(e: TraceError) -> PyErr {
    match &e {
        TraceError::Read { source, .. } => os_error(source.kind(), e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A failed identification: invalid options, free set, bounds or data (all `ValueError`).
pub fn identify_error(e: IdentifyError) -> PyErr {
    match e {
        IdentifyError::Params(p) => param_error(p),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Emit `message` as a `UserWarning` attributed to the caller's line: the first Python frame
/// outside the `slidercrank` package (the wrappers of `_api.py`, `fleet.py`, ... are skipped),
/// so that `warnings` filters and the printed location name the user's code, as a warning
/// raised by a pure-Python function with the right `stacklevel` would.
pub fn warn_user(py: Python<'_>, message: &str) -> PyResult<()> {
    let message = CString::new(message).map_err(|e| PyValueError::new_err(e.to_string()))?;
    PyErr::warn(
        py,
        &py.get_type::<PyUserWarning>(),
        &message,
        caller_stacklevel(py)?,
    )
}

/// The `stacklevel` of `warnings.warn` that names the first frame outside the package: 1 is
/// the innermost Python frame (the one that called into the compiled core; a native call
/// adds no frame), 2 its caller, and so on.
fn caller_stacklevel(py: Python<'_>) -> PyResult<i32> {
    let in_package = |frame: &Bound<'_, PyAny>| -> PyResult<bool> {
        let globals = frame.getattr("f_globals")?;
        let name = globals.get_item("__name__").ok();
        Ok(
            match name.as_ref().and_then(|n| n.cast::<PyString>().ok()) {
                Some(n) => {
                    let n = n.to_cow()?;
                    n == "slidercrank" || n.starts_with("slidercrank.")
                }
                None => false,
            },
        )
    };
    let mut frame = match py.import("sys")?.call_method1("_getframe", (0,)) {
        Ok(f) => f,
        Err(_) => return Ok(1), // no Python frame at all (called from an embedding)
    };
    let mut level = 1;
    while in_package(&frame)? {
        let back = frame.getattr("f_back")?;
        if back.is_none() {
            break;
        }
        frame = back;
        level += 1;
    }
    Ok(level)
}

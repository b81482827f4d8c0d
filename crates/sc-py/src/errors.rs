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

use std::io;

use pyo3::exceptions::{
    PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError,
};
use pyo3::PyErr;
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

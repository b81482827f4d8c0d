//! Small lookups: the catalogue of effects (`sc effects --json`), validated parameters, and
//! a trace file as read by `sc identify` / `sc diagnose`.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use sc_core::effects::catalogue::catalogue;
use sc_core::{ReadOptions, Trace};

use crate::convert::{params_from_py, to_py_json, trace_to_dict};
use crate::errors::trace_error;

/// The catalogue of effects, as `sc effects --json` prints it.
#[pyfunction]
pub fn effects(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py_json(py, &catalogue())
}

/// Validate parameters (None, a dict, a JSON string or a file path) and return them as a dict
/// with every key (the CLI's messages on error).
#[pyfunction]
#[pyo3(signature = (params = None))]
pub fn check_params<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = params_from_py(params)?;
    to_py_json(py, &p)
}

/// Read a trace CSV as `sc identify` does: a dict of numpy arrays (absent channels omitted)
/// and `notes` (what the reader did, e.g. unwrapped angles). `time_scale` is the seconds per
/// unit of the file's `t` (1e-3 for milliseconds; sc-core's `ReadOptions::time_scale`, which
/// checks it).
#[pyfunction]
#[pyo3(signature = (path, counts_per_rev = None, time_scale = 1.0))]
pub fn read_trace(
    py: Python<'_>,
    path: PathBuf,
    counts_per_rev: Option<f64>,
    time_scale: f64,
) -> PyResult<Bound<'_, PyAny>> {
    if let Some(n) = counts_per_rev {
        if !(n.is_finite() && n > 0.0) {
            return Err(PyValueError::new_err(format!(
                "invalid option `counts_per_rev` = {n}: must be a positive, finite number of \
                 encoder counts per revolution"
            )));
        }
    }
    let read = ReadOptions {
        counts_per_rev,
        time_scale,
        ..ReadOptions::default()
    };
    let (trace, notes): (Trace, Vec<String>) = py
        .detach(|| Trace::read_csv_file(&path, &read))
        .map_err(trace_error)?;
    let d = trace_to_dict(py, &trace)?;
    d.set_item("notes", PyList::new(py, notes)?)?;
    Ok(d.into_any())
}

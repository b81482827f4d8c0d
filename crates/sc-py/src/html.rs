//! `report_html`: the page of `sc diagnose --html` / `sc identify --html` from a result the
//! wheel returned (sc-report's [`render`](sc_report::html::render)), with the figures the
//! result's JSON allows (the curves stay in Rust, so the figures of the records against the
//! model are the CLI's).

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use serde_json::{Map, Number, Value};

use crate::convert::type_name;

/// Deepest nesting accepted (a report is a few levels deep).
const MAX_DEPTH: usize = 64;

/// The page of a diagnosis report or an identification result (see `_slidercrank.pyi`).
#[pyfunction]
pub fn report_html(py: Python<'_>, report: &Bound<'_, PyAny>) -> PyResult<String> {
    let value = if let Ok(s) = report.cast::<PyString>() {
        let text = s.to_cow()?;
        serde_json::from_str(&text)
            .map_err(|e| PyValueError::new_err(format!("report: not valid JSON: {e}")))?
    } else {
        report_json(report, "report", 0)?
    };
    py.detach(move || sc_report::html::render(&value, &[]))
        .map_err(PyValueError::new_err)
}

/// A report object as JSON, leniently: mappings (or objects with `to_dict()`), lists, tuples,
/// numpy arrays (`tolist()`), numbers (non-finite ones as null, as the CLI writes them),
/// strings, bools, None.
fn report_json(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Value> {
    if depth > MAX_DEPTH {
        return Err(PyValueError::new_err(format!(
            "report: nesting deeper than {MAX_DEPTH} levels at `{path}`"
        )));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.cast::<PyInt>().is_ok() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::Number(i.into()));
        }
    }
    if obj.cast::<PyInt>().is_ok() || obj.cast::<PyFloat>().is_ok() {
        return Ok(float(obj.extract::<f64>()?));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(map) = obj.cast::<PyMapping>() {
        let mut out = Map::new();
        for item in map.items()?.iter() {
            let (key, value): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let key = key.str()?.to_cow()?.into_owned();
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            out.insert(key, report_json(&value, &sub, depth + 1)?);
        }
        return Ok(Value::Object(out));
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let mut out = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            out.push(report_json(&item?, &format!("{path}[{i}]"), depth + 1)?);
        }
        return Ok(Value::Array(out));
    }
    // numpy arrays and scalars, and result objects that are not mappings.
    for method in ["tolist", "to_dict"] {
        if obj.hasattr(method)? {
            let plain = obj.call_method0(method)?;
            if !plain.is(obj) {
                return report_json(&plain, path, depth + 1);
            }
        }
    }
    if obj.hasattr("__float__")? {
        return Ok(float(obj.extract::<f64>()?));
    }
    Err(PyTypeError::new_err(format!(
        "report: `{path}` is a {}; expected the dict (or JSON text) that diagnose, \
         diagnose_axis or identify return",
        type_name(obj)
    )))
}

fn float(v: f64) -> Value {
    Number::from_f64(v).map_or(Value::Null, Value::Number)
}

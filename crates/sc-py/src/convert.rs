//! Conversions between Python objects and sc-core types. No physics here.

use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use sc_core::{ParamError, Params, Trace};
use serde::Serialize;
use serde_json::{Map, Number, Value};

use crate::errors::param_error;

/// Deepest nesting accepted in a parameter object (the real schema has 3 levels); a
/// self-referencing dict stops here instead of overflowing the stack.
const MAX_DEPTH: usize = 32;

/// The `params` argument: `None` (the paper's values), a mapping with the JSON keys, a JSON
/// string, or an `os.PathLike` naming a JSON file (as `sc simulate --params FILE`).
pub fn params_from_py(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Params> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Params::paper());
    };
    if let Ok(s) = obj.cast::<PyString>() {
        let text = s.to_cow()?;
        return match json_or_path(&text) {
            JsonOrPath::Json(json) => Params::from_json_str(json).map_err(param_error),
            JsonOrPath::Path(path) => Params::from_json_file(&path).map_err(param_error),
        };
    }
    if let Ok(map) = obj.cast::<PyMapping>() {
        let value = mapping_to_json(map, "", 0)?;
        return Params::from_json_value(value).map_err(param_error);
    }
    if obj.hasattr("__fspath__")? {
        let path: PathBuf = obj.extract()?;
        return Params::from_json_file(&path).map_err(param_error);
    }
    Err(PyTypeError::new_err(format!(
        "params must be None, a dict, a JSON string or a path, not {}",
        type_name(obj)
    )))
}

/// What a `str` params argument is.
pub enum JsonOrPath<'a> {
    /// JSON text (it starts with `{` or `[`, after whitespace and a byte-order mark).
    Json(&'a str),
    /// A path to a JSON file.
    Path(PathBuf),
}

/// A `str` params argument is JSON text when it starts with `{` or `[` (after whitespace and a
/// UTF-8 byte-order mark), else the path of a JSON file: a missing file is then a
/// FileNotFoundError naming it, not a JSON syntax error.
pub fn json_or_path(text: &str) -> JsonOrPath<'_> {
    let start = text.trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
    if start.starts_with(['{', '[']) || start.is_empty() {
        JsonOrPath::Json(text)
    } else {
        JsonOrPath::Path(PathBuf::from(text))
    }
}

/// A mapping argument (`what` names it in the TypeError) as a JSON value.
pub fn mapping_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Value> {
    match obj.cast::<PyMapping>() {
        Ok(map) => mapping_to_json(map, what, 0),
        Err(_) => Err(PyTypeError::new_err(format!(
            "{what} must be a dict, not {}",
            type_name(obj)
        ))),
    }
}

/// The Python type name of `obj`, for messages.
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// The (key, value) pairs of a mapping whose keys must be strings; `context` describes the
/// mapping for the TypeError (the offending key's type is appended).
pub fn string_items<'py>(
    map: &Bound<'py, PyMapping>,
    context: impl Fn() -> String,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let mut out = Vec::new();
    for item in map.items()?.iter() {
        let (key, value): (Bound<'py, PyAny>, Bound<'py, PyAny>) = item.extract()?;
        let key = match key.cast::<PyString>() {
            Ok(k) => k.to_cow()?.into_owned(),
            Err(_) => {
                return Err(PyTypeError::new_err(format!(
                    "{}, not {}",
                    context(),
                    type_name(&key)
                )))
            }
        };
        out.push((key, value));
    }
    Ok(out)
}

fn mapping_to_json(map: &Bound<'_, PyMapping>, path: &str, depth: usize) -> PyResult<Value> {
    let mut out = Map::new();
    for (key, value) in string_items(map, || {
        format!(
            "params: keys must be strings (in `{}`)",
            if path.is_empty() { "params" } else { path }
        )
    })? {
        let sub = join(path, &key);
        let v = to_json(&value, &sub, depth + 1)?;
        out.insert(key, v);
    }
    Ok(Value::Object(out))
}

/// A Python value as JSON. `path` is the dotted JSON path, for messages.
fn to_json(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Value> {
    if depth > MAX_DEPTH {
        return Err(PyValueError::new_err(format!(
            "params: nesting deeper than {MAX_DEPTH} levels at `{path}`"
        )));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.cast::<PyInt>().is_ok() {
        return int_to_json(obj, path);
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return float_to_json(f.value(), path);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(m) = obj.cast::<PyMapping>() {
        return mapping_to_json(m, path, depth);
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let mut out = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            out.push(to_json(&item?, &format!("{path}[{i}]"), depth + 1)?);
        }
        return Ok(Value::Array(out));
    }
    // Number-like objects that are not int/float subclasses (numpy.int64, numpy.float32, ...).
    if obj.hasattr("__index__")? {
        return int_to_json(obj, path);
    }
    if obj.hasattr("__float__")? {
        return float_to_json(obj.extract::<f64>()?, path);
    }
    Err(PyTypeError::new_err(format!(
        "params: `{path}` is a {}; expected a number, string, bool, None, dict or list",
        type_name(obj)
    )))
}

fn int_to_json(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if let Ok(i) = obj.extract::<i64>() {
        return Ok(Value::Number(i.into()));
    }
    if let Ok(u) = obj.extract::<u64>() {
        return Ok(Value::Number(u.into()));
    }
    // Beyond 64 bits: as a float, like JSON text would be read.
    float_to_json(obj.extract::<f64>()?, path)
}

fn float_to_json(v: f64, path: &str) -> PyResult<Value> {
    match Number::from_f64(v) {
        Some(n) => Ok(Value::Number(n)),
        // JSON has no nan/inf; say so with sc-core's wording for a non-finite parameter.
        None => Err(param_error(ParamError::Invalid {
            field: path.to_string(),
            value: v,
            reason: "must be a finite number".into(),
        })),
    }
}

/// A serialisable sc-core value as plain Python objects (dict, list, float, int, str), through
/// its JSON form (Python's json module keeps the key order and reads floats exactly).
pub fn to_py_json<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A trace as a dict of float64 arrays, with the names and in the order of the trace CSV
/// (t, theta, omega, alpha, iq, x_b, v_b); absent optional channels are left out.
pub fn trace_to_dict<'py>(py: Python<'py>, trace: &Trace) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, column) in trace.columns() {
        dict.set_item(name, PyArray1::from_slice(py, column))?;
    }
    Ok(dict)
}

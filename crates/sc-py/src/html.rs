//! `report_html`: the page of `sc diagnose --html` / `sc identify --html` from a result the
//! wheel returned (sc-report's [`render`](sc_report::html::render)). A result made in this
//! process carries a [`Figures`] (its `_figures`), the curves of its run that the JSON does not
//! hold, and its page gets every figure of the CLI's through the same
//! [`render_with_curves`](sc_report::html::render_with_curves); a result read back from JSON
//! gets the figures its JSON allows.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use sc_core::axis::diagnose::AxisCurves;
use sc_core::diagnose::Curves;
use sc_core::identify::job::Intersample;
use sc_core::{Params, Trace};
use sc_report::html::PageCurves;
use sc_report::plots::identify::crank_curves;
use serde_json::{Map, Number, Value};

use crate::convert::type_name;

/// Deepest nesting accepted (a report is a few levels deep).
const MAX_DEPTH: usize = 64;

/// The curves behind the figures of a result's page, kept from the run that made it (the
/// JSON carries none). Opaque and immutable; not pickled (a result travels as its JSON).
#[pyclass(frozen, module = "slidercrank._slidercrank")]
pub struct Figures {
    held: Held,
}

enum Held {
    /// What `sc_core::diagnose::diagnose` returned beside the report.
    Diagnosis(Curves),
    /// What `sc_core::axis::diagnose::diagnose_axis` returned beside the report.
    AxisDiagnosis(AxisCurves),
    /// An identification's estimate and the traces as fitted (read and differentiated), to
    /// re-simulate when the page is drawn: the CLI's `crank_curves`.
    Identification {
        params: Params,
        traces: Vec<(String, Trace)>,
        reading: Intersample,
    },
}

impl Figures {
    pub(crate) fn diagnosis(curves: Curves) -> Figures {
        Figures {
            held: Held::Diagnosis(curves),
        }
    }

    pub(crate) fn axis_diagnosis(curves: AxisCurves) -> Figures {
        Figures {
            held: Held::AxisDiagnosis(curves),
        }
    }

    pub(crate) fn identification(
        params: Params,
        traces: Vec<(String, Trace)>,
        reading: Intersample,
    ) -> Figures {
        Figures {
            held: Held::Identification {
                params,
                traces,
                reading,
            },
        }
    }

    /// The page of `report` with these figures (runs without the GIL: the identification's
    /// figure re-simulates).
    fn page(&self, report: &Value) -> Result<String, String> {
        match &self.held {
            Held::Diagnosis(c) => {
                sc_report::html::render_with_curves(report, PageCurves::Diagnosis(c))
            }
            Held::AxisDiagnosis(c) => {
                sc_report::html::render_with_curves(report, PageCurves::AxisDiagnosis(c))
            }
            Held::Identification {
                params,
                traces,
                reading,
            } => {
                let named: Vec<(&str, &Trace)> =
                    traces.iter().map(|(n, t)| (n.as_str(), t)).collect();
                let curves = crank_curves(params, &named, *reading);
                sc_report::html::render_with_curves(report, PageCurves::Identification(&curves))
            }
        }
    }
}

#[pymethods]
impl Figures {
    fn __repr__(&self) -> &'static str {
        match self.held {
            Held::Diagnosis(_) => "<Figures of a diagnosis>",
            Held::AxisDiagnosis(_) => "<Figures of an axis diagnosis>",
            Held::Identification { .. } => "<Figures of an identification>",
        }
    }
}

/// The page of a diagnosis report or an identification result (see `_slidercrank.pyi`).
#[pyfunction]
#[pyo3(signature = (report, figures = None))]
pub fn report_html(
    py: Python<'_>,
    report: &Bound<'_, PyAny>,
    figures: Option<Bound<'_, Figures>>,
) -> PyResult<String> {
    let value = if let Ok(s) = report.cast::<PyString>() {
        let text = s.to_cow()?;
        serde_json::from_str(&text)
            .map_err(|e| PyValueError::new_err(format!("report: not valid JSON: {e}")))?
    } else {
        report_json(report, "report", 0)?
    };
    let figures: Option<&Figures> = figures.as_ref().map(|f| f.get());
    py.detach(move || match figures {
        Some(f) => f.page(&value),
        None => sc_report::html::render(&value, &[]),
    })
    .map_err(PyValueError::new_err)
}

/// A report object as JSON, leniently: mappings (or objects with `to_dict()`), lists, tuples,
/// numpy arrays (`tolist()`), numbers (non-finite ones as null, as the CLI writes them),
/// strings, bools, None.
pub(crate) fn report_json(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Value> {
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

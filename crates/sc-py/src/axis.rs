//! `diagnose_axis`: the computation of `sc diagnose --mechanism axis`
//! (crates/sc-cli/src/diagnose_axis.rs) with the same defaults, returning the report as a dict
//! and the curves of its figures ([`Figures`]).

use std::path::PathBuf;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyMapping, PyString, PyTuple};
use sc_core::axis::diagnose::{diagnose_axis as run, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::AxisParams;
use sc_core::preprocess::IdimOptions;
use sc_core::trace::{AxisTrace, ReadOptions};

use crate::convert::{mapping_json, string_items, to_py_json, type_name};
use crate::errors::{param_error, trace_error};
use crate::html::Figures;
use crate::identify::{channel, names_option};

/// A record as given: a file, or arrays already read.
enum Source {
    File(PathBuf),
    Memory(String, AxisTrace),
}

/// A record from a dict of arrays: `t`, `q`, the drive `u` (or `force`, `torque`), optional
/// `q_ref`; every other key is kept as a named column (for `known_force`).
fn record_from_mapping(map: &Bound<'_, PyMapping>, name: &str) -> PyResult<AxisTrace> {
    let mut tr = AxisTrace::default();
    let (mut t, mut q, mut u) = (None, None, None);
    for (key, value) in string_items(map, || format!("{name}: keys must be strings"))? {
        if value.is_none() {
            continue;
        }
        let v = channel(&value, name, &key)?;
        match key.as_str() {
            "t" => t = Some(v),
            "q" => q = Some(v),
            "u" | "force" | "torque" => {
                if u.is_some() {
                    return Err(PyValueError::new_err(format!(
                        "{name}: give the drive once, as `u`, `force` or `torque`"
                    )));
                }
                u = Some(v)
            }
            "q_ref" => tr.q_ref = Some(v),
            _ => tr.others.push((key, v)),
        }
    }
    let missing: Vec<&str> = [("t", t.is_none()), ("q", q.is_none()), ("u", u.is_none())]
        .iter()
        .filter(|(_, m)| *m)
        .map(|(k, _)| *k)
        .collect();
    if !missing.is_empty() {
        return Err(PyValueError::new_err(format!(
            "{name}: missing {} (an axis record has t, q and the drive u, or force/torque)",
            missing.join(", ")
        )));
    }
    (tr.t, tr.q, tr.u) = (
        t.unwrap_or_default(),
        q.unwrap_or_default(),
        u.unwrap_or_default(),
    );
    tr.validate(name, 10).map_err(trace_error)?;
    Ok(tr)
}

fn sources(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Source>> {
    let one = |item: &Bound<'_, PyAny>, name: String| -> PyResult<Source> {
        if item.cast::<PyString>().is_ok() || item.hasattr("__fspath__")? {
            return Ok(Source::File(item.extract()?));
        }
        if let Ok(map) = item.cast::<PyMapping>() {
            return Ok(Source::Memory(
                name.clone(),
                record_from_mapping(map, &name)?,
            ));
        }
        Err(PyTypeError::new_err(format!(
            "{name} must be a path (str or os.PathLike) or a dict of arrays (t, q, u), not {}",
            type_name(item)
        )))
    };
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let items: Vec<Bound<'_, PyAny>> = obj.try_iter()?.collect::<PyResult<_>>()?;
        if items.is_empty() {
            return Err(PyValueError::new_err(format!("{what} is empty")));
        }
        return items
            .iter()
            .enumerate()
            .map(|(i, item)| one(item, format!("{what}[{i}]")))
            .collect();
    }
    Ok(vec![one(obj, what.into())?])
}

/// Read every record; the readers' notes, each with its record's name, go to `notes` (the
/// CLI's `read_all`).
fn read(sources: Vec<Source>, notes: &mut Vec<String>) -> PyResult<Vec<(String, AxisTrace)>> {
    sources
        .into_iter()
        .map(|s| match s {
            Source::File(path) => {
                let name = path.display().to_string();
                let (tr, more) = AxisTrace::read_csv_file(&path, &ReadOptions::default())
                    .map_err(trace_error)?;
                notes.extend(more.into_iter().map(|n| format!("{name}: {n}")));
                Ok((name, tr))
            }
            Source::Memory(name, tr) => Ok((name, tr)),
        })
        .collect()
}

fn as_records(read: &[(String, AxisTrace)]) -> Vec<AxisRecord<'_>> {
    read.iter().map(|(n, tr)| AxisRecord::of(n, tr)).collect()
}

/// The `reference` argument: an axis params dict, a JSON string or a path.
fn reference_from_py(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<AxisParams>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let p = if let Ok(s) = obj.cast::<PyString>() {
        match crate::convert::json_or_path(&s.to_cow()?) {
            crate::convert::JsonOrPath::Json(json) => AxisParams::from_json_str(json),
            crate::convert::JsonOrPath::Path(path) => AxisParams::from_json_file(&path),
        }
    } else if obj.cast::<PyMapping>().is_ok() {
        AxisParams::from_json_value(mapping_json(obj, "reference")?)
    } else if obj.hasattr("__fspath__")? {
        AxisParams::from_json_file(&obj.extract::<PathBuf>()?)
    } else {
        return Err(PyTypeError::new_err(format!(
            "reference must be None, a dict, a JSON string or a path, not {}",
            type_name(obj)
        )));
    };
    p.map(Some).map_err(param_error)
}

/// Diagnose axis records (see `_slidercrank.pyi` for the documentation).
#[pyfunction]
#[pyo3(signature = (
    records,
    validate = None,
    reference = None,
    known_force = None,
    holdout = 0.3,
    effects = None,
    max_effects = 5,
    cutoff = None,
    decimate = None,
    held_force = false,
))]
#[allow(clippy::too_many_arguments)]
pub fn diagnose_axis<'py>(
    py: Python<'py>,
    records: &Bound<'py, PyAny>,
    validate: Option<&Bound<'py, PyAny>>,
    reference: Option<&Bound<'py, PyAny>>,
    known_force: Option<String>,
    holdout: f64,
    effects: Option<&Bound<'py, PyAny>>,
    max_effects: usize,
    cutoff: Option<f64>,
    decimate: Option<usize>,
    held_force: bool,
) -> PyResult<(Bound<'py, PyAny>, Figures)> {
    if max_effects == 0 {
        return Err(PyValueError::new_err("max_effects must be at least 1"));
    }
    let effects = names_option(effects, "effects", "effect identifiers")?
        .filter(|v| !(v.len() == 1 && v[0] == "all"));
    let opts = AxisDiagnoseOptions {
        idim: IdimOptions {
            cutoff_hz: cutoff,
            decimate,
            held_force,
            ..IdimOptions::default()
        },
        holdout,
        effects,
        known_force,
        max_effects,
        reference: reference_from_py(reference)?,
        ..AxisDiagnoseOptions::default()
    };
    let est = sources(records, "records")?;
    let val = match validate.filter(|v| !v.is_none()) {
        Some(v) => sources(v, "validate")?,
        None => Vec::new(),
    };
    let report = crate::interrupt::detach(py, move || -> PyResult<_> {
        let mut notes = Vec::new();
        let est = read(est, &mut notes)?;
        let val = read(val, &mut notes)?;
        let (e, v) = (as_records(&est), as_records(&val));
        let (mut report, curves) = run(&e, (!v.is_empty()).then_some(v.as_slice()), &opts)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        notes.append(&mut report.notes);
        report.notes = notes;
        Ok((report, curves))
    })?;
    let (report, curves) = report;
    Ok((to_py_json(py, &report)?, Figures::axis_diagnosis(curves)))
}

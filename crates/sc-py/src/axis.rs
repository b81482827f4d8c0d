//! `diagnose_axis`: the computation of `sc diagnose --mechanism axis`
//! (crates/sc-cli/src/diagnose_axis.rs) with the same defaults, returning the report as a dict
//! and the curves of its figures ([`Figures`]); and the readers of axis records and axis params
//! that [`crate::closed_loop`] shares.

use std::path::PathBuf;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyMapping, PyString, PyTuple};
use sc_core::axis::diagnose::{
    diagnose_axis as run, AxisDiagnoseError, AxisDiagnoseOptions, AxisRecord,
};
use sc_core::axis::AxisParams;
use sc_core::preprocess::IdimOptions;
use sc_core::trace::{AxisTrace, ReadOptions};

use crate::convert::{mapping_json, string_items, to_py_json, type_name};
use crate::errors::{param_error, trace_error, SimulationError};
use crate::html::Figures;
use crate::identify::{channel, names_option};

/// A record as given: a file, or arrays already read.
pub(crate) enum Source {
    File(PathBuf),
    Memory(String, AxisTrace),
}

/// A record from a dict of arrays: `t`, `q`, the drive `u` (or `force`, `torque`), optional
/// `q_ref`; every other key is kept as a named column (for `known_force`), except `stats` (a
/// `simulate_closed_loop` result's integrator statistics), which is skipped.
fn record_from_mapping(map: &Bound<'_, PyMapping>, name: &str) -> PyResult<AxisTrace> {
    let mut tr = AxisTrace::default();
    let (mut t, mut q, mut u) = (None, None, None);
    for (key, value) in string_items(map, || format!("{name}: keys must be strings"))? {
        if value.is_none() || key == "stats" {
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

/// The records argument `what`: one record (a path or a dict of arrays) or a list of them.
pub(crate) fn sources(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Source>> {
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
pub(crate) fn read(
    sources: Vec<Source>,
    notes: &mut Vec<String>,
) -> PyResult<Vec<(String, AxisTrace)>> {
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

pub(crate) fn as_records(read: &[(String, AxisTrace)]) -> Vec<AxisRecord<'_>> {
    read.iter().map(|(n, tr)| AxisRecord::of(n, tr)).collect()
}

/// An axis params argument named `what` (`reference`, `params`): None, a dict, a JSON string or
/// a path (as `params=` of the slider-crank functions).
pub(crate) fn axis_params_from_py(
    obj: Option<&Bound<'_, PyAny>>,
    what: &str,
) -> PyResult<Option<AxisParams>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let p = if let Ok(s) = obj.cast::<PyString>() {
        match crate::convert::json_or_path(&s.to_cow()?) {
            crate::convert::JsonOrPath::Json(json) => AxisParams::from_json_str(json),
            crate::convert::JsonOrPath::Path(path) => AxisParams::from_json_file(&path),
        }
    } else if obj.cast::<PyMapping>().is_ok() {
        AxisParams::from_json_value(mapping_json(obj, what)?)
    } else if obj.hasattr("__fspath__")? {
        AxisParams::from_json_file(&obj.extract::<PathBuf>()?)
    } else {
        return Err(PyTypeError::new_err(format!(
            "{what} must be None, an axis params dict, a JSON string or a path, not {}",
            type_name(obj)
        )));
    };
    p.map(Some).map_err(|e| {
        let err = param_error(e);
        // Name the argument in a ValueError (an OSError names its file already).
        if err.is_instance_of::<PyValueError>(obj.py()) {
            PyValueError::new_err(format!("{what}: {}", err.value(obj.py())))
        } else {
            err
        }
    })
}

/// `max_effects` of the diagnoses (the slider-crank's and the axis's): at least 1, as a
/// count (a negative number is a ValueError naming it, not an OverflowError).
pub(crate) fn max_effects_option(max_effects: i64) -> PyResult<usize> {
    usize::try_from(max_effects)
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| {
            PyValueError::new_err(format!("max_effects must be at least 1, got {max_effects}"))
        })
}

/// The `decimate` option: None or a non-negative integer (TypeError for a non-integer,
/// ValueError for a negative or too large one; sc-core refuses 0 with its message).
pub(crate) fn decimate_option(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    crate::identify::uint_option(obj, "decimate")?
        .map(|v| {
            usize::try_from(v).map_err(|_| {
                PyValueError::new_err(format!("invalid option `decimate`: {v} is too large"))
            })
        })
        .transpose()
}

/// A failed axis diagnosis or identification: a closed-loop simulation that failed is a
/// `SimulationError`, anything else (options, data) a `ValueError`.
pub(crate) fn axis_error(e: AxisDiagnoseError) -> PyErr {
    match e {
        AxisDiagnoseError::Simulation { .. } => SimulationError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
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
    *,
    params = None,
    added_drive = None,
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
    max_effects: i64,
    cutoff: Option<f64>,
    decimate: Option<&Bound<'py, PyAny>>,
    held_force: bool,
    params: Option<&Bound<'py, PyAny>>,
    added_drive: Option<String>,
) -> PyResult<(Bound<'py, PyAny>, Figures)> {
    let max_effects = max_effects_option(max_effects)?;
    let decimate = decimate_option(decimate)?;
    let effects = names_option(effects, "effects", "effect identifiers")?
        .filter(|v| !(v.len() == 1 && v[0] == "all"));
    let reference = axis_params_from_py(reference, "reference")?;
    let params = axis_params_from_py(params, "params")?;
    // The records' controller: params's, else the reference's (as the CLI).
    let controller = params
        .as_ref()
        .and_then(|p| p.controller)
        .or_else(|| reference.as_ref().and_then(|r| r.controller));
    if added_drive.is_some() && controller.is_none() {
        return Err(PyValueError::new_err(
            "added_drive is for the closed-loop validation: give params or reference with a \
             \"controller\" (e.g. data/emps/emps_closed_loop.json)",
        ));
    }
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
        reference,
        controller,
        added_drive,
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
        let (mut report, curves) =
            run(&e, (!v.is_empty()).then_some(v.as_slice()), &opts).map_err(axis_error)?;
        notes.append(&mut report.notes);
        report.notes = notes;
        Ok((report, curves))
    })?;
    let (report, curves) = report;
    Ok((to_py_json(py, &report)?, Figures::axis_diagnosis(curves)))
}

//! The axis in closed loop: `simulate_closed_loop` (the computation of `sc simulate` with an
//! axis params file that has a `"controller"`, crates/sc-cli/src/simulate.rs) and
//! `identify_axis` (`sc identify --mechanism axis`, crates/sc-cli/src/identify.rs), with the
//! CLI's defaults and messages.

use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sc_core::axis::closed_loop_id::AxisMethod;
use sc_core::axis::identify::{effect_names, identify_axis_with, AxisIdentifyOptions};
use sc_core::axis::{simulate_closed_loop as run_closed_loop, AxisModel, ClosedLoopOptions};
use sc_core::preprocess::IdimOptions;
use sc_core::Method;

use crate::axis::{as_records, axis_error, axis_params_from_py, decimate_option, read, sources};
use crate::convert::to_py_json;
use crate::errors::{param_error, sim_error};
use crate::identify::{channel, names_option, uint_option};

/// A number option that must be finite (`q0`, `qd0`).
fn finite(value: f64, option: &str) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PyValueError::new_err(format!(
            "invalid simulation option `{option}` = {value}: must be finite"
        )))
    }
}

/// Simulate an axis in closed loop (see `_slidercrank.pyi` for the documentation).
#[pyfunction]
#[pyo3(signature = (
    params,
    q_ref,
    t = None,
    *,
    dt = 1e-3,
    q0 = 0.0,
    qd0 = 0.0,
    added_drive = None,
    sensor_noise = 0.0,
    seed = None,
    steps_per_sample = None,
),
text_signature = "(params, q_ref, t=None, *, dt=0.001, q0=0.0, qd0=0.0, added_drive=None, \
    sensor_noise=0.0, seed=0, steps_per_sample=1)"
)]
#[allow(clippy::too_many_arguments)]
pub fn simulate_closed_loop<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    q_ref: &Bound<'py, PyAny>,
    t: Option<&Bound<'py, PyAny>>,
    dt: f64,
    q0: f64,
    qd0: f64,
    added_drive: Option<&Bound<'py, PyAny>>,
    sensor_noise: f64,
    seed: Option<&Bound<'py, PyAny>>,
    steps_per_sample: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    const WHAT: &str = "simulate_closed_loop";
    let params = axis_params_from_py(Some(params), "params")?.ok_or_else(|| {
        PyTypeError::new_err(
            "params must be an axis params dict, a JSON string or a path with a \
             \"controller\", not None",
        )
    })?;
    let ctrl = params.controller.ok_or_else(|| {
        PyValueError::new_err(
            "params has no \"controller\": a closed loop needs the axis's position controller \
             (an axis params object with a \"controller\" member: kind, kp, kv, ...; e.g. \
             data/emps/emps_closed_loop.json)",
        )
    })?;
    let q_ref = channel(q_ref, WHAT, "q_ref")?;
    let t = match t.filter(|t| !t.is_none()) {
        Some(t) => channel(t, WHAT, "t")?,
        None => {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(PyValueError::new_err(format!(
                    "invalid simulation option `dt` = {dt}: must be a finite sample period > 0 s"
                )));
            }
            (0..q_ref.len()).map(|k| k as f64 * dt).collect()
        }
    };
    let added = added_drive
        .filter(|a| !a.is_none())
        .map(|a| channel(a, WHAT, "added_drive"))
        .transpose()?;
    let steps = uint_option(steps_per_sample, "steps_per_sample")?.unwrap_or(1);
    let steps_per_sample = u32::try_from(steps)
        .ok()
        .filter(|s| *s >= 1)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "invalid simulation option `steps_per_sample` = {steps}: must be 1 to {}",
                u32::MAX
            ))
        })?;
    let opts_seed = uint_option(seed, "seed")?.unwrap_or(0);
    let (q0, qd0) = (finite(q0, "q0")?, finite(qd0, "qd0")?);
    let model = AxisModel::new(&params).map_err(param_error)?;
    let run = crate::interrupt::detach(py, move || {
        let opts = ClosedLoopOptions {
            q0,
            qd0,
            method: Method::Rk4 { steps_per_sample },
            added_drive: added.as_deref(),
            sensor_noise,
            seed: opts_seed,
        };
        run_closed_loop(&model, &ctrl, &t, &q_ref, &opts)
            .map(|run| (run, q_ref))
            .map_err(sim_error)
    })?;
    let (run, q_ref) = run;
    let out = PyDict::new(py);
    for (name, column) in [
        ("t", &run.t),
        ("q", &run.q_read),
        ("q_true", &run.q),
        ("qd", &run.qd),
        ("u", &run.u),
        ("q_ref", &q_ref),
    ] {
        out.set_item(name, PyArray1::from_slice(py, column))?;
    }
    out.set_item("stats", to_py_json(py, &run.stats)?)?;
    Ok(out)
}

/// Identify an axis by IDIM-LS, IDIM-IV or DIDIM (see `_slidercrank.pyi` for the
/// documentation).
#[pyfunction]
#[pyo3(signature = (
    records,
    effects = None,
    *,
    method = "idim-ls".to_string(),
    params = None,
    added_drive = None,
    cutoff = None,
    decimate = None,
    held_force = false,
),
text_signature = "(records, effects=None, *, method='idim-ls', params=None, added_drive=None, \
    cutoff=None, decimate=None, held_force=False)"
)]
#[allow(clippy::too_many_arguments)]
pub fn identify_axis<'py>(
    py: Python<'py>,
    records: &Bound<'py, PyAny>,
    effects: Option<&Bound<'py, PyAny>>,
    method: String,
    params: Option<&Bound<'py, PyAny>>,
    added_drive: Option<String>,
    cutoff: Option<f64>,
    decimate: Option<&Bound<'py, PyAny>>,
    held_force: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let decimate = decimate_option(decimate)?;
    let method = AxisMethod::parse(&method).ok_or_else(|| {
        PyValueError::new_err(format!(
            "invalid option `method` = {method:?}: an axis is identified by \"idim-ls\", \
             \"idim-iv\" or \"didim\""
        ))
    })?;
    let effects = effect_names(names_option(effects, "effects", "effect identifiers")?.as_deref());
    let controller = axis_params_from_py(params, "params")?.and_then(|p| p.controller);
    if method != AxisMethod::IdimLs && controller.is_none() {
        return Err(PyValueError::new_err(format!(
            "method={:?} simulates the closed loop: give params with the records' controller \
             (an axis params dict or file with a \"controller\" member, e.g. \
             data/emps/emps_closed_loop.json)",
            method.name()
        )));
    }
    if added_drive.is_some() && controller.is_none() {
        return Err(PyValueError::new_err(
            "added_drive needs a closed loop: give params with a controller",
        ));
    }
    let options = AxisIdentifyOptions {
        idim: IdimOptions {
            cutoff_hz: cutoff,
            decimate,
            held_force,
            ..IdimOptions::default()
        },
        method,
        controller,
        added_drive,
        ..AxisIdentifyOptions::default()
    };
    let given = sources(records, "records")?;
    let result = crate::interrupt::detach(py, move || -> PyResult<_> {
        // The readers' notes first, then the identification's, as `sc identify` writes them.
        let mut notes = Vec::new();
        let read = read(given, &mut notes)?;
        let recs = as_records(&read);
        let mut result = identify_axis_with(&recs, &effects, &options).map_err(axis_error)?;
        notes.append(&mut result.notes);
        result.notes = notes;
        Ok(result)
    })?;
    to_py_json(py, &result)
}

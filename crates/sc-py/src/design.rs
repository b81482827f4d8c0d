//! `design_input`: the computation of `sc design-input` (crates/sc-cli/src/design_input.rs)
//! with the same defaults, returning the designed input as numpy arrays, the summary JSON as a
//! dict and the rivals' predictions under it.

use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sc_core::experiment::from_report::{AxisOverrides, Overrides};
use sc_core::experiment::{design_for_axis_report, design_for_report, DesignOptions};

use crate::convert::{params_from_py, to_py_json, type_name};
use crate::html::report_json;
use crate::identify::{names_option, uint_option, usize_option};

/// Design the next experiment (see `_slidercrank.pyi` for the documentation).
#[pyfunction]
#[pyo3(signature = (
    report,
    params = None,
    rivals = None,
    finding = None,
    max_current = None,
    max_speed = None,
    duration = None,
    dt = None,
    omega_measured = None,
    seed = None,
    population = None,
    generations = None,
    max_force = None,
    stroke = None,
),
text_signature = "(report, params=None, rivals=None, finding=None, max_current=None, \
    max_speed=None, duration=None, dt=None, omega_measured=None, seed=0, population=24, \
    generations=20, max_force=None, stroke=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn design_input<'py>(
    py: Python<'py>,
    report: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
    rivals: Option<&Bound<'py, PyAny>>,
    finding: Option<&Bound<'py, PyAny>>,
    max_current: Option<f64>,
    max_speed: Option<f64>,
    duration: Option<f64>,
    dt: Option<f64>,
    omega_measured: Option<bool>,
    seed: Option<&Bound<'py, PyAny>>,
    population: Option<&Bound<'py, PyAny>>,
    generations: Option<&Bound<'py, PyAny>>,
    max_force: Option<f64>,
    stroke: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let value = if let Ok(s) = report.cast::<PyString>() {
        serde_json::from_str(&s.to_cow()?)
            .map_err(|e| PyValueError::new_err(format!("report: not valid JSON: {e}")))?
    } else if report.hasattr("keys")? {
        report_json(report, "report", 0)?
    } else {
        return Err(PyTypeError::new_err(format!(
            "report must be a diagnosis report (a dict) or its JSON text, not {}",
            type_name(report)
        )));
    };
    for (name, v) in [
        ("max_current", max_current),
        ("max_speed", max_speed),
        ("duration", duration),
        ("dt", dt),
        ("max_force", max_force),
        ("stroke", stroke),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return Err(PyValueError::new_err(format!(
                    "{name} must be a positive number, got {v}"
                )));
            }
        }
    }
    let known = match params.filter(|p| !p.is_none()) {
        Some(p) => Some(params_from_py(Some(p))?),
        None => None,
    };
    let defaults = DesignOptions::default();
    let opts = DesignOptions {
        seed: uint_option(seed, "seed")?.unwrap_or(0),
        population: usize_option(population, "population")?.unwrap_or(defaults.population),
        generations: usize_option(generations, "generations")?.unwrap_or(defaults.generations),
        ..defaults
    };
    let overrides = Overrides {
        finding: usize_option(finding, "finding")?,
        rivals: names_option(rivals, "rivals", "effect identifiers")?,
        params: known,
        max_current_a: max_current,
        max_speed_rad_s: max_speed,
        duration_s: duration,
        dt_s: dt,
        omega_measured,
    };
    if value.get("mechanism").and_then(|m| m.as_str()) == Some("axis") {
        let limits = AxisOverrides {
            max_force_n: max_force,
            stroke_m: stroke,
        };
        let summary = crate::interrupt::detach(py, move || {
            design_for_axis_report(&value, &overrides, &limits, &opts)
                .map_err(|e| PyValueError::new_err(e.to_string()))
        })?;
        let out = PyDict::new(py);
        out.set_item("t", PyArray1::from_slice(py, &summary.design.t_s))?;
        out.set_item("u", PyArray1::from_slice(py, &summary.design.u_n))?;
        out.set_item("summary", to_py_json(py, &summary)?)?;
        return Ok(out);
    }
    let summary = crate::interrupt::detach(py, move || {
        design_for_report(&value, &overrides, &opts)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    })?;
    let out = PyDict::new(py);
    out.set_item("t", PyArray1::from_slice(py, &summary.design.t_s))?;
    out.set_item("iq", PyArray1::from_slice(py, &summary.design.iq_a))?;
    let predictions = PyDict::new(py);
    for p in &summary.design.predictions {
        let d = PyDict::new(py);
        d.set_item("theta", PyArray1::from_slice(py, &p.theta))?;
        d.set_item("omega", PyArray1::from_slice(py, &p.omega))?;
        predictions.set_item(&p.rival, d)?;
    }
    out.set_item("predictions", predictions)?;
    out.set_item("summary", to_py_json(py, &summary)?)?;
    Ok(out)
}

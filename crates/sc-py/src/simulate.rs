//! `simulate` and `paper_params`.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping, PyString};
use sc_core::dynamics::SliderFrictionReading;
use sc_core::measure::Measurement;
use sc_core::{Input, Method, Params, SimError, SimOptions, Simulation};

use crate::convert::{params_from_py, to_py_json, trace_to_dict, type_name};
use crate::errors::{input_error, sim_error};
use crate::identify::channel;

/// The `input` argument: an `--input` spec, or a trace whose `t` and `iq` are the profile.
pub enum InputArg {
    /// A spec (`const:0.4`, `csv:FILE`, ...), parsed without the GIL.
    Spec(String),
    /// A profile read from a mapping's `t` and `iq` (a `Trace`, a dict of arrays).
    Samples(Input),
}

impl<'a, 'py> FromPyObject<'a, 'py> for InputArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(s) = obj.cast::<PyString>() {
            return Ok(InputArg::Spec(s.to_cow()?.into_owned()));
        }
        if let Ok(map) = obj.cast::<PyMapping>() {
            let column = |key: &str| -> PyResult<Vec<f64>> {
                match map.get_item(key) {
                    Ok(v) if !v.is_none() => channel(&v, "input", key),
                    _ => Err(PyValueError::new_err(format!(
                        "input: a trace used as the input profile needs `t` and `iq` (it has \
                         no `{key}`)"
                    ))),
                }
            };
            let (t, iq) = (column("t")?, column("iq")?);
            return Input::from_samples("input", t, iq)
                .map(InputArg::Samples)
                .map_err(input_error);
        }
        Err(PyTypeError::new_err(format!(
            "input must be an input spec (a str such as \"const:0.4\" or \"csv:FILE\") or a \
             trace whose t and iq are the profile (a Trace or a dict of arrays), not {}",
            type_name(&obj.to_owned())
        )))
    }
}

/// The integrator named by `method`.
fn method_from_args(
    method: &str,
    rtol: f64,
    atol: Option<f64>,
    steps_per_sample: i64,
) -> PyResult<Method> {
    match method {
        "rk4" => {
            let steps_per_sample = u32::try_from(steps_per_sample).map_err(|_| {
                sim_error(SimError::Option {
                    option: "steps_per_sample",
                    value: steps_per_sample as f64,
                    reason: if steps_per_sample < 1 {
                        "must be at least 1"
                    } else {
                        "must be at most 4294967295"
                    },
                })
            })?;
            Ok(Method::Rk4 { steps_per_sample })
        }
        "adaptive" => Ok(Method::Adaptive {
            rtol,
            atol: atol.unwrap_or(rtol * 1e-2),
        }),
        other => Err(PyValueError::new_err(format!(
            "invalid simulation option `method` = {other:?}: must be \"rk4\" or \"adaptive\""
        ))),
    }
}

/// How `load.f_b` is read (`sc simulate --fb-reading`; the snake_case spelling is accepted too).
fn fb_reading_from_arg(fb_reading: &str) -> PyResult<SliderFrictionReading> {
    match fb_reading {
        "coulomb" => Ok(SliderFrictionReading::Coulomb),
        "constant-push" | "constant_push" => Ok(SliderFrictionReading::ConstantPush),
        other => Err(PyValueError::new_err(format!(
            "invalid simulation option `fb_reading` = {other:?}: must be \"coulomb\" or \
             \"constant-push\""
        ))),
    }
}

/// Simulate the slider-crank (see `_slidercrank.pyi` for the documentation).
#[pyfunction]
#[pyo3(signature = (
    params = None,
    input = InputArg::Spec("const:0.4".to_string()),
    t_end = 2.0,
    dt = 0.001,
    method = "rk4".to_string(),
    rtol = 1e-10,
    atol = None,
    steps_per_sample = 1,
    theta0 = 0.0,
    omega0 = 0.0,
    fb_reading = "coulomb".to_string(),
    counts_per_rev = None,
    noise_theta = 0.0,
    noise_omega = 0.0,
    drop = None,
    seed = 0,
    effects = None,
    noise = None,
    hold = false,
),
text_signature = "(params=None, input='const:0.4', t_end=2.0, dt=0.001, method='rk4', \
    rtol=1e-10, atol=None, steps_per_sample=1, theta0=0.0, omega0=0.0, fb_reading='coulomb', \
    counts_per_rev=None, noise_theta=0.0, noise_omega=0.0, drop=None, seed=0, effects=None, \
    noise=None, hold=False)"
)]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
    input: InputArg,
    t_end: f64,
    dt: f64,
    method: String,
    rtol: f64,
    atol: Option<f64>,
    steps_per_sample: i64,
    theta0: f64,
    omega0: f64,
    fb_reading: String,
    counts_per_rev: Option<u32>,
    noise_theta: f64,
    noise_omega: f64,
    drop: Option<Vec<String>>,
    seed: u64,
    effects: Option<&Bound<'py, PyAny>>,
    noise: Option<&Bound<'py, PyAny>>,
    hold: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut params = params_from_py(params)?;
    if let Some(fx) = effects.filter(|e| !e.is_none()) {
        params = with_effects(params, fx)?;
    }
    let (noise_theta, noise_omega) = match noise.filter(|n| !n.is_none()) {
        None => (noise_theta, noise_omega),
        Some(_) if noise_theta != 0.0 || noise_omega != 0.0 => {
            return Err(PyValueError::new_err(
                "give either noise or noise_theta/noise_omega, not both",
            ))
        }
        Some(n) => match n.extract::<f64>() {
            Ok(v) => (v, 0.0),
            Err(_) => n.extract::<(f64, f64)>().map_err(|_| {
                PyTypeError::new_err(
                    "noise must be a number (theta, rad) or a pair (theta rad, omega rad/s)",
                )
            })?,
        },
    };
    let mut measurement = Measurement {
        counts_per_rev,
        theta_noise: noise_theta,
        omega_noise: noise_omega,
        seed,
        ..Measurement::default()
    };
    for name in drop.iter().flatten() {
        match name.as_str() {
            "omega" => measurement.drop_omega = true,
            "alpha" => measurement.drop_alpha = true,
            "slider" | "x_b" | "v_b" => measurement.drop_slider = true,
            other => {
                return Err(PyValueError::new_err(format!(
                    "invalid simulation option `drop`: unknown channel {other:?} (known: \
                     \"omega\", \"alpha\", \"slider\")"
                )))
            }
        }
    }
    measurement
        .validate()
        .map_err(|why| PyValueError::new_err(format!("invalid measurement option: {why}")))?;
    let opts = SimOptions {
        t_end,
        dt,
        method: method_from_args(&method, rtol, atol, steps_per_sample)?,
        theta0,
        omega0,
        friction: fb_reading_from_arg(&fb_reading)?,
        torque0: 0.0,
    };
    // Parsing (a csv: input reads a file) and integrating run without the GIL (a trace given
    // as the input was read into a table when the argument was converted).
    // (PyErr is created lazily, so errors can be built while detached.)
    let sim: Simulation = crate::interrupt::detach(py, move || {
        let mut input = match input {
            InputArg::Spec(spec) => Input::parse(&spec, opts.t_end).map_err(input_error)?,
            InputArg::Samples(samples) => samples,
        };
        if hold {
            input = input.held(&opts.sample_times().map_err(sim_error)?);
        }
        sc_core::simulate(&params, &input, &opts).map_err(sim_error)
    })?;
    let out = trace_to_dict(py, &measurement.apply(&sim.trace))?;
    out.set_item("stats", to_py_json(py, &sim.stats)?)?;
    Ok(out)
}

/// `params` with the effects of the mapping `fx` ({identifier: {key: value}}) added or
/// replaced, validated as `params.effects` is.
fn with_effects(params: Params, fx: &Bound<'_, PyAny>) -> PyResult<Params> {
    let mut json =
        serde_json::to_value(&params).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let given = crate::convert::mapping_json(fx, "effects")?;
    let (Some(obj), Some(add)) = (json.as_object_mut(), given.as_object()) else {
        return Err(PyTypeError::new_err(
            "effects must be a dict {identifier: {key: value}} (see slidercrank.effects())",
        ));
    };
    let slot = obj
        .entry("effects")
        .or_insert_with(|| serde_json::Value::Object(Default::default()));
    if let Some(map) = slot.as_object_mut() {
        for (k, v) in add {
            map.insert(k.clone(), v.clone());
        }
    }
    let text = json.to_string();
    params_from_py(Some(&pyo3::types::PyString::new(fx.py(), &text).into_any()))
}

/// The paper's parameters (Sec. 5.1) as a dict with the JSON keys.
#[pyfunction]
pub fn paper_params(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py_json(py, &Params::paper())
}

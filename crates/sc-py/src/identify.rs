//! `identify`: the computation of `sc identify` (crates/sc-cli/src/identify.rs), with the same
//! defaults per method and free set (sc-core's [`settings`]), the same bounds, and the same job
//! ([`job::prepare`] for the derivatives, [`job::run`] for the fit and its later stages) and
//! result object ([`Report::of_outcome`]), returned as a dict with the curves of its page's
//! figure ([`Figures`]).

use std::f64::consts::TAU;
use std::path::PathBuf;
use std::time::Instant;

use numpy::PyReadonlyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList, PyMapping, PyString, PyTuple};
use sc_core::identify::job::{self, Intersample, IntersampleChoice, Stages};
use sc_core::identify::report::{InputFile, Report};
use sc_core::identify::settings::{self, MethodName, MethodSettings};
use sc_core::identify::{FreeSet, Method, Param};
use sc_core::{ReadOptions, Trace};

use crate::convert::{params_from_py, string_items, to_py_json, type_name};
use crate::errors::{identify_error, trace_error};
use crate::html::Figures;

/// The channels of a trace dict, in the order of the trace CSV.
const CHANNELS: [&str; 7] = ["t", "theta", "omega", "alpha", "iq", "x_b", "v_b"];
/// Fewest samples per trace (the CSV reader's default, [`ReadOptions::min_samples`]).
const MIN_SAMPLES: usize = 10;

/// A trace as given: a file to read, or arrays already converted.
pub(crate) enum Source {
    File(PathBuf),
    Memory {
        name: String,
        trace: Trace,
        notes: Vec<String>,
    },
}

/// A trace as read and completed, with its notes (the CLI's `Loaded`).
struct Loaded {
    name: String,
    /// The trace prepared for the fit (its notes moved into `notes`).
    prepared: job::Prepared,
    notes: Vec<String>,
}

/// Whether `obj` names a file: a str or an `os.PathLike`.
fn is_path(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(obj.cast::<PyString>().is_ok() || obj.hasattr("__fspath__")?)
}

/// The `traces` argument: a path, a trace dict, or a list/tuple of them.
pub(crate) fn sources_from_py(
    obj: &Bound<'_, PyAny>,
    counts_per_rev: Option<f64>,
) -> PyResult<Vec<Source>> {
    let one = |item: &Bound<'_, PyAny>, name: String| -> PyResult<Source> {
        if is_path(item)? {
            return Ok(Source::File(item.extract()?));
        }
        if let Ok(map) = item.cast::<PyMapping>() {
            let (trace, notes) = trace_from_mapping(map, &name, counts_per_rev)?;
            return Ok(Source::Memory { name, trace, notes });
        }
        Err(PyTypeError::new_err(format!(
            "{name} must be a path (str or os.PathLike) or a dict of arrays (t, theta, iq, \
             optional omega, alpha, x_b, v_b), not {}",
            type_name(item)
        )))
    };
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let items: Vec<Bound<'_, PyAny>> = obj.try_iter()?.collect::<PyResult<_>>()?;
        if items.is_empty() {
            return Err(PyValueError::new_err(
                "traces is empty: give at least one trace (a path or a dict of arrays)",
            ));
        }
        return items
            .iter()
            .enumerate()
            .map(|(i, item)| one(item, format!("traces[{i}]")))
            .collect();
    }
    if is_path(obj)? || obj.cast::<PyMapping>().is_ok() {
        return Ok(vec![one(obj, "trace".into())?]);
    }
    Err(PyTypeError::new_err(format!(
        "traces must be a path (str or os.PathLike), a dict of arrays, or a list of them, not {}",
        type_name(obj)
    )))
}

/// One channel as a float64 vector. An unaligned array (as Dask or pickle protocol 5 may hand
/// out, e.g. on a fleet's workers) is copied first: reading it in place would be undefined.
pub(crate) fn channel(value: &Bound<'_, PyAny>, name: &str, key: &str) -> PyResult<Vec<f64>> {
    let py = value.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array = py
        .import("numpy")?
        .getattr("asarray")?
        .call((value,), Some(&kwargs))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "{name}: `{key}` must be a one-dimensional array of numbers, not {} ({e})",
                type_name(value)
            ))
        })?;
    let ndim: usize = array.getattr("ndim")?.extract()?;
    if ndim != 1 {
        let shape = array.getattr("shape")?.repr()?.to_string();
        return Err(PyValueError::new_err(format!(
            "{name}: `{key}` must be one-dimensional, got shape {shape}"
        )));
    }
    let aligned: bool = array.getattr("flags")?.getattr("aligned")?.extract()?;
    let array = if aligned {
        array
    } else {
        array.call_method0("copy")?
    };
    let array: PyReadonlyArray1<'_, f64> = array.extract()?;
    Ok(array.as_array().iter().copied().collect())
}

/// A trace from a dict of arrays (e.g. a `simulate()` result), checked with
/// [`Trace::validate`]. `stats` is skipped; other unknown keys are ignored with a note, as the
/// CSV reader ignores unknown columns. A mapping with a `notes` attribute that is a list of
/// str (a `Trace`: what `read_trace` did) brings those notes first, as its file would.
fn trace_from_mapping(
    map: &Bound<'_, PyMapping>,
    name: &str,
    counts_per_rev: Option<f64>,
) -> PyResult<(Trace, Vec<String>)> {
    let mut columns: [Option<Vec<f64>>; 7] = Default::default();
    let mut ignored = Vec::new();
    for (key, value) in string_items(map, || format!("{name}: keys must be strings"))? {
        match CHANNELS.iter().position(|c| *c == key) {
            Some(k) if !value.is_none() => columns[k] = Some(channel(&value, name, &key)?),
            Some(_) => {}
            None if key == "stats" => {}
            None => ignored.push(format!("`{key}`")),
        }
    }
    let missing: Vec<String> = [0, 1, 4]
        .iter()
        .filter(|k| columns[**k].is_none())
        .map(|k| format!("`{}`", CHANNELS[*k]))
        .collect();
    if !missing.is_empty() {
        return Err(PyValueError::new_err(format!(
            "{name}: the required key{} {} {} missing (a trace dict needs t, theta and iq; \
             omega, alpha, x_b and v_b are optional)",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            if missing.len() > 1 { "are" } else { "is" },
        )));
    }
    let [t, theta, omega, alpha, iq, x_b, v_b] = columns;
    let mut trace = Trace {
        t: t.unwrap_or_default(),
        theta: theta.unwrap_or_default(),
        omega,
        alpha,
        iq: iq.unwrap_or_default(),
        x_b,
        v_b,
    };
    trace.validate(name, MIN_SAMPLES).map_err(trace_error)?;
    let mut notes: Vec<String> = match map.getattr("notes") {
        Ok(n) if !n.is_none() => n.extract().unwrap_or_default(),
        _ => Vec::new(),
    };
    if !ignored.is_empty() {
        notes.push(format!(
            "ignored key{} {} (not a trace channel)",
            if ignored.len() > 1 { "s" } else { "" },
            ignored.join(", ")
        ));
    }
    if let Some(n) = counts_per_rev {
        for th in trace.theta.iter_mut() {
            *th = *th * TAU / n;
        }
        notes.push(format!(
            "theta converted from encoder counts: theta = counts * 2 pi / {n} rad \
             (only theta; omega and alpha, if present, must already be in rad/s and rad/s^2)"
        ));
    }
    Ok((trace, notes))
}

/// Read (files) and complete the derivatives of every trace, as the CLI's `load` (both use
/// sc-core's [`job::prepare_for_fit`]). Runs without the GIL.
/// Read every source as given (no derivative estimation): (name, trace, reader notes).
pub(crate) fn read_sources(
    sources: Vec<Source>,
    read: &ReadOptions,
) -> PyResult<Vec<(String, Trace, Vec<String>)>> {
    sources
        .into_iter()
        .map(|source| match source {
            Source::File(path) => {
                let (trace, notes) = Trace::read_csv_file(&path, read).map_err(trace_error)?;
                Ok((path.display().to_string(), trace, notes))
            }
            Source::Memory { name, trace, notes } => Ok((name, trace, notes)),
        })
        .collect()
}

fn load(sources: Vec<Source>, read: &ReadOptions) -> PyResult<Vec<Loaded>> {
    read_sources(sources, read)?
        .into_iter()
        .map(|(name, trace, mut notes)| {
            let mut p = job::prepare_for_fit(trace).map_err(|e| {
                PyValueError::new_err(format!("{name}: cannot estimate omega and alpha: {e}"))
            })?;
            notes.append(&mut p.notes);
            Ok(Loaded {
                name,
                prepared: p,
                notes,
            })
        })
        .collect()
}

/// A non-negative integer option (`seed`, `pop`, `gens`, `grid`): TypeError for a non-integer,
/// ValueError for a negative or too large one.
pub(crate) fn uint_option(obj: Option<&Bound<'_, PyAny>>, option: &str) -> PyResult<Option<u64>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if obj.cast::<PyBool>().is_ok() || !(obj.cast::<PyInt>().is_ok() || obj.hasattr("__index__")?) {
        return Err(PyTypeError::new_err(format!(
            "{option} must be an integer, not {}",
            type_name(obj)
        )));
    }
    match obj.extract::<u64>() {
        Ok(v) => Ok(Some(v)),
        Err(_) => Err(PyValueError::new_err(format!(
            "invalid option `{option}`: must be a non-negative integer (at most {}), got {}",
            u64::MAX,
            obj.str()?
        ))),
    }
}

pub(crate) fn usize_option(
    obj: Option<&Bound<'_, PyAny>>,
    option: &str,
) -> PyResult<Option<usize>> {
    uint_option(obj, option)?
        .map(|v| {
            usize::try_from(v).map_err(|_| {
                PyValueError::new_err(format!("invalid option `{option}`: {v} is too large"))
            })
        })
        .transpose()
}

/// The free parameter names: None (the method's default), a comma-separated str, or a sequence
/// of str.
fn free_names(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Vec<String>>> {
    names_option(obj, "free", "parameter names")
}

/// A list-of-names option (`free`, `effects`): None, a comma-separated str, or an iterable of
/// str; `what` names the items in the TypeError.
pub(crate) fn names_option(
    obj: Option<&Bound<'_, PyAny>>,
    option: &str,
    what: &str,
) -> PyResult<Option<Vec<String>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Some(s.to_cow()?.split(',').map(str::to_string).collect()));
    }
    if obj.cast::<PyMapping>().is_err() && obj.hasattr("__iter__")? {
        let names = obj
            .try_iter()?
            .map(|item| {
                let item = item?;
                match item.cast::<PyString>() {
                    Ok(s) => Ok(s.to_cow()?.into_owned()),
                    Err(_) => Err(PyTypeError::new_err(format!(
                        "{option}: {what} must be strings, not {}",
                        type_name(&item)
                    ))),
                }
            })
            .collect::<PyResult<_>>()?;
        return Ok(Some(names));
    }
    Err(PyTypeError::new_err(format!(
        "{option} must be None, a comma-separated str or a list of str, not {}",
        type_name(obj)
    )))
}

/// A bound `(lo, hi)`: a sequence of two numbers.
fn bound_pair(value: &Bound<'_, PyAny>, key: &str) -> PyResult<(f64, f64)> {
    let wrong = || {
        PyTypeError::new_err(format!(
            "bounds[{key:?}] must be a pair (lo, hi) of numbers, not {}",
            type_name(value)
        ))
    };
    if value.cast::<PyString>().is_ok() || !value.hasattr("__iter__")? {
        return Err(wrong());
    }
    let items: Vec<f64> = value
        .try_iter()?
        .map(|item| item?.extract::<f64>())
        .collect::<PyResult<_>>()
        .map_err(|_| wrong())?;
    match items[..] {
        [lo, hi] => Ok((lo, hi)),
        _ => Err(PyValueError::new_err(format!(
            "invalid bounds of `{key}`: expected a pair (lo, hi), got {} values",
            items.len()
        ))),
    }
}

/// The free set from `free`, `with_damping` and `bounds`, as the CLI's `Args::free_set` (the
/// defaults from sc-core's [`settings::free_set`]); appends to `warnings` the bounds of
/// parameters that are not free.
fn free_set(
    name: MethodName,
    free: Option<&Bound<'_, PyAny>>,
    with_damping: bool,
    bounds: Option<&Bound<'_, PyAny>>,
    warnings: &mut Vec<String>,
) -> PyResult<FreeSet> {
    let names = free_names(free)?;
    let refs: Option<Vec<&str>> = names
        .as_ref()
        .map(|v| v.iter().map(String::as_str).collect());
    let mut set = settings::free_set(name, refs.as_deref(), with_damping)
        .map_err(|e| PyValueError::new_err(format!("invalid free: {e}")))?;
    if let Some(bounds) = bounds.filter(|b| !b.is_none()) {
        let map = bounds.cast::<PyMapping>().map_err(|_| {
            PyTypeError::new_err(format!(
                "bounds must be None or a dict {{name: (lo, hi)}}, not {}",
                type_name(bounds)
            ))
        })?;
        for item in map.items()?.iter() {
            let (key, value): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let key = match key.cast::<PyString>() {
                Ok(k) => k.to_cow()?.into_owned(),
                Err(_) => {
                    return Err(PyTypeError::new_err(format!(
                        "bounds: keys must be parameter names (str), not {}",
                        type_name(&key)
                    )))
                }
            };
            let param = Param::from_name(&key).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "invalid bounds: unknown parameter `{key}` (known: m1, m2, m3, r, l, c_d)"
                ))
            })?;
            let (lo, hi) = bound_pair(&value, &key)?;
            for x in [lo, hi] {
                if !x.is_finite() {
                    return Err(PyValueError::new_err(format!(
                        "invalid bounds of `{key}`: `{x}` is not finite"
                    )));
                }
            }
            if lo >= hi {
                return Err(PyValueError::new_err(format!(
                    "invalid bounds of `{key}`: the lower bound {lo} must be less than the \
                     upper {hi}"
                )));
            }
            if !set.is_free(param) {
                warnings.push(format!("bounds of `{key}`: `{key}` is not free; ignored"));
            }
            set.bounds[param.index()] = (lo, hi);
        }
    }
    set.validate().map_err(identify_error)?;
    Ok(set)
}

/// Identify the parameters of Eq. 35 from traces (see `_slidercrank.pyi` for the documentation).
#[pyfunction]
#[pyo3(signature = (
    traces,
    params = None,
    method = "varpro".to_string(),
    free = None,
    with_damping = false,
    bounds = None,
    seed = None,
    pop = None,
    gens = None,
    crossover = None,
    mutation = None,
    d = None,
    grid = None,
    p0 = None,
    forgetting = None,
    counts_per_rev = None,
    refine = false,
    slider = true,
    intersample = "auto".to_string(),
),
text_signature = "(traces, params=None, method='varpro', free=None, with_damping=False, \
    bounds=None, seed=0, pop=None, gens=None, crossover=None, mutation=None, d=None, grid=None, \
    p0=None, forgetting=None, counts_per_rev=None, refine=False, slider=True, intersample='auto')"
)]
#[allow(clippy::too_many_arguments)]
pub fn identify<'py>(
    py: Python<'py>,
    traces: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
    method: String,
    free: Option<&Bound<'py, PyAny>>,
    with_damping: bool,
    bounds: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    pop: Option<&Bound<'py, PyAny>>,
    gens: Option<&Bound<'py, PyAny>>,
    crossover: Option<f64>,
    mutation: Option<f64>,
    d: Option<f64>,
    grid: Option<&Bound<'py, PyAny>>,
    p0: Option<f64>,
    forgetting: Option<f64>,
    counts_per_rev: Option<f64>,
    refine: bool,
    slider: bool,
    intersample: String,
) -> PyResult<(Bound<'py, PyAny>, Figures)> {
    let mut warnings = Vec::new();
    let choice = IntersampleChoice::parse(&intersample).map_err(identify_error)?;
    let name = MethodName::parse(&method).map_err(identify_error)?;
    let knobs = MethodSettings {
        seed: uint_option(seed, "seed")?,
        pop: usize_option(pop, "pop")?,
        gens: usize_option(gens, "gens")?,
        crossover,
        mutation,
        d,
        grid: usize_option(grid, "grid")?,
        p0,
        forgetting,
    };
    for knob in knobs.ignored(name) {
        warnings.push(format!(
            "`{knob}` does not apply to method \"{}\"; ignored",
            name.name()
        ));
    }
    let method = knobs.method(name).map_err(identify_error)?;
    let free = free_set(name, free, with_damping, bounds, &mut warnings)?;
    let params = params_from_py(params)?;
    if let Some(n) = counts_per_rev {
        if !(n.is_finite() && n > 0.0) {
            return Err(PyValueError::new_err(format!(
                "invalid option `counts_per_rev` = {n}: must be a positive, finite number of \
                 encoder counts per revolution"
            )));
        }
    }
    let sources = sources_from_py(traces, counts_per_rev)?;
    for w in &warnings {
        crate::errors::warn_user(py, w)?;
    }
    let read = ReadOptions {
        counts_per_rev,
        ..ReadOptions::default()
    };
    let seed = match &method {
        Method::Rga(o) | Method::RgaPaper(o) => Some(o.seed),
        _ => None,
    };
    // Reading, derivative estimation, identification and re-simulation run without the GIL,
    // interruptible by Ctrl-C (KeyboardInterrupt) at the next integrator step or generation.
    let report = crate::interrupt::detach(py, move || -> PyResult<(Report, Figures)> {
        let loaded = load(sources, &read)?;
        let prepared: Vec<(&str, &job::Prepared)> = loaded
            .iter()
            .map(|l| (l.name.as_str(), &l.prepared))
            .collect();
        let traces: Vec<&Trace> = loaded.iter().map(|l| &l.prepared.trace).collect();
        let stages = Stages { refine, slider };
        let start = Instant::now();
        let outcome =
            job::run_prepared(choice, &prepared, &params, &free, &method, stages, |_| true);
        let elapsed_s = start.elapsed().as_secs_f64();
        let outcome = outcome.map_err(identify_error)?;
        let inputs: Vec<InputFile> = loaded
            .iter()
            .map(|l| InputFile {
                file: l.name.clone(),
                samples: l.prepared.trace.len(),
                notes: l.notes.clone(),
            })
            .collect();
        let report = Report::of_outcome(&outcome, &traces, inputs, seed, elapsed_s);
        // The page's compare figure re-simulates the estimate on the traces as fitted, with
        // the reading of iq used (the CLI's `crank_curves`), when it is drawn.
        let reading = outcome
            .intersample
            .as_ref()
            .map_or(Intersample::Zoh, |i| i.used);
        let fitted = loaded
            .into_iter()
            .map(|l| (l.name, l.prepared.trace))
            .collect();
        let figures = Figures::identification(outcome.fit.params, fitted, reading);
        Ok((report, figures))
    })?;
    let (report, figures) = report;
    Ok((to_py_json(py, &report)?, figures))
}

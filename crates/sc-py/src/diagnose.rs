//! `diagnose`: the computation of `sc diagnose` (crates/sc-cli/src/diagnose.rs) with the same
//! defaults ([`DiagnoseOptions::new`], the masses free), returning the report JSON as a dict
//! and the curves of its figures ([`Figures`]).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sc_core::diagnose::{diagnose as run, DiagnoseError, DiagnoseOptions};
use sc_core::identify::job::IntersampleChoice;
use sc_core::identify::settings::{self, MethodName};
use sc_core::identify::Method;
use sc_core::ReadOptions;

use crate::convert::{params_from_py, to_py_json};
use crate::errors::{identify_error, param_error};
use crate::html::Figures;
use crate::identify::{names_option, read_sources, sources_from_py, uint_option};

fn diagnose_error(e: DiagnoseError) -> PyErr {
    match e {
        DiagnoseError::Params(p) => param_error(p),
        DiagnoseError::Identify(i) => identify_error(i),
        e => PyValueError::new_err(e.to_string()),
    }
}

/// Diagnose traces (see `_slidercrank.pyi` for the documentation).
#[pyfunction]
#[pyo3(signature = (
    traces,
    params = None,
    validate = None,
    holdout = 0.3,
    effects = None,
    free = None,
    seed = None,
    max_effects = 3,
    refine = true,
    counts_per_rev = None,
    intersample = "zoh".to_string(),
),
text_signature = "(traces, params=None, validate=None, holdout=0.3, effects=None, free=None, \
    seed=0, max_effects=3, refine=True, counts_per_rev=None, intersample='zoh')"
)]
#[allow(clippy::too_many_arguments)]
pub fn diagnose<'py>(
    py: Python<'py>,
    traces: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
    validate: Option<&Bound<'py, PyAny>>,
    holdout: f64,
    effects: Option<&Bound<'py, PyAny>>,
    free: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    max_effects: i64,
    refine: bool,
    counts_per_rev: Option<f64>,
    intersample: String,
) -> PyResult<(Bound<'py, PyAny>, Figures)> {
    let intersample = IntersampleChoice::parse(&intersample).map_err(identify_error)?;
    let names = names_option(free, "free", "parameter names")?
        .unwrap_or_else(|| vec!["m1".into(), "m2".into(), "m3".into()]);
    let names: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let free = settings::free_set(MethodName::Rga, Some(&names), false).map_err(identify_error)?;
    let effects = names_option(effects, "effects", "effect identifiers")?
        .map(|v| {
            v.into_iter()
                .map(|s| s.trim().to_string())
                .collect::<Vec<_>>()
        })
        .filter(|v| !(v.len() == 1 && v[0] == "all"));
    let max_effects = crate::axis::max_effects_option(max_effects)?;
    let opts = DiagnoseOptions {
        holdout,
        effects,
        free,
        method: Method::default_rga(uint_option(seed, "seed")?.unwrap_or(0)),
        max_effects,
        refine,
        intersample,
    };
    let params = params_from_py(params)?;
    let est = sources_from_py(traces, counts_per_rev)?;
    let val = match validate.filter(|v| !v.is_none()) {
        Some(v) => sources_from_py(v, counts_per_rev)?,
        None => Vec::new(),
    };
    let read = ReadOptions {
        counts_per_rev,
        ..ReadOptions::default()
    };
    // Reading and the whole diagnosis run without the GIL.
    let report = crate::interrupt::detach(py, move || -> PyResult<_> {
        let mut notes = Vec::new();
        // The readers' notes, each with its trace's name, before the diagnosis's own (the
        // CLI's `read_all`).
        let mut named = |v: Vec<(String, sc_core::Trace, Vec<String>)>| {
            v.into_iter()
                .map(|(name, trace, more)| {
                    notes.extend(more.into_iter().map(|n| format!("{name}: {n}")));
                    (name, trace)
                })
                .collect::<Vec<_>>()
        };
        let est = named(read_sources(est, &read)?);
        let val = named(read_sources(val, &read)?);
        let (mut report, curves) = run(&est, &val, &params, &opts).map_err(diagnose_error)?;
        notes.append(&mut report.notes);
        report.notes = notes;
        Ok((report, curves))
    })?;
    let (report, curves) = report;
    Ok((to_py_json(py, &report)?, Figures::diagnosis(curves)))
}

//! Identification of an axis with a chosen set of effects: the preprocessing of
//! [`super::diagnose`] without the ladder, then IDIM-LS (the EMPS benchmark's method), or
//! IDIM-IV or DIDIM through the simulated closed loop ([`super::closed_loop_id`]).
//! `sc identify --mechanism axis [--method idim-ls|idim-iv|didim]` (default effects: the
//! benchmark's model).

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use super::closed_loop_id::{
    check_added_drive, run_record, simulated_rows, step, AxisMethod, ClosedLoopError, Rows,
};
use super::controller::Controller;
use super::diagnose::ladder::columns;
use super::diagnose::period::best_period;
use super::diagnose::report::RecordInfo;
use super::diagnose::{prepare, rest_velocity, AxisDiagnoseError, AxisDiagnoseOptions, AxisRecord};
use super::fit::{fit, Samples};
use super::params::{AxisParams, AXIS_EFFECTS};
use super::regressor::params_from;
use super::sensitivity::{alternate, apply, AxisSensitivity};
use crate::preprocess::{IdimOptions, IdimReport};

/// The benchmark's model: `u = m q_dd + f_v q_d + f_c sgn(q_d) + f_0`.
pub const BENCHMARK_EFFECTS: [&str; 3] = ["viscous_friction", "coulomb_friction", "offset_force"];

/// The effect names given (trimmed, empty ones dropped), or the benchmark's model when none
/// are given: what `sc identify --mechanism axis --effects` and the wheel's `effects=` mean.
pub fn effect_names(given: Option<&[String]>) -> Vec<String> {
    match given {
        Some(v) => v
            .iter()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect(),
        None => BENCHMARK_EFFECTS.iter().map(|s| s.to_string()).collect(),
    }
}

/// Options of an axis identification.
#[derive(Debug, Clone)]
pub struct AxisIdentifyOptions {
    /// Preprocessing.
    pub idim: IdimOptions,
    /// The method (IDIM-LS by default).
    pub method: AxisMethod,
    /// The records' position controller: IDIM-IV and DIDIM need it; with it every method
    /// reports its estimate's closed-loop errors.
    pub controller: Option<Controller>,
    /// A record column added to the controller's output, in its drive units (EMPS: `pulses`).
    pub added_drive: Option<String>,
    /// Most iterations of IDIM-IV and DIDIM (50).
    pub max_iterations: usize,
    /// Convergence: every parameter moved by less than this many of its standard errors in
    /// the last iteration (1e-3), or by less than 1e-9 of its value (noise-free data, whose
    /// standard errors are near zero).
    pub tolerance: f64,
    /// IDIM-LS: refit with the cutoff lowered and fold the shift into the standard errors
    /// ([`super::sensitivity`]; true). The diagnosis's comparison of the three methods turns
    /// it off, since it asks whether the loop biases least squares beyond its own scatter.
    pub derivative_sensitivity: bool,
}

impl Default for AxisIdentifyOptions {
    fn default() -> Self {
        AxisIdentifyOptions {
            idim: IdimOptions::default(),
            method: AxisMethod::IdimLs,
            controller: None,
            added_drive: None,
            max_iterations: 50,
            tolerance: 1e-3,
            derivative_sensitivity: true,
        }
    }
}

/// One iteration of IDIM-IV or DIDIM.
#[derive(Debug, Clone, Serialize)]
pub struct AxisIteration {
    /// The estimate after it, by column name.
    pub estimates: BTreeMap<&'static str, f64>,
    /// RMS of the method's force residual, N (DIDIM: the closed-loop force error).
    pub rms_force: f64,
}

/// The result (`sc identify --mechanism axis` writes it as JSON).
#[derive(Debug, Clone, Serialize)]
pub struct AxisIdentification {
    /// `idim-ls`, `idim-iv` or `didim`.
    pub method: &'static str,
    /// The identified parameters (an axis params file).
    pub parameters: AxisParams,
    /// Estimates by column name.
    pub estimates: BTreeMap<&'static str, f64>,
    /// Standard errors: IDIM-LS's corrected for the residual's autocorrelation and widened by
    /// the derivative sensitivity; IDIM-IV's and DIDIM's the cluster-robust sandwich.
    pub stderr: BTreeMap<&'static str, f64>,
    /// Classical standard errors (white residual).
    pub stderr_white: BTreeMap<&'static str, f64>,
    /// RMS force residual of the method, N: IDIM-LS and IDIM-IV the inverse model's on the
    /// measured data, DIDIM the simulated closed loop's (after preprocessing).
    pub rms_force: f64,
    /// IDIM-IV and DIDIM: the iterations from the IDIM-LS start (empty for IDIM-LS).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub iterations: Vec<AxisIteration>,
    /// IDIM-IV and DIDIM: whether the estimate stopped moving within the iteration limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    /// With a controller: the estimate simulated in closed loop on each record.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub closed_loop: Vec<ClosedLoopError>,
    /// IDIM-LS: the shift of each estimate when the cutoff is lowered, folded into `stderr`
    /// ([`super::sensitivity`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub derivative_sensitivity: Option<AxisSensitivity>,
    /// Samples fitted (moving, preprocessed).
    pub samples: usize,
    /// Samples slower than this, m/s, were left out (at rest).
    pub rest_velocity: f64,
    /// The preprocessing.
    pub preprocessing: IdimReport,
    /// The input records.
    pub files: Vec<RecordInfo>,
    /// What was noticed on the way (missing columns, ...).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

/// Identify `effects` (axis identifiers, in any order) on `records` jointly by IDIM-LS.
pub fn identify_axis(
    records: &[AxisRecord],
    effects: &[String],
    idim: &IdimOptions,
) -> Result<AxisIdentification, AxisDiagnoseError> {
    let opts = AxisIdentifyOptions {
        idim: idim.clone(),
        ..AxisIdentifyOptions::default()
    };
    identify_axis_with(records, effects, &opts)
}

/// Identify `effects` on `records` jointly by `opts.method`.
pub fn identify_axis_with(
    records: &[AxisRecord],
    effects: &[String],
    options: &AxisIdentifyOptions,
) -> Result<AxisIdentification, AxisDiagnoseError> {
    let started = Instant::now();
    let idim = &options.idim;
    let mut ids: Vec<&'static str> = Vec::new();
    for e in effects {
        match AXIS_EFFECTS.iter().find(|id| *id == e) {
            Some(id) if !ids.contains(id) => ids.push(id),
            Some(_) => {}
            None => {
                return Err(AxisDiagnoseError::Option {
                    option: "effects",
                    reason: format!(
                        "`{e}` is not an axis effect (one of {})",
                        AXIS_EFFECTS.join(", ")
                    ),
                })
            }
        }
    }
    if ids.contains(&"asymmetric_friction")
        && !(ids.contains(&"viscous_friction") && ids.contains(&"coulomb_friction"))
    {
        return Err(AxisDiagnoseError::Option {
            option: "effects",
            reason:
                "asymmetric_friction refines viscous_friction and coulomb_friction: give them too"
                    .into(),
        });
    }
    if records.is_empty() {
        return Err(AxisDiagnoseError::TooFew("no record".into()));
    }
    let opts = AxisDiagnoseOptions {
        idim: idim.clone(),
        ..AxisDiagnoseOptions::default()
    };
    let mut notes = Vec::new();
    let prepared = records
        .iter()
        .map(|r| prepare(r, &opts, &mut notes))
        .collect::<Result<Vec<_>, _>>()?;
    let rest = rest_velocity(None, &prepared)?;
    let pieces: Vec<_> = prepared
        .iter()
        .map(|p| p.split(0..p.prep.t.len(), rest))
        .collect();
    let samples: Vec<Samples> = pieces.iter().map(|p| p.samples()).collect();
    let others: Vec<&'static str> = ids
        .iter()
        .copied()
        .filter(|i| *i != "position_ripple")
        .collect();
    let period = if ids.contains(&"position_ripple") {
        best_period(&others, &samples).ok_or_else(|| {
            AxisDiagnoseError::TooFew("the travel is too short for a ripple period search".into())
        })?
    } else {
        1.0
    };
    let cols = columns(&ids, period);
    let f = fit(&samples, &cols).map_err(|e| AxisDiagnoseError::TooFew(e.to_string()))?;
    let names: Vec<&'static str> = f.names.clone();
    let named = |v: &[f64]| names.iter().copied().zip(v.iter().copied()).collect();
    let ctrl = options.controller.as_ref();
    let added = options.added_drive.as_deref();
    let (mut coef, mut stderr, mut stderr_white, mut rms_force) = (
        f.coef.clone(),
        f.stderr.clone(),
        f.stderr_white.clone(),
        f.rms(),
    );
    let mut derivative_sensitivity = None;
    if options.method == AxisMethod::IdimLs && options.derivative_sensitivity {
        let used: Vec<_> = pieces.iter().map(|p| &p.prep.report).collect();
        let like: Vec<_> = pieces.iter().map(|p| &p.moving).collect();
        if let Some(alt) = alternate(records, &used, &like, &opts) {
            if let Some((sens, note)) = apply(&alt, &cols, &coef, &mut stderr) {
                notes.extend(note);
                derivative_sensitivity = Some(sens);
            }
        }
    }
    let mut iterations = Vec::new();
    let mut converged = None;
    if ctrl.is_some() {
        let all: Vec<&AxisRecord> = records.iter().collect();
        check_added_drive(&all, added, &mut notes)?;
        for r in records.iter().filter(|r| r.q_ref.is_none()) {
            notes.push(format!(
                "{}: no `q_ref` column, so no closed-loop simulation of the estimate",
                r.name
            ));
        }
    }
    if options.method != AxisMethod::IdimLs {
        let ctrl = ctrl.ok_or_else(|| AxisDiagnoseError::Option {
            option: "controller",
            reason: format!(
                "{} simulates the closed loop: give the records' controller (an axis params \
                 file with a \"controller\" member)",
                options.method.name()
            ),
        })?;
        // The measured rows: each record's moving samples.
        let keeps: Vec<Vec<usize>> = pieces
            .iter()
            .map(|p| {
                (0..p.prep.qd.len())
                    .filter(|&k| p.prep.qd[k].abs() >= rest)
                    .collect()
            })
            .collect();
        let measured: Vec<Rows> = pieces
            .iter()
            .zip(&keeps)
            .map(|(p, keep)| Rows::of(&p.prep, keep))
            .collect();
        let mut done = false;
        for _ in 0..options.max_iterations.max(1) {
            let mut simulated = Vec::with_capacity(records.len());
            for ((rec, piece), keep) in records.iter().zip(&pieces).zip(&keeps) {
                let run = run_record(rec, &cols, &coef, ctrl, added)?;
                simulated.push(simulated_rows(rec, &run, &piece.prep, keep, &opts)?);
            }
            let next = step(options.method, &measured, &simulated, &cols, &coef)?;
            let moved = next
                .coef
                .iter()
                .zip(&coef)
                .zip(&next.stderr)
                .all(|((a, b), s)| (a - b).abs() <= options.tolerance * s + 1e-9 * a.abs());
            coef = next.coef;
            stderr = next.stderr;
            stderr_white = next.stderr_white;
            rms_force = (next.sse / next.n.max(1) as f64).sqrt();
            iterations.push(AxisIteration {
                estimates: named(&coef),
                rms_force,
            });
            if moved {
                done = true;
                break;
            }
        }
        converged = Some(done);
    }
    let closed_loop = match ctrl {
        Some(ctrl) if records.iter().all(|r| r.q_ref.is_some()) => records
            .iter()
            .map(|rec| {
                run_record(rec, &cols, &coef, ctrl, added).map(|run| ClosedLoopError::of(rec, &run))
            })
            .collect::<Result<Vec<_>, _>>()?,
        _ => Vec::new(),
    };
    Ok(AxisIdentification {
        method: options.method.name(),
        parameters: params_from(&cols, &coef),
        estimates: named(&coef),
        stderr: named(&stderr),
        stderr_white: named(&stderr_white),
        rms_force,
        iterations,
        converged,
        closed_loop,
        derivative_sensitivity,
        samples: f.n,
        rest_velocity: rest,
        preprocessing: pieces[0].prep.report.clone(),
        files: records
            .iter()
            .zip(&pieces)
            .map(|(r, p)| RecordInfo {
                file: r.name.to_string(),
                samples: r.t.len(),
                prepared: p.prep.t.len(),
            })
            .collect(),
        notes,
        elapsed_s: started.elapsed().as_secs_f64(),
    })
}

//! Identification of an axis with a chosen set of effects (IDIM-LS, the EMPS benchmark's
//! method): the preprocessing and least squares of [`super::diagnose`] without the ladder.
//! `sc identify --mechanism axis` (default effects: the benchmark's model).

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use super::diagnose::ladder::{best_period, columns};
use super::diagnose::report::RecordInfo;
use super::diagnose::{prepare, rest_velocity, AxisDiagnoseError, AxisDiagnoseOptions, AxisRecord};
use super::fit::{fit, Samples};
use super::params::{AxisParams, AXIS_EFFECTS};
use super::regressor::params_from;
use crate::preprocess::{IdimOptions, IdimReport};

/// The benchmark's model: `u = m q_dd + f_v q_d + f_c sgn(q_d) + f_0`.
pub const BENCHMARK_EFFECTS: [&str; 3] = ["viscous_friction", "coulomb_friction", "offset_force"];

/// The result (`sc identify --mechanism axis` writes it as JSON).
#[derive(Debug, Clone, Serialize)]
pub struct AxisIdentification {
    /// `idim-ls`.
    pub method: &'static str,
    /// The identified parameters (an axis params file).
    pub parameters: AxisParams,
    /// Estimates by column name.
    pub estimates: BTreeMap<&'static str, f64>,
    /// Standard errors corrected for the residual's autocorrelation.
    pub stderr: BTreeMap<&'static str, f64>,
    /// Classical standard errors (white residual).
    pub stderr_white: BTreeMap<&'static str, f64>,
    /// RMS force residual, N.
    pub rms_force: f64,
    /// Samples fitted (moving, preprocessed).
    pub samples: usize,
    /// Samples slower than this, m/s, were left out (at rest).
    pub rest_velocity: f64,
    /// The preprocessing.
    pub preprocessing: IdimReport,
    /// The input records.
    pub files: Vec<RecordInfo>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

/// Identify `effects` (axis identifiers, in any order) on `records` jointly.
pub fn identify_axis(
    records: &[AxisRecord],
    effects: &[String],
    idim: &IdimOptions,
) -> Result<AxisIdentification, AxisDiagnoseError> {
    let started = Instant::now();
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
    let named = |v: &[f64]| f.names.iter().copied().zip(v.iter().copied()).collect();
    Ok(AxisIdentification {
        method: "idim-ls",
        parameters: params_from(&cols, &f.coef),
        estimates: named(&f.coef),
        stderr: named(&f.stderr),
        stderr_white: named(&f.stderr_white),
        rms_force: f.rms(),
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
        elapsed_s: started.elapsed().as_secs_f64(),
    })
}

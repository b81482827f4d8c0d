//! The axis report in the schema both mechanism kinds share
//! (docs/formats.md#diagnosis-report-json): `baseline` and `extended` (each with its
//! `parameters`), ordered `findings` with their parameters, standard errors, gain,
//! `confounded_with` and `ranked_by`, beside the `ladder` view that the axis keeps.
//!
//! The ladder is forward selection by least squares: at each step every remaining effect was
//! fitted on top of the rung before, that is in the place of the effect chosen. An alternative
//! is therefore confounded with a finding by the same criterion as in the slider-crank's
//! diagnosis: its held-out delta BIC at that step lies within [`CONFOUND_MARGIN`] of the
//! chosen one's, and it adds nothing on top of it (it is not in the final model).

use std::collections::BTreeMap;

use serde::Serialize;

use super::super::params::AxisParams;
use super::super::regressor::AxisColumn;
use super::ladder::Tried;
use super::report::RungReport;
use crate::diagnose::select::CONFOUND_MARGIN;

/// One model of the ladder in the shared schema.
#[derive(Debug, Clone, Serialize)]
pub struct AxisSection {
    /// The full parameter object (`sc simulate --mechanism axis --params` accepts it).
    pub parameters: AxisParams,
    /// Held-out RMS force error, N.
    pub heldout_rms_force: f64,
    /// Held-out RMS velocity error of the model simulated on the measured force, m/s, where
    /// it was simulated.
    pub heldout_rms_velocity: Option<f64>,
}

impl AxisSection {
    /// The section of rung `r`.
    pub fn of(r: &RungReport) -> Self {
        AxisSection {
            parameters: r.parameters.clone(),
            heldout_rms_force: r.heldout_rms_force,
            heldout_rms_velocity: r.heldout_rms_velocity,
        }
    }
}

/// What adding an effect gained on the held-out data.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AxisGain {
    /// Held-out RMS force error of the rung before, N.
    pub heldout_rms_force_before: f64,
    /// ... of the rung that added the effect, N.
    pub heldout_rms_force_after: f64,
    /// Held-out delta BIC of the step (negative pays).
    pub delta_bic: f64,
    /// Effective held-out samples behind it.
    pub effective_samples: f64,
}

/// One effect of the final model, in the order added.
#[derive(Debug, Clone, Serialize)]
pub struct AxisFinding {
    /// Catalogue identifier (docs/formats.md#axis-effects).
    pub effect: &'static str,
    /// Its parameters in the final model, by their params JSON keys.
    pub parameters: BTreeMap<String, f64>,
    /// Standard errors of its least-squares coefficients in the final model, by column name
    /// (`f_v`, `f_c`, `f_0`; `f_c_pos`, ... for the asymmetry; `a_cos_psi`, `a_sin_psi` for the
    /// ripple).
    pub stderr: BTreeMap<String, f64>,
    /// The held-out gain of the step that added it.
    pub gain: AxisGain,
    /// Effects that did as well at that step (within the confounding margin) and add nothing
    /// on top of it.
    pub confounded_with: Vec<&'static str>,
    /// `held-out data`.
    pub ranked_by: &'static str,
}

/// The final model's effects as findings, from the `ladder` and the `candidates` tried.
pub fn findings(ladder: &[RungReport], candidates: &[Tried]) -> Vec<AxisFinding> {
    let Some(last) = ladder.last() else {
        return Vec::new();
    };
    let effects = serde_json::to_value(last.parameters.effects).unwrap_or_default();
    let mut out = Vec::new();
    for &e in &last.effects {
        // The last rung that added it (an effect dropped and added again counts from there).
        let Some(k) = ladder.iter().rposition(|r| r.added == Some(e)) else {
            continue;
        };
        let (before, at) = (&ladder[k - 1], &ladder[k]);
        let delta_bic = at.delta_bic.unwrap_or(f64::NAN);
        let parameters = effects
            .get(e)
            .and_then(|v| v.as_object())
            .map(|o| {
                o.iter()
                    .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
                    .collect()
            })
            .unwrap_or_default();
        let names = column_names(e, &last.estimates);
        let stderr = names
            .iter()
            .filter_map(|n| last.stderr.get(n).map(|s| (n.to_string(), *s)))
            .collect();
        let confounded_with = candidates
            .iter()
            .filter(|c| c.step == k && !c.removal && c.effect != e)
            .filter(|c| (c.delta_bic - delta_bic).abs() <= CONFOUND_MARGIN)
            .filter(|c| !last.effects.contains(&c.effect))
            .map(|c| c.effect)
            .collect();
        out.push(AxisFinding {
            effect: e,
            parameters,
            stderr,
            gain: AxisGain {
                heldout_rms_force_before: before.heldout_rms_force,
                heldout_rms_force_after: at.heldout_rms_force,
                delta_bic,
                effective_samples: at.n_eff,
            },
            confounded_with,
            ranked_by: "held-out data",
        });
    }
    out
}

/// The coefficient names of effect `e` ([`AxisColumn::of_effect`]) among a fit's `estimates`.
fn column_names(e: &str, estimates: &BTreeMap<&'static str, f64>) -> Vec<&'static str> {
    let own: Vec<&str> = AxisColumn::of_effect(e, 1.0)
        .unwrap_or_default()
        .iter()
        .map(AxisColumn::name)
        .collect();
    estimates
        .keys()
        .copied()
        .filter(|n| own.contains(n))
        .collect()
}

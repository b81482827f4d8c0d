//! The axis diagnosis report (JSON with stable field names, documented in
//! docs/formats.md#axis-diagnosis-report-json) and its paragraph for a person.

use std::collections::BTreeMap;

use serde::Serialize;

use super::super::fit::{AxisFit, Samples};
use super::super::params::AxisParams;
use super::closed::{ClosedLoopSection, RungClosedLoop};
use super::ladder::{Rung, Tried};
use super::localized::Localized;
use super::schema::{findings, AxisFinding, AxisSection};
use crate::diagnose::report::Verdict;
use crate::diagnose::stats::{Binned, Whiteness};
use crate::preprocess::IdimReport;

/// One input record.
#[derive(Debug, Clone, Serialize)]
pub struct RecordInfo {
    /// The file.
    pub file: String,
    /// Samples read.
    pub samples: usize,
    /// Samples after preprocessing.
    pub prepared: usize,
}

/// What data was used and how.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DataInfo {
    /// Estimation records.
    pub estimation: Vec<RecordInfo>,
    /// Validation records (`--validate`).
    pub validation: Vec<RecordInfo>,
    /// What the held-out data is.
    pub held_out: String,
    /// The preprocessing (of the first estimation record; all records use the same options).
    pub preprocessing: Option<IdimReport>,
    /// The column added to the drive as a known force, if any.
    pub known_force: Option<String>,
    /// Samples slower than this, m/s, are at rest and left out of fits and scores.
    pub rest_velocity: f64,
}

/// One rung of the ladder.
#[derive(Debug, Clone, Serialize)]
pub struct RungReport {
    /// 0 = inertia only.
    pub rung: usize,
    /// The effects in the model, in the order added.
    pub effects: Vec<&'static str>,
    /// The effect this rung added.
    pub added: Option<&'static str>,
    /// The effect this rung dropped (the backward step: it no longer paid once later effects
    /// were in).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub removed: Option<&'static str>,
    /// The identified parameters (the params JSON of an axis).
    pub parameters: AxisParams,
    /// Estimates and standard errors by column name.
    pub estimates: BTreeMap<&'static str, f64>,
    /// Standard errors by column name: autocorrelation-corrected, with the derivative
    /// sensitivity ([`crate::axis::sensitivity`]); the final rung's also with the force
    /// timing's shift where the held reading pays ([`ForceTiming::shift`]).
    pub stderr: BTreeMap<&'static str, f64>,
    /// RMS force error on the estimation data (in sample), N.
    pub estimation_rms_force: f64,
    /// RMS force prediction error on the held-out data, N.
    pub heldout_rms_force: f64,
    /// RMS simulated-velocity error on the held-out data (open loop from the measured force),
    /// m/s; null when the simulation failed.
    pub heldout_rms_velocity: Option<f64>,
    /// Held-out delta BIC against the previous rung.
    pub delta_bic: Option<f64>,
    /// Effective held-out samples.
    pub n_eff: f64,
    /// The rung simulated in closed loop under the records' controller, when it is known
    /// ([`super::closed`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<RungClosedLoop>,
}

impl RungReport {
    pub(super) fn new(
        i: usize,
        r: &Rung,
        prev: Option<&Rung>,
        params: &AxisParams,
        vel: Option<f64>,
    ) -> Self {
        RungReport {
            rung: i,
            effects: r.effects.clone(),
            added: r
                .effects
                .last()
                .copied()
                .filter(|_| i > 0 && r.removed.is_none()),
            removed: r.removed,
            parameters: params.clone(),
            estimates: r
                .fit
                .names
                .iter()
                .copied()
                .zip(r.fit.coef.clone())
                .collect(),
            stderr: r
                .fit
                .names
                .iter()
                .copied()
                .zip(r.fit.stderr.clone())
                .collect(),
            estimation_rms_force: r.fit.rms(),
            heldout_rms_force: r.held_rms(),
            heldout_rms_velocity: vel,
            delta_bic: prev.map(|p| {
                crate::diagnose::stats::delta_bic(
                    p.held_sse,
                    r.held_sse,
                    r.cols.len() as f64 - p.cols.len() as f64,
                    r.held_n_eff,
                )
            }),
            n_eff: r.held_n_eff,
            closed_loop: None,
        }
    }
}

/// One parameter of the reference model's structure, fitted, against the reference value.
#[derive(Debug, Clone, Serialize)]
pub struct Compared {
    /// Estimate.
    pub value: f64,
    /// Standard error (autocorrelation-corrected).
    pub stderr: f64,
    /// Classical standard error (white residual).
    pub stderr_white: f64,
    /// The reference value.
    pub published: f64,
    /// Relative difference, %.
    pub difference_percent: f64,
}

/// The reference model's structure (for EMPS `u = M q_dd + Fv q_d + Fc sgn(q_d) + f_0`) fitted
/// on the estimation data.
#[derive(Debug, Clone, Serialize)]
pub struct Benchmark {
    /// Each coefficient (by column name: `m`, `f_v`, `f_c`, `f_0`, ...) against the reference.
    pub parameters: BTreeMap<&'static str, Compared>,
    /// Largest |difference|, %.
    pub worst_difference_percent: f64,
    /// RMS force error in sample, N.
    pub estimation_rms_force: f64,
    /// RMS force prediction error on the held-out data, N.
    pub heldout_rms_force: f64,
}

impl Benchmark {
    pub(super) fn new(f: &AxisFit, reference: &[f64], held: &[Samples]) -> Self {
        let mut parameters = BTreeMap::new();
        let mut worst: f64 = 0.0;
        for (k, (name, published)) in f.names.iter().zip(reference).enumerate() {
            let d = 100.0 * (f.coef[k] - published) / published.abs();
            worst = worst.max(d.abs());
            parameters.insert(
                *name,
                Compared {
                    value: f.coef[k],
                    stderr: f.stderr[k],
                    stderr_white: f.stderr_white[k],
                    published: *published,
                    difference_percent: d,
                },
            );
        }
        let (mut sse, mut n) = (0.0, 0);
        for h in held {
            let r = h.residual(&f.cols, &f.coef);
            sse += r.iter().map(|v| v * v).sum::<f64>();
            n += r.len();
        }
        Benchmark {
            parameters,
            worst_difference_percent: worst,
            estimation_rms_force: f.rms(),
            heldout_rms_force: (sse / n.max(1) as f64).sqrt(),
        }
    }
}

/// A record column used as a known force (`--known-force`): does it explain the residual?
#[derive(Debug, Clone, Serialize)]
pub struct KnownForce {
    /// The column.
    pub column: String,
    /// The final model's held-out RMS force error with the known force in the balance, N.
    pub heldout_rms_force_with: f64,
    /// The final held-out RMS force error of the same diagnosis without the known force, N.
    pub heldout_rms_force_without: f64,
    /// The effects that diagnosis found.
    pub effects_without: Vec<&'static str>,
    /// Its verdict.
    pub verdict_without: Verdict,
}

/// The timing of the recorded force: the same diagnosis with the force read as held over each
/// sample period (`--held-force`, [`crate::preprocess::IdimOptions::held_force`]).
#[derive(Debug, Clone, Serialize)]
pub struct ForceTiming {
    /// The final held-out RMS force error with the force as recorded, N.
    pub heldout_rms_force_as_recorded: f64,
    /// The final held-out RMS force error of the diagnosis with the force read as held, N.
    pub heldout_rms_force_held: f64,
    /// Held-out delta BIC of the held reading against the recorded one (same parameter count).
    pub delta_bic: f64,
    /// True when the held reading pays (delta BIC below the threshold): rerun with
    /// `--held-force`.
    pub held_pays: bool,
    /// The effects the held reading found.
    pub effects_held: Vec<&'static str>,
    /// Its verdict.
    pub verdict_held: Verdict,
    /// Where the held reading pays: its final estimate minus the final estimate as recorded,
    /// by column name, for the columns both final models have; folded into the final model's
    /// standard errors in quadrature. Empty (and absent from the JSON) otherwise.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub shift: std::collections::BTreeMap<&'static str, f64>,
}

/// The held-out residual that remains.
#[derive(Debug, Clone, Serialize)]
pub struct Remaining {
    /// RMS force error of the final model in sample, N.
    pub estimation_rms_force: f64,
    /// RMS force prediction error of the final model on the held-out data, N.
    pub heldout_rms_force: f64,
    /// Their ratio (1.5 or more: the held-out data holds what the estimation data did not).
    pub ratio: f64,
    /// Whiteness of the final held-out residual.
    pub whiteness: Whiteness,
    /// Residual against velocity: the baseline's (the Coulomb step and the viscous slope) and
    /// the final model's.
    pub versus_velocity: [Binned; 2],
    /// The localization test.
    pub localized: Localized,
}

/// The axis diagnosis report.
#[derive(Debug, Clone, Serialize)]
pub struct AxisReport {
    /// Always `axis`.
    pub mechanism: &'static str,
    /// `effects_found`, `no_significant_effect` or `unexplained_residual` (structure remains
    /// that no catalogue effect explains; the effects found are still listed).
    pub verdict: Verdict,
    /// The paragraph.
    pub summary: String,
    /// The inertia-only model (the ladder's first rung), in the schema both kinds share.
    pub baseline: AxisSection,
    /// The final model's effects, in the order added ([`super::schema::findings`]).
    pub findings: Vec<AxisFinding>,
    /// The final model (the ladder's last rung).
    pub extended: AxisSection,
    /// The effects found, in the order added.
    pub effects: Vec<&'static str>,
    /// The ladder of models, inertia only first.
    pub ladder: Vec<RungReport>,
    /// The final model's parameters (re-simulates with `sc simulate`... as an axis).
    pub parameters: AxisParams,
    /// Every candidate tried at each step with its held-out delta BIC.
    pub candidates: Vec<Tried>,
    /// The reference model's structure fitted, against its values (`--reference`).
    pub reference: Option<Benchmark>,
    /// What remains.
    pub residual: Remaining,
    /// The known force's effect (`--known-force`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub known_force: Option<KnownForce>,
    /// The force read as held over each sample, compared (absent when the diagnosis already
    /// read it so, or with a known force).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_timing: Option<ForceTiming>,
    /// Closed-loop validation and the choice of identification method, when the records'
    /// controller is known ([`super::closed`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<ClosedLoopSection>,
    /// The final rung's derivative sensitivity: the shift of each IDIM-LS estimate with the
    /// cutoff lowered, folded into every rung's standard errors
    /// ([`crate::axis::sensitivity`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub derivative_sensitivity: Option<crate::axis::sensitivity::AxisSensitivity>,
    /// Data and preprocessing.
    pub data: DataInfo,
    /// Notes.
    pub notes: Vec<String>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

/// A rung's name: "inertia only", or "+ viscous_friction + ...".
pub fn rung_label(effects: &[&str]) -> String {
    if effects.is_empty() {
        "inertia only".into()
    } else {
        format!("+ {}", effects.join(" + "))
    }
}

/// Curves for the plots (held-out records).
#[derive(Debug, Clone, Default)]
pub struct AxisCurves {
    /// Time per held-out record, s.
    pub t: Vec<Vec<f64>>,
    /// Measured (preprocessed) force, N.
    pub force: Vec<Vec<f64>>,
    /// Baseline's predicted force, N.
    pub predicted_baseline: Vec<Vec<f64>>,
    /// Final model's predicted force, N.
    pub predicted_final: Vec<Vec<f64>>,
    /// Time of the velocity curves (all prepared samples, at rest too), s.
    pub velocity_t: Vec<Vec<f64>>,
    /// Velocity from preprocessing, m/s.
    pub velocity: Vec<Vec<f64>>,
    /// Final model's simulated velocity, m/s.
    pub velocity_final: Vec<Vec<f64>>,
    /// Baseline residual, N.
    pub residual_baseline: Vec<Vec<f64>>,
    /// Final residual, N.
    pub residual_final: Vec<Vec<f64>>,
    /// Rung labels.
    pub labels: Vec<String>,
    /// Held-out RMS force error per rung, N.
    pub ladder_force_rms: Vec<f64>,
    /// Closed loop (empty without a controller): time of each held-out record's samples, s.
    pub closed_loop_t: Vec<Vec<f64>>,
    /// The measured tracking error q - q_ref there, m.
    pub closed_loop_tracking: Vec<Vec<f64>>,
    /// The final model's simulated tracking error q_s - q_ref, m.
    pub closed_loop_tracking_final: Vec<Vec<f64>>,
    /// The measured force, N (raw, not preprocessed).
    pub closed_loop_force: Vec<Vec<f64>>,
    /// The final model's simulated force in closed loop, N.
    pub closed_loop_force_final: Vec<Vec<f64>>,
}

impl AxisReport {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn assemble(
        data: DataInfo,
        ladder: Vec<RungReport>,
        candidates: Vec<Tried>,
        rungs: &[Rung],
        benchmark: Option<Benchmark>,
        versus_velocity: [Binned; 2],
        whiteness: Whiteness,
        localized: Localized,
        est_rms: f64,
        held_rms: f64,
        notes: Vec<String>,
        elapsed_s: f64,
    ) -> Self {
        let last = rungs.last().expect("baseline present");
        let ratio = held_rms / est_rms;
        let unexplained = localized.localized || ratio >= 1.5;
        let verdict = if unexplained {
            Verdict::UnexplainedResidual
        } else if last.effects.is_empty() {
            Verdict::NoSignificantEffect
        } else {
            Verdict::EffectsFound
        };
        let parameters = ladder
            .last()
            .map(|r| r.parameters.clone())
            .expect("baseline present");
        let mut r = AxisReport {
            mechanism: "axis",
            verdict,
            summary: String::new(),
            baseline: AxisSection::of(&ladder[0]),
            findings: findings(&ladder, &candidates),
            extended: AxisSection::of(ladder.last().expect("baseline present")),
            effects: last.effects.clone(),
            ladder,
            parameters,
            candidates,
            reference: benchmark,
            residual: Remaining {
                estimation_rms_force: est_rms,
                heldout_rms_force: held_rms,
                ratio,
                whiteness,
                versus_velocity,
                localized,
            },
            known_force: None,
            force_timing: None,
            closed_loop: None,
            derivative_sensitivity: None,
            data,
            notes,
            elapsed_s,
        };
        r.summary = summary(&r);
        r
    }
}

/// The paragraph for a person.
pub fn summary(r: &AxisReport) -> String {
    let mut s = String::new();
    let base = &r.ladder[0];
    s.push_str(&format!(
        "Axis diagnosis ({}). The inertia-only model u = m q_dd (m = {:.4}) predicts the held-out force with RMS error {:.3} N",
        r.data.held_out,
        base.parameters.mechanism.m,
        base.heldout_rms_force
    ));
    if let Some(v) = base.heldout_rms_velocity {
        s.push_str(&format!(
            " and, driven by the measured force, its velocity drifts (RMS error {v:.4} m/s)"
        ));
    }
    s.push_str(".\n");
    for rung in &r.ladder[1..] {
        let step = match (rung.added, rung.removed) {
            (_, Some(gone)) => format!("- {gone} (no longer pays)"),
            (Some(new), None) => format!("+ {new}"),
            (None, None) => "?".into(),
        };
        s.push_str(&format!(
            "  {step}: force RMS {:.3} N, velocity RMS {}, held-out delta BIC {:.1}\n",
            rung.heldout_rms_force,
            rung.heldout_rms_velocity
                .map_or("(simulation failed)".into(), |v| format!("{v:.4} m/s")),
            rung.delta_bic.unwrap_or(f64::NAN)
        ));
    }
    let rejected: Vec<String> = {
        // The forward selection's last step (the backward step's trials come after it).
        let forward = r.candidates.iter().filter(|c| !c.removal);
        let step = forward.clone().map(|c| c.step).max().unwrap_or(0);
        forward
            .filter(|c| c.step == step)
            .map(|c| format!("{} ({:+.1})", c.effect, c.delta_bic))
            .collect()
    };
    if !rejected.is_empty() {
        s.push_str(&format!(
            "  Not paying on held-out data (delta BIC): {}.\n",
            rejected.join(", ")
        ));
    }
    if let Some(b) = &r.reference {
        let items: Vec<String> = b
            .parameters
            .iter()
            .map(|(k, c)| {
                format!(
                    "{k} = {:.4} +- {:.4} ({:+.2} % of {})",
                    c.value, c.stderr, c.difference_percent, c.published
                )
            })
            .collect();
        s.push_str(&format!(
            "  The reference model's structure on the estimation data: {}.\n",
            items.join(", ")
        ));
    }
    let l = &r.residual.localized;
    match r.verdict {
        Verdict::UnexplainedResidual => {
            s.push_str(&format!(
                "  Unexplained: the held-out residual ({:.3} N, {:.2}x the in-sample {:.3} N)",
                r.residual.heldout_rms_force, r.residual.ratio, r.residual.estimation_rms_force
            ));
            if l.localized {
                s.push_str(&format!(
                    " is localized: {} of {} windows of {:.0} ms ({:.0} % of the time) carry {:.0} % of it",
                    l.flagged,
                    l.windows,
                    1e3 * l.window_s,
                    100.0 * l.time_fraction,
                    100.0 * l.energy_fraction
                ));
                if let Some(g) = l.median_spacing_s {
                    s.push_str(&format!(", repeating every {g:.3} s"));
                }
                for c in &l.coincides_with {
                    s.push_str(&format!(
                        "; they coincide with the changes of column `{}` ({} of {})",
                        c.column, c.in_flagged, c.changes
                    ));
                }
            }
            s.push_str(". No catalogue effect explains it.\n");
        }
        Verdict::NoSignificantEffect => {
            s.push_str("  No catalogue effect pays: no significant effect.\n")
        }
        Verdict::EffectsFound => s.push_str("  No structured residual remains.\n"),
    }
    s
}

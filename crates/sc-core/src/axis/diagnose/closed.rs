//! Closed-loop validation in the axis diagnosis (issue 17), when the records' controller is
//! known (`--params` or `--reference` with a `"controller"`, and `q_ref` columns):
//!
//! - every rung of the ladder is simulated in closed loop on each record, following the
//!   record's reference under its controller, and its RMS position and force errors against
//!   the measured ones are reported: on the estimation records, and on the held-out data (the
//!   validation records, or the held-out tail of each estimation record's run);
//! - the final model's structure is identified by IDIM-LS, IDIM-IV and DIDIM
//!   ([`crate::axis::closed_loop_id`]) on the estimation data (each record up to its held-out
//!   tail, if one is held out), each judged by the same closed-loop errors on the held-out
//!   data, and one is chosen:
//!   - when the three estimates agree (every pair within 2 combined standard errors,
//!     parameter by parameter), the loop does not bias least squares measurably on these
//!     data, and IDIM-LS (the benchmark's, the simplest) is kept;
//!   - otherwise least squares is taken as biased by the loop, and the closed-loop method with
//!     the smaller held-out closed-loop force error is chosen.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use super::super::closed_loop::ClosedLoopRun;
use super::super::closed_loop_id::{run_record, AxisMethod, ClosedLoopError};
use super::super::controller::Controller;
use super::super::identify::{identify_axis_with, AxisIdentifyOptions};
use super::super::regressor::AxisColumn;
use super::{AxisDiagnoseError, AxisDiagnoseOptions, AxisRecord};

/// A rung's closed-loop errors.
#[derive(Debug, Clone, Serialize)]
pub struct RungClosedLoop {
    /// On each estimation record (its estimation part, when a tail is held out).
    pub estimation: Vec<ClosedLoopError>,
    /// On each held-out record (validation record, or held-out tail).
    pub heldout: Vec<ClosedLoopError>,
}

impl RungClosedLoop {
    /// RMS over the held-out records of the position error, m.
    pub fn heldout_rms_position(&self) -> f64 {
        pooled(self.heldout.iter().map(|e| (e.rms_position, e.samples)))
    }

    /// RMS over the held-out records of the force error, N.
    pub fn heldout_rms_force(&self) -> f64 {
        pooled(self.heldout.iter().map(|e| (e.rms_force, e.samples)))
    }
}

fn pooled(v: impl Iterator<Item = (f64, usize)>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), (r, k)| {
        (s + r * r * k as f64, n + k)
    });
    (s / n.max(1) as f64).sqrt()
}

/// One identification method on the final model's structure.
#[derive(Debug, Clone, Serialize)]
pub struct MethodRow {
    /// `idim-ls`, `idim-iv` or `didim`.
    pub method: &'static str,
    /// Estimates by column name.
    pub estimates: BTreeMap<&'static str, f64>,
    /// Standard errors by column name.
    pub stderr: BTreeMap<&'static str, f64>,
    /// Iterations (IDIM-IV, DIDIM).
    pub iterations: usize,
    /// Whether the iteration converged (IDIM-IV, DIDIM).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    /// Its closed-loop errors on the held-out data.
    pub closed_loop: RungClosedLoop,
    /// Wall time of the identification, s.
    pub elapsed_s: f64,
}

/// The closed-loop section of an axis report.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopSection {
    /// The controller the records were taken under.
    pub controller: Controller,
    /// The record column added to the controller's output, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub added_drive: Option<String>,
    /// The final model's structure by each method.
    pub methods: Vec<MethodRow>,
    /// Whether the three methods' estimates agree within 2 combined standard errors.
    pub estimates_agree: bool,
    /// The method the diagnosis chooses.
    pub chosen: &'static str,
    /// Why.
    pub reason: String,
}

/// The closed-loop errors of a run on a record, split at raw sample `cut` (the held-out tail
/// from `cut` on; `None`: the whole record is held out, or estimation, as `whole_heldout`).
fn split_errors(
    rec: &AxisRecord,
    run: &ClosedLoopRun,
    cut: Option<usize>,
) -> (Option<ClosedLoopError>, Option<ClosedLoopError>) {
    match cut {
        Some(c) => (
            Some(ClosedLoopError::over(rec, run, 0..c)),
            Some(ClosedLoopError::over(rec, run, c..rec.t.len())),
        ),
        None => (Some(ClosedLoopError::over(rec, run, 0..rec.t.len())), None),
    }
}

/// Where the closed loop is judged: the estimation records (with the raw index where each
/// one's held-out tail starts, when a tail is held out) and the validation records.
pub(crate) struct Judged<'r, 'a> {
    pub(crate) estimation: &'r [AxisRecord<'a>],
    pub(crate) tails: Vec<Option<usize>>,
    pub(crate) validation: &'r [AxisRecord<'a>],
    pub(crate) controller: &'r Controller,
    pub(crate) added_drive: Option<&'r str>,
}

impl Judged<'_, '_> {
    /// The closed-loop errors of a model (its columns and coefficients), and the held-out
    /// runs; an error when a simulation fails.
    pub(crate) fn errors(
        &self,
        cols: &[AxisColumn],
        coef: &[f64],
    ) -> Result<(RungClosedLoop, Vec<(usize, ClosedLoopRun)>), AxisDiagnoseError> {
        let mut out = RungClosedLoop {
            estimation: Vec::new(),
            heldout: Vec::new(),
        };
        let mut runs = Vec::new();
        for (rec, cut) in self.estimation.iter().zip(&self.tails) {
            let run = run_record(rec, cols, coef, self.controller, self.added_drive)?;
            let (est, held) = split_errors(rec, &run, *cut);
            out.estimation.extend(est);
            if let (Some(h), Some(c)) = (held, cut) {
                out.heldout.push(h);
                runs.push((*c, run));
            }
        }
        for rec in self.validation {
            let run = run_record(rec, cols, coef, self.controller, self.added_drive)?;
            out.heldout
                .push(ClosedLoopError::over(rec, &run, 0..rec.t.len()));
            runs.push((0, run));
        }
        Ok((out, runs))
    }

    /// The final structure `effects` by the three methods, judged and chosen (module doc).
    pub(crate) fn compare(
        &self,
        effects: &[&'static str],
        opts: &AxisDiagnoseOptions,
    ) -> Result<ClosedLoopSection, AxisDiagnoseError> {
        let effects: Vec<String> = effects.iter().map(|e| e.to_string()).collect();
        // Identified on the estimation data only: each record up to its held-out tail.
        let heads: Vec<AxisRecord> = self
            .estimation
            .iter()
            .zip(&self.tails)
            .map(|(r, cut)| r.head(cut.unwrap_or(r.t.len())))
            .collect();
        // The added drive where the estimation records have it (else none is added there).
        let added = self.added_drive.filter(|name| {
            heads
                .iter()
                .any(|r| r.others.iter().any(|(n, _)| n == name))
        });
        let mut methods = Vec::new();
        for method in [AxisMethod::IdimLs, AxisMethod::IdimIv, AxisMethod::Didim] {
            let started = Instant::now();
            let id_opts = AxisIdentifyOptions {
                idim: opts.idim.clone(),
                method,
                controller: Some(*self.controller),
                added_drive: added.map(String::from),
                // The comparison asks whether the loop biases least squares beyond the
                // scatter of its own fit: IDIM-LS's standard errors without the derivative
                // sensitivity.
                derivative_sensitivity: false,
                ..AxisIdentifyOptions::default()
            };
            let r = identify_axis_with(&heads, &effects, &id_opts)?;
            let elapsed_s = started.elapsed().as_secs_f64();
            let (cols, coef) = super::super::regressor::columns_of(&r.parameters);
            let (closed_loop, _) = self.errors(&cols, &coef)?;
            methods.push(MethodRow {
                method: r.method,
                estimates: r.estimates,
                stderr: r.stderr,
                iterations: r.iterations.len(),
                converged: r.converged,
                closed_loop,
                elapsed_s,
            });
        }
        let agree = methods.iter().enumerate().all(|(i, a)| {
            methods[i + 1..].iter().all(|b| {
                a.estimates.iter().all(|(k, va)| {
                    let (vb, sa, sb) = (b.estimates[k], a.stderr[k], b.stderr[k]);
                    (va - vb).abs() <= 2.0 * sa.hypot(sb)
                })
            })
        });
        let force = |m: &MethodRow| m.closed_loop.heldout_rms_force();
        let (chosen, reason) = if agree {
            (
                "idim-ls",
                format!(
                    "the three estimates agree within 2 combined standard errors, so the loop does \
                     not bias least squares measurably on these data; IDIM-LS, the benchmark's \
                     and the simplest, is kept (held-out closed-loop force errors: {})",
                    listed(&methods, force)
                ),
            )
        } else {
            let best = methods[1..]
                .iter()
                .min_by(|a, b| force(a).total_cmp(&force(b)))
                .expect("two closed-loop methods");
            (
                best.method,
                format!(
                    "the estimates differ by more than 2 combined standard errors, so least \
                     squares is taken as biased by the loop; {} has the smaller held-out \
                     closed-loop force error ({})",
                    best.method.to_uppercase(),
                    listed(&methods, force)
                ),
            )
        };
        Ok(ClosedLoopSection {
            controller: *self.controller,
            added_drive: self.added_drive.map(String::from),
            methods,
            estimates_agree: agree,
            chosen,
            reason,
        })
    }
}

fn listed(methods: &[MethodRow], f: impl Fn(&MethodRow) -> f64) -> String {
    methods
        .iter()
        .map(|m| format!("{} {:.3} N", m.method.to_uppercase(), f(m)))
        .collect::<Vec<_>>()
        .join(", ")
}

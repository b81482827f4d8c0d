//! `sc diagnose --mechanism axis`: what an inertia-only axis model gets wrong on measured data,
//! which catalogue effects explain it, and what each one gains on held-out data (issue 5).
//!
//! 1. **Preprocessing** as the EMPS benchmark documents it (IDIM-LS, [`crate::preprocess`]):
//!    zero-phase Butterworth low-pass of q, central differences, the same filter on the force
//!    (parallel filtering), trimmed edges, decimation. Every choice is in the report.
//! 2. **Held-out data**: the validation records when given (`--validate`, the benchmark's
//!    protocol), else the last `holdout` share of each record.
//! 3. **The ladder** ([`ladder`]): from `u = m q_dd`, forward selection over the axis catalogue
//!    by held-out delta BIC of the force prediction error. Each rung also reports the simulated
//!    velocity error: the model driven open-loop by the measured force on the held-out
//!    records, against the velocity from the preprocessing.
//! 4. **A reference model** (`--reference`, e.g. the EMPS benchmark's published
//!    `u = M q_dd + Fv q_d + Fc sgn(q_d) + f_0`): its structure fitted on the estimation data
//!    with standard errors, compared with its values.
//! 5. **What is left**: whiteness and the residual against velocity (the Coulomb step shows in
//!    the baseline's), and a localization test ([`localized`]): a disturbance outside the
//!    catalogue (the EMPS validation pulses) shows as a residual concentrated in short windows,
//!    named with the record column its windows coincide with. Verdict `unexplained_residual`
//!    then, even when effects were found (they are listed).

pub mod closed;
pub mod ladder;
pub mod localized;
pub mod period;
pub(crate) mod pieces;
pub mod report;
pub mod schema;

use std::time::Instant;

use super::controller::Controller;
use super::fit::{fit, Samples};
use super::params::{AxisParams, AXIS_EFFECTS};
use super::regressor::{columns_of, params_from};
use super::sensitivity;
use crate::diagnose::stats::{binned, delta_bic, quantile_edges, whiteness};
use crate::preprocess::IdimOptions;
use crate::trace::AxisTrace;
pub(crate) use pieces::{prepare, rest_velocity};
use pieces::{simulate_velocity, Piece};
use report::{AxisReport, Benchmark, DataInfo, ForceTiming, KnownForce, RecordInfo, RungReport};

pub use report::AxisCurves;

/// One measured axis record.
#[derive(Debug, Clone)]
pub struct AxisRecord<'a> {
    /// Its name in messages and the report (the file).
    pub name: &'a str,
    /// Time, s.
    pub t: &'a [f64],
    /// Position, m.
    pub q: &'a [f64],
    /// Drive force, N.
    pub u: &'a [f64],
    /// Reference position of the closed loop, m, when recorded (closed-loop validation and
    /// identification need it).
    pub q_ref: Option<&'a [f64]>,
    /// Other numeric columns by name (candidates for a known force).
    pub others: Vec<(&'a str, &'a [f64])>,
}

impl<'a> AxisRecord<'a> {
    /// The first `n` samples (every column cut alike).
    pub fn head(&self, n: usize) -> AxisRecord<'a> {
        let n = n.min(self.t.len());
        AxisRecord {
            name: self.name,
            t: &self.t[..n],
            q: &self.q[..n],
            u: &self.u[..n],
            q_ref: self.q_ref.map(|v| &v[..n.min(v.len())]),
            others: self
                .others
                .iter()
                .map(|(c, v)| (*c, &v[..n.min(v.len())]))
                .collect(),
        }
    }

    /// A record read by [`AxisTrace::read_csv_file`], named `name`.
    pub fn of(name: &'a str, tr: &'a AxisTrace) -> Self {
        AxisRecord {
            name,
            t: &tr.t,
            q: &tr.q,
            u: &tr.u,
            q_ref: tr.q_ref.as_deref(),
            others: tr
                .others
                .iter()
                .map(|(n, v)| (n.as_str(), v.as_slice()))
                .collect(),
        }
    }
}

/// Options of the axis diagnosis.
#[derive(Debug, Clone)]
pub struct AxisDiagnoseOptions {
    /// Preprocessing (defaults: 4th order, 100 Hz, decimation to the cutoff's Nyquist).
    pub idim: IdimOptions,
    /// Held-out share of each record when no validation record is given (0.3).
    pub holdout: f64,
    /// Effects to try (None: the whole axis catalogue).
    pub effects: Option<Vec<String>>,
    /// A record column to add to the drive as a known force on the axis, N (`--known-force`).
    pub known_force: Option<String>,
    /// Most effects to add (5).
    pub max_effects: usize,
    /// Held-out delta BIC an effect must beat (-10).
    pub threshold: f64,
    /// Window of the localization test, s (0.025).
    pub window_s: f64,
    /// Samples with |q_d| below this, m/s, are left out of the fits and scores: at rest static
    /// friction holds the axis with any force up to f_c, so the equation has no single value
    /// there (IDIM practice). None: 1 % of the largest |q_d| of the estimation records.
    pub rest_velocity: Option<f64>,
    /// A reference model whose structure is fitted on the estimation data and compared with
    /// its values parameter by parameter (e.g. the EMPS benchmark's published model).
    pub reference: Option<AxisParams>,
    /// The records' position controller: with it (and `q_ref` columns) every rung is also
    /// judged in closed loop, and the final structure is identified by IDIM-LS, IDIM-IV and
    /// DIDIM ([`closed`]).
    pub controller: Option<Controller>,
    /// A record column added to the controller's output, in its drive units (EMPS: `pulses`).
    pub added_drive: Option<String>,
}

impl Default for AxisDiagnoseOptions {
    fn default() -> Self {
        AxisDiagnoseOptions {
            idim: IdimOptions::default(),
            holdout: 0.3,
            effects: None,
            known_force: None,
            max_effects: 5,
            threshold: -10.0,
            window_s: 0.025,
            rest_velocity: None,
            reference: None,
            controller: None,
            added_drive: None,
        }
    }
}

/// A failed axis diagnosis (bad option or data).
#[derive(Debug, thiserror::Error)]
pub enum AxisDiagnoseError {
    /// An option is out of range.
    #[error("invalid option `{option}`: {reason}")]
    Option {
        /// The option.
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Preprocessing failed on a record.
    #[error("{record}: {source}")]
    Preprocess {
        /// The record.
        record: String,
        /// The cause.
        #[source]
        source: crate::preprocess::PreprocessError,
    },
    /// Too little data to fit.
    #[error("cannot fit the axis model: {0}")]
    TooFew(String),
    /// A closed-loop simulation failed (an unstable loop, or an estimate that is no model).
    #[error("{record}: the closed-loop simulation failed: {reason}")]
    Simulation {
        /// The record.
        record: String,
        /// What failed.
        reason: String,
    },
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Run the axis diagnosis on estimation records, judged on `validation` records when given.
pub fn diagnose_axis(
    estimation: &[AxisRecord],
    validation: Option<&[AxisRecord]>,
    opts: &AxisDiagnoseOptions,
) -> Result<(AxisReport, AxisCurves), AxisDiagnoseError> {
    let started = Instant::now();
    let allowed: Vec<&'static str> = match &opts.effects {
        None => AXIS_EFFECTS.to_vec(),
        Some(list) => {
            let mut out = Vec::new();
            for id in list {
                match AXIS_EFFECTS.iter().find(|e| *e == id) {
                    Some(e) => out.push(*e),
                    None => {
                        return Err(AxisDiagnoseError::Option {
                            option: "effects",
                            reason: format!(
                                "`{id}` is not an axis effect (one of {})",
                                AXIS_EFFECTS.join(", ")
                            ),
                        })
                    }
                }
            }
            out
        }
    };
    if !(opts.holdout > 0.0 && opts.holdout < 0.9) {
        return Err(AxisDiagnoseError::Option {
            option: "holdout",
            reason: format!("{} must be in (0, 0.9)", opts.holdout),
        });
    }
    if estimation.is_empty() {
        return Err(AxisDiagnoseError::TooFew("no estimation record".into()));
    }
    let mut notes = Vec::new();
    let mut prepared = Vec::new();
    for rec in estimation {
        prepared.push(prepare(rec, opts, &mut notes)?);
    }
    let rest = rest_velocity(opts.rest_velocity, &prepared)?;
    let mut est = Vec::new();
    let mut held = Vec::new();
    // The raw index where each estimation record's held-out tail starts (closed loop).
    let mut tails = Vec::new();
    let mut info = DataInfo {
        rest_velocity: rest,
        ..DataInfo::default()
    };
    for (rec, p) in estimation.iter().zip(prepared) {
        info.estimation.push(RecordInfo {
            file: rec.name.to_string(),
            samples: rec.t.len(),
            prepared: p.prep.t.len(),
        });
        let n = p.prep.t.len();
        if validation.is_none() {
            let cut = ((1.0 - opts.holdout) * n as f64).round() as usize;
            if cut < 20 || n - cut < 20 {
                return Err(AxisDiagnoseError::TooFew(format!(
                    "{}: {n} preprocessed samples, too few to hold out a share",
                    rec.name
                )));
            }
            tails.push(Some(p.prep.index[cut]));
            held.push(p.split(cut..n, rest));
            est.push(p.split(0..cut, rest));
        } else {
            tails.push(None);
            est.push(p.split(0..n, rest));
        }
    }
    info.preprocessing = Some(est[0].prep.report.clone());
    if let Some(val) = validation {
        for rec in val {
            let p = prepare(rec, opts, &mut notes)?;
            info.validation.push(RecordInfo {
                file: rec.name.to_string(),
                samples: rec.t.len(),
                prepared: p.prep.t.len(),
            });
            let n = p.prep.t.len();
            held.push(p.split(0..n, rest));
        }
        info.held_out = "validation records".into();
    } else {
        info.held_out = format!("last {:.0} % of each record", 100.0 * opts.holdout);
    }
    let moving: usize = est.iter().chain(&held).map(|p| p.moving.t.len()).sum();
    let all: usize = est.iter().chain(&held).map(|p| p.prep.t.len()).sum();
    if all > moving {
        notes.push(format!(
            "{} of {all} preprocessed samples are at rest (|q_d| < {rest:.3e} m/s) and left out of the fits and scores",
            all - moving
        ));
    }
    info.known_force = opts.known_force.clone();
    let est_s: Vec<Samples> = est.iter().map(Piece::samples).collect();
    let held_s: Vec<Samples> = held.iter().map(Piece::samples).collect();
    let (mut rungs, tried, _) =
        ladder::forward(&allowed, &est_s, &held_s, opts.max_effects, opts.threshold).ok_or_else(
            || {
                AxisDiagnoseError::TooFew(
                    "fewer samples than parameters in the estimation data".into(),
                )
            },
        )?;

    // Every rung's standard errors with the derivative sensitivity (after the selection, which
    // does not use them), the final rung's shift reported.
    let alt = {
        let used: Vec<_> = est.iter().map(|p| &p.prep.report).collect();
        let like: Vec<_> = est.iter().map(|p| &p.moving).collect();
        sensitivity::alternate(estimation, &used, &like, opts)
    };
    let mut derivative_sensitivity = None;
    if let Some(alt) = &alt {
        let n = rungs.len();
        for (i, r) in rungs.iter_mut().enumerate() {
            let widened = sensitivity::apply(alt, &r.cols, &r.fit.coef, &mut r.fit.stderr);
            if let (Some((sens, note)), true) = (widened, i + 1 == n) {
                notes.extend(note);
                derivative_sensitivity = Some(sens);
            }
        }
    }

    // Each rung's report, with the simulated velocity error on the held-out records.
    let mut ladder_out = Vec::new();
    let mut velocity_curves = Vec::new();
    for (i, r) in rungs.iter().enumerate() {
        let params = params_from(&r.cols, &r.fit.coef);
        let mut err = Vec::new();
        let mut sims = Vec::new();
        let mut failed = params.validate().is_err();
        for h in &held {
            let sim = if failed {
                None
            } else {
                simulate_velocity(
                    &params,
                    &h.raw_t,
                    &h.raw_u,
                    &h.at,
                    h.prep.q[0],
                    h.prep.qd[0],
                )
            };
            match sim {
                Some(v) => {
                    err.extend(v.iter().zip(&h.prep.qd).map(|(a, b)| a - b));
                    sims.push(v);
                }
                None => failed = true,
            }
        }
        let prev = i.checked_sub(1).map(|j| &rungs[j]);
        ladder_out.push(RungReport::new(
            i,
            r,
            prev,
            &params,
            (!failed).then(|| rms(&err)),
        ));
        velocity_curves.push(sims);
    }

    // Closed loop: every rung under the records' controller, the final one's runs kept.
    let mut closed_runs = Vec::new();
    let judged = opts.controller.as_ref().and_then(|ctrl| {
        let val = validation.unwrap_or(&[]);
        match estimation.iter().chain(val).find(|r| r.q_ref.is_none()) {
            Some(r) => {
                notes.push(format!(
                    "{}: no `q_ref` column, so no closed-loop validation",
                    r.name
                ));
                None
            }
            None => Some(closed::Judged {
                estimation,
                tails: tails.clone(),
                validation: val,
                controller: ctrl,
                added_drive: opts.added_drive.as_deref(),
            }),
        }
    });
    if judged.is_some() {
        let all: Vec<&AxisRecord> = estimation.iter().chain(validation.unwrap_or(&[])).collect();
        crate::axis::closed_loop_id::check_added_drive(
            &all,
            opts.added_drive.as_deref(),
            &mut notes,
        )?;
    }
    if let Some(j) = &judged {
        for (out, r) in ladder_out.iter_mut().zip(&rungs) {
            match j.errors(&r.cols, &r.fit.coef) {
                Ok((errors, runs)) => {
                    out.closed_loop = Some(errors);
                    closed_runs = runs;
                }
                Err(e) => {
                    notes.push(format!("rung {}: {e}", out.rung));
                    closed_runs.clear();
                }
            }
        }
    }

    // The reference model's structure on the estimation data.
    let benchmark = opts.reference.as_ref().and_then(|r| {
        let (cols, values) = columns_of(r);
        fit(&est_s, &cols).ok().map(|mut f| {
            if let Some(alt) = &alt {
                sensitivity::apply(alt, &cols, &f.coef, &mut f.stderr);
            }
            Benchmark::new(&f, &values, &held_s)
        })
    });

    // Residual analysis on the held-out records: baseline and final.
    let base = &rungs[0];
    let last = rungs.last().expect("baseline present");
    let resid = |r: &ladder::Rung, pieces: &[Samples]| -> Vec<Vec<f64>> {
        pieces
            .iter()
            .map(|p| p.residual(&r.cols, &r.fit.coef))
            .collect()
    };
    let held_base = resid(base, &held_s);
    let held_last = resid(last, &held_s);
    let est_last = resid(last, &est_s);
    let flat = |v: &[Vec<f64>]| v.concat();
    let qd_all: Vec<f64> = held.iter().flat_map(|h| h.moving.qd.clone()).collect();
    let edges = quantile_edges(&qd_all, 12);
    let n_eff_base = crate::diagnose::stats::effective_samples(&flat(&held_base));
    let n_eff_last = crate::diagnose::stats::effective_samples(&flat(&held_last));
    let vs_velocity = [
        binned(
            "velocity (m/s)",
            &qd_all,
            &flat(&held_base),
            &edges,
            n_eff_base,
        ),
        binned(
            "velocity (m/s)",
            &qd_all,
            &flat(&held_last),
            &edges,
            n_eff_last,
        ),
    ];
    let dt = est[0].prep.t.get(1).map_or(1.0, |t1| t1 - est[0].prep.t[0]);
    let loc = localized::test(
        &est_last,
        &held
            .iter()
            .zip(&held_last)
            .map(|(h, r)| (h.moving.t.clone(), r.clone()))
            .collect::<Vec<_>>(),
        &held
            .iter()
            .map(|h| h.moving.others.clone())
            .collect::<Vec<_>>(),
        dt,
        opts.window_s,
    );
    let white = whiteness(&flat(&held_last), 20);
    let est_rms = rms(&flat(&est_last));
    let held_rms = last.held_rms();
    // With a known force: the same diagnosis without it, for comparison.
    let known = match &opts.known_force {
        Some(name) => {
            let plain = AxisDiagnoseOptions {
                known_force: None,
                controller: None,
                ..opts.clone()
            };
            let (other, _) = diagnose_axis(estimation, validation, &plain)?;
            Some(KnownForce {
                column: name.clone(),
                heldout_rms_force_with: held_rms,
                heldout_rms_force_without: other.residual.heldout_rms_force,
                effects_without: other.effects,
                verdict_without: other.verdict,
            })
        }
        None => None,
    };
    let mut report = AxisReport::assemble(
        info,
        ladder_out,
        tried,
        &rungs,
        benchmark,
        vs_velocity,
        white,
        loc,
        est_rms,
        held_rms,
        notes,
        started.elapsed().as_secs_f64(),
    );
    report.derivative_sensitivity = derivative_sensitivity;
    if let Some(k) = known {
        report.summary.push_str(&format!(
            "  Known force `{}` added to the drive: the final held-out force error is {:.3} N with it, {:.3} N without it (effects then: {}; {}): {}.\n",
            k.column,
            k.heldout_rms_force_with,
            k.heldout_rms_force_without,
            k.effects_without.join(", "),
            k.verdict_without.as_str(),
            if k.heldout_rms_force_with < k.heldout_rms_force_without {
                "it explains part of the residual"
            } else {
                "as a force on the axis it does not explain the residual"
            }
        ));
        report.known_force = Some(k);
    }
    // The force's timing: the same diagnosis with the force read as held over each sample
    // period (a digital controller's zero-order hold), which the acceleration stencil sees half
    // a sample late. Compared on the final models' held-out errors.
    if !opts.idim.held_force && opts.known_force.is_none() {
        let mut held_opts = opts.clone();
        held_opts.idim.held_force = true;
        held_opts.controller = None;
        let (held, _) = diagnose_axis(estimation, validation, &held_opts)?;
        let n_eff = held.ladder.last().map_or(0.0, |r| r.n_eff);
        let d = delta_bic(
            held_rms * held_rms,
            held.residual.heldout_rms_force.powi(2),
            0.0,
            n_eff,
        );
        let mut timing = ForceTiming {
            heldout_rms_force_as_recorded: held_rms,
            heldout_rms_force_held: held.residual.heldout_rms_force,
            delta_bic: d,
            held_pays: d < opts.threshold,
            effects_held: held.effects,
            verdict_held: held.verdict,
            shift: std::collections::BTreeMap::new(),
        };
        // Where the held reading pays, the data say the estimates as recorded carry the
        // half-sample timing error it removes: the final model's standard errors (and its
        // findings') include the shift of every estimate the two readings share.
        if let (true, Some(last), Some(other)) = (
            timing.held_pays,
            report.ladder.last_mut(),
            held.ladder.last(),
        ) {
            for (name, se) in last.stderr.iter_mut() {
                if let (Some(a), Some(b)) = (last.estimates.get(name), other.estimates.get(name)) {
                    *se = se.hypot(b - a);
                    timing.shift.insert(*name, b - a);
                }
            }
            report.findings = schema::findings(&report.ladder, &report.candidates);
        }
        report.summary.push_str(&format!(
            "  Force timing: read as held over each sample (--held-force), the final held-out force error is {:.3} N against {:.3} N as recorded (delta BIC {:+.1}; effects then: {}; {}): {}.\n",
            timing.heldout_rms_force_held,
            timing.heldout_rms_force_as_recorded,
            timing.delta_bic,
            timing.effects_held.join(", "),
            timing.verdict_held.as_str(),
            if timing.held_pays {
                "the force was probably held; rerun with --held-force (the final standard \
                 errors include the shift of each estimate between the two readings)"
            } else {
                "no sign of a held force"
            }
        ));
        report.force_timing = Some(timing);
    }
    if let Some(j) = &judged {
        match j.compare(&report.effects, opts) {
            Ok(section) => {
                report.summary.push_str(&closed_summary(&report, &section));
                report.closed_loop = Some(section);
            }
            Err(e) => report
                .notes
                .push(format!("closed loop: the method comparison failed: {e}")),
        }
    }
    // Wall time of everything, the comparison runs included.
    report.elapsed_s = started.elapsed().as_secs_f64();
    let curves = AxisCurves {
        t: held.iter().map(|h| h.moving.t.clone()).collect(),
        force: held.iter().map(|h| h.moving.u.clone()).collect(),
        predicted_baseline: held
            .iter()
            .zip(&held_base)
            .map(|(h, r)| h.moving.u.iter().zip(r).map(|(u, e)| u - e).collect())
            .collect(),
        predicted_final: held
            .iter()
            .zip(&held_last)
            .map(|(h, r)| h.moving.u.iter().zip(r).map(|(u, e)| u - e).collect())
            .collect(),
        velocity_t: held.iter().map(|h| h.prep.t.clone()).collect(),
        velocity: held.iter().map(|h| h.prep.qd.clone()).collect(),
        velocity_final: velocity_curves.last().cloned().unwrap_or_default(),
        residual_baseline: held_base,
        residual_final: held_last,
        labels: rungs
            .iter()
            .map(|r| report::rung_label(&r.effects))
            .collect(),
        ladder_force_rms: rungs.iter().map(|r| r.held_rms()).collect(),
        ..AxisCurves::default()
    };
    let mut curves = curves;
    // The held-out records in the order of their runs: estimation tails, then validation.
    let held_records = estimation
        .iter()
        .zip(&tails)
        .filter(|(_, cut)| cut.is_some())
        .map(|(r, _)| r)
        .chain(validation.unwrap_or(&[]));
    for (rec, (from, run)) in held_records.zip(&closed_runs) {
        let from = *from;
        let q_ref = rec.q_ref.unwrap_or(rec.q);
        let tail = |v: &[f64]| v[from..].to_vec();
        let tracking = |q: &[f64]| -> Vec<f64> {
            q[from..]
                .iter()
                .zip(&q_ref[from..])
                .map(|(q, r)| q - r)
                .collect()
        };
        curves.closed_loop_t.push(tail(rec.t));
        curves.closed_loop_tracking.push(tracking(rec.q));
        curves.closed_loop_tracking_final.push(tracking(&run.q));
        curves.closed_loop_force.push(tail(rec.u));
        curves.closed_loop_force_final.push(tail(&run.u));
    }
    Ok((report, curves))
}

/// The summary's closed-loop paragraph.
fn closed_summary(report: &AxisReport, s: &closed::ClosedLoopSection) -> String {
    let mut out = String::new();
    if let Some(cl) = report.ladder.last().and_then(|r| r.closed_loop.as_ref()) {
        let track = cl
            .heldout
            .iter()
            .map(|e| e.tracking_rms)
            .fold(0.0, f64::max);
        out.push_str(&format!(
            "  Closed loop ({} controller): the final model, following the held-out reference, \
             misses the measured position by {:.3e} m RMS (the loop's own tracking error is \
             {track:.3e} m) and the force by {:.3} N RMS.\n",
            s.controller.kind.name(),
            cl.heldout_rms_position(),
            cl.heldout_rms_force(),
        ));
    }
    out.push_str(&format!(
        "  Identification method: {} chosen: {}.\n",
        s.chosen.to_uppercase(),
        s.reason
    ));
    out
}

//! The diagnosis pipeline (module documentation of [`super`]).

use std::time::Instant;

use super::candidates::{all, all_columns, Candidate};
use super::curves::{Curves, HoldoutCurves};
use super::design::Design;
use super::forward::{forward, Context, Fitted, Selection};
use super::holdout::{equation_residuals, Prediction};
use super::pieces::{split, whole, Piece};
use super::refine::{
    channels, effect_parameters, effect_value, jackknife, knobs, residuals, windows,
};
use super::report::{self, Criterion, Finding, Gain, Report, RivalFit, Verdict};
use super::sections::{measurements, replica, section};
use super::select::{Problem, CONFOUND_MARGIN, THRESHOLD};
use super::separate::{likeness, propose};
use super::stats::{autocorrelation_time, effective_samples};
use super::{DiagnoseError, DiagnoseOptions};
use crate::effects::catalogue::catalogue;
use crate::experiment::Noise;
use crate::identify::data::linear_columns;
use crate::identify::job::Intersample;
use crate::identify::{identify, EquationData, Param};
use crate::params::Params;
use crate::trace::Trace;

/// The candidates to try: the allowed ones, minus effects the template already knows and
/// those the baseline already fits (c_d when free).
fn candidates(
    opts: &DiagnoseOptions,
    template: &Params,
    notes: &mut Vec<String>,
) -> Result<Vec<Candidate>, DiagnoseError> {
    let ids: Vec<&str> = catalogue().iter().map(|e| e.id).collect();
    if let Some(list) = &opts.effects {
        for id in list {
            if !ids.contains(&id.as_str()) {
                return Err(DiagnoseError::Option(format!(
                    "--effects: unknown effect `{id}` (known: {})",
                    ids.join(", ")
                )));
            }
        }
    }
    let known = template.effects.identifiers();
    let base_cols = linear_columns(&opts.free.free);
    let mut out = Vec::new();
    for c in all() {
        if opts
            .effects
            .as_ref()
            .is_some_and(|l| !l.iter().any(|id| id == c.id))
        {
            continue;
        }
        if known.contains(&c.id) {
            if c.k.is_none_or(|k| k == 1) {
                notes.push(format!(
                    "{} is in the known parameters (--params): kept as given, not searched",
                    c.id
                ));
            }
            continue;
        }
        if c.columns.iter().any(|col| base_cols.contains(col)) {
            notes.push(format!("{} is fitted by the baseline (free)", c.id));
            continue;
        }
        out.push(c);
    }
    Ok(out)
}

/// The data's own limits for a designed experiment: the largest |iq| (`level`, A), the
/// largest |omega| (rad/s), the duration (s) and the sample period (s) of the pieces.
fn data_limits(est: &[Piece], held: &[Piece], level: f64) -> (f64, f64, f64, f64) {
    let mut speed = 0.0f64;
    let mut duration = 0.0;
    let mut dt = None;
    for p in est.iter().chain(held) {
        let tr = &p.trace;
        if let Some(w) = &tr.omega {
            speed = w.iter().fold(speed, |a, v| a.max(v.abs()));
        }
        let n = tr.len();
        if n >= 2 {
            let step = (tr.t[n - 1] - tr.t[0]) / (n - 1) as f64;
            dt.get_or_insert(step);
            duration += step * n as f64;
        }
    }
    (level, speed, duration, dt.unwrap_or(1e-3))
}

/// Run the diagnosis.
pub fn run(
    estimation: &[(String, Trace)],
    validation: &[(String, Trace)],
    template: &Params,
    opts: &DiagnoseOptions,
    reading: Intersample,
) -> Result<(Report, Curves), DiagnoseError> {
    let start = Instant::now();
    template.validate()?;
    if estimation.is_empty() {
        return Err(DiagnoseError::Data("no estimation trace given".into()));
    }
    for (name, trace) in estimation.iter().chain(validation) {
        crate::trace::limits::check_simulable(&trace.t, "the diagnosis")
            .map_err(|why| DiagnoseError::Data(format!("{name}: {why}")))?;
    }
    let mut notes = Vec::new();
    let cands = candidates(opts, template, &mut notes)?;
    let (mut est, mut held) = if validation.is_empty() {
        split(estimation, opts.holdout)?
    } else {
        (whole(estimation)?, whole(validation)?)
    };
    for p in est.iter_mut().chain(held.iter_mut()) {
        p.reading = reading;
    }

    // a. The baseline, by equation error.
    let named: Vec<(&str, &Trace)> = est.iter().map(|p| (p.name.as_str(), &p.trace)).collect();
    let data = EquationData::new(&named, template)?;
    let fit = identify(&data, &opts.free, &opts.method, |_| true)?;
    let base_cols = linear_columns(&opts.free.free);
    let columns = all_columns(&base_cols);
    let invalid = || DiagnoseError::Data("the baseline is not a valid mechanism".into());
    let est_d = Design::new(&fit.params, &est, &columns).ok_or_else(invalid)?;
    let held_d = Design::new(&fit.params, &held, &columns).ok_or_else(invalid)?;
    let base: Vec<(Param, usize)> = opts
        .free
        .free
        .iter()
        .filter_map(|p| p.column().and_then(|c| est_d.index(c)).map(|j| (*p, j)))
        .collect();
    let problem = Problem {
        template: &fit.params,
        est: &est_d,
        held: &held_d,
        base,
        known_lag: template.effects.current_lag.map(|e| e.t_c),
    };
    let est_windows = windows(&est);
    let held_windows = windows(&held);
    let est_ch = channels(&est_windows);
    let held_ch = channels(&held_windows);
    let n_eff = noise_samples(&fit.params, &held, &est).ok_or_else(|| {
        DiagnoseError::Data("the baseline cannot be simulated on the held-out data".into())
    })?;
    let ctx = Context {
        problem: &problem,
        free: &opts.free,
        est: &est_ch,
        held_windows: &held_ch,
        held: &held,
        refine: opts.refine,
        n_eff,
        nominal: template,
        fitted: Default::default(),
    };
    let baseline = problem
        .fit(&[])
        .ok()
        .and_then(|m| ctx.finish(m))
        .ok_or_else(|| DiagnoseError::Data("the baseline cannot be simulated".into()))?;

    // c. Forward selection.
    let Selection {
        baseline,
        current,
        steps,
        ladder,
        bars,
        notes: more,
    } = forward(&ctx, baseline, cands, opts.max_effects);
    notes.extend(more);
    let final_bic = current.in_sample_bic(ctx.est_samples(&current));
    let level = est
        .iter()
        .flat_map(|p| p.trace.iq.iter())
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let base_idx: Vec<usize> = problem.base.iter().map(|(_, j)| *j).collect();
    // Standard errors of the extended model: the larger of the Gauss-Newton and the
    // delete-one-window jackknife figures.
    let mut ext_stderr = current.stderr.clone();
    if opts.refine {
        let ks = knobs(&opts.free, &current.ls.selected, template.theta_offset);
        if let Some(jk) = jackknife(&current.params, &ks, &opts.free, &est_ch) {
            for (k, v) in jk {
                let e = ext_stderr.entry(k).or_insert(0.0);
                *e = e.max(v);
            }
        }
    }
    let findings: Vec<Finding> = steps
        .iter()
        .zip(&current.ls.estimates)
        .map(|(s, est_ls)| {
            let mut parameters = est_ls.values.clone();
            let mut stderr = est_ls.stderr.clone();
            for (key, v) in parameters.iter_mut() {
                if let Some(x) = effect_value(&current.params, s.leader.id, key) {
                    *v = x;
                }
                if let Some(e) = ext_stderr.get(&format!("{}.{key}", s.leader.id)) {
                    stderr.insert(key.clone(), *e);
                }
            }
            let after = &s.fitted.score;
            Finding {
                effect: s.leader.id.into(),
                parameters,
                stderr,
                gain: Gain {
                    omega_rms_before: s.before.omega_rms,
                    omega_rms_after: after.omega_rms,
                    theta_rms_before: s.before.theta_rms,
                    theta_rms_after: after.theta_rms,
                    fit_percent_before: s.before.fit_percent,
                    fit_percent_after: after.fit_percent,
                    delta_bic: s.delta_bic.0,
                    effective_samples: s.delta_bic.1,
                    delta_bic_output: s.delta_bic_output,
                    delta_bic_output_structured: None,
                },
                confounded_with: s.confounded.iter().map(|c| c.id.to_string()).collect(),
                ranked_by: s.ranked_by.into(),
                separation: None,
                rivals: s
                    .rival_models
                    .iter()
                    .map(|(c, p)| RivalFit {
                        effect: c.id.into(),
                        parameters: effect_parameters(p, c.id),
                    })
                    .collect(),
            }
        })
        .collect();

    // b, d. What each model gets wrong on the held-out data.
    // The output-error test judges models fitted by output error (with refinement off, the
    // least-squares fit's own bias would count as structure), on their held-out output errors.
    let held_ms = |f: &Fitted| {
        (opts.refine && !f.held.is_empty())
            .then(|| f.held.iter().map(|v| v * v).sum::<f64>() / f.held.len() as f64)
    };
    let (base_section, base_preds) = section(&baseline.params, &held, &est, held_ms(&baseline));
    let (ext_section, ext_preds) = section(&current.params, &held, &est, held_ms(&current));
    // For each confounded group: the input that would separate it, designed within the
    // data's own limits in the noise the extended model leaves.
    let mut findings = findings;
    let limits = data_limits(&est, &held, level);
    let tests = &ext_section.residual_tests;
    let held_n: usize = held.iter().map(|p| p.trace.len()).sum();
    let noise = Noise {
        equation_rms: tests.equation_rms,
        effective_fraction: (tests.effective_samples / held_n.max(1) as f64).clamp(1e-6, 1.0),
    };
    for (f, s) in findings.iter_mut().zip(&steps) {
        let Some(other) = s.confounded.first() else {
            continue;
        };
        let t_c = s.fitted.ls.subset.t_c.unwrap_or(2e-3);
        let here = likeness(&est_d, &base_idx, &s.leader, other, t_c);
        let rivals: Vec<(Candidate, Option<Params>)> = s
            .confounded
            .iter()
            .map(|c| {
                let model = s
                    .rival_models
                    .iter()
                    .find(|(r, _)| r == c)
                    .map(|(_, p)| p.clone());
                (c.clone(), model)
            })
            .collect();
        f.separation = propose(
            (&s.leader, &current.params),
            &rivals,
            &base_cols,
            limits,
            noise,
            tests.measurement,
            here,
        );
    }
    // A structured residual that the extended model leaves is reported as such, and then no
    // effect is named as a cause: each one the selection added improves the fit, but with
    // something outside the catalogue at work it may as well be the catalogue's nearest match
    // to it. They are listed as partial findings, each with its evidence re-judged on that
    // residual (its structure counted as correlated error).
    let mut partial_findings = Vec::new();
    let verdict = if !findings.is_empty() {
        if report::unexplained(&ext_section.residual_tests) {
            if opts.refine && !current.held.is_empty() {
                let n_s = effective_samples(&current.held);
                for (f, step) in findings.iter_mut().zip(&steps) {
                    f.gain.delta_bic_output_structured = Some(report::structured_evidence(
                        f.gain.delta_bic_output,
                        step.leader.dof() as f64,
                        ctx.n_eff.1,
                        n_s,
                    ));
                }
            }
            partial_findings = std::mem::take(&mut findings);
            Verdict::UnexplainedResidual
        } else {
            Verdict::EffectsFound
        }
    } else if report::unexplained(&base_section.residual_tests) {
        Verdict::UnexplainedResidual
    } else {
        Verdict::NoSignificantEffect
    };
    let holdout_curves = curves_of(
        &held,
        &baseline.params,
        &current.params,
        &base_preds,
        &ext_preds,
    );
    let data = est
        .iter()
        .map(|p| ("estimation", p))
        .chain(held.iter().map(|p| ("holdout", p)))
        .map(|(role, p)| report::Piece {
            name: p.name.clone(),
            role,
            samples: p.trace.len(),
            span_s: (p.trace.t[0], *p.trace.t.last().expect("non-empty")),
            iq_abs_max: p.trace.iq.iter().fold(0.0f64, |a, v| a.max(v.abs())),
            omega_abs_max: p
                .trace
                .omega
                .as_ref()
                .map(|w| w.iter().fold(0.0f64, |a, v| a.max(v.abs()))),
            omega_measured: p.omega_measured,
            intersample: p.reading.name(),
            notes: p.notes.clone(),
        })
        .collect();
    let mut rep = Report {
        mechanism: "slider_crank",
        free: opts
            .free
            .free
            .iter()
            .map(|p| p.name().to_string())
            .collect(),
        baseline: base_section,
        findings,
        partial_findings,
        residual: ext_section.residual_tests.clone(),
        extended: ext_section,
        verdict,
        summary: String::new(),
        candidates: ladder,
        criterion: Criterion {
            statement: format!(
                "the likelihood of what was measured: each model is refined by output error on \
                 the estimation data (theta, and omega where measured, simulated window by \
                 window of {} s from initial states estimated with the parameters: multiple \
                 shooting) and judged on the held-out windows (their states fitted, the model \
                 fixed) by delta BIC = n_eff ln(SSE_new / SSE_old) + delta_k ln(n_eff), n_eff \
                 the held-out residual count over the autocorrelation time of the residual the \
                 baseline leaves on its own replica (measurement noise through the same \
                 processing). The {} candidates with the best held-out equation-error delta \
                 BIC (below {}) are refined; one is selected when it pays below {THRESHOLD}, \
                 lowers the held-out output error by at least {:.0} % and its size lies 2 \
                 standard errors from zero. Candidates within {CONFOUND_MARGIN} of the best, \
                 or whose columns are alike on this data (canonical correlation >= {}), that \
                 add nothing on top of it by the same criterion are confounded with it. With \
                 two or more effects, a backward step drops any whose return no longer pays",
                crate::identify::refine::SEGMENT_S,
                super::forward::SHORTLIST,
                super::forward::SCREEN,
                100.0 * super::forward::MIN_RELATIVE_GAIN,
                super::forward::ALIKE
            ),
            threshold: THRESHOLD,
            confound_margin: CONFOUND_MARGIN,
        },
        data,
        notes,
        encoder_zero: opts.refine.then(|| report::EncoderZero {
            theta_offset_rad: current.params.theta_offset,
            stderr_rad: ext_stderr
                .get(super::refine::THETA_OFFSET)
                .copied()
                .unwrap_or(f64::NAN),
        }),
        elapsed_s: 0.0,
        final_bic,
    };
    rep.summary = report::summary(&rep);
    rep.elapsed_s = start.elapsed().as_secs_f64();
    Ok((
        rep,
        Curves {
            holdout: holdout_curves,
            candidates: bars,
            threshold: THRESHOLD,
        },
    ))
}

/// Effective held-out samples of the equation error and of the output error: the sample
/// counts over the autocorrelation times of the residuals `params` leaves on a replica of the
/// held-out data made by itself (noise only, through the same processing).
fn noise_samples(params: &Params, held: &[Piece], est: &[Piece]) -> Option<(f64, f64)> {
    let rep = replica(params, held, &measurements(params, held, est), 1)?;
    let eq = equation_residuals(params, &rep)?;
    let wins = windows(&rep);
    let oe = residuals(params, &channels(&wins))?;
    let n_eq = equation_residuals(params, held)?.len() as f64;
    let n_oe = residuals(params, &channels(&windows(held)))?.len() as f64;
    Some((
        (n_eq / autocorrelation_time(&eq)).max(1.0),
        (n_oe / autocorrelation_time(&oe)).max(1.0),
    ))
}

type Preds = [Prediction];

fn curves_of(
    held: &[Piece],
    baseline: &Params,
    extended: &Params,
    base_preds: &Preds,
    ext_preds: &Preds,
) -> Vec<HoldoutCurves> {
    let mut out = Vec::new();
    let mut at = 0;
    let nan_all = vec![f64::NAN; held.iter().map(|p| p.trace.len()).sum()];
    let rb = equation_residuals(baseline, held).unwrap_or_else(|| nan_all.clone());
    let re = equation_residuals(extended, held).unwrap_or(nan_all);
    for (k, p) in held.iter().enumerate() {
        let tr = &p.trace;
        let n = tr.len();
        let nan = vec![f64::NAN; n];
        let pick = |v: &Preds, which: usize| {
            v[k].as_ref()
                .map(|(th, w)| if which == 0 { th.clone() } else { w.clone() })
                .unwrap_or_else(|| nan.clone())
        };
        out.push(HoldoutCurves {
            name: p.name.clone(),
            t: tr.t.clone(),
            theta_measured: tr.theta.clone(),
            theta_baseline: pick(base_preds, 0),
            theta_extended: pick(ext_preds, 0),
            omega_measured: tr.omega.clone().unwrap_or_else(|| nan.clone()),
            omega_baseline: pick(base_preds, 1),
            omega_extended: pick(ext_preds, 1),
            residual_t: tr.t.clone(),
            residual_angle: tr
                .theta
                .iter()
                .map(|t| t.rem_euclid(std::f64::consts::TAU))
                .collect(),
            residual_baseline: rb[at..at + n].to_vec(),
            residual_extended: re[at..at + n].to_vec(),
        });
        at += n;
    }
    out
}

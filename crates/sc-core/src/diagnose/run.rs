//! The diagnosis pipeline (module documentation of [`super`]).

use std::time::Instant;

use rayon::prelude::*;

use super::candidates::{all, all_columns, Candidate};
use super::curves::{CandidateBar, Curves, HoldoutCurves};
use super::design::Design;
use super::holdout::{score, Prediction, Score};
use super::pieces::{split, whole, Piece};
use super::report::{
    self, CandidateScore, Criterion, Finding, Gain, Report, ResidualTests, Section, Verdict,
};
use super::select::{gain, Model, Problem, CONFOUND_MARGIN, THRESHOLD};
use super::separate::{likeness, propose};
use super::stats::{binned, edges, effective_samples, quantile_edges, whiteness};
use super::{DiagnoseError, DiagnoseOptions};
use crate::derivative::estimate_noise;
use crate::dynamics::Model as Dynamics;
use crate::effects::catalogue::catalogue;
use crate::identify::data::linear_columns;
use crate::identify::job::prepare;
use crate::identify::{identify, EquationData, Param};
use crate::input::Input;
use crate::measure::Measurement;
use crate::params::Params;
use crate::simulate::{simulate, SimOptions};
use crate::trace::Trace;

/// Lags of the whiteness test.
pub const WHITENESS_LAGS: usize = 25;

/// Replicas behind the residual floor.
pub const REPLICAS: u64 = 2;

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

/// Residual tests of `model` on the held-out design.
fn residual_tests(
    model: &Model,
    problem: &Problem,
    held: &[Piece],
    replica_rms: f64,
) -> ResidualTests {
    let r = &model.holdout_residuals;
    let n = r.len();
    let n_eff = effective_samples(r);
    let geo = Dynamics::new(problem.template).map(|m| *m.geometry()).ok();
    let (mut angle, mut omega, mut sign_vb, mut iq) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for p in held {
        let tr = &p.trace;
        let w = tr.omega.as_ref().expect("pieces carry omega");
        for ((th, w), i) in tr.theta.iter().zip(w).zip(&tr.iq) {
            angle.push(th.rem_euclid(std::f64::consts::TAU));
            omega.push(*w);
            let lever = geo.map_or(0.0, |g| g.at(*th).dx_b);
            sign_vb.push((lever * w).signum());
            iq.push(*i);
        }
    }
    let structure = vec![
        binned(
            "crank_angle (rad)",
            &angle,
            r,
            &edges(0.0, std::f64::consts::TAU, 24),
            n_eff,
        ),
        binned(
            "omega (rad/s)",
            &omega,
            r,
            &quantile_edges(&omega, 10),
            n_eff,
        ),
        binned("sign_v_b (-)", &sign_vb, r, &[-1.5, 0.0, 1.5], n_eff),
        binned("iq (A)", &iq, r, &quantile_edges(&iq, 8), n_eff),
    ];
    ResidualTests {
        equation_rms: (model.holdout_sse / n.max(1) as f64).sqrt(),
        effective_samples: n_eff,
        whiteness: whiteness(r, WHITENESS_LAGS),
        structure,
        replica_equation_rms: replica_rms,
    }
}

/// The measurement of a raw piece as the data shows it: noise levels estimated from the
/// signals, omega dropped where it was not measured.
fn measurement_like(raw: &Trace, seed: u64) -> Measurement {
    Measurement {
        theta_noise: estimate_noise(&raw.theta),
        omega_noise: raw.omega.as_deref().map_or(0.0, estimate_noise),
        drop_omega: raw.omega.is_none(),
        drop_alpha: raw.alpha.is_none(),
        drop_slider: true,
        seed,
        ..Measurement::default()
    }
}

/// The held-out equation-error RMS a right model leaves: `model` simulated over each held-out
/// piece (from its measured first state, under its iq), measured like the data, derivatives
/// estimated the same way, and the residual of the same model taken; the mean over
/// [`REPLICAS`] noise draws.
fn replica_rms(
    model: &Model,
    problem: &Problem,
    held: &[Piece],
    columns: &[crate::regressor::Column],
) -> f64 {
    let mut total = 0.0;
    let mut count = 0usize;
    for seed in 1..=REPLICAS {
        let mut pieces = Vec::new();
        for p in held {
            let raw = &p.raw;
            let n = raw.len();
            let t0 = raw.t[0];
            let span = raw.t[n - 1] - t0;
            let dt = span / (n - 1) as f64;
            let input = Input::Csv {
                file: "(replica iq)".into(),
                t: raw.t.iter().map(|t| t - t0).collect(),
                iq: raw.iq.clone(),
            };
            let w0 = raw
                .omega
                .as_ref()
                .map(|w| w[0])
                .or_else(|| p.trace.omega.as_ref().map(|w| w[0]))
                .unwrap_or(0.0);
            let opts = SimOptions {
                t_end: span,
                dt,
                method: crate::identify::report::resim_method(dt),
                theta0: raw.theta[0],
                omega0: w0,
                ..SimOptions::default()
            };
            let Ok(sim) = simulate(&model.params, &input, &opts) else {
                return f64::NAN;
            };
            let mut tr = sim.trace;
            tr.t = tr.t.iter().map(|t| t + t0).collect();
            let measured = measurement_like(raw, seed * 7919 + pieces.len() as u64).apply(&tr);
            let Ok((prepared, _)) = prepare(measured) else {
                return f64::NAN;
            };
            pieces.push(Piece {
                name: p.name.clone(),
                trace: prepared,
                omega_measured: p.omega_measured,
                lead_t: p.lead_t.clone(),
                lead_iq: p.lead_iq.clone(),
                notes: Vec::new(),
                raw: tr,
            });
        }
        let Some(d) = Design::new(problem.template, &pieces, columns) else {
            return f64::NAN;
        };
        let r = d.residuals(&model.subset, &model.fit.coef);
        total += r.iter().map(|v| v * v).sum::<f64>();
        count += r.len();
    }
    (total / count.max(1) as f64).sqrt()
}

fn section(
    model: &Model,
    problem: &Problem,
    held: &[Piece],
    columns: &[crate::regressor::Column],
) -> (Section, Vec<Prediction>) {
    let (s, preds) = score(&model.params, held);
    let rr = replica_rms(model, problem, held, columns);
    (
        Section {
            parameters: model.params.clone(),
            holdout: s,
            residual_tests: residual_tests(model, problem, held, rr),
        },
        preds,
    )
}

fn gain_of(before: &Score, after: &Score, g: super::select::Gain) -> Gain {
    Gain {
        omega_rms_before: before.omega_rms,
        omega_rms_after: after.omega_rms,
        theta_rms_before: before.theta_rms,
        theta_rms_after: after.theta_rms,
        fit_percent_before: before.fit_percent,
        fit_percent_after: after.fit_percent,
        delta_bic: g.delta_bic,
        effective_samples: g.n_eff,
    }
}

/// Run the diagnosis.
pub fn run(
    estimation: &[(String, Trace)],
    validation: &[(String, Trace)],
    template: &Params,
    opts: &DiagnoseOptions,
) -> Result<(Report, Curves), DiagnoseError> {
    let start = Instant::now();
    template.validate()?;
    if estimation.is_empty() {
        return Err(DiagnoseError::Data("no estimation trace given".into()));
    }
    let mut notes = Vec::new();
    let cands = candidates(opts, template, &mut notes)?;
    let (est, held) = if validation.is_empty() {
        split(estimation, opts.holdout)?
    } else {
        (whole(estimation)?, whole(validation)?)
    };

    // a. The baseline.
    let named: Vec<(&str, &Trace)> = est.iter().map(|p| (p.name.as_str(), &p.trace)).collect();
    let data = EquationData::new(&named, template)?;
    let fit = identify(&data, &opts.free, &opts.method, |_| true)?;
    let base_cols = linear_columns(&opts.free.free);
    let columns = all_columns(&base_cols);
    let est_d = Design::new(&fit.params, &est, &columns)
        .ok_or_else(|| DiagnoseError::Data("the baseline is not a valid mechanism".into()))?;
    let held_d = Design::new(&fit.params, &held, &columns)
        .ok_or_else(|| DiagnoseError::Data("the baseline is not a valid mechanism".into()))?;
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
    let baseline = problem
        .fit(&[])
        .map_err(|e| DiagnoseError::Data(format!("baseline: {e}")))?;
    let base_score = score(&baseline.params, &held).0;

    // c. Forward selection.
    let mut current = baseline.clone();
    let mut cur_score = base_score;
    let mut remaining = cands;
    let mut findings: Vec<Finding> = Vec::new();
    let mut ladder: Vec<CandidateScore> = Vec::new();
    let mut bars: Vec<CandidateBar> = Vec::new();
    for step in 0..opts.max_effects {
        if remaining.is_empty() {
            break;
        }
        let scored: Vec<(Result<Model, String>, f64)> = remaining
            .par_iter()
            .map(|c| {
                let mut sel = current.selected.clone();
                sel.push(c.clone());
                match problem.fit(&sel) {
                    Ok(m) => {
                        let g = gain(&current, &m).delta_bic;
                        (Ok(m), g)
                    }
                    Err(e) => (Err(e), f64::INFINITY),
                }
            })
            .collect();
        if step == 0 {
            let sims: Vec<Option<f64>> = scored
                .par_iter()
                .map(|(m, _)| m.as_ref().ok().map(|m| score(&m.params, &held).0.omega_rms))
                .collect();
            for ((c, (m, d)), w) in remaining.iter().zip(&scored).zip(sims) {
                ladder.push(CandidateScore {
                    effect: c.id.into(),
                    variant: c.k.map(|k| format!("k = {k}")),
                    delta_bic: m.is_ok().then_some(*d),
                    omega_rms: w,
                    note: m.as_ref().err().cloned(),
                });
                bars.push(CandidateBar {
                    label: c.label(),
                    delta_bic: *d,
                    selected: false,
                });
            }
        }
        let mut order: Vec<usize> = (0..remaining.len())
            .filter(|i| scored[*i].0.is_ok() && scored[*i].1 < THRESHOLD)
            .collect();
        order.sort_by(|a, b| scored[*a].1.total_cmp(&scored[*b].1).then(a.cmp(b)));
        let mut chosen = None;
        for &i in &order {
            let m = scored[i].0.as_ref().expect("filtered");
            let s = score(&m.params, &held).0;
            if s.omega_rms < cur_score.omega_rms {
                chosen = Some((i, s));
                break;
            }
            notes.push(format!(
                "{} pays in equation error (delta BIC {:.1}) but its simulation of the held-out \
                 data is worse (omega RMS {:.3e} against {:.3e} rad/s): not selected",
                remaining[i].label(),
                scored[i].1,
                s.omega_rms,
                cur_score.omega_rms
            ));
        }
        let Some((b, b_score)) = chosen else {
            break;
        };
        let best = scored[b].0.as_ref().expect("chosen is ok").clone();
        let cand = remaining[b].clone();
        // Confounded: pays about as well, and adds nothing on top of the best.
        let mut confounded: Vec<Candidate> = Vec::new();
        for &j in &order {
            if j == b || remaining[j].id == cand.id || scored[j].1 - scored[b].1 >= CONFOUND_MARGIN
            {
                continue;
            }
            if confounded.iter().any(|c| c.id == remaining[j].id) {
                continue;
            }
            let mut sel = best.selected.clone();
            sel.push(remaining[j].clone());
            let adds = problem
                .fit(&sel)
                .map(|m| gain(&best, &m).delta_bic < THRESHOLD)
                .unwrap_or(false);
            if !adds {
                confounded.push(remaining[j].clone());
            }
        }
        // The held-out data cannot rank a confounded group; the estimation data may (e.g. a
        // spin-up that only the head of a record holds): the group's first is the one with the
        // lowest in-sample BIC, if its simulation improves too.
        let (cand, best, b_score, confounded, ranked_by) =
            lead_group(&problem, &held, &cur_score, cand, best, b_score, confounded);
        let g = gain(&current, &best);
        let separation = confounded.first().and_then(|other| {
            let base_idx: Vec<usize> = problem.base.iter().map(|(_, j)| *j).collect();
            let t_c = best.subset.t_c.unwrap_or(2e-3);
            let here = likeness(&est_d, &base_idx, &cand, other, t_c);
            let level = est
                .iter()
                .flat_map(|p| p.trace.iq.iter())
                .fold(0.0f64, |a, v| a.max(v.abs()));
            propose(
                &best.params,
                &base_cols,
                &columns,
                (&cand, other),
                t_c,
                level,
                here,
            )
        });
        if step == 0 {
            for bar in &mut bars {
                bar.selected = bar.label == cand.label();
            }
        }
        findings.push(Finding {
            effect: cand.id.into(),
            parameters: Default::default(),
            stderr: Default::default(),
            gain: gain_of(&cur_score, &b_score, g),
            confounded_with: confounded.iter().map(|c| c.id.to_string()).collect(),
            ranked_by: ranked_by.into(),
            separation,
        });
        let drop: Vec<&str> = confounded.iter().map(|c| c.id).chain([cand.id]).collect();
        remaining.retain(|c| !drop.contains(&c.id));
        current = best;
        cur_score = b_score;
    }
    // The extended model's joint estimates go into the findings.
    for (f, e) in findings.iter_mut().zip(&current.estimates) {
        f.parameters = e.values.clone();
        f.stderr = e.stderr.clone();
    }

    // b, d. What each model gets wrong on the held-out data.
    let (base_section, base_preds) = section(&baseline, &problem, &held, &columns);
    let (ext_section, ext_preds) = section(&current, &problem, &held, &columns);
    let verdict = if !findings.is_empty() {
        Verdict::EffectsFound
    } else if report::unexplained(&base_section.residual_tests) {
        Verdict::UnexplainedResidual
    } else {
        Verdict::NoSignificantEffect
    };
    let curves = curves_of(&held, &baseline, &current, &base_preds, &ext_preds, bars);
    let data = est
        .iter()
        .map(|p| ("estimation", p))
        .chain(held.iter().map(|p| ("holdout", p)))
        .map(|(role, p)| report::Piece {
            name: p.name.clone(),
            role,
            samples: p.trace.len(),
            span_s: (p.trace.t[0], *p.trace.t.last().expect("non-empty")),
            notes: p.notes.clone(),
        })
        .collect();
    let mut rep = Report {
        baseline: base_section,
        findings,
        extended: ext_section,
        verdict,
        summary: String::new(),
        candidates: ladder,
        criterion: Criterion {
            statement: format!(
                "each candidate is fitted by least squares on the estimation data and scored on \
                 the held-out data by delta BIC = n_eff ln(SSE_new / SSE_old) + delta_k ln(n_eff), \
                 SSE the held-out equation error, n_eff the held-out residual's effective sample \
                 size (n over its integrated autocorrelation time); it pays below {THRESHOLD} and \
                 when its held-out simulation of omega improves; candidates within \
                 {CONFOUND_MARGIN} of the best that add nothing on top of it are confounded"
            ),
            threshold: THRESHOLD,
            confound_margin: CONFOUND_MARGIN,
        },
        data,
        notes,
        elapsed_s: 0.0,
    };
    rep.summary = report::summary(&rep);
    rep.elapsed_s = start.elapsed().as_secs_f64();
    Ok((
        rep,
        Curves {
            holdout: curves.0,
            candidates: curves.1,
            threshold: THRESHOLD,
        },
    ))
}

/// In-sample BIC of a model on the estimation data (effective sample size of its residual).
fn in_sample_bic(m: &Model) -> f64 {
    let n_eff = effective_samples(&m.fit.residuals).max(1.0);
    let n = m.fit.residuals.len() as f64;
    let k = m.selected.iter().map(Candidate::dof).sum::<usize>() as f64;
    n_eff * (m.fit.sse / n).ln() + k * n_eff.ln()
}

/// Catalogue position of an effect.
fn catalogue_rank(id: &str) -> usize {
    catalogue()
        .iter()
        .position(|e| e.id == id)
        .unwrap_or(usize::MAX)
}

/// Order a confounded group: by in-sample BIC where it separates them by more than
/// [`CONFOUND_MARGIN`] (the estimation data may hold what the held-out data lacks, e.g. a
/// spin-up), else by catalogue order, a stated prior rather than evidence. The leader must
/// also improve the held-out simulation. Returns the leader, its model and score, the others
/// and how the group was ranked.
#[allow(clippy::too_many_arguments)]
fn lead_group(
    problem: &Problem,
    held: &[Piece],
    cur_score: &Score,
    cand: Candidate,
    best: Model,
    b_score: Score,
    confounded: Vec<Candidate>,
) -> (Candidate, Model, Score, Vec<Candidate>, &'static str) {
    if confounded.is_empty() {
        return (cand, best, b_score, confounded, "held-out data");
    }
    let base_sel: Vec<Candidate> = {
        let mut s = best.selected.clone();
        s.pop();
        s
    };
    let mut members: Vec<(Candidate, Model, Score)> = vec![(cand, best, b_score)];
    for c in confounded {
        let mut sel = base_sel.clone();
        sel.push(c.clone());
        if let Ok(m) = problem.fit(&sel) {
            let s = score(&m.params, held).0;
            members.push((c, m, s));
        }
    }
    members.retain(|(_, _, s)| s.omega_rms < cur_score.omega_rms);
    let bic: Vec<f64> = members.iter().map(|(_, m, _)| in_sample_bic(m)).collect();
    let lowest = bic.iter().copied().fold(f64::INFINITY, f64::min);
    let clear = bic
        .iter()
        .filter(|b| **b < lowest + CONFOUND_MARGIN)
        .count()
        == 1;
    let mut order: Vec<usize> = (0..members.len()).collect();
    let how = if clear {
        order.sort_by(|a, b| bic[*a].total_cmp(&bic[*b]));
        "estimation data (in-sample BIC)"
    } else {
        order.sort_by_key(|i| catalogue_rank(members[*i].0.id));
        "catalogue order (the data cannot rank them)"
    };
    let mut members: Vec<Option<(Candidate, Model, Score)>> =
        members.into_iter().map(Some).collect();
    let (lc, lm, ls) = members[order[0]].take().expect("leader");
    let others = order[1..]
        .iter()
        .filter_map(|i| members[*i].take().map(|m| m.0))
        .collect();
    (lc, lm, ls, others, how)
}

type Preds = [Prediction];

fn curves_of(
    held: &[Piece],
    baseline: &Model,
    extended: &Model,
    base_preds: &Preds,
    ext_preds: &Preds,
    bars: Vec<CandidateBar>,
) -> (Vec<HoldoutCurves>, Vec<CandidateBar>) {
    let mut out = Vec::new();
    let mut at = 0;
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
            residual_baseline: baseline.holdout_residuals[at..at + n].to_vec(),
            residual_extended: extended.holdout_residuals[at..at + n].to_vec(),
        });
        at += n;
    }
    (out, bars)
}

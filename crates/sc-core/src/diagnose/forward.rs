//! Forward selection by the likelihood of what was measured.
//!
//! At each step every remaining candidate is fitted by least squares on the estimation data
//! (the current model plus the candidate; its starting values) and scored on the held-out
//! equation error by the delta BIC of [`super::select`] (a screen). Every candidate is then
//! ranked by the score test of the output-error likelihood at the current model
//! ([`super::score`]); the [`SHORTLIST`] best whose predicted delta BIC pays, and the
//! equation error's favourite if it pays there, are refitted by multiple shooting
//! ([`super::refine`]) from several starts. A candidate is selected when its held-out
//! output-error delta BIC (window states fitted, the replica's effective sample size) is
//! below [`THRESHOLD`], it lowers the held-out output error by [`MIN_RELATIVE_GAIN`] and its
//! size lies 2 standard errors from zero. With two or more effects a backward step drops any
//! whose return no longer pays, and every finding is then re-judged at the final model against
//! its rivals in its place ([`super::regroup`]).
//!
//! Candidates that pay about as well (within [`CONFOUND_MARGIN`]) or look alike on this data
//! (canonical correlation of their columns at least [`ALIKE`]) and add nothing on top of the
//! best (by the same output-error criterion) are confounded with it. The group is led by the
//! member with the clearly lowest in-sample BIC of the refined output error, on one effective
//! sample size for all ([`Context::est_samples`]; the estimation data may hold what the
//! held-out data lacks, e.g. a spin-up), or, when the estimation data cannot rank them
//! either, by catalogue order: a stated prior, not evidence.

use std::collections::BTreeMap;
use std::sync::Mutex;

use rayon::prelude::*;

use super::candidates::Candidate;
use super::curves::CandidateBar;
use super::holdout::{score, Score};
use super::pieces::Piece;
use super::refine::{knobs, refine_best, residuals};
use super::report::CandidateScore;
use super::score::{predicted_gains, AtOptimum};
use super::select::{gain, Model, Problem, CONFOUND_MARGIN, THRESHOLD};
use super::separate::likeness;
use super::stats::effective_samples;
use crate::effects::catalogue::catalogue;
use crate::identify::refine::Channel;
use crate::identify::shooting::State;
use crate::identify::FreeSet;
use crate::params::Params;
use crate::selection::{select, Event, Group, Judged, Path, SelectionProblem};

/// Candidates refined per step: the best by the score test of the output error whose
/// predicted (first-order, in-sample) delta BIC pays, plus the equation error's best if it
/// pays there and is not among them. Without refinement every screened
/// candidate is judged (each costs one fit of the window states).
pub const SHORTLIST: usize = 3;

/// Most further variants of a shortlisted effect refined in one step (those the equation
/// error cannot tell from its best variant, within [`CONFOUND_MARGIN`]).
pub const MAX_RIVAL_VARIANTS: usize = 2;

/// The equation-error screen's bar: a candidate whose held-out equation-error delta BIC is
/// at or above this is not judged at all without refinement (with it, the score test's
/// predicted delta BIC must pay, below [`THRESHOLD`]). It is lenient on purpose: the output
/// error decides.
pub const SCREEN: f64 = 10.0;

/// Candidates whose columns have a canonical correlation of at least this on the data
/// ([`likeness`]) count as alike, however their delta BICs differ.
pub const ALIKE: f64 = 0.99;

/// A model fitted through both stages.
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The least-squares stage (its selected candidates and columns).
    pub ls: Model,
    /// The parameters (refined by output error when refinement is on).
    pub params: Params,
    /// Standard errors by knob name (`m1`, `crank_viscous_damping.c_d`), from the refinement.
    pub stderr: BTreeMap<String, f64>,
    /// Weighted output-error SSE on the estimation data, and its residual count and effective
    /// sample size.
    pub est: (f64, usize, f64),
    /// Weighted output errors on the held-out windows.
    pub held: Vec<f64>,
    /// Held-out prediction of the whole pieces.
    pub score: Score,
    /// With refinement: the estimation residuals, their Jacobian over the knobs and the
    /// window states, and the states, at the optimum (for the score test).
    pub optimum: Option<(Vec<f64>, nalgebra::DMatrix<f64>, Vec<State>)>,
}

impl Fitted {
    pub(super) fn held_sse(&self) -> f64 {
        self.held.iter().map(|v| v * v).sum()
    }

    fn dof(&self) -> f64 {
        self.ls.selected.iter().map(Candidate::dof).sum::<usize>() as f64
    }

    /// In-sample BIC on the estimation output error, on `n_eff` effective samples (one value
    /// for every model compared: a model's own residuals would count its misfit's structure
    /// as correlation and so discount its misfit; [`Context::est_samples`]).
    pub(super) fn in_sample_bic(&self, n_eff: f64) -> f64 {
        let (sse, n, _) = self.est;
        n_eff * (sse / n.max(1) as f64).ln() + self.dof() * n_eff.ln()
    }
}

/// What the selection works with.
pub struct Context<'a> {
    /// The least-squares problem.
    pub problem: &'a Problem<'a>,
    /// The baseline's free parameters.
    pub free: &'a FreeSet,
    /// Output-error windows of the estimation data.
    pub est: &'a [Channel<'a>],
    /// ... of the held-out data.
    pub held_windows: &'a [Channel<'a>],
    /// The held-out pieces (whole-record prediction).
    pub held: &'a [Piece],
    /// Refine by output error (else the least-squares estimates are used as they are).
    pub refine: bool,
    /// Effective held-out samples of the equation error and of the output error: the counts
    /// over the autocorrelation times of the residuals the baseline leaves on its own replica
    /// (measurement noise through the same processing, without structure).
    pub n_eff: (f64, f64),
    /// The known parameters as given (`--params`): their nominal masses are one more start
    /// of every refinement, since a least-squares or a warm start can hold a mass at its
    /// bound, where a bounded solver stalls.
    pub nominal: &'a Params,
    /// Models already fitted, by the labels of their effects in order and the warm start
    /// ([`Context::finish_from`] does not fit the same model from the same starts twice:
    /// forward selection, the backward step and [`super::regroup`] meet the same models).
    pub fitted: FitCache,
}

/// Fitted models by the labels of their effects, in order, and the warm start.
pub type FitCache = Mutex<BTreeMap<Vec<String>, Fitted>>;

/// The key of a fit: its effects' labels in order, and the warm start (a pure memo: the same
/// model from the same starts).
fn cache_key(ls: &Model, warm: Option<&Params>) -> Vec<String> {
    let mut key: Vec<String> = ls.selected.iter().map(Candidate::label).collect();
    key.push(warm.map_or_else(String::new, |w| {
        serde_json::to_string(w).unwrap_or_default()
    }));
    key
}

/// Whether `p` carries effect `id`.
fn has_effect(p: &Params, id: &str) -> bool {
    p.effects.identifiers().contains(&id)
}

impl Context<'_> {
    /// The effective samples of the estimation output error of `f`'s data: the replica's
    /// held-out figure scaled by the residual counts (the same measurement noise through the
    /// same processing).
    pub fn est_samples(&self, f: &Fitted) -> f64 {
        (self.n_eff.1 * f.est.1 as f64 / f.held.len().max(1) as f64).max(1.0)
    }

    /// Refine (if on) and score a least-squares model. None when it cannot be simulated.
    pub fn finish(&self, ls: Model) -> Option<Fitted> {
        self.finish_from(ls, None)
    }

    /// [`Context::finish`], refined from several starts, keeping the lowest end: the
    /// least-squares estimates, the same with the nominal masses of `--params`, and with
    /// `warm` (the current refined model) the current model plus the newest effect at its
    /// least-squares size and at zero size (the nested start: the refined model then ends no
    /// worse than the current one), and `warm` itself when it carries every effect of the
    /// model. The least-squares estimates of a term and its look-alikes can be far off
    /// together, and a warm start can sit in the valley of a misspecified model. A model
    /// fitted once from the same warm start is returned from [`Context::fitted`].
    pub fn finish_from(&self, ls: Model, warm: Option<&Params>) -> Option<Fitted> {
        let key = cache_key(&ls, warm);
        if let Some(f) = self.fitted.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return Some(f);
        }
        let f = self.finish_fresh(ls, warm)?;
        if let Ok(mut c) = self.fitted.lock() {
            c.entry(key).or_insert_with(|| f.clone());
        }
        Some(f)
    }

    fn finish_fresh(&self, ls: Model, warm: Option<&Params>) -> Option<Fitted> {
        let (params, stderr, est, optimum) = match self.refine {
            true => {
                let ks = knobs(self.free, &ls.selected, self.problem.template.theta_offset);
                let mut starts = vec![ls.params.clone()];
                let mut from_nominal = ls.params.clone();
                from_nominal.mechanism = self.nominal.mechanism;
                if from_nominal.validate().is_ok() && from_nominal != ls.params {
                    starts.push(from_nominal);
                }
                // The warm start as it is, when it carries every effect of the model (the
                // backward step and the regrouping refit a model from the final one without
                // an effect: its refined values are the best start there is).
                if let Some(w) = warm.filter(|w| ls.selected.iter().all(|c| has_effect(w, c.id))) {
                    if w.validate().is_ok() && !starts.contains(w) {
                        starts.push(w.clone());
                    }
                }
                // The newest effect: the one `warm` lacks (a rival in a finding's place need
                // not be last), else the last.
                let newest = warm.and_then(|w| {
                    let missing: Vec<&Candidate> = ls
                        .selected
                        .iter()
                        .filter(|c| !has_effect(w, c.id))
                        .collect();
                    match missing.as_slice() {
                        [one] => Some(*one),
                        [] => ls.selected.last(),
                        _ => None,
                    }
                });
                if let (Some(w), Some(newest)) = (warm, newest) {
                    let mut p = w.clone();
                    copy_effect(&ls.params, &mut p, newest.id);
                    if p.validate().is_ok() {
                        // The nested start: the current model with the newest effect at
                        // zero size, so the refined model ends no worse than the current.
                        if let Some(z) = zero_size(&p, newest.id) {
                            starts.push(z);
                        }
                        starts.push(p);
                    }
                }
                // Every start is refined (a few iterations, then the best two in full) and the
                // lowest end kept: a start's own cost does not tell which valley it lies in (a
                // warm start from a misfitted model can hold a mass at its bound, a
                // least-squares start at 20 ms can be far off).
                let r = refine_best(&starts, &ks, self.free, self.est)?;
                let n = r.residuals.len();
                let n_eff = effective_samples(&r.residuals).max(1.0);
                let optimum = Some((r.residuals, r.jacobian, r.states));
                (r.params, r.stderr, (r.cost.1, n, n_eff), optimum)
            }
            false => {
                let r = residuals(&ls.params, self.est)?;
                let n_eff = effective_samples(&r).max(1.0);
                let sse = r.iter().map(|v| v * v).sum();
                (
                    ls.params.clone(),
                    BTreeMap::new(),
                    (sse, r.len(), n_eff),
                    None,
                )
            }
        };
        let held = residuals(&params, self.held_windows)?;
        let score = score(&params, self.held).0;
        Some(Fitted {
            ls,
            params,
            stderr,
            est,
            held,
            score,
            optimum,
        })
    }
}

/// `p` with effect `id`'s size (its first catalogue parameter) set to zero.
fn zero_size(p: &Params, id: &str) -> Option<Params> {
    let key = catalogue()
        .into_iter()
        .find(|e| e.id == id)?
        .params
        .first()?
        .key;
    let mut v = serde_json::to_value(p.effects).ok()?;
    *v.get_mut(id)?.get_mut(key)? = serde_json::json!(0.0);
    let mut out = p.clone();
    out.effects = serde_json::from_value(v).ok()?;
    out.validate().ok()?;
    Some(out)
}

/// Copy effect `id` from `from` into `to` (JSON round trip: one place knows the fields).
fn copy_effect(from: &Params, to: &mut Params, id: &str) {
    let (Ok(src), Ok(mut dst)) = (
        serde_json::to_value(from.effects),
        serde_json::to_value(to.effects),
    ) else {
        return;
    };
    if let (Some(v), Some(obj)) = (src.get(id), dst.as_object_mut()) {
        obj.insert(id.to_string(), v.clone());
        if let Ok(fx) = serde_json::from_value(dst) {
            to.effects = fx;
        }
    }
}

/// Held-out output-error delta BIC of `new` against `old` on `n_eff` effective samples (the
/// replica's: measurement noise through the same processing; one value for every comparison,
/// so that the candidates are ranked on the same data). The models' own residuals are not
/// used for it: a model that lacks a second effect leaves a structured residual, and counting
/// that structure as correlation would hide the first effect too.
pub fn output_gain(old: &Fitted, new: &Fitted, n_eff: f64) -> f64 {
    let ratio = new.held_sse() / old.held_sse();
    if ratio > 0.0 && ratio.is_finite() {
        n_eff * ratio.ln() + (new.dof() - old.dof()) * n_eff.ln()
    } else {
        f64::INFINITY
    }
}

/// An effect must lower the held-out output-error sum of squares by at least this fraction.
/// The delta BIC says whether a gain is real; this says whether it is worth a finding: an
/// effect that the catalogue's detectability rule calls visible (its torque 2 to 4 times the
/// torque noise) removes far more, while a term that only soaks up a few percent of a
/// slightly misfitted record would otherwise be named on long, finely sampled records.
pub const MIN_RELATIVE_GAIN: f64 = 0.05;

/// Whether `new` lowers the held-out output error of `old` by [`MIN_RELATIVE_GAIN`] or more.
pub(super) fn relevant(old: &Fitted, new: &Fitted) -> bool {
    new.held_sse() <= (1.0 - MIN_RELATIVE_GAIN) * old.held_sse()
}

/// Keep the first of each identifier (ripple orders compete among themselves: the best k
/// only).
pub(super) fn dedupe_ids(order: &mut Vec<usize>, cands: &[Candidate]) {
    let mut seen: Vec<&str> = Vec::new();
    order.retain(|i| {
        let id = cands[*i].id;
        let fresh = !seen.contains(&id);
        seen.push(id);
        fresh
    });
}

/// Predicted delta BIC of each candidate on top of `current` by the score test
/// ([`super::score`]) on the estimation output error: n_eff ln(1 - dSSE / SSE) + dof
/// ln(n_eff). None without refinement.
pub(super) fn score_test(ctx: &Context, current: &Fitted, cands: &[Candidate]) -> Option<Vec<f64>> {
    let (r, jac, states) = current.optimum.as_ref()?;
    let at = AtOptimum {
        params: &current.params,
        residuals: r,
        jacobian: jac,
        states,
    };
    let (sse, _, n_eff) = current.est;
    let gains = predicted_gains(&at, ctx.est, cands);
    Some(
        gains
            .iter()
            .zip(cands)
            .map(|(g, c)| match g {
                Some(g) if sse > 0.0 => {
                    let ratio = (1.0 - g / sse).max(1e-12);
                    n_eff * ratio.ln() + c.dof() as f64 * n_eff.ln()
                }
                _ => f64::INFINITY,
            })
            .collect(),
    )
}

/// One selected effect.
#[derive(Debug, Clone)]
pub struct Step {
    /// The effect (the leader of its group).
    pub leader: Candidate,
    /// The model after adding it.
    pub fitted: Fitted,
    /// Before adding it.
    pub before: Score,
    /// Confounded candidates.
    pub confounded: Vec<Candidate>,
    /// The final model with each confounded candidate fitted in the leader's place (as the
    /// regrouping judged them; empty where it did not refit them).
    pub rival_models: Vec<(Candidate, Params)>,
    /// How the group was ranked.
    pub ranked_by: &'static str,
    /// Held-out equation-error delta BIC (the criterion) and its effective samples.
    pub delta_bic: (f64, f64),
    /// Held-out output-error delta BIC of the refined models (for information).
    pub delta_bic_output: f64,
}

/// The result of the selection.
#[derive(Debug, Clone)]
pub struct Selection {
    /// The baseline.
    pub baseline: Fitted,
    /// The final model.
    pub current: Fitted,
    /// The steps.
    pub steps: Vec<Step>,
    /// Every candidate at the first step.
    pub ladder: Vec<CandidateScore>,
    /// ... for the plot.
    pub bars: Vec<CandidateBar>,
    /// Remarks.
    pub notes: Vec<String>,
}

/// Whether the refined size of the newest effect (its first catalogue parameter: c_d, f_c,
/// c_s, tau_c, f_e, mu_e, a, eps, t_c, k_s) lies more than 2 standard errors from zero: a
/// term refined to nothing has not earned its place, whatever the least-squares stage said.
/// Without refinement the least-squares standard error is used.
pub(super) fn significant(f: &Fitted, c: &Candidate) -> bool {
    let Some(key) = catalogue()
        .into_iter()
        .find(|e| e.id == c.id)
        .and_then(|e| e.params.first().map(|p| p.key))
    else {
        return true;
    };
    // The refinement's standard error, else (without refinement) the least-squares one.
    let ls_se =
        f.ls.selected
            .iter()
            .zip(&f.ls.estimates)
            .find(|(s, _)| s.id == c.id)
            .and_then(|(_, e)| e.stderr.get(key));
    let Some(se) = f.stderr.get(&format!("{}.{key}", c.id)).or(ls_se) else {
        return true;
    };
    let v = super::refine::effect_value(&f.params, c.id, key).unwrap_or(0.0);
    v != 0.0 && v.abs() > 2.0 * se
}

fn catalogue_rank(id: &str) -> usize {
    catalogue()
        .iter()
        .position(|e| e.id == id)
        .unwrap_or(usize::MAX)
}

/// The order of a confounded group (`ids`, their fitted models `fits`; the first is the one
/// the held-out data put first) and what decided it: the held-out data alone for one member,
/// the clearly lowest in-sample BIC of the refined output error, else catalogue order (a
/// stated prior, not evidence).
pub(super) fn rank_group(
    ctx: &Context,
    ids: &[&str],
    fits: &[&Fitted],
) -> (Vec<usize>, &'static str) {
    let n_eff = ctx.est_samples(fits[0]);
    let bic: Vec<f64> = fits.iter().map(|f| f.in_sample_bic(n_eff)).collect();
    let lowest = bic.iter().copied().fold(f64::INFINITY, f64::min);
    let clear = bic
        .iter()
        .filter(|b| **b < lowest + CONFOUND_MARGIN)
        .count()
        == 1;
    let mut idx: Vec<usize> = (0..ids.len()).collect();
    let ranked_by = if ids.len() == 1 {
        "held-out data"
    } else if clear {
        idx.sort_by(|a, b| bic[*a].total_cmp(&bic[*b]));
        "estimation data (in-sample BIC)"
    } else {
        idx.sort_by_key(|i| catalogue_rank(ids[*i]));
        "catalogue order (the data cannot rank them)"
    };
    (idx, ranked_by)
}

/// The slider-crank catalogue as a [`SelectionProblem`] of the one driver both kinds share
/// ([`crate::selection::select`]): candidates screened by equation error, ranked by the score
/// test and refitted by output error, judged by the held-out output-error delta BIC; with
/// what the report keeps of the steps.
struct Stepper<'c, 'a> {
    ctx: &'c Context<'a>,
    /// Every candidate at the first step.
    ladder: Vec<CandidateScore>,
    /// ... for the plot.
    bars: Vec<CandidateBar>,
    notes: Vec<String>,
    /// The held-out equation-error delta BIC of each candidate screened, by step and label.
    eq: Vec<BTreeMap<String, f64>>,
    /// The backward step's evidence for each effect's return, as last judged.
    backs: BTreeMap<&'static str, f64>,
}

/// The estimation output error's mean square (in units of each channel's noise level,
/// `identify::refine::pool_weights`) above which a model misses its data grossly: a
/// right model leaves about 1 (less where the level, from fourth differences, also holds
/// motion).
pub const GROSS_MISFIT: f64 = 9.0;

/// Whether `f` misses its estimation data grossly ([`GROSS_MISFIT`]).
fn grossly_misfit(f: &Fitted) -> bool {
    let (sse, n, _) = f.est;
    n > 0 && sse / n as f64 > GROSS_MISFIT
}

/// Whether a refitted extension `f` of `current` by `c` earns its place: its held-out
/// output-error delta BIC `d` pays, it lowers the held-out output error by
/// [`MIN_RELATIVE_GAIN`] and its size lies 2 standard errors from zero.
fn earns(current: &Fitted, f: &Fitted, d: f64, c: &Candidate) -> bool {
    d < THRESHOLD && relevant(current, f) && significant(f, c)
}

impl<'c, 'a> Stepper<'c, 'a> {
    fn new(ctx: &'c Context<'a>) -> Self {
        Stepper {
            ctx,
            ladder: Vec::new(),
            bars: Vec::new(),
            notes: Vec::new(),
            eq: Vec::new(),
            backs: BTreeMap::new(),
        }
    }

    /// The candidates worth refitting at this step, as indices into `remaining`: the score
    /// test's shortlist (with refinement; else every screened one), the equation error's
    /// favourite, and the variants of a shortlisted effect the equation error cannot tell
    /// from its best.
    fn shortlist(
        &self,
        current: &Fitted,
        remaining: &[Candidate],
        screened: &[(Result<Model, String>, f64)],
    ) -> Vec<usize> {
        let mut by_eq: Vec<usize> = (0..remaining.len())
            .filter(|i| screened[*i].0.is_ok() && screened[*i].1 < SCREEN)
            .collect();
        by_eq.sort_by(|a, b| screened[*a].1.total_cmp(&screened[*b].1).then(a.cmp(b)));
        // The score test on the output error (with refinement), else the equation error.
        let predicted = score_test(self.ctx, current, remaining);
        let mut order: Vec<usize> = match &predicted {
            Some(pred) => {
                let mut o: Vec<usize> = (0..remaining.len())
                    .filter(|i| screened[*i].0.is_ok() && pred[*i] < THRESHOLD)
                    .collect();
                o.sort_by(|a, b| pred[*a].total_cmp(&pred[*b]).then(a.cmp(b)));
                dedupe_ids(&mut o, remaining);
                o.truncate(SHORTLIST);
                // The equation error's favourite too, if the score test passed it over.
                if let Some(&e) = by_eq.first().filter(|e| screened[**e].1 < THRESHOLD) {
                    if !o.iter().any(|i| remaining[*i].id == remaining[e].id) {
                        o.push(e);
                    }
                }
                // Far from the data the first-order prediction is no guide (a baseline whose
                // masses took up a missing term can sit at a bound): when neither criterion
                // proposes anything and the model misses its estimation data grossly, the
                // best by the score test are refitted all the same.
                if o.is_empty() && grossly_misfit(current) {
                    o = (0..remaining.len())
                        .filter(|i| screened[*i].0.is_ok() && pred[*i].is_finite())
                        .collect();
                    o.sort_by(|a, b| pred[*a].total_cmp(&pred[*b]).then(a.cmp(b)));
                    dedupe_ids(&mut o, remaining);
                    o.truncate(SHORTLIST);
                }
                o
            }
            None => {
                // Without refinement a candidate costs one state fit, not a refit: every
                // screened one is judged.
                let mut o = by_eq.clone();
                dedupe_ids(&mut o, remaining);
                o
            }
        };
        dedupe_ids(&mut order, remaining);
        // Variants of a shortlisted effect (ripple orders) that the equation error cannot
        // tell from its best variant, within the margin, are refined too: the output error
        // decides between them (a const-current record showed the true order 3 at -92 beside
        // order 2 at -99, and only order 2 was refined).
        if predicted.is_some() {
            let rivals: Vec<usize> = order
                .iter()
                .filter(|i| remaining[**i].k.is_some())
                .flat_map(|&i| {
                    let id = remaining[i].id;
                    let best = by_eq
                        .iter()
                        .filter(|j| remaining[**j].id == id)
                        .map(|j| screened[*j].1)
                        .fold(f64::INFINITY, f64::min);
                    by_eq
                        .iter()
                        .copied()
                        .filter(move |j| {
                            *j != i
                                && remaining[*j].id == id
                                && screened[*j].1 < THRESHOLD
                                && screened[*j].1 < best + CONFOUND_MARGIN
                        })
                        .take(MAX_RIVAL_VARIANTS)
                        .collect::<Vec<_>>()
                })
                .collect();
            for j in rivals {
                if !order.contains(&j) {
                    order.push(j);
                }
            }
        }
        order
    }
}

impl SelectionProblem for Stepper<'_, '_> {
    type Candidate = Candidate;
    type Model = Fitted;

    fn id(&self, c: &Candidate) -> &'static str {
        c.id
    }

    fn effects(&self, m: &Fitted) -> Vec<&'static str> {
        m.ls.selected.iter().map(|c| c.id).collect()
    }

    fn judge(
        &mut self,
        step: usize,
        current: &Fitted,
        remaining: &[Candidate],
    ) -> Vec<Judged<Fitted>> {
        let ctx = self.ctx;
        // 1. Screen.
        let screened: Vec<(Result<Model, String>, f64)> = remaining
            .par_iter()
            .map(|c| {
                let mut s = current.ls.selected.clone();
                s.push(c.clone());
                match ctx.problem.fit(&s) {
                    Ok(m) => {
                        let d = gain(&current.ls, &m, ctx.n_eff.0).delta_bic;
                        (Ok(m), d)
                    }
                    Err(e) => (Err(e), f64::INFINITY),
                }
            })
            .collect();
        self.eq.push(
            remaining
                .iter()
                .zip(&screened)
                .map(|(c, (_, d))| (c.label(), *d))
                .collect(),
        );
        let order = self.shortlist(current, remaining, &screened);
        // 2. Refit the shortlist and judge it on the held-out output error.
        let n_eff = ctx.n_eff.1;
        let decided: Vec<Option<(Fitted, f64)>> = order
            .par_iter()
            .map(|i| {
                let m = screened[*i].0.as_ref().expect("screened ok").clone();
                ctx.finish_from(m, Some(&current.params)).map(|f| {
                    let d = output_gain(current, &f, n_eff);
                    (f, d)
                })
            })
            .collect();
        if step == 0 {
            for (i, (c, (m, d))) in remaining.iter().zip(&screened).enumerate() {
                let decided_here = order
                    .iter()
                    .position(|j| *j == i)
                    .and_then(|k| decided[k].as_ref());
                self.ladder.push(CandidateScore {
                    effect: c.id.into(),
                    variant: c.k.map(|k| format!("k = {k}")),
                    delta_bic: m.is_ok().then_some(*d),
                    delta_bic_output: decided_here.map(|(_, d)| *d),
                    omega_rms: decided_here.map(|(f, _)| f.score.omega_rms),
                    note: m.as_ref().err().cloned(),
                });
                self.bars.push(CandidateBar {
                    label: c.label(),
                    delta_bic: *d,
                    selected: false,
                });
            }
        }
        let mut out = Vec::new();
        for (k, d) in order.iter().zip(decided) {
            let Some((f, d)) = d else { continue };
            let c = &remaining[*k];
            if !earns(current, &f, d, c) {
                self.notes.push(format!(
                    "step {}: {} was refined (equation-error delta BIC {:.1}) but its \
                     held-out output-error delta BIC is {d:.1} (pays below {THRESHOLD}) or its \
                     size is not 2 standard errors from zero: not selected",
                    step + 1,
                    c.label(),
                    screened[*k].1,
                ));
            }
            out.push(Judged {
                index: *k,
                model: f,
                delta: d,
            });
        }
        out
    }

    fn pays(&self, current: &Fitted, j: &Judged<Fitted>, c: &Candidate) -> bool {
        earns(current, &j.model, j.delta, c)
    }

    /// Confounded with the best: as good (within the margin) or as alike (their columns
    /// nearly collinear on this data), and adds nothing on top of it; ordered by
    /// [`rank_group`].
    fn group(&mut self, _current: &Fitted, paying: &[(&Judged<Fitted>, &Candidate)]) -> Group {
        let ctx = self.ctx;
        let n_eff = ctx.n_eff.1;
        let (best, best_cand) = paying[0];
        let base_idx: Vec<usize> = ctx.problem.base.iter().map(|(_, j)| *j).collect();
        let t_c = best.model.ls.subset.t_c.unwrap_or(2e-3);
        let mut group: Vec<usize> = vec![0];
        for (k, (j, cand)) in paying.iter().enumerate().skip(1) {
            if cand.id == best_cand.id {
                continue; // another variant of the best (a ripple order): not a rival effect
            }
            let alike = j.delta - best.delta < CONFOUND_MARGIN
                || likeness(ctx.problem.est, &base_idx, best_cand, cand, t_c) >= ALIKE;
            if !alike {
                continue;
            }
            // Does it add anything on top of the best, by the same criterion?
            let mut s = best.model.ls.selected.clone();
            s.push((*cand).clone());
            let adds = ctx.problem.fit(&s).ok().is_some_and(|joint| {
                ctx.finish_from(joint, Some(&best.model.params))
                    .is_some_and(|j| {
                        output_gain(&best.model, &j, n_eff) < THRESHOLD && relevant(&best.model, &j)
                    })
            });
            if !adds {
                group.push(k);
            }
        }
        let ids: Vec<&str> = group.iter().map(|k| paying[*k].1.id).collect();
        let fits: Vec<&Fitted> = group.iter().map(|k| &paying[*k].0.model).collect();
        let (idx, ranked_by) = rank_group(ctx, &ids, &fits);
        Group {
            leader: group[idx[0]],
            rivals: idx[1..].iter().map(|i| group[*i]).collect(),
            ranked_by,
        }
    }

    /// The final model refitted without `id`, from its own refined values.
    fn without(&mut self, _step: usize, current: &Fitted, id: &'static str) -> Option<Fitted> {
        let kept: Vec<Candidate> = current
            .ls
            .selected
            .iter()
            .filter(|c| c.id != id)
            .cloned()
            .collect();
        let ls = self.ctx.problem.fit(&kept).ok()?;
        let warm = without_effect(&current.params, id);
        self.ctx.finish_from(ls, warm.as_ref())
    }

    /// The held-out output-error delta BIC of `id`'s return; an effect that would not lower
    /// the held-out output error by [`MIN_RELATIVE_GAIN`] does not pay, whatever it says.
    fn return_gain(
        &mut self,
        _step: usize,
        id: &'static str,
        without: &Fitted,
        with: &Fitted,
    ) -> f64 {
        let back = output_gain(without, with, self.ctx.n_eff.1);
        self.backs.insert(id, back);
        if relevant(without, with) {
            back
        } else {
            back.max(THRESHOLD)
        }
    }

    fn threshold(&self) -> f64 {
        THRESHOLD
    }
}

/// Run forward selection from `baseline` over `cands`, adding at most `max_effects`
/// ([`crate::selection::select`] with the slider-crank's `Stepper`), then regroup every finding at the final
/// model ([`super::regroup`]).
pub fn forward(
    ctx: &Context,
    baseline: Fitted,
    remaining: Vec<Candidate>,
    max_effects: usize,
) -> Selection {
    let all = remaining.clone();
    let mut stepper = Stepper::new(ctx);
    let path = select(&mut stepper, baseline.clone(), remaining, max_effects);
    let mut sel = Selection {
        baseline,
        current: path.baseline.clone(),
        steps: Vec::new(),
        ladder: std::mem::take(&mut stepper.ladder),
        bars: std::mem::take(&mut stepper.bars),
        notes: std::mem::take(&mut stepper.notes),
    };
    let mut current = path.baseline.clone();
    for (step, event) in path.events.into_iter().enumerate() {
        match event {
            Event::Added {
                leader,
                rivals,
                ranked_by,
                model,
                delta,
            } => {
                if step == 0 {
                    for bar in &mut sel.bars {
                        bar.selected = bar.label == leader.label();
                    }
                }
                let eq = stepper.eq[step]
                    .get(&leader.label())
                    .copied()
                    .unwrap_or(f64::NAN);
                sel.steps.push(Step {
                    delta_bic_output: delta,
                    before: current.score,
                    fitted: model.clone(),
                    confounded: rivals,
                    rival_models: Vec::new(),
                    ranked_by,
                    delta_bic: (eq, ctx.n_eff.0),
                    leader,
                });
                current = model;
            }
            Event::Removed { id, model, back } => {
                drop_step(&mut sel, id, stepper.backs.get(id).copied().unwrap_or(back));
                current = model;
            }
        }
    }
    super::regroup::regroup(ctx, &mut sel, &mut current, &all);
    sel.current = current;
    sel
}

/// Remove the step of effect `id` (dropped by a backward step whose return would gain
/// `back`), with a note.
fn drop_step(sel: &mut Selection, id: &str, back: f64) {
    sel.notes.push(format!(
        "backward step: {id} dropped (adding it back to the other effects: held-out \
         output-error delta BIC {back:.1}, pays below {THRESHOLD})"
    ));
    sel.steps.retain(|s| s.leader.id != id);
}

/// `p` without effect `id`.
pub(super) fn without_effect(p: &Params, id: &str) -> Option<Params> {
    let mut v = serde_json::to_value(p.effects).ok()?;
    v.as_object_mut()?.remove(id);
    let mut out = p.clone();
    out.effects = serde_json::from_value(v).ok()?;
    Some(out)
}

/// The backward step ([`crate::selection::backward`] with [`Stepper`]): with two or more
/// effects selected, while some effect's return to the model refitted without it would not
/// pay (held-out output-error delta BIC at or above [`THRESHOLD`], or less than
/// [`MIN_RELATIVE_GAIN`] of the held-out output error), the one that would gain least is
/// dropped, with a note. A later effect can make an earlier one redundant, and a step taken
/// from a model that was not quite at its optimum can add a term that the optimum does not
/// need.
pub(super) fn backward(ctx: &Context, sel: &mut Selection, current: &mut Fitted) {
    let mut stepper = Stepper::new(ctx);
    let mut path = Path {
        baseline: current.clone(),
        events: Vec::new(),
    };
    crate::selection::backward(&mut stepper, &mut path);
    for event in path.events {
        if let Event::Removed { id, model, back } = event {
            drop_step(sel, id, stepper.backs.get(id).copied().unwrap_or(back));
            *current = model;
        }
    }
}

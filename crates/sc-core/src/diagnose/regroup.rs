//! Swap and regroup: each finding judged at the final model against every rival in its place.
//!
//! Forward selection names an effect at the model of its step, and judges its look-alikes
//! there. A model that still lacks a second effect can favour the wrong member of a
//! near-equivalent set (an external slider force where a crank imbalance is hidden beside a
//! slider Coulomb friction), and the backward step can drop an effect together with the group
//! it led. So, once the selection is done, every finding F is taken out of the final model
//! (the rest refitted), and the rivals are fitted in its place:
//! - the candidates the score test of the output error ranks best there ([`SHORTLIST`]), the
//!   candidates alike to F on this data (canonical correlation of their columns at least
//!   [`ALIKE`]), and the members of F's group at its step;
//! - each is refined by multiple shooting and judged by two pieces of evidence: the same
//!   held-out output-error delta BIC as F ([`output_gain`]), and the in-sample BIC of the
//!   estimation data. A rival that pays, is significant and relevant, beats F on the held-out
//!   data by more than [`CONFOUND_MARGIN`] and fits the estimation data better replaces it (a
//!   swap, with a note), and the backward step runs again;
//! - rivals within the margin on the held-out data, or that the two pieces of evidence rank
//!   differently against F, and that add nothing on top of F, form its confounded group,
//!   ranked as forward selection ranks one (`forward::rank_group`). Likeness of the columns only chooses which
//!   rivals are fitted: the evidence groups them.
//!
//! At most [`ROUNDS`] rounds; the last only groups.

use rayon::prelude::*;

use super::candidates::Candidate;
use super::forward::{
    backward, dedupe_ids, output_gain, rank_group, relevant, score_test, significant,
    without_effect, Context, Fitted, Selection, ALIKE, SHORTLIST,
};
use super::select::{gain, CONFOUND_MARGIN, THRESHOLD};
use super::separate::likeness;
use crate::params::Params;

/// Most rounds: each may swap one finding (then the backward step runs), except the last,
/// which only groups.
pub const ROUNDS: usize = 3;

/// A rival fitted in a finding's place.
struct Rival {
    cand: Candidate,
    /// The final model with the rival in place of the finding.
    fitted: Fitted,
    /// Its held-out output-error delta BIC on top of the other findings.
    delta: f64,
}

/// `selected` with the entry of `id` replaced by `by` (the order of the findings kept).
fn replaced(selected: &[Candidate], id: &str, by: &Candidate) -> Vec<Candidate> {
    selected
        .iter()
        .map(|c| if c.id == id { by.clone() } else { c.clone() })
        .collect()
}

/// Re-judge each finding of `sel` against its rivals from `cands` at the final model
/// `current` (module doc).
pub fn regroup(ctx: &Context, sel: &mut Selection, current: &mut Fitted, cands: &[Candidate]) {
    let n_eff = ctx.n_eff.1;
    let base_idx: Vec<usize> = ctx.problem.base.iter().map(|(_, j)| *j).collect();
    for round in 0..ROUNDS {
        let may_swap = round + 1 < ROUNDS;
        let mut swapped = false;
        for i in 0..sel.steps.len() {
            let lead = sel.steps[i].leader.clone();
            // The final model without this finding.
            let kept: Vec<Candidate> = current
                .ls
                .selected
                .iter()
                .filter(|c| c.id != lead.id)
                .cloned()
                .collect();
            let reduced = if kept.is_empty() {
                Some(sel.baseline.clone())
            } else {
                ctx.problem.fit(&kept).ok().and_then(|ls| {
                    let warm = without_effect(&current.params, lead.id);
                    ctx.finish_from(ls, warm.as_ref())
                })
            };
            let Some(reduced) = reduced else { continue };
            let d_lead = output_gain(&reduced, current, n_eff);
            // The rivals: not in the model, each judged once.
            let pool: Vec<Candidate> = cands
                .iter()
                .filter(|c| !current.ls.selected.iter().any(|s| s.id == c.id))
                .cloned()
                .collect();
            let t_c = current.ls.subset.t_c.unwrap_or(2e-3);
            let mut order: Vec<usize> = (0..pool.len())
                .filter(|j| {
                    sel.steps[i].confounded.contains(&pool[*j])
                        || likeness(ctx.problem.est, &base_idx, &lead, &pool[*j], t_c) >= ALIKE
                })
                .collect();
            if let Some(pred) = score_test(ctx, &reduced, &pool) {
                let mut best: Vec<usize> =
                    (0..pool.len()).filter(|j| pred[*j] < THRESHOLD).collect();
                best.sort_by(|a, b| pred[*a].total_cmp(&pred[*b]).then(a.cmp(b)));
                dedupe_ids(&mut best, &pool);
                best.truncate(SHORTLIST);
                best.retain(|j| !order.contains(j));
                order.extend(best);
            }
            let rivals: Vec<Rival> = order
                .par_iter()
                .filter_map(|j| {
                    let cand = pool[*j].clone();
                    let ls = ctx
                        .problem
                        .fit(&replaced(&current.ls.selected, lead.id, &cand))
                        .ok()?;
                    let fitted = ctx.finish_from(ls, Some(&reduced.params))?;
                    let delta = output_gain(&reduced, &fitted, n_eff);
                    let pays = delta < THRESHOLD
                        && relevant(&reduced, &fitted)
                        && significant(&fitted, &cand);
                    pays.then_some(Rival {
                        cand,
                        fitted,
                        delta,
                    })
                })
                .collect();
            // The two pieces of evidence: the held-out output error (h < 0: the rival
            // predicts better) and the estimation data's in-sample BIC (s < 0: the rival fits
            // better).
            let n_est = ctx.est_samples(current);
            let lead_bic = current.in_sample_bic(n_est);
            let h = |r: &Rival| r.delta - d_lead;
            let s = |r: &Rival| r.fitted.in_sample_bic(n_est) - lead_bic;
            let best = rivals
                .iter()
                .enumerate()
                .filter(|(_, r)| h(r) < -CONFOUND_MARGIN && s(r) < 0.0)
                .min_by(|a, b| a.1.delta.total_cmp(&b.1.delta).then(a.0.cmp(&b.0)));
            if let Some((_, r)) = best.filter(|_| may_swap) {
                sel.notes.push(format!(
                    "regroup: {} replaced by {} at the final model (held-out output-error \
                     delta BIC on top of the other findings {:.1} against {:.1})",
                    lead.label(),
                    r.cand.label(),
                    r.delta,
                    d_lead,
                ));
                let step = &mut sel.steps[i];
                step.delta_bic = (
                    gain(&reduced.ls, &r.fitted.ls, ctx.n_eff.0).delta_bic,
                    ctx.n_eff.0,
                );
                step.delta_bic_output = r.delta;
                step.leader = r.cand.clone();
                step.fitted = r.fitted.clone();
                step.confounded.clear();
                step.rival_models.clear();
                step.ranked_by = "held-out data";
                *current = r.fitted.clone();
                swapped = true;
                break;
            }
            // The confounded group: rivals within the evidence margin that add nothing on top
            // of the finding, by the same criterion (the score test first: a rival it does
            // not expect to pay on top is not refitted).
            let close: Vec<&Rival> = rivals
                .iter()
                .filter(|r| h(r).abs() < CONFOUND_MARGIN || (h(r) > 0.0) != (s(r) > 0.0))
                .collect();
            let on_top = score_test(
                ctx,
                current,
                &close.iter().map(|r| r.cand.clone()).collect::<Vec<_>>(),
            );
            let members: Vec<&Rival> = close
                .par_iter()
                .enumerate()
                .filter(|(k, r)| {
                    let expected = on_top.as_ref().is_none_or(|p| p[*k] < THRESHOLD);
                    !(expected && adds_on_top(ctx, current, &r.cand))
                })
                .map(|(_, r)| *r)
                .collect();
            let mut ids: Vec<&str> = vec![lead.id];
            let mut fits: Vec<&Fitted> = vec![current];
            ids.extend(members.iter().map(|r| r.cand.id));
            fits.extend(members.iter().map(|r| &r.fitted));
            let (idx, ranked_by) = rank_group(ctx, &ids, &fits);
            let all: Vec<(Candidate, Fitted)> = std::iter::once((lead.clone(), current.clone()))
                .chain(members.iter().map(|r| (r.cand.clone(), r.fitted.clone())))
                .collect();
            let (new_lead, new_fit) = all[idx[0]].clone();
            let step = &mut sel.steps[i];
            // One entry per effect (the ripple's orders are rivals of their own).
            let mut confounded: Vec<Candidate> = Vec::new();
            let mut rival_models: Vec<(Candidate, Params)> = Vec::new();
            for k in &idx[1..] {
                let c = &all[*k].0;
                if c.id != all[idx[0]].0.id && !confounded.iter().any(|o| o.id == c.id) {
                    confounded.push(c.clone());
                    rival_models.push((c.clone(), all[*k].1.params.clone()));
                }
            }
            step.confounded = confounded;
            step.rival_models = rival_models;
            step.ranked_by = ranked_by;
            if new_lead.id != lead.id {
                step.leader = new_lead;
                step.fitted = new_fit.clone();
                *current = new_fit;
            }
        }
        if !swapped {
            break;
        }
        backward(ctx, sel, current);
    }
}

/// Whether `cand` pays on top of the model `current` (joint refit, same criterion).
fn adds_on_top(ctx: &Context, current: &Fitted, cand: &Candidate) -> bool {
    let mut s = current.ls.selected.clone();
    s.push(cand.clone());
    ctx.problem.fit(&s).ok().is_some_and(|joint| {
        ctx.finish_from(joint, Some(&current.params))
            .is_some_and(|j| {
                output_gain(current, &j, ctx.n_eff.1) < THRESHOLD && relevant(current, &j)
            })
    })
}

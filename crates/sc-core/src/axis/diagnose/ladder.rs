//! Forward selection over the axis catalogue (the "ladder"): from the inertia-only model, each
//! step fits every remaining effect by least squares on the estimation data and keeps the one
//! with the best held-out delta BIC on the force prediction error, while it pays (below the
//! threshold, -10 by default). `asymmetric_friction` refines viscous and Coulomb friction: it
//! is tried once both are in the model and no new effect pays ([`columns`] says how it enters).
//! `position_ripple` searches its period ([`super::period`]: a scan of the residual over
//! frequencies fine enough for the travel, the best few refined on the joint fit). A backward step follows: an
//! effect accepted early can stop paying once later ones are in (an offset taken before the
//! viscous asymmetry that explains it), so effects whose return would no longer pay are
//! dropped, one rung each. The steps are those of the one driver both kinds share
//! ([`crate::selection`]); this module says how an axis model is fitted and judged.

use super::super::fit::{fit, AxisFit, Samples};
use super::super::regressor::AxisColumn;
use super::period::best_period;
use crate::diagnose::stats::{delta_bic, effective_samples};
use crate::selection::{select, Event, Judged, SelectionProblem};

/// One model of the ladder: the effects in it and its columns.
#[derive(Debug, Clone)]
pub struct Rung {
    /// Effect identifiers, in the order added.
    pub effects: Vec<&'static str>,
    /// Columns (mass first).
    pub cols: Vec<AxisColumn>,
    /// The fit on the estimation data.
    pub fit: AxisFit,
    /// Held-out residual sum of squares of the force prediction, N^2.
    pub held_sse: f64,
    /// Held-out samples.
    pub held_n: usize,
    /// Effective held-out samples of its residual.
    pub held_n_eff: f64,
    /// The effect this rung dropped (a backward step), if any.
    pub removed: Option<&'static str>,
    /// The ripple period of its `position_ripple` column, m (unused without it).
    pub period: f64,
}

impl Rung {
    /// Held-out RMS force error, N.
    pub fn held_rms(&self) -> f64 {
        (self.held_sse / self.held_n.max(1) as f64).sqrt()
    }
}

/// A candidate tried at one step.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Tried {
    /// Step (1-based: the effect that would become rung `step`).
    pub step: usize,
    /// Effect identifier.
    pub effect: &'static str,
    /// Held-out delta BIC against the current rung.
    pub delta_bic: f64,
    /// Held-out RMS force error with it, N.
    pub heldout_rms_force: f64,
    /// Ripple period searched, m, for `position_ripple`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub period: Option<f64>,
    /// True for a backward step: the effect's removal was tried, and `delta_bic` is what
    /// adding it back to the model without it would gain.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub removal: bool,
}

/// Build a rung from effects (in order), fitting on `est` and scoring on `held`.
pub fn rung(
    effects: &[&'static str],
    ripple_period: f64,
    est: &[Samples],
    held: &[Samples],
) -> Option<Rung> {
    let cols = columns(effects, ripple_period);
    let f = fit(est, &cols).ok()?;
    let mut resid = Vec::new();
    for h in held {
        resid.extend(h.residual(&cols, &f.coef));
    }
    let held_sse = resid.iter().map(|v| v * v).sum();
    Some(Rung {
        effects: effects.to_vec(),
        held_n: resid.len(),
        held_n_eff: effective_samples(&resid),
        cols,
        fit: f,
        held_sse,
        removed: None,
        period: ripple_period,
    })
}

/// The columns of a set of effects, mass first. `asymmetric_friction` (only ever added on top
/// of viscous and Coulomb friction) replaces the viscous column by one per direction
/// (`f_v_pos`, `f_v_neg`) and keeps the Coulomb column symmetric: on moving data
/// `[q_d > 0] + [q_d < 0] = 1`, so a Coulomb asymmetry *is* a constant force (the two differ
/// only while the axis is at rest); it is the offset's to explain (`f_c_pos = f_c_neg = 0` in
/// the result).
pub fn columns(effects: &[&str], ripple_period: f64) -> Vec<AxisColumn> {
    let asym = effects.contains(&"asymmetric_friction");
    let mut cols = vec![AxisColumn::Mass];
    for id in effects {
        let more = match *id {
            "viscous_friction" if asym => vec![],
            "asymmetric_friction" => vec![AxisColumn::ViscousPos, AxisColumn::ViscousNeg],
            _ => AxisColumn::of_effect(id, ripple_period).unwrap_or_default(),
        };
        cols.extend(more);
    }
    cols
}

/// A refinement of effects already in the model, tried only when no other effect pays.
fn is_refinement(id: &str) -> bool {
    id == "asymmetric_friction"
}

/// True when every refinement in `effects` has what it refines.
fn refinements_supported(effects: &[&str]) -> bool {
    effects.iter().filter(|e| is_refinement(e)).all(|e| {
        !excluded(
            e,
            &effects
                .iter()
                .copied()
                .filter(|x| x != e)
                .collect::<Vec<_>>(),
        )
    })
}

/// True when `id` is no candidate on top of `effects`.
fn excluded(id: &str, effects: &[&str]) -> bool {
    let has = |e: &str| effects.contains(&e);
    has(id) || (is_refinement(id) && !(has("viscous_friction") && has("coulomb_friction")))
}

/// The axis catalogue as a [`SelectionProblem`]: least squares on the estimation samples,
/// judged by the held-out delta BIC of the force prediction error; every candidate tried is
/// recorded.
struct Ladder<'a> {
    est: &'a [Samples<'a>],
    held: &'a [Samples<'a>],
    threshold: f64,
    tried: Vec<Tried>,
}

impl Ladder<'_> {
    fn delta(&self, from: &Rung, to: &Rung) -> f64 {
        let dk = to.cols.len() as f64 - from.cols.len() as f64;
        delta_bic(from.held_sse, to.held_sse, dk, to.held_n_eff)
    }

    /// The candidates of one class (new effects, or refinements of those in `current`)
    /// fitted on top of it; `position_ripple` with its period searched.
    fn extend(
        &mut self,
        step: usize,
        current: &Rung,
        remaining: &[&'static str],
        refinements: bool,
    ) -> Vec<Judged<Rung>> {
        let mut out = Vec::new();
        for (index, id) in remaining.iter().enumerate() {
            if is_refinement(id) != refinements || excluded(id, &current.effects) {
                continue;
            }
            let mut effects = current.effects.clone();
            effects.push(id);
            let p = if *id == "position_ripple" {
                best_period(&current.effects, self.est).unwrap_or(current.period)
            } else {
                current.period
            };
            let Some(model) = rung(&effects, p, self.est, self.held) else {
                continue;
            };
            let delta = self.delta(current, &model);
            self.tried.push(Tried {
                step: step + 1,
                effect: id,
                delta_bic: delta,
                heldout_rms_force: model.held_rms(),
                period: (*id == "position_ripple").then_some(p),
                removal: false,
            });
            out.push(Judged {
                index,
                model,
                delta,
            });
        }
        out
    }
}

impl SelectionProblem for Ladder<'_> {
    type Candidate = &'static str;
    type Model = Rung;

    fn id(&self, c: &&'static str) -> &'static str {
        c
    }

    fn effects(&self, m: &Rung) -> Vec<&'static str> {
        m.effects.clone()
    }

    /// New effects first; refinements of those in the model when no new one pays.
    fn judge(
        &mut self,
        step: usize,
        current: &Rung,
        remaining: &[&'static str],
    ) -> Vec<Judged<Rung>> {
        let new = self.extend(step, current, remaining, false);
        if new.iter().any(|j| j.delta < self.threshold) {
            return new;
        }
        let mut all = new;
        all.extend(self.extend(step, current, remaining, true));
        all
    }

    fn without(&mut self, _step: usize, current: &Rung, id: &'static str) -> Option<Rung> {
        let rest: Vec<&'static str> = current
            .effects
            .iter()
            .copied()
            .filter(|e| *e != id)
            .collect();
        if !refinements_supported(&rest) {
            return None;
        }
        let mut r = rung(&rest, current.period, self.est, self.held)?;
        r.removed = Some(id);
        Some(r)
    }

    fn return_gain(&mut self, step: usize, id: &'static str, without: &Rung, with: &Rung) -> f64 {
        let back = self.delta(without, with);
        self.tried.push(Tried {
            step: step + 1,
            effect: id,
            delta_bic: back,
            heldout_rms_force: without.held_rms(),
            period: (id == "position_ripple").then_some(with.period),
            removal: true,
        });
        back
    }

    fn threshold(&self) -> f64 {
        self.threshold
    }
}

/// Forward selection ([`crate::selection::select`] over the axis catalogue); returns the
/// rungs (the inertia-only baseline first, then one per step, backward steps included),
/// every candidate tried at each step, and the ripple period of the final model.
pub fn forward(
    allowed: &[&'static str],
    est: &[Samples],
    held: &[Samples],
    max_effects: usize,
    threshold: f64,
) -> Option<(Vec<Rung>, Vec<Tried>, f64)> {
    let period = if allowed.contains(&"position_ripple") {
        best_period(&[], est).unwrap_or(1.0)
    } else {
        1.0
    };
    let baseline = rung(&[], period, est, held)?;
    let mut ladder = Ladder {
        est,
        held,
        threshold,
        tried: Vec::new(),
    };
    let path = select(&mut ladder, baseline, allowed.to_vec(), max_effects);
    let period = path.current().period;
    let mut rungs = vec![path.baseline];
    rungs.extend(path.events.into_iter().map(|e| match e {
        Event::Added { model, .. } | Event::Removed { model, .. } => model,
    }));
    Some((rungs, ladder.tried, period))
}

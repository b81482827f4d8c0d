//! Forward selection over the axis catalogue (the "ladder"): from the inertia-only model, each
//! step fits every remaining effect by least squares on the estimation data and keeps the one
//! with the best held-out delta BIC on the force prediction error, while it pays (below the
//! threshold, -10 by default). `asymmetric_friction` refines viscous and Coulomb friction: it
//! is tried once both are in the model and no new effect pays ([`columns`] says how it enters).
//! `position_ripple` searches its period on a logarithmic grid. A backward step follows: an
//! effect accepted early can stop paying once later ones are in (an offset taken before the
//! viscous asymmetry that explains it), so effects whose return would no longer pay are
//! dropped, one rung each.

use super::super::fit::{coefficients, fit, AxisFit, Samples};
use super::super::regressor::AxisColumn;
use crate::diagnose::stats::{delta_bic, effective_samples};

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

/// The ripple period (m) that fits best in sample, over a logarithmic grid from
/// `4 max|dq|` (four samples per period at the fastest speed) to half the travel.
pub fn best_period(effects: &[&'static str], est: &[Samples]) -> Option<f64> {
    let (mut lo, mut travel) = (0.0_f64, 0.0_f64);
    for e in est {
        let step =
            e.q.windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f64::max);
        lo = lo.max(4.0 * step);
        let (a, b) =
            e.q.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
        travel = travel.max(b - a);
    }
    let hi = 0.5 * travel;
    if !(lo > 0.0 && hi > 2.0 * lo) {
        return None;
    }
    let mut with: Vec<&'static str> = effects.to_vec();
    with.push("position_ripple");
    let n = 120;
    let mut best: Option<(f64, f64)> = None;
    for i in 0..=n {
        let period = lo * (hi / lo).powf(i as f64 / n as f64);
        if let Some((_, sse)) = coefficients(est, &columns(&with, period)) {
            if best.is_none_or(|(s, _)| sse < s) {
                best = Some((sse, period));
            }
        }
    }
    best.map(|(_, p)| p)
}

/// Forward selection; returns the rungs (the inertia-only baseline first) and every candidate
/// tried at each step.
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
    let mut rungs = vec![rung(&[], period, est, held)?];
    let mut tried = Vec::new();
    let mut period_used = period;
    while rungs.len() <= max_effects {
        let cur = rungs.last().expect("baseline present");
        // New effects first; refinements of those in the model when no new one pays.
        let mut accepted = None;
        for refinements in [false, true] {
            let mut best: Option<(f64, Rung, f64)> = None;
            for id in allowed {
                if is_refinement(id) != refinements || excluded(id, &cur.effects) {
                    continue;
                }
                let mut effects = cur.effects.clone();
                effects.push(id);
                let p = if *id == "position_ripple" {
                    best_period(&cur.effects, est).unwrap_or(period_used)
                } else {
                    period_used
                };
                let Some(next) = rung(&effects, p, est, held) else {
                    continue;
                };
                let dk = next.cols.len() as f64 - cur.cols.len() as f64;
                let d = delta_bic(cur.held_sse, next.held_sse, dk, next.held_n_eff);
                tried.push(Tried {
                    step: rungs.len(),
                    effect: id,
                    delta_bic: d,
                    heldout_rms_force: next.held_rms(),
                    period: (*id == "position_ripple").then_some(p),
                    removal: false,
                });
                if best.as_ref().is_none_or(|(b, _, _)| d < *b) {
                    best = Some((d, next, p));
                }
            }
            if let Some((d, next, p)) = best {
                if d < threshold {
                    accepted = Some((next, p));
                    break;
                }
            }
        }
        match accepted {
            Some((next, p)) => {
                if next.effects.last() == Some(&"position_ripple") {
                    period_used = p;
                }
                rungs.push(next);
            }
            None => break,
        }
    }
    backward(&mut rungs, &mut tried, period_used, est, held, threshold);
    Some((rungs, tried, period_used))
}

/// The backward step of [`forward`]: while some effect of the last rung would not pay if it
/// were added back (delta BIC of its return >= `threshold`), drop the one that would gain
/// least, as a new rung. Viscous and Coulomb friction stay while `asymmetric_friction` refines
/// them.
fn backward(
    rungs: &mut Vec<Rung>,
    tried: &mut Vec<Tried>,
    period: f64,
    est: &[Samples],
    held: &[Samples],
    threshold: f64,
) {
    loop {
        let cur = rungs.last().expect("baseline present");
        let mut worst: Option<(f64, Rung)> = None;
        for id in &cur.effects {
            let rest: Vec<&'static str> = cur.effects.iter().copied().filter(|e| e != id).collect();
            if !refinements_supported(&rest) {
                continue;
            }
            let Some(mut without) = rung(&rest, period, est, held) else {
                continue;
            };
            let dk = cur.cols.len() as f64 - without.cols.len() as f64;
            let back = delta_bic(without.held_sse, cur.held_sse, dk, cur.held_n_eff);
            tried.push(Tried {
                step: rungs.len(),
                effect: id,
                delta_bic: back,
                heldout_rms_force: without.held_rms(),
                period: (*id == "position_ripple").then_some(period),
                removal: true,
            });
            if back >= threshold && worst.as_ref().is_none_or(|(b, _)| back > *b) {
                without.removed = Some(id);
                worst = Some((back, without));
            }
        }
        match worst {
            Some((_, without)) => rungs.push(without),
            None => break,
        }
    }
}

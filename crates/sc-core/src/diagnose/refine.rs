//! Output-error refinement of a diagnosed model: Levenberg-Marquardt on simulated versus
//! measured theta (and omega where measured) over the estimation data in windows of
//! [`SEGMENT_S`] seconds, each simulated from its own first state (as `sc identify --refine`
//! does; [`crate::identify::refine`]). The equation error differentiates measured signals and
//! is biased by their noise and by coarse sampling; the output error is not. The baseline and
//! the extended model are refined alike, so that their held-out comparison measures the
//! effects, not the refinement.

use std::collections::BTreeMap;

use super::candidates::Candidate;
use super::pieces::Piece;
use super::stats::autocorrelation_time;
use crate::effects::catalogue::catalogue;
use crate::identify::polish::{levenberg_marquardt, LmOptions};
use crate::identify::refine::{
    channel_from, jackknife_windows, output_errors, segments, Channel, SEGMENT_S,
};
use crate::identify::uncertainty::at_optimum;
use crate::identify::{values_of, with_values, FreeSet, Param};
use crate::params::Params;
use crate::trace::Trace;

/// A refined parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Knob {
    /// A baseline parameter.
    Base(Param),
    /// An effect's parameter: (identifier, JSON key).
    Effect(&'static str, &'static str),
}

impl Knob {
    /// Name for messages: `m1`, `crank_viscous_damping.c_d`.
    pub fn name(&self) -> String {
        match self {
            Knob::Base(p) => p.name().to_string(),
            Knob::Effect(id, key) => format!("{id}.{key}"),
        }
    }
}

/// The knobs of a model: the baseline's free parameters and every parameter of the selected
/// effects but the ripple's integer k.
pub fn knobs(free: &FreeSet, selected: &[Candidate]) -> Vec<Knob> {
    let mut out: Vec<Knob> = free.free.iter().map(|p| Knob::Base(*p)).collect();
    let cat = catalogue();
    for c in selected {
        if let Some(e) = cat.iter().find(|e| e.id == c.id) {
            for p in e.params.iter().filter(|p| p.key != "k") {
                out.push(Knob::Effect(e.id, p.key));
            }
        }
    }
    out
}

fn bounds(free: &FreeSet, k: &Knob) -> (f64, f64) {
    match k {
        Knob::Base(p) if p.is_linear() => (0.0, f64::INFINITY),
        Knob::Base(p) => free.bounds[p.index()],
        Knob::Effect(_, "psi") => (-4.0 * std::f64::consts::PI, 4.0 * std::f64::consts::PI),
        Knob::Effect("current_lag", "t_c") => super::select::LAG_RANGE,
        Knob::Effect(id, key) => catalogue()
            .iter()
            .find(|e| e.id == *id)
            .and_then(|e| e.params.iter().find(|p| p.key == *key))
            .map_or((f64::NEG_INFINITY, f64::INFINITY), |p| p.bounds),
    }
}

/// The value of an effect's parameter by identifier and JSON key.
pub fn effect_value(p: &Params, id: &str, key: &str) -> Option<f64> {
    let v = serde_json::to_value(p.effects).ok()?;
    v.get(id)?.get(key)?.as_f64()
}

/// `params` with the knobs set to `x`; None when that is not a valid parameter set.
pub fn with_knobs(params: &Params, knobs: &[Knob], x: &[f64]) -> Option<Params> {
    let mut v = values_of(params);
    let mut fx = serde_json::to_value(params.effects).ok()?;
    for (k, xi) in knobs.iter().zip(x) {
        match k {
            Knob::Base(p) => v[p.index()] = *xi,
            Knob::Effect(id, key) => *fx.get_mut(*id)?.get_mut(*key)? = serde_json::json!(xi),
        }
    }
    let keep = params.effects.crank_viscous_damping.is_some();
    let mut p = with_values(params, &v, keep);
    p.effects = serde_json::from_value(fx).ok()?;
    p.validate().ok()?;
    Some(p)
}

/// A refined model.
#[derive(Debug, Clone)]
pub struct Refined {
    /// The parameters.
    pub params: Params,
    /// Standard error per knob name (Gauss-Newton covariance of the weighted output error,
    /// inflated by the residual's autocorrelation time).
    pub stderr: BTreeMap<String, f64>,
    /// Weighted output-error sum of squares before and after.
    pub cost: (f64, f64),
    /// The weighted output errors at the optimum.
    pub residuals: Vec<f64>,
}

/// Pieces as output-error windows of [`SEGMENT_S`]: (window, initial omega). Build the
/// channels with [`channels`].
pub fn windows(pieces: &[Piece]) -> Vec<(Trace, f64)> {
    let mut out = Vec::new();
    for p in pieces {
        for mut w in segments(&p.trace, SEGMENT_S) {
            if w.len() < 6 {
                continue;
            }
            let w0 = w.omega.as_ref().map_or(0.0, |v| v[0]);
            if !p.omega_measured {
                w.omega = None;
            }
            w.alpha = None;
            w.x_b = None;
            w.v_b = None;
            out.push((w, w0));
        }
    }
    out
}

/// The output-error channels of `windows` (weights from each window's own noise levels, so
/// that every model is scored with the same weights).
pub fn channels(windows: &[(Trace, f64)]) -> Vec<Channel<'_>> {
    windows.iter().map(|(w, w0)| channel_from(w, *w0)).collect()
}

/// Weighted output errors of `params` on `channels`; None when it cannot be simulated.
pub fn residuals(params: &Params, channels: &[Channel]) -> Option<Vec<f64>> {
    let n: usize = channels.iter().map(|c| c.count()).sum();
    let mut out = vec![0.0; n];
    output_errors(params, channels, &mut out).then_some(out)
}

/// Refine `knobs` of `params` on the estimation `channels`. None when nothing can be
/// simulated.
pub fn refine(
    params: &Params,
    knobs: &[Knob],
    free: &FreeSet,
    channels: &[Channel],
) -> Option<Refined> {
    if knobs.is_empty() {
        return None;
    }
    let n_res: usize = channels.iter().map(|c| c.count()).sum();
    let f = |x: &[f64], out: &mut [f64]| match with_knobs(params, knobs, x) {
        Some(p) => output_errors(&p, channels, out),
        None => false,
    };
    let x0: Vec<f64> = knobs
        .iter()
        .map(|k| match k {
            Knob::Base(p) => values_of(params)[p.index()],
            Knob::Effect(id, key) => effect_value(params, id, key).unwrap_or(0.0),
        })
        .collect();
    let (lower, upper): (Vec<f64>, Vec<f64>) = knobs.iter().map(|k| bounds(free, k)).unzip();
    let x0: Vec<f64> = x0
        .iter()
        .zip(lower.iter().zip(&upper))
        .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
        .collect();
    let mut r0 = vec![0.0; n_res];
    if !f(&x0, &mut r0) {
        return None;
    }
    let cost_before: f64 = r0.iter().map(|v| v * v).sum();
    let opts = LmOptions {
        max_iter: 25,
        ftol: 1e-8,
        xtol: 1e-8,
        fd_step: 1e-6,
    };
    let res = levenberg_marquardt(f, &x0, &lower, &upper, n_res, &opts)?;
    let scale: Vec<f64> = res.x.iter().map(|v| v.abs().max(1e-12)).collect();
    let unc = at_optimum(&res.jacobian, &res.residuals, &scale);
    let inflate = autocorrelation_time(&res.residuals).sqrt();
    let stderr = knobs
        .iter()
        .zip(&unc.stderr)
        .map(|(k, s)| (k.name(), s * inflate))
        .collect();
    Some(Refined {
        params: with_knobs(params, knobs, &res.x)?,
        stderr,
        cost: (cost_before, res.cost),
        residuals: res.residuals,
    })
}

/// Delete-one-window jackknife standard errors of the knobs at the refined `params`: the
/// refinement is repeated with each estimation window left out (from `params`;
/// `identify::refine::jackknife_windows`). Unlike the Gauss-Newton covariance it also
/// counts what varies from window to window (each window's initial state is measured, not
/// known), so it is the honest figure for a record of a few windows. None with fewer than 3
/// windows.
pub fn jackknife(
    params: &Params,
    knobs: &[Knob],
    free: &FreeSet,
    channels: &[Channel],
) -> Option<BTreeMap<String, f64>> {
    if knobs.is_empty() {
        return None;
    }
    let value = |p: &Params, k: &Knob| match k {
        Knob::Base(q) => values_of(p)[q.index()],
        Knob::Effect(id, key) => effect_value(p, id, key).unwrap_or(f64::NAN),
    };
    let se = jackknife_windows(channels, |kept: &[Channel], out: &mut Vec<f64>| {
        let r = refine(params, knobs, free, kept)?;
        out.extend(knobs.iter().map(|k| value(&r.params, k)));
        Some(())
    })?;
    Some(knobs.iter().map(Knob::name).zip(se).collect())
}

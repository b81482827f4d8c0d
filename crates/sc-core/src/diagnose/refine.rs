//! Output-error refinement of a diagnosed model: Levenberg-Marquardt on simulated versus
//! measured theta (and omega where measured) over the estimation data in windows of
//! [`SEGMENT_S`] seconds, each simulated from its own initial state, estimated with the
//! parameters (multiple shooting, [`crate::identify::shooting`]). The equation error differentiates measured signals and
//! is biased by their noise and by coarse sampling; the output error is not. The baseline and
//! the extended model are refined alike, so that their held-out comparison measures the
//! effects, not the refinement.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::candidates::Candidate;
use super::pieces::Piece;
use super::stats::autocorrelation_time;
use crate::effects::catalogue::catalogue;
use crate::identify::job::Intersample;
use crate::identify::polish::LmOptions;
use crate::identify::refine::{
    channel_reading, jackknife_windows, pool_weights_by_record, segments, Channel, LagStart,
    SEGMENT_S,
};
use crate::identify::shooting::{fit_joint_with_priors, fit_states, Prior};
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
    /// The crank-angle encoder's zero, rad ([`Params::theta_offset`]), with the centre of its
    /// prior (the zero the known parameters give, [`THETA_OFFSET_PRIOR`]).
    ThetaOffset {
        /// The prior's centre, rad.
        centre: f64,
    },
}

impl Knob {
    /// Name for messages: `m1`, `crank_viscous_damping.c_d`.
    pub fn name(&self) -> String {
        match self {
            Knob::Base(p) => p.name().to_string(),
            Knob::Effect(id, key) => format!("{id}.{key}"),
            Knob::ThetaOffset { .. } => THETA_OFFSET.to_string(),
        }
    }
}

/// The name of the encoder-zero knob in standard-error maps.
pub const THETA_OFFSET: &str = "theta_offset";

/// The search box of the encoder's zero around its prior's centre, rad: +-0.2 rad (11
/// degrees).
pub const THETA_OFFSET_RANGE: f64 = 0.2;

/// The prior standard deviation of the encoder's zero about the one the known parameters
/// give, rad: 2 mrad (0.11 degree), as far as a homed encoder's zero or the half count of an
/// encoder of 1024 counts (3.1e-3 rad) lies from it. Through gravity a zero shifts the phase of
/// the rod's first harmonic, as the sine part of a crank imbalance does; without a prior, a
/// baseline that lacks an imbalance took a zero of 0.053 rad to imitate it on a 20 ms record
/// (tests/design_input.rs). The data override the prior where they fix the zero better.
pub const THETA_OFFSET_PRIOR: f64 = 2e-3;

/// The knobs of a model: the baseline's free parameters, every parameter of the selected
/// effects but the ripple's integer k, and the encoder's zero with its prior about `zero`,
/// the known parameters' (rad). The zero is a nuisance of every model: an encoder that reads
/// a count rounded down sits half a count below the crank on average, and under noise that
/// hides its lattice nothing can centre it; left as it is, gravity and the geometry turn it
/// into a structured misfit that a damping or a torque-constant error would absorb.
pub fn knobs(free: &FreeSet, selected: &[Candidate], zero: f64) -> Vec<Knob> {
    let mut out: Vec<Knob> = free.free.iter().map(|p| Knob::Base(*p)).collect();
    out.push(Knob::ThetaOffset { centre: zero });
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
        Knob::ThetaOffset { centre } => (
            (centre - THETA_OFFSET_RANGE).max(-std::f64::consts::PI),
            (centre + THETA_OFFSET_RANGE).min(std::f64::consts::PI),
        ),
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

/// Every parameter of effect `id` in `p` (JSON key to value; empty when absent).
pub fn effect_parameters(p: &Params, id: &str) -> std::collections::BTreeMap<String, f64> {
    serde_json::to_value(p.effects)
        .ok()
        .and_then(|v| v.get(id).and_then(|e| e.as_object()).cloned())
        .map(|o| {
            o.into_iter()
                .filter_map(|(k, v)| Some((k, v.as_f64()?)))
                .collect()
        })
        .unwrap_or_default()
}

/// `params` with the knobs set to `x`; None when that is not a valid parameter set.
pub fn with_knobs(params: &Params, knobs: &[Knob], x: &[f64]) -> Option<Params> {
    let mut v = values_of(params);
    let mut fx = serde_json::to_value(params.effects).ok()?;
    for (k, xi) in knobs.iter().zip(x) {
        match k {
            Knob::Base(p) => v[p.index()] = *xi,
            Knob::Effect(id, key) => *fx.get_mut(*id)?.get_mut(*key)? = serde_json::json!(xi),
            Knob::ThetaOffset { .. } => {}
        }
    }
    let keep = params.effects.crank_viscous_damping.is_some();
    let mut p = with_values(params, &v, keep);
    p.effects = serde_json::from_value(fx).ok()?;
    if let Some(i) = knobs
        .iter()
        .position(|k| matches!(k, Knob::ThetaOffset { .. }))
    {
        p.theta_offset = x[i];
    }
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
    /// Weighted output-error sum of squares before and after (with the encoder zero's prior
    /// term, the objective the fit lowers).
    pub cost: (f64, f64),
    /// The weighted output errors at the optimum, window by window (the prior's row not
    /// among them).
    pub residuals: Vec<f64>,
    /// The Jacobian of those errors over the knobs and the window states there.
    pub jacobian: nalgebra::DMatrix<f64>,
    /// The windows' fitted states.
    pub states: Vec<crate::identify::shooting::State>,
}

/// One output-error window of a piece: its samples, its initial omega (rad/s, measured or
/// estimated), and the record's commands before it (the current lag's history).
#[derive(Debug, Clone)]
pub struct Window {
    /// The samples (theta, and omega where measured).
    pub trace: Trace,
    /// The initial omega, rad/s.
    pub omega0: f64,
    /// The times of the record's samples before the window, s ...
    pub lead_t: Vec<f64>,
    /// ... and their currents, A.
    pub lead_iq: Vec<f64>,
    /// The index of its piece among those given to [`windows`].
    pub piece: usize,
    /// How its current behaves between samples (its piece's [`Piece::reading`]).
    pub reading: Intersample,
}

/// Pieces as output-error windows of [`SEGMENT_S`]. Build the channels with [`channels`].
pub fn windows(pieces: &[Piece]) -> Vec<Window> {
    let mut out = Vec::new();
    for (piece, p) in pieces.iter().enumerate() {
        let mut at = 0;
        for mut w in segments(&p.trace, SEGMENT_S) {
            let start = at;
            at += w.len();
            if w.len() < 6 {
                continue;
            }
            let omega0 = w.omega.as_ref().map_or(0.0, |v| v[0]);
            if !p.omega_measured {
                w.omega = None;
            }
            w.alpha = None;
            w.x_b = None;
            w.v_b = None;
            let lead_t = [&p.lead_t[..], &p.trace.t[..start]].concat();
            let lead_iq = [&p.lead_iq[..], &p.trace.iq[..start]].concat();
            out.push(Window {
                trace: w,
                omega0,
                lead_t,
                lead_iq,
                piece,
                reading: p.reading,
            });
        }
    }
    out
}

/// The output-error channels of `windows`: one weight per channel and piece, from its
/// windows' noise levels (`identify::refine::pool_weights`; from the data alone, so that every model is
/// scored with the same weights); under `current_lag` each window's torque starts where the
/// record's earlier commands have brought it.
pub fn channels(windows: &[Window]) -> Vec<Channel<'_>> {
    let mut chans: Vec<Channel> = windows
        .iter()
        .map(|w| {
            let mut ch = channel_reading(&w.trace, w.omega0, w.reading);
            ch.lag_start = LagStart::After {
                t: &w.lead_t,
                iq: &w.lead_iq,
            };
            ch
        })
        .collect();
    let piece: Vec<usize> = windows.iter().map(|w| w.piece).collect();
    pool_weights_by_record(&mut chans, &piece);
    chans
}

/// Weighted output errors of `params` on `channels`, each window simulated from its own
/// fitted state (multiple shooting, [`crate::identify::shooting::fit_states`]): the likelihood
/// of what was measured, not of a first sample taken as exact. None when it cannot be
/// simulated.
pub fn residuals(params: &Params, channels: &[Channel]) -> Option<Vec<f64>> {
    fit_states(params, channels).map(|(r, _)| r)
}

/// Refine `knobs` of `params` on the estimation `channels` by output error with every
/// window's state estimated with them, and the encoder's zero under its prior
/// ([`fit_joint_with_priors`]). None when nothing can be simulated.
pub fn refine(
    params: &Params,
    knobs: &[Knob],
    free: &FreeSet,
    channels: &[Channel],
) -> Option<Refined> {
    refine_for(params, knobs, free, channels, MAX_ITER)
}

/// Most Levenberg-Marquardt iterations of a refinement.
pub const MAX_ITER: usize = 40;

/// Iterations every start of [`refine_best`] is given before the [`KEEP`] lowest go on.
pub const PROBE_ITER: usize = 3;

/// Starts of [`refine_best`] refined to convergence.
pub const KEEP: usize = 2;

/// [`refine`] from each of `starts`, keeping the lowest end. With more than [`KEEP`] starts,
/// each is first given [`PROBE_ITER`] iterations and only the [`KEEP`] lowest then go on to
/// convergence: a few iterations show which valley a start lies in far better than its own
/// cost does, at a fraction of refining every start in full. None when nothing can be
/// simulated.
pub fn refine_best(
    starts: &[Params],
    knobs: &[Knob],
    free: &FreeSet,
    channels: &[Channel],
) -> Option<Refined> {
    let lowest = |a: &Refined, b: &Refined| a.cost.1.total_cmp(&b.cost.1);
    let full = |ps: Vec<&Params>| {
        ps.par_iter()
            .filter_map(|p| refine(p, knobs, free, channels))
            .collect::<Vec<_>>()
            .into_iter()
            .min_by(lowest)
    };
    if starts.len() <= KEEP {
        return full(starts.iter().collect());
    }
    let mut probed: Vec<Refined> = starts
        .par_iter()
        .filter_map(|p| refine_for(p, knobs, free, channels, PROBE_ITER))
        .collect();
    probed.sort_by(lowest);
    probed.truncate(KEEP);
    full(probed.iter().map(|r| &r.params).collect())
}

fn refine_for(
    params: &Params,
    knobs: &[Knob],
    free: &FreeSet,
    channels: &[Channel],
    max_iter: usize,
) -> Option<Refined> {
    if knobs.is_empty() {
        return None;
    }
    let make = |x: &[f64]| with_knobs(params, knobs, x);
    let x0: Vec<f64> = knobs
        .iter()
        .map(|k| match k {
            Knob::Base(p) => values_of(params)[p.index()],
            Knob::Effect(id, key) => effect_value(params, id, key).unwrap_or(0.0),
            Knob::ThetaOffset { .. } => params.theta_offset,
        })
        .collect();
    let (lower, upper): (Vec<f64>, Vec<f64>) = knobs.iter().map(|k| bounds(free, k)).unzip();
    let x0: Vec<f64> = x0
        .iter()
        .zip(lower.iter().zip(&upper))
        .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
        .collect();
    // Converged when a step, and the undamped Gauss-Newton step after it, would lower the
    // cost by less than 1e-6 of itself (a few thousandths of a unit of the weighted chi-square
    // on these records: nothing a delta BIC can see).
    let opts = LmOptions {
        max_iter,
        ftol: 1e-6,
        xtol: 1e-8,
        fd_step: 1e-6,
        gtol: 1e-6,
        geodesic: true,
    };
    let priors: Vec<Prior> = knobs
        .iter()
        .enumerate()
        .filter_map(|(index, k)| match k {
            Knob::ThetaOffset { centre } => Some(Prior {
                index,
                centre: *centre,
                sigma: THETA_OFFSET_PRIOR,
            }),
            _ => None,
        })
        .collect();
    let shot = fit_joint_with_priors(make, &x0, (&lower, &upper), channels, &opts, &priors)?;
    // Covariance over the knobs and the states together; the knobs' block is their
    // marginal covariance, so the states' uncertainty is counted.
    // The zero's natural scale is an angle (it sits near 0, where its own size says nothing).
    let mut scale: Vec<f64> = shot
        .x
        .iter()
        .zip(knobs)
        .map(|(v, k)| match k {
            Knob::ThetaOffset { .. } => v.abs().max(1e-3),
            _ => v.abs().max(1e-12),
        })
        .collect();
    scale.extend(
        shot.states
            .iter()
            .flat_map(|s| [s[0].abs().max(1.0), s[1].abs().max(1.0)]),
    );
    // The prior's rows count in the covariance (they are information about the zero), not
    // in what is measured: the residuals and the Jacobian handed on are the windows' rows.
    let unc = at_optimum(&shot.jacobian, &shot.residuals, &scale);
    let n_win = shot.residuals.len() - priors.len();
    let mut residuals = shot.residuals;
    residuals.truncate(n_win);
    let inflate = autocorrelation_time(&residuals).sqrt();
    let stderr = knobs
        .iter()
        .zip(&unc.stderr)
        .map(|(k, s)| (k.name(), s * inflate))
        .collect();
    Some(Refined {
        params: with_knobs(params, knobs, &shot.x)?,
        stderr,
        cost: shot.cost,
        residuals,
        jacobian: shot.jacobian.rows(0, n_win).into_owned(),
        states: shot.states,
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
        Knob::ThetaOffset { .. } => p.theta_offset,
    };
    let se = jackknife_windows(channels, |kept: &[Channel], out: &mut Vec<f64>| {
        let r = refine(params, knobs, free, kept)?;
        out.extend(knobs.iter().map(|k| value(&r.params, k)));
        Some(())
    })?;
    Some(knobs.iter().map(Knob::name).zip(se).collect())
}

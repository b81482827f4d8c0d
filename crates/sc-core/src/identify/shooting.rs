//! Multiple shooting: the output error of windows whose initial states are estimated, not
//! taken from the data.
//!
//! The record is cut into windows ([`super::refine::SEGMENT_S`]). Window `w` is simulated
//! from its own state `s_w = (theta_w, omega_w)` (rad, rad/s) and compared with what was
//! measured in it: theta, and omega where it is measured. The states are nuisance
//! parameters of the likelihood. Fitting them with the model's parameters (or, for a fixed
//! model, alone: [`fit_states`]) makes the criterion the likelihood of the measurements
//! themselves: a window's first sample is one noisy sample like the others, and a speed
//! estimated by differentiating a coarse or quantised angle is not trusted as a state.
//!
//! The Jacobian is block-sparse: a model parameter moves every window, a window's state only
//! its own rows. [`fit_joint`] builds it so (forward differences: one whole-record
//! simulation per model parameter, one simulation of one window per state coordinate), so
//! the states add about two whole-record simulations per iteration, whatever their number.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::polish::{
    difference, fd_step, levenberg_marquardt, levenberg_marquardt_with, LmOptions, LmResult,
};
use super::refine::{window_errors, Channel};
use crate::params::Params;

/// A window's initial state: (theta rad, omega rad/s).
pub type State = [f64; 2];

/// Row offsets of each window's residuals, and the total.
fn offsets(channels: &[Channel]) -> (Vec<usize>, usize) {
    let mut at = Vec::with_capacity(channels.len());
    let mut n = 0;
    for ch in channels {
        at.push(n);
        n += ch.count();
    }
    (at, n)
}

/// The search box of a window's state around its measured start: theta +- 0.5 rad, omega +-
/// max(2 rad/s, half its size). Finite, so that the finite-difference steps stay finite.
fn state_box(ch: &Channel) -> (State, State) {
    let [th, w] = ch.start_state();
    let dw = (0.5 * w.abs()).max(2.0);
    ([th - 0.5, w - dw], [th + 0.5, w + dw])
}

/// Weighted output errors of `params` on every window from `states`; false when a
/// simulation fails.
pub fn errors(params: &Params, channels: &[Channel], states: &[State], out: &mut [f64]) -> bool {
    let (at, _) = offsets(channels);
    channels
        .iter()
        .zip(states)
        .zip(&at)
        .all(|((ch, s), k)| window_errors(params, ch, *s, &mut out[*k..*k + ch.count()]))
}

/// Options of the state fits: a few Gauss-Newton steps suffice, the problem is close to
/// linear in the state over a window.
const STATE_LM: LmOptions = LmOptions {
    max_iter: 20,
    ftol: 1e-10,
    xtol: 1e-10,
    fd_step: 1e-6,
    gtol: 1e-9,
    geodesic: false,
};

/// Fit one window's state for fixed `params`, from its measured start. None when it cannot be
/// simulated.
fn fit_state(params: &Params, ch: &Channel) -> Option<(State, Vec<f64>)> {
    let (lo, hi) = state_box(ch);
    let n = ch.count();
    let f = |x: &[f64], out: &mut [f64]| window_errors(params, ch, [x[0], x[1]], out);
    let start = ch.start_state_of(params);
    let start = [start[0].clamp(lo[0], hi[0]), start[1]];
    let r = levenberg_marquardt(f, &start, &lo, &hi, n, &STATE_LM)?;
    Some(([r.x[0], r.x[1]], r.residuals))
}

/// For a fixed model: every window's state fitted (in parallel, deterministic), and the
/// weighted output errors at those states. None when a window cannot be simulated.
pub fn fit_states(params: &Params, channels: &[Channel]) -> Option<(Vec<f64>, Vec<State>)> {
    let fits: Vec<Option<(State, Vec<f64>)>> = channels
        .par_iter()
        .map(|ch| fit_state(params, ch))
        .collect();
    let mut res = Vec::new();
    let mut states = Vec::with_capacity(channels.len());
    for f in fits {
        let (s, r) = f?;
        states.push(s);
        res.extend(r);
    }
    Some((res, states))
}

/// The outcome of a joint fit.
#[derive(Debug, Clone)]
pub struct Shot {
    /// The model parameters (the first `k` entries of the solver's vector).
    pub x: Vec<f64>,
    /// The windows' states.
    pub states: Vec<State>,
    /// Weighted output errors at the optimum.
    pub residuals: Vec<f64>,
    /// The sum of squares at the start (the given parameters, each window's states fitted)
    /// and at the end.
    pub cost: (f64, f64),
    /// The Jacobian over the model parameters and the states (columns: x, then the states
    /// window by window).
    pub jacobian: DMatrix<f64>,
    /// Solver iterations.
    pub iterations: usize,
}

/// Fit the model parameters `x` (through `make`: None where `x` is not a valid model) and
/// every window's state together, by bounded Levenberg-Marquardt with the block-sparse
/// Jacobian (module documentation). The states start fitted to the starting model, so the
/// reported start cost is what the starting model achieves by this same criterion; the
/// solver only accepts steps that lower the cost, so the end is never worse than the start.
pub fn fit_joint<M>(
    make: M,
    x0: &[f64],
    bounds: (&[f64], &[f64]),
    channels: &[Channel],
    opts: &LmOptions,
) -> Option<Shot>
where
    M: Fn(&[f64]) -> Option<Params> + Sync,
{
    fit_joint_with_priors(make, x0, bounds, channels, opts, &[])
}

/// A Gaussian prior on one model parameter: the residual `(x[index] - centre) / sigma`,
/// appended after the windows' rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// The parameter's index in `x`.
    pub index: usize,
    /// Its prior mean.
    pub centre: f64,
    /// Its prior standard deviation (> 0).
    pub sigma: f64,
}

impl Prior {
    fn residual(&self, x: &[f64]) -> f64 {
        (x[self.index] - self.centre) / self.sigma
    }
}

/// [`fit_joint`] with Gaussian priors on some model parameters: each adds one residual row
/// after the windows' (so to the cost, the residuals and the Jacobian of the [`Shot`]).
pub fn fit_joint_with_priors<M>(
    make: M,
    x0: &[f64],
    bounds: (&[f64], &[f64]),
    channels: &[Channel],
    opts: &LmOptions,
    priors: &[Prior],
) -> Option<Shot>
where
    M: Fn(&[f64]) -> Option<Params> + Sync,
{
    let k = x0.len();
    let (at, n_win) = offsets(channels);
    let n_res = n_win + priors.len();
    let p0 = make(x0)?;
    let (r0, s0) = fit_states(&p0, channels)?;
    let cost0: f64 = r0.iter().map(|v| v * v).sum::<f64>()
        + priors.iter().map(|p| p.residual(x0).powi(2)).sum::<f64>();
    let mut z0: Vec<f64> = x0.to_vec();
    let mut lower = bounds.0.to_vec();
    let mut upper = bounds.1.to_vec();
    for (ch, s) in channels.iter().zip(&s0) {
        let (lo, hi) = state_box(ch);
        z0.extend_from_slice(s);
        lower.extend_from_slice(&lo);
        upper.extend_from_slice(&hi);
    }
    let states_of =
        |z: &[f64]| -> Vec<State> { z[k..].chunks_exact(2).map(|c| [c[0], c[1]]).collect() };
    let f = |z: &[f64], out: &mut [f64]| match make(&z[..k]) {
        Some(p) => {
            for (o, prior) in out[n_win..].iter_mut().zip(priors) {
                *o = prior.residual(z);
            }
            errors(&p, channels, &states_of(z), &mut out[..n_win])
        }
        None => false,
    };
    let step = |j: usize, z: &[f64]| fd_step(opts.fd_step, z[j], lower[j], upper[j]);
    let jac = |z: &[f64], r: &[f64]| -> DMatrix<f64> {
        let mut m = DMatrix::zeros(n_res, z.len());
        // Model columns: every window moves.
        let cols: Vec<Vec<f64>> = (0..k)
            .into_par_iter()
            .map(|j| {
                let side = |target: f64| -> Option<(f64, Vec<f64>)> {
                    let mut zs = z.to_vec();
                    zs[j] = target;
                    let mut out = vec![0.0; n_res];
                    (zs[j] != z[j] && f(&zs, &mut out)).then_some((zs[j], out))
                };
                // Forward differences (backward at the upper bound): one simulation of the
                // whole record per parameter, accurate to O(h) = 1e-6 relative, which the
                // solver's steps do not notice.
                let h = step(j, z);
                forward(
                    side((z[j] + h).min(upper[j])),
                    || side((z[j] - h).max(lower[j])),
                    (z[j], r),
                )
            })
            .collect();
        for (j, c) in cols.iter().enumerate() {
            m.column_mut(j).copy_from_slice(c);
        }
        // State columns: only the window's own rows.
        let Some(p) = make(&z[..k]) else {
            return m;
        };
        let blocks: Vec<[Vec<f64>; 2]> = channels
            .par_iter()
            .enumerate()
            .map(|(w, ch)| {
                let rows = at[w]..at[w] + ch.count();
                let base = [z[k + 2 * w], z[k + 2 * w + 1]];
                let col = |c: usize| {
                    let j = k + 2 * w + c;
                    let side = |target: f64| -> Option<(f64, Vec<f64>)> {
                        let mut s = base;
                        s[c] = target;
                        let mut out = vec![0.0; ch.count()];
                        (s[c] != base[c] && window_errors(&p, ch, s, &mut out))
                            .then_some((s[c], out))
                    };
                    let h = step(j, z);
                    forward(
                        side((z[j] + h).min(upper[j])),
                        || side((z[j] - h).max(lower[j])),
                        (z[j], &r[rows.clone()]),
                    )
                };
                [col(0), col(1)]
            })
            .collect();
        for (w, b) in blocks.iter().enumerate() {
            for (c, v) in b.iter().enumerate() {
                m.view_mut((at[w], k + 2 * w + c), (v.len(), 1))
                    .copy_from_slice(v);
            }
        }
        m
    };
    let LmResult {
        x: z,
        cost,
        residuals,
        jacobian,
        iterations,
        ..
    } = levenberg_marquardt_with(f, jac, &z0, &lower, &upper, n_res, opts)?;
    Some(Shot {
        x: z[..k].to_vec(),
        states: states_of(&z),
        residuals,
        cost: (cost0, cost),
        jacobian,
        iterations,
    })
}

/// A forward difference (a backward one where the forward side is out of reach).
fn forward(
    up: Option<(f64, Vec<f64>)>,
    down: impl FnOnce() -> Option<(f64, Vec<f64>)>,
    centre: (f64, &[f64]),
) -> Vec<f64> {
    match up {
        Some(p) => difference(Some(p), None, centre),
        None => difference(None, down(), centre),
    }
}

#[cfg(test)]
mod tests;

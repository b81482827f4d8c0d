//! The score (Lagrange-multiplier) test of every candidate at the current model, on the
//! output-error likelihood of the estimation data.
//!
//! At the current model's optimum (its knobs and every window's state fitted: residuals r,
//! Jacobian J0), a candidate adds parameters beta at beta = 0 with sensitivities Jc = d r /
//! d beta. To first order the best fit with the candidate lowers the sum of squares by
//!
//! ```text
//! dSSE = r^T Jp (Jp^T Jp)^-1 Jp^T r,   Jp = (I - P0) Jc
//! ```
//!
//! with P0 the projection on the columns of J0 (the current knobs and states may move with
//! the candidate). It is the score statistic times sigma^2: the gradient of the likelihood
//! along the candidate's parameters, weighed by their Fisher information, with the nuisance
//! parameters profiled out. One simulation per candidate parameter gives every candidate's
//! predicted gain, so all of them (every ripple order, the lag) are ranked by the criterion
//! that decides, and only the most promising are refitted in full.
//!
//! The sensitivities are secants over small steps (a tenth of a typical effect); for the
//! lag, from T_c = 0 to 2 ms; the spring's preload enters as a constant slider force.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::candidates::Candidate;
use crate::identify::refine::Channel;
use crate::identify::shooting::{errors, State};
use crate::params::Params;

/// One perturbation: `(effect, [(key, step)])` written on top of the model (added to the
/// value it has, 0 when absent).
type Perturbation = (&'static str, Vec<(&'static str, f64)>);

/// The perturbations that span a candidate's parameters near zero.
fn perturbations(c: &Candidate) -> Vec<Perturbation> {
    let half_pi = std::f64::consts::FRAC_PI_2;
    match c.id {
        "crank_viscous_damping" => vec![(c.id, vec![("c_d", 1e-5)])],
        "slider_coulomb_friction" => vec![(c.id, vec![("f_c", 1e-2)])],
        "slider_viscous_friction" => vec![(c.id, vec![("c_s", 5e-2)])],
        "motor_coulomb_friction" => vec![(c.id, vec![("tau_c", 2e-4)])],
        "external_slider_force" => vec![(c.id, vec![("f_e", 2e-2)])],
        "torque_constant_error" => vec![(c.id, vec![("eps", 2e-3)])],
        "current_lag" => vec![(c.id, vec![("t_c", 2e-3)])],
        "crank_imbalance" => vec![
            (c.id, vec![("mu_e", 5e-5), ("psi", 0.0)]),
            (c.id, vec![("mu_e", 5e-5), ("psi", half_pi)]),
        ],
        "torque_ripple" => {
            let k = f64::from(c.k.unwrap_or(1));
            vec![
                (c.id, vec![("a", 2e-4), ("k", k), ("psi", 0.0)]),
                (c.id, vec![("a", 2e-4), ("k", k), ("psi", half_pi)]),
            ]
        }
        "slider_spring" => vec![
            (c.id, vec![("k_s", 1.0), ("x0", 0.0)]),
            ("external_slider_force", vec![("f_e", 2e-2)]),
        ],
        _ => Vec::new(),
    }
}

/// `p` with the perturbation written in; the step actually taken (the first key's). None when
/// it is not a valid model.
fn perturbed(p: &Params, (id, keys): &Perturbation) -> Option<(Params, f64)> {
    let mut fx = serde_json::to_value(p.effects).ok()?;
    let obj = fx.as_object_mut()?;
    let entry = obj
        .entry(id.to_string())
        .or_insert_with(|| serde_json::json!({}));
    let was_absent = entry.as_object().is_none_or(|o| o.is_empty());
    for (i, (key, step)) in keys.iter().enumerate() {
        let old = entry.get(*key).and_then(|v| v.as_f64()).unwrap_or(0.0);
        // The first key is the amplitude (added); the others (k, psi, x0) are set, and only
        // on an effect that was absent.
        let v = if i == 0 {
            old + step
        } else if was_absent {
            *step
        } else {
            old
        };
        entry[*key] = serde_json::json!(v);
    }
    let mut out = p.clone();
    out.effects = serde_json::from_value(fx).ok()?;
    out.validate().ok()?;
    Some((out, keys[0].1))
}

/// The current model at its optimum on the estimation windows.
pub struct AtOptimum<'a> {
    /// Its parameters.
    pub params: &'a Params,
    /// The weighted output errors there.
    pub residuals: &'a [f64],
    /// Their Jacobian over the knobs and the states.
    pub jacobian: &'a DMatrix<f64>,
    /// The windows' states.
    pub states: &'a [State],
}

/// Predicted decrease of the estimation output-error sum of squares for each candidate
/// (module documentation); None where its sensitivities cannot be simulated.
pub fn predicted_gains(
    at: &AtOptimum,
    channels: &[Channel],
    cands: &[Candidate],
) -> Vec<Option<f64>> {
    let n = at.residuals.len();
    let r = DVector::from_column_slice(at.residuals);
    // An orthonormal basis of the current columns (rank-revealing through the SVD).
    let q0 = basis(at.jacobian);
    let sens = |pert: &Perturbation| -> Option<Vec<f64>> {
        let (p, h) = perturbed(at.params, pert)?;
        let mut out = vec![0.0; n];
        errors(&p, channels, at.states, &mut out).then_some(())?;
        Some(
            out.iter()
                .zip(at.residuals)
                .map(|(a, b)| (a - b) / h)
                .collect(),
        )
    };
    cands
        .par_iter()
        .map(|c| {
            let cols: Vec<Vec<f64>> = perturbations(c)
                .iter()
                .map(sens)
                .collect::<Option<Vec<_>>>()?;
            if cols.is_empty() {
                return None;
            }
            let mut jc = DMatrix::from_fn(n, cols.len(), |i, j| cols[j][i]);
            if let Some(q) = &q0 {
                jc -= q * (q.transpose() * &jc);
            }
            let qc = basis(&jc)?;
            let proj = qc.transpose() * &r;
            Some(proj.norm_squared())
        })
        .collect()
}

/// Orthonormal basis of the column space of `a` (singular vectors above 1e-10 of the
/// largest singular value); None when `a` is empty, zero or not finite.
fn basis(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    if a.ncols() == 0 || !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    // Scale columns to unit norm first: the states and the knobs differ by many decades.
    let norms: Vec<f64> = a.column_iter().map(|c| c.norm()).collect();
    let keep: Vec<usize> = (0..a.ncols()).filter(|j| norms[*j] > 0.0).collect();
    if keep.is_empty() {
        return None;
    }
    let s = DMatrix::from_fn(a.nrows(), keep.len(), |i, j| {
        a[(i, keep[j])] / norms[keep[j]]
    });
    // Checked: finite input, an iteration cap (None otherwise).
    let svd = crate::identify::lsq::svd(s, true, false, "the score test's basis").ok()?;
    let u = svd.u?;
    let top = svd.singular_values.max();
    let cols: Vec<usize> = (0..svd.singular_values.len())
        .filter(|i| svd.singular_values[*i] > 1e-10 * top)
        .collect();
    (!cols.is_empty()).then(|| DMatrix::from_fn(a.nrows(), cols.len(), |i, j| u[(i, cols[j])]))
}

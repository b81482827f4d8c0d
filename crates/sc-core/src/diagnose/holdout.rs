//! Prediction on held-out data, as MATLAB's `compare` does it: the model is simulated over each
//! held-out piece from the piece's first measured state (theta, omega; and the lagged torque
//! under `current_lag`), driven by the piece's own iq, and compared with what was measured.
//!
//! The fit is the normalised RMS error of omega, `100 (1 - |w - w_sim| / |w - mean(w)|)`
//! percent over all pieces (100 is perfect, 0 is no better than the mean, negative is worse).
//! omega is the measured speed, or the estimated one where the trace has none.

use serde::Serialize;

use super::pieces::{lag_filter, Piece};
use crate::dynamics::Model;
use crate::identify::report::resim_method;
use crate::params::Params;
use crate::simulate::{simulate, SimOptions};

/// Held-out prediction figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// RMS of simulated minus measured theta, rad.
    pub theta_rms: f64,
    /// RMS of simulated minus measured omega, rad/s.
    pub omega_rms: f64,
    /// NRMSE fit of omega, percent (module documentation).
    pub fit_percent: f64,
}

impl Score {
    /// The score of a model that cannot be simulated.
    pub fn failed() -> Score {
        Score {
            theta_rms: f64::INFINITY,
            omega_rms: f64::INFINITY,
            fit_percent: f64::NEG_INFINITY,
        }
    }
}

/// Simulated theta and omega at the piece's samples, or None when the simulation fails.
pub fn predict(params: &Params, piece: &Piece) -> Option<(Vec<f64>, Vec<f64>)> {
    let tr = &piece.trace;
    let n = tr.len();
    let omega = tr.omega.as_ref()?;
    let t0 = tr.t[0];
    let span = tr.t[n - 1] - t0;
    let dt = span / (n - 1) as f64;
    let model = Model::new(params).ok()?;
    let torque0 = params.effects.current_lag.map_or(0.0, |lag| {
        lag_filter(piece, lag.t_c)[0] * model.commanded_torque(1.0)
    });
    let input = crate::identify::refine::trace_input(tr, piece.reading);
    let opts = SimOptions {
        t_end: span,
        dt,
        method: resim_method(dt),
        theta0: params.mechanical_angle(tr.theta[0]),
        omega0: omega[0],
        torque0,
        ..SimOptions::default()
    };
    let sim = simulate(params, &input, &opts).ok()?;
    let m = sim.trace.len();
    let w = sim.trace.omega?;
    // A run one sample short (rounding of t_end / dt) repeats its last sample.
    let pick = |v: &[f64]| (0..n).map(|i| v[i.min(m - 1)]).collect::<Vec<f64>>();
    Some((pick(&sim.trace.theta), pick(&w)))
}

/// Simulated (theta, omega) of one piece, None where the simulation failed.
pub type Prediction = Option<(Vec<f64>, Vec<f64>)>;

/// Predictions of `params` on every piece with their combined score.
pub fn score(params: &Params, pieces: &[Piece]) -> (Score, Vec<Prediction>) {
    let preds: Vec<_> = pieces.iter().map(|p| predict(params, p)).collect();
    if preds.iter().any(Option::is_none) {
        return (Score::failed(), preds);
    }
    let (mut e_th, mut e_w, mut n) = (0.0, 0.0, 0usize);
    let mut all_w: Vec<f64> = Vec::new();
    for (p, pred) in pieces.iter().zip(&preds) {
        let (th, w) = pred.as_ref().expect("checked above");
        let tr = &p.trace;
        let wm = tr.omega.as_ref().expect("pieces carry omega");
        for i in 0..tr.len() {
            e_th += (th[i] - tr.theta[i]).powi(2);
            e_w += (w[i] - wm[i]).powi(2);
        }
        n += tr.len();
        all_w.extend_from_slice(wm);
    }
    let mean = all_w.iter().sum::<f64>() / all_w.len() as f64;
    let spread = all_w.iter().map(|w| (w - mean).powi(2)).sum::<f64>().sqrt();
    let fit_percent = if spread > 0.0 {
        100.0 * (1.0 - e_w.sqrt() / spread)
    } else {
        f64::NAN
    };
    (
        Score {
            theta_rms: (e_th / n as f64).sqrt(),
            omega_rms: (e_w / n as f64).sqrt(),
            fit_percent,
        },
        preds,
    )
}

/// The equation error (Eq. 36) of `params` at every sample of `pieces`, N m, with the
/// delivered torque lagged under `current_lag` (from tau = 0 at the start of each recording).
pub fn equation_residuals(params: &Params, pieces: &[Piece]) -> Option<Vec<f64>> {
    let model = Model::new(params).ok()?;
    let per_amp = model.commanded_torque(1.0);
    let mut out = Vec::new();
    for p in pieces {
        let tr = &p.trace;
        let (w, a) = (tr.omega.as_ref()?, tr.alpha.as_ref()?);
        let lagged = params.effects.current_lag.map(|l| lag_filter(p, l.t_c));
        for i in 0..tr.len() {
            let torque = match &lagged {
                Some(f) => f[i] * per_amp,
                None => per_amp * tr.iq[i],
            };
            out.push(model.residual(tr.theta[i], w[i], a[i], torque));
        }
    }
    Some(out)
}

//! What a model gets wrong on the held-out data: its prediction (simulated from each piece's
//! first measured state), its held-out equation error with whiteness and structure tests, and
//! the residual floor of its replica (the model's own simulation, measured like the data and
//! differentiated the same way: what a right model leaves).

use super::holdout::{equation_residuals, score, Prediction};
use super::pieces::Piece;
use super::refine::{channels, residuals, windows};
use super::report::{ResidualTests, Section};
use super::stats::{binned, edges, effective_samples, quantile_edges, whiteness};
use crate::derivative::estimate_noise;
use crate::dynamics::Model as Dynamics;
use crate::encoder::lattice;
use crate::identify::job::prepare;
use crate::input::Input;
use crate::measure::Measurement;
use crate::params::Params;
use crate::simulate::{simulate, SimOptions};
use crate::trace::Trace;

/// Lags of the whiteness test.
pub const WHITENESS_LAGS: usize = 25;

/// Replicas behind the residual floor.
pub const REPLICAS: u64 = 2;

/// Residual tests of a held-out equation-error residual `r` of `params`.
fn residual_tests(
    r: &[f64],
    params: &Params,
    held: &[Piece],
    replica_rms: f64,
    output: Option<f64>,
) -> ResidualTests {
    let n = r.len();
    let n_eff = effective_samples(r);
    let geo = Dynamics::new(params).map(|m| *m.geometry()).ok();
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
        equation_rms: (r.iter().map(|v| v * v).sum::<f64>() / n.max(1) as f64).sqrt(),
        effective_samples: n_eff,
        whiteness: whiteness(r, WHITENESS_LAGS),
        structure,
        replica_equation_rms: replica_rms,
        output_ratio: output.and_then(|ms| output_ratio(params, held, ms)),
    }
}

/// Mean square of the weighted held-out output errors of `params` on `pieces` (window
/// states fitted with the model fixed, [`residuals`]).
fn output_mean_square(params: &Params, pieces: &[Piece]) -> Option<f64> {
    let w = windows(pieces);
    let r = residuals(params, &channels(&w))?;
    (!r.is_empty()).then(|| r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64)
}

/// The held-out output error's mean square on the data (`data`, the model's own held-out
/// windows) over that on [`REPLICAS`] replicas made by the model itself ([`replica`]): what
/// structure the measured channels hold beyond what a right model leaves, judged on the
/// measurements themselves (at 20 ms the equation error's derivatives are as noisy as the
/// effects).
fn output_ratio(params: &Params, held: &[Piece], data: f64) -> Option<f64> {
    let mut total = 0.0;
    for seed in 1..=REPLICAS {
        total += output_mean_square(params, &replica(params, held, seed)?)?;
    }
    let floor = total / REPLICAS as f64;
    (floor > 0.0 && data.is_finite()).then_some(data / floor)
}

/// The measurement of a raw piece as the data shows it: the encoder's quantisation where the
/// angle lies on a lattice ([`lattice`]; with the noise found on top of the counts), else
/// noise levels estimated from the signals; omega dropped where it was not measured.
fn measurement_like(raw: &Trace, seed: u64) -> Measurement {
    // An angle on an encoder's lattice is quantised like it, not given Gaussian noise alone: at
    // the speeds where a sample period spans nearly a whole number of counts the quantisation
    // error varies slowly, a structure that white noise of the same size lacks and that a
    // right model leaves too.
    let lat = lattice(&raw.theta);
    Measurement {
        counts_per_rev: lat.map(|l| l.counts),
        theta_noise: match lat {
            Some(l) => l.noise,
            None => estimate_noise(&raw.theta),
        },
        omega_noise: raw.omega.as_deref().map_or(0.0, estimate_noise),
        drop_omega: raw.omega.is_none(),
        drop_alpha: raw.alpha.is_none(),
        drop_slider: true,
        seed,
    }
}

/// The held-out equation-error RMS a right model leaves: `model` simulated over each held-out
/// piece (from its measured first state, under its iq), measured like the data, derivatives
/// estimated the same way, and the residual of the same model taken; the mean over
/// [`REPLICAS`] noise draws.
fn replica_rms(params: &Params, held: &[Piece]) -> f64 {
    let mut total = 0.0;
    let mut count = 0usize;
    for seed in 1..=REPLICAS {
        let Some(pieces) = replica(params, held, seed) else {
            return f64::NAN;
        };
        let Some(r) = equation_residuals(params, &pieces) else {
            return f64::NAN;
        };
        total += r.iter().map(|v| v * v).sum::<f64>();
        count += r.len();
    }
    (total / count.max(1) as f64).sqrt()
}

/// A replica of `pieces` made by `params` itself: simulated over each piece's raw samples
/// from its first state under its iq, measured like the data (noise levels estimated from the
/// signals, draw `seed`), derivatives estimated the same way. None when it cannot be made.
pub fn replica(params: &Params, pieces: &[Piece], seed: u64) -> Option<Vec<Piece>> {
    let mut out = Vec::new();
    for p in pieces {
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
        let mut tr = simulate(params, &input, &opts).ok()?.trace;
        tr.t = tr.t.iter().map(|t| t + t0).collect();
        let like = measurement_like(raw, seed * 7919 + out.len() as u64);
        let mut measured = like.apply(&tr);
        if let Some(n) = like.counts_per_rev {
            // Centred like the data (`pieces::piece`).
            let half = std::f64::consts::PI / n as f64;
            measured.theta.iter_mut().for_each(|t| *t += half);
        }
        let (prepared, _) = prepare(measured).ok()?;
        out.push(Piece {
            name: p.name.clone(),
            trace: prepared,
            omega_measured: p.omega_measured,
            lead_t: p.lead_t.clone(),
            lead_iq: p.lead_iq.clone(),
            notes: Vec::new(),
            raw: tr,
        });
    }
    Some(out)
}

/// The section of the report for a model with `params`, and its predictions; with `output`
/// (the held-out output error's mean square of a model refined by output error) the
/// output-error test too ([`ResidualTests::output_ratio`]).
pub fn section(params: &Params, held: &[Piece], output: Option<f64>) -> (Section, Vec<Prediction>) {
    let (s, preds) = score(params, held);
    let r = equation_residuals(params, held).unwrap_or_default();
    let rr = replica_rms(params, held);
    (
        Section {
            parameters: params.clone(),
            holdout: s,
            residual_tests: residual_tests(&r, params, held, rr, output),
        },
        preds,
    )
}

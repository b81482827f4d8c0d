//! What a model gets wrong on the held-out data: its prediction (simulated from each piece's
//! first measured state), its held-out equation error with whiteness and structure tests, and
//! the residual floor of its replica (the model's own simulation, measured like the data and
//! differentiated the same way: what a right model leaves).

use super::holdout::{equation_residuals, score, Prediction};
use super::pieces::{same_record, Piece};
use super::refine::{channels, residuals, windows};
use super::report::{MeasurementModel, ResidualTests, Section};
use super::stats::{binned, edges, effective_samples, quantile_edges, whiteness};
use crate::derivative::estimate_noise_beside;
use crate::dynamics::Model as Dynamics;
use crate::encoder::lattice;
use crate::identify::job::prepare;
use crate::identify::refine::{lagged_command, split_errors, Channel};
use crate::identify::shooting::fit_states;
use crate::measure::Measurement;
use crate::params::Params;
use crate::simulate::{simulate, SimOptions};

/// Lags of the whiteness test.
pub const WHITENESS_LAGS: usize = 25;

/// Replicas behind the residual floor.
pub const REPLICAS: u64 = 2;

/// Residual tests of a held-out equation-error residual `r` of `params`.
fn residual_tests(
    r: &[f64],
    params: &Params,
    held: &[Piece],
    (replica_rms, like): (f64, &[Measurement]),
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
        output_ratio: output.and_then(|ms| output_ratio(params, held, like, ms)),
        measurement: like.first().map(MeasurementModel::from),
    }
}

/// Mean square of the weighted held-out output errors of `params` on `pieces` (window
/// states fitted with the model fixed, [`residuals`]), each channel weighted as in `weights`
/// (the data's own channels, window for window: a replica is scored with the data's weights,
/// not with weights from its own noise levels, which differ from the data's by chance).
fn output_mean_square(params: &Params, pieces: &[Piece], weights: &[Channel]) -> Option<f64> {
    let w = windows(pieces);
    let mut chans = channels(&w);
    if chans.len() != weights.len() {
        return None;
    }
    for (c, like) in chans.iter_mut().zip(weights) {
        c.weigh_like(like);
    }
    let r = residuals(params, &chans)?;
    (!r.is_empty()).then(|| r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64)
}

/// The held-out output error's mean square on the data (`data`, the model's own held-out
/// windows) over that on [`REPLICAS`] replicas made by the model itself ([`replica`]), scored
/// with the data's weights: what structure the measured channels hold beyond what a right
/// model leaves, judged on the measurements themselves (at 20 ms the equation error's
/// derivatives are as noisy as the effects).
fn output_ratio(params: &Params, held: &[Piece], like: &[Measurement], data: f64) -> Option<f64> {
    let data_windows = windows(held);
    let weights = channels(&data_windows);
    let mut total = 0.0;
    for seed in 1..=REPLICAS {
        total += output_mean_square(params, &replica(params, held, like, seed)?, &weights)?;
    }
    let floor = total / REPLICAS as f64;
    (floor > 0.0 && data.is_finite()).then_some(data / floor)
}

/// The measurement of each of `pieces` as the data shows it (draw 0; the replicas set their
/// own seeds), judged on the whole recording each piece belongs to: the piece and the parts
/// of `context` from the same trace ([`same_record`]; the estimation head of a held-out tail).
/// The encoder's quantisation where the angle lies on a lattice ([`lattice`]; with the noise
/// found on top of the counts), else noise levels estimated from the signals; omega dropped
/// where it was not measured. A held-out tail alone can be too short to show its lattice or
/// to estimate its noise.
///
/// A signal's noise is estimated from its high-order differences
/// ([`crate::derivative::estimate_noise`]), an upper bound where the motion, not the noise,
/// dominates them: at 20 ms it can be ten times the noise, and a replica that noisy hides
/// what the data hold beyond it (output ratios of 0.06 to 0.5 on disturbances outside the
/// catalogue, and of 0.00 on null traces, on the 156-case sweep). What `params` leaves of
/// the recording in its output-error windows, each from its fitted state ([`fit_states`]),
/// carries far less motion, so the noise is estimated beside it too and the smaller bound
/// taken ([`estimate_noise_beside`]).
pub fn measurements(params: &Params, pieces: &[Piece], context: &[Piece]) -> Vec<Measurement> {
    pieces
        .iter()
        .map(|p| {
            let mut record: Vec<&Piece> = context
                .iter()
                .filter(|q| same_record(p, q) && q.name != p.name)
                .collect();
            record.push(p);
            record.sort_by(|a, b| a.raw.t[0].total_cmp(&b.raw.t[0]));
            measurement_like(params, &record)
        })
        .collect()
}

/// The measurement of one recording, its parts `record` in time order.
fn measurement_like(params: &Params, record: &[&Piece]) -> Measurement {
    // An angle on an encoder's lattice is quantised like it, not given Gaussian noise alone: at
    // the speeds where a sample period spans nearly a whole number of counts the quantisation
    // error varies slowly, a structure that white noise of the same size lacks and that a
    // right model leaves too.
    let theta: Vec<f64> = record
        .iter()
        .flat_map(|p| p.raw.theta.iter().copied())
        .collect();
    let omega: Option<Vec<f64>> = record
        .iter()
        .map(|p| p.raw.omega.as_deref())
        .collect::<Option<Vec<_>>>()
        .map(|parts| parts.concat());
    let omega_measured = record.iter().all(|p| p.omega_measured);
    let lat = lattice(&theta);
    let (mut theta_left, mut omega_left) = (Vec::new(), Vec::new());
    if lat.is_none() || omega_measured {
        let wins = windows(&record.iter().map(|p| (*p).clone()).collect::<Vec<_>>());
        let chans = channels(&wins);
        if let Some((e, _)) = fit_states(params, &chans) {
            (theta_left, omega_left) = split_errors(&chans, &e);
        }
    }
    Measurement {
        counts_per_rev: lat.map(|l| l.counts),
        theta_noise: match lat {
            Some(l) => l.noise,
            None => estimate_noise_beside(&theta, &theta_left),
        },
        omega_noise: omega
            .as_deref()
            .map_or(0.0, |w| estimate_noise_beside(w, &omega_left)),
        drop_omega: omega.is_none(),
        drop_alpha: record.iter().any(|p| p.raw.alpha.is_none()),
        drop_slider: true,
        seed: 0,
    }
}

/// The held-out equation-error RMS a right model leaves: `model` simulated over each held-out
/// piece (from its measured first state, under its iq), measured like the data, derivatives
/// estimated the same way, and the residual of the same model taken; the mean over
/// [`REPLICAS`] noise draws.
fn replica_rms(params: &Params, held: &[Piece], like: &[Measurement]) -> f64 {
    let mut total = 0.0;
    let mut count = 0usize;
    for seed in 1..=REPLICAS {
        let Some(pieces) = replica(params, held, like, seed) else {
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

/// The delivered torque (N m) at `at` (s) under `model`'s current lag after the record's
/// commands `(t, iq)` before it, from tau = 0 at the record's start; 0 without a lag.
fn lag_torque(model: &Dynamics, t: &[f64], iq: &[f64], at: f64) -> f64 {
    model.current_lag().map_or(0.0, |t_c| {
        model.commanded_torque(lagged_command(t, iq, at, t_c))
    })
}

/// A replica of `pieces` made by `params` itself: simulated over each piece's raw samples
/// from its first state under its iq, measured like the data (`like`, one per piece, from
/// [`measurements`]; draw `seed`), derivatives estimated the same way. None when it cannot be
/// made.
pub fn replica(
    params: &Params,
    pieces: &[Piece],
    like: &[Measurement],
    seed: u64,
) -> Option<Vec<Piece>> {
    let model = Dynamics::new(params).ok()?;
    let mut out = Vec::new();
    for (p, like) in pieces.iter().zip(like) {
        let raw = &p.raw;
        let n = raw.len();
        let t0 = raw.t[0];
        let span = raw.t[n - 1] - t0;
        let dt = span / (n - 1) as f64;
        let input = crate::identify::refine::trace_input(raw, p.reading);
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
            theta0: params.mechanical_angle(raw.theta[0]),
            omega0: w0,
            torque0: lag_torque(&model, &p.lead_t, &p.lead_iq, t0),
            ..SimOptions::default()
        };
        let mut tr = simulate(params, &input, &opts).ok()?.trace;
        // The simulation samples at k dt, which can fall an ulp before the record's own
        // t - t0; its iq there is then the previous sample's, and a replica holding that would
        // not be the record its own simulation made. The record's times and currents are the
        // ones that were applied.
        if tr.len() == n {
            tr.t.clone_from(&raw.t);
            tr.iq.clone_from(&raw.iq);
        } else {
            tr.t = tr.t.iter().map(|t| t + t0).collect();
        }
        let like = Measurement {
            seed: seed * 7919 + out.len() as u64,
            ..*like
        };
        let mut measured = like.apply(&tr);
        if let Some(n) = like.counts_per_rev {
            // Centred like the data (`pieces::centred`).
            let half = std::f64::consts::PI / n as f64;
            measured.theta.iter_mut().for_each(|t| *t += half);
        }
        let (prepared, _) = prepare(measured).ok()?;
        out.push(Piece {
            name: p.name.clone(),
            trace: prepared,
            omega_measured: p.omega_measured,
            reading: p.reading,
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
pub fn section(
    params: &Params,
    held: &[Piece],
    est: &[Piece],
    output: Option<f64>,
) -> (Section, Vec<Prediction>) {
    let (s, preds) = score(params, held);
    let r = equation_residuals(params, held).unwrap_or_default();
    let like = measurements(params, held, est);
    let rr = replica_rms(params, held, &like);
    (
        Section {
            parameters: params.clone(),
            holdout: s,
            residual_tests: residual_tests(&r, params, held, (rr, &like), output),
        },
        preds,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::derivative::estimate_noise;
    use crate::input::Input;
    use crate::trace::Trace;

    /// At 20 ms the high-order differences of a fast angle are dominated by the motion, so
    /// the signal's own noise estimate is many times the noise. What the model leaves of it in
    /// windows from their fitted states gives the noise within 25 % for theta and omega
    /// alike, whether omega was measured or estimated; a model with masses 2 % off leaves a
    /// misfit of its own, and still bounds the noise far more tightly than the signal does.
    #[test]
    fn the_replica_noise_at_20_ms_comes_from_what_the_model_leaves() {
        let truth_p = Params::paper();
        let input = Input::parse("sine:offset=0,amp=0.5,freq=1", 4.0).unwrap();
        let opts = SimOptions {
            t_end: 4.0,
            dt: 0.02,
            method: crate::identify::report::resim_method(0.02),
            ..SimOptions::default()
        };
        // the current held between samples, as the diagnosis reads it
        let sampled = simulate(&truth_p, &input, &opts).unwrap().trace;
        let held = Input::Csv {
            file: "(held)".into(),
            t: sampled.t.clone(),
            iq: sampled.iq.clone(),
        };
        let truth = simulate(&truth_p, &held, &opts).unwrap().trace;
        let (s_theta, s_omega) = (2e-5, 2e-3);
        let measured = Measurement {
            counts_per_rev: None,
            theta_noise: s_theta,
            omega_noise: s_omega,
            drop_omega: false,
            drop_alpha: true,
            drop_slider: true,
            seed: 5,
        }
        .apply(&truth);
        let own = estimate_noise(&measured.theta);
        assert!(
            own > 20.0 * s_theta,
            "the signal's own bound {own} is close to the noise"
        );
        let piece = Piece {
            name: "sine".into(),
            trace: measured.clone(),
            omega_measured: true,
            reading: crate::identify::job::Intersample::Zoh,
            lead_t: Vec::new(),
            lead_iq: Vec::new(),
            notes: Vec::new(),
            raw: measured.clone(),
        };
        let like = measurement_like(&truth_p, &[&piece]);
        assert!(
            (like.theta_noise / s_theta - 1.0).abs() < 0.25,
            "{}",
            like.theta_noise
        );
        assert!(
            (like.omega_noise / s_omega - 1.0).abs() < 0.25,
            "{}",
            like.omega_noise
        );
        assert!(like.counts_per_rev.is_none() && !like.drop_omega);
        let mut wrong = truth_p.clone();
        wrong.mechanism.m2 *= 1.02;
        wrong.mechanism.m3 *= 0.98;
        let off = measurement_like(&wrong, &[&piece]).theta_noise;
        assert!(
            off > like.theta_noise && off < own / 5.0,
            "{off} (own {own})"
        );
        // omega not measured: the windows start from the estimated speed, theta alone compared
        let mut raw = measured.clone();
        raw.omega = None;
        let (estimated, _) = prepare(raw.clone()).unwrap();
        let piece = Piece {
            omega_measured: false,
            trace: estimated,
            raw,
            ..piece
        };
        let like = measurement_like(&truth_p, &[&piece]);
        assert!(
            (like.theta_noise / s_theta - 1.0).abs() < 0.25,
            "{}",
            like.theta_noise
        );
        assert!(like.drop_omega && like.omega_noise == 0.0);
    }

    /// A record at rest at 0.3 rad (theta and omega as placeholders for the replica to
    /// replace) under the current `iq(t)` at the times `t`.
    fn at_rest(t: Vec<f64>, iq: impl Fn(f64) -> f64) -> Trace {
        let n = t.len();
        Trace {
            theta: vec![0.3; n],
            omega: Some(vec![0.0; n]),
            alpha: None,
            iq: t.iter().map(|t| iq(*t)).collect(),
            t,
            x_b: None,
            v_b: None,
        }
    }

    /// A measurement that keeps theta and omega exact.
    fn exact_measurement() -> Measurement {
        Measurement {
            counts_per_rev: None,
            theta_noise: 0.0,
            omega_noise: 0.0,
            drop_omega: false,
            drop_alpha: true,
            drop_slider: true,
            seed: 0,
        }
    }

    /// A record's times as a CSV gives them (decimals, t0 far from 0) are not k dt exactly:
    /// the replica keeps the record's own times and currents, so that the model fits its
    /// own replica to the integrator's error, window by window, from the windows' states.
    #[test]
    fn a_replica_is_the_record_its_own_model_makes() {
        let params = Params::paper();
        let n = 120;
        let t: Vec<f64> = (0..n)
            .map(|k| format!("{:.2}", 2.2 + 0.02 * k as f64).parse().unwrap())
            .collect();
        let raw = at_rest(t, |t| 0.3 * (5.0 * t * t).sin() + 0.1);
        let piece = Piece::exact("csv", raw);
        let exact = exact_measurement();
        let rep = replica(&params, std::slice::from_ref(&piece), &[exact], 1).unwrap();
        assert_eq!(rep[0].raw.iq, piece.raw.iq);
        assert_eq!(rep[0].raw.t, piece.raw.t);
        let wins = windows(&rep);
        let chans = channels(&wins);
        let (e, _) = fit_states(&params, &chans).unwrap();
        let (theta, _) = split_errors(&chans, &e);
        let worst = theta.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            worst < 1e-6,
            "the model misses its own replica by {worst} rad"
        );
    }

    /// Under a current lag at 20 ms the torque at a window's start is where the lag has
    /// brought it under the record's earlier commands, not the steady torque of the window's
    /// own first command, and a held-out piece's replica starts there too: the model then fits
    /// its own replica of a held-out tail window by window to the integrator's error. With
    /// each window started at its first command's steady torque it missed by far more.
    #[test]
    fn a_lagged_tail_is_fitted_by_its_own_model() {
        let mut params = Params::paper();
        params.effects.current_lag = Some(crate::effects::CurrentLag { t_c: 0.03 });
        let n = 200;
        let t: Vec<f64> = (0..n).map(|k| 0.02 * k as f64).collect();
        let record = at_rest(t, |t| 0.4 * (3.0 * t * t).sin() + 0.1);
        let (_, held) = super::super::pieces::split(&[("r".into(), record)], 0.5).unwrap();
        let exact = exact_measurement();
        let rep = replica(&params, &held, &[exact], 1).unwrap();
        let wins = windows(&rep);
        assert!(wins.len() >= 2 && wins.iter().all(|w| !w.lead_t.is_empty()));
        let worst = |chans: &[crate::identify::refine::Channel]| {
            let (e, _) = fit_states(&params, chans).unwrap();
            let (theta, _) = split_errors(chans, &e);
            theta.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
        };
        let chans = channels(&wins);
        let after = worst(&chans);
        assert!(
            after < 1e-6,
            "the model misses its own lagged replica by {after} rad"
        );
        let steady: Vec<_> = chans
            .iter()
            .cloned()
            .map(|mut c| {
                c.lag_start = crate::identify::refine::LagStart::Steady;
                c
            })
            .collect();
        let before = worst(&steady);
        assert!(
            before > 100.0 * after.max(1e-8),
            "steady starts miss by only {before} rad"
        );
    }
}

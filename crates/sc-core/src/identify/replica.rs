//! The replica check of an equation-error estimate: how the estimator behaves on records made
//! by the estimated model itself and measured like the data.
//!
//! The equation error's derivatives come from the measured angle. Differentiated noise sits
//! in the regressors as well as in the acceleration (errors in the variables), an encoder's
//! counts make that noise slow and structured at low speed, and Coulomb friction switches at
//! each reversal inside the differentiator's window. Each biases the estimate by an amount no
//! single fit's standard errors see. A replica sees it: the estimated model is simulated on
//! each record's own input from its first state (RK4, [`super::report::resimulate`]),
//! measured like the data (the encoder's lattice where the angle lies on one, with the noise
//! on top; else Gaussian noise of the level estimated from the signals; omega only where it
//! was measured), and identified the same way. Over [`REPLICAS`] noise draws (one where the
//! measurement is deterministic):
//! - the mean shift of the replicas' estimates from the estimate they were made with is the
//!   estimator's bias at this estimate, under this measurement;
//! - their spread is its scatter, correlated errors included.
//!
//! The estimate is corrected by the shift and the standard errors carry what remains
//! ([`correct`]): each estimate becomes `estimate - shift` (kept inside its bounds) and its
//! standard error `max(sqrt(se^2 + (shift/2)^2), spread)`; where the shift is as large as
//! the estimate itself, the estimator is too far from linear for the correction, and the
//! estimate stays with the whole shift in its standard error. A parametric bootstrap of the
//! bias (Efron & Tibshirani 1993, ch. 10), made once at the estimate: the bias at the
//! estimate stands in for the bias at the truth, and half the shift is kept as the
//! uncertainty of that stand-in. On the identification sweep (BENCHMARKS.md) the correction
//! took the median worst error at 1 ms from 5.3 % to 1.5 % at the same coverage.

use std::collections::BTreeMap;

use serde::Serialize;

use super::data::EquationData;
use super::fit::{bound_warnings, identify, Fit, BOUND_WARNING};
use super::job::{equation_datas, prepare_like, Intersample, IntersampleChoice, Prepared};
use super::refine::{segments, SEGMENT_S};
use super::report::resimulate;
use super::{values_of, with_values, FreeSet, Method};
use crate::derivative::estimate_noise_beside;
use crate::measure::Measurement;
use crate::params::Params;
use crate::trace::Trace;

/// Noise draws of the replica check (one where the measurement draws nothing at random: an
/// exact encoder lattice without noise, omega not measured or noise-free).
pub const REPLICAS: u64 = 4;

/// What the replicas showed, per free parameter by name, in its unit.
#[derive(Debug, Clone, Serialize)]
pub struct ReplicaCheck {
    /// Replicas identified.
    pub replicas: usize,
    /// Mean replica estimate minus the estimate (the estimator's bias here).
    pub shift: BTreeMap<String, f64>,
    /// Standard deviation of the replica estimates.
    pub spread: BTreeMap<String, f64>,
    /// The equation-error estimate before the correction (`estimate` is this minus `shift`,
    /// kept inside the bounds, except where the shift is as large as the estimate: there the
    /// estimate stays as it was).
    pub uncorrected: BTreeMap<String, f64>,
}

/// The measurement of a record as the data show it: its lattice, else its noise levels
/// (draw 0; the replicas set their own seeds). The noise is estimated beside what `params`
/// leaves of the record window by window ([`left_in_windows`], [`estimate_noise_beside`]):
/// at 20 ms the signal's own high-order differences hold the motion as well and can bound
/// the noise at several times its level.
fn measurement_of(p: &Prepared, params: &Params, reading: Intersample) -> Measurement {
    let (lat, measured) = (p.lattice, &p.measured);
    let (theta_left, omega_left) = if lat.is_some() {
        (Vec::new(), Vec::new())
    } else {
        left_in_windows(params, &p.trace, measured, reading)
    };
    Measurement {
        counts_per_rev: lat.map(|l| l.counts),
        theta_noise: lat.map_or_else(
            || estimate_noise_beside(&measured.theta, &theta_left),
            |l| l.noise,
        ),
        omega_noise: measured
            .omega
            .as_deref()
            .map_or(0.0, |w| estimate_noise_beside(w, &omega_left)),
        drop_omega: measured.omega.is_none(),
        drop_alpha: true,
        drop_slider: true,
        seed: 0,
    }
}

/// What `params` leaves of the measured theta and omega of `measured` (omega only where it
/// is there), window by window of [`SEGMENT_S`]: each window of `start` (the same samples,
/// with a speed) simulated from its own first state ([`resimulate`], the current read as
/// `reading`). Windows that cannot be simulated are left out.
fn left_in_windows(
    params: &Params,
    start: &Trace,
    measured: &Trace,
    reading: Intersample,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let (mut theta, mut omega) = (Vec::new(), Vec::new());
    if start.len() != measured.len() || start.len() < 2 {
        return (theta, omega);
    }
    for (s, m) in segments(start, SEGMENT_S)
        .iter()
        .zip(segments(measured, SEGMENT_S))
    {
        let Some((th, w)) = resimulate(params, s, reading) else {
            continue;
        };
        theta.push(m.theta.iter().zip(&th).map(|(a, b)| a - b).collect());
        if let Some(mw) = &m.omega {
            omega.push(mw.iter().zip(&w).map(|(a, b)| a - b).collect());
        }
    }
    (theta, omega)
}

/// The record `p` as `params` makes it: simulated on its input from its first state
/// ([`resimulate`], the current read as `reading`), with every channel exact.
fn truth_of(params: &Params, p: &Prepared, reading: Intersample) -> Option<Trace> {
    let (theta, omega) = resimulate(params, &p.trace, reading)?;
    let m = theta.len();
    Some(Trace {
        t: p.trace.t[..m].to_vec(),
        theta,
        omega: Some(omega),
        alpha: None,
        iq: p.trace.iq[..m].to_vec(),
        x_b: None,
        v_b: None,
    })
}

/// One replica of `p` from its `truth` ([`truth_of`]), measured by `measurement`, prepared
/// for the fit as the data were (counts centred, the same differentiator).
fn replica_of(truth: &Trace, p: &Prepared, measurement: Measurement) -> Option<Prepared> {
    prepare_like(measurement.apply(truth), p).ok()
}

/// The replica check of `fit` (the equation-error estimate of `prepared` with the current
/// read as `reading`). None when nothing was differentiated (no record has an alternate
/// differentiator: its derivatives were measured) or a replica cannot be made or fitted.
pub fn check(
    fit: &Fit,
    prepared: &[(&str, &Prepared)],
    template: &Params,
    free: &FreeSet,
    method: &Method,
    reading: Intersample,
) -> Option<ReplicaCheck> {
    if prepared.iter().all(|(_, p)| p.alternate.is_none()) {
        return None;
    }
    let choice = match reading {
        Intersample::Zoh => IntersampleChoice::Zoh,
        Intersample::Foh => IntersampleChoice::Foh,
    };
    let k = fit.estimate.len();
    let truths: Vec<Trace> = prepared
        .iter()
        .map(|(_, p)| truth_of(&fit.params, p, reading))
        .collect::<Option<_>>()?;
    let measurements: Vec<Measurement> = prepared
        .iter()
        .map(|(_, p)| measurement_of(p, &fit.params, reading))
        .collect();
    let random = measurements
        .iter()
        .any(|m| m.theta_noise > 0.0 || (!m.drop_omega && m.omega_noise > 0.0));
    let draws = if random { REPLICAS } else { 1 };
    let mut estimates: Vec<Vec<f64>> = Vec::new();
    for draw in 1..=draws {
        let reps: Vec<Prepared> = prepared
            .iter()
            .zip(measurements.iter().zip(&truths))
            .enumerate()
            .map(|(i, ((_, p), (m, truth)))| {
                let seed = 7919 * draw + i as u64;
                replica_of(truth, p, Measurement { seed, ..*m })
            })
            .collect::<Option<_>>()?;
        let named: Vec<(&str, &Prepared)> = prepared
            .iter()
            .zip(&reps)
            .map(|((name, _), r)| (*name, r))
            .collect();
        let datas = equation_datas(choice, &named, template).ok()?;
        let (_, data) = datas.into_iter().next()?;
        let f = identify(&data, free, method, |_| true).ok()?;
        if f.estimate.len() != k || f.estimate.iter().any(|v| !v.is_finite()) {
            return None;
        }
        estimates.push(f.estimate);
    }
    let r = estimates.len() as f64;
    let mut shift = BTreeMap::new();
    let mut spread = BTreeMap::new();
    let mut uncorrected = BTreeMap::new();
    for (j, p) in fit.free.iter().enumerate() {
        let mean = estimates.iter().map(|e| e[j]).sum::<f64>() / r;
        let var = estimates.iter().map(|e| (e[j] - mean).powi(2)).sum::<f64>() / (r - 1.0).max(1.0);
        shift.insert(p.name().to_string(), mean - fit.estimate[j]);
        spread.insert(p.name().to_string(), var.sqrt());
        uncorrected.insert(p.name().to_string(), fit.estimate[j]);
    }
    Some(ReplicaCheck {
        replicas: estimates.len(),
        shift,
        spread,
        uncorrected,
    })
}

/// Correct `fit` by `check` (module documentation): each estimate minus its shift, inside
/// `free`'s bounds; each standard error `max(sqrt(se^2 + (shift/2)^2), spread)`; the
/// parameters, the equation error (on `data`) and the fitness at the corrected estimate; a
/// warning where the bias exceeded the standard error the fit alone gave, and one where a
/// bound stopped the correction.
pub fn correct(fit: &mut Fit, check: &ReplicaCheck, data: &EquationData, free: &FreeSet) {
    let (lower, upper) = free.polish_bounds();
    let mut values = values_of(&fit.params);
    let mut worst: Option<(usize, f64)> = None;
    let mut clamped = Vec::new();
    let mut uncorrected = Vec::new();
    for (j, p) in fit.free.iter().enumerate() {
        let (Some(&d), Some(&s)) = (check.shift.get(p.name()), check.spread.get(p.name())) else {
            continue;
        };
        let se = fit.uncertainty.stderr[j];
        let z = d.abs() / se;
        if z > 1.0 && worst.is_none_or(|w| z > w.1) {
            worst = Some((j, z));
        }
        if d.abs() >= fit.estimate[j].abs() {
            // A bias as large as the estimate itself: the estimator is far from linear here
            // and the bias at the estimate says little about the bias at the truth. No
            // correction; the whole shift stays in the standard error.
            uncorrected.push(p.name());
            fit.uncertainty.stderr[j] = se.hypot(d).max(s);
            continue;
        }
        let wanted = fit.estimate[j] - d;
        let x = wanted.clamp(lower[j], upper[j]);
        if x != wanted {
            clamped.push(p.name());
        }
        fit.estimate[j] = x;
        values[p.index()] = x;
        fit.uncertainty.stderr[j] = se.hypot(0.5 * d).max(s);
    }
    let keep_damping = fit.params.effects.crank_viscous_damping.is_some();
    let sse = data.sse(&values);
    if sse.is_finite() && sse > 0.0 {
        fit.fitness *= fit.sse / sse;
        fit.sse = sse;
        fit.rms = (sse / fit.samples as f64).sqrt();
    }
    fit.params = with_values(&fit.params, &values, keep_damping);
    // The bound warnings describe the final estimate.
    fit.warnings.retain(|w| !w.contains(BOUND_WARNING));
    fit.warnings.extend(bound_warnings(free, &values));
    if let Some((j, z)) = worst {
        let name = fit.free[j].name();
        fit.warnings.push(format!(
            "replica check: on {} records made by the estimated model and measured like the \
             data, the equation error's estimates are biased by up to {z:.1} standard errors \
             ({name} by {:+.3e}); the estimates are corrected by this bias (the uncorrected \
             ones are in replica_check.uncorrected) and the standard errors keep half of it, \
             and --refine compares with the measurements instead",
            check.replicas, check.shift[name]
        ));
    }
    if !clamped.is_empty() {
        fit.warnings.push(format!(
            "replica check: the bias correction of {} stopped at a bound",
            clamped.join(", ")
        ));
    }
    if !uncorrected.is_empty() {
        fit.warnings.push(format!(
            "replica check: {} not corrected, the bias being as large as the estimate (the \
             standard error carries all of it)",
            uncorrected.join(", ")
        ));
    }
}

//! The result of `sc identify` as JSON (stable fields, docs/formats.md#identify-result-json): the method, the
//! full parameter object (so `sc simulate --params result.json` re-simulates it), standard
//! errors and correlations keyed by parameter name, fitness, RMS errors (equation error, and
//! theta and omega from re-simulating each trace), history, seed, timing, inputs, warnings.

use std::collections::BTreeMap;

use serde::Serialize;

use super::fit::{scale, Fit, History};
use super::identifiability::Identifiability;
use super::job::{DerivativeSensitivity, Intersample, IntersampleReport, Outcome, RefineSummary};
use super::slider::SliderGain;
use crate::integrate::Method as Integrator;
use crate::params::Params;
use crate::simulate::{sample_states, SimOptions};
use crate::trace::Trace;
use crate::Model;

/// One input file of the fit.
#[derive(Debug, Clone, Serialize)]
pub struct InputFile {
    /// The path as given.
    pub file: String,
    /// Samples used from it.
    pub samples: usize,
    /// What reading and preprocessing did (unwrapping, derivative estimation, ...).
    pub notes: Vec<String>,
}

/// RMS errors of the fit.
#[derive(Debug, Clone, Serialize)]
pub struct Rms {
    /// RMS equation error (Eq. 36), N m.
    pub equation: f64,
    /// RMS of theta(measured) - theta(re-simulated), rad, over all traces.
    pub theta: f64,
    /// RMS of omega(measured) - omega(re-simulated), rad/s, over all traces with omega.
    pub omega: f64,
}

/// The result file.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// `rga`, `rga-paper`, `rls` or `varpro`, with `+refine` when refined.
    pub method: String,
    /// The full parameter object (the keys of docs/formats.md#params-json).
    pub parameters: Params,
    /// The free parameters' estimates by name.
    pub estimate: BTreeMap<String, f64>,
    /// Standard errors by name (the larger of Gauss-Newton and the block sandwich of
    /// [`super::robust`]).
    pub stderr: BTreeMap<String, f64>,
    /// Correlations by name pair.
    pub correlation: BTreeMap<String, BTreeMap<String, f64>>,
    /// Condition number of the relatively scaled problem.
    pub condition_number: f64,
    /// Which estimates the data determine, and the combination they leave free
    /// ([`super::identifiability`]).
    pub identifiability: Identifiability,
    /// D / sum E_i^2 (Eq. 37a).
    pub fitness: f64,
    /// RMS errors.
    pub rms: Rms,
    /// Per-generation (GA) or per-sample (RLS) history.
    pub history: History,
    /// Genes of the GA history, in order.
    pub history_genes: Vec<String>,
    /// Seed of the stochastic methods (null otherwise).
    pub seed: Option<u64>,
    /// Wall time of the identification, s.
    pub elapsed_s: f64,
    /// Equation-error evaluations (passes over the samples).
    pub evaluations: u64,
    /// Input files with their sample counts.
    pub inputs: Vec<InputFile>,
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// Output-error refinement figures (present with `--refine`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refine: Option<RefineSummary>,
    /// What the slider measurements x_b, v_b added (present when they were used).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slider: Option<SliderGain>,
    /// The reading of the current between samples: `{choice, used, equation_sse}`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intersample: Option<IntersampleReport>,
    /// The equation-error estimate's derivative sensitivity `{half_windows, shift}`, already
    /// folded into `stderr` (present for the default fit of differentiated traces).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub derivative_sensitivity: Option<DerivativeSensitivity>,
    /// The equation-error estimate's replica check `{replicas, shift, spread, uncorrected}`:
    /// `estimate` is already corrected by the shift and `stderr` widened (present for the
    /// default fit of differentiated traces; [`super::replica`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replica_check: Option<super::replica::ReplicaCheck>,
}

/// Re-simulate `params` on one trace's own input (its iq, held or linear between the samples
/// as `reading` says) from its first measured state, with RK4 in steps of at most 1 ms: the
/// simulated theta (rad) and omega (rad/s) at the trace's samples (cut to the shorter of the
/// two). `None` when the trace has fewer than 2 samples or the simulation fails.
pub fn resimulate(
    params: &Params,
    tr: &Trace,
    reading: Intersample,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = tr.len();
    if n < 2 {
        return None;
    }
    let t0 = tr.t[0];
    let input = super::refine::trace_input(tr, reading);
    let dt = (tr.t[n - 1] - t0) / (n - 1) as f64;
    let opts = SimOptions {
        t_end: tr.t[n - 1] - t0,
        dt,
        method: resim_method(dt),
        theta0: params.mechanical_angle(tr.theta[0]),
        omega0: tr.omega.as_ref().map_or(0.0, |w| w[0]),
        ..SimOptions::default()
    };
    // The states alone (theta and omega are the integrator's states, as in a simulated
    // trace): the derived channels would cost a third more.
    let model = Model::new(params)
        .ok()?
        .with_friction_reading(opts.friction);
    let states = sample_states(&model, &input, &opts).ok()?;
    let m = states.len().min(n);
    Some(
        states[..m]
            .iter()
            .map(|y| (params.encoder_reading(y[0]), y[1]))
            .unzip(),
    )
}

/// Re-simulate `params` on each trace ([`resimulate`]) and return the RMS theta and omega
/// errors over all traces (infinite when a simulation fails).
pub fn resimulation_rms(params: &Params, traces: &[&Trace], reading: Intersample) -> (f64, f64) {
    let (mut se_th, mut n_th, mut se_w, mut n_w) = (0.0, 0usize, 0.0, 0usize);
    for tr in traces {
        if tr.len() < 2 {
            continue;
        }
        let Some((theta, omega)) = resimulate(params, tr, reading) else {
            return (f64::INFINITY, f64::INFINITY);
        };
        for i in 0..theta.len() {
            se_th += (tr.theta[i] - theta[i]).powi(2);
            n_th += 1;
            if let Some(w) = &tr.omega {
                se_w += (w[i] - omega[i]).powi(2);
                n_w += 1;
            }
        }
    }
    let rms = |s: f64, n: usize| {
        if n > 0 {
            (s / n as f64).sqrt()
        } else {
            f64::NAN
        }
    };
    (rms(se_th, n_th), rms(se_w, n_w))
}

/// RK4 for re-simulating a trace sampled every `dt` s: steps of at most 1 ms (the crank's
/// mechanical time constant M/Bm is about 20 ms, so RK4 at the paper's 20 ms sampling would be
/// at its stability limit).
pub fn resim_method(dt: f64) -> Integrator {
    Integrator::Rk4 {
        steps_per_sample: (dt / 1e-3).ceil().clamp(1.0, 1000.0) as u32,
    }
}

impl Report {
    /// Assemble the report of `fit` on `traces` (for re-simulation).
    pub fn new(
        fit: &Fit,
        traces: &[&Trace],
        inputs: Vec<InputFile>,
        seed: Option<u64>,
        elapsed_s: f64,
    ) -> Report {
        Report::with_reading(fit, traces, inputs, seed, elapsed_s, Intersample::Zoh)
    }

    /// [`Report::new`], re-simulating with the current read as `reading` between samples.
    pub fn with_reading(
        fit: &Fit,
        traces: &[&Trace],
        inputs: Vec<InputFile>,
        seed: Option<u64>,
        elapsed_s: f64,
        reading: Intersample,
    ) -> Report {
        let names: Vec<String> = fit.free.iter().map(|p| p.name().to_string()).collect();
        let by_name = |v: &[f64]| -> BTreeMap<String, f64> {
            names.iter().cloned().zip(v.iter().copied()).collect()
        };
        let correlation = names
            .iter()
            .enumerate()
            .map(|(i, a)| (a.clone(), by_name(&fit.uncertainty.correlation[i])))
            .collect();
        let (theta, omega) = resimulation_rms(&fit.params, traces, reading);
        let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let identifiability = Identifiability::assess(
            &name_refs,
            &fit.estimate,
            &fit.uncertainty.stderr,
            &fit.uncertainty.correlation,
            &fit.free
                .iter()
                .zip(&fit.estimate)
                .map(|(p, v)| scale(*v, p.paper_bounds()))
                .collect::<Vec<f64>>(),
        );
        let mut warnings = fit.warnings.clone();
        warnings.extend(identifiability.warning());
        Report {
            method: fit.method.to_string(),
            parameters: fit.params.clone(),
            estimate: by_name(&fit.estimate),
            stderr: by_name(&fit.uncertainty.stderr),
            correlation,
            condition_number: fit.uncertainty.condition,
            identifiability,
            fitness: fit.fitness,
            rms: Rms {
                equation: fit.rms,
                theta,
                omega,
            },
            history: fit.history.clone(),
            history_genes: fit.genes.iter().map(|p| p.name().to_string()).collect(),
            seed,
            elapsed_s,
            evaluations: fit.evaluations,
            inputs,
            warnings,
            refine: None,
            slider: None,
            intersample: None,
            derivative_sensitivity: None,
            replica_check: None,
        }
    }

    /// The report of a whole job: the final fit plus what refinement and slider data added.
    pub fn of_outcome(
        outcome: &Outcome,
        traces: &[&Trace],
        inputs: Vec<InputFile>,
        seed: Option<u64>,
        elapsed_s: f64,
    ) -> Report {
        let reading = outcome
            .intersample
            .as_ref()
            .map_or(Intersample::Zoh, |i| i.used);
        let mut r = Report::with_reading(&outcome.fit, traces, inputs, seed, elapsed_s, reading);
        r.refine = outcome.refine;
        r.slider = outcome.slider.clone();
        r.intersample = outcome.intersample.clone();
        r.derivative_sensitivity = outcome.derivative_sensitivity.clone();
        r.replica_check = outcome.replica_check.clone();
        r
    }

    /// Pretty JSON. Non-finite numbers (an infinite condition number) become null.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("reports serialise")
    }
}

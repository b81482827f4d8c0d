//! Output-error refinement: Levenberg-Marquardt on simulated-versus-measured theta and omega
//! (the RK4 model at each trace's sample period, from its first measured state, driven by its
//! own iq), starting from an equation-error estimate. The equation error differentiates
//! measured signals, so noise biases it; the output error compares what is measured with what
//! the model predicts, and does not.
//!
//! Each channel is weighted by the inverse of its noise level, estimated from fourth
//! differences (white noise of standard deviation s gives a fourth difference of variance
//! 70 s^2), floored at 1e-9 of the channel's range: weighted least squares is then maximum
//! likelihood under white Gaussian noise.

use rayon::prelude::*;

use super::fit::Fit;
use super::polish::{levenberg_marquardt, LmOptions};
use super::uncertainty::{at_optimum, Uncertainty};
use super::{values_of, with_values, EquationData, FreeSet, IdentifyError, Param, Values};
use crate::dynamics::Model;
use crate::input::Input;
use crate::params::Params;
use crate::simulate::{sample_states, SimOptions};
use crate::trace::Trace;

/// Noise standard deviation of a uniformly sampled signal from its fourth differences.
pub fn noise_level(x: &[f64]) -> f64 {
    if x.len() < 6 {
        return 0.0;
    }
    let d4: Vec<f64> = x
        .windows(5)
        .map(|w| w[0] - 4.0 * w[1] + 6.0 * w[2] - 4.0 * w[3] + w[4])
        .collect();
    (d4.iter().map(|v| v * v).sum::<f64>() / d4.len() as f64 / 70.0).sqrt()
}

/// The weight of a channel: 1 / its noise level ([`noise_level`]), floored at 1e-9 of its
/// range so that noise-free channels get a large but finite weight.
pub(crate) fn inverse_noise(x: &[f64]) -> f64 {
    let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(*v), a.1.max(*v))
    });
    1.0 / noise_level(x).max(1e-9 * (hi - lo).max(1e-12))
}

/// One window of a trace for the output error: its samples, input, simulation options and
/// channel weights (crate-internal fields).
#[derive(Clone)]
pub struct Channel<'a> {
    pub(crate) trace: &'a Trace,
    pub(crate) input: Input,
    pub(crate) opts: SimOptions,
    w_theta: f64,
    w_omega: f64,
    w_x: f64,
    w_v: f64,
}

impl Channel<'_> {
    /// Residuals this channel contributes: theta, and omega, x_b, v_b where measured.
    pub(crate) fn count(&self) -> usize {
        let t = self.trace;
        t.len()
            * (1 + usize::from(t.omega.is_some())
                + usize::from(t.x_b.is_some())
                + usize::from(t.v_b.is_some()))
    }
}

fn channel(trace: &Trace) -> Channel<'_> {
    channel_from(trace, trace.omega.as_ref().map_or(0.0, |w| w[0]))
}

/// The channel of `trace` simulated from its first theta and `omega0` (rad/s), for traces
/// whose speed is estimated rather than measured (then `trace.omega` is None).
pub(crate) fn channel_from(trace: &Trace, omega0: f64) -> Channel<'_> {
    let n = trace.len();
    let t0 = trace.t[0];
    let span = trace.t[n - 1] - t0;
    let w_theta = inverse_noise(&trace.theta);
    let weight = |c: &Option<Vec<f64>>| c.as_deref().map_or(0.0, inverse_noise);
    let (w_omega, w_x, w_v) = (weight(&trace.omega), weight(&trace.x_b), weight(&trace.v_b));
    Channel {
        trace,
        input: Input::Csv {
            file: "(trace iq)".into(),
            t: trace.t.iter().map(|t| t - t0).collect(),
            iq: trace.iq.clone(),
        },
        opts: SimOptions {
            t_end: span,
            dt: span / (n - 1) as f64,
            method: super::report::resim_method(span / (n - 1) as f64),
            theta0: trace.theta[0],
            omega0,
            ..SimOptions::default()
        },
        w_theta,
        w_omega,
        w_x,
        w_v,
    }
}

/// Weighted output errors of `params` on all channels, written to `out`; false when the
/// parameters are invalid or the simulation fails. Under `current_lag` each window starts
/// from the steady delivered torque of its first command (the lag's transient from an
/// earlier command is not carried across windows).
pub(crate) fn output_errors(params: &Params, channels: &[Channel], out: &mut [f64]) -> bool {
    let mut k = 0;
    for ch in channels {
        let n = ch.count();
        if !window_errors(params, ch, ch.start_state(), &mut out[k..k + n]) {
            return false;
        }
        k += n;
    }
    true
}

impl Channel<'_> {
    /// The window's measured first state: (theta rad, omega rad/s).
    pub(crate) fn start_state(&self) -> [f64; 2] {
        [self.opts.theta0, self.opts.omega0]
    }
}

/// Weighted output errors of one window simulated by `params` from `state` (theta rad,
/// omega rad/s), written to `out` (of length `ch.count()`); false when the simulation fails.
/// Under `current_lag` the window starts from the steady delivered torque of its first
/// command (the lag's transient from an earlier command is not carried across windows).
pub(crate) fn window_errors(
    params: &Params,
    ch: &Channel,
    state: [f64; 2],
    out: &mut [f64],
) -> bool {
    let mut opts = ch.opts;
    opts.theta0 = state[0];
    opts.omega0 = state[1];
    if params.effects.current_lag.is_some() {
        let eps = params.effects.torque_constant_error.map_or(0.0, |e| e.eps);
        opts.torque0 = (1.0 + eps) * params.motor.kt * ch.trace.iq[0];
    }
    let Ok(model) = Model::new(params).map(|m| m.with_friction_reading(opts.friction)) else {
        return false;
    };
    let Ok(states) = sample_states(&model, &ch.input, &opts) else {
        return false;
    };
    let n = ch.trace.len().min(states.len());
    let slider = ch.trace.x_b.is_some() || ch.trace.v_b.is_some();
    let geo = model.geometry();
    let mut k = 0;
    for i in 0..ch.trace.len() {
        // A simulation one sample short (rounding of t_end/dt) repeats its last sample.
        let y = states[i.min(n - 1)];
        out[k] = ch.w_theta * (y[0] - ch.trace.theta[i]);
        k += 1;
        if let Some(m) = &ch.trace.omega {
            out[k] = ch.w_omega * (y[1] - m[i]);
            k += 1;
        }
        if slider {
            let kin = geo.at(y[0]);
            if let Some(m) = &ch.trace.x_b {
                out[k] = ch.w_x * (kin.x_b - m[i]);
                k += 1;
            }
            if let Some(m) = &ch.trace.v_b {
                out[k] = ch.w_v * (kin.dx_b * y[1] - m[i]);
                k += 1;
            }
        }
    }
    true
}

/// The refined fit and the output-error uncertainty.
#[derive(Debug, Clone)]
pub struct Refined {
    /// The refined fit (method name with `+refine`, uncertainty from the output error).
    pub fit: Fit,
    /// Weighted output-error sum of squares before refinement.
    pub cost_before: f64,
    /// ... and after.
    pub cost_after: f64,
}

/// Length of the output-error windows, s. Each window is simulated from its own measured
/// first state, so phase errors cannot accumulate over the whole record: over a long record
/// the output error of this crank has many local minima (a small speed error becomes a whole
/// revolution of phase), over half a second it is close to quadratic.
pub const SEGMENT_S: f64 = 0.5;

/// Split a trace into windows of about `len_s` seconds (the last one absorbs the rest).
pub(crate) fn segments(trace: &Trace, len_s: f64) -> Vec<Trace> {
    let n = trace.len();
    let span = trace.t[n - 1] - trace.t[0];
    let per = ((len_s / span * (n - 1) as f64).round() as usize).clamp(6, n);
    let mut out = Vec::new();
    let mut start = 0;
    while start < n {
        let end = if n - start < 2 * per { n } else { start + per };
        out.push(trace.slice(start..end));
        start = end;
    }
    out
}

/// Delete-one-window jackknife standard errors: `fit(kept, out)` refits on every window but
/// one and appends the estimate to `out`; `se^2 = (g - 1) / g sum_i (x_i - mean x)^2` over the
/// g windows. None with fewer than 3 windows or refits.
pub(crate) fn jackknife_windows<F>(channels: &[Channel], fit: F) -> Option<Vec<f64>>
where
    F: Fn(&[Channel], &mut Vec<f64>) -> Option<()> + Sync,
{
    let g = channels.len();
    if g < 3 {
        return None;
    }
    let runs: Vec<Vec<f64>> = (0..g)
        .into_par_iter()
        .filter_map(|leave| {
            let kept: Vec<Channel> = channels
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != leave)
                .map(|(_, c)| c.clone())
                .collect();
            let mut out = Vec::new();
            fit(&kept, &mut out).map(|_| out)
        })
        .collect();
    if runs.len() < 3 {
        return None;
    }
    let m = runs.len() as f64;
    let k = runs[0].len();
    Some(
        (0..k)
            .map(|j| {
                let mean = runs.iter().map(|r| r[j]).sum::<f64>() / m;
                let ss: f64 = runs.iter().map(|r| (r[j] - mean).powi(2)).sum();
                ((m - 1.0) / m * ss).sqrt()
            })
            .collect(),
    )
}

/// How many of the lowest-cost starts are polished.
pub const POLISHED_STARTS: usize = 3;

/// Refine `fit` on `traces` by output error over the free parameters of `free`.
/// `data` (the equation-error samples) updates the equation-error figures of the result.
///
/// The output error has local minima where the equation error is biased (coarse sampling,
/// differentiated noise: the crank's "equivalent parameters"), so the refinement is
/// multi-start: the output-error cost is evaluated at the equation-error estimate and at
/// every value set in `extra_starts` (e.g. the best cells of a separable least-squares grid),
/// and the [`POLISHED_STARTS`] cheapest are polished; the lowest final cost wins.
pub fn refine(
    fit: &Fit,
    data: &EquationData,
    traces: &[&Trace],
    free: &FreeSet,
    extra_starts: &[Values],
) -> Result<Refined, IdentifyError> {
    let pieces: Vec<Trace> = traces
        .iter()
        .filter(|t| t.len() >= 6)
        .flat_map(|t| segments(t, SEGMENT_S))
        .collect();
    let channels: Vec<Channel> = pieces
        .iter()
        .filter(|t| t.len() >= 6)
        .map(channel)
        .collect();
    if channels.is_empty() {
        return Err(IdentifyError::Unsupported(
            "refinement needs traces of at least 6 samples".into(),
        ));
    }
    let n_res: usize = channels.iter().map(Channel::count).sum();
    let base: Values = values_of(&fit.params);
    let params: &[Param] = &free.free;
    let keep_damping = fit.params.effects.crank_viscous_damping.is_some();
    let make = |x: &[f64]| {
        let mut v = base;
        for (p, xi) in params.iter().zip(x) {
            v[p.index()] = *xi;
        }
        with_values(&fit.params, &v, keep_damping)
    };
    let f = |x: &[f64], out: &mut [f64]| output_errors(&make(x), &channels, out);
    let x0: Vec<f64> = params.iter().map(|p| base[p.index()]).collect();
    let (lower, upper) = free.polish_bounds();
    let cost = |x: &[f64]| {
        let mut r = vec![0.0; n_res];
        if f(x, &mut r) {
            r.iter().map(|v| v * v).sum::<f64>()
        } else {
            f64::INFINITY
        }
    };
    let cost_before = cost(&x0);
    let mut starts: Vec<Vec<f64>> = vec![x0];
    starts.extend(
        extra_starts
            .iter()
            .map(|v| params.iter().map(|p| v[p.index()]).collect::<Vec<f64>>()),
    );
    let costs: Vec<f64> = starts.par_iter().map(|x| cost(x)).collect();
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|a, b| costs[*a].total_cmp(&costs[*b]).then(a.cmp(b)));
    let opts = LmOptions {
        max_iter: 50,
        ftol: 1e-12,
        xtol: 1e-10,
        fd_step: 1e-6,
        gtol: 0.0,
    };
    let mut best: Option<super::polish::LmResult> = None;
    for &i in order
        .iter()
        .filter(|i| costs[**i].is_finite())
        .take(POLISHED_STARTS)
    {
        if let Some(res) = levenberg_marquardt(f, &starts[i], &lower, &upper, n_res, &opts) {
            if best.as_ref().is_none_or(|b| res.cost < b.cost) {
                best = Some(res);
            }
        }
    }
    let res = best.ok_or_else(|| {
        IdentifyError::Unsupported(
            "the equation-error estimate cannot be simulated on these traces".into(),
        )
    })?;
    let mut unc: Uncertainty = at_optimum(
        &res.jacobian,
        &res.residuals,
        &super::fit::scales(free, &res.x),
    );
    // The Gauss-Newton covariance treats each window's measured initial state as exact; the
    // delete-one-window jackknife also counts what varies from window to window. Report the
    // larger (correlations stay Gauss-Newton's).
    let jk = jackknife_windows(&channels, |kept: &[Channel], out: &mut Vec<f64>| {
        let n: usize = kept.iter().map(Channel::count).sum();
        let g = |x: &[f64], r: &mut [f64]| output_errors(&make(x), kept, r);
        let r = levenberg_marquardt(g, &res.x, &lower, &upper, n, &opts)?;
        out.extend_from_slice(&r.x);
        Some(())
    });
    if let Some(se) = jk {
        for (s, j) in unc.stderr.iter_mut().zip(se) {
            *s = s.max(j);
        }
    }
    let mut refined = fit.clone();
    refined.method = match fit.method {
        "rga" => "rga+refine",
        "rga-paper" => "rga-paper+refine",
        "rls" => "rls+refine",
        _ => "varpro+refine",
    };
    refined.params = make(&res.x);
    let sse = data.sse(&values_of(&refined.params));
    refined.fitness = fit.fitness * fit.sse / sse;
    refined.sse = sse;
    refined.rms = (sse / data.len() as f64).sqrt();
    refined.estimate = res.x.clone();
    refined.uncertainty = unc;
    refined.evaluations += res.evaluations;
    refined
        .warnings
        .retain(|w| !w.starts_with("ill-conditioned"));
    let names: Vec<&str> = params.iter().map(|p| p.name()).collect();
    if let Some(w) = refined
        .uncertainty
        .warning(&names, super::fit::CONDITION_WARNING)
    {
        refined.warnings.push(format!("output error: {w}"));
    }
    Ok(Refined {
        fit: refined,
        cost_before,
        cost_after: res.cost,
    })
}

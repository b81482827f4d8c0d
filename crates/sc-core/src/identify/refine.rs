//! Output-error refinement: Levenberg-Marquardt on simulated-versus-measured theta (and omega,
//! x_b, v_b where they were measured, never a differentiated estimate; [`super::job::Traces`])
//! (the RK4 model at each trace's sample period, driven by its own iq) over windows of the
//! record whose initial states are estimated with the parameters (multiple shooting,
//! [`super::shooting`]), starting from an equation-error estimate. The equation error differentiates
//! measured signals, so noise biases it; the output error compares what is measured with what
//! the model predicts, and does not.
//!
//! Each channel is weighted by the inverse of its noise level, estimated from fourth
//! differences (white noise of standard deviation s gives a fourth difference of variance
//! 70 s^2), floored at 1e-9 of the channel's range: weighted least squares is then maximum
//! likelihood under white Gaussian noise. The level is one per channel and record, from the
//! record's quiet windows (`pool_weights`): the fourth differences of fast windows hold
//! motion.

use rayon::prelude::*;

use nalgebra::DMatrix;

use super::fit::Fit;
use super::job::{Intersample, Traces};
use super::polish::LmOptions;
use super::robust::{ar1_inflation, clustered_stderr, gauss_newton_stderr};
use super::shooting::{fit_joint, Shot};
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

/// Where a window's delivered torque starts under `current_lag`.
#[derive(Clone, Copy, Debug)]
pub enum LagStart<'a> {
    /// At the steady torque of the window's first command: all a window cut from a trace
    /// without its past can assume.
    Steady,
    /// Where the lag has brought it from tau = 0 at the start of the recording, under the
    /// commands held before the window: their times (s, absolute like the window's) and
    /// currents (A).
    After {
        /// Sample times before the window, s.
        t: &'a [f64],
        /// Their currents, A, each held until the next sample.
        iq: &'a [f64],
    },
}

/// The delivered torque at time `at` (s) per unit of commanded torque under a first-order
/// current lag of time constant `t_c` s (`tau' = (u - tau) / t_c`, tau = 0 at `t[0]`), for
/// the command `u = iq[k]` held on `[t[k], t[k+1])`; samples at or after `at` are ignored and
/// the last one before it holds until `at`. The exact solution, summed backwards over the
/// held steps until their weight `exp(-(at - t[k]) / t_c)` underflows:
/// `tau(at) = sum_k iq[k] (exp(-(at - t[k+1]) / t_c) - exp(-(at - t[k]) / t_c))`.
pub fn lagged_command(t: &[f64], iq: &[f64], at: f64, t_c: f64) -> f64 {
    let before = t.iter().take_while(|s| **s < at).count().min(iq.len());
    let mut upper = 1.0; // weight at the end of the step being summed
    let mut tau = 0.0;
    for k in (0..before).rev() {
        let lower = (-(at - t[k]) / t_c).exp();
        tau += iq[k] * (upper - lower);
        upper = lower;
        if upper < 1e-17 {
            break;
        }
    }
    tau
}

/// One window of a trace for the output error: its samples, input, simulation options and
/// channel weights (crate-internal fields).
#[derive(Clone)]
pub struct Channel<'a> {
    pub(crate) trace: &'a Trace,
    pub(crate) input: Input,
    pub(crate) opts: SimOptions,
    /// Where the delivered torque starts under `current_lag`.
    pub(crate) lag_start: LagStart<'a>,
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

/// Pool the channel weights of `chans`, the windows of one record: each channel gets one
/// weight in every window, 1 / the noise level of its quiet windows: those of at least 20
/// samples (any, when none is that long) whose own level ([`noise_level`]) is at most twice
/// the least, their fourth differences pooled. Measurement noise is stationary and motion is
/// not: where the motion's harmonics reach the sample rate (a 20 ms record of a fast crank) a
/// window's fourth differences are mostly motion, up to 30 times the noise in the fast
/// windows and near it in the slow ones, and weights from each window's own level made the
/// output error a fit of the slow windows alone. The angle's level is floored at the
/// quantisation of its encoder lattice, when it lies on one ([`crate::encoder::lattice`]),
/// and every level at 1e-9 of the record's range.
pub(crate) fn pool_weights(chans: &mut [Channel<'_>]) {
    if chans.len() < 2 {
        return;
    }
    let long = chans.iter().any(|c| c.trace.len() >= 20);
    let pooled = |get: &dyn Fn(&Trace) -> Option<&[f64]>, floor: f64| -> Option<f64> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        // (level, fourth differences) of each window counted
        let mut levels = Vec::new();
        for c in chans.iter() {
            let x = get(c.trace)?;
            for v in x {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            if (!long || c.trace.len() >= 20) && x.len() >= 6 {
                levels.push((noise_level(x), (x.len() - 4) as f64));
            }
        }
        let least = levels.iter().map(|l| l.0).fold(f64::INFINITY, f64::min);
        let (ss, count) = levels
            .iter()
            .filter(|l| l.0 <= 2.0 * least)
            .fold((0.0, 0.0), |(ss, n), (level, m)| {
                (ss + level * level * m, n + m)
            });
        let level = if count > 0.0 {
            (ss / count).sqrt()
        } else {
            0.0
        };
        Some(1.0 / level.max(floor).max(1e-9 * (hi - lo).max(1e-12)))
    };
    let theta: Vec<f64> = chans
        .iter()
        .flat_map(|c| c.trace.theta.iter().copied())
        .collect();
    let quantum = crate::encoder::lattice(&theta).map_or(0.0, |l| {
        let step = std::f64::consts::TAU / f64::from(l.counts);
        (step * step / 12.0 + l.noise * l.noise).sqrt()
    });
    let w_theta = pooled(&|t| Some(&t.theta), quantum);
    let w_omega = pooled(&|t| t.omega.as_deref(), 0.0);
    let w_x = pooled(&|t| t.x_b.as_deref(), 0.0);
    let w_v = pooled(&|t| t.v_b.as_deref(), 0.0);
    for c in chans.iter_mut() {
        if let Some(w) = w_theta {
            c.w_theta = w;
        }
        if let Some(w) = w_omega {
            c.w_omega = w;
        }
        if let Some(w) = w_x {
            c.w_x = w;
        }
        if let Some(w) = w_v {
            c.w_v = w;
        }
    }
}

/// [`pool_weights`] over each run of consecutive channels with the same `record[i]` (the
/// windows of one record, in order).
pub(crate) fn pool_weights_by_record(chans: &mut [Channel<'_>], record: &[usize]) {
    let mut start = 0;
    while start < chans.len() {
        let end = start
            + record[start..]
                .iter()
                .take_while(|r| **r == record[start])
                .count();
        pool_weights(&mut chans[start..end]);
        start = end;
    }
}

/// The channel of `trace` simulated from its first theta and `omega0` (rad/s), for traces
/// whose speed is estimated rather than measured (then `trace.omega` is None), with the
/// current held between samples.
#[cfg(test)]
pub(crate) fn channel_from(trace: &Trace, omega0: f64) -> Channel<'_> {
    channel_reading(trace, omega0, Intersample::Zoh)
}

/// The input of `trace`'s own current under `reading`: held between samples, or linear.
pub(crate) fn trace_input(trace: &Trace, reading: Intersample) -> Input {
    let t0 = trace.t[0];
    let t: Vec<f64> = trace.t.iter().map(|t| t - t0).collect();
    let iq = trace.iq.clone();
    match reading {
        Intersample::Zoh => Input::Csv {
            file: "(trace iq)".into(),
            t,
            iq,
        },
        Intersample::Foh => Input::Linear {
            file: "(trace iq)".into(),
            t,
            iq,
        },
    }
}

/// [`channel_from`] with the current read as `reading` between samples.
pub(crate) fn channel_reading(trace: &Trace, omega0: f64, reading: Intersample) -> Channel<'_> {
    let n = trace.len();
    let t0 = trace.t[0];
    let span = trace.t[n - 1] - t0;
    let w_theta = inverse_noise(&trace.theta);
    let weight = |c: &Option<Vec<f64>>| c.as_deref().map_or(0.0, inverse_noise);
    let (w_omega, w_x, w_v) = (weight(&trace.omega), weight(&trace.x_b), weight(&trace.v_b));
    Channel {
        trace,
        input: trace_input(trace, reading),
        opts: SimOptions {
            t_end: span,
            dt: span / (n - 1) as f64,
            method: super::report::resim_method(span / (n - 1) as f64),
            theta0: trace.theta[0],
            omega0,
            ..SimOptions::default()
        },
        lag_start: LagStart::Steady,
        w_theta,
        w_omega,
        w_x,
        w_v,
    }
}

/// Weighted output errors of `params` on all channels, written to `out`; false when the
/// parameters are invalid or the simulation fails. Under `current_lag` each window's
/// delivered torque starts where its `lag_start` says.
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

/// Weighted output errors of `channels` (window by window, sample by sample, as
/// [`output_errors`] and [`super::shooting::fit_states`] write them) unweighted and split by
/// window and channel: the theta errors (rad) of each window, and its omega errors (rad/s)
/// where omega was measured.
pub(crate) fn split_errors(channels: &[Channel], errors: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let (mut theta, mut omega) = (Vec::new(), Vec::new());
    let mut at = 0;
    for ch in channels {
        let n = ch.count();
        let Some(e) = errors.get(at..at + n) else {
            break;
        };
        at += n;
        let stride = n / ch.trace.len().max(1);
        theta.push(e.iter().step_by(stride).map(|v| v / ch.w_theta).collect());
        if ch.trace.omega.is_some() {
            omega.push(
                e.iter()
                    .skip(1)
                    .step_by(stride)
                    .map(|v| v / ch.w_omega)
                    .collect(),
            );
        }
    }
    (theta, omega)
}

impl Channel<'_> {
    /// Weigh every channel as `other` does (a replica of a window scored like the data).
    pub(crate) fn weigh_like(&mut self, other: &Channel) {
        self.w_theta = other.w_theta;
        self.w_omega = other.w_omega;
        self.w_x = other.w_x;
        self.w_v = other.w_v;
    }

    /// The window's measured first state: (theta rad, omega rad/s).
    pub(crate) fn start_state(&self) -> [f64; 2] {
        [self.opts.theta0, self.opts.omega0]
    }

    /// The mechanical first state of `params` that the measured one says: theta less the
    /// encoder's zero ([`Params::theta_offset`]).
    pub(crate) fn start_state_of(&self, params: &Params) -> [f64; 2] {
        [params.mechanical_angle(self.opts.theta0), self.opts.omega0]
    }
}

/// Weighted output errors of one window simulated by `params` from `state` (theta rad,
/// omega rad/s), written to `out` (of length `ch.count()`); false when the simulation fails.
/// Under `current_lag` the window's delivered torque starts where `ch.lag_start` says.
pub(crate) fn window_errors(
    params: &Params,
    ch: &Channel,
    state: [f64; 2],
    out: &mut [f64],
) -> bool {
    let mut opts = ch.opts;
    opts.theta0 = state[0];
    opts.omega0 = state[1];
    let Ok(model) = Model::new(params).map(|m| m.with_friction_reading(opts.friction)) else {
        return false;
    };
    if let Some(t_c) = model.current_lag() {
        let command = match ch.lag_start {
            LagStart::Steady => ch.trace.iq[0],
            LagStart::After { t, iq } => lagged_command(t, iq, ch.trace.t[0], t_c),
        };
        opts.torque0 = model.commanded_torque(command);
    }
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
        out[k] = ch.w_theta * (params.encoder_reading(y[0]) - ch.trace.theta[i]);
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

/// How many starts are polished: the equation-error estimate and the lowest-cost others.
pub const POLISHED_STARTS: usize = 3;

/// The solver settings of the refinement: converged when a step, and the undamped
/// Gauss-Newton step after it, would lower the cost by less than 1e-9 of itself, or the
/// step is below 1e-9 relative; the iteration cap is a safeguard, not the test.
pub const REFINE_LM: LmOptions = LmOptions {
    max_iter: 100,
    ftol: 1e-9,
    xtol: 1e-9,
    fd_step: 1e-6,
    gtol: 1e-9,
    geodesic: false,
};

/// Refine `fit` on `traces` by output error over the free parameters of `free`, with every
/// window's initial state estimated (multiple shooting, [`super::shooting::fit_joint`]).
/// `data` (the equation-error samples) updates the equation-error figures of the result.
///
/// The output error has local minima where the equation error is biased (coarse sampling,
/// differentiated noise: the crank's "equivalent parameters"), so the refinement is
/// multi-start: the equation-error estimate is always polished, with the
/// [`POLISHED_STARTS`]` - 1` cheapest of `extra_starts` (e.g. the best cells of a separable
/// least-squares grid; ranked by their output error from the measured window states); the
/// lowest final cost wins. Since the solver only accepts steps that lower the cost, the
/// result is never worse than the equation-error estimate by this criterion
/// (`cost_after <= cost_before`, both with the window states fitted).
pub fn refine(
    fit: &Fit,
    data: &EquationData,
    traces: Traces,
    free: &FreeSet,
    extra_starts: &[Values],
    reading: Intersample,
) -> Result<Refined, IdentifyError> {
    // Windows of the measured channels; each window's state starts from the completed
    // trace's (theta, omega) at its first sample and is then estimated.
    let pieces: Vec<(usize, Trace, f64)> = traces
        .measured
        .iter()
        .zip(traces.completed)
        .enumerate()
        .filter(|(_, (m, c))| m.len() >= 6 && m.len() == c.len())
        .flat_map(|(k, (m, c))| {
            segments(m, SEGMENT_S)
                .into_iter()
                .zip(segments(c, SEGMENT_S))
                .map(move |(ms, cs)| (k, ms, cs.omega.as_ref().map_or(0.0, |w| w[0])))
        })
        .collect();
    let kept: Vec<&(usize, Trace, f64)> = pieces.iter().filter(|(_, t, _)| t.len() >= 6).collect();
    let mut channels: Vec<Channel> = kept
        .iter()
        .map(|(_, t, w0)| channel_reading(t, *w0, reading))
        .collect();
    // One weight per channel and trace.
    let record: Vec<usize> = kept.iter().map(|p| p.0).collect();
    pool_weights_by_record(&mut channels, &record);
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
        let p = with_values(&fit.params, &v, keep_damping);
        Model::new(&p).is_ok().then_some(p)
    };
    let x0: Vec<f64> = params.iter().map(|p| base[p.index()]).collect();
    let (lower, upper) = free.polish_bounds();
    let measured_cost = |x: &[f64]| {
        let mut r = vec![0.0; n_res];
        match make(x) {
            Some(p) if output_errors(&p, &channels, &mut r) => r.iter().map(|v| v * v).sum::<f64>(),
            _ => f64::INFINITY,
        }
    };
    let others: Vec<Vec<f64>> = extra_starts
        .iter()
        .map(|v| params.iter().map(|p| v[p.index()]).collect::<Vec<f64>>())
        .collect();
    let costs: Vec<f64> = others.par_iter().map(|x| measured_cost(x)).collect();
    let mut order: Vec<usize> = (0..others.len()).collect();
    order.sort_by(|a, b| costs[*a].total_cmp(&costs[*b]).then(a.cmp(b)));
    let mut starts: Vec<&[f64]> = vec![&x0];
    starts.extend(
        order
            .iter()
            .filter(|i| costs[**i].is_finite())
            .take(POLISHED_STARTS - 1)
            .map(|i| others[*i].as_slice()),
    );
    let shots: Vec<Option<Shot>> = starts
        .iter()
        .map(|x| fit_joint(make, x, (&lower, &upper), &channels, &REFINE_LM))
        .collect();
    let cost_before = shots[0].as_ref().map(|s| s.cost.0).ok_or_else(|| {
        IdentifyError::Unsupported(
            "the equation-error estimate cannot be simulated on these traces".into(),
        )
    })?;
    let shot = shots
        .into_iter()
        .flatten()
        .min_by(|a, b| a.cost.1.total_cmp(&b.cost.1))
        .expect("the first start succeeded");
    let k = params.len();
    // Covariance over the parameters and the window states together: the parameters' block
    // is their marginal covariance, so the states' uncertainty is counted.
    let mut scale = super::fit::scales(free, &shot.x);
    scale.extend(
        shot.states
            .iter()
            .flat_map(|s| [s[0].abs().max(1.0), s[1].abs().max(1.0)]),
    );
    let full = at_optimum(&shot.jacobian, &shot.residuals, &scale);
    // The sandwich over windows counts residuals correlated within a window and misfit;
    // the largest of it and Gauss-Newton's (from the normal equations and from the SVD of
    // the Jacobian itself) is reported.
    let mut at = 0;
    let windows: Vec<std::ops::Range<usize>> = channels
        .iter()
        .map(|c| {
            let r = at..at + c.count();
            at += c.count();
            r
        })
        .collect();
    let sandwich = clustered_stderr(&shot.jacobian, &shot.residuals, &windows);
    let gauss_newton = gauss_newton_stderr(&shot.jacobian, &shot.residuals);
    // Residuals correlated from sample to sample (a misfit, or noise that is not white) make
    // the white-noise figures too small: they are inflated by the AR(1) factor.
    let strided: Vec<(std::ops::Range<usize>, usize)> = windows
        .iter()
        .zip(&channels)
        .map(|(r, c)| (r.clone(), c.count() / c.trace.len().max(1)))
        .collect();
    let (inflation, rho) = ar1_inflation(&shot.residuals, &strided);
    let unc = Uncertainty {
        stderr: (0..k)
            .map(|j| {
                [
                    full.stderr[j] * inflation,
                    gauss_newton[j] * inflation,
                    sandwich[j],
                ]
                .into_iter()
                .filter(|v| v.is_finite())
                .fold(f64::NAN, f64::max)
            })
            .collect(),
        correlation: full.correlation[..k]
            .iter()
            .map(|row| row[..k].to_vec())
            .collect(),
        ..parameter_block(&shot.jacobian, &shot.residuals, &scale[..k], k)
    };
    let mut refined = fit.clone();
    refined.method = match fit.method {
        "rga" => "rga+refine",
        "rga-paper" => "rga-paper+refine",
        "rls" => "rls+refine",
        _ => "varpro+refine",
    };
    refined.params = make(&shot.x).expect("the optimum is a valid model");
    let sse = data.sse(&values_of(&refined.params));
    refined.fitness = fit.fitness * fit.sse / sse;
    refined.sse = sse;
    refined.rms = (sse / data.len() as f64).sqrt();
    refined.estimate = shot.x.clone();
    refined.uncertainty = unc;
    refined.evaluations += shot.iterations as u64 * (k as u64 + 3);
    // The warnings describe the final estimate: the equation-error stage's conditioning
    // and bound warnings are replaced by the output error's.
    refined
        .warnings
        .retain(|w| !w.starts_with("ill-conditioned") && !w.contains("search bound"));
    let names: Vec<&str> = params.iter().map(|p| p.name()).collect();
    if let Some(w) = refined
        .uncertainty
        .warning(&names, super::fit::CONDITION_WARNING)
    {
        refined.warnings.push(format!("output error: {w}"));
    }
    if rho > 0.5 {
        refined.warnings.push(format!(
            "output error: the residuals are correlated from sample to sample (lag-one \
             correlation {rho:.2}), so the model does not follow these data to their noise \
             (a reading of the current between samples, or an effect, that the model lacks); \
             standard errors inflated {inflation:.1}x for it"
        ));
    }
    refined.warnings.extend(super::fit::bound_warnings(
        free,
        &values_of(&refined.params),
    ));
    Ok(Refined {
        fit: refined,
        cost_before,
        cost_after: shot.cost.1,
    })
}

/// The conditioning figures of the parameters alone (their columns with the states
/// projected out: the condition number and weak direction of what the data fix about them).
fn parameter_block(jac: &DMatrix<f64>, residuals: &[f64], scale: &[f64], k: usize) -> Uncertainty {
    let states = jac.columns(k, jac.ncols() - k).into_owned();
    let mut own = jac.columns(0, k).into_owned();
    if states.ncols() > 0 {
        if let Ok(pinv) = super::lsq::pseudo_inverse(states.clone(), 1e-12, "the window states") {
            own -= &states * (pinv * &own);
        }
    }
    at_optimum(&own, residuals, scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::Measurement;

    /// A 20 ms record whose angle moves fast in every other 0.5 s window (a 4 Hz swing of
    /// 1 rad, whose fourth differences are about five times the noise) and slowly in the
    /// rest, under white noise of 1e-3 rad: each window's own level makes the fast windows
    /// weigh a fifth of the slow ones, while the pooled weight is the same everywhere and
    /// close to 1 / the noise.
    #[test]
    fn pooled_weights_are_one_per_record_from_its_quietest_windows() {
        let dt = 0.02;
        let n = 400; // 8 s: 16 windows
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let theta: Vec<f64> = t
            .iter()
            .map(|t| {
                let fast = (t / SEGMENT_S) as usize % 2 == 0;
                0.1 * t
                    + if fast {
                        (std::f64::consts::TAU * 4.0 * t).sin()
                    } else {
                        0.0
                    }
            })
            .collect();
        let clean = Trace {
            theta,
            omega: None,
            alpha: None,
            iq: vec![0.0; n],
            t,
            x_b: None,
            v_b: None,
        };
        let noisy = Measurement {
            counts_per_rev: None,
            theta_noise: 1e-3,
            omega_noise: 0.0,
            drop_omega: true,
            drop_alpha: true,
            drop_slider: true,
            seed: 3,
        }
        .apply(&clean);
        let wins = segments(&noisy, SEGMENT_S);
        assert_eq!(wins.len(), 16);
        let own: Vec<Channel> = wins.iter().map(|w| channel_from(w, 0.0)).collect();
        let mut pooled = own.clone();
        pool_weights(&mut pooled);
        let w = pooled[0].w_theta;
        assert!(pooled.iter().all(|c| c.w_theta == w));
        assert!(
            (w * 1e-3 - 1.0).abs() < 0.35,
            "pooled weight {w} against 1e3"
        );
        for (k, c) in own.iter().enumerate() {
            if k % 2 == 0 {
                assert!(
                    c.w_theta < w / 3.0,
                    "fast window {k}: {} against {w}",
                    c.w_theta
                );
            }
        }
    }
}

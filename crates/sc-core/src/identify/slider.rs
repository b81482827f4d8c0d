//! Using a slider measurement (x_b, v_b: the paper's rig had a linear scale). The slider's
//! position x_B = r cos(theta) + sqrt(l^2 - r^2 sin^2 theta) (Eq. 3) and velocity
//! v_B = x_B' theta_dot (Eq. 6) depend on the geometry alone, so they pin r and l that the crank
//! data can only trade against the masses (docs/physics.md#identifiability).
//!
//! The joint fit stacks the equation errors and the slider errors, each block weighted by the
//! inverse of its noise level, and polishes all free parameters with Levenberg-Marquardt. The
//! equation error's noise level is the RMS equation error of the crank-only fit (floored);
//! the slider channels' come from fourth differences (floored at 1e-9 of their range).

use super::fit::{scales, Fit};
use super::polish::{levenberg_marquardt, LmOptions};
use super::refine::inverse_noise;
use super::uncertainty::at_optimum;
use super::{values_of, with_values, EquationData, FreeSet, IdentifyError, Param, Values};
use crate::kinematics::Geometry;
use crate::trace::Trace;

/// The gain from the slider data: conditioning and standard errors without and with it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SliderGain {
    /// Slider samples used (x_b and v_b counted separately).
    pub samples: usize,
    /// Condition number with crank data alone.
    pub condition_without: f64,
    /// ... and with the slider data.
    pub condition_with: f64,
    /// Standard errors of the free parameters without the slider data, by position in `free`.
    pub stderr_without: Vec<f64>,
}

struct SliderData {
    sin: Vec<f64>,
    cos: Vec<f64>,
    omega: Vec<f64>,
    x_b: Vec<f64>,
    w_x: f64,
    v_b: Vec<f64>,
    w_v: f64,
}

fn collect(traces: &[&Trace]) -> SliderData {
    let mut d = SliderData {
        sin: Vec::new(),
        cos: Vec::new(),
        omega: Vec::new(),
        x_b: Vec::new(),
        w_x: 0.0,
        v_b: Vec::new(),
        w_v: 0.0,
    };
    let (mut xs, mut vs) = (Vec::new(), Vec::new());
    for tr in traces {
        let (Some(x), Some(v), Some(w)) = (&tr.x_b, &tr.v_b, &tr.omega) else {
            continue;
        };
        d.sin.extend(tr.theta.iter().map(|t| t.sin()));
        d.cos.extend(tr.theta.iter().map(|t| t.cos()));
        d.omega.extend_from_slice(w);
        xs.extend_from_slice(x);
        vs.extend_from_slice(v);
    }
    d.w_x = if xs.is_empty() {
        0.0
    } else {
        inverse_noise(&xs)
    };
    d.w_v = if vs.is_empty() {
        0.0
    } else {
        inverse_noise(&vs)
    };
    d.x_b = xs;
    d.v_b = vs;
    d
}

/// True when some trace carries both x_b and v_b (and omega).
pub fn has_slider(traces: &[&Trace]) -> bool {
    traces
        .iter()
        .any(|t| t.x_b.is_some() && t.v_b.is_some() && t.omega.is_some())
}

/// Polish `fit` jointly on the crank equation error and the slider measurements of `traces`.
pub fn with_slider(
    fit: &Fit,
    data: &EquationData,
    traces: &[&Trace],
    free: &FreeSet,
) -> Result<(Fit, SliderGain), IdentifyError> {
    let sd = collect(traces);
    let n_e = data.len();
    let n_s = sd.x_b.len();
    if n_s == 0 {
        return Err(IdentifyError::Unsupported(
            "no trace has x_b, v_b and omega".into(),
        ));
    }
    let w_e = 1.0 / fit.rms.max(1e-15);
    let base: Values = values_of(&fit.params);
    let params: &[Param] = &free.free;
    let place = |x: &[f64]| {
        let mut v = base;
        for (p, xi) in params.iter().zip(x) {
            v[p.index()] = *xi;
        }
        v
    };
    let f = |x: &[f64], out: &mut [f64]| {
        let v = place(x);
        let (e, s) = out.split_at_mut(n_e);
        if !data.residuals(&v, e) {
            return false;
        }
        for r in e.iter_mut() {
            *r *= w_e;
        }
        if !(v[3] > 0.0 && v[4] > v[3]) {
            return false;
        }
        let geo = Geometry { r: v[3], l: v[4] };
        for i in 0..n_s {
            let k = geo.at_sin_cos(sd.sin[i], sd.cos[i]);
            s[2 * i] = sd.w_x * (k.x_b - sd.x_b[i]);
            s[2 * i + 1] = sd.w_v * (k.dx_b * sd.omega[i] - sd.v_b[i]);
        }
        true
    };
    let x0: Vec<f64> = params.iter().map(|p| base[p.index()]).collect();
    let (lower, upper) = free.polish_bounds();
    let res = levenberg_marquardt(f, &x0, &lower, &upper, n_e + 2 * n_s, &LmOptions::default())
        .ok_or_else(|| IdentifyError::Unsupported("the joint slider fit failed to start".into()))?;
    let unc = at_optimum(&res.jacobian, &res.residuals, &scales(free, &res.x));
    // The residuals are weighted by inverse noise levels, so J is in 1/(parameter unit) and
    // the standard errors come out in the parameters' units.
    let mut joint = fit.clone();
    let v = place(&res.x);
    let sse = data.sse(&v);
    joint.params = with_values(
        &fit.params,
        &v,
        fit.params.effects.crank_viscous_damping.is_some(),
    );
    joint.estimate = res.x.clone();
    joint.fitness = fit.fitness * fit.sse / sse.max(f64::MIN_POSITIVE);
    joint.sse = sse;
    joint.rms = (sse / n_e as f64).sqrt();
    joint.evaluations += res.evaluations;
    let gain = SliderGain {
        samples: 2 * n_s,
        condition_without: fit.uncertainty.condition,
        condition_with: unc.condition,
        stderr_without: fit.uncertainty.stderr.clone(),
    };
    joint.uncertainty = unc;
    joint.warnings.retain(|w| !w.starts_with("ill-conditioned"));
    // With the geometry pinned (relative standard errors of r and l below 1e-3) the crank's
    // mass-geometry trade-off is resolved, whatever the scaled condition number of the
    // stacked problem says.
    let pinned = params.iter().enumerate().all(|(i, p)| {
        p.is_linear() || joint.uncertainty.stderr[i] < 1e-3 * joint.estimate[i].abs()
    });
    let names: Vec<&str> = params.iter().map(|p| p.name()).collect();
    if !pinned {
        if let Some(w) = joint
            .uncertainty
            .warning(&names, super::fit::CONDITION_WARNING)
        {
            joint.warnings.push(format!("with the slider data: {w}"));
        }
    }
    Ok((joint, gain))
}

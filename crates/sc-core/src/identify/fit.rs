//! Running a method end to end and the shared result, [`Fit`].

use rayon::prelude::*;
use serde::Serialize;

use super::polish::{levenberg_marquardt, LmOptions};
use super::rga::{evolve, Generation, RgaOptions};
use super::rls::{rls, RlsOptions};
use super::robust::{blocks, clustered_stderr, equation_blocks};
use super::uncertainty::{at_optimum, Uncertainty};
use super::varpro::{grid_minima, projected, reduced, VarproOptions, GRID_SAMPLES};
use super::{values_of, with_values, EquationData, FreeSet, IdentifyError, Param, Values};
use crate::params::Params;

/// An identification method.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// The default RGA: the GA searches only the free nonlinear parameters (r, l); the linear
    /// ones (masses, C_d) are solved exactly by least squares in every fitness evaluation;
    /// then a Levenberg-Marquardt polish of all free parameters.
    Rga(RgaOptions),
    /// The paper's RGA exactly as Sec. 3.1 (all free parameters are genes; no polish).
    RgaPaper(RgaOptions),
    /// RLS (Eqs. 45-47) for the linear parameters; r and l must be fixed (given).
    Rls(RlsOptions),
    /// Separable least squares: deterministic grid over (r, l), linear ones solved exactly,
    /// then a polish.
    Varpro(VarproOptions),
}

impl Method {
    /// Stable name (`rga`, `rga-paper`, `rls`, `varpro`).
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rga(_) => "rga",
            Method::RgaPaper(_) => "rga-paper",
            Method::Rls(_) => "rls",
            Method::Varpro(_) => "varpro",
        }
    }

    /// The default RGA's sizes: smaller than the paper's, since it searches two genes.
    pub fn default_rga(seed: u64) -> Method {
        Method::Rga(RgaOptions {
            population: 40,
            generations: 30,
            seed,
            ..RgaOptions::default()
        })
    }
}

/// History of a run: GA generations or RLS estimates per sample.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum History {
    /// One record per generation (genes in the method's gene order).
    Generations(Vec<Generation>),
    /// The RLS estimate after each sample.
    Samples(Vec<Vec<f64>>),
    /// Nothing recorded.
    None,
}

/// The result of an identification.
#[derive(Debug, Clone)]
pub struct Fit {
    /// The method's stable name.
    pub method: &'static str,
    /// The full parameter object (the template with the estimates written in).
    pub params: Params,
    /// The free parameters.
    pub free: Vec<Param>,
    /// Their estimates, in `free` order.
    pub estimate: Vec<f64>,
    /// Standard errors, correlations and conditioning (equation error) at the estimate.
    pub uncertainty: Uncertainty,
    /// Sum of squared equation errors, N^2 m^2.
    pub sse: f64,
    /// RMS equation error, N m.
    pub rms: f64,
    /// Fitness D / SSE (Eq. 37a) with the method's D (1 unless set).
    pub fitness: f64,
    /// Samples used.
    pub samples: usize,
    /// Per-generation or per-sample history.
    pub history: History,
    /// Genes of the GA history, in order.
    pub genes: Vec<Param>,
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// Equation-error evaluations (one pass over the samples each).
    pub evaluations: u64,
}

/// Condition number above which a warning names the weak combination.
pub const CONDITION_WARNING: f64 = 1e4;

/// Identify the free parameters on `data` with `method`. `observe` sees each GA generation
/// (return false to stop early).
pub fn identify(
    data: &EquationData,
    free: &FreeSet,
    method: &Method,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<Fit, IdentifyError> {
    free.validate()?;
    data.check_size(free)?;
    let base = values_of(data.template());
    let mut evaluations = 0u64;
    let (values, history, genes, polish, d) = match method {
        Method::RgaPaper(opts) => {
            let genes = free.free.clone();
            let bounds: Vec<(f64, f64)> = genes.iter().map(|p| free.bounds[p.index()]).collect();
            let fitness = |g: &[f64]| opts.d / data.sse(&place(&base, &genes, g));
            let res = evolve(&bounds, fitness, opts, observe)?;
            evaluations += res.evaluations;
            (
                place(&base, &genes, &res.best),
                History::Generations(res.history),
                genes,
                false,
                opts.d,
            )
        }
        Method::Rga(opts) => {
            let genes = free.nonlinear();
            let (v, history) = if genes.is_empty() {
                evaluations += 1;
                (projected_or_err(data, &base, free)?, History::None)
            } else {
                let bounds: Vec<(f64, f64)> =
                    genes.iter().map(|p| free.bounds[p.index()]).collect();
                let fitness = |g: &[f64]| {
                    projected(data, &place(&base, &genes, g), free)
                        .map_or(0.0, |(_, sse)| opts.d / sse)
                };
                let res = evolve(&bounds, fitness, opts, observe)?;
                evaluations += res.evaluations;
                let v = projected_or_err(data, &place(&base, &genes, &res.best), free)?;
                (v, History::Generations(res.history))
            };
            (v, history, genes, true, opts.d)
        }
        Method::Varpro(opts) => {
            opts.validate()?;
            // The grid's best local minima are the starts, ranked on at most GRID_SAMPLES
            // samples.
            let stride = data.len().div_ceil(GRID_SAMPLES);
            let thinned;
            let coarse = if stride > 1 {
                thinned = data.thinned(stride);
                &thinned
            } else {
                data
            };
            let (starts, n) = grid_minima(coarse, &base, free, opts);
            // (A pass over the thinned samples counts as its share of a full one.)
            evaluations += (n * coarse.len() as u64).div_ceil(data.len() as u64);
            // Each start: the reduced (variable-projection) problem; where the projection
            // leaves the feasible masses, the bounded polish of every free parameter.
            let end = |(v, _): &(Values, f64)| match reduced(data, v, free) {
                Some(r) if feasible(free, &r.values) => (r.values, r.sse, r.evaluations),
                other => {
                    let spent = other.map_or(0, |r| r.evaluations);
                    let (pv, cost, evals) = polish_values(data, free, &clamped(free, v));
                    (pv, cost, evals + spent)
                }
            };
            // (A start takes some 20 passes over the samples; 30 is a margin.)
            let ends: Vec<(Values, f64, u64)> =
                if crate::parallel::pays(30 * starts.len() * data.len()) {
                    starts.par_iter().map(end).collect()
                } else {
                    starts.iter().map(end).collect()
                };
            let mut best: Option<(Values, f64)> = None;
            for (v, cost, evals) in ends {
                evaluations += evals;
                if best.as_ref().is_none_or(|b| cost < b.1) {
                    best = Some((v, cost));
                }
            }
            let v = best.map(|b| b.0).ok_or_else(|| {
                IdentifyError::Unsupported("no valid geometry in the search domain".into())
            })?;
            (v, History::None, Vec::new(), false, 1.0)
        }
        Method::Rls(opts) => {
            if !free.nonlinear().is_empty() {
                return Err(IdentifyError::Unsupported(
                    "RLS estimates only the linear parameters (m1, m2, m3, c_d): fix r and l \
                     (give them in the known parameters: `--params` or `params=`, e.g. a previous result) and free only linear ones"
                        .into(),
                ));
            }
            let lin = free.linear();
            let res = rls(data, &base, &lin, opts)?;
            evaluations += 1;
            let v = place(&base, &lin, &res.estimate);
            (v, History::Samples(res.history), lin, false, 1.0)
        }
    };
    let values = if polish {
        let (pv, _, evals) = polish_values(data, free, &values);
        evaluations += evals;
        pv
    } else {
        values
    };
    finish(
        data,
        free,
        method.name(),
        values,
        history,
        genes,
        d,
        evaluations,
    )
}

/// Typical sizes of the free parameters: the value, or 1 % of the search domain where the
/// value is smaller (a parameter estimated near zero is not "infinitely well known").
pub(crate) fn scales(free: &FreeSet, x: &[f64]) -> Vec<f64> {
    free.free
        .iter()
        .zip(x)
        .map(|(p, v)| scale(*v, free.bounds[p.index()]))
        .collect()
}

/// A parameter's typical size: |value|, but at least 1 % of its domain `(lo, hi)`.
pub(crate) fn scale(value: f64, (lo, hi): (f64, f64)) -> f64 {
    value.abs().max(0.01 * (hi - lo).abs())
}

/// Write genes into a copy of the base values.
fn place(base: &Values, params: &[Param], genes: &[f64]) -> Values {
    let mut v = *base;
    for (p, g) in params.iter().zip(genes) {
        v[p.index()] = *g;
    }
    v
}

fn projected_or_err(
    data: &EquationData,
    v: &Values,
    free: &FreeSet,
) -> Result<Values, IdentifyError> {
    projected(data, v, free).map(|(v, _)| v).ok_or_else(|| {
        IdentifyError::Unsupported(format!(
            "r = {} m, l = {} m is not a valid geometry",
            v[3], v[4]
        ))
    })
}

/// The text every bound warning of [`bound_warnings`] contains.
pub(crate) const BOUND_WARNING: &str = "is at or beyond its search bound";

/// A warning for each free parameter of `values` at or beyond its search bound.
pub(crate) fn bound_warnings(free: &FreeSet, values: &Values) -> Vec<String> {
    free.free
        .iter()
        .filter_map(|p| {
            let (lo, hi) = free.bounds[p.index()];
            let v = values[p.index()];
            (v <= lo || v >= hi).then(|| format!("{} = {v} {BOUND_WARNING} [{lo}, {hi}]", p.name()))
        })
        .collect()
}

/// Whether the free linear parameters of `v` are within the polish's bounds (masses and
/// C_d not negative).
fn feasible(free: &FreeSet, v: &Values) -> bool {
    let (lower, upper) = free.polish_bounds();
    free.free
        .iter()
        .zip(lower.iter().zip(&upper))
        .all(|(p, (lo, hi))| (*lo..=*hi).contains(&v[p.index()]))
}

/// `v` with its free parameters clamped into the polish's bounds.
fn clamped(free: &FreeSet, v: &Values) -> Values {
    let (lower, upper) = free.polish_bounds();
    let mut out = *v;
    for (p, (lo, hi)) in free.free.iter().zip(lower.iter().zip(&upper)) {
        out[p.index()] = v[p.index()].clamp(*lo, *hi);
    }
    out
}

/// Levenberg-Marquardt on the equation error over every free parameter, from `v`.
fn polish_values(data: &EquationData, free: &FreeSet, v: &Values) -> (Values, f64, u64) {
    let params = &free.free;
    let x0: Vec<f64> = params.iter().map(|p| v[p.index()]).collect();
    let (lower, upper) = free.polish_bounds();
    let f = |x: &[f64], out: &mut [f64]| data.residuals(&place(v, params, x), out);
    match levenberg_marquardt(f, &x0, &lower, &upper, data.len(), &LmOptions::default()) {
        Some(res) => (place(v, params, &res.x), res.cost, res.evaluations),
        None => (*v, data.sse(v), 1),
    }
}

#[allow(clippy::too_many_arguments)]
fn finish(
    data: &EquationData,
    free: &FreeSet,
    method: &'static str,
    values: Values,
    history: History,
    genes: Vec<Param>,
    d: f64,
    mut evaluations: u64,
) -> Result<Fit, IdentifyError> {
    let n = data.len();
    let mut residuals = vec![0.0; n];
    if !data.residuals(&values, &mut residuals) {
        return Err(IdentifyError::Unsupported(format!(
            "the estimate is not a valid mechanism (r = {} m, l = {} m)",
            values[3], values[4]
        )));
    }
    let sse: f64 = residuals.iter().map(|r| r * r).sum();
    // Jacobian of the equation error for the uncertainty (central differences, exact for
    // the linear parameters up to round-off).
    let params = &free.free;
    let x: Vec<f64> = params.iter().map(|p| values[p.index()]).collect();
    let jac = {
        let k = params.len();
        let mut jac = nalgebra::DMatrix::zeros(n, k);
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        for (j, p) in params.iter().enumerate() {
            let h = 1e-6 * x[j].abs().max(1e-6);
            let (mut vp, mut vm) = (values, values);
            vp[p.index()] += h;
            vm[p.index()] -= h;
            let (okp, okm) = (data.residuals(&vp, &mut rp), data.residuals(&vm, &mut rm));
            for i in 0..n {
                jac[(i, j)] = match (okp, okm) {
                    (true, true) => (rp[i] - rm[i]) / (2.0 * h),
                    (true, false) => (rp[i] - residuals[i]) / h,
                    (false, true) => (residuals[i] - rm[i]) / h,
                    (false, false) => 0.0,
                };
            }
            evaluations += 2;
        }
        jac
    };
    let mut uncertainty = at_optimum(&jac, &residuals, &scales(free, &x));
    // Equation errors of smoothed derivatives are correlated over the derivative window,
    // and a misfit adds structure: the larger of the Gauss-Newton and the block sandwich's
    // standard error (correlations stay Gauss-Newton's).
    let sandwich = clustered_stderr(&jac, &residuals, &blocks(n, equation_blocks(n)));
    for (s, c) in uncertainty.stderr.iter_mut().zip(sandwich) {
        if c.is_finite() {
            *s = s.max(c);
        }
    }
    let names: Vec<&str> = params.iter().map(|p| p.name()).collect();
    let mut warnings = Vec::new();
    if let Some(w) = uncertainty.warning(&names, CONDITION_WARNING) {
        warnings.push(w);
    }
    warnings.extend(bound_warnings(free, &values));
    Ok(Fit {
        method,
        params: with_values(
            data.template(),
            &values,
            free.is_free(Param::Cd) || values[5] != 0.0,
        ),
        free: params.clone(),
        estimate: x,
        uncertainty,
        sse,
        rms: (sse / n as f64).sqrt(),
        fitness: d / sse,
        samples: n,
        history,
        genes,
        warnings,
        evaluations,
    })
}

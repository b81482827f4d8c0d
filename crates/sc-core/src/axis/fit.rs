//! Least squares of the axis equation on preprocessed records (IDIM-LS): `u = X p`, solved by
//! the same stable normal-equation solver as the slider-crank ([`crate::identify::lsq::solve`]),
//! with standard errors.
//!
//! Standard errors: the classical `s^2 (X^T X)^-1` (what the EMPS benchmark reports) assumes
//! white residuals; the residual of a filtered record is not, so the reported `stderr` is the
//! classical one inflated by `sqrt(tau)`, tau the residual's integrated autocorrelation time
//! ([`crate::diagnose::stats::autocorrelation_time`]); `stderr_white` keeps the classical one.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::regressor::AxisColumn;
use crate::diagnose::stats::autocorrelation_time;
use crate::error::NumericError;
use crate::identify::data::Normal;
use crate::identify::lsq::try_solve;

/// Why [`fit`] cannot fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer samples than columns (or no columns).
    #[error("fewer samples ({samples}) than parameters ({params})")]
    TooFew {
        /// Samples given.
        samples: usize,
        /// Columns to fit.
        params: usize,
    },
    /// The normal equations overflow (a sample or a derivative too large).
    #[error(transparent)]
    Numeric(#[from] NumericError),
}

/// The regressor of one record: q, q_d, q_dd and the force to explain.
#[derive(Debug, Clone, Copy)]
pub struct Samples<'a> {
    /// Position, m.
    pub q: &'a [f64],
    /// Velocity, m/s.
    pub qd: &'a [f64],
    /// Acceleration, m/s^2.
    pub qdd: &'a [f64],
    /// Force the model must explain, N (the drive, plus any known force).
    pub u: &'a [f64],
}

impl Samples<'_> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// The model's force `X p` at every sample.
    pub fn predict(&self, cols: &[AxisColumn], coef: &[f64]) -> Vec<f64> {
        (0..self.len())
            .map(|k| {
                cols.iter()
                    .zip(coef)
                    .map(|(c, p)| c.value(self.q[k], self.qd[k], self.qdd[k]) * p)
                    .sum()
            })
            .collect()
    }

    /// Residual `u - X p`, N.
    pub fn residual(&self, cols: &[AxisColumn], coef: &[f64]) -> Vec<f64> {
        self.predict(cols, coef)
            .iter()
            .zip(self.u)
            .map(|(p, u)| u - p)
            .collect()
    }
}

/// A least-squares fit of the axis equation.
#[derive(Debug, Clone, Serialize)]
pub struct AxisFit {
    /// The columns' short names, in order.
    pub names: Vec<&'static str>,
    /// Estimates, in the columns' units.
    #[serde(skip)]
    pub cols: Vec<AxisColumn>,
    /// Estimates.
    pub coef: Vec<f64>,
    /// Standard errors corrected for the residual's autocorrelation (module doc).
    pub stderr: Vec<f64>,
    /// Classical standard errors `s sqrt(diag (X^T X)^-1)` (white residual assumed).
    pub stderr_white: Vec<f64>,
    /// Residual sum of squares, N^2.
    pub sse: f64,
    /// Samples used.
    pub n: usize,
    /// Residual autocorrelation time, samples.
    pub tau: f64,
}

impl AxisFit {
    /// Root-mean-square residual, N.
    pub fn rms(&self) -> f64 {
        (self.sse / self.n.max(1) as f64).sqrt()
    }
}

/// The least-squares coefficients and the residual sum of squares only (no standard errors):
/// what a search over a nonlinear parameter needs. None when there are too few samples or
/// the normal equations overflow.
pub fn coefficients(data: &[Samples], cols: &[AxisColumn]) -> Option<(Vec<f64>, f64)> {
    let (normal, _) = normal_equations(data, cols).ok()?;
    let (coef, _) = try_solve(&normal).ok()?;
    let coef: Vec<f64> = coef.iter().copied().collect();
    let sse = data
        .iter()
        .map(|d| d.residual(cols, &coef).iter().map(|v| v * v).sum::<f64>())
        .sum();
    Some((coef, sse))
}

/// `X^T X`, `X^T u`, `u^T u` over every record, and the sample count; an error when there
/// are fewer samples than columns.
fn normal_equations(data: &[Samples], cols: &[AxisColumn]) -> Result<(Normal, usize), FitError> {
    let p = cols.len();
    let n: usize = data.iter().map(Samples::len).sum();
    if n <= p || p == 0 {
        return Err(FitError::TooFew {
            samples: n,
            params: p,
        });
    }
    let mut gram = DMatrix::zeros(p, p);
    let mut xty = DVector::zeros(p);
    let mut yty = 0.0;
    let mut row = vec![0.0; p];
    for d in data {
        for k in 0..d.len() {
            for (j, c) in cols.iter().enumerate() {
                row[j] = c.value(d.q[k], d.qd[k], d.qdd[k]);
            }
            for i in 0..p {
                xty[i] += row[i] * d.u[k];
                for j in 0..=i {
                    gram[(i, j)] += row[i] * row[j];
                }
            }
            yty += d.u[k] * d.u[k];
        }
    }
    for i in 0..p {
        for j in 0..i {
            gram[(j, i)] = gram[(i, j)];
        }
    }
    Ok((Normal { gram, xty, yty }, n))
}

/// Fit the columns `cols` to the records `data` jointly, with standard errors. An error when
/// there are fewer samples than columns, or when the normal equations overflow.
pub fn fit(data: &[Samples], cols: &[AxisColumn]) -> Result<AxisFit, FitError> {
    let p = cols.len();
    let (normal, n) = normal_equations(data, cols)?;
    let (coef, _) = try_solve(&normal)?;
    let coef: Vec<f64> = coef.iter().copied().collect();
    // Exact residuals (the normal-equation SSE loses digits when the fit is good).
    let mut sse = 0.0;
    let mut resid = Vec::with_capacity(n);
    for d in data {
        let r = d.residual(cols, &coef);
        sse += r.iter().map(|v| v * v).sum::<f64>();
        resid.extend(r);
    }
    let tau = autocorrelation_time(&resid);
    let s2 = sse / (n - p) as f64;
    let inv = normal
        .gram
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(p, p, f64::NAN));
    let stderr_white: Vec<f64> = (0..p).map(|i| (s2 * inv[(i, i)]).sqrt()).collect();
    let stderr = stderr_white.iter().map(|s| s * tau.sqrt()).collect();
    Ok(AxisFit {
        names: cols.iter().map(AxisColumn::name).collect(),
        cols: cols.to_vec(),
        coef,
        stderr,
        stderr_white,
        sse,
        n,
        tau,
    })
}

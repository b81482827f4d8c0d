//! Least squares of the axis equation on preprocessed records (IDIM-LS): `u = X p`, solved by
//! the same stable normal-equation solver as the slider-crank ([`crate::identify::lsq::solve`]),
//! with standard errors.
//!
//! Standard errors: the classical `s^2 (X^T X)^-1` (what the EMPS benchmark reports) assumes
//! white residuals; the residual of a filtered record is not, so the reported `stderr` is the
//! classical one inflated by `sqrt(tau)`, tau the residual's integrated autocorrelation time
//! ([`crate::diagnose::stats::autocorrelation_time`]); `stderr_white` keeps the classical one.
//! With a position ripple, whose period was searched on the same data, both come from the
//! covariance of the columns and the period together (the Gram matrix bordered by the
//! period's column d(X p)/dP), not from the columns at a period taken as exact.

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

/// The derivative of the model's force `X p` by the ripple's period, m, at every sample of
/// `data` in order; None without a ripple column.
fn period_column(data: &[Samples], cols: &[AxisColumn], coef: &[f64]) -> Option<Vec<f64>> {
    let tau = std::f64::consts::TAU;
    let (mut a_sin, mut a_cos, mut period) = (0.0, 0.0, None);
    for (c, v) in cols.iter().zip(coef) {
        match *c {
            AxisColumn::RippleSin(p) => (a_sin, period) = (*v, Some(p)),
            AxisColumn::RippleCos(p) => (a_cos, period) = (*v, Some(p)),
            _ => {}
        }
    }
    let period = period?;
    Some(
        data.iter()
            .flat_map(|d| d.q.iter())
            .map(|q| {
                let (s, c) = (tau * q / period).sin_cos();
                // d sin(2 pi q / P)/dP = -(2 pi q / P^2) cos, d cos/dP = +(2 pi q / P^2) sin.
                tau * q / (period * period) * (a_cos * s - a_sin * c)
            })
            .collect(),
    )
}

/// The Gram matrix of the columns and the period's column `d` (one more row and column).
fn with_period(
    data: &[Samples],
    cols: &[AxisColumn],
    gram: &DMatrix<f64>,
    d: &[f64],
) -> DMatrix<f64> {
    let p = cols.len();
    let mut g = DMatrix::zeros(p + 1, p + 1);
    g.view_mut((0, 0), (p, p)).copy_from(gram);
    let mut k = 0;
    for s in data {
        for j in 0..s.len() {
            for (i, c) in cols.iter().enumerate() {
                g[(i, p)] += c.value(s.q[j], s.qd[j], s.qdd[j]) * d[k];
            }
            g[(p, p)] += d[k] * d[k];
            k += 1;
        }
    }
    for i in 0..p {
        g[(p, i)] = g[(i, p)];
    }
    g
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
    // With a ripple, its period was searched on these data: the covariance is that of the
    // columns and the period together (the period's column d = d(X p)/dP), whose block for
    // the columns is wider than (X^T X)^-1 where the period trades against the ripple's phase.
    let (gram, dof) = match period_column(data, cols, &coef) {
        Some(d) if n > p + 1 => (with_period(data, cols, &normal.gram, &d), n - p - 1),
        _ => (normal.gram.clone(), n - p),
    };
    let s2 = sse / dof as f64;
    let q = gram.nrows();
    let inv = gram
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(q, q, f64::NAN));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The period's column is the derivative of the model's force by the period (central
    /// differences), and with it the ripple's standard errors are at least those at a period
    /// taken as exact.
    #[test]
    fn the_period_column_is_the_force_derivative_and_widens_the_ripple() {
        let n = 4000;
        let q: Vec<f64> = (0..n)
            .map(|k| 0.4 * (k as f64 * 1.3e-3).sin() + 0.05)
            .collect();
        let qd: Vec<f64> = (0..n).map(|k| 0.52 * (k as f64 * 1.3e-3).cos()).collect();
        let qdd: Vec<f64> = (0..n).map(|k| -0.676 * (k as f64 * 1.3e-3).sin()).collect();
        let period = 0.037;
        let cols = [
            AxisColumn::Mass,
            AxisColumn::Viscous,
            AxisColumn::RippleSin(period),
            AxisColumn::RippleCos(period),
        ];
        let coef = [20.0, 60.0, 0.8, -0.5];
        let noise = |k: usize| 0.3 * ((k * 7919 % 1000) as f64 / 1000.0 - 0.5);
        let u: Vec<f64> = (0..n)
            .map(|k| {
                cols.iter()
                    .zip(&coef)
                    .map(|(c, v)| c.value(q[k], qd[k], qdd[k]) * v)
                    .sum::<f64>()
                    + noise(k)
            })
            .collect();
        let data = [Samples {
            q: &q,
            qd: &qd,
            qdd: &qdd,
            u: &u,
        }];
        let d = period_column(&data, &cols, &coef).unwrap();
        let at = |p: f64| {
            let c = [
                cols[0],
                cols[1],
                AxisColumn::RippleSin(p),
                AxisColumn::RippleCos(p),
            ];
            data[0].predict(&c, &coef)
        };
        let h = 1e-7;
        let (plus, minus) = (at(period + h), at(period - h));
        for k in [0, 1234, 3999] {
            let fd = (plus[k] - minus[k]) / (2.0 * h);
            assert!(
                (d[k] - fd).abs() < 1e-5 * fd.abs().max(1.0),
                "{k}: {} {fd}",
                d[k]
            );
        }
        let f = fit(&data, &cols).unwrap();
        // The bordered covariance's ripple block against the one at an exact period.
        let (normal, _) = normal_equations(&data, &cols).unwrap();
        let plain = normal.gram.clone().try_inverse().unwrap();
        let s2 = f.sse / (n - 5) as f64;
        for i in 2..4 {
            let exact_period = (s2 * plain[(i, i)]).sqrt();
            assert!(
                f.stderr_white[i] > exact_period,
                "{i}: {} {exact_period}",
                f.stderr_white[i]
            );
        }
    }
}

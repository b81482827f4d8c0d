//! Recursive least squares, the paper's Eqs. 45-47 (with the transpose Eq. 46 lost,
//! misprint 5) and an optional forgetting factor lambda:
//!
//! ```text
//! K(t+1) = P(t) x(t+1) [lambda + x(t+1)^T P(t) x(t+1)]^-1                      (46)
//! a(t+1) = a(t) + K(t+1) [y(t+1) - x(t+1)^T a(t)]                              (45)
//! P(t+1) = [P(t) - K(t+1) x(t+1)^T P(t)] / lambda                              (47)
//! ```
//!
//! on the correct regressor of [`crate::regressor`], with the geometry (r, l) given.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::data::{linear_columns, EquationData};
use super::{IdentifyError, Param, Values};

/// RLS options.
#[derive(Debug, Clone, PartialEq)]
pub struct RlsOptions {
    /// Initial covariance P(0) = p0 I (large = vague prior).
    pub p0: f64,
    /// Forgetting factor lambda in (0, 1]; 1 = ordinary RLS.
    pub forgetting: f64,
    /// Initial estimate a(0) (default: zeros).
    pub initial: Option<Vec<f64>>,
}

impl Default for RlsOptions {
    fn default() -> Self {
        RlsOptions {
            p0: 1e8,
            forgetting: 1.0,
            initial: None,
        }
    }
}

impl RlsOptions {
    /// Check the options: p0 > 0 finite, forgetting in (0, 1].
    pub fn validate(&self) -> Result<(), IdentifyError> {
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return Err(IdentifyError::Option {
                option: "forgetting",
                reason: format!("must be in (0, 1], got {}", self.forgetting),
            });
        }
        if !(self.p0 > 0.0 && self.p0.is_finite()) {
            return Err(IdentifyError::Option {
                option: "p0",
                reason: format!("must be positive, got {}", self.p0),
            });
        }
        Ok(())
    }
}

/// RLS outcome.
#[derive(Debug, Clone, Serialize)]
pub struct RlsResult {
    /// The final estimate of the linear parameters, in `params` order.
    pub estimate: Vec<f64>,
    /// The linear parameters estimated.
    pub params: Vec<Param>,
    /// The estimate after each sample (the paper's Fig. 10).
    pub history: Vec<Vec<f64>>,
}

/// Run RLS for the linear parameters `linear` with the other values (geometry included) in `v`.
pub fn rls(
    data: &EquationData,
    v: &Values,
    linear: &[Param],
    opts: &RlsOptions,
) -> Result<RlsResult, IdentifyError> {
    opts.validate()?;
    let n = linear.len();
    let cols = linear_columns(linear);
    let (ys, xs) = data.rows(v, &cols).ok_or_else(|| {
        IdentifyError::Unsupported(format!(
            "r = {} m, l = {} m is not a valid geometry for RLS",
            v[3], v[4]
        ))
    })?;
    let mut a = match &opts.initial {
        Some(a0) if a0.len() == n => DVector::from_column_slice(a0),
        Some(a0) => {
            return Err(IdentifyError::Option {
                option: "initial",
                reason: format!("needs {n} values, got {}", a0.len()),
            })
        }
        None => DVector::zeros(n),
    };
    let mut p = DMatrix::identity(n, n) * opts.p0;
    let lambda = opts.forgetting;
    let mut history = Vec::with_capacity(ys.len());
    for (i, y) in ys.iter().enumerate() {
        let x = xs.row(i).transpose();
        let px = &p * &x;
        let denom = lambda + x.dot(&px); // scalar: the transpose of Eq. 46
        let k = &px / denom;
        let err = y - x.dot(&a);
        a += &k * err;
        p = (&p - &k * px.transpose()) / lambda;
        // Keep P symmetric against round-off.
        p = (&p + p.transpose()) * 0.5;
        history.push(a.iter().copied().collect());
    }
    Ok(RlsResult {
        estimate: a.iter().copied().collect(),
        params: linear.to_vec(),
        history,
    })
}

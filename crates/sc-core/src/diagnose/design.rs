//! Regressor rows of every catalogue column at one template (geometry, motor, known
//! effects), computed once and reused by every candidate model: a candidate picks a subset of
//! the columns, and least squares on that subset fits it (the equation error is linear in
//! every column's parameter; [`crate::regressor`]).

use nalgebra::{DMatrix, DVector};

use super::pieces::{lag_filter, Piece};
use crate::dynamics::Model;
use crate::params::Params;
use crate::regressor::{Column, Regressor};

/// Rows of `columns` on the samples of `pieces` at `template`.
#[derive(Debug, Clone)]
pub struct Design {
    /// The columns, in order.
    pub columns: Vec<Column>,
    /// Column-major values `x[j][i]`.
    pub x: Vec<Vec<f64>>,
    /// y with every column's parameter at zero (the template's other terms known), N m.
    pub y: Vec<f64>,
    /// The template's value of each column's parameter (non-zero for known effects).
    pub values: Vec<f64>,
    /// Kt iq at each sample, N m (the commanded torque without eps).
    pub kt_iq: Vec<f64>,
    pieces: Vec<Piece>,
    kt: f64,
}

/// A subset of the design's columns with an optional current lag: one candidate model's
/// linear structure.
#[derive(Debug, Clone, PartialEq)]
pub struct Subset {
    /// Indices into [`Design::columns`].
    pub cols: Vec<usize>,
    /// Current-lag time constant T_c, s, if the model has one.
    pub t_c: Option<f64>,
    /// Columns held at zero (a mass at its bound), neither fitted nor taken from the template.
    pub zero: Vec<usize>,
}

/// A least-squares fit of a subset.
#[derive(Debug, Clone)]
pub struct LinearFit {
    /// Coefficients, in subset order.
    pub coef: Vec<f64>,
    /// (X^T X)^-1 (pseudo-inverse), for the covariance sigma^2 (X^T X)^-1.
    pub xtx_inv: DMatrix<f64>,
    /// Residuals X c - y at the samples.
    pub residuals: Vec<f64>,
    /// Sum of squared residuals, N^2 m^2.
    pub sse: f64,
}

impl Design {
    /// Rows at `template` on `pieces`. None when the template is not a valid model.
    pub fn new(template: &Params, pieces: &[Piece], columns: &[Column]) -> Option<Design> {
        let model = Model::new(template).ok()?;
        let reg = Regressor::new(&model, columns);
        let n: usize = pieces.iter().map(|p| p.trace.len()).sum();
        let mut x = vec![Vec::with_capacity(n); columns.len()];
        let mut y = Vec::with_capacity(n);
        let mut kt_iq = Vec::with_capacity(n);
        let mut row = vec![0.0; columns.len()];
        let kt = template.motor.kt;
        for p in pieces {
            let tr = &p.trace;
            let (w, a) = (tr.omega.as_ref()?, tr.alpha.as_ref()?);
            for i in 0..tr.len() {
                let theta = template.mechanical_angle(tr.theta[i]);
                y.push(reg.row(theta, w[i], a[i], tr.iq[i], &mut row));
                for (col, v) in x.iter_mut().zip(&row) {
                    col.push(*v);
                }
                kt_iq.push(kt * tr.iq[i]);
            }
        }
        Some(Design {
            columns: columns.to_vec(),
            values: columns.iter().map(|c| c.value_in(&model)).collect(),
            x,
            y,
            kt_iq,
            pieces: pieces.to_vec(),
            kt,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// Index of a column.
    pub fn index(&self, c: Column) -> Option<usize> {
        self.columns.iter().position(|k| *k == c)
    }

    /// The pieces the rows come from.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The target y and the subset's matrix X for `s`. Columns outside the subset keep their
    /// template values (known effects); with a current lag, the delivered torque replaces the
    /// commanded one (the torque-constant column, if in the subset, scales the delivered
    /// torque).
    pub fn system(&self, s: &Subset) -> (DVector<f64>, DMatrix<f64>) {
        let n = self.len();
        let mut y = DVector::from_column_slice(&self.y);
        for (j, v) in self.values.iter().enumerate() {
            if *v != 0.0 && !s.cols.contains(&j) && !s.zero.contains(&j) {
                for i in 0..n {
                    y[i] -= self.x[j][i] * v;
                }
            }
        }
        let eps_col = self.index(Column::TorqueConstantError);
        let lagged = s.t_c.map(|t_c| self.lagged_kt_iq(t_c));
        if let Some(tau) = &lagged {
            let eps_known = match eps_col {
                Some(j) if !s.cols.contains(&j) => self.values[j],
                _ => 0.0,
            };
            for i in 0..n {
                y[i] += (1.0 + eps_known) * (tau[i] - self.kt_iq[i]);
            }
        }
        let x = DMatrix::from_fn(n, s.cols.len(), |i, k| {
            let j = s.cols[k];
            match (&lagged, eps_col) {
                (Some(tau), Some(e)) if e == j => -tau[i],
                _ => self.x[j][i],
            }
        });
        (y, x)
    }

    /// Kt times the lag filter of iq, N m, at every sample.
    pub fn lagged_kt_iq(&self, t_c: f64) -> Vec<f64> {
        self.pieces
            .iter()
            .flat_map(|p| lag_filter(p, t_c))
            .map(|v| v * self.kt)
            .collect()
    }

    /// Least squares on the subset. None when the subset is empty of samples.
    pub fn fit(&self, s: &Subset) -> Option<LinearFit> {
        let (y, x) = self.system(s);
        Some(solve(&x, &y))
    }

    /// Residuals `X c - y` of given coefficients (a model fitted elsewhere) on this design.
    pub fn residuals(&self, s: &Subset, coef: &[f64]) -> Vec<f64> {
        let (y, x) = self.system(s);
        let r = x * DVector::from_column_slice(coef) - y;
        r.iter().copied().collect()
    }
}

/// Least squares with column equilibration and a pseudo-inverse (rank-deficient subsets get
/// the minimum-norm solution).
pub fn solve(x: &DMatrix<f64>, y: &DVector<f64>) -> LinearFit {
    let k = x.ncols();
    if k == 0 || x.nrows() == 0 {
        let residuals: Vec<f64> = y.iter().map(|v| -v).collect();
        return LinearFit {
            sse: residuals.iter().map(|v| v * v).sum(),
            coef: vec![0.0; k],
            xtx_inv: DMatrix::zeros(k, k),
            residuals,
        };
    }
    let scale: Vec<f64> = (0..k)
        .map(|j| {
            let nrm = x.column(j).norm();
            if nrm > 0.0 {
                1.0 / nrm
            } else {
                1.0
            }
        })
        .collect();
    let xs = DMatrix::from_fn(x.nrows(), k, |i, j| x[(i, j)] * scale[j]);
    let g = xs.transpose() * &xs;
    let b = xs.transpose() * y;
    // Checked (finite input, an iteration cap); a failure leaves no solution (zeros).
    let ginv = crate::identify::lsq::pseudo_inverse(g, 1e-13, "a candidate's normal equations")
        .unwrap_or_else(|_| DMatrix::zeros(k, k));
    let cs = &ginv * b;
    let coef: Vec<f64> = (0..k).map(|j| cs[j] * scale[j]).collect();
    let xtx_inv = DMatrix::from_fn(k, k, |a, b| ginv[(a, b)] * scale[a] * scale[b]);
    let r = x * DVector::from_column_slice(&coef) - y;
    let residuals: Vec<f64> = r.iter().copied().collect();
    LinearFit {
        sse: residuals.iter().map(|v| v * v).sum(),
        coef,
        xtx_inv,
        residuals,
    }
}

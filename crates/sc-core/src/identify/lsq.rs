//! Linear least squares on the regressor (the paper's Eq. 43, solved stably): the free linear
//! parameters at a fixed geometry, and the remaining sum of squares.
//!
//! Also the bounded linear algebra every least-squares step uses: [`svd`],
//! [`pseudo_inverse`] and [`symmetric_eigen`] check their input for non-finite values and cap
//! their iterations (nalgebra's iterations never end on nan or inf), returning a
//! [`NumericError`] instead of hanging or panicking.

use nalgebra::{DMatrix, DVector, SymmetricEigen, SVD};

use super::data::{linear_columns, EquationData, Normal};
use super::{Param, Values};
use crate::error::NumericError;

/// Iteration cap of the SVD and eigen iterations: far above the few dozen sweeps a finite
/// matrix of sc's sizes (at most a few dozen columns) needs.
pub const MAX_ITERATIONS: usize = 10_000;

/// Whether every entry is finite.
pub fn all_finite<'a>(values: impl IntoIterator<Item = &'a f64>) -> bool {
    values.into_iter().all(|v| v.is_finite())
}

/// The SVD of `m` (unordered singular values), checked: `what` names the computation in the
/// error.
pub fn svd(
    m: DMatrix<f64>,
    u: bool,
    v: bool,
    what: &'static str,
) -> Result<SVD<f64, nalgebra::Dyn, nalgebra::Dyn>, NumericError> {
    if !all_finite(m.iter()) {
        return Err(NumericError::NonFinite { what });
    }
    let out = SVD::try_new_unordered(m, u, v, f64::EPSILON, MAX_ITERATIONS).ok_or(
        NumericError::NoConvergence {
            what,
            method: "SVD",
            iterations: MAX_ITERATIONS,
        },
    )?;
    if !all_finite(out.singular_values.iter()) {
        return Err(NumericError::NonFinite { what });
    }
    Ok(out)
}

/// What a least-squares step needs of a tall matrix `m` (n rows, k columns) and a right-hand
/// side `r` (n values): the singular values, V^T and U^T r, without U itself.
#[derive(Debug, Clone)]
pub struct TallSvd {
    /// The k singular values (unordered, as [`svd`]).
    pub singular_values: DVector<f64>,
    /// V^T (k x k).
    pub v_t: DMatrix<f64>,
    /// U^T r (k values), if `r` was given.
    pub ut_r: Option<DVector<f64>>,
    /// What applies U^T to another vector (when `r` was given).
    left: Option<Left>,
}

/// U, or its factors Q (Householder) and U_R.
#[derive(Debug, Clone)]
enum Left {
    Full(DMatrix<f64>),
    /// Q's factors, U_R, and n.
    Reduced(
        Box<nalgebra::linalg::QR<f64, nalgebra::Dyn, nalgebra::Dyn>>,
        DMatrix<f64>,
        usize,
    ),
}

impl TallSvd {
    /// U^T y for another right-hand side `y` (n values); None if the decomposition was made
    /// without one, or `y` has the wrong length.
    pub fn ut(&self, y: &[f64]) -> Option<DVector<f64>> {
        let y = DVector::from_column_slice(y);
        match self.left.as_ref()? {
            Left::Full(u) => (u.nrows() == y.len()).then(|| u.tr_mul(&y)),
            Left::Reduced(qr, u_r, n) => {
                let k = u_r.nrows();
                let mut y = y;
                if y.len() != *n {
                    return None;
                }
                qr.q_tr_mul(&mut y);
                Some(u_r.tr_mul(&y.rows(0, k).into_owned()))
            }
        }
    }
}

/// [`TallSvd`] of `m` and `r`, checked as [`svd`]. Where `m` has at least twice as many rows
/// as columns it is reduced first, m = Q R (Householder), and the k x k factor R is
/// decomposed instead (its singular values and V are m's, and U^T r = U_R^T Q^T r), as
/// LAPACK's drivers do: the SVD's rotations then run on k-long rows, not n-long ones.
pub fn tall_svd(
    m: DMatrix<f64>,
    r: Option<&[f64]>,
    what: &'static str,
) -> Result<TallSvd, NumericError> {
    let (n, k) = m.shape();
    let rhs = r.map(DVector::from_column_slice);
    // The matrix decomposed, the right-hand side it sees, and Q where m was reduced.
    let (factor, rhs, qr) = if n < 2 * k {
        (m, rhs, None)
    } else {
        if !all_finite(m.iter()) || !rhs.as_ref().is_none_or(|r| all_finite(r.iter())) {
            return Err(NumericError::NonFinite { what });
        }
        let qr = m.qr();
        let qt_r = rhs.map(|mut r| {
            qr.q_tr_mul(&mut r);
            r.rows(0, k).into_owned()
        });
        (qr.r(), qt_r, Some(qr))
    };
    let out = svd(factor, rhs.is_some(), true, what)?;
    let ut_r = match (&rhs, &out.u) {
        (Some(r), Some(u)) => Some(u.tr_mul(r)),
        _ => None,
    };
    let v_t = out.v_t.ok_or(NumericError::NonFinite { what })?;
    let left = out.u.map(|u| match qr {
        None => Left::Full(u),
        Some(qr) => Left::Reduced(Box::new(qr), u, n),
    });
    Ok(TallSvd {
        singular_values: out.singular_values,
        v_t,
        ut_r,
        left,
    })
}

/// The pseudo-inverse of `m`, singular values at most `eps` treated as zero; checked.
pub fn pseudo_inverse(
    m: DMatrix<f64>,
    eps: f64,
    what: &'static str,
) -> Result<DMatrix<f64>, NumericError> {
    svd(m, true, true, what)?
        .pseudo_inverse(eps)
        .map_err(|_| NumericError::NonFinite { what })
}

/// The eigendecomposition of the symmetric `m`; checked.
pub fn symmetric_eigen(
    m: DMatrix<f64>,
    what: &'static str,
) -> Result<SymmetricEigen<f64, nalgebra::Dyn>, NumericError> {
    if !all_finite(m.iter()) {
        return Err(NumericError::NonFinite { what });
    }
    SymmetricEigen::try_new(m, f64::EPSILON, MAX_ITERATIONS).ok_or(NumericError::NoConvergence {
        what,
        method: "symmetric eigendecomposition",
        iterations: MAX_ITERATIONS,
    })
}

/// [`try_solve`], with a failure as nan estimates and an infinite sum of squares (which every
/// search ranks last).
pub fn solve(normal: &Normal) -> (DVector<f64>, f64) {
    try_solve(normal).unwrap_or_else(|_| {
        (
            DVector::from_element(normal.xty.len(), f64::NAN),
            f64::INFINITY,
        )
    })
}

/// Solve the normal equations by Cholesky, falling back to an SVD pseudo-inverse when the
/// columns are (nearly) collinear. Returns the estimate and the residual sum of squares; an
/// error when the normal equations hold a non-finite value (an overflow).
pub fn try_solve(normal: &Normal) -> Result<(DVector<f64>, f64), NumericError> {
    let what = "the least-squares solve";
    let n = normal.xty.len();
    if !(all_finite(normal.gram.iter()) && all_finite(normal.xty.iter()) && normal.yty.is_finite())
    {
        return Err(NumericError::NonFinite { what });
    }
    if n == 0 {
        return Ok((DVector::zeros(0), normal.yty));
    }
    // Scale columns to unit norm for conditioning.
    let scale: DVector<f64> = DVector::from_iterator(
        n,
        (0..n).map(|i| {
            let d = normal.gram[(i, i)].sqrt();
            if d > 0.0 {
                1.0 / d
            } else {
                1.0
            }
        }),
    );
    let g = DVector::from_iterator(
        n * n,
        (0..n * n).map(|k| {
            let (i, j) = (k % n, k / n);
            normal.gram[(i, j)] * scale[i] * scale[j]
        }),
    );
    let g = DMatrix::from_column_slice(n, n, g.as_slice());
    let b = normal.xty.component_mul(&scale);
    let z = match g.clone().cholesky() {
        Some(ch) => ch.solve(&b),
        None => svd(g, true, true, what)?
            .solve(&b, 1e-12)
            .unwrap_or_else(|_| DVector::zeros(n)),
    };
    let p = z.component_mul(&scale);
    // SSE = y'y - 2 p'X'y + p'X'Xp, evaluated stably.
    let sse = normal.yty - 2.0 * p.dot(&normal.xty) + (&normal.gram * &p).dot(&p);
    if !(all_finite(p.iter()) && sse.is_finite()) {
        return Err(NumericError::NonFinite { what });
    }
    Ok((p, sse.max(0.0)))
}

/// The free linear parameters solved exactly at the geometry (and fixed values) in `v`:
/// returns the completed values and the sum of squares, or None for an invalid geometry (or
/// normal equations that overflow).
pub fn solve_linear(data: &EquationData, v: &Values, linear: &[Param]) -> Option<(Values, f64)> {
    let cols = linear_columns(linear);
    let normal = data.normal_equations(v, &cols)?;
    let (p, sse) = try_solve(&normal).ok()?;
    let mut out = *v;
    for (k, param) in linear.iter().enumerate() {
        out[param.index()] = p[k];
    }
    Some((out, sse))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The least-squares solution V diag(1/s) U^T r and the fitted share sum (U^T r)^2 of the
    /// reduced decomposition equal those of the full SVD, for tall and for short matrices;
    /// the singular values agree; non-finite input is refused.
    #[test]
    fn the_tall_svd_gives_the_full_svds_solution() {
        for (n, k) in [(40, 3), (5, 3), (200, 6)] {
            let m = DMatrix::from_fn(n, k, |i, j| {
                ((i * 7 + j * 13) as f64 * 0.37).sin() + if i == j { 2.0 } else { 0.0 }
            });
            let r: Vec<f64> = (0..n).map(|i| (i as f64 * 0.91).cos()).collect();
            let full = svd(m.clone(), true, true, "test").unwrap();
            let tall = tall_svd(m.clone(), Some(&r), "test").unwrap();
            let solve = |s: &DVector<f64>, vt: &DMatrix<f64>, ur: &DVector<f64>| {
                vt.transpose() * DVector::from_fn(k, |i, _| ur[i] / s[i])
            };
            let ur_full = full
                .u
                .as_ref()
                .unwrap()
                .tr_mul(&DVector::from_column_slice(&r));
            let ur_tall = tall.ut_r.as_ref().unwrap();
            let x_full = solve(&full.singular_values, full.v_t.as_ref().unwrap(), &ur_full);
            let x_tall = solve(&tall.singular_values, &tall.v_t, ur_tall);
            assert!(
                (&x_full - &x_tall).norm() <= 1e-12 * x_full.norm(),
                "{n}x{k}"
            );
            assert!(
                (ur_full.norm_squared() - ur_tall.norm_squared()).abs()
                    <= 1e-12 * ur_full.norm_squared()
            );
            let sorted = |v: &DVector<f64>| {
                let mut s: Vec<f64> = v.iter().copied().collect();
                s.sort_by(f64::total_cmp);
                s
            };
            for (a, b) in sorted(&full.singular_values)
                .iter()
                .zip(sorted(&tall.singular_values))
            {
                assert!((a - b).abs() <= 1e-12 * a.abs(), "{n}x{k}: {a} {b}");
            }
            let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.23).sin()).collect();
            let uy_full = full
                .u
                .as_ref()
                .unwrap()
                .tr_mul(&DVector::from_column_slice(&y));
            let uy_tall = tall.ut(&y).unwrap();
            let x_full = solve(&full.singular_values, full.v_t.as_ref().unwrap(), &uy_full);
            let x_tall = solve(&tall.singular_values, &tall.v_t, &uy_tall);
            assert!(
                (&x_full - &x_tall).norm() <= 1e-12 * x_full.norm(),
                "{n}x{k}"
            );
            assert!(tall.ut(&y[1..]).is_none());
            assert!(tall_svd(m.clone(), None, "test").unwrap().ut_r.is_none());
            let mut bad = m;
            bad[(0, 0)] = f64::NAN;
            assert!(tall_svd(bad, Some(&r), "test").is_err());
        }
    }

    fn normal(gram: &[f64], xty: &[f64], yty: f64) -> Normal {
        let n = xty.len();
        Normal {
            gram: DMatrix::from_row_slice(n, n, gram),
            xty: DVector::from_column_slice(xty),
            yty,
        }
    }

    #[test]
    fn solves_a_well_posed_and_a_singular_system() {
        let (p, sse) = try_solve(&normal(&[2.0, 0.0, 0.0, 4.0], &[2.0, 4.0], 3.0)).unwrap();
        assert!((p[0] - 1.0).abs() < 1e-14 && (p[1] - 1.0).abs() < 1e-14);
        assert!(sse.abs() < 1e-12);
        // collinear columns: the SVD fallback's minimum-norm solution
        let (p, _) = try_solve(&normal(&[1.0, 1.0, 1.0, 1.0], &[2.0, 2.0], 4.0)).unwrap();
        assert!(
            (p[0] - 1.0).abs() < 1e-9 && (p[1] - 1.0).abs() < 1e-9,
            "{p}"
        );
    }

    #[test]
    fn non_finite_normal_equations_are_an_error_not_a_hang() {
        for bad in [f64::INFINITY, f64::NAN, 1e308 * 10.0] {
            let e = try_solve(&normal(&[1.0, bad, bad, 1.0], &[1.0, 1.0], 1.0)).unwrap_err();
            assert!(matches!(e, NumericError::NonFinite { .. }), "{e}");
            assert!(e.to_string().contains("least-squares solve"), "{e}");
            let (p, sse) = solve(&normal(&[1.0, 0.0, 0.0, 1.0], &[bad, 1.0], 1.0));
            assert!(p[0].is_nan() && sse == f64::INFINITY);
        }
        // an overflow inside the solve (finite input, infinite estimate)
        let e = try_solve(&normal(&[1e-300, 0.0, 0.0, 1.0], &[1e300, 1.0], 1.0));
        assert!(e.is_err(), "{e:?}");
    }

    #[test]
    fn checked_decompositions_refuse_non_finite_input() {
        let bad = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
        assert!(svd(bad.clone(), true, true, "t").is_err());
        assert!(pseudo_inverse(bad.clone(), 1e-12, "t").is_err());
        assert!(symmetric_eigen(bad, "t").is_err());
        let good = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        let e = symmetric_eigen(good.clone(), "t").unwrap();
        let mut ev: Vec<f64> = e.eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        assert!((ev[0] - 1.0).abs() < 1e-12 && (ev[1] - 3.0).abs() < 1e-12);
        let inv = pseudo_inverse(good.clone(), 1e-12, "t").unwrap();
        assert!(((inv * good) - DMatrix::identity(2, 2)).norm() < 1e-12);
    }
}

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

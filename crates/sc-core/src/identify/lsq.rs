//! Linear least squares on the regressor (the paper's Eq. 43, solved stably): the free linear
//! parameters at a fixed geometry, and the remaining sum of squares.

use nalgebra::DVector;

use super::data::{linear_columns, EquationData, Normal};
use super::{Param, Values};

/// Solve the normal equations by Cholesky, falling back to an SVD pseudo-inverse when the
/// columns are (nearly) collinear. Returns the estimate and the residual sum of squares.
pub fn solve(normal: &Normal) -> (DVector<f64>, f64) {
    let n = normal.xty.len();
    if n == 0 {
        return (DVector::zeros(0), normal.yty);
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
    let g = nalgebra::DMatrix::from_column_slice(n, n, g.as_slice());
    let b = normal.xty.component_mul(&scale);
    let z = match g.clone().cholesky() {
        Some(ch) => ch.solve(&b),
        None => g
            .svd(true, true)
            .solve(&b, 1e-12)
            .unwrap_or_else(|_| DVector::zeros(n)),
    };
    let p = z.component_mul(&scale);
    // SSE = y'y - 2 p'X'y + p'X'Xp, evaluated stably.
    let sse = normal.yty - 2.0 * p.dot(&normal.xty) + (&normal.gram * &p).dot(&p);
    (p, sse.max(0.0))
}

/// The free linear parameters solved exactly at the geometry (and fixed values) in `v`:
/// returns the completed values and the sum of squares, or None for an invalid geometry.
pub fn solve_linear(data: &EquationData, v: &Values, linear: &[Param]) -> Option<(Values, f64)> {
    let cols = linear_columns(linear);
    let normal = data.normal_equations(v, &cols)?;
    let (p, sse) = solve(&normal);
    let mut out = *v;
    for (k, param) in linear.iter().enumerate() {
        out[param.index()] = p[k];
    }
    Some((out, sse))
}

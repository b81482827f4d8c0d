//! Central differences.

/// Derivative of a uniformly sampled signal by central differences, in units of `x` per second
/// when `dt` is in seconds.
///
/// Interior samples: `(x[k+1] - x[k-1]) / (2 dt)`, second order (error `dt^2 x''' / 6`).
/// End samples: the one-sided second-order formulas `(-3 x[0] + 4 x[1] - x[2]) / (2 dt)` and
/// `(3 x[n-1] - 4 x[n-2] + x[n-3]) / (2 dt)`, as `numpy.gradient(x, dt, edge_order=2)`; so the
/// whole output is second order and exact on quadratics. With 2 samples both ends get the
/// first-order difference `(x[1] - x[0]) / dt`; 1 sample gives `[0.0]`, none an empty vector.
///
/// `dt` (s) must be positive and finite; this is not checked (the result would be infinite
/// or NaN, never a panic). [`idim`](super::idim) calls it with the checked sample step.
pub fn central_difference(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    match n {
        0 => Vec::new(),
        1 => vec![0.0],
        2 => {
            let d = (x[1] - x[0]) / dt;
            vec![d, d]
        }
        _ => {
            let h2 = 2.0 * dt;
            let mut d = Vec::with_capacity(n);
            d.push((-3.0 * x[0] + 4.0 * x[1] - x[2]) / h2);
            d.extend(x.windows(3).map(|w| (w[2] - w[0]) / h2));
            d.push((3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3]) / h2);
            d
        }
    }
}

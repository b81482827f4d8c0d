//! Tests of the IDIM-LS preprocessing: scipy reference, filter response, differences, the
//! whole chain on a synthetic record, the error messages.

mod butter;
mod diff;
mod errors;
mod filter;
mod idim;

/// Least squares `min |X p - y|` by Householder QR, `X` (full column rank) given by columns.
/// (nalgebra's SVD solve was off by 1.2e-5 relative for a sine and a cosine sampled at 10
/// points per period, two orthogonal columns of equal norm.)
fn lstsq(columns: &[&[f64]], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let x = nalgebra::DMatrix::from_fn(n, columns.len(), |i, j| columns[j][i]);
    let y = nalgebra::DVector::from_column_slice(y);
    let qr = x.qr();
    let p = qr
        .r()
        .solve_upper_triangular(&(qr.q().transpose() * y))
        .expect("full column rank");
    p.iter().copied().collect()
}

/// Amplitude and phase (rad) of the sinusoid of frequency `f_hz` in `x` sampled at `t`,
/// fitted by least squares as a sin(w t) + b cos(w t) = A sin(w t + phi).
fn sine_fit(t: &[f64], x: &[f64], f_hz: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * f_hz;
    let s: Vec<f64> = t.iter().map(|&t| (w * t).sin()).collect();
    let c: Vec<f64> = t.iter().map(|&t| (w * t).cos()).collect();
    let p = lstsq(&[&s, &c], x);
    (p[0].hypot(p[1]), p[1].atan2(p[0]))
}

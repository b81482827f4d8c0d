//! Cluster-robust ("sandwich") standard errors at a least-squares optimum, for residuals that
//! are correlated within blocks of samples and may not fit the model exactly.
//!
//! The Gauss-Newton covariance `sigma^2 (J^T J)^-1` of [`super::uncertainty`] assumes white
//! residuals of one variance that the model explains up to noise. Equation errors built from
//! smoothed derivatives are correlated over the smoothing window, and output errors over a
//! whole window; a misfit adds structure too. The sandwich
//!
//! `cov = G / (G - 1) B^-1 (sum_c g_c g_c^T) B^-1`,  `B = J^T J`,  `g_c = J_c^T r_c`
//!
//! over `G` clusters `c` of contiguous rows (White 1980; Liang & Zeger 1986, with the usual
//! small-sample factor) needs only that the clusters are independent of each other.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

/// Standard errors of the sandwich over `clusters` (row ranges of `jac` and `residuals`);
/// NaN where the input is not finite or fewer than two clusters are given.
pub fn clustered_stderr(
    jac: &DMatrix<f64>,
    residuals: &[f64],
    clusters: &[Range<usize>],
) -> Vec<f64> {
    let k = jac.ncols();
    let g = clusters.len();
    if g < 2 {
        return vec![f64::NAN; k];
    }
    let Some(inv) = ScaledInverse::new(jac, residuals) else {
        return vec![f64::NAN; k];
    };
    let mut meat = DMatrix::<f64>::zeros(k, k);
    for c in clusters {
        let rows = inv.scaled.rows(c.start, c.len());
        let score = rows.tr_mul(&DVector::from_column_slice(&residuals[c.clone()]));
        meat += &score * score.transpose();
    }
    let cov = &inv.bread_inverse * meat * &inv.bread_inverse * (g as f64 / (g - 1) as f64);
    (0..k)
        .map(|j| cov[(j, j)].max(0.0).sqrt() / inv.norms[j])
        .collect()
}

/// Gauss-Newton standard errors `sqrt(sigma^2 diag((J^T J)^-1))`, `sigma^2 = SSE / (n - k)`,
/// with the inverse from the SVD of the column-scaled Jacobian itself: the normal equations'
/// pseudo-inverse cuts directions at a relative 1e-14 of the largest eigenvalue of J^T J,
/// which is a condition number of only 1e7 in J (multiple shooting's parameters and window
/// states reach it), and a cut direction counts as known exactly. NaN on non-finite input.
pub fn gauss_newton_stderr(jac: &DMatrix<f64>, residuals: &[f64]) -> Vec<f64> {
    let (n, k) = (jac.nrows(), jac.ncols());
    let Some(inv) = ScaledInverse::new(jac, residuals) else {
        return vec![f64::NAN; k];
    };
    let sse: f64 = residuals.iter().map(|r| r * r).sum();
    let sigma2 = sse / n.saturating_sub(k).max(1) as f64;
    (0..k)
        .map(|j| (sigma2 * inv.bread_inverse[(j, j)]).max(0.0).sqrt() / inv.norms[j])
        .collect()
}

/// `(J_s^T J_s)^-1` of the column-scaled Jacobian `J_s` from its SVD (`V S^-2 V^T`, singular
/// values below 1e-12 of the largest dropped), with the scaling.
struct ScaledInverse {
    scaled: DMatrix<f64>,
    norms: Vec<f64>,
    bread_inverse: DMatrix<f64>,
}

impl ScaledInverse {
    fn new(jac: &DMatrix<f64>, residuals: &[f64]) -> Option<ScaledInverse> {
        let k = jac.ncols();
        let finite = jac.iter().chain(residuals).all(|v| v.is_finite());
        if !finite || k == 0 {
            return None;
        }
        let norms: Vec<f64> = (0..k)
            .map(|j| {
                let n = jac.column(j).norm();
                if n > 0.0 {
                    n
                } else {
                    1.0
                }
            })
            .collect();
        let scaled = DMatrix::from_fn(jac.nrows(), k, |i, j| jac[(i, j)] / norms[j]);
        let svd = super::lsq::tall_svd(scaled.clone(), None, "the standard errors").ok()?;
        let vt = &svd.v_t;
        let s = &svd.singular_values;
        let smax = s.iter().fold(0.0f64, |a, v| a.max(*v));
        let mut bread_inverse = DMatrix::<f64>::zeros(k, k);
        for (i, si) in s.iter().enumerate() {
            if *si > 1e-12 * smax {
                let v = vt.row(i);
                bread_inverse += v.transpose() * v / (si * si);
            }
        }
        Some(ScaledInverse {
            scaled,
            norms,
            bread_inverse,
        })
    }
}

/// The variance inflation of least-squares estimates whose residuals follow an AR(1) process
/// of lag-one correlation rho: `sqrt((1 + rho) / (1 - rho))` on the standard errors, the
/// factor for regressors that are smooth in time (as a simulation's sensitivities are), so
/// that `n` correlated residuals count as `n (1 - rho) / (1 + rho)` independent ones.
///
/// `windows` gives each window's rows and its stride (residuals per sample, interleaved by
/// channel: theta, then omega, x_b, v_b where measured). rho is pooled over the windows per
/// channel, `sum r_i r_(i+1) / sum r_i^2`, and the largest over the channels is used,
/// clamped to [0, 0.99]: white residuals (a model that fits to the noise) give 1, a
/// systematic misfit (a reading of the current the data do not follow, a missing effect)
/// gives a large factor, where the white-noise figures would claim far too much.
/// Returns (factor, rho).
pub fn ar1_inflation(residuals: &[f64], windows: &[(Range<usize>, usize)]) -> (f64, f64) {
    let stride_max = windows.iter().map(|w| w.1).max().unwrap_or(0);
    let mut num = vec![0.0; stride_max];
    let mut den = vec![0.0; stride_max];
    for (rows, stride) in windows {
        let r = &residuals[rows.clone()];
        for c in 0..*stride {
            let seq: Vec<f64> = r.iter().skip(c).step_by(*stride).copied().collect();
            num[c] += seq.windows(2).map(|w| w[0] * w[1]).sum::<f64>();
            den[c] += seq.iter().map(|v| v * v).sum::<f64>();
        }
    }
    let rho = num
        .iter()
        .zip(&den)
        .filter(|(_, d)| **d > 0.0)
        .map(|(n, d)| n / d)
        .filter(|r| r.is_finite())
        .fold(0.0f64, f64::max)
        .clamp(0.0, 0.99);
    (((1.0 + rho) / (1.0 - rho)).sqrt(), rho)
}

/// `n` rows cut into `g` contiguous clusters of (nearly) equal size.
pub fn blocks(n: usize, g: usize) -> Vec<Range<usize>> {
    let g = g.clamp(1, n.max(1));
    (0..g).map(|c| c * n / g..(c + 1) * n / g).collect()
}

/// How many blocks the equation error of `n` samples is cut into for [`clustered_stderr`]:
/// blocks of at least 20 samples (longer than any derivative window sc chooses at 1 ms), at
/// least 5 and at most 20 of them.
pub fn equation_blocks(n: usize) -> usize {
    (n / 20).clamp(5, 20)
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// A straight-line fit y = a + b x under noise that is constant within blocks of 50
    /// samples (strongly correlated): the Gauss-Newton standard error of the mean is far too
    /// small, the sandwich's matches the spread of the estimate over many repetitions.
    #[test]
    fn the_sandwich_sees_block_correlated_noise() {
        let n = 1000;
        let x: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let jac = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { x[i] });
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut est, mut se_gn, mut se_cl) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..300 {
            let mut y = vec![0.0; n];
            for b in 0..n / 50 {
                let shift: f64 = rng.random_range(-1.0..1.0);
                for v in &mut y[b * 50..(b + 1) * 50] {
                    *v = shift + 0.1 * rng.random_range(-1.0..1.0);
                }
            }
            // Least squares of y on (1, x).
            let a = jac.tr_mul(&jac);
            let p = a
                .cholesky()
                .unwrap()
                .solve(&jac.tr_mul(&DVector::from_column_slice(&y)));
            let r: Vec<f64> = (0..n).map(|i| y[i] - p[0] - p[1] * x[i]).collect();
            let sse: f64 = r.iter().map(|v| v * v).sum();
            let inv = jac.tr_mul(&jac).try_inverse().unwrap();
            se_gn.push((sse / (n - 2) as f64 * inv[(0, 0)]).sqrt());
            se_cl.push(clustered_stderr(&jac, &r, &blocks(n, 20))[0]);
            est.push(p[0]);
        }
        let m = est.len() as f64;
        let mean = est.iter().sum::<f64>() / m;
        let spread = (est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
        let rms = |v: &[f64]| (v.iter().map(|s| s * s).sum::<f64>() / v.len() as f64).sqrt();
        let (gn, cl) = (rms(&se_gn), rms(&se_cl));
        assert!(gn < 0.3 * spread, "Gauss-Newton {gn} vs spread {spread}");
        assert!(
            (cl / spread - 1.0).abs() < 0.25,
            "sandwich {cl} vs spread {spread}"
        );
    }

    /// The AR(1) factor: about 1 on white residuals; on an AR(1) series of rho = 0.9 it is
    /// near sqrt(19), and it matches the spread of a mean estimated from such series.
    #[test]
    fn ar1_inflation_matches_correlated_noise() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 4000;
        let white: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (f, rho) = ar1_inflation(&white, &[(0..n, 1)]);
        assert!(rho < 0.05 && f < 1.06, "white: {f} {rho}");
        // Two interleaved channels: a white one and an AR(1) one; the larger counts.
        let mut ar = vec![0.0; 2 * n];
        let mut e = 0.0;
        for i in 0..n {
            e = 0.9 * e + rng.random_range(-1.0..1.0);
            ar[2 * i] = white[i];
            ar[2 * i + 1] = e;
        }
        let (f, rho) = ar1_inflation(&ar, &[(0..n, 2), (n..2 * n, 2)]);
        assert!((rho - 0.9).abs() < 0.03, "{rho}");
        assert!((f / 19f64.sqrt() - 1.0).abs() < 0.15, "{f}");
        // The spread of the mean of AR(1) series against the white-noise formula times f.
        let (mut means, mut naive) = (Vec::new(), Vec::new());
        for _ in 0..300 {
            let mut e = 0.0;
            let x: Vec<f64> = (0..1000)
                .map(|_| {
                    e = 0.9 * e + rng.random_range(-1.0..1.0);
                    e
                })
                .collect();
            let m = x.iter().sum::<f64>() / 1000.0;
            let r: Vec<f64> = x.iter().map(|v| v - m).collect();
            let s2 = r.iter().map(|v| v * v).sum::<f64>() / 999.0;
            naive.push((s2 / 1000.0).sqrt() * ar1_inflation(&r, &[(0..1000, 1)]).0);
            means.push(m);
        }
        let spread = (means.iter().map(|m| m * m).sum::<f64>() / 300.0).sqrt();
        let se = (naive.iter().map(|s| s * s).sum::<f64>() / 300.0).sqrt();
        assert!((se / spread - 1.0).abs() < 0.25, "{se} vs {spread}");
    }

    /// Under white noise the sandwich agrees with the Gauss-Newton standard error.
    #[test]
    fn under_white_noise_it_matches_gauss_newton() {
        let n = 2000;
        let jac = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { (i as f64).sin() });
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let r: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let sse: f64 = r.iter().map(|v| v * v).sum();
        let inv = jac.tr_mul(&jac).try_inverse().unwrap();
        let cl = clustered_stderr(&jac, &r, &blocks(n, 20));
        let svd = gauss_newton_stderr(&jac, &r);
        for j in 0..2 {
            let gn = (sse / (n - 2) as f64 * inv[(j, j)]).sqrt();
            assert!((cl[j] / gn - 1.0).abs() < 0.5, "{j}: {} vs {gn}", cl[j]);
            assert!((svd[j] / gn - 1.0).abs() < 1e-9, "{j}: {} vs {gn}", svd[j]);
        }
        assert!(clustered_stderr(&jac, &r, &blocks(n, 1))[0].is_nan());
    }
}

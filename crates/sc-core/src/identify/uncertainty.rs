//! Uncertainty at a least-squares optimum: standard errors and correlations from the
//! Gauss-Newton covariance `sigma^2 (J^T J)^-1` with `sigma^2 = SSE / (n - k)`, the condition
//! number of the relatively scaled problem, and a plain warning naming the parameter
//! combination the data cannot pin down.

use nalgebra::{DMatrix, DVector};

use super::lsq;
use serde::Serialize;

/// Standard errors, correlations and conditioning of an estimate.
#[derive(Debug, Clone, Serialize)]
pub struct Uncertainty {
    /// Standard error of each parameter, in its unit.
    pub stderr: Vec<f64>,
    /// Correlation matrix (row-major, k x k).
    pub correlation: Vec<Vec<f64>>,
    /// Condition number of J^T J with every column scaled by its parameter's value (relative
    /// sensitivities; scale-free).
    pub condition: f64,
    /// Residual standard deviation sigma, in the residual's unit.
    pub sigma: f64,
    /// The weakest direction (unit vector over the parameters, relative scaling).
    pub weakest: Vec<f64>,
}

/// Uncertainty from the Jacobian `jac` (n x k) and residuals at the optimum. `scale` is each
/// parameter's typical size (its value, or a fraction of its domain where the value is near
/// zero), used for the condition number and the weak direction.
pub fn at_optimum(jac: &DMatrix<f64>, residuals: &[f64], scale: &[f64]) -> Uncertainty {
    let (n, k) = (jac.nrows(), jac.ncols());
    let sse: f64 = residuals.iter().map(|r| r * r).sum();
    let dof = (n.saturating_sub(k)).max(1) as f64;
    let sigma2 = sse / dof;
    // Relative scaling: d r / d(p / scale).
    let s = DVector::from_iterator(k, scale.iter().map(|v| if *v > 0.0 { *v } else { 1.0 }));
    let js = DMatrix::from_fn(n, k, |i, j| jac[(i, j)] * s[j]);
    let a = js.transpose() * &js;
    let unknown = || Uncertainty {
        stderr: vec![f64::NAN; k],
        correlation: vec![vec![f64::NAN; k]; k],
        condition: f64::INFINITY,
        sigma: (sse / dof).sqrt(),
        weakest: vec![f64::NAN; k],
    };
    // nalgebra's eigen and SVD iterations do not end on non-finite input: checked and capped.
    let what = "the standard errors";
    let Ok(eig) = lsq::symmetric_eigen(a.clone(), what) else {
        return unknown();
    };
    let (mut lo, mut hi, mut imin) = (f64::INFINITY, 0.0f64, 0);
    for (i, &e) in eig.eigenvalues.iter().enumerate() {
        if e < lo {
            lo = e;
            imin = i;
        }
        hi = hi.max(e);
    }
    let condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    let weakest: Vec<f64> = eig.eigenvectors.column(imin).iter().copied().collect();
    // Covariance of the scaled parameters via a pseudo-inverse, then unscale.
    let Ok(inv) = lsq::pseudo_inverse(a, 1e-14 * hi.max(f64::MIN_POSITIVE), what) else {
        return unknown();
    };
    let cov = DMatrix::from_fn(k, k, |i, j| sigma2 * inv[(i, j)] * s[i] * s[j]);
    let stderr: Vec<f64> = (0..k).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let correlation = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    let d = stderr[i] * stderr[j];
                    if d > 0.0 {
                        cov[(i, j)] / d
                    } else if i == j {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    Uncertainty {
        stderr,
        correlation,
        condition,
        sigma: sigma2.sqrt(),
        weakest,
    }
}

impl Uncertainty {
    /// A plain-words warning when the data cannot separate some parameters (condition number
    /// above `limit`), naming the combination: which rise together while others fall.
    pub fn warning(&self, names: &[&str], limit: f64) -> Option<String> {
        if self.condition <= limit {
            return None;
        }
        let mut up = Vec::new();
        let mut down = Vec::new();
        for (v, name) in self.weakest.iter().zip(names) {
            if v.abs() >= 0.2 {
                if *v > 0.0 {
                    up.push(*name);
                } else {
                    down.push(*name);
                }
            }
        }
        let combo = match (up.is_empty(), down.is_empty()) {
            (false, false) => format!(
                "raising {} while lowering {}",
                up.join(", "),
                down.join(", ")
            ),
            _ => format!("changing {} together", [up, down].concat().join(", ")),
        };
        Some(format!(
            "ill-conditioned: condition number {:.2e}; these data barely distinguish the \
             parameters along one direction ({combo}, in relative terms, costs almost nothing in \
             fit). Treat them as equivalent parameters, or add data that separates them \
             (a slider measurement x_b/v_b pins the geometry; a reversing input separates \
             friction from torque offsets).",
            self.condition
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straight-line fit y = a + b t with known noise: the textbook standard errors.
    #[test]
    fn textbook_line_fit() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 / 49.0).collect();
        let noise: Vec<f64> = (0..50)
            .map(|i| if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let jac = DMatrix::from_fn(50, 2, |i, j| if j == 0 { 1.0 } else { t[i] });
        let u = at_optimum(&jac, &noise, &[1.0, 2.0]);
        let sigma2 = 50.0 * 0.01 / 48.0;
        let tm = t.iter().sum::<f64>() / 50.0;
        let sxx: f64 = t.iter().map(|v| (v - tm).powi(2)).sum();
        let se_b = (sigma2 / sxx).sqrt();
        let se_a = (sigma2 * (1.0 / 50.0 + tm * tm / sxx)).sqrt();
        assert!((u.stderr[1] - se_b).abs() < 1e-12 * se_b);
        assert!((u.stderr[0] - se_a).abs() < 1e-12 * se_a);
        let corr = -tm / (sxx / 50.0 + tm * tm).sqrt();
        assert!((u.correlation[0][1] - corr).abs() < 1e-12);
    }

    #[test]
    fn a_non_finite_jacobian_gives_unknown_errors_at_once() {
        let jac = DMatrix::from_fn(20, 2, |i, j| if i == 3 && j == 1 { 1e200 } else { 1.0 });
        let u = at_optimum(&jac, &[0.1; 20], &[1e200, 1.0]);
        assert!(u.stderr.iter().all(|s| s.is_nan()), "{:?}", u.stderr);
        assert_eq!(u.condition, f64::INFINITY);
        let jac = DMatrix::from_fn(20, 2, |i, _| if i == 3 { f64::NAN } else { 1.0 });
        let u = at_optimum(&jac, &[0.1; 20], &[1.0, 1.0]);
        assert!(u.weakest.iter().all(|s| s.is_nan()));
    }

    #[test]
    fn warns_about_a_near_collinear_pair() {
        // Two nearly identical columns: the weak direction raises one while lowering the other.
        let jac = DMatrix::from_fn(100, 2, |i, j| {
            let t = i as f64 / 99.0;
            if j == 0 {
                t
            } else {
                t + 1e-5 * (t * 7.0).sin()
            }
        });
        let u = at_optimum(&jac, &vec![0.01; 100], &[1.0, 1.0]);
        let w = u.warning(&["a", "b"], 1e3).unwrap();
        assert!(
            w.contains("raising") && w.contains('a') && w.contains('b'),
            "{w}"
        );
    }
}

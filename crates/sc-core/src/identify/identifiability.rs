//! The identifiability verdict of a fit: which estimates the data determine, and, where some
//! are not, the combination the data leave free.
//!
//! An estimate is **identified** when its standard error is finite and below
//! [`INFORMATIVE`] (50 %) of its size; otherwise it is **not identifiable from these data**,
//! whatever its value: a mass 900 times its truth with a standard error of 1000 times it is
//! no estimate, however well "covered". Where some are not identified, the relative
//! covariance (each parameter scaled by its size: |estimate|, but at least 1 % of its
//! domain so that an estimate at 0 does not blow up; `corr_ij · s_i · s_j`, with `s` the
//! relative standard errors) shows why: its largest eigenvector is the combination of
//! relative changes the data leave free, the square root of its eigenvalue that
//! combination's relative standard error, and the square root of the next eigenvalue the
//! worst relative standard error of every combination across it. When that is small, the data
//! fix everything but one combination, and the report says which (the paper's "equivalent
//! parameters" of Table 2).

use std::collections::BTreeMap;

use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

/// An estimate is identified when its standard error is below this fraction of |estimate|.
pub const INFORMATIVE: f64 = 0.5;

/// The verdict on each estimate and, where some are not identified, the free combination.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identifiability {
    /// By name: `identified` or `not_identifiable`.
    pub verdict: BTreeMap<String, &'static str>,
    /// When some estimate is not identified and the covariance is finite: the combination of
    /// relative changes the data leave free (a unit vector by name, largest entry positive).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub free_direction: Option<BTreeMap<String, f64>>,
    /// Relative standard error along `free_direction` (1 = 100 %).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub free_direction_rel_stderr: Option<f64>,
    /// The largest relative standard error of any combination across `free_direction`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub across_rel_stderr: Option<f64>,
}

impl Identifiability {
    /// The verdict for estimates `estimate` with standard errors `stderr` and correlation
    /// matrix `correlation` (k x k), by `names`; `scale` is each parameter's size for the
    /// relative covariance (module documentation).
    pub fn assess(
        names: &[&str],
        estimate: &[f64],
        stderr: &[f64],
        correlation: &[Vec<f64>],
        scale: &[f64],
    ) -> Identifiability {
        let k = names.len();
        let identified =
            |j: usize| stderr[j].is_finite() && stderr[j] < INFORMATIVE * estimate[j].abs();
        let verdict: BTreeMap<String, &'static str> = (0..k)
            .map(|j| {
                let v = if identified(j) {
                    "identified"
                } else {
                    "not_identifiable"
                };
                (names[j].to_string(), v)
            })
            .collect();
        let mut out = Identifiability {
            verdict,
            free_direction: None,
            free_direction_rel_stderr: None,
            across_rel_stderr: None,
        };
        if (0..k).all(identified) {
            return out;
        }
        let rel: Vec<f64> = (0..k)
            .map(|j| {
                if scale[j] > 0.0 {
                    stderr[j] / scale[j]
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let cov = DMatrix::from_fn(k, k, |i, j| {
            let c = if i == j { 1.0 } else { correlation[i][j] };
            c * rel[i] * rel[j]
        });
        if !cov.iter().all(|v| v.is_finite()) {
            return out;
        }
        let eig = SymmetricEigen::new(cov);
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let top = order[0];
        let v = eig.eigenvectors.column(top);
        let sign = if v
            .iter()
            .fold(0.0f64, |m, x| if x.abs() > m.abs() { *x } else { m })
            < 0.0
        {
            -1.0
        } else {
            1.0
        };
        out.free_direction = Some(
            names
                .iter()
                .zip(v.iter())
                .map(|(n, x)| (n.to_string(), sign * x))
                .collect(),
        );
        out.free_direction_rel_stderr = Some(eig.eigenvalues[top].max(0.0).sqrt());
        out.across_rel_stderr = order.get(1).map(|&j| eig.eigenvalues[j].max(0.0).sqrt());
        out
    }

    /// The names not identified, in name order.
    pub fn not_identified(&self) -> Vec<&str> {
        self.verdict
            .iter()
            .filter(|(_, v)| **v == "not_identifiable")
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// The warning for the user when some estimate is not identified.
    pub fn warning(&self) -> Option<String> {
        let names = self.not_identified();
        if names.is_empty() {
            return None;
        }
        let mut w = format!(
            "not identifiable from these data: {} (standard error at least {:.0} % of the \
             estimate; the value is no estimate)",
            names.join(", "),
            100.0 * INFORMATIVE
        );
        if let (Some(dir), Some(s), Some(across)) = (
            &self.free_direction,
            self.free_direction_rel_stderr,
            self.across_rel_stderr,
        ) {
            let mut terms: Vec<(&String, &f64)> =
                dir.iter().filter(|(_, x)| x.abs() >= 0.2).collect();
            terms.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            let combo: Vec<String> = terms
                .iter()
                .map(|(n, x)| format!("{n} {:+.2}", x))
                .collect();
            w.push_str(&format!(
                ". The data leave one combination of relative changes free ({}: relative \
                 standard error {:.0} %)",
                combo.join(", "),
                100.0 * s
            ));
            if across < INFORMATIVE {
                w.push_str(&format!(
                    " and fix every combination across it to {:.1} %: treat these as \
                     equivalent parameters, fix one with --free, or add data that separates \
                     them",
                    100.0 * across
                ));
            } else {
                w.push_str(&format!(
                    "; combinations across it are not fixed either (up to {:.0} %)",
                    100.0 * across
                ));
            }
        }
        Some(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn well_determined_estimates_are_identified_and_no_direction_is_given() {
        let id = Identifiability::assess(
            &["m1", "m2"],
            &[0.2, 0.3],
            &[0.01, 0.02],
            &[vec![1.0, 0.3], vec![0.3, 1.0]],
            &[0.2, 0.3],
        );
        assert!(id.verdict.values().all(|v| *v == "identified"));
        assert!(id.free_direction.is_none() && id.warning().is_none());
    }

    /// Two parameters the data fix only as a sum (correlation -1 in relative terms, each 100 %
    /// uncertain) and a third well determined: the free direction is the difference of the
    /// first two, with relative stderr sqrt(2), and everything across it is fixed to the
    /// third's 1 %.
    #[test]
    fn a_sum_fixed_by_the_data_gives_its_difference_as_the_free_direction() {
        let corr = vec![
            vec![1.0, -1.0, 0.0],
            vec![-1.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0],
        ];
        let id = Identifiability::assess(
            &["m1", "m3", "r"],
            &[1.0, 2.0, 0.03],
            &[1.0, 2.0, 3e-4],
            &corr,
            &[1.0, 2.0, 0.03],
        );
        assert_eq!(id.verdict["m1"], "not_identifiable");
        assert_eq!(id.verdict["m3"], "not_identifiable");
        assert_eq!(id.verdict["r"], "identified");
        let d = id.free_direction.as_ref().unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((d["m1"].abs() - h).abs() < 1e-12 && (d["m3"].abs() - h).abs() < 1e-12);
        assert!(d["m1"] * d["m3"] < 0.0 && d["r"].abs() < 1e-12);
        assert!((id.free_direction_rel_stderr.unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert!((id.across_rel_stderr.unwrap() - 0.01).abs() < 1e-12);
        let w = id.warning().unwrap();
        assert!(
            w.contains("m1, m3") && w.contains("equivalent parameters"),
            "{w}"
        );
    }

    #[test]
    fn an_estimate_at_zero_or_with_an_infinite_stderr_is_not_identified() {
        let id = Identifiability::assess(
            &["c_d", "m1"],
            &[0.0, 0.2],
            &[1e-5, f64::INFINITY],
            &[vec![1.0, 0.0], vec![0.0, 1.0]],
            &[1e-5, 0.2],
        );
        assert_eq!(id.not_identified(), vec!["c_d", "m1"]);
        // The covariance is not finite: no direction, but the verdict and the warning stand.
        assert!(id.free_direction.is_none());
        assert!(id.warning().unwrap().contains("c_d, m1"));
    }
}

//! Forward selection of effects on the penalised held-out criterion, and the confounding test.
//!
//! Each candidate extends the current model by its columns (and T_c for the lag); the extended
//! model is fitted by least squares on the estimation data with the geometry held, and scored
//! on the held-out data by
//!
//! ```text
//! delta BIC = n_eff ln(SSE_h,new / SSE_h,old) + delta_k ln(n_eff)
//! ```
//!
//! with SSE_h the held-out equation-error sum of squares of the parameters fitted on the
//! estimation data, and n_eff = n / tau the effective sample size of the measurement noise
//! in that residual (tau the integrated autocorrelation time of the residual that the model
//! leaves on its own replica: the equation error of differentiated, smoothed signals is not
//! white, and counting every sample would make any term "pay"; the residual of the data
//! itself would count structure, which is what is being tested, as correlation).
//! A candidate pays when delta BIC < [`THRESHOLD`] (-10: "very strong" evidence on the
//! Kass-Raftery scale) and its simulated held-out omega is no worse.

use nalgebra::DMatrix;

use super::candidates::{apply, Candidate, EffectEstimate};
use super::design::{Design, LinearFit, Subset};
use super::stats::autocorrelation_time;
use crate::identify::Param;
use crate::params::Params;

/// A candidate pays when its held-out delta BIC is below this.
pub const THRESHOLD: f64 = -10.0;

/// Two candidates are confounded when each pays, their delta BICs are within this margin, and
/// neither pays on top of the other.
pub const CONFOUND_MARGIN: f64 = 10.0;

/// Search range of the current lag's T_c, s. The lower end is half the 1 ms step at which
/// held-out and output-error simulations run (`report::resim_method`): fixed-step RK4 on the
/// lag equation is stable only for T_c >= h / 2.785, and a lag shorter than half a
/// millisecond is below what the samples resolve anyway.
pub const LAG_RANGE: (f64, f64) = (5e-4, 0.1);

/// A model: the base columns plus the selected candidates, with its fitted state.
#[derive(Debug, Clone)]
pub struct Model {
    /// Selected candidates, in order.
    pub selected: Vec<Candidate>,
    /// The subset of design columns and the lag.
    pub subset: Subset,
    /// Least squares on the estimation data.
    pub fit: LinearFit,
    /// Held-out residuals.
    pub holdout_residuals: Vec<f64>,
    /// Held-out SSE.
    pub holdout_sse: f64,
    /// The parameters (template with the coefficients written in).
    pub params: Params,
    /// Each selected candidate's estimate.
    pub estimates: Vec<EffectEstimate>,
    /// Standard error of T_c, s (when lagged).
    pub t_c_stderr: f64,
}

/// What the fit needs: the template, the designs, the base columns' parameters.
pub struct Problem<'a> {
    /// Template (baseline geometry, motor, known effects).
    pub template: &'a Params,
    /// Rows on the estimation data.
    pub est: &'a Design,
    /// Rows on the held-out data.
    pub held: &'a Design,
    /// The linear baseline parameters (masses, c_d when free), by design column index.
    pub base: Vec<(Param, usize)>,
    /// A known current lag of the template.
    pub known_lag: Option<f64>,
}

impl Problem<'_> {
    fn subset(&self, selected: &[Candidate], t_c: Option<f64>) -> Subset {
        let mut cols: Vec<usize> = self.base.iter().map(|(_, j)| *j).collect();
        for c in selected {
            for col in &c.columns {
                let j = self.est.index(*col).expect("design has every column");
                if !cols.contains(&j) {
                    cols.push(j);
                }
            }
        }
        Subset {
            cols,
            t_c: t_c.or(self.known_lag),
            zero: Vec::new(),
        }
    }

    /// Least squares on `subset` with the masses kept non-negative: a mass that comes out
    /// negative is held at zero and the rest refitted (an active set, as in NNLS; the masses
    /// are the only bounded linear parameters).
    fn fit_subset(&self, mut subset: Subset) -> Option<(Subset, LinearFit)> {
        loop {
            let fit = self.est.fit(&subset)?;
            let negative = self.base.iter().find_map(|(p, j)| {
                let k = subset.cols.iter().position(|c| c == j)?;
                (matches!(p, Param::M1 | Param::M2 | Param::M3) && fit.coef[k] < 0.0).then_some(*j)
            });
            match negative {
                Some(j) => {
                    subset.cols.retain(|c| *c != j);
                    subset.zero.push(j);
                }
                None => return Some((subset, fit)),
            }
        }
    }

    /// Fit `selected` (the lag's T_c searched when one of them is current_lag). An error
    /// says why the fit is unphysical.
    pub fn fit(&self, selected: &[Candidate]) -> Result<Model, String> {
        let lagged = selected.iter().any(|c| c.lag);
        let (t_c, t_c_stderr) = if lagged {
            self.search_lag(selected)
        } else {
            (None, 0.0)
        };
        let (subset, fit) = self
            .fit_subset(self.subset(selected, t_c))
            .ok_or("no samples")?;
        let holdout_residuals = self.held.residuals(&subset, &fit.coef);
        let holdout_sse = holdout_residuals.iter().map(|v| v * v).sum();
        let (params, estimates) = self.params_of(selected, &subset, &fit, t_c, t_c_stderr)?;
        Ok(Model {
            selected: selected.to_vec(),
            subset,
            fit,
            holdout_residuals,
            holdout_sse,
            params,
            estimates,
            t_c_stderr,
        })
    }

    /// Covariance of the coefficients: sigma^2 (X^T X)^-1 inflated by the residual's
    /// autocorrelation time.
    fn covariance(&self, fit: &LinearFit) -> DMatrix<f64> {
        let n = fit.residuals.len() as f64;
        let k = fit.coef.len() as f64;
        let sigma2 = fit.sse / (n - k).max(1.0);
        let tau = autocorrelation_time(&fit.residuals);
        &fit.xtx_inv * (sigma2 * tau)
    }

    fn params_of(
        &self,
        selected: &[Candidate],
        subset: &Subset,
        fit: &LinearFit,
        t_c: Option<f64>,
        t_c_stderr: f64,
    ) -> Result<(Params, Vec<EffectEstimate>), String> {
        let mut p = self.template.clone();
        let cov = self.covariance(fit);
        let mut v = crate::identify::values_of(&p);
        for (param, j) in &self.base {
            v[param.index()] = match subset.cols.iter().position(|c| c == j) {
                Some(k) => fit.coef[k],
                None => 0.0, // held at its bound
            };
        }
        let keep_damping = p.effects.crank_viscous_damping.is_some();
        p = crate::identify::with_values(&p, &v, keep_damping);
        let mut estimates = Vec::new();
        for c in selected {
            let idx: Vec<usize> = c
                .columns
                .iter()
                .map(|col| {
                    let j = self.est.index(*col).expect("design has every column");
                    subset.cols.iter().position(|k| *k == j).expect("in subset")
                })
                .collect();
            let coef: Vec<f64> = idx.iter().map(|i| fit.coef[*i]).collect();
            let sub = DMatrix::from_fn(idx.len(), idx.len(), |a, b| cov[(idx[a], idx[b])]);
            let lag = if c.lag {
                t_c.map(|t| (t, t_c_stderr))
            } else {
                None
            };
            estimates.push(apply(c, &coef, &sub, lag, &mut p.effects)?);
        }
        p.validate().map_err(|e| e.to_string())?;
        Ok((p, estimates))
    }

    /// The T_c minimising the estimation SSE: a log-spaced grid over [`LAG_RANGE`], then a
    /// golden-section search in log T_c around the best cell. The standard error comes from
    /// the curvature of the SSE (Gauss-Newton: var = 2 sigma^2 tau / SSE'').
    fn search_lag(&self, selected: &[Candidate]) -> (Option<f64>, f64) {
        let sse = |t_c: f64| {
            let s = self.subset(selected, Some(t_c));
            self.fit_subset(s).map_or(f64::INFINITY, |(_, f)| f.sse)
        };
        let (lo, hi) = (LAG_RANGE.0.ln(), LAG_RANGE.1.ln());
        let n = 25;
        let grid: Vec<f64> = (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect();
        let vals: Vec<f64> = grid.iter().map(|g| sse(g.exp())).collect();
        let best = (0..n)
            .min_by(|a, b| vals[*a].total_cmp(&vals[*b]).then(a.cmp(b)))
            .unwrap_or(0);
        let (mut a, mut b) = (grid[best.saturating_sub(1)], grid[(best + 1).min(n - 1)]);
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
        let (mut fc, mut fd) = (sse(c.exp()), sse(d.exp()));
        for _ in 0..40 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - phi * (b - a);
                fc = sse(c.exp());
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + phi * (b - a);
                fd = sse(d.exp());
            }
        }
        let x = 0.5 * (a + b);
        let t_c = x.exp();
        // Curvature in T_c by central differences (relative step 1e-3).
        let h = 1e-3 * t_c;
        let (f0, fm, fp) = (sse(t_c), sse(t_c - h), sse(t_c + h));
        let curv = (fp - 2.0 * f0 + fm) / (h * h);
        let stderr = match self.fit_subset(self.subset(selected, Some(t_c))) {
            Some((_, fit)) if curv > 0.0 => {
                let n = fit.residuals.len() as f64;
                let sigma2 = fit.sse / (n - fit.coef.len() as f64 - 1.0).max(1.0);
                (2.0 * sigma2 * autocorrelation_time(&fit.residuals) / curv).sqrt()
            }
            _ => f64::INFINITY,
        };
        (Some(t_c), stderr)
    }
}

/// The held-out score of a model against another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// Held-out delta BIC (module documentation).
    pub delta_bic: f64,
    /// Effective held-out samples of the new model's residual.
    pub n_eff: f64,
}

/// Held-out delta BIC of `new` against `old` on `n_eff` effective samples (from the noise's
/// autocorrelation time, [`super::forward::Context`]).
pub fn gain(old: &Model, new: &Model, n_eff: f64) -> Gain {
    let dof = |m: &Model| m.selected.iter().map(Candidate::dof).sum::<usize>() as f64;
    let dk = dof(new) - dof(old);
    Gain {
        delta_bic: super::stats::delta_bic(old.holdout_sse, new.holdout_sse, dk, n_eff),
        n_eff,
    }
}

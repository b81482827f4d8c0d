//! The equation error of Eq. 36-37 on measured samples, laid out for repeated evaluation:
//! the samples (theta, sin, cos, theta_dot, theta_ddot, iq) are fixed and stored as columns
//! (structure of arrays), the parameters vary.

use nalgebra::{DMatrix, DVector};

use super::{with_values, FreeSet, IdentifyError, Param, Values};
use crate::dynamics::{MassTerms, Model, SliderFrictionReading};
use crate::params::Params;
use crate::regressor::{Column, Regressor};
use crate::trace::Trace;

/// Samples of one or more traces (several experiments fitted together) and the template
/// parameters (known motor, load, fixed values).
#[derive(Debug, Clone)]
pub struct EquationData {
    template: Params,
    theta: Vec<f64>,
    sin: Vec<f64>,
    cos: Vec<f64>,
    omega: Vec<f64>,
    alpha: Vec<f64>,
    iq: Vec<f64>,
    /// Fast-path columns (see [`EquationData::sse`]): y0 = Kt iq - Bm w - Jm a, w^2, sgn(w).
    y0: Vec<f64>,
    omega2: Vec<f64>,
    sgn: Vec<f64>,
    /// True when the template's only effect is crank_viscous_damping (the fast path applies).
    plain: bool,
}

/// Normal equations of the linear columns at one geometry: `G = X^T X`, `b = X^T y`, `yy = y^T y`.
#[derive(Debug, Clone)]
pub struct Normal {
    /// X^T X.
    pub gram: DMatrix<f64>,
    /// X^T y.
    pub xty: DVector<f64>,
    /// y^T y.
    pub yty: f64,
}

impl EquationData {
    /// Collect the samples of `traces` (each needs omega and alpha; `names` for messages).
    pub fn new(traces: &[(&str, &Trace)], template: &Params) -> Result<Self, IdentifyError> {
        template.validate()?;
        let mut d = EquationData {
            template: template.clone(),
            theta: Vec::new(),
            sin: Vec::new(),
            cos: Vec::new(),
            omega: Vec::new(),
            alpha: Vec::new(),
            iq: Vec::new(),
            y0: Vec::new(),
            omega2: Vec::new(),
            sgn: Vec::new(),
            plain: template
                .effects
                .identifiers()
                .iter()
                .all(|id| *id == "crank_viscous_damping"),
        };
        for (name, tr) in traces {
            let missing = |channel| IdentifyError::MissingChannel {
                name: name.to_string(),
                channel,
            };
            let omega = tr.omega.as_ref().ok_or_else(|| missing("omega"))?;
            let alpha = tr.alpha.as_ref().ok_or_else(|| missing("alpha"))?;
            d.theta.extend_from_slice(&tr.theta);
            d.sin.extend(tr.theta.iter().map(|t| t.sin()));
            d.cos.extend(tr.theta.iter().map(|t| t.cos()));
            d.omega.extend_from_slice(omega);
            d.alpha.extend_from_slice(alpha);
            d.iq.extend_from_slice(&tr.iq);
        }
        let m = &template.motor;
        d.y0 = (0..d.theta.len())
            .map(|i| m.kt * d.iq[i] - m.bm * d.omega[i] - m.jm * d.alpha[i])
            .collect();
        d.omega2 = d.omega.iter().map(|w| w * w).collect();
        d.sgn = d
            .omega
            .iter()
            .map(|w| {
                if *w > 0.0 {
                    1.0
                } else if *w < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            })
            .collect();
        Ok(d)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.theta.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.theta.is_empty()
    }

    /// The template parameters.
    pub fn template(&self) -> &Params {
        &self.template
    }

    /// The model with the six values written into the template, or None where they are not a
    /// valid mechanism (l <= r, r <= 0, negative mass).
    pub fn model(&self, v: &Values) -> Option<Model> {
        Model::new(&with_values(&self.template, v, v[5] != 0.0)).ok()
    }

    /// The equation error E_i (Eq. 36, N m) of every sample for the six values, written to `out`;
    /// false (and `out` untouched) where the values are not a valid mechanism.
    pub fn residuals(&self, v: &Values, out: &mut [f64]) -> bool {
        let Some(model) = self.model(v) else {
            return false;
        };
        let geo = *model.geometry();
        for (i, o) in out.iter_mut().enumerate().take(self.len()) {
            let kin = geo.at_sin_cos(self.sin[i], self.cos[i]);
            let a = model.angle_terms_from(self.theta[i], kin);
            *o = model.residual_with(
                &a,
                self.theta[i],
                self.omega[i],
                self.alpha[i],
                model.commanded_torque(self.iq[i]),
            );
        }
        true
    }

    /// Sum of squared equation errors (the denominator of Eq. 37a), N^2 m^2; +inf where the
    /// values are not a valid mechanism.
    ///
    /// The hot path of the paper's RGA. When the template has no effect other than
    /// crank_viscous_damping, it uses the regressor form of Eq. 35,
    /// `E = sum_k m_k (a_k th_dd + b_k th_d^2 + g_k) + C_d th_d - y0 - F_E xB' + f_b |xB'| sgn(th_d)`
    /// with `y0 = Kt iq - Bm th_d - Jm th_dd` precomputed, the per-mass terms from the shared
    /// [`MassTerms`] and structure-of-arrays data, so the loop vectorises. A test keeps it equal
    /// to [`EquationData::sse_reference`] (the general residual of [`Model::residual`]).
    pub fn sse(&self, v: &Values) -> f64 {
        let Some(model) = self.model(v) else {
            return f64::INFINITY;
        };
        if !self.plain || model.friction_reading() != SliderFrictionReading::Coulomb {
            return self.sse_reference(v);
        }
        let geo = *model.geometry();
        let p = model.params();
        let (m1, m2, m3, c_d) = (v[0], v[1], v[2], v[5]);
        let (g, f_b, f_e) = (p.g, p.load.f_b, p.load.f_e);
        let n = self.len();
        let (sin, cos, w, w2, a) = (
            &self.sin[..n],
            &self.cos[..n],
            &self.omega[..n],
            &self.omega2[..n],
            &self.alpha[..n],
        );
        let (y0, sgn) = (&self.y0[..n], &self.sgn[..n]);
        let mut sum = 0.0;
        for i in 0..n {
            let kin = geo.at_sin_cos(sin[i], cos[i]);
            let t = MassTerms::new(&kin, &geo, g);
            let x = |k: usize| t.inertia[k] * a[i] + t.half_slope[k] * w2[i] + t.gravity[k];
            let e = m1 * x(0) + m2 * x(1) + m3 * x(2) + c_d * w[i] - y0[i] - f_e * kin.dx_b
                + f_b * kin.dx_b.abs() * sgn[i];
            sum += e * e;
        }
        sum
    }

    /// [`EquationData::sse`] through the general residual of [`Model::residual`] (every effect).
    pub fn sse_reference(&self, v: &Values) -> f64 {
        let Some(model) = self.model(v) else {
            return f64::INFINITY;
        };
        let geo = *model.geometry();
        let mut sum = 0.0;
        for i in 0..self.len() {
            let kin = geo.at_sin_cos(self.sin[i], self.cos[i]);
            let a = model.angle_terms_from(self.theta[i], kin);
            let e = model.residual_with(
                &a,
                self.theta[i],
                self.omega[i],
                self.alpha[i],
                model.commanded_torque(self.iq[i]),
            );
            sum += e * e;
        }
        sum
    }

    /// Normal equations of `columns` at the geometry in `v` (other values from `v` are known
    /// terms of y); None where the geometry is invalid.
    pub fn normal_equations(&self, v: &Values, columns: &[Column]) -> Option<Normal> {
        let model = self.model(v)?;
        let reg = Regressor::new(&model, columns);
        let n = columns.len();
        let mut gram = DMatrix::zeros(n, n);
        let mut xty = DVector::zeros(n);
        let mut yty = 0.0;
        let mut x = vec![0.0; n];
        for i in 0..self.len() {
            let y = reg.row_sin_cos(
                self.theta[i],
                self.sin[i],
                self.cos[i],
                self.omega[i],
                self.alpha[i],
                self.iq[i],
                &mut x,
            );
            for a in 0..n {
                xty[a] += x[a] * y;
                for b in a..n {
                    gram[(a, b)] += x[a] * x[b];
                }
            }
            yty += y * y;
        }
        for a in 0..n {
            for b in 0..a {
                gram[(a, b)] = gram[(b, a)];
            }
        }
        Some(Normal { gram, xty, yty })
    }

    /// Regressor rows (y_i, x_i) of `columns` at the geometry in `v`, in sample order (for RLS).
    pub fn rows(&self, v: &Values, columns: &[Column]) -> Option<(Vec<f64>, DMatrix<f64>)> {
        let model = self.model(v)?;
        let reg = Regressor::new(&model, columns);
        let n = self.len();
        let mut xs = DMatrix::zeros(n, columns.len());
        let mut ys = Vec::with_capacity(n);
        let mut x = vec![0.0; columns.len()];
        for i in 0..n {
            ys.push(reg.row_sin_cos(
                self.theta[i],
                self.sin[i],
                self.cos[i],
                self.omega[i],
                self.alpha[i],
                self.iq[i],
                &mut x,
            ));
            for (j, xj) in x.iter().enumerate() {
                xs[(i, j)] = *xj;
            }
        }
        Some((ys, xs))
    }

    /// Check there are enough samples for `free`.
    pub fn check_size(&self, free: &FreeSet) -> Result<(), IdentifyError> {
        if self.len() <= free.free.len() + 1 {
            return Err(IdentifyError::TooFewSamples {
                samples: self.len(),
                params: free.free.len(),
            });
        }
        Ok(())
    }
}

/// Columns of the free linear parameters.
pub fn linear_columns(free: &[Param]) -> Vec<Column> {
    free.iter().filter_map(|p| p.column()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::values_of;
    use crate::{simulate, Input, SimOptions};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The fast sum of squares equals the general one for random parameters on a reversing
    /// trace (both friction signs).
    #[test]
    fn fast_sse_equals_the_reference() {
        let tr = simulate(
            &Params::paper(),
            &Input::parse("sine:amp=0.8,freq=1.5", 1.0).unwrap(),
            &SimOptions {
                t_end: 1.0,
                ..SimOptions::default()
            },
        )
        .unwrap()
        .trace;
        let mut template = Params::paper();
        template.load.f_e = 0.3;
        let d = EquationData::new(&[("t", &tr)], &template).unwrap();
        assert!(d.plain);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let mut v = values_of(&template);
            for m in v.iter_mut().take(3) {
                *m = rng.random_range(0.0..1.0);
            }
            v[3] = rng.random_range(0.005..0.1);
            v[4] = v[3] * rng.random_range(1.1..10.0);
            v[5] = rng.random_range(0.0..1e-3);
            let (fast, slow) = (d.sse(&v), d.sse_reference(&v));
            assert!((fast - slow).abs() <= 1e-12 * slow, "{fast} vs {slow}");
        }
    }
}

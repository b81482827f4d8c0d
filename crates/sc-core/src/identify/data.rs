//! The equation error of Eq. 36-37 on measured samples, laid out for repeated evaluation:
//! the samples (theta, sin, cos, theta_dot, theta_ddot, iq) are fixed and stored as columns
//! (structure of arrays), the parameters vary.

use nalgebra::{DMatrix, DVector};

use super::expansion::{Coefficients, Columns, Sample};
use super::{with_values, FreeSet, IdentifyError, Param, Values};
use crate::dynamics::{Model, SliderFrictionReading};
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
    /// y0 = Kt iq - Bm w - Jm a (N m), the known part of the equation error.
    y0: Vec<f64>,
    /// True when the template's only effect is crank_viscous_damping (the fast path applies).
    plain: bool,
    /// The data columns of the expanded equation error (filled when `plain`).
    expansion: Columns,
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
            expansion: Columns::default(),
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
            // The mechanical angle: the encoder's reading less its zero.
            let start = d.theta.len();
            d.theta.extend_from_slice(&tr.theta);
            if template.theta_offset != 0.0 {
                d.theta[start..]
                    .iter_mut()
                    .for_each(|t| *t = template.mechanical_angle(*t));
            }
            let mech = &d.theta[start..];
            d.sin.extend(mech.iter().map(|t| t.sin()));
            d.cos.extend(mech.iter().map(|t| t.cos()));
            d.omega.extend_from_slice(omega);
            d.alpha.extend_from_slice(alpha);
            d.iq.extend_from_slice(&tr.iq);
        }
        let m = &template.motor;
        d.y0 = (0..d.theta.len())
            .map(|i| m.kt * d.iq[i] - m.bm * d.omega[i] - m.jm * d.alpha[i])
            .collect();
        if d.plain {
            d.fill_expansion();
        }
        Ok(d)
    }

    /// Every `stride`-th sample (from the first) of this data, for cheap screening such as
    /// the coarse grid of [`super::varpro`]; `stride` 1 (or 0) is a copy.
    pub fn thinned(&self, stride: usize) -> EquationData {
        let stride = stride.max(1);
        let pick = |v: &[f64]| v.iter().step_by(stride).copied().collect::<Vec<f64>>();
        let mut d = EquationData {
            template: self.template.clone(),
            theta: pick(&self.theta),
            sin: pick(&self.sin),
            cos: pick(&self.cos),
            omega: pick(&self.omega),
            alpha: pick(&self.alpha),
            iq: pick(&self.iq),
            y0: pick(&self.y0),
            plain: self.plain,
            expansion: Columns::default(),
        };
        if d.plain {
            d.fill_expansion();
        }
        d
    }

    /// The expansion's data columns from the samples (for a plain template).
    fn fill_expansion(&mut self) {
        let load = &self.template.load;
        for i in 0..self.theta.len() {
            let x = Sample {
                sin: self.sin[i],
                cos: self.cos[i],
                omega: self.omega[i],
                alpha: self.alpha[i],
                y0: self.y0[i],
            };
            self.expansion.push(&x, load.f_b, load.f_e);
        }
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
    /// false (and `out` untouched) where the values are not a valid mechanism. For a plain
    /// template it takes the expansion's fast path, as [`EquationData::sse`] does (a test
    /// keeps it equal to [`EquationData::residuals_reference`]).
    pub fn residuals(&self, v: &Values, out: &mut [f64]) -> bool {
        let Some(model) = self.model(v) else {
            return false;
        };
        if self.plain && model.friction_reading() == SliderFrictionReading::Coulomb {
            let c = Coefficients::new([v[0], v[1], v[2]], v[3], v[4], v[5], model.params().g);
            self.expansion.residuals_into(&c, &mut out[..self.len()]);
            return true;
        }
        self.residuals_with(&model, out);
        true
    }

    /// [`EquationData::residuals`] through the general residual of [`Model::residual`].
    pub fn residuals_reference(&self, v: &Values, out: &mut [f64]) -> bool {
        let Some(model) = self.model(v) else {
            return false;
        };
        self.residuals_with(&model, out);
        true
    }

    fn residuals_with(&self, model: &Model, out: &mut [f64]) {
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
    }

    /// Sum of squared equation errors (the denominator of Eq. 37a), N^2 m^2; +inf where the
    /// values are not a valid mechanism.
    ///
    /// The hot path of the paper's RGA. When the template has no effect other than
    /// crank_viscous_damping, it uses the expansion of Eq. 35 in powers of
    /// `q = 1/sqrt(l^2 - r^2 sin^2(theta))` ([`super::expansion`]): the data-only columns are
    /// precomputed, so each sample costs one square root, one division and 17
    /// multiplications, and the loop vectorises. A test keeps it equal to
    /// [`EquationData::sse_reference`] (the general residual of [`Model::residual`]).
    pub fn sse(&self, v: &Values) -> f64 {
        let Some(model) = self.model(v) else {
            return f64::INFINITY;
        };
        if !self.plain || model.friction_reading() != SliderFrictionReading::Coulomb {
            return self.sse_reference(v);
        }
        let g = model.params().g;
        let c = Coefficients::new([v[0], v[1], v[2]], v[3], v[4], v[5], g);
        self.expansion.sse(&c)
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
        let fast = self.plain
            && model.friction_reading() == SliderFrictionReading::Coulomb
            && columns.len() <= 4
            && columns.iter().all(|c| {
                matches!(
                    c,
                    Column::M1 | Column::M2 | Column::M3 | Column::CrankViscousDamping
                )
            });
        if fast {
            return Some(self.normal_equations_plain(&model, v, columns));
        }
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

    /// [`EquationData::normal_equations`] for a plain template and mass/C_d columns: the
    /// columns from the expansion of [`super::expansion`] (`X p - y` is the residual that
    /// [`EquationData::sse`] sums), accumulated per block in fixed partial sums.
    fn normal_equations_plain(&self, model: &Model, v: &Values, columns: &[Column]) -> Normal {
        let index = |c: &Column| match c {
            Column::M1 => 0,
            Column::M2 => 1,
            Column::M3 => 2,
            _ => 3,
        };
        let free: Vec<usize> = columns.iter().map(index).collect();
        let geo = model.geometry();
        let known = [v[0], v[1], v[2], v[5]];
        let sums = self
            .expansion
            .normal(geo.r, geo.l, model.params().g, known, &free);
        let k = columns.len();
        let mut gram = DMatrix::zeros(k, k);
        for a in 0..k {
            for b in a..k {
                gram[(a, b)] = sums.gram[a][b];
                gram[(b, a)] = sums.gram[a][b];
            }
        }
        let xty = DVector::from_iterator(k, sums.xty.iter().take(k).copied());
        Normal {
            gram,
            xty,
            yty: sums.yty,
        }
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

    /// Samples of a reversing run (both friction signs) with a slider load, and the template.
    fn reversing_data() -> (EquationData, Params) {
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
        (
            EquationData::new(&[("t", &tr)], &template).unwrap(),
            template,
        )
    }

    /// The fast normal equations equal the general ones (through `Regressor::row`).
    #[test]
    fn fast_normal_equations_equal_the_general_ones() {
        let (fast, template) = reversing_data();
        let mut slow = fast.clone();
        slow.plain = false;
        let mut v = values_of(&template);
        v[3] = 0.041;
        v[4] = 0.25;
        v[5] = 2e-4;
        let subsets: [&[Column]; 4] = [
            &[Column::M1, Column::M3, Column::CrankViscousDamping],
            &[Column::M2],
            &[Column::M3, Column::M2, Column::M1],
            &[
                Column::M1,
                Column::M2,
                Column::M3,
                Column::CrankViscousDamping,
            ],
        ];
        for cols in subsets {
            let (a, b) = (
                fast.normal_equations(&v, cols).unwrap(),
                slow.normal_equations(&v, cols).unwrap(),
            );
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-11 * (x.abs() + y.abs()) + 1e-300;
            assert!(close(a.yty, b.yty), "{cols:?}: {} vs {}", a.yty, b.yty);
            for i in 0..cols.len() {
                assert!(close(a.xty[i], b.xty[i]), "{cols:?}");
                for j in 0..cols.len() {
                    assert!(close(a.gram[(i, j)], b.gram[(i, j)]), "{cols:?}");
                }
            }
        }
    }

    /// Every sample's expanded residual equals the general one of `Model::residual`, relative
    /// to the size of the torques involved, at random parameters on a reversing trace.
    #[test]
    fn expanded_residuals_equal_the_general_ones() {
        let (d, template) = reversing_data();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = d.len();
        let (mut general, mut fast) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..50 {
            let mut v = values_of(&template);
            for m in v.iter_mut().take(3) {
                *m = rng.random_range(0.0..1.0);
            }
            v[3] = rng.random_range(0.005..0.1);
            v[4] = v[3] * rng.random_range(1.05..10.0);
            v[5] = rng.random_range(0.0..1e-3);
            assert!(d.residuals_reference(&v, &mut general));
            assert!(d.residuals(&v, &mut fast));
            let scale = d.y0.iter().map(|y| y.abs()).fold(0.0, f64::max)
                + general.iter().map(|e| e.abs()).fold(0.0, f64::max);
            for i in 0..n {
                assert!(
                    (fast[i] - general[i]).abs() <= 1e-13 * scale,
                    "sample {i}: {} vs {} (scale {scale})",
                    fast[i],
                    general[i]
                );
            }
        }
    }

    /// At the true parameters of a noise-free trace the expanded sum of squares is as small
    /// as the general one: the expansion loses no precision where the optimum is.
    #[test]
    fn expanded_sse_vanishes_at_the_truth() {
        let opts = SimOptions {
            method: crate::integrate::Method::adaptive(1e-12),
            ..SimOptions::default()
        };
        let tr = simulate(
            &Params::paper(),
            &Input::parse("const:0.4", 2.0).unwrap(),
            &opts,
        )
        .unwrap()
        .trace;
        let d = EquationData::new(&[("paper", &tr)], &Params::paper()).unwrap();
        let v = values_of(&Params::paper());
        let (fast, slow) = (d.sse(&v), d.sse_reference(&v));
        // The torques are ~0.2 N m, so a rounding-level residual is ~1e-17 N m per sample.
        assert!(fast < 1e-28 && slow < 1e-28, "{fast} vs {slow}");
        assert!(d.sse(&[v[0] * 1.001, v[1], v[2], v[3], v[4], v[5]]) > 1e6 * fast.max(1e-40));
    }

    /// Thinning keeps every stride-th sample: its sum of squares is the sum over those
    /// samples of the full data's residuals.
    #[test]
    fn thinned_data_holds_every_stride_th_sample() {
        let (d, template) = reversing_data();
        let mut v = values_of(&template);
        v[0] *= 1.3;
        v[4] *= 0.9;
        let mut full = vec![0.0; d.len()];
        assert!(d.residuals(&v, &mut full));
        let t = d.thinned(3);
        assert_eq!(t.len(), d.len().div_ceil(3));
        let want: f64 = full.iter().step_by(3).map(|e| e * e).sum();
        assert!(
            (t.sse(&v) - want).abs() <= 1e-12 * want,
            "{} vs {want}",
            t.sse(&v)
        );
        assert!((t.sse_reference(&v) - want).abs() <= 1e-12 * want);
    }

    /// The fast sum of squares equals the general one for random parameters on a reversing
    /// trace (both friction signs).
    #[test]
    fn fast_sse_equals_the_reference() {
        let (d, template) = reversing_data();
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

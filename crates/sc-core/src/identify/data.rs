//! The equation error of Eq. 36-37 on measured samples, laid out for repeated evaluation:
//! the samples (theta, sin, cos, theta_dot, theta_ddot, iq) are fixed and stored as columns
//! (structure of arrays), the parameters vary.

use nalgebra::{DMatrix, DVector};

use super::expansion::{Coefficients, Columns, Sample};
use super::{with_values, FreeSet, IdentifyError, Param, Values};
use crate::dynamics::{MassTerms, Model, SliderFrictionReading};
use crate::kinematics::Geometry;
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
            omega2: Vec::new(),
            sgn: Vec::new(),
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
        if d.plain {
            for i in 0..d.theta.len() {
                let x = Sample {
                    sin: d.sin[i],
                    cos: d.cos[i],
                    omega: d.omega[i],
                    alpha: d.alpha[i],
                    y0: d.y0[i],
                };
                d.expansion.push(&x, template.load.f_b, template.load.f_e);
            }
        }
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

    /// [`EquationData::normal_equations`] for a plain template and mass/C_d columns: the columns
    /// and the residual from the vectorised kernel, then `y = X p - E` (the regressor identity
    /// X p - y = E of [`crate::regressor`]), accumulated in sample order.
    fn normal_equations_plain(&self, model: &Model, v: &Values, columns: &[Column]) -> Normal {
        let p = model.params();
        let n = self.len();
        let kernel = PlainKernel {
            geo: *model.geometry(),
            g: p.g,
            m: [v[0], v[1], v[2]],
            c_d: v[5],
            f_b: p.load.f_b,
            f_e: p.load.f_e,
        };
        let mut e = vec![0.0; n];
        let mut x = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        kernel.columns(self, &mut e, &mut x);
        let col: Vec<(&[f64], f64)> = columns
            .iter()
            .map(|c| match c {
                Column::M1 => (&x[0][..], v[0]),
                Column::M2 => (&x[1][..], v[1]),
                Column::M3 => (&x[2][..], v[2]),
                _ => (&self.omega[..], v[5]),
            })
            .collect();
        let k = columns.len();
        let mut gram = DMatrix::zeros(k, k);
        let mut xty = DVector::zeros(k);
        let mut yty = 0.0;
        let mut row = [0.0f64; 4];
        for i in 0..n {
            let mut y = -e[i];
            for (j, (c, val)) in col.iter().enumerate() {
                row[j] = c[i];
                y += c[i] * val;
            }
            for a in 0..k {
                xty[a] += row[a] * y;
                for b in a..k {
                    gram[(a, b)] += row[a] * row[b];
                }
            }
            yty += y * y;
        }
        for a in 0..k {
            for b in 0..a {
                gram[(a, b)] = gram[(b, a)];
            }
        }
        Normal { gram, xty, yty }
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

/// The equation error and mass columns of a template whose only effect is
/// crank_viscous_damping (see [`EquationData::normal_equations`]).
struct PlainKernel {
    geo: Geometry,
    g: f64,
    m: [f64; 3],
    c_d: f64,
    f_b: f64,
    f_e: f64,
}

impl PlainKernel {
    /// Residuals into `e` and the mass columns x_1, x_2, x_3 into `x`, with the widest vectors
    /// the CPU offers. Every operation is an exactly rounded IEEE one (no fused multiply-add),
    /// so the AVX2 and the baseline paths give bit-identical results.
    fn columns(&self, d: &EquationData, e: &mut [f64], x: &mut [Vec<f64>; 3]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { self.columns_avx2(d, e, x) };
                return;
            }
        }
        self.columns_body(d, e, x);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn columns_avx2(&self, d: &EquationData, e: &mut [f64], x: &mut [Vec<f64>; 3]) {
        self.columns_body(d, e, x);
    }

    #[inline(always)]
    fn columns_body(&self, d: &EquationData, e: &mut [f64], x: &mut [Vec<f64>; 3]) {
        let n = e.len();
        let (sin, cos, w, w2, a) = (
            &d.sin[..n],
            &d.cos[..n],
            &d.omega[..n],
            &d.omega2[..n],
            &d.alpha[..n],
        );
        let (y0, sgn) = (&d.y0[..n], &d.sgn[..n]);
        let [m1, m2, m3] = self.m;
        let [x1, x2, x3] = x;
        let (x1, x2, x3) = (&mut x1[..n], &mut x2[..n], &mut x3[..n]);
        for i in 0..n {
            let kin = self.geo.at_sin_cos(sin[i], cos[i]);
            let t = MassTerms::new(&kin, &self.geo, self.g);
            let col = |k: usize| t.inertia[k] * a[i] + t.half_slope[k] * w2[i] + t.gravity[k];
            let (c1, c2, c3) = (col(0), col(1), col(2));
            x1[i] = c1;
            x2[i] = c2;
            x3[i] = c3;
            e[i] = m1 * c1 + m2 * c2 + m3 * c3 + self.c_d * w[i] - y0[i] - self.f_e * kin.dx_b
                + self.f_b * kin.dx_b.abs() * sgn[i];
        }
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
        let cols = [Column::M1, Column::M3, Column::CrankViscousDamping];
        let mut v = values_of(&template);
        v[3] = 0.041;
        v[4] = 0.25;
        v[5] = 2e-4;
        let (a, b) = (
            fast.normal_equations(&v, &cols).unwrap(),
            slow.normal_equations(&v, &cols).unwrap(),
        );
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-11 * (x.abs() + y.abs()) + 1e-300;
        assert!(close(a.yty, b.yty), "{} vs {}", a.yty, b.yty);
        for i in 0..3 {
            assert!(close(a.xty[i], b.xty[i]));
            for j in 0..3 {
                assert!(close(a.gram[(i, j)], b.gram[(i, j)]));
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
            assert!(d.residuals(&v, &mut general));
            let c = Coefficients::new([v[0], v[1], v[2]], v[3], v[4], v[5], template.g);
            d.expansion.residuals_into(&c, &mut fast);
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

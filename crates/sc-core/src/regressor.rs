//! The linear-in-parameters form of Eq. 35 (the paper's Eq. 42/51 and Appendix C, corrected):
//!
//! ```text
//! y = sum_k x_k(theta, theta_dot, theta_ddot; r, l) p_k
//! ```
//!
//! with p = (m1, m2, m3) and any further linear coefficients ([`Column`]): the crank damping
//! C_d of Eq. 49 and the linear parameters of the effects catalogue. For the masses
//! (docs/physics.md#regressor):
//!
//! ```text
//! y  = Kt iq - Bm th_d - Jm th_dd + (F_E + F_B) xB'
//! x1 = (1/2) r^2 th_dd
//! x2 = [r^2 s^2 + r^3 s^2 cos/c + l^2 r^2 cos^2/(3c^2)] th_dd + (1/2) M2' th_d^2 + (1/2) g r cos th
//! x3 = r^2 s^2 (1 + r cos/c)^2 th_dd + (1/2) M3' th_d^2
//! x4 = th_d                          (C_d; the paper's C.6 prints theta: misprint 4)
//! ```
//!
//! The paper's C.4 has a wrong denominator (misprint 3). Here every column is
//! `x_k = d(residual)/d(p_k)` of the residual `M th_dd + N-hat - F-hat` of
//! [`Model::residual`], and `y` is what remains when the columns' parameters are zero, so that
//! `X p - y` equals the residual of the model with parameters `p`, exactly.
//!
//! ```
//! use sc_core::{Model, Params};
//! use sc_core::regressor::{Column, Regressor};
//! let p = Params::paper();
//! let model = Model::new(&p).unwrap();
//! let reg = Regressor::new(&model, &[Column::M1, Column::M2, Column::M3]);
//! let (th, w, a, iq) = (0.7, 12.0, 30.0, 0.4);
//! let mut x = [0.0; 3];
//! let y = reg.row(th, w, a, iq, &mut x);
//! let fit = x[0] * 0.232 + x[1] * 0.332 + x[2] * 0.600 - y;
//! assert!((fit - model.residual(th, w, a, model.commanded_torque(iq))).abs() < 1e-15);
//! ```

use crate::dynamics::Model;

/// A linear coefficient of the equation-error form. Each column's parameter and unit is in its
/// doc; `name()` gives its stable short name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Column {
    /// m1, kg (disk).
    M1,
    /// m2, kg (rod).
    M2,
    /// m3, kg (slider).
    M3,
    /// C_d, N m s/rad: `crank_viscous_damping` (Eq. 49), column th_d.
    CrankViscousDamping,
    /// f_c, N: `slider_coulomb_friction`, column |xB'| sgn(th_d).
    SliderCoulombFriction,
    /// c_s, N s/m: `slider_viscous_friction`, column xB'^2 th_d.
    SliderViscousFriction,
    /// tau_c, N m: `motor_coulomb_friction`, column sgn(th_d).
    MotorCoulombFriction,
    /// f_e, N: `external_slider_force`, column -xB'.
    ExternalSliderForce,
    /// eps, -: `torque_constant_error`, column -Kt iq.
    TorqueConstantError,
    /// mu_e cos(psi), kg m: `crank_imbalance`, column g cos(theta).
    ImbalanceCos,
    /// mu_e sin(psi), kg m: `crank_imbalance`, column -g sin(theta).
    ImbalanceSin,
    /// A cos(psi), N m, for k periods per revolution: `torque_ripple`, column -sin(k theta).
    RippleSin(u32),
    /// A sin(psi), N m, for k periods per revolution: `torque_ripple`, column -cos(k theta).
    RippleCos(u32),
    /// k_s, N/m: `slider_spring` stiffness, column x_B xB'.
    SpringStiffness,
    /// k_s x0, N: `slider_spring` preload, column -xB' (identical to the external force's:
    /// the two can never be separated).
    SpringPreload,
}

impl Column {
    /// Stable short name (`m1`, `c_d`, `f_c`, `c_s`, `tau_c`, `f_e`, `eps`, `mu_e_cos`,
    /// `mu_e_sin`, `a_cos_k6`, `a_sin_k6`, `k_s`, `k_s_x0`).
    pub fn name(&self) -> String {
        match self {
            Column::M1 => "m1".into(),
            Column::M2 => "m2".into(),
            Column::M3 => "m3".into(),
            Column::CrankViscousDamping => "c_d".into(),
            Column::SliderCoulombFriction => "f_c".into(),
            Column::SliderViscousFriction => "c_s".into(),
            Column::MotorCoulombFriction => "tau_c".into(),
            Column::ExternalSliderForce => "f_e".into(),
            Column::TorqueConstantError => "eps".into(),
            Column::ImbalanceCos => "mu_e_cos".into(),
            Column::ImbalanceSin => "mu_e_sin".into(),
            Column::RippleSin(k) => format!("a_cos_k{k}"),
            Column::RippleCos(k) => format!("a_sin_k{k}"),
            Column::SpringStiffness => "k_s".into(),
            Column::SpringPreload => "k_s_x0".into(),
        }
    }

    /// The column's parameter value in `model` (0 when its effect is absent).
    pub fn value_in(&self, model: &Model) -> f64 {
        let p = model.params();
        let fx = &p.effects;
        match *self {
            Column::M1 => p.mechanism.m1,
            Column::M2 => p.mechanism.m2,
            Column::M3 => p.mechanism.m3,
            Column::CrankViscousDamping => fx.crank_viscous_damping.map_or(0.0, |e| e.c_d),
            Column::SliderCoulombFriction => fx.slider_coulomb_friction.map_or(0.0, |e| e.f_c),
            Column::SliderViscousFriction => fx.slider_viscous_friction.map_or(0.0, |e| e.c_s),
            Column::MotorCoulombFriction => fx.motor_coulomb_friction.map_or(0.0, |e| e.tau_c),
            Column::ExternalSliderForce => fx.external_slider_force.map_or(0.0, |e| e.f_e),
            Column::TorqueConstantError => fx.torque_constant_error.map_or(0.0, |e| e.eps),
            Column::ImbalanceCos => fx.crank_imbalance.map_or(0.0, |e| e.mu_e * e.psi.cos()),
            Column::ImbalanceSin => fx.crank_imbalance.map_or(0.0, |e| e.mu_e * e.psi.sin()),
            Column::RippleSin(k) => fx
                .torque_ripple
                .filter(|e| e.k == k)
                .map_or(0.0, |e| e.a * e.psi.cos()),
            Column::RippleCos(k) => fx
                .torque_ripple
                .filter(|e| e.k == k)
                .map_or(0.0, |e| e.a * e.psi.sin()),
            Column::SpringStiffness => fx.slider_spring.map_or(0.0, |e| e.k_s),
            Column::SpringPreload => fx.slider_spring.map_or(0.0, |e| e.k_s * e.x0),
        }
    }
}

fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Builds regressor rows y, x for a model (whose other parameters are taken as known) and a set
/// of linear columns.
#[derive(Debug, Clone)]
pub struct Regressor<'a> {
    model: &'a Model,
    columns: Vec<Column>,
    values: Vec<f64>,
}

impl<'a> Regressor<'a> {
    /// A regressor for `columns`; every other parameter of `model` is known.
    pub fn new(model: &'a Model, columns: &[Column]) -> Self {
        Regressor {
            model,
            columns: columns.to_vec(),
            values: columns.iter().map(|c| c.value_in(model)).collect(),
        }
    }

    /// The columns.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// One row at (theta rad, theta_dot rad/s, theta_ddot rad/s^2, iq A): fills `x` (one entry
    /// per column) and returns y (N m). The motor torque is the commanded `(1 + eps) Kt iq`.
    ///
    /// # Panics
    /// If `x.len()` differs from the number of columns.
    pub fn row(&self, theta: f64, omega: f64, alpha: f64, iq: f64, x: &mut [f64]) -> f64 {
        let (sin, cos) = theta.sin_cos();
        self.row_sin_cos(theta, sin, cos, omega, alpha, iq, x)
    }

    /// [`Regressor::row`] with sin(theta) and cos(theta) precomputed (identification evaluates
    /// the same samples for many geometries).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn row_sin_cos(
        &self,
        theta: f64,
        sin: f64,
        cos: f64,
        omega: f64,
        alpha: f64,
        iq: f64,
        x: &mut [f64],
    ) -> f64 {
        assert_eq!(x.len(), self.columns.len(), "one x entry per column");
        let model = self.model;
        let kin = model.geometry().at_sin_cos(sin, cos);
        let terms = model.angle_terms_from(theta, kin);
        let mt = model.mass_terms(&kin);
        let g = model.params().g;
        let kt_iq = model.params().motor.kt * iq;
        let w2 = omega * omega;
        let mut known_part = 0.0;
        for (i, col) in self.columns.iter().enumerate() {
            let xi = match *col {
                Column::M1 | Column::M2 | Column::M3 => {
                    let k = match col {
                        Column::M1 => 0,
                        Column::M2 => 1,
                        _ => 2,
                    };
                    mt.inertia[k] * alpha + mt.half_slope[k] * w2 + mt.gravity[k]
                }
                Column::CrankViscousDamping => omega,
                Column::SliderCoulombFriction => kin.dx_b.abs() * sgn(omega),
                Column::SliderViscousFriction => kin.dx_b * kin.dx_b * omega,
                Column::MotorCoulombFriction => sgn(omega),
                Column::ExternalSliderForce | Column::SpringPreload => -kin.dx_b,
                Column::TorqueConstantError => -kt_iq,
                Column::ImbalanceCos => g * kin.cos,
                Column::ImbalanceSin => -g * kin.sin,
                Column::RippleSin(k) => -(k as f64 * theta).sin(),
                Column::RippleCos(k) => -(k as f64 * theta).cos(),
                Column::SpringStiffness => kin.x_b * kin.dx_b,
            };
            x[i] = xi;
            known_part += xi * self.values[i];
        }
        // y = X p_model - residual(p_model): the residual with the columns' parameters at zero,
        // negated.
        known_part - model.residual_with(&terms, theta, omega, alpha, model.commanded_torque(iq))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const ALL: [Column; 15] = [
        Column::M1,
        Column::M2,
        Column::M3,
        Column::CrankViscousDamping,
        Column::SliderCoulombFriction,
        Column::SliderViscousFriction,
        Column::MotorCoulombFriction,
        Column::ExternalSliderForce,
        Column::TorqueConstantError,
        Column::ImbalanceCos,
        Column::ImbalanceSin,
        Column::RippleSin(6),
        Column::RippleCos(6),
        Column::SpringStiffness,
        Column::SpringPreload,
    ];

    fn with_effects(p: &mut Params, rng: &mut ChaCha8Rng) {
        p.effects = serde_json::from_value(serde_json::json!({
            "crank_viscous_damping": {"c_d": rng.random_range(0.0..1e-3)},
            "slider_coulomb_friction": {"f_c": rng.random_range(0.0..0.3)},
            "slider_viscous_friction": {"c_s": rng.random_range(0.0..2.0)},
            "motor_coulomb_friction": {"tau_c": rng.random_range(0.0..0.02)},
            "external_slider_force": {"f_e": rng.random_range(-0.5..0.5)},
            "torque_constant_error": {"eps": rng.random_range(-0.1..0.1)},
            "crank_imbalance": {"mu_e": rng.random_range(0.0..0.003), "psi": rng.random_range(-3.0..3.0)},
            "torque_ripple": {"a": rng.random_range(0.0..0.01), "k": 6, "psi": rng.random_range(-3.0..3.0)},
            "slider_spring": {"k_s": rng.random_range(0.0..50.0), "x0": rng.random_range(0.1..0.3)}
        }))
        .unwrap();
    }

    /// X p - y equals the residual of Eq. 35 for random states and random parameters p: the
    /// columns are the exact partial derivatives and the equation is linear in them.
    #[test]
    fn reproduces_the_residual_for_random_parameters() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        for _ in 0..2000 {
            let mut base = Params::paper();
            with_effects(&mut base, &mut rng);
            base.mechanism.r = rng.random_range(0.01..0.1);
            base.mechanism.l = base.mechanism.r * rng.random_range(1.3..8.0);
            let model = Model::new(&base).unwrap();
            let reg = Regressor::new(&model, &ALL);
            // Another parameter set: same geometry and motor, everything linear redrawn.
            let mut other = base.clone();
            other.mechanism.m1 = rng.random_range(0.0..1.0);
            other.mechanism.m2 = rng.random_range(0.0..1.0);
            other.mechanism.m3 = rng.random_range(0.0..1.0);
            with_effects(&mut other, &mut rng);
            let om = Model::new(&other).unwrap();
            let p: Vec<f64> = ALL.iter().map(|c| c.value_in(&om)).collect();
            let (th, w, a) = (
                rng.random_range(-20.0..20.0),
                rng.random_range(-30.0..30.0),
                rng.random_range(-500.0..500.0),
            );
            let iq = rng.random_range(-1.0..1.0);
            let mut x = vec![0.0; ALL.len()];
            let y = reg.row(th, w, a, iq, &mut x);
            let xp: f64 = x.iter().zip(&p).map(|(a, b)| a * b).sum();
            let res = om.residual(th, w, a, om.commanded_torque(iq));
            let scale = y.abs() + res.abs() + 1e-3;
            assert!(
                (xp - y - res).abs() < 1e-12 * scale,
                "{} vs {}",
                xp - y,
                res
            );
        }
    }

    /// The mass columns and y against the explicit formulas of docs/physics.md#regressor (independent
    /// transcription, including the corrected C.4 denominator).
    #[test]
    fn matches_corrected_appendix_c() {
        let p = Params::paper();
        let model = Model::new(&p).unwrap();
        let reg = Regressor::new(
            &model,
            &[
                Column::M1,
                Column::M2,
                Column::M3,
                Column::CrankViscousDamping,
            ],
        );
        let (r, l, g) = (p.mechanism.r, p.mechanism.l, p.g);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..500 {
            let (th, w, a, iq) = (
                rng.random_range(-7.0..7.0),
                rng.random_range(0.1..30.0),
                rng.random_range(-300.0..300.0),
                0.4,
            );
            let mut x = [0.0; 4];
            let y = reg.row(th, w, a, iq, &mut x);
            let (s, co) = th.sin_cos();
            let c = (l * l - r * r * s * s).sqrt();
            let lever = -r * s * (1.0 + r * co / c);
            let fb = -p.load.f_b * (lever * w).signum();
            let y_ref =
                p.motor.kt * iq - p.motor.bm * w - p.motor.jm * a + (p.load.f_e + fb) * lever;
            // (1/2) M2' and (1/2) M3': the bracketed N-hat terms of Eq. 35, per mass.
            let half_m2 = r
                * r
                * s
                * co
                * (1.0 - l * l / (3.0 * c * c)
                    + r / c * co
                    + (l * r).powi(2) / (3.0 * c.powi(4)) * co * co
                    + r.powi(3) / (2.0 * c.powi(3)) * co * s * s)
                - r.powi(3) / (2.0 * c) * s.powi(3);
            let half_m3 = r
                * r
                * s
                * co
                * (1.0 - r * r / (c * c) * s * s
                    + r * r / (c * c) * co * co
                    + 2.0 * r / c * co
                    + r.powi(4) * co * co * s * s / c.powi(4)
                    + r.powi(3) / c.powi(3) * s * s * co)
                - r.powi(3) / c * s.powi(3);
            let x1 = 0.5 * r * r * a;
            let x2 = (r * r * s * s
                + r.powi(3) * s * s * co / c
                + l * l * r * r * co * co / (3.0 * c * c))
                * a
                + half_m2 * w * w
                + 0.5 * g * r * co;
            let x3 = r * r * s * s * (1.0 + r * co / c).powi(2) * a + half_m3 * w * w;
            let tol = 1e-12 * (1.0 + y_ref.abs());
            assert!((y - y_ref).abs() < tol, "y {y} vs {y_ref}");
            assert!((x[0] - x1).abs() < 1e-14 * (1.0 + x1.abs()));
            assert!((x[1] - x2).abs() < 1e-12 * (1.0 + x2.abs()));
            assert!((x[2] - x3).abs() < 1e-12 * (1.0 + x3.abs()));
            assert_eq!(x[3], w);
        }
    }

    #[test]
    fn names_are_stable() {
        let names: Vec<String> = ALL.iter().map(|c| c.name()).collect();
        assert_eq!(names[..4], ["m1", "m2", "m3", "c_d"]);
        assert_eq!(names[11], "a_cos_k6");
    }
}

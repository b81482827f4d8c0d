//! Candidate effects: for each catalogue entry, the regressor columns that carry it, the
//! nonlinear parameter a search must cover (the ripple's k by enumeration, the current lag's
//! T_c by a one-dimensional search), and the map from fitted coefficients back to the
//! effect's JSON parameters with standard errors (the delta method for the amplitude/phase
//! pairs and the spring's x0).

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::effects::{
    CrankImbalance, CrankViscousDamping, CurrentLag, Effects, ExternalSliderForce,
    MotorCoulombFriction, SliderCoulombFriction, SliderSpring, SliderViscousFriction,
    TorqueConstantError, TorqueRipple,
};
use crate::regressor::Column;

/// Largest ripple order searched (docs/formats.md#effect-catalogue: k = 1..12).
pub const MAX_RIPPLE_K: u32 = 12;

/// One candidate model term.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Catalogue identifier.
    pub id: &'static str,
    /// Ripple periods per revolution (torque_ripple only).
    pub k: Option<u32>,
    /// Its linear columns.
    pub columns: Vec<Column>,
    /// True for current_lag (a T_c search instead of columns).
    pub lag: bool,
}

impl Candidate {
    fn linear(id: &'static str, columns: &[Column]) -> Candidate {
        Candidate {
            id,
            k: None,
            columns: columns.to_vec(),
            lag: false,
        }
    }

    /// Label for people: the identifier, with k for the ripple.
    pub fn label(&self) -> String {
        match self.k {
            Some(k) => format!("{} (k = {k})", self.id),
            None => self.id.to_string(),
        }
    }

    /// Number of parameters it adds (T_c counts as one).
    pub fn dof(&self) -> usize {
        // The ripple's k is chosen from 12 values: one more degree of freedom.
        self.columns.len() + usize::from(self.lag) + usize::from(self.k.is_some())
    }
}

/// Every candidate of the catalogue (the ripple once per k), in catalogue order.
pub fn all() -> Vec<Candidate> {
    use Column::*;
    let mut out = vec![
        Candidate::linear("crank_viscous_damping", &[CrankViscousDamping]),
        Candidate::linear("slider_coulomb_friction", &[SliderCoulombFriction]),
        Candidate::linear("slider_viscous_friction", &[SliderViscousFriction]),
        Candidate::linear("motor_coulomb_friction", &[MotorCoulombFriction]),
        Candidate::linear("external_slider_force", &[ExternalSliderForce]),
        Candidate::linear("crank_imbalance", &[ImbalanceCos, ImbalanceSin]),
    ];
    for k in 1..=MAX_RIPPLE_K {
        out.push(Candidate {
            id: "torque_ripple",
            k: Some(k),
            columns: vec![RippleSin(k), RippleCos(k)],
            lag: false,
        });
    }
    out.push(Candidate::linear(
        "torque_constant_error",
        &[TorqueConstantError],
    ));
    out.push(Candidate {
        id: "current_lag",
        k: None,
        columns: Vec::new(),
        lag: true,
    });
    out.push(Candidate::linear(
        "slider_spring",
        &[SpringStiffness, SpringPreload],
    ));
    out
}

/// Every column a diagnosis may need (the design is built once with all of them).
pub fn all_columns(base: &[Column]) -> Vec<Column> {
    let mut cols = base.to_vec();
    for c in all() {
        for col in c.columns {
            if !cols.contains(&col) {
                cols.push(col);
            }
        }
    }
    cols
}

/// An effect's parameters as fitted: JSON key to value and to standard error.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EffectEstimate {
    /// JSON key to value (the units of docs/formats.md#effect-catalogue).
    pub values: BTreeMap<String, f64>,
    /// JSON key to standard error (k, an integer choice, has none).
    pub stderr: BTreeMap<String, f64>,
}

/// Amplitude and phase of `c cos + s sin` style pairs: (hypot, atan2(s, c)) and their
/// standard errors from the 2 x 2 covariance (delta method).
fn polar(c: f64, s: f64, cov: [[f64; 2]; 2]) -> (f64, f64, f64, f64) {
    let a = c.hypot(s);
    let psi = s.atan2(c);
    if a == 0.0 {
        return (0.0, 0.0, cov[0][0].max(0.0).sqrt(), std::f64::consts::PI);
    }
    let ga = [c / a, s / a];
    let gp = [-s / (a * a), c / (a * a)];
    let q = |g: [f64; 2]| {
        (g[0] * g[0] * cov[0][0] + 2.0 * g[0] * g[1] * cov[0][1] + g[1] * g[1] * cov[1][1])
            .max(0.0)
            .sqrt()
    };
    (a, psi, q(ga), q(gp))
}

/// Write candidate `cand` with coefficients `coef` (its columns, in order; `cov` their
/// covariance) and, for the lag, `t_c` with its standard error into `effects`. Returns the
/// estimate (a coefficient that must not be negative, such as a friction, held at zero
/// where the unconstrained one is below it), or why it is unphysical (a torque constant
/// reversed).
pub fn apply(
    cand: &Candidate,
    coef: &[f64],
    cov: &DMatrix<f64>,
    t_c: Option<(f64, f64)>,
    effects: &mut Effects,
) -> Result<EffectEstimate, String> {
    let mut est = EffectEstimate::default();
    let se = |i: usize| cov[(i, i)].max(0.0).sqrt();
    let mut put = |key: &str, v: f64, s: Option<f64>| {
        est.values.insert(key.into(), v);
        if let Some(s) = s {
            est.stderr.insert(key.into(), s);
        }
    };
    // A sign constraint is a bound of the fit, not a rejection: an unconstrained estimate
    // below zero lands on the bound (the size zero), and the candidate stays a scored
    // alternative that the output-error refit (bounded at zero) may move off it.
    let nonneg = |v: f64| v.max(0.0);
    match cand.id {
        "crank_viscous_damping" => {
            put("c_d", coef[0], Some(se(0)));
            effects.crank_viscous_damping = Some(CrankViscousDamping { c_d: coef[0] });
        }
        "slider_coulomb_friction" => {
            let f_c = nonneg(coef[0]);
            put("f_c", f_c, Some(se(0)));
            effects.slider_coulomb_friction = Some(SliderCoulombFriction { f_c });
        }
        "slider_viscous_friction" => {
            let c_s = nonneg(coef[0]);
            put("c_s", c_s, Some(se(0)));
            effects.slider_viscous_friction = Some(SliderViscousFriction { c_s });
        }
        "motor_coulomb_friction" => {
            let tau_c = nonneg(coef[0]);
            put("tau_c", tau_c, Some(se(0)));
            effects.motor_coulomb_friction = Some(MotorCoulombFriction { tau_c });
        }
        "external_slider_force" => {
            put("f_e", coef[0], Some(se(0)));
            effects.external_slider_force = Some(ExternalSliderForce { f_e: coef[0] });
        }
        "crank_imbalance" | "torque_ripple" => {
            let c2 = [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]];
            let (a, psi, sa, sp) = polar(coef[0], coef[1], c2);
            if cand.id == "crank_imbalance" {
                put("mu_e", a, Some(sa));
                put("psi", psi, Some(sp));
                effects.crank_imbalance = Some(CrankImbalance { mu_e: a, psi });
            } else {
                let k = cand.k.unwrap_or(1);
                put("a", a, Some(sa));
                put("k", k as f64, None);
                put("psi", psi, Some(sp));
                effects.torque_ripple = Some(TorqueRipple { a, k, psi });
            }
        }
        "torque_constant_error" => {
            if coef[0] <= -1.0 {
                return Err(format!("eps = {:.3} would reverse the motor", coef[0]));
            }
            put("eps", coef[0], Some(se(0)));
            effects.torque_constant_error = Some(TorqueConstantError { eps: coef[0] });
        }
        "current_lag" => {
            let (t_c, s) = t_c.ok_or("current_lag needs T_c")?;
            put("t_c", t_c, Some(s));
            effects.current_lag = Some(CurrentLag { t_c });
        }
        "slider_spring" => {
            let (k_s, pre) = (nonneg(coef[0]), coef.get(1).copied().unwrap_or(0.0));
            let x0 = if k_s > 0.0 { pre / k_s } else { 0.0 };
            put("k_s", k_s, Some(se(0)));
            if coef.len() > 1 && k_s > 0.0 {
                // x0 = P / k_s: gradient (-P / k_s^2, 1 / k_s).
                let g = [-pre / (k_s * k_s), 1.0 / k_s];
                let v = g[0] * g[0] * cov[(0, 0)]
                    + 2.0 * g[0] * g[1] * cov[(0, 1)]
                    + g[1] * g[1] * cov[(1, 1)];
                put("x0", x0, Some(v.max(0.0).sqrt()));
            } else {
                put("x0", x0, None);
            }
            effects.slider_spring = Some(SliderSpring { k_s, x0 });
        }
        other => return Err(format!("unknown effect {other}")),
    }
    Ok(est)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Model;
    use crate::params::Params;

    /// Writing a candidate's coefficients into the effects and reading the columns' values
    /// back from the model gives the coefficients again (the two maps are inverse).
    #[test]
    fn apply_inverts_the_columns_values() {
        let cov = DMatrix::from_diagonal_element(2, 2, 1e-8);
        for cand in all().into_iter().filter(|c| !c.lag) {
            let coef: Vec<f64> = [0.003, -0.002][..cand.columns.len()].to_vec();
            let coef: Vec<f64> = if matches!(
                cand.id,
                "slider_coulomb_friction" | "slider_viscous_friction" | "motor_coulomb_friction"
            ) {
                vec![0.003]
            } else if cand.id == "slider_spring" {
                vec![20.0, 3.0]
            } else {
                coef
            };
            let mut p = Params::paper();
            apply(&cand, &coef, &cov, None, &mut p.effects).unwrap();
            let model = Model::new(&p).unwrap();
            for (c, v) in cand.columns.iter().zip(&coef) {
                assert!((c.value_in(&model) - v).abs() < 1e-15, "{}", cand.label());
            }
        }
    }

    /// A friction whose unconstrained estimate is negative lands on its bound (zero): the
    /// candidate stays in the running (the output-error refit, bounded at zero, may move it
    /// off), while a reversed torque constant is unphysical.
    #[test]
    fn negative_friction_lands_on_its_bound() {
        let cov = DMatrix::from_diagonal_element(1, 1, 1e-8);
        let cand = all()
            .into_iter()
            .find(|c| c.id == "slider_coulomb_friction")
            .unwrap();
        let mut fx = Effects::default();
        let e = apply(&cand, &[-0.1], &cov, None, &mut fx).unwrap();
        assert_eq!(e.values["f_c"], 0.0);
        assert_eq!(fx.slider_coulomb_friction.map(|f| f.f_c), Some(0.0));
        let kt = all()
            .into_iter()
            .find(|c| c.id == "torque_constant_error")
            .unwrap();
        let err = apply(&kt, &[-1.5], &cov, None, &mut fx).unwrap_err();
        assert!(err.contains("eps"), "{err}");
    }

    /// The delta-method standard errors of the polar pair match a Monte-Carlo estimate.
    #[test]
    fn polar_standard_errors_follow_the_delta_method() {
        use crate::measure::gauss;
        use rand::SeedableRng;
        let (c, s) = (0.004, 0.003);
        let sd = 1e-5;
        let (_, _, sa, sp) = polar(c, s, [[sd * sd, 0.0], [0.0, sd * sd]]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n = 20000;
        let (mut va, mut vp) = (0.0, 0.0);
        let (a0, p0) = (c.hypot(s), s.atan2(c));
        for _ in 0..n {
            let (dc, ds) = (gauss(&mut rng) * sd, gauss(&mut rng) * sd);
            let (a, p, _, _) = polar(c + dc, s + ds, [[0.0; 2]; 2]);
            va += (a - a0).powi(2);
            vp += (p - p0).powi(2);
        }
        assert!(((va / n as f64).sqrt() / sa - 1.0).abs() < 0.03);
        assert!(((vp / n as f64).sqrt() / sp - 1.0).abs() < 0.03);
    }
}

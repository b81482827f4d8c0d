//! The catalogue of effects as data: for each identifier, its physical term, parameters with
//! units and search bounds, how it enters the equation, its regressor columns (where it is
//! linear in a parameter) and the nonlinear parameters a search must cover. `sc effects`
//! prints it; diagnosis iterates over it.

use serde::Serialize;

use crate::regressor::Column;

/// How an effect enters Eq. 35.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Enters {
    /// A torque on the crank.
    CrankTorque,
    /// A slider force along +X, acting on the crank through the lever xB'.
    SliderForce,
    /// The delivered motor torque itself.
    MotorTorque,
    /// A force (or torque) on a direct-drive axis, on the right of `u = m q_dd + ...`.
    AxisForce,
}

/// One parameter of an effect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParamInfo {
    /// JSON key.
    pub key: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Search bounds (lower, upper) for identification and diagnosis.
    pub bounds: (f64, f64),
    /// True when the equation is linear in it (given the nonlinear ones).
    pub linear: bool,
}

/// One catalogue entry.
#[derive(Debug, Clone, Serialize)]
pub struct EffectInfo {
    /// Stable identifier (the key in the params JSON `effects` object).
    pub id: &'static str,
    /// The physical term, in words and symbols.
    pub term: &'static str,
    /// How it enters the equation.
    pub enters: Enters,
    /// Its parameters.
    pub params: Vec<ParamInfo>,
    /// Regressor columns, by stable name, of its linear parameters (k-dependent ones show
    /// `k` as a placeholder).
    pub columns: Vec<String>,
}

fn p(key: &'static str, unit: &'static str, bounds: (f64, f64), linear: bool) -> ParamInfo {
    ParamInfo {
        key,
        unit,
        bounds,
        linear,
    }
}

fn cols(c: &[Column]) -> Vec<String> {
    c.iter().map(Column::name).collect()
}

/// The ten effects of docs/formats.md#slider-crank-effects, in its order.
pub fn catalogue() -> Vec<EffectInfo> {
    use Enters::*;
    vec![
        EffectInfo {
            id: "crank_viscous_damping",
            term: "torque -C_d th_d, damping beyond the nominal Bm (Eq. 49)",
            enters: CrankTorque,
            params: vec![p("c_d", "N m s/rad", (-1e-2, 1e-2), true)],
            columns: cols(&[Column::CrankViscousDamping]),
        },
        EffectInfo {
            id: "slider_coulomb_friction",
            term: "slider force -F_c sgn(v_B); torque -F_c |xB'| sgn(th_d)",
            enters: SliderForce,
            params: vec![p("f_c", "N", (0.0, 10.0), true)],
            columns: cols(&[Column::SliderCoulombFriction]),
        },
        EffectInfo {
            id: "slider_viscous_friction",
            term: "slider force -c_s v_B; torque -c_s xB'^2 th_d",
            enters: SliderForce,
            params: vec![p("c_s", "N s/m", (0.0, 100.0), true)],
            columns: cols(&[Column::SliderViscousFriction]),
        },
        EffectInfo {
            id: "motor_coulomb_friction",
            term: "torque -tau_c sgn(th_d)",
            enters: CrankTorque,
            params: vec![p("tau_c", "N m", (0.0, 1.0), true)],
            columns: cols(&[Column::MotorCoulombFriction]),
        },
        EffectInfo {
            id: "external_slider_force",
            term: "constant slider force +F_E along +X (gas or spring load)",
            enters: SliderForce,
            params: vec![p("f_e", "N", (-50.0, 50.0), true)],
            columns: cols(&[Column::ExternalSliderForce]),
        },
        EffectInfo {
            id: "crank_imbalance",
            term: "extra potential mu_e g sin(th + psi); torque -mu_e g cos(th + psi)",
            enters: CrankTorque,
            params: vec![
                p("mu_e", "kg m", (0.0, 0.1), true),
                p(
                    "psi",
                    "rad",
                    (-std::f64::consts::PI, std::f64::consts::PI),
                    false,
                ),
            ],
            columns: cols(&[Column::ImbalanceCos, Column::ImbalanceSin]),
        },
        EffectInfo {
            id: "torque_ripple",
            term: "cogging torque A sin(k th + psi), position-only",
            enters: CrankTorque,
            params: vec![
                p("a", "N m", (0.0, 1.0), true),
                p("k", "per revolution (integer)", (1.0, 12.0), false),
                p(
                    "psi",
                    "rad",
                    (-std::f64::consts::PI, std::f64::consts::PI),
                    false,
                ),
            ],
            columns: vec!["a_cos_k<k>".into(), "a_sin_k<k>".into()],
        },
        EffectInfo {
            id: "torque_constant_error",
            term: "delivered torque (1 + eps) Kt iq while the model assumes Kt",
            enters: MotorTorque,
            params: vec![p("eps", "-", (-0.5, 0.5), true)],
            columns: cols(&[Column::TorqueConstantError]),
        },
        EffectInfo {
            id: "current_lag",
            term: "delivered torque lags the command: tau_dot = (Kt iq - tau) / T_c, tau(0) = 0",
            enters: MotorTorque,
            params: vec![p("t_c", "s", (1e-5, 0.1), false)],
            columns: Vec::new(),
        },
        EffectInfo {
            id: "slider_spring",
            term: "slider force -k_s (x_B - x0)",
            enters: SliderForce,
            params: vec![
                p("k_s", "N/m", (0.0, 1e4), true),
                p("x0", "m", (-1.0, 1.0), false),
            ],
            columns: cols(&[Column::SpringStiffness, Column::SpringPreload]),
        },
    ]
}

/// The axis catalogue (issue 5; the EMPS benchmark's convention
/// `u = m q_dd + f_v q_d + f_c sgn(q_d) + f_0`), in the order of [`crate::axis::AXIS_EFFECTS`].
pub fn axis_catalogue() -> Vec<EffectInfo> {
    use crate::axis::regressor::AxisColumn as A;
    let names = |c: &[A]| c.iter().map(|c| c.name().to_string()).collect();
    let e = Enters::AxisForce;
    vec![
        EffectInfo {
            id: "viscous_friction",
            term: "force f_v q_d",
            enters: e,
            params: vec![p("f_v", "N s/m", (0.0, 1e4), true)],
            columns: names(&[A::Viscous]),
        },
        EffectInfo {
            id: "coulomb_friction",
            term: "force f_c sgn(q_d); static friction holds the axis at rest while |u - f_0| <= f_c",
            enters: e,
            params: vec![p("f_c", "N", (0.0, 1e3), true)],
            columns: names(&[A::Coulomb]),
        },
        EffectInfo {
            id: "offset_force",
            term: "constant force f_0 (force-measurement offset, incline, cable)",
            enters: e,
            params: vec![p("f_0", "N", (-1e3, 1e3), true)],
            columns: names(&[A::Offset]),
        },
        EffectInfo {
            id: "asymmetric_friction",
            term: "friction per direction: f_c_pos + f_v_pos q_d (q_d > 0), -f_c_neg + f_v_neg q_d (q_d < 0), added to the symmetric terms",
            enters: e,
            params: vec![
                p("f_c_pos", "N", (0.0, 1e3), true),
                p("f_c_neg", "N", (0.0, 1e3), true),
                p("f_v_pos", "N s/m", (-1e4, 1e4), true),
                p("f_v_neg", "N s/m", (-1e4, 1e4), true),
            ],
            columns: names(&[A::CoulombPos, A::CoulombNeg, A::ViscousPos, A::ViscousNeg]),
        },
        EffectInfo {
            id: "position_ripple",
            term: "force a sin(2 pi q / period + psi) (cogging, screw pitch)",
            enters: e,
            params: vec![
                p("a", "N", (0.0, 1e3), true),
                p("period", "m", (1e-4, 1.0), false),
                p("psi", "rad", (-std::f64::consts::PI, std::f64::consts::PI), false),
            ],
            columns: names(&[A::RippleSin(1.0), A::RippleCos(1.0)]),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::Effects;

    /// The catalogue names exactly the JSON keys of the `effects` object, with the same
    /// parameter keys (a full Effects serialised gives the key sets).
    #[test]
    fn catalogue_matches_the_json_schema() {
        let full: Effects = serde_json::from_str(
            r#"{"crank_viscous_damping": {"c_d": 1e-4}, "slider_coulomb_friction": {"f_c": 0.2},
            "slider_viscous_friction": {"c_s": 1.5}, "motor_coulomb_friction": {"tau_c": 0.01},
            "external_slider_force": {"f_e": 0.5}, "crank_imbalance": {"mu_e": 0.001, "psi": 0.3},
            "torque_ripple": {"a": 0.005, "k": 6, "psi": 0.0},
            "torque_constant_error": {"eps": 0.05}, "current_lag": {"t_c": 0.002},
            "slider_spring": {"k_s": 20.0, "x0": 0.23}}"#,
        )
        .unwrap();
        let json = serde_json::to_value(full).unwrap();
        let obj = json.as_object().unwrap();
        let cat = catalogue();
        assert_eq!(cat.len(), obj.len());
        assert_eq!(
            cat.iter().map(|e| e.id).collect::<Vec<_>>(),
            full.identifiers()
        );
        for e in &cat {
            let mut keys: Vec<&str> = obj[e.id]
                .as_object()
                .unwrap()
                .keys()
                .map(|k| k.as_str())
                .collect();
            let mut ours: Vec<&str> = e.params.iter().map(|p| p.key).collect();
            keys.sort();
            ours.sort();
            assert_eq!(keys, ours, "{}", e.id);
            for p in &e.params {
                assert!(p.bounds.0 < p.bounds.1, "{}.{}", e.id, p.key);
            }
        }
    }

    #[test]
    fn axis_catalogue_matches_the_axis_json() {
        let full: crate::axis::AxisEffects = serde_json::from_str(
            r#"{"viscous_friction": {"f_v": 200.0}, "coulomb_friction": {"f_c": 20.0},
            "offset_force": {"f_0": -3.0},
            "asymmetric_friction": {"f_c_pos": 1.0, "f_c_neg": 2.0, "f_v_pos": 3.0, "f_v_neg": 4.0},
            "position_ripple": {"a": 1.0, "period": 0.01, "psi": 0.2}}"#,
        )
        .unwrap();
        let json = serde_json::to_value(full).unwrap();
        let obj = json.as_object().unwrap();
        let cat = axis_catalogue();
        assert_eq!(
            cat.iter().map(|e| e.id).collect::<Vec<_>>(),
            crate::axis::AXIS_EFFECTS.to_vec()
        );
        assert_eq!(full.identifiers(), crate::axis::AXIS_EFFECTS.to_vec());
        for e in &cat {
            let mut keys: Vec<&str> = obj[e.id]
                .as_object()
                .unwrap()
                .keys()
                .map(|k| k.as_str())
                .collect();
            let mut ours: Vec<&str> = e.params.iter().map(|p| p.key).collect();
            keys.sort();
            ours.sort();
            assert_eq!(keys, ours, "{}", e.id);
        }
    }
}

//! The catalogue of extra effects (docs/formats.md#effect-catalogue). Each is an extra term of the reduced
//! equation
//!
//! ```text
//! M th_dd + (1/2) M' th_d^2 + Bm th_d + (1/2) m2 g r cos th
//!     = tau_motor + tau_extra(th, th_d, t) + F_slider(th, th_d) xB'(th)
//! ```
//!
//! The JSON object `"effects"` is keyed by the identifiers below; every member is optional and
//! effects combine additively. How each one enters the equation lives in
//! [`crate::dynamics::Model`] (one equation, one place); this module holds the typed parameters,
//! their units and their validation.

pub mod catalogue;

use serde::{Deserialize, Serialize};

use crate::error::ParamError;
use crate::params::check_finite;

/// `crank_viscous_damping`: torque `-c_d th_d` beyond the nominal Bm (the paper's Eq. 49).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrankViscousDamping {
    /// C_d, N m s/rad.
    pub c_d: f64,
}

/// `slider_coulomb_friction`: slider force `-f_c sgn(v_B)` in addition to the known `f_b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SliderCoulombFriction {
    /// F_c, N (>= 0).
    pub f_c: f64,
}

/// `slider_viscous_friction`: slider force `-c_s v_B`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SliderViscousFriction {
    /// c_s, N s/m (>= 0).
    pub c_s: f64,
}

/// `motor_coulomb_friction`: torque `-tau_c sgn(th_d)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorCoulombFriction {
    /// tau_c, N m (>= 0).
    pub tau_c: f64,
}

/// `external_slider_force`: constant slider force `+f_e` along +X, in addition to the known `load.f_e`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalSliderForce {
    /// F_E, N.
    pub f_e: f64,
}

/// `crank_imbalance`: extra potential `mu_e g sin(th + psi)`, torque `-mu_e g cos(th + psi)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrankImbalance {
    /// mu_e = m_u e, kg m (>= 0).
    pub mu_e: f64,
    /// psi, rad.
    pub psi: f64,
}

/// `torque_ripple`: cogging torque `a sin(k th + psi)`, position-only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueRipple {
    /// A, N m.
    pub a: f64,
    /// Periods per revolution, an integer 1..=12.
    pub k: u32,
    /// psi, rad.
    pub psi: f64,
}

/// `torque_constant_error`: delivered torque `(1 + eps) Kt iq` while the model assumes Kt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueConstantError {
    /// eps, dimensionless (> -1).
    pub eps: f64,
}

/// `current_lag`: delivered torque lags the command, `tau_dot = (Kt iq - tau) / t_c`, `tau(0) = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentLag {
    /// T_c, s (> 0).
    pub t_c: f64,
}

/// `slider_spring`: slider force `-k_s (x_B - x0)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SliderSpring {
    /// k_s, N/m (>= 0).
    pub k_s: f64,
    /// Free length position x0, m.
    pub x0: f64,
}

/// The optional `"effects"` object of the parameter JSON, keyed by stable identifiers.
///
/// ```
/// use sc_core::Params;
/// let json = r#"{"mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.6, "r": 0.03, "l": 0.217},
///   "motor": {"kt": 0.5652, "jm": 6.7e-5, "bm": 1.43e-2}, "load": {"f_b": 0.1, "f_e": 0.0},
///   "g": 9.81, "effects": {"crank_viscous_damping": {"c_d": 3.145e-4}}}"#;
/// let p = Params::from_json_str(json).unwrap();
/// assert_eq!(p.effects.crank_viscous_damping.unwrap().c_d, 3.145e-4);
/// assert_eq!(p.effects.identifiers(), vec!["crank_viscous_damping"]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented by its type
pub struct Effects {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crank_viscous_damping: Option<CrankViscousDamping>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slider_coulomb_friction: Option<SliderCoulombFriction>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slider_viscous_friction: Option<SliderViscousFriction>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_coulomb_friction: Option<MotorCoulombFriction>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external_slider_force: Option<ExternalSliderForce>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crank_imbalance: Option<CrankImbalance>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_ripple: Option<TorqueRipple>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_constant_error: Option<TorqueConstantError>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_lag: Option<CurrentLag>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slider_spring: Option<SliderSpring>,
}

impl Effects {
    /// True when no effect is present.
    pub fn is_empty(&self) -> bool {
        self.identifiers().is_empty()
    }

    /// Identifiers of the effects present, in catalogue order.
    pub fn identifiers(&self) -> Vec<&'static str> {
        let present = [
            (
                "crank_viscous_damping",
                self.crank_viscous_damping.is_some(),
            ),
            (
                "slider_coulomb_friction",
                self.slider_coulomb_friction.is_some(),
            ),
            (
                "slider_viscous_friction",
                self.slider_viscous_friction.is_some(),
            ),
            (
                "motor_coulomb_friction",
                self.motor_coulomb_friction.is_some(),
            ),
            (
                "external_slider_force",
                self.external_slider_force.is_some(),
            ),
            ("crank_imbalance", self.crank_imbalance.is_some()),
            ("torque_ripple", self.torque_ripple.is_some()),
            (
                "torque_constant_error",
                self.torque_constant_error.is_some(),
            ),
            ("current_lag", self.current_lag.is_some()),
            ("slider_spring", self.slider_spring.is_some()),
        ];
        present
            .iter()
            .filter(|(_, on)| *on)
            .map(|(id, _)| *id)
            .collect()
    }

    /// Validate every present effect; the error names `effects.<identifier>.<key>`.
    pub fn validate(&self) -> Result<(), ParamError> {
        let mut fields: Vec<(&str, f64)> = Vec::new();
        let mut nonneg: Vec<(&str, f64)> = Vec::new();
        if let Some(e) = self.crank_viscous_damping {
            fields.push(("effects.crank_viscous_damping.c_d", e.c_d));
        }
        if let Some(e) = self.slider_coulomb_friction {
            nonneg.push(("effects.slider_coulomb_friction.f_c", e.f_c));
        }
        if let Some(e) = self.slider_viscous_friction {
            nonneg.push(("effects.slider_viscous_friction.c_s", e.c_s));
        }
        if let Some(e) = self.motor_coulomb_friction {
            nonneg.push(("effects.motor_coulomb_friction.tau_c", e.tau_c));
        }
        if let Some(e) = self.external_slider_force {
            fields.push(("effects.external_slider_force.f_e", e.f_e));
        }
        if let Some(e) = self.crank_imbalance {
            nonneg.push(("effects.crank_imbalance.mu_e", e.mu_e));
            fields.push(("effects.crank_imbalance.psi", e.psi));
        }
        if let Some(e) = self.torque_ripple {
            fields.push(("effects.torque_ripple.a", e.a));
            fields.push(("effects.torque_ripple.psi", e.psi));
            if !(1..=12).contains(&e.k) {
                return Err(ParamError::invalid(
                    "effects.torque_ripple.k",
                    e.k as f64,
                    "must be an integer from 1 to 12 (periods per revolution)",
                ));
            }
        }
        if let Some(e) = self.torque_constant_error {
            check_finite("effects.torque_constant_error.eps", e.eps)?;
            if e.eps <= -1.0 {
                return Err(ParamError::invalid(
                    "effects.torque_constant_error.eps",
                    e.eps,
                    "must be greater than -1 (the motor must still push forward)",
                ));
            }
        }
        if let Some(e) = self.current_lag {
            check_finite("effects.current_lag.t_c", e.t_c)?;
            if e.t_c <= 0.0 {
                return Err(ParamError::invalid(
                    "effects.current_lag.t_c",
                    e.t_c,
                    "must be positive (s)",
                ));
            }
        }
        if let Some(e) = self.slider_spring {
            nonneg.push(("effects.slider_spring.k_s", e.k_s));
            fields.push(("effects.slider_spring.x0", e.x0));
        }
        for (field, v) in fields.iter().chain(nonneg.iter()) {
            check_finite(field, *v)?;
        }
        for (field, v) in nonneg {
            if v < 0.0 {
                return Err(ParamError::invalid(field, v, "must not be negative"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_ten_round_trip_with_stable_keys() {
        let json = r#"{"crank_viscous_damping": {"c_d": 3.145e-4},
            "slider_coulomb_friction": {"f_c": 0.2}, "slider_viscous_friction": {"c_s": 1.5},
            "motor_coulomb_friction": {"tau_c": 0.01}, "external_slider_force": {"f_e": 0.5},
            "crank_imbalance": {"mu_e": 0.001, "psi": 0.3},
            "torque_ripple": {"a": 0.005, "k": 6, "psi": 0.0},
            "torque_constant_error": {"eps": 0.05}, "current_lag": {"t_c": 0.002},
            "slider_spring": {"k_s": 20.0, "x0": 0.23}}"#;
        let e: Effects = serde_json::from_str(json).unwrap();
        e.validate().unwrap();
        assert_eq!(e.identifiers().len(), 10);
        let back: Effects = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
        assert_eq!(back, e);
    }

    #[test]
    fn bad_effects_are_named() {
        let e: Effects =
            serde_json::from_str(r#"{"torque_ripple": {"a": 0.1, "k": 13, "psi": 0}}"#).unwrap();
        assert!(e
            .validate()
            .unwrap_err()
            .to_string()
            .contains("effects.torque_ripple.k"));
        let e: Effects = serde_json::from_str(r#"{"current_lag": {"t_c": 0}}"#).unwrap();
        assert!(e.validate().unwrap_err().to_string().contains("t_c"));
        let err = serde_json::from_str::<Effects>(r#"{"gremlins": {}}"#).unwrap_err();
        assert!(err.to_string().contains("unknown field `gremlins`"));
    }
}

//! Parameters of a direct-drive axis (the JSON of issue 5, the EMPS benchmark's convention):
//!
//! ```json
//! {"kind": "axis", "mechanism": {"m": 95.1089},
//!  "effects": {"viscous_friction": {"f_v": 203.5034}, "coulomb_friction": {"f_c": 20.3935},
//!              "offset_force": {"f_0": -3.1648}}}
//! ```
//!
//! for `u = m q_dd + f_v q_d + f_c sgn(q_d) + f_0` (+ the other effects below). `"kind"` is
//! required (a parameter file without it is a slider-crank's). Unknown keys are rejected.

use serde::{Deserialize, Serialize};
use std::path::Path;

use super::controller::Controller;
use crate::error::ParamError;
use crate::params::{check_finite, Kind};

/// The axis: its inertia only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisMechanism {
    /// Moving mass m, kg (prismatic axis; for a rotary axis the inertia, kg m^2). Positive.
    pub m: f64,
}

/// `viscous_friction`: force `f_v q_d` on the right of `u = ...` (opposing motion for f_v > 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViscousFriction {
    /// f_v, N s/m (N m s/rad for a rotary axis).
    pub f_v: f64,
}

/// `coulomb_friction`: force `f_c sgn(q_d)`; at rest, static friction holds the axis while
/// `|u - f_0 - ripple| <= f_c`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoulombFriction {
    /// f_c, N (>= 0).
    pub f_c: f64,
}

/// `offset_force`: constant force `f_0` (a force-measurement offset, gravity on an incline, a
/// cable's pull): `u = ... + f_0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffsetForce {
    /// f_0, N.
    pub f_0: f64,
}

/// `asymmetric_friction`: friction that differs with the direction of motion,
/// `f_c_pos + f_v_pos q_d` for q_d > 0 and `-f_c_neg + f_v_neg q_d` for q_d < 0. It adds to
/// `coulomb_friction` and `viscous_friction` when those are present too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsymmetricFriction {
    /// Coulomb level moving forward, N (>= 0).
    pub f_c_pos: f64,
    /// Coulomb level moving backward, N (>= 0; the force is -f_c_neg).
    pub f_c_neg: f64,
    /// Viscous coefficient moving forward, N s/m.
    pub f_v_pos: f64,
    /// Viscous coefficient moving backward, N s/m.
    pub f_v_neg: f64,
}

/// `position_ripple`: force `a sin(2 pi q / period + psi)` (cogging, screw or bearing
/// periodicity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionRipple {
    /// Amplitude a, N.
    pub a: f64,
    /// Spatial period, m (rad for a rotary axis), positive.
    pub period: f64,
    /// Phase psi, rad.
    pub psi: f64,
}

/// The optional `"effects"` object of an axis, keyed by stable identifiers.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // each field is documented by its type
pub struct AxisEffects {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscous_friction: Option<ViscousFriction>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb_friction: Option<CoulombFriction>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_force: Option<OffsetForce>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub asymmetric_friction: Option<AsymmetricFriction>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_ripple: Option<PositionRipple>,
}

/// The axis effect identifiers, in catalogue order.
pub const AXIS_EFFECTS: [&str; 5] = [
    "viscous_friction",
    "coulomb_friction",
    "offset_force",
    "asymmetric_friction",
    "position_ripple",
];

impl AxisEffects {
    /// True when no effect is present.
    pub fn is_empty(&self) -> bool {
        self.identifiers().is_empty()
    }

    /// Identifiers of the effects present, in catalogue order.
    pub fn identifiers(&self) -> Vec<&'static str> {
        let on = [
            self.viscous_friction.is_some(),
            self.coulomb_friction.is_some(),
            self.offset_force.is_some(),
            self.asymmetric_friction.is_some(),
            self.position_ripple.is_some(),
        ];
        AXIS_EFFECTS
            .iter()
            .zip(on)
            .filter(|(_, on)| *on)
            .map(|(id, _)| *id)
            .collect()
    }

    /// Validate every present effect; the error names `effects.<identifier>.<key>`.
    pub fn validate(&self) -> Result<(), ParamError> {
        let mut finite: Vec<(&str, f64)> = Vec::new();
        let mut nonneg: Vec<(&str, f64)> = Vec::new();
        if let Some(e) = self.viscous_friction {
            finite.push(("effects.viscous_friction.f_v", e.f_v));
        }
        if let Some(e) = self.coulomb_friction {
            nonneg.push(("effects.coulomb_friction.f_c", e.f_c));
        }
        if let Some(e) = self.offset_force {
            finite.push(("effects.offset_force.f_0", e.f_0));
        }
        if let Some(e) = self.asymmetric_friction {
            nonneg.push(("effects.asymmetric_friction.f_c_pos", e.f_c_pos));
            nonneg.push(("effects.asymmetric_friction.f_c_neg", e.f_c_neg));
            finite.push(("effects.asymmetric_friction.f_v_pos", e.f_v_pos));
            finite.push(("effects.asymmetric_friction.f_v_neg", e.f_v_neg));
        }
        if let Some(e) = self.position_ripple {
            finite.push(("effects.position_ripple.a", e.a));
            finite.push(("effects.position_ripple.psi", e.psi));
            check_finite("effects.position_ripple.period", e.period)?;
            if e.period <= 0.0 {
                return Err(ParamError::invalid(
                    "effects.position_ripple.period",
                    e.period,
                    "must be positive",
                ));
            }
        }
        for (field, v) in finite.iter().chain(&nonneg) {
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

/// All parameters of a direct-drive axis.
///
/// ```
/// use sc_core::axis::AxisParams;
/// let p = AxisParams::emps_reference();
/// let json = p.to_json_pretty();
/// assert!(json.contains("\"kind\": \"axis\""));
/// assert_eq!(AxisParams::from_json_str(&json).unwrap(), p);
/// let err = AxisParams::from_json_str(&json.replace("95.1089", "-1")).unwrap_err();
/// assert!(err.to_string().contains("mechanism.m"));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisParams {
    /// Always `"axis"`.
    pub kind: Kind,
    /// The inertia.
    pub mechanism: AxisMechanism,
    /// Friction, offset and ripple (optional).
    #[serde(default, skip_serializing_if = "AxisEffects::is_empty")]
    pub effects: AxisEffects,
    /// The position controller of a closed loop (optional; [`super::controller`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<Controller>,
}

impl AxisParams {
    /// An axis of mass `m` (kg) with no effects.
    pub fn inertia_only(m: f64) -> Self {
        AxisParams {
            kind: Kind::Axis,
            mechanism: AxisMechanism { m },
            effects: AxisEffects::default(),
            controller: None,
        }
    }

    /// The EMPS benchmark's published reference model (Janot, Gautier, Brunot 2019):
    /// M = 95.1089 kg, Fv = 203.5034 N s/m, Fc = 20.3935 N, offset = -3.1648 N.
    pub fn emps_reference() -> Self {
        let mut p = AxisParams::inertia_only(95.1089);
        p.effects.viscous_friction = Some(ViscousFriction { f_v: 203.5034 });
        p.effects.coulomb_friction = Some(CoulombFriction { f_c: 20.3935 });
        p.effects.offset_force = Some(OffsetForce { f_0: -3.1648 });
        p
    }

    /// Parse and validate from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self, ParamError> {
        Self::from_json_value(crate::params::parse_json(text)?)
    }

    /// Parse and validate from a JSON value; a result file's `"parameters"` member is accepted.
    pub fn from_json_value(value: serde_json::Value) -> Result<Self, ParamError> {
        let value = match value {
            serde_json::Value::Object(mut map)
                if map.contains_key("parameters") && !map.contains_key("mechanism") =>
            {
                map.remove("parameters").unwrap_or_default()
            }
            v => v,
        };
        match Kind::of_json(&value)? {
            Kind::Axis => {}
            k => {
                return Err(ParamError::WrongKind {
                    found: k.name(),
                    expected: Kind::Axis.name(),
                })
            }
        }
        let p: AxisParams = crate::params::from_value(value)?;
        p.validate()?;
        Ok(p)
    }

    /// Read, parse and validate a JSON file; errors name the file.
    pub fn from_json_file(path: &Path) -> Result<Self, ParamError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::from_json_str(&text).map_err(|e| ParamError::InFile {
            path: path.display().to_string(),
            source: Box::new(e),
        })
    }

    /// Pretty JSON with the stable keys.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("axis parameters always serialise")
    }

    /// Check every value; the error names the offending field.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.kind != Kind::Axis {
            return Err(ParamError::WrongKind {
                found: self.kind.name(),
                expected: Kind::Axis.name(),
            });
        }
        check_finite("mechanism.m", self.mechanism.m)?;
        crate::params::check_magnitude("mechanism.m", self.mechanism.m)?;
        if self.mechanism.m <= 0.0 {
            return Err(ParamError::invalid(
                "mechanism.m",
                self.mechanism.m,
                "must be positive (the axis needs inertia)",
            ));
        }
        self.effects.validate()?;
        if let Some(c) = &self.controller {
            c.validate()?;
        }
        crate::params::check_magnitudes_of("effects", &self.effects)
    }
}

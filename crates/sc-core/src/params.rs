//! Typed, validated parameters with units (the JSON of docs/formats.md#params-json).
//!
//! The JSON keys are stable public names:
//!
//! ```json
//! {"mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.600, "r": 0.030, "l": 0.217},
//!  "motor": {"kt": 0.5652, "jm": 6.7e-5, "bm": 1.43e-2},
//!  "load": {"f_b": 0.100, "f_e": 0.0}, "g": 9.81}
//! ```
//!
//! plus an optional `"effects"` object (see [`crate::effects`]) and an optional
//! `"kind": "slider_crank"`. Unknown keys are rejected, so a misspelt key never
//! silently falls back to a default.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::effects::Effects;
use crate::error::ParamError;

/// Geometry and masses of the slider-crank (paper Sec. 2, Fig. 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mechanism {
    /// Disk (crank) mass, kg. Uniform disk of radius `r`: I1 = m1 r^2 / 2 (paper A.2).
    pub m1: f64,
    /// Connecting-rod mass, kg. Uniform slender rod: I2 = m2 l^2 / 12 about its centre.
    pub m2: f64,
    /// Slider mass, kg (a point mass at B).
    pub m3: f64,
    /// Crank radius |OA|, m.
    pub r: f64,
    /// Rod length |AB|, m. Must exceed `r` so the slider never locks.
    pub l: f64,
}

/// Field-oriented PM servomotor (paper Eqs. 16-19): torque `kt * iq`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    /// Torque constant K_t, N m/A.
    pub kt: f64,
    /// Rotor inertia J_m, kg m^2 (the paper writes N m s^2).
    pub jm: f64,
    /// Viscous damping B_m, N m s/rad.
    pub bm: f64,
}

/// Slider loads (paper Sec. 5.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// Magnitude of the slider's Coulomb friction, N: F_B = -f_b sgn(v_B) (paper A.11a;
    /// the table's 0.100 N read as mu m3 g, see docs/physics.md#misprints, item 10).
    pub f_b: f64,
    /// Constant external slider force F_E along +X, N.
    pub f_e: f64,
}

/// The mechanism kind: the JSON key `"kind"`, optional for a slider-crank (the default),
/// required for an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// The slider-crank of the paper (Eq. 35): [`Params`].
    #[default]
    SliderCrank,
    /// A direct-drive axis (issue 5, the EMPS benchmark): [`crate::axis::AxisParams`].
    Axis,
}

impl Kind {
    /// The JSON spelling.
    pub fn name(self) -> &'static str {
        match self {
            Kind::SliderCrank => "slider_crank",
            Kind::Axis => "axis",
        }
    }

    /// Parse the CLI/JSON spelling (`slider_crank` or `axis`).
    pub fn parse(text: &str) -> Option<Kind> {
        match text {
            "slider_crank" | "slider-crank" => Some(Kind::SliderCrank),
            "axis" => Some(Kind::Axis),
            _ => None,
        }
    }

    /// The kind a parameter JSON value declares (a result file's `"parameters"` member is
    /// looked into): its `"kind"`, or slider_crank when absent.
    pub fn of_json(value: &serde_json::Value) -> Result<Kind, ParamError> {
        let obj = match value.get("parameters") {
            Some(inner) if value.get("mechanism").is_none() => inner,
            _ => value,
        };
        match obj.get("kind") {
            None => Ok(Kind::SliderCrank),
            Some(k) => k
                .as_str()
                .and_then(Kind::parse)
                .ok_or_else(|| ParamError::UnknownKind(k.to_string())),
        }
    }
}

/// All known parameters of a servo-driven slider-crank.
///
/// ```
/// use sc_core::Params;
/// let p = Params::paper();
/// assert_eq!(p.mechanism.l, 0.217);
/// let json = p.to_json_pretty();
/// assert_eq!(Params::from_json_str(&json).unwrap(), p);
/// // l <= r is rejected with the field named:
/// let bad = json.replace("0.217", "0.01");
/// let err = Params::from_json_str(&bad).unwrap_err();
/// assert!(err.to_string().contains("mechanism.l"));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Mechanism kind (`"slider_crank"`, the default when the key is absent; always written).
    #[serde(default)]
    pub kind: Kind,
    /// Geometry and masses.
    pub mechanism: Mechanism,
    /// Servomotor.
    pub motor: Motor,
    /// Slider loads.
    pub load: Load,
    /// Gravity acceleration, m/s^2, acting along -Y (the paper does not state it; 9.81 assumed).
    pub g: f64,
    /// Extra physical effects from the catalogue (optional).
    #[serde(default, skip_serializing_if = "Effects::is_empty")]
    pub effects: Effects,
    /// The crank-angle encoder's zero, rad: what it reads minus the mechanical angle
    /// (measured theta = theta + `theta_offset`; 0, and absent from the JSON, when the
    /// encoder reads zero at the crank's dead centre). The dynamics run in the mechanical
    /// angle, gravity and the geometry see it; every comparison with a measured theta adds
    /// the offset (docs/physics.md, "The encoder's zero"). Within +-pi.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub theta_offset: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The paper's parameters (Sec. 5.1) as JSON, also shipped as `data/paper_params.json`.
pub const PAPER_PARAMS_JSON: &str = r#"{
  "kind": "slider_crank",
  "mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.600, "r": 0.030, "l": 0.217},
  "motor": {"kt": 0.5652, "jm": 6.7e-5, "bm": 1.43e-2},
  "load": {"f_b": 0.100, "f_e": 0.0},
  "g": 9.81
}
"#;

impl Params {
    /// The mechanical angle, rad, at which the encoder reads `reading` rad: the reading less
    /// its zero ([`Params::theta_offset`]).
    pub fn mechanical_angle(&self, reading: f64) -> f64 {
        reading - self.theta_offset
    }

    /// What the encoder reads, rad, at the mechanical angle `theta` rad: the angle plus its
    /// zero ([`Params::theta_offset`]).
    pub fn encoder_reading(&self, theta: f64) -> f64 {
        theta + self.theta_offset
    }

    /// The paper's values (Sec. 5.1): m1 = 0.232 kg, m2 = 0.332 kg, m3 = 0.600 kg, r = 0.030 m,
    /// l = 0.217 m, Kt = 0.5652 N m/A, Jm = 6.7e-5 kg m^2, Bm = 1.43e-2 N m s/rad,
    /// F_B = 0.100 N, F_E = 0, g = 9.81 m/s^2.
    pub fn paper() -> Self {
        Params {
            kind: Kind::SliderCrank,
            mechanism: Mechanism {
                m1: 0.232,
                m2: 0.332,
                m3: 0.600,
                r: 0.030,
                l: 0.217,
            },
            motor: Motor {
                kt: 0.5652,
                jm: 6.7e-5,
                bm: 1.43e-2,
            },
            load: Load {
                f_b: 0.100,
                f_e: 0.0,
            },
            g: 9.81,
            effects: Effects::default(),
            theta_offset: 0.0,
        }
    }

    /// Parse and validate parameters from JSON text (a leading UTF-8 byte-order mark is
    /// skipped).
    pub fn from_json_str(text: &str) -> Result<Self, ParamError> {
        Self::from_json_value(parse_json(text)?)
    }

    /// Parse and validate parameters from an already parsed JSON value (e.g. a Python dict).
    pub fn from_json_value(value: serde_json::Value) -> Result<Self, ParamError> {
        Self::expect_slider_crank(&value)?;
        let p: Params = from_value(value)?;
        p.validate()?;
        Ok(p)
    }

    /// Read, parse and validate a JSON file. The error names the file.
    ///
    /// A result file of `sc identify` (an object with a `"parameters"` member) is accepted too,
    /// so identified parameters can be fed straight back to `sc simulate --params`.
    pub fn from_json_file(path: &Path) -> Result<Self, ParamError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        let wrap = |e: ParamError| ParamError::InFile {
            path: path.display().to_string(),
            source: Box::new(e),
        };
        // A result file wraps the parameter object in "parameters".
        if let Ok(serde_json::Value::Object(map)) = parse_json(&text) {
            if let Some(inner) = map.get("parameters") {
                if !map.contains_key("mechanism") {
                    Self::expect_slider_crank(inner).map_err(wrap)?;
                    let p: Params = from_value(inner.clone()).map_err(wrap)?;
                    p.validate().map_err(wrap)?;
                    return Ok(p);
                }
            }
        }
        Self::from_json_str(&text).map_err(wrap)
    }

    /// Pretty JSON with the stable keys.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("parameters always serialise")
    }

    /// A clear error for an axis's parameters where a slider-crank's are needed.
    fn expect_slider_crank(value: &serde_json::Value) -> Result<(), ParamError> {
        match Kind::of_json(value)? {
            Kind::SliderCrank => Ok(()),
            k => Err(ParamError::WrongKind {
                found: k.name(),
                expected: Kind::SliderCrank.name(),
            }),
        }
    }

    /// Check every value; the error names the offending field.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.kind != Kind::SliderCrank {
            return Err(ParamError::WrongKind {
                found: self.kind.name(),
                expected: Kind::SliderCrank.name(),
            });
        }
        let m = &self.mechanism;
        let finite = [
            ("mechanism.m1", m.m1),
            ("mechanism.m2", m.m2),
            ("mechanism.m3", m.m3),
            ("mechanism.r", m.r),
            ("mechanism.l", m.l),
            ("motor.kt", self.motor.kt),
            ("motor.jm", self.motor.jm),
            ("motor.bm", self.motor.bm),
            ("load.f_b", self.load.f_b),
            ("load.f_e", self.load.f_e),
            ("g", self.g),
            ("theta_offset", self.theta_offset),
        ];
        for (field, v) in finite {
            check_finite(field, v)?;
            check_magnitude(field, v)?;
        }
        for (field, v) in [
            ("mechanism.m1", m.m1),
            ("mechanism.m2", m.m2),
            ("mechanism.m3", m.m3),
            ("motor.jm", self.motor.jm),
            ("motor.bm", self.motor.bm),
            ("load.f_b", self.load.f_b),
        ] {
            if v < 0.0 {
                return Err(ParamError::invalid(field, v, "must not be negative"));
            }
        }
        if m.r <= 0.0 {
            return Err(ParamError::invalid("mechanism.r", m.r, "must be positive"));
        }
        if m.l <= m.r {
            return Err(ParamError::invalid(
                "mechanism.l",
                m.l,
                &format!("must be greater than r = {} m (else the slider locks)", m.r),
            ));
        }
        if self.motor.jm + 0.5 * m.m1 * m.r * m.r <= 0.0 {
            return Err(ParamError::invalid(
                "motor.jm",
                self.motor.jm,
                "motor.jm + m1 r^2/2 must be positive (the crank needs inertia)",
            ));
        }
        if self.theta_offset.abs() > std::f64::consts::PI {
            return Err(ParamError::invalid(
                "theta_offset",
                self.theta_offset,
                "must lie within +-pi rad (an encoder's zero is an angle of the crank)",
            ));
        }
        self.effects.validate()?;
        check_magnitudes_of("effects", &self.effects)
    }
}

/// Every number inside `value` (serialized; `path` names it) within [`check_magnitude`]:
/// the effects' parameters, whatever the effect.
pub(crate) fn check_magnitudes_of<T: Serialize>(path: &str, value: &T) -> Result<(), ParamError> {
    fn walk(path: &str, v: &serde_json::Value) -> Result<(), ParamError> {
        match v {
            serde_json::Value::Number(n) => n.as_f64().map_or(Ok(()), |x| check_magnitude(path, x)),
            serde_json::Value::Object(map) => map
                .iter()
                .try_for_each(|(k, v)| walk(&format!("{path}.{k}"), v)),
            serde_json::Value::Array(items) => items
                .iter()
                .enumerate()
                .try_for_each(|(i, v)| walk(&format!("{path}[{i}]"), v)),
            _ => Ok(()),
        }
    }
    match serde_json::to_value(value) {
        Ok(v) => walk(path, &v),
        Err(_) => Ok(()),
    }
}

/// Largest plausible magnitude of a parameter in SI units (kg, m, N m/A, kg m^2, N, m/s^2):
/// beyond it the arithmetic of the identification overflows, and the value is a unit error.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// A parameter's magnitude at most [`MAX_MAGNITUDE`], and not subnormal.
pub(crate) fn check_magnitude(field: &str, v: f64) -> Result<(), ParamError> {
    if v.abs() > MAX_MAGNITUDE {
        return Err(ParamError::invalid(
            field,
            v,
            "is implausibly large (over 1e9 in SI units): a unit error?",
        ));
    }
    if v.is_subnormal() {
        return Err(ParamError::invalid(
            field,
            v,
            "is a subnormal number (a corrupt value; write 0 for zero)",
        ));
    }
    Ok(())
}

/// Parse parameter JSON text, a leading UTF-8 byte-order mark skipped.
pub(crate) fn parse_json(text: &str) -> Result<serde_json::Value, ParamError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    serde_json::from_str(text).map_err(ParamError::Json)
}

/// Deserialize a parameter object; errors name the JSON path ([`ParamError::Schema`]).
/// Lists are refused anywhere: serde would read a list into an object by position, so
/// `"mechanism": [0.2, 0.3, ...]` would silently depend on the key order.
pub(crate) fn from_value<T: DeserializeOwned>(value: serde_json::Value) -> Result<T, ParamError> {
    no_lists(&value, "")?;
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let message = e.into_inner().to_string();
        // "missing field `psi`" at `effects.torque_ripple` reads best as the field's own path
        match message
            .strip_prefix("missing field `")
            .and_then(|m| m.strip_suffix('`'))
        {
            Some(field) => ParamError::Schema {
                path: if path == "." {
                    field.to_string()
                } else {
                    format!("{path}.{field}")
                },
                problem: format!("missing field `{field}` (a required key)"),
            },
            None => ParamError::Schema {
                path,
                problem: message,
            },
        }
    })
}

/// Refuse a JSON list anywhere in `value` (at dotted `path`).
fn no_lists(value: &serde_json::Value, path: &str) -> Result<(), ParamError> {
    let here = if path.is_empty() { "." } else { path };
    match value {
        serde_json::Value::Array(_) => Err(ParamError::Schema {
            path: here.to_string(),
            problem: "a list where an object of named values is needed (values are never \
                      read by position: write e.g. {\"m1\": 0.2, \"m2\": 0.3})"
                .into(),
        }),
        serde_json::Value::Object(map) => {
            for (key, v) in map {
                let sub = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                no_lists(v, &sub)?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

pub(crate) fn check_finite(field: &str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ParamError::invalid(field, v, "must be a finite number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_json_is_the_paper() {
        assert_eq!(
            Params::from_json_str(PAPER_PARAMS_JSON).unwrap(),
            Params::paper()
        );
    }

    #[test]
    fn shipped_file_is_the_paper() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/paper_params.json");
        assert_eq!(
            Params::from_json_file(Path::new(path)).unwrap(),
            Params::paper()
        );
    }

    fn err_of(edit: impl Fn(&mut serde_json::Value)) -> String {
        let mut v: serde_json::Value = serde_json::from_str(PAPER_PARAMS_JSON).unwrap();
        edit(&mut v);
        Params::from_json_str(&v.to_string())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_values_name_the_field() {
        let e = err_of(|v| v["mechanism"]["l"] = 0.02.into());
        assert!(
            e.contains("mechanism.l") && e.contains("greater than r"),
            "{e}"
        );
        let e = err_of(|v| v["mechanism"]["m2"] = (-0.1).into());
        assert!(e.contains("mechanism.m2") && e.contains("negative"), "{e}");
        let e = err_of(|v| v["mechanism"]["r"] = 0.0.into());
        assert!(e.contains("mechanism.r"), "{e}");
        let e = err_of(|v| v["motor"]["bm"] = (-1.0).into());
        assert!(e.contains("motor.bm"), "{e}");
    }

    #[test]
    fn unknown_and_missing_keys_are_rejected() {
        let e = err_of(|v| v["mechanism"]["m4"] = 1.0.into());
        assert!(e.contains("unknown field `m4`"), "{e}");
        let e = err_of(|v| {
            v["motor"].as_object_mut().unwrap().remove("kt");
        });
        assert!(e.contains("`motor.kt`: missing"), "{e}");
        let e = Params::from_json_str("not json").unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
    }

    #[test]
    fn schema_errors_name_the_json_path() {
        let e = err_of(|v| v["motor"]["kt"] = serde_json::json!({"a": 1}));
        assert!(
            e.contains("`motor.kt`: invalid type: map, expected f64"),
            "{e}"
        );
        let e = err_of(|v| {
            v["effects"] = serde_json::json!({"torque_ripple": {"amp": 0.01, "n": 6}});
        });
        assert!(e.contains("`effects.torque_ripple"), "{e}");
        let e = err_of(|v| v["mechanism"] = serde_json::json!([0.2, 0.3, 0.6, 0.03, 0.2]));
        assert!(e.contains("`mechanism`: a list where an object"), "{e}");
        let e = err_of(|v| {
            v["motor"].as_object_mut().unwrap().remove("kt");
        });
        assert_eq!(
            e,
            "parameters JSON: `motor.kt`: missing field `kt` (a required key)"
        );
    }

    #[test]
    fn a_byte_order_mark_is_skipped_and_absurd_values_refused() {
        let text = format!("\u{feff}{PAPER_PARAMS_JSON}");
        assert_eq!(Params::from_json_str(&text).unwrap(), Params::paper());
        let e = err_of(|v| v["motor"]["kt"] = 1e300.into());
        assert!(
            e.contains("motor.kt") && e.contains("implausibly large"),
            "{e}"
        );
        let e = err_of(|v| v["mechanism"]["m1"] = 1e-310.into());
        assert!(e.contains("mechanism.m1") && e.contains("subnormal"), "{e}");
        let e = err_of(|v| {
            v["effects"] = serde_json::json!({"crank_viscous_damping": {"c_d": 1e200}});
        });
        assert!(
            e.contains("`effects.crank_viscous_damping.c_d` = 1e200"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_is_rejected() {
        // JSON has no NaN literal; a huge exponent overflows to infinity in serde_json? It errors.
        let p = Params {
            g: f64::NAN,
            ..Params::paper()
        };
        assert!(p.validate().unwrap_err().to_string().contains("`g`"));
    }
}

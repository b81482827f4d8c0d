//! A sampled position controller for an axis (issue 17): the params JSON's optional
//! `"controller"` member, and its control law.
//!
//! The law is the EMPS benchmark's cascaded form (Janot, Gautier, Brunot 2019): a proportional
//! position loop `k_p` inside a proportional velocity loop `k_v`, through a drive gain `g`,
//!
//! ```text
//! u_k = g k_v ( k_p e_k + k_i I_k - v_k ),   e_k = q_ref,k - q_k,   I_k = sum_{j <= k} e_j dt
//! ```
//!
//! - `v_k` is the controller's own velocity estimate, a backward difference over
//!   `velocity_taps` samples of the position it reads: `v_k = (q_k - q_{k-n}) / (n dt)`. On the
//!   EMPS records `n = 2` reproduces the logged force to 0.13 N RMS (0.24 % of the signal;
//!   `n = 1` leaves 1.8 N; tested on the record);
//! - `k_i` is zero for `"pd"` and an integral action for `"pid"`;
//! - `u_k` is clipped to `±u_max` when given (EMPS: 10 V times g = 351.5 N) and held until the
//!   next sample (a digital drive's zero-order hold);
//! - the position the controller reads can be rounded to the encoder's lattice
//!   (`position_quantum`, EMPS: 5e-8 m).
//!
//! ```json
//! "controller": {"kind": "pd", "kp": 160.18, "kv": 243.45, "gain": 35.15065188248547,
//!                "velocity_taps": 2, "u_max": 351.5065188248547, "position_quantum": 5e-8}
//! ```

use serde::{Deserialize, Serialize};

use crate::error::ParamError;
use crate::params::check_finite;

/// The controller's structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Proportional position and velocity loops (`ki` must be 0).
    Pd,
    /// With an integral of the position error (`ki` > 0).
    Pid,
}

impl ControllerKind {
    /// The JSON's name: `pd` or `pid`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Pd => "pd",
            ControllerKind::Pid => "pid",
        }
    }
}

/// A sampled cascaded position controller (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// `pd` or `pid`.
    pub kind: ControllerKind,
    /// Position-loop gain k_p, 1/s (EMPS: 160.18).
    pub kp: f64,
    /// Velocity-loop gain k_v, drive units per (m/s) (EMPS: 243.45 V/(m/s)).
    pub kv: f64,
    /// Integral gain k_i, 1/s^2 (`pid` only; 0 for `pd`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ki: f64,
    /// Drive gain g, N per drive unit (EMPS: 35.15 N/V); 1 when the law is in N already.
    #[serde(default = "one")]
    pub gain: f64,
    /// Samples n of the controller's backward-difference velocity (1: one step; EMPS: 2).
    #[serde(default = "one_tap")]
    pub velocity_taps: u32,
    /// Saturation of the force, N (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
    /// The encoder's lattice, m: the controller reads q rounded to it (exact when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_quantum: Option<f64>,
}

fn one() -> f64 {
    1.0
}

fn one_tap() -> u32 {
    1
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Controller {
    /// The EMPS benchmark's controller (data/emps/README.md): kp = 160.18 1/s,
    /// kv = 243.45 V/(m/s), g = 35.15065188248547 N/V, a two-sample velocity difference, the
    /// drive's ±10 V saturation and the encoder's 5e-8 m lattice.
    pub fn emps() -> Self {
        const GTAU: f64 = 35.15065188248547;
        Controller {
            kind: ControllerKind::Pd,
            kp: 160.18,
            kv: 243.45,
            ki: 0.0,
            gain: GTAU,
            velocity_taps: 2,
            u_max: Some(10.0 * GTAU),
            position_quantum: Some(5e-8),
        }
    }

    /// Check every value; the error names `controller.<key>`.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (field, v) in [
            ("controller.kp", self.kp),
            ("controller.kv", self.kv),
            ("controller.gain", self.gain),
        ] {
            check_finite(field, v)?;
            if v <= 0.0 {
                return Err(ParamError::invalid(
                    field,
                    v,
                    "must be positive (a stabilising gain)",
                ));
            }
        }
        check_finite("controller.ki", self.ki)?;
        match self.kind {
            ControllerKind::Pd if self.ki != 0.0 => {
                return Err(ParamError::invalid(
                    "controller.ki",
                    self.ki,
                    "must be 0 for a \"pd\" controller (use \"kind\": \"pid\")",
                ))
            }
            ControllerKind::Pid if self.ki <= 0.0 => {
                return Err(ParamError::invalid(
                    "controller.ki",
                    self.ki,
                    "must be positive for a \"pid\" controller",
                ))
            }
            _ => {}
        }
        if self.velocity_taps == 0 || self.velocity_taps > 100 {
            return Err(ParamError::invalid(
                "controller.velocity_taps",
                self.velocity_taps as f64,
                "must be 1 to 100 samples",
            ));
        }
        for (field, v) in [
            ("controller.u_max", self.u_max),
            ("controller.position_quantum", self.position_quantum),
        ] {
            if let Some(v) = v {
                check_finite(field, v)?;
                if v <= 0.0 {
                    return Err(ParamError::invalid(field, v, "must be positive"));
                }
            }
        }
        Ok(())
    }

    /// The position as the controller reads it (rounded to the lattice), m.
    #[inline]
    pub fn read(&self, q: f64) -> f64 {
        match self.position_quantum {
            Some(d) => (q / d).round() * d,
            None => q,
        }
    }
}

/// The controller's running state over a record: the positions it read and the error's sum.
#[derive(Debug, Clone)]
pub struct ControlLaw<'a> {
    ctrl: &'a Controller,
    dt: f64,
    read: Vec<f64>,
    integral: f64,
}

impl<'a> ControlLaw<'a> {
    /// Start the law at sample period `dt` (s). Before the first sample the axis is taken at
    /// rest where it is first read.
    pub fn new(ctrl: &'a Controller, dt: f64) -> Self {
        ControlLaw {
            ctrl,
            dt,
            read: Vec::new(),
            integral: 0.0,
        }
    }

    /// Start the law with the positions it read before the first sample, oldest first (m):
    /// an axis already moving when the record starts.
    pub fn with_history(ctrl: &'a Controller, dt: f64, before: &[f64]) -> Self {
        ControlLaw {
            read: before.to_vec(),
            ..ControlLaw::new(ctrl, dt)
        }
    }

    /// The force at the next sample, N, from the reference `q_ref` and the position read
    /// `q_read` (already rounded by [`Controller::read`] and with any sensor noise), after
    /// saturation.
    pub fn force(&mut self, q_ref: f64, q_read: f64) -> f64 {
        let c = self.ctrl;
        self.read.push(q_read);
        let k = self.read.len() - 1;
        let n = c.velocity_taps as usize;
        let back = self.read[k.saturating_sub(n)];
        // (Before the first sample, and with too short a history, the oldest position known.)
        let v = (q_read - back) / (n as f64 * self.dt);
        let e = q_ref - q_read;
        self.integral += e * self.dt;
        let u = c.gain * c.kv * (c.kp * e + c.ki * self.integral - v);
        match c.u_max {
            Some(m) => u.clamp(-m, m),
            None => u,
        }
    }
}

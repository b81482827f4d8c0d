//! A second mechanism kind: the direct-drive axis (prismatic or rotary) with constant inertia,
//! driven by a force or torque u, in the EMPS benchmark's convention (Janot, Gautier, Brunot,
//! "Data Set and Reference Models of EMPS", 2019):
//!
//! ```text
//! u = m q_dd + f_v q_d + f_c sgn(q_d) + f_0     (+ asymmetric friction, position ripple)
//! ```
//!
//! It shares the [`crate::mechanism::Mechanism`] trait, and with it the hybrid simulator
//! (static friction included), with the slider-crank.
//!
//! - [`params`]: the JSON (`"kind": "axis"`, `"mechanism": {"m": ...}`, the axis effects);
//! - [`model`]: the equation as a [`crate::mechanism::Mechanism`], energy, simulation;
//! - [`regressor`]: the linear-in-parameters form `u = X p` for least squares;
//! - [`fit`]: least squares with standard errors (IDIM-LS);
//! - [`identify`]: IDIM-LS identification of a chosen set of effects;
//! - [`diagnose`]: the ladder of models on measured data, judged on held-out records.

pub mod diagnose;
pub mod fit;
pub mod identify;
pub mod model;
pub mod params;
pub mod regressor;
#[cfg(test)]
mod tests;

pub use model::{simulate_axis, AxisModel, AxisSimulation};
pub use params::{
    AsymmetricFriction, AxisEffects, AxisMechanism, AxisParams, CoulombFriction, OffsetForce,
    PositionRipple, ViscousFriction, AXIS_EFFECTS,
};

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
//! - [`controller`]: the sampled position controller of a closed loop (params `"controller"`);
//! - [`closed_loop`]: the axis simulated under that controller, following a reference;
//! - [`closed_loop_id`]: IDIM-IV and DIDIM, identification through the simulated closed loop;
//! - [`fit`]: least squares with standard errors (IDIM-LS);
//! - [`identify`]: IDIM-LS identification of a chosen set of effects;
//! - [`sensitivity`]: the derivative sensitivity that widens IDIM-LS's standard errors;
//! - [`diagnose`]: the ladder of models on measured data, judged on held-out records.

pub mod closed_loop;
pub mod closed_loop_id;
pub mod controller;
pub mod diagnose;
pub mod fit;
pub mod identify;
pub mod model;
pub mod params;
pub mod regressor;
pub mod sensitivity;
#[cfg(test)]
mod tests;

pub use closed_loop::{simulate_closed_loop, ClosedLoopOptions, ClosedLoopRun};
pub use controller::{Controller, ControllerKind};
pub use model::{simulate_axis, AxisModel, AxisSimulation};
pub use params::{
    AsymmetricFriction, AxisEffects, AxisMechanism, AxisParams, CoulombFriction, OffsetForce,
    PositionRipple, ViscousFriction, AXIS_EFFECTS,
};

//! The one small trait every mechanism kind implements, so that simulation (and the equation
//! error of identification and diagnosis) is shared code for all kinds.
//!
//! A mechanism reduced to one coordinate q (the crank angle theta of Eq. 35, or the position of
//! a direct-drive axis) obeys
//!
//! ```text
//! M(q) q_dd + (1/2) M'(q) q_d^2 + G(q) = Q_drive + Q_smooth(q, q_d) - Q_coulomb(q) sgn(q_d)
//! ```
//!
//! with `M(q)` the inertia, `G(q) = dV_g/dq` the gravity term, `Q_drive` the generalised force
//! the input commands, and every force applied to a point moving at `dx/dq` (the *lever*)
//! entering as `F dx/dq`. The Coulomb part is kept apart (capacities `Q_coulomb` for each
//! direction) so that the simulator can hold the mechanism by static friction
//! ([`mod@crate::simulate`]).
//!
//! Kinds: the slider-crank [`crate::Model`] (Eq. 35; lever `xB'(theta)`, gravity of the rod),
//! and the direct-drive axis [`crate::axis::AxisModel`] (constant `M`, lever 1, no gravity).

/// Everything at one position that the equation needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms {
    /// M(q), kg m^2 (rotary) or kg (prismatic), drive inertia included.
    pub inertia: f64,
    /// (1/2) M'(q), the coefficient of q_d^2.
    pub half_slope: f64,
    /// Gravity term dV_g/dq, N m or N.
    pub gravity: f64,
    /// Lever dx/dq of the point where the load forces act (slider B: xB'(theta), m/rad; an axis: 1).
    pub lever: f64,
    /// Coulomb capacity opposing motion with q_d > 0 (>= 0).
    pub coulomb_pos: f64,
    /// Coulomb capacity opposing motion with q_d < 0 (>= 0).
    pub coulomb_neg: f64,
}

impl Terms {
    /// The Coulomb generalised force for a mechanism sliding in `direction` (+1, -1; 0 at rest
    /// with sgn(0) = 0): `+coulomb_pos`, `-coulomb_neg` or 0.
    #[inline]
    pub fn coulomb(&self, direction: f64) -> f64 {
        if direction > 0.0 {
            self.coulomb_pos
        } else if direction < 0.0 {
            -self.coulomb_neg
        } else {
            0.0
        }
    }
}

/// A one-coordinate mechanism driven by one input channel.
pub trait Mechanism {
    /// What [`Mechanism::at`] computes once per position and the force terms reuse.
    type At: Copy;

    /// The position-dependent quantities at `q`.
    fn at(&self, q: f64) -> Self::At;

    /// Inertia, its half slope, gravity, lever and Coulomb capacities from [`Mechanism::at`].
    fn terms(&self, at: &Self::At) -> Terms;

    /// Generalised force the input commands for input value `input` (the slider-crank:
    /// `(1 + eps) Kt iq`, Eq. 19; an axis: the force or torque itself).
    fn drive(&self, input: f64) -> f64;

    /// Time constant, s, of a first-order lag between the commanded and the delivered drive,
    /// if any (the slider-crank's `current_lag`).
    fn drive_lag(&self) -> Option<f64> {
        None
    }

    /// The smooth part of the balance: `D = Q_drive + Q_smooth - (1/2) M' q_d^2 - G`, so that
    /// `M q_dd = D - Terms::coulomb(sgn q_d)` while the mechanism moves.
    fn smooth_force(&self, at: &Self::At, q: f64, qd: f64, drive: f64) -> f64;

    /// A function of q whose zeros are corners of the Coulomb capacity (the slider's dead
    /// centres); the integrator steps to them so that RK4 keeps its order. 1.0: none.
    fn kink(&self, _q: f64) -> f64 {
        1.0
    }

    /// The largest change of q one fixed integrator step may make and still resolve the
    /// position-dependent terms (None: no such limit). The slider-crank's inertia, gravity and
    /// lever are 2 pi-periodic in theta: a step turning more than 1 rad samples them too
    /// coarsely for RK4's error to mean anything (an exploding run passes here first).
    fn max_step_travel(&self) -> Option<f64> {
        None
    }

    /// q_dd while the mechanism slides in `direction` (+1, -1; 0 for sgn(0) = 0).
    #[inline]
    fn accel(&self, q: f64, qd: f64, drive: f64, direction: f64) -> f64 {
        let at = self.at(q);
        let t = self.terms(&at);
        (self.smooth_force(&at, q, qd, drive) - t.coulomb(direction)) / t.inertia
    }

    /// Residual of the equation, `M q_dd - D + Q_coulomb sgn(q_d)` (sgn(0) = 0), in the unit of
    /// the generalised force. Zero on an exact trajectory.
    #[inline]
    fn equation_residual(&self, q: f64, qd: f64, qdd: f64, drive: f64) -> f64 {
        let at = self.at(q);
        let t = self.terms(&at);
        let sgn = if qd > 0.0 {
            1.0
        } else if qd < 0.0 {
            -1.0
        } else {
            0.0
        };
        t.inertia * qdd - self.smooth_force(&at, q, qd, drive) + t.coulomb(sgn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Model, Params};

    /// The trait's provided equation is the slider-crank's own Eq. 35 (residual and
    /// acceleration), every effect on, in both directions and at rest.
    #[test]
    fn slider_crank_through_the_trait_is_eq35() {
        let mut p = Params::paper();
        p.effects = serde_json::from_str(
            r#"{"crank_viscous_damping": {"c_d": 3e-4}, "slider_coulomb_friction": {"f_c": 0.3},
                "motor_coulomb_friction": {"tau_c": 0.01}, "torque_ripple": {"a": 0.004, "k": 6, "psi": 0.2},
                "torque_constant_error": {"eps": 0.05}, "slider_spring": {"k_s": 20.0, "x0": 0.23}}"#,
        )
        .unwrap();
        let m = Model::new(&p).unwrap();
        for i in 0..500 {
            let th = -7.0 + 0.029 * i as f64;
            let w = [-12.0, 0.0, 9.0][i % 3];
            let (a, iq) = (30.0 - 0.1 * i as f64, 0.4 - 0.001 * i as f64);
            let direct = m.residual(th, w, a, m.commanded_torque(iq));
            let trait_ = m.equation_residual(th, w, a, m.drive(iq));
            assert!((direct - trait_).abs() < 1e-14, "theta {th}");
            let dir = w.signum() * (w != 0.0) as i32 as f64;
            let acc = m.acceleration(th, w, m.commanded_torque(iq), dir);
            assert_eq!(acc, m.accel(th, w, m.drive(iq), dir));
            let t = m.terms(&m.at(th));
            assert_eq!(t.lever, m.geometry().at(th).dx_b);
            assert_eq!(t.inertia, m.inertia(th));
        }
    }
}

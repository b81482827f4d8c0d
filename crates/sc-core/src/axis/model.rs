//! The direct-drive axis as a [`Mechanism`]: constant inertia, lever 1, no gravity,
//!
//! ```text
//! m q_dd = u - f_v q_d - f_0 - a sin(2 pi q / period + psi) - F_asym,v(q_d) - F_c(sgn q_d)
//! ```
//!
//! (the EMPS convention `u = m q_dd + f_v q_d + f_c sgn(q_d) + f_0`), simulated by the same
//! hybrid system as the slider-crank ([`crate::simulate::DriveSystem`]).

use std::f64::consts::TAU;

use nalgebra::SVector;

use super::params::AxisParams;
use crate::error::{ParamError, SimError};
use crate::input::Input;
use crate::integrate::{integrate, Stats, System};
use crate::mechanism::{Mechanism, Terms};
use crate::simulate::{CrankMode, DriveSystem, SimOptions};

/// A validated axis model.
#[derive(Debug, Clone)]
pub struct AxisModel {
    params: AxisParams,
}

impl AxisModel {
    /// Validate the parameters and build the model.
    pub fn new(params: &AxisParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(AxisModel {
            params: params.clone(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &AxisParams {
        &self.params
    }

    /// Direction-dependent viscous force, N: `f_v q_d` plus the asymmetric part.
    #[inline]
    fn viscous(&self, qd: f64) -> f64 {
        let fx = &self.params.effects;
        let mut f = fx.viscous_friction.map_or(0.0, |e| e.f_v) * qd;
        if let Some(e) = fx.asymmetric_friction {
            f += if qd > 0.0 { e.f_v_pos } else { e.f_v_neg } * qd;
        }
        f
    }

    /// Position-only conservative force, N: `f_0 + a sin(2 pi q / period + psi)`.
    #[inline]
    fn position_force(&self, q: f64) -> f64 {
        let fx = &self.params.effects;
        let mut f = fx.offset_force.map_or(0.0, |e| e.f_0);
        if let Some(e) = fx.position_ripple {
            f += e.a * (TAU * q / e.period + e.psi).sin();
        }
        f
    }

    /// Kinetic energy (1/2) m q_d^2, J.
    pub fn kinetic_energy(&self, qd: f64) -> f64 {
        0.5 * self.params.mechanism.m * qd * qd
    }

    /// Potential of the position-only forces, J: `f_0 q - a period/(2 pi) cos(2 pi q/period + psi)`,
    /// so that `dV/dq = f_0 + a sin(...)`.
    pub fn potential_energy(&self, q: f64) -> f64 {
        let fx = &self.params.effects;
        let mut v = fx.offset_force.map_or(0.0, |e| e.f_0) * q;
        if let Some(e) = fx.position_ripple {
            v -= e.a * e.period / TAU * (TAU * q / e.period + e.psi).cos();
        }
        v
    }

    /// Power of the non-conservative forces, W: `u q_d - F_viscous q_d - F_c |q_d|`. Along a
    /// trajectory `d(T + V)/dt` equals this (the work-energy balance).
    pub fn power(&self, qd: f64, u: f64) -> f64 {
        let t = self.terms(&0.0);
        let coulomb = if qd > 0.0 {
            t.coulomb_pos
        } else {
            t.coulomb_neg
        };
        u * qd - self.viscous(qd) * qd - coulomb * qd.abs()
    }
}

impl Mechanism for AxisModel {
    type At = f64;

    #[inline]
    fn at(&self, q: f64) -> f64 {
        q
    }

    #[inline]
    fn terms(&self, _q: &f64) -> Terms {
        let fx = &self.params.effects;
        let f_c = fx.coulomb_friction.map_or(0.0, |e| e.f_c);
        let (pos, neg) = fx
            .asymmetric_friction
            .map_or((0.0, 0.0), |e| (e.f_c_pos, e.f_c_neg));
        Terms {
            inertia: self.params.mechanism.m,
            half_slope: 0.0,
            gravity: 0.0,
            lever: 1.0,
            coulomb_pos: f_c + pos,
            coulomb_neg: f_c + neg,
        }
    }

    #[inline]
    fn drive(&self, u: f64) -> f64 {
        u
    }

    #[inline]
    fn smooth_force(&self, at: &f64, _position: f64, qd: f64, drive: f64) -> f64 {
        drive - self.viscous(qd) - self.position_force(*at)
    }
}

/// A simulated axis record.
#[derive(Debug, Clone)]
pub struct AxisSimulation {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Position, m.
    pub q: Vec<f64>,
    /// Velocity, m/s.
    pub qd: Vec<f64>,
    /// Acceleration (right-continuous), m/s^2.
    pub qdd: Vec<f64>,
    /// The drive force at each sample, N.
    pub u: Vec<f64>,
    /// Friction mode from each sample on.
    pub modes: Vec<CrankMode>,
    /// Integrator statistics.
    pub stats: Stats,
}

/// Simulate the axis under the force profile `force` (N; an [`Input`], whose values are read
/// as force) at the sample times of `opts`, from `q = opts.theta0` (m), `q_d = opts.omega0` (m/s).
///
/// ```
/// use sc_core::axis::{simulate_axis, AxisModel, AxisParams};
/// use sc_core::{Input, SimOptions};
/// // m q_dd + f_v q_d = u from rest: q_d -> u / f_v with time constant m / f_v.
/// let mut p = AxisParams::inertia_only(2.0);
/// p.effects.viscous_friction = Some(sc_core::axis::ViscousFriction { f_v: 4.0 });
/// let model = AxisModel::new(&p).unwrap();
/// let opts = SimOptions { t_end: 1.0, dt: 1e-3, ..SimOptions::default() };
/// let sim = simulate_axis(&model, &Input::constant(8.0), &opts).unwrap();
/// let exact = 2.0 * (1.0 - (-2.0_f64).exp());
/// assert!((sim.qd.last().unwrap() - exact).abs() < 1e-9);
/// ```
pub fn simulate_axis(
    model: &AxisModel,
    force: &Input,
    opts: &SimOptions,
) -> Result<AxisSimulation, SimError> {
    let times = opts.sample_times()?;
    let sys = DriveSystem::new(model, force);
    let y0 = SVector::from([opts.theta0, opts.omega0, 0.0]);
    let sol = integrate(&sys, &times, y0, opts.method)?;
    let n = times.len();
    let mut out = AxisSimulation {
        t: times,
        q: Vec::with_capacity(n),
        qd: Vec::with_capacity(n),
        qdd: Vec::with_capacity(n),
        u: Vec::with_capacity(n),
        modes: sol.modes.clone(),
        stats: sol.stats,
    };
    for (k, (y, mode)) in sol.states.iter().zip(&sol.modes).enumerate() {
        let t = out.t[k];
        let f = sys.derivative(t, y, *mode);
        out.q.push(y[0]);
        out.qd.push(y[1] + 0.0);
        out.qdd.push(f[1]);
        out.u.push(force.iq(t));
    }
    Ok(out)
}

//! Simulation of the slider-crank (Eq. 35 with effects) as a hybrid [`System`], sampled into a
//! [`Trace`].
//!
//! State `y = (theta, theta_dot, tau)`: crank angle (rad), speed (rad/s) and, with the
//! `current_lag` effect, the delivered motor torque (N m; otherwise unused and constant).
//!
//! Friction. Every Coulomb term acts as the torque `-capacity(theta) sgn(theta_dot)` (see
//! [`crate::dynamics`]). While the crank turns, the mode fixes that sign (`Forward`, `Backward`)
//! and the event `theta_dot = 0` is located exactly. There the crank stops, and with the smooth
//! torque `D` (motor, gravity, springs, loads; at `theta_dot = 0`) it
//! - stays `Stuck` (static friction, `theta_dot = 0` held) while `|D| <= capacity`;
//! - otherwise slides off in the direction of `D`, with `M theta_dd = D - capacity sgn(D)`.
//!
//! A stuck crank is released at the located instant where `|D|` reaches the capacity (a
//! continuous input), or at an input discontinuity. This replaces the paper's `sgn(0) = 0`, which
//! would let the crank creep under any torque below the friction capacity. Dead centres of the
//! slider (`sin theta = 0`, where `|xB'|` has a corner) are step boundaries, so RK4 keeps its
//! fourth order across them.

use nalgebra::SVector;

use crate::dynamics::{Model, SliderFrictionReading};
use crate::error::SimError;
use crate::input::Input;
use crate::integrate::{integrate, Method, Stats, System};
use crate::mechanism::{Mechanism, Terms};
use crate::params::Params;
use crate::trace::Trace;

/// Friction mode of the crank (or of any [`Mechanism`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrankMode {
    /// Turning with theta_dot > 0 (Coulomb sign +1).
    Forward,
    /// Turning with theta_dot < 0 (Coulomb sign -1).
    Backward,
    /// Held by static friction: theta_dot = 0 while |D| <= capacity.
    Stuck,
}

impl CrankMode {
    fn sign(self) -> f64 {
        match self {
            CrankMode::Forward => 1.0,
            CrankMode::Backward => -1.0,
            CrankMode::Stuck => 0.0,
        }
    }
}

/// A mechanism driven by an input profile: a hybrid ODE system, the same code for every
/// [`Mechanism`] kind.
pub struct DriveSystem<'a, M: Mechanism> {
    model: &'a M,
    input: &'a Input,
    lag: Option<f64>,
}

/// The slider-crank driven by an input current profile.
pub type CrankSystem<'a> = DriveSystem<'a, Model>;

impl<'a, M: Mechanism> DriveSystem<'a, M> {
    /// Couple a model to an input.
    pub fn new(model: &'a M, input: &'a Input) -> Self {
        DriveSystem {
            model,
            input,
            lag: model.drive_lag(),
        }
    }

    /// Delivered drive (motor torque, or the axis force) at `t` for state `y`.
    #[inline]
    pub fn motor_torque(&self, t: f64, y: &SVector<f64, 3>) -> f64 {
        match self.lag {
            Some(_) => y[2],
            None => self.model.drive(self.input.iq(t)),
        }
    }

    /// Smooth force D and the Coulomb capacities at rest (q_dot = 0).
    fn rest_balance(&self, t: f64, y: &SVector<f64, 3>) -> (f64, Terms) {
        let at = self.model.at(y[0]);
        let d = self
            .model
            .smooth_force(&at, y[0], 0.0, self.motor_torque(t, y));
        (d, self.model.terms(&at))
    }

    /// The mode at rest: stuck within the friction capacity, else sliding off.
    fn rest_mode(&self, t: f64, y: &SVector<f64, 3>) -> CrankMode {
        let (d, terms) = self.rest_balance(t, y);
        // Strictly inside the capacity: consistent with the Stuck guard, which fires at
        // |D| >= cap (1 + 1e-12), so a located release always releases.
        if d.abs() < capacity_towards(d, &terms) * (1.0 + 1e-12) {
            CrankMode::Stuck
        } else if d > 0.0 {
            CrankMode::Forward
        } else {
            CrankMode::Backward
        }
    }
}

/// The static-friction capacity that holds against a smooth force `d` at rest.
#[inline]
fn capacity_towards(d: f64, terms: &Terms) -> f64 {
    if d > 0.0 {
        terms.coulomb_pos
    } else {
        terms.coulomb_neg
    }
}

impl<M: Mechanism> System<3> for DriveSystem<'_, M> {
    type Mode = CrankMode;

    fn initial_mode(&self, t: f64, y: &SVector<f64, 3>) -> CrankMode {
        if y[1] > 0.0 {
            CrankMode::Forward
        } else if y[1] < 0.0 {
            CrankMode::Backward
        } else {
            self.rest_mode(t, y)
        }
    }

    #[inline]
    fn derivative(&self, t: f64, y: &SVector<f64, 3>, mode: CrankMode) -> SVector<f64, 3> {
        let tau = self.motor_torque(t, y);
        let tau_dot = match self.lag {
            Some(t_c) => (self.model.drive(self.input.iq(t)) - y[2]) / t_c,
            None => 0.0,
        };
        match mode {
            CrankMode::Stuck => SVector::from([0.0, 0.0, tau_dot]),
            _ => SVector::from([
                y[1],
                self.model.accel(y[0], y[1], tau, mode.sign()),
                tau_dot,
            ]),
        }
    }

    fn guard(&self, t: f64, y: &SVector<f64, 3>, mode: CrankMode) -> f64 {
        match mode {
            CrankMode::Forward => y[1],
            CrankMode::Backward => -y[1],
            CrankMode::Stuck => {
                let (d, terms) = self.rest_balance(t, y);
                capacity_towards(d, &terms) * (1.0 + 1e-12) - d.abs()
            }
        }
    }

    fn switch(
        &self,
        t: f64,
        y: &SVector<f64, 3>,
        _mode: CrankMode,
    ) -> (SVector<f64, 3>, CrankMode) {
        let rest = SVector::from([y[0], 0.0, y[2]]);
        (rest, self.rest_mode(t, &rest))
    }

    fn kink(&self, y: &SVector<f64, 3>) -> f64 {
        self.model.kink(y[0])
    }

    fn unresolved(&self, h: f64, y0: &SVector<f64, 3>, y1: &SVector<f64, 3>) -> Option<String> {
        let max = self.model.max_step_travel()?;
        let travel = (y1[0] - y0[0]).abs();
        // A non-finite step is unresolved too.
        (travel > max || !travel.is_finite()).then(|| {
            format!(
                "the crank turned {travel:.3e} rad in one step of {h:.3e} s (speed {:.3e} rad/s \
                 at the step's start), more than the {max} rad a step can resolve",
                y0[1]
            )
        })
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.input.next_breakpoint(t)
    }
}

/// Options of a simulation run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// End time, s (samples at k dt for k = 0..=t_end/dt).
    pub t_end: f64,
    /// Sample period, s (also the RK4 step unless `steps_per_sample` > 1).
    pub dt: f64,
    /// Integrator.
    pub method: Method,
    /// Initial crank angle, rad.
    pub theta0: f64,
    /// Initial crank speed, rad/s.
    pub omega0: f64,
    /// How `load.f_b` is read (Coulomb friction by default).
    pub friction: SliderFrictionReading,
    /// Delivered motor torque at t = 0 under `current_lag`, N m (docs/formats.md#effect-catalogue: 0; a run that
    /// starts mid-record, e.g. on held-out data, starts from the lagged torque there).
    pub torque0: f64,
}

impl Default for SimOptions {
    /// The paper's Sec. 5.2 run: 2 s at 1 ms with RK4, from rest at theta = 0.
    fn default() -> Self {
        SimOptions {
            t_end: 2.0,
            dt: 1e-3,
            method: Method::RK4,
            theta0: 0.0,
            omega0: 0.0,
            friction: SliderFrictionReading::Coulomb,
            torque0: 0.0,
        }
    }
}

/// Largest number of samples a run may produce.
pub const MAX_SAMPLES: usize = 100_000_000;

impl SimOptions {
    /// Check every option without running anything; returns the number of samples.
    pub fn validate(&self) -> Result<usize, SimError> {
        let bad = |option, value, reason| {
            Err(SimError::Option {
                option,
                value,
                reason,
            })
        };
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return bad("t_end", self.t_end, "must be a positive number of seconds");
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad("dt", self.dt, "must be a positive number of seconds");
        }
        if self.dt > self.t_end {
            return bad("dt", self.dt, "must not exceed t_end");
        }
        for (option, v) in [
            ("theta0", self.theta0),
            ("omega0", self.omega0),
            ("torque0", self.torque0),
        ] {
            if !v.is_finite() {
                return bad(option, v, "must be finite");
            }
        }
        let n = (self.t_end / self.dt + 1e-9).floor();
        if n >= MAX_SAMPLES as f64 {
            return bad(
                "dt",
                self.dt,
                "gives more than 1e8 samples; use a larger dt",
            );
        }
        self.method.validate()?;
        Ok(n as usize + 1)
    }

    /// The sample times k dt, k = 0..=floor(t_end/dt) (to within 1e-9 dt of t_end).
    pub fn sample_times(&self) -> Result<Vec<f64>, SimError> {
        let n = self.validate()?;
        Ok((0..n).map(|k| k as f64 * self.dt).collect())
    }
}

/// A simulated trace and the integrator's statistics.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The trace, with every channel (omega, alpha, x_b, v_b) present.
    pub trace: Trace,
    /// The friction mode from each sample on.
    pub modes: Vec<CrankMode>,
    /// Integrator statistics.
    pub stats: Stats,
}

/// Simulate the slider-crank with parameters `params` under the current profile `input`.
///
/// `alpha` in the trace is the model's acceleration at each sample, right-continuous (after
/// any input step or friction event at that instant). `theta` is what the encoder reads: the
/// mechanical angle plus `params.theta_offset` (`opts.theta0` is the mechanical start; the
/// slider's `x_b`, `v_b` follow the mechanical angle).
pub fn simulate(params: &Params, input: &Input, opts: &SimOptions) -> Result<Simulation, SimError> {
    let model = Model::new(params)?.with_friction_reading(opts.friction);
    let mut sim = simulate_model(&model, input, opts)?;
    if params.theta_offset != 0.0 {
        sim.trace
            .theta
            .iter_mut()
            .for_each(|t| *t = params.encoder_reading(*t));
    }
    Ok(sim)
}

/// The states (theta rad, omega rad/s, delivered torque N m) of `model` at the sample times of
/// `opts`, without the derived channels of a [`Trace`]: what an output-error criterion needs,
/// at about two thirds of the cost of [`simulate_model`].
pub fn sample_states(
    model: &Model,
    input: &Input,
    opts: &SimOptions,
) -> Result<Vec<SVector<f64, 3>>, SimError> {
    let times = opts.sample_times()?;
    let sys = CrankSystem::new(model, input);
    let y0 = SVector::from([opts.theta0, opts.omega0, opts.torque0]);
    Ok(integrate(&sys, &times, y0, opts.method)?.states)
}

/// [`simulate`] for an already built model.
pub fn simulate_model(
    model: &Model,
    input: &Input,
    opts: &SimOptions,
) -> Result<Simulation, SimError> {
    let times = opts.sample_times()?;
    let sys = CrankSystem::new(model, input);
    let y0 = SVector::from([opts.theta0, opts.omega0, opts.torque0]);
    let sol = integrate(&sys, &times, y0, opts.method)?;
    let n = times.len();
    let mut tr = Trace {
        t: times,
        theta: Vec::with_capacity(n),
        omega: Some(Vec::with_capacity(n)),
        alpha: Some(Vec::with_capacity(n)),
        iq: Vec::with_capacity(n),
        x_b: Some(Vec::with_capacity(n)),
        v_b: Some(Vec::with_capacity(n)),
    };
    let geo = model.geometry();
    for (k, (y, mode)) in sol.states.iter().zip(&sol.modes).enumerate() {
        let t = tr.t[k];
        let kin = geo.at(y[0]);
        let f = sys.derivative(t, y, *mode);
        tr.theta.push(y[0]);
        push(&mut tr.omega, y[1]);
        push(&mut tr.alpha, f[1]);
        tr.iq.push(input.iq(t));
        push(&mut tr.x_b, kin.x_b);
        push(&mut tr.v_b, kin.dx_b * y[1] + 0.0); // + 0.0: no "-0" at rest
    }
    Ok(Simulation {
        trace: tr,
        modes: sol.modes,
        stats: sol.stats,
    })
}

fn push(col: &mut Option<Vec<f64>>, v: f64) {
    if let Some(c) = col {
        c.push(v);
    }
}

//! ODE integration behind a small [`System`] trait: the paper's fixed-step classical RK4 and an
//! adaptive embedded Dormand-Prince 5(4) pair, both with event location for hybrid systems
//! (friction stick/slip) and step boundaries at input discontinuities and at kinks of the
//! right-hand side. Both report [`Stats`].
//!
//! A hybrid system has a discrete `Mode` (for the crank: sliding forward, sliding backward, or
//! stuck). The mode is valid while [`System::guard`] is non-negative; when a step takes it below
//! zero, the integrator locates the crossing to round-off (Illinois regula falsi on the step
//! length), stops there, and asks [`System::switch`] for the new state and mode. Sign changes of
//! [`System::kink`] are located the same way but change no mode: they only stop the step so that
//! no step straddles a corner of the right-hand side, which keeps RK4 fourth-order across the
//! slider's dead centres.
//!
//! ```
//! use nalgebra::SVector;
//! use sc_core::integrate::{integrate, Method, System};
//!
//! /// y' = -y, y(0) = 1.
//! struct Decay;
//! impl System<1> for Decay {
//!     type Mode = ();
//!     fn initial_mode(&self, _: f64, _: &SVector<f64, 1>) {}
//!     fn derivative(&self, _: f64, y: &SVector<f64, 1>, _: ()) -> SVector<f64, 1> { -y }
//! }
//! let times: Vec<f64> = (0..=10).map(|k| k as f64 * 0.1).collect();
//! let out = integrate(&Decay, &times, SVector::from([1.0]), Method::adaptive(1e-10)).unwrap();
//! assert!((out.states[10][0] - (-1.0f64).exp()).abs() < 1e-9);
//! ```

pub mod budget;
mod dopri;
mod rk4;

use nalgebra::SVector;
use std::fmt::Debug;

use crate::error::SimError;

/// A (possibly hybrid) ODE system y' = f(t, y, mode) with N states.
pub trait System<const N: usize> {
    /// Discrete mode of a hybrid system (`()` for a plain ODE).
    type Mode: Copy + PartialEq + Debug;

    /// The mode at the start of integration (or after a discontinuity of the input).
    fn initial_mode(&self, t: f64, y: &SVector<f64, N>) -> Self::Mode;

    /// The right-hand side f(t, y, mode).
    fn derivative(&self, t: f64, y: &SVector<f64, N>, mode: Self::Mode) -> SVector<f64, N>;

    /// Non-negative while `mode` stays valid; a crossing below zero is an event.
    fn guard(&self, _t: f64, _y: &SVector<f64, N>, _mode: Self::Mode) -> f64 {
        1.0
    }

    /// At a located event (guard zero) or when the guard is negative at a step start (after an
    /// input discontinuity): the projected state and the new mode.
    fn switch(
        &self,
        t: f64,
        y: &SVector<f64, N>,
        _mode: Self::Mode,
    ) -> (SVector<f64, N>, Self::Mode) {
        (*y, self.initial_mode(t, y))
    }

    /// A function whose sign changes mark corners of the right-hand side (step boundaries only).
    fn kink(&self, _y: &SVector<f64, N>) -> f64 {
        1.0
    }

    /// Why a fixed step of length `h` from `y0` to `y1` cannot resolve the motion, if it
    /// cannot (checked on every fixed RK4 step; an adaptive step controls its own error).
    /// Without this check, an unstable fixed-step run returns huge finite nonsense.
    fn unresolved(&self, _h: f64, _y0: &SVector<f64, N>, _y1: &SVector<f64, N>) -> Option<String> {
        None
    }

    /// The first discontinuity of the forcing strictly after `t`, if any.
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// The integration method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Classical fixed-step RK4 (the paper's). The step is the sample period divided by
    /// `steps_per_sample`, shortened where a step would cross an event, kink or breakpoint.
    Rk4 {
        /// RK4 steps per output sample (1 = the paper's: step = sample period).
        steps_per_sample: u32,
    },
    /// Adaptive Dormand-Prince 5(4) with error control, for reference runs.
    Adaptive {
        /// Relative tolerance per step.
        rtol: f64,
        /// Absolute tolerance per step (in the state's units).
        atol: f64,
    },
}

impl Method {
    /// The paper's RK4: one step per sample.
    pub const RK4: Method = Method::Rk4 {
        steps_per_sample: 1,
    };

    /// Adaptive Dormand-Prince with `rtol` and `atol = rtol * 1e-2`.
    pub fn adaptive(rtol: f64) -> Method {
        Method::Adaptive {
            rtol,
            atol: rtol * 1e-2,
        }
    }

    /// Check the tolerances and step counts.
    pub fn validate(&self) -> Result<(), SimError> {
        match *self {
            Method::Rk4 {
                steps_per_sample: 0,
            } => Err(SimError::Option {
                option: "steps_per_sample",
                value: 0.0,
                reason: "must be at least 1",
            }),
            Method::Adaptive { rtol, .. } if !(rtol > 0.0 && rtol < 1.0) => Err(SimError::Option {
                option: "rtol",
                value: rtol,
                reason: "must be in (0, 1)",
            }),
            Method::Adaptive { atol, .. } if !(atol > 0.0 && atol.is_finite()) => {
                Err(SimError::Option {
                    option: "atol",
                    value: atol,
                    reason: "must be positive",
                })
            }
            _ => Ok(()),
        }
    }
}

/// What the integrator did.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive only).
    pub rejected: u64,
    /// Right-hand side evaluations, including those of event location.
    pub evaluations: u64,
    /// Mode switches (friction events: stop, stick, release, reversal).
    pub events: u64,
    /// Located kinks (slider dead centres).
    pub kinks: u64,
    /// Input discontinuities stepped onto exactly.
    pub breakpoints: u64,
    /// Smallest accepted step, s (events excluded).
    pub h_min: f64,
    /// Largest accepted step, s.
    pub h_max: f64,
}

/// States and modes at the requested times.
#[derive(Debug, Clone)]
pub struct Solution<const N: usize, M> {
    /// The state at each requested time.
    pub states: Vec<SVector<f64, N>>,
    /// The mode in force from each requested time on.
    pub modes: Vec<M>,
    /// Statistics.
    pub stats: Stats,
}

/// One step of a method: the new state and, for embedded pairs, the scaled error norm.
/// Stage times are capped at `t_cap`: a step that ends on an input discontinuity evaluates its
/// last stages just before it, so it sees the left value of the right-continuous input.
pub(crate) trait Stepper<const N: usize> {
    /// Right-hand side evaluations per step.
    const STAGES: u64;
    fn step<S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        y: &SVector<f64, N>,
        h: f64,
        t_cap: f64,
        mode: S::Mode,
    ) -> (SVector<f64, N>, f64);
}

/// Integrate `sys` from `times[0]` (state `y0`) and return the state at every time in `times`
/// (strictly increasing).
pub fn integrate<S: System<N>, const N: usize>(
    sys: &S,
    times: &[f64],
    y0: SVector<f64, N>,
    method: Method,
) -> Result<Solution<N, S::Mode>, SimError> {
    method.validate()?;
    match method {
        Method::Rk4 { steps_per_sample } => {
            drive(sys, times, y0, &rk4::Rk4, Control::Fixed(steps_per_sample))
        }
        Method::Adaptive { rtol, atol } => drive(
            sys,
            times,
            y0,
            &dopri::DormandPrince { rtol, atol },
            Control::Adaptive,
        ),
    }
}

#[derive(Clone, Copy)]
enum Control {
    Fixed(u32),
    Adaptive,
}

/// Resolve the mode at a point where the guard may be negative (start, after a breakpoint).
fn resolve<S: System<N>, const N: usize>(
    sys: &S,
    t: f64,
    y: &mut SVector<f64, N>,
    mode: &mut S::Mode,
    stats: &mut Stats,
) {
    for _ in 0..4 {
        if sys.guard(t, y, *mode) >= 0.0 {
            return;
        }
        let (y1, m1) = sys.switch(t, y, *mode);
        *y = y1;
        if m1 != *mode {
            stats.events += 1;
        }
        *mode = m1;
    }
}

fn drive<S: System<N>, St: Stepper<N>, const N: usize>(
    sys: &S,
    times: &[f64],
    y0: SVector<f64, N>,
    stepper: &St,
    control: Control,
) -> Result<Solution<N, S::Mode>, SimError> {
    let mut stats = Stats {
        h_min: f64::INFINITY,
        ..Stats::default()
    };
    let mut states = Vec::with_capacity(times.len());
    let mut modes = Vec::with_capacity(times.len());
    let Some(&t0) = times.first() else {
        return Ok(Solution {
            states,
            modes,
            stats,
        });
    };
    let mut t = t0;
    let mut y = y0;
    let mut mode = sys.initial_mode(t, &y);
    resolve(sys, t, &mut y, &mut mode, &mut stats);
    states.push(y);
    modes.push(mode);
    // Adaptive: the controller's proposal, kept across clipped steps.
    let mut h_next = match control {
        Control::Fixed(_) => 0.0,
        Control::Adaptive => initial_step(times),
    };
    // Events at one instant in a row (a guard against chattering).
    let mut same_instant = 0u32;
    let substeps = match control {
        Control::Fixed(n) => n,
        Control::Adaptive => 1,
    };
    let max_steps = budget::max_steps(times.len(), substeps);
    let t_end = times[times.len() - 1];
    for w in times.windows(2) {
        let (t_prev, t_target) = (w[0], w[1]);
        let h_fixed = match control {
            Control::Fixed(n) => (t_target - t_prev) / n as f64,
            Control::Adaptive => 0.0,
        };
        while t < t_target {
            if stats.steps >= max_steps || stats.evaluations >= budget::max_evaluations(max_steps) {
                return Err(budget::exceeded(&stats, max_steps, t, t0, t_end));
            }
            if crate::cancel::requested() {
                return Err(SimError::Interrupted { t });
            }
            let bp = sys.next_breakpoint(t).filter(|&b| b <= t_target);
            let t_stop = bp.unwrap_or(t_target);
            let t_cap = if bp.is_some() {
                t_stop.next_down()
            } else {
                f64::INFINITY
            };
            // Propose a step.
            let (h, y1) = match control {
                Control::Fixed(_) => {
                    // Land exactly on t_stop when the remaining gap is within round-off of h.
                    let h = if t + h_fixed * (1.0 + 1e-9) >= t_stop {
                        t_stop - t
                    } else {
                        h_fixed
                    };
                    let (y1, _) = stepper.step(sys, t, &y, h, t_cap, mode);
                    stats.evaluations += St::STAGES;
                    if let Some(cause) = sys.unresolved(h, &y, &y1) {
                        return Err(SimError::Unresolved { t, h, cause });
                    }
                    (h, y1)
                }
                Control::Adaptive => {
                    let mut h = h_next.min(t_stop - t);
                    loop {
                        let (y1, err) = stepper.step(sys, t, &y, h, t_cap, mode);
                        stats.evaluations += St::STAGES;
                        let factor = if err == 0.0 {
                            5.0
                        } else {
                            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                        };
                        if err <= 1.0 && y1.iter().all(|v| v.is_finite()) {
                            // Keep the proposal when the step was only clipped.
                            if h < h_next {
                                h_next = h_next.max(h * factor).min(h_next * 5.0);
                            } else {
                                h_next = h * factor;
                            }
                            break (h, y1);
                        }
                        stats.rejected += 1;
                        h *= if err.is_finite() {
                            factor.min(0.9)
                        } else {
                            0.25
                        };
                        h_next = h;
                        if h < 1e-14 * t.abs().max(1.0) {
                            return Err(SimError::StepUnderflow { t, h });
                        }
                    }
                }
            };
            if !y1.iter().all(|v| v.is_finite()) {
                return Err(SimError::NonFinite { t: t + h });
            }
            // Events inside the step?
            let g0 = sys.guard(t, &y, mode);
            let g1 = sys.guard(t + h, &y1, mode);
            let k0 = sys.kink(&y);
            let k1 = sys.kink(&y1);
            let guard_hit = g1 < 0.0;
            let kink_hit = k0 * k1 < 0.0;
            if guard_hit || kink_hit {
                let mut trials = 0u64;
                let tau_g = if guard_hit {
                    locate(
                        |tau| {
                            let (yt, _) = stepper.step(sys, t, &y, tau, t_cap, mode);
                            trials += 1;
                            sys.guard(t + tau, &yt, mode)
                        },
                        t,
                        h,
                        g0.max(0.0),
                        g1,
                    )
                } else {
                    f64::INFINITY
                };
                let tau_k = if kink_hit {
                    locate(
                        |tau| {
                            let (yt, _) = stepper.step(sys, t, &y, tau, t_cap, mode);
                            trials += 1;
                            sys.kink(&yt) * k0.signum()
                        },
                        t,
                        h,
                        k0.abs(),
                        k1 * k0.signum(),
                    )
                } else {
                    f64::INFINITY
                };
                stats.evaluations += trials * St::STAGES;
                let tau = tau_g.min(tau_k);
                let (ye, _) = stepper.step(sys, t, &y, tau, t_cap, mode);
                stats.evaluations += St::STAGES;
                t += tau;
                y = ye;
                stats.steps += 1;
                if tau_g <= tau_k {
                    let (ys, ms) = sys.switch(t, &y, mode);
                    if ms != mode {
                        stats.events += 1;
                    }
                    y = ys;
                    mode = ms;
                    // Within the search's own resolution of the step's start.
                    let instant = (16.0 * f64::EPSILON * t.abs().max(1.0))
                        .max(2.0 * EVENT_TIME_TOLERANCE * h);
                    same_instant = if tau <= instant { same_instant + 1 } else { 0 };
                    if same_instant > 16 {
                        return Err(SimError::Chattering { t });
                    }
                } else {
                    stats.kinks += 1;
                }
                continue;
            }
            stats.steps += 1;
            stats.h_min = stats.h_min.min(h);
            stats.h_max = stats.h_max.max(h);
            if h >= t_stop - t {
                t = t_stop;
                y = y1;
                if bp == Some(t_stop) {
                    stats.breakpoints += 1;
                    resolve(sys, t, &mut y, &mut mode, &mut stats);
                }
            } else {
                t += h;
                y = y1;
            }
        }
        states.push(y);
        modes.push(mode);
    }
    if stats.h_min == f64::INFINITY {
        stats.h_min = 0.0;
    }
    Ok(Solution {
        states,
        modes,
        stats,
    })
}

fn initial_step(times: &[f64]) -> f64 {
    let span = times.last().unwrap_or(&0.0) - times.first().unwrap_or(&0.0);
    (span * 1e-4).clamp(1e-9, 1e-3)
}

/// Find the smallest tau in (0, h] where f crosses below zero, given f(0) = f0 >= 0 and
/// f(h) = f1 < 0: regula falsi with the Anderson-Björck scaling of the end that stays (it
/// keeps the superlinear convergence where plain regula falsi stalls, and converges faster
/// than the Illinois halving). Returns a tau with f(tau) <= 0. The search stops once the
/// bracket is below the larger of the spacing of f64 at the event's time `t + tau` (no finer
/// tau changes the instant the integrator records; a search to the round-off of tau itself
/// costs up to 200 trials for an event at the step's start, the usual case after a
/// stick-slip switch) and [`EVENT_TIME_TOLERANCE`] of the step.
fn locate(mut f: impl FnMut(f64) -> f64, t: f64, h: f64, f0: f64, f1: f64) -> f64 {
    let (mut a, mut fa) = (0.0, f0);
    let (mut b, mut fb) = (h, f1);
    let mut side = 0i8;
    let floor = EVENT_TIME_TOLERANCE * h;
    for _ in 0..200 {
        if b - a
            <= (4.0 * f64::EPSILON * (t.abs() + b))
                .max(floor)
                .max(f64::MIN_POSITIVE)
        {
            break;
        }
        let mut c = if fa - fb > 0.0 {
            b - fb * (b - a) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        // Anderson-Björck: when the same end moves twice in a row, scale the value kept at
        // the other end by 1 - fc / f(old end), or by 1/2 where that is not positive.
        let scale = |f_old: f64| {
            let m = 1.0 - fc / f_old;
            if m > 0.0 {
                m
            } else {
                0.5
            }
        };
        if fc <= 0.0 {
            if side == -1 {
                fa *= scale(fb);
            }
            b = c;
            fb = fc;
            side = -1;
        } else {
            if side == 1 {
                fb *= scale(fa);
            }
            a = c;
            fa = fc;
            side = 1;
        }
    }
    b
}

/// Events and kinks are located to this fraction of the step (or to the round-off of their
/// time, if coarser): a located time off by δ moves the state by about δ² times the
/// acceleration for a velocity zero, and by δ times the jump in the derivative otherwise,
/// far below RK4's own error at any step this fraction allows.
pub const EVENT_TIME_TOLERANCE: f64 = 1e-12;

#[cfg(test)]
mod tests;

//! Closed-loop simulation of an axis under its sampled position controller (issue 17), the way
//! the EMPS rig runs: at each sample `t_k` the controller reads the position, computes the
//! force ([`super::controller::ControlLaw`]) and holds it until `t_{k+1}`; between samples the
//! axis moves under the held force by the shared hybrid simulator
//! ([`crate::simulate::DriveSystem`], static friction included).
//!
//! A known signal can be added to the controller's output at the drive (`added_drive`, in the
//! controller's drive units). The EMPS validation record's `pulses` column is such a signal:
//! its logged force minus the controller law's force is 35.6 N per unit of `pulses` (0 or 5),
//! close to the drive gain of 35.15 N/V, so the pulses are volts added to the control voltage,
//! and the logged force includes them (measured in `tests/axis_closed_loop.rs`).

use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::controller::{ControlLaw, Controller};
use super::model::AxisModel;
use crate::error::SimError;
use crate::input::Input;
use crate::integrate::{integrate, Method, Stats};
use crate::measure::gauss;
use crate::simulate::{CrankMode, DriveSystem};

/// Options of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoopOptions<'a> {
    /// Initial position, m (the record's first measured position, typically).
    pub q0: f64,
    /// Initial velocity, m/s. The controller's positions before the first sample are taken
    /// on the line through `q0` at this speed, so that its velocity estimate starts at `qd0`.
    pub qd0: f64,
    /// Integrator between samples.
    pub method: Method,
    /// A known signal added to the controller's output at each sample, in the controller's
    /// drive units (the force is `gain` times it; EMPS: the validation record's `pulses`, V);
    /// none when absent.
    pub added_drive: Option<&'a [f64]>,
    /// Standard deviation of Gaussian noise on the position the controller reads, m (0: none).
    /// The noise enters the loop: the force responds to it, as on a real rig.
    pub sensor_noise: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for ClosedLoopOptions<'_> {
    fn default() -> Self {
        ClosedLoopOptions {
            q0: 0.0,
            qd0: 0.0,
            method: Method::RK4,
            added_drive: None,
            sensor_noise: 0.0,
            seed: 0,
        }
    }
}

/// A simulated closed-loop record.
#[derive(Debug, Clone)]
pub struct ClosedLoopRun {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// True position at each sample, m.
    pub q: Vec<f64>,
    /// The position the controller read (rounded, with sensor noise), m: the "measured" q.
    pub q_read: Vec<f64>,
    /// True velocity, m/s.
    pub qd: Vec<f64>,
    /// The drive force from each sample on, N: the controller's, plus the added drive's.
    pub u: Vec<f64>,
    /// Friction mode from each sample on.
    pub modes: Vec<CrankMode>,
    /// Integrator statistics, summed over the sample intervals.
    pub stats: Stats,
}

/// The sample period of `t`, s, checked uniform (every step within 1 % of the mean).
fn sample_period(t: &[f64]) -> Result<f64, SimError> {
    let bad = |value: f64, reason: &'static str| SimError::Option {
        option: "t",
        value,
        reason,
    };
    if t.len() < 2 {
        return Err(bad(
            t.len() as f64,
            "a closed loop needs at least two samples",
        ));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad(dt, "the sample times must increase"));
    }
    for w in t.windows(2) {
        let h = w[1] - w[0];
        if (h - dt).abs() > 0.01 * dt || h.is_nan() {
            return Err(bad(
                w[0],
                "the sample times must be uniform (a sampled controller)",
            ));
        }
    }
    Ok(dt)
}

/// Simulate `model` in closed loop with `ctrl` following `q_ref` (m) at the sample times `t`
/// (s, uniform). Errors: the options, a non-uniform `t`, lengths that differ, or a failed
/// integration (an unstable loop shows as a non-finite or unresolved state).
///
/// ```
/// use sc_core::axis::{closed_loop::*, controller::Controller, AxisModel, AxisParams};
/// // A well-tuned loop follows a slow reference closely.
/// let model = AxisModel::new(&AxisParams::emps_reference()).unwrap();
/// let t: Vec<f64> = (0..2001).map(|k| k as f64 * 1e-3).collect();
/// let q_ref: Vec<f64> = t.iter().map(|t| 0.05 * (1.0 - (3.0 * t).cos())).collect();
/// let run = simulate_closed_loop(&model, &Controller::emps(), &t, &q_ref,
///                                &ClosedLoopOptions::default()).unwrap();
/// let worst = run.q.iter().zip(&q_ref).map(|(q, r)| (q - r).abs()).fold(0.0, f64::max);
/// assert!(worst < 2e-3, "{worst}");
/// ```
pub fn simulate_closed_loop(
    model: &AxisModel,
    ctrl: &Controller,
    t: &[f64],
    q_ref: &[f64],
    opts: &ClosedLoopOptions,
) -> Result<ClosedLoopRun, SimError> {
    ctrl.validate()?;
    opts.method.validate()?;
    let n = t.len();
    let dt = sample_period(t)?;
    let length = |option: &'static str, len: usize| SimError::Option {
        option,
        value: len as f64,
        reason: "must have one value per sample time",
    };
    if q_ref.len() != n {
        return Err(length("q_ref", q_ref.len()));
    }
    if let Some(f) = opts.added_drive {
        if f.len() != n {
            return Err(length("added_drive", f.len()));
        }
        if let Some(v) = f.iter().find(|v| !v.is_finite()) {
            return Err(SimError::Option {
                option: "added_drive",
                value: *v,
                reason: "must be finite",
            });
        }
    }
    if !(opts.sensor_noise.is_finite() && opts.sensor_noise >= 0.0) {
        return Err(SimError::Option {
            option: "sensor_noise",
            value: opts.sensor_noise,
            reason: "must be a finite standard deviation >= 0",
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let taps = ctrl.velocity_taps as usize;
    let before: Vec<f64> = (1..=taps)
        .rev()
        .map(|j| ctrl.read(opts.q0 - j as f64 * opts.qd0 * dt))
        .collect();
    let mut law = ControlLaw::with_history(ctrl, dt, &before);
    let mut run = ClosedLoopRun {
        t: t.to_vec(),
        q: Vec::with_capacity(n),
        q_read: Vec::with_capacity(n),
        qd: Vec::with_capacity(n),
        u: Vec::with_capacity(n),
        modes: Vec::with_capacity(n),
        stats: Stats::default(),
    };
    let mut y = SVector::from([opts.q0, opts.qd0, 0.0]);
    for k in 0..n {
        if !(q_ref[k].is_finite()) {
            return Err(SimError::Option {
                option: "q_ref",
                value: q_ref[k],
                reason: "must be finite",
            });
        }
        let noise = if opts.sensor_noise > 0.0 {
            opts.sensor_noise * gauss(&mut rng)
        } else {
            0.0
        };
        let read = ctrl.read(y[0] + noise);
        let u = law.force(q_ref[k], read) + opts.added_drive.map_or(0.0, |f| ctrl.gain * f[k]);
        run.q.push(y[0]);
        run.q_read.push(read);
        run.qd.push(y[1] + 0.0);
        run.u.push(u);
        let drive = Input::constant(u);
        let sys = DriveSystem::new(model, &drive);
        if k + 1 == n {
            run.modes
                .push(crate::integrate::System::initial_mode(&sys, t[k], &y));
            break;
        }
        let sol = integrate(&sys, &[t[k], t[k + 1]], y, opts.method)?;
        run.modes.push(sol.modes[0]);
        add(&mut run.stats, &sol.stats);
        y = sol.states[1];
    }
    Ok(run)
}

fn add(total: &mut Stats, s: &Stats) {
    let first = total.steps == 0;
    total.steps += s.steps;
    total.rejected += s.rejected;
    total.evaluations += s.evaluations;
    total.events += s.events;
    total.kinks += s.kinks;
    total.breakpoints += s.breakpoints;
    total.h_min = if first {
        s.h_min
    } else {
        total.h_min.min(s.h_min)
    };
    total.h_max = total.h_max.max(s.h_max);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::controller::ControllerKind;
    use crate::axis::{AxisParams, OffsetForce, ViscousFriction};

    fn times(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    fn pd(kp: f64, kv: f64, taps: u32) -> Controller {
        Controller {
            kind: ControllerKind::Pd,
            kp,
            kv,
            ki: 0.0,
            gain: 1.0,
            velocity_taps: taps,
            u_max: None,
            position_quantum: None,
        }
    }

    /// Without friction the sampled loop is linear, and the held force integrates exactly:
    /// `m qd' = u - f_v qd` over a sample gives `qd(h) = qd e^{-a h} + (u / f_v)(1 - e^{-a h})`,
    /// `a = f_v / m`. The simulator (RK4, 20 steps per sample) matches this recurrence, with
    /// the law applied by hand, to 1e-10 m over a step response.
    #[test]
    fn the_sampled_loop_matches_the_exact_discretisation() {
        let (m, f_v, dt) = (20.0, 50.0, 2e-3);
        let mut p = AxisParams::inertia_only(m);
        p.effects.viscous_friction = Some(ViscousFriction { f_v });
        let model = AxisModel::new(&p).unwrap();
        let ctrl = pd(30.0, 400.0, 2);
        let t = times(800, dt);
        let q_ref: Vec<f64> = t
            .iter()
            .map(|&t| if t < 0.3 { 0.01 } else { -0.02 })
            .collect();
        let opts = ClosedLoopOptions {
            method: Method::Rk4 {
                steps_per_sample: 20,
            },
            ..ClosedLoopOptions::default()
        };
        let run = simulate_closed_loop(&model, &ctrl, &t, &q_ref, &opts).unwrap();
        let a = f_v / m;
        let decay = (-a * dt).exp();
        let (mut q, mut qd) = (0.0_f64, 0.0_f64);
        let mut read = vec![0.0; 2];
        for (k, &r) in q_ref.iter().enumerate() {
            read.push(q);
            let v = (q - read[read.len() - 3]) / (2.0 * dt);
            let u = ctrl.kv * (ctrl.kp * (r - q) - v);
            assert!((run.q[k] - q).abs() < 1e-10, "k {k}: {} vs {q}", run.q[k]);
            assert!((run.u[k] - u).abs() < 1e-6 * (1.0 + u.abs()), "k {k}");
            let vinf = u / f_v;
            q += vinf * dt + (qd - vinf) * (1.0 - decay) / a;
            qd = vinf + (qd - vinf) * decay;
        }
        // And it settled on the reference.
        assert!((run.q.last().unwrap() + 0.02).abs() < 1e-4);
    }

    /// A constant force f_0 against a PD loop leaves the steady error `f_0 / (g k_v k_p)`
    /// (at rest the law's force `g k_v k_p e` balances it); an integral action removes it.
    #[test]
    fn a_pd_loop_leaves_the_offset_error_and_a_pid_loop_removes_it() {
        let f_0 = 6.0;
        let mut p = AxisParams::inertia_only(10.0);
        p.effects.viscous_friction = Some(ViscousFriction { f_v: 40.0 });
        p.effects.offset_force = Some(OffsetForce { f_0 });
        let model = AxisModel::new(&p).unwrap();
        let t = times(6000, 1e-3);
        let q_ref = vec![0.05; t.len()];
        let mut ctrl = pd(20.0, 30.0, 1);
        ctrl.gain = 2.0;
        let opts = ClosedLoopOptions::default();
        let run = simulate_closed_loop(&model, &ctrl, &t, &q_ref, &opts).unwrap();
        let e = 0.05 - run.q.last().unwrap();
        let expected = f_0 / (ctrl.gain * ctrl.kv * ctrl.kp);
        assert!(
            (e - expected).abs() < 1e-6 * expected.abs().max(1e-3),
            "{e} vs {expected}"
        );
        ctrl.kind = ControllerKind::Pid;
        ctrl.ki = 50.0;
        let run = simulate_closed_loop(&model, &ctrl, &t, &q_ref, &opts).unwrap();
        let e = 0.05 - run.q.last().unwrap();
        assert!(e.abs() < 1e-3 * expected, "{e}");
    }

    /// The force never leaves ±u_max, and a saturated loop still gets there, more slowly.
    #[test]
    fn saturation_bounds_the_force() {
        let model = AxisModel::new(&AxisParams::inertia_only(5.0)).unwrap();
        let t = times(4000, 1e-3);
        let q_ref = vec![0.2; t.len()];
        let mut ctrl = pd(20.0, 40.0, 1);
        ctrl.u_max = Some(10.0);
        let run =
            simulate_closed_loop(&model, &ctrl, &t, &q_ref, &ClosedLoopOptions::default()).unwrap();
        assert!(run.u.iter().all(|u| u.abs() <= 10.0));
        assert_eq!(run.u[0], 10.0);
        assert!((run.q.last().unwrap() - 0.2).abs() < 1e-3);
    }

    /// The controller reads the position rounded to its lattice, and sensor noise in the loop
    /// moves the force: the same seed gives the same run.
    #[test]
    fn quantum_and_noise_reach_the_force() {
        let model = AxisModel::new(&AxisParams::emps_reference()).unwrap();
        let t = times(500, 1e-3);
        let q_ref: Vec<f64> = t.iter().map(|t| 0.01 * t).collect();
        let ctrl = Controller::emps();
        let quiet =
            simulate_closed_loop(&model, &ctrl, &t, &q_ref, &ClosedLoopOptions::default()).unwrap();
        for (r, q) in quiet.q_read.iter().zip(&quiet.q) {
            assert!((r - q).abs() <= 2.5e-8 + 1e-15);
            assert!(((r / 5e-8).round() * 5e-8 - r).abs() < 1e-15);
        }
        let noisy = ClosedLoopOptions {
            sensor_noise: 1e-6,
            seed: 3,
            ..ClosedLoopOptions::default()
        };
        let a = simulate_closed_loop(&model, &ctrl, &t, &q_ref, &noisy).unwrap();
        let b = simulate_closed_loop(&model, &ctrl, &t, &q_ref, &noisy).unwrap();
        assert_eq!(a.u, b.u);
        let moved = a.u.iter().zip(&quiet.u).filter(|(x, y)| x != y).count();
        assert!(moved > 400, "{moved}");
    }

    /// A run that starts moving: the controller's velocity estimate starts at qd0 (its earlier
    /// positions lie on the line through q0 at that speed), so the first force is the law's at
    /// that speed, not at rest.
    #[test]
    fn a_moving_start_gives_the_law_its_speed() {
        let model = AxisModel::new(&AxisParams::inertia_only(2.0)).unwrap();
        let ctrl = pd(10.0, 3.0, 2);
        let t = times(5, 1e-3);
        let opts = ClosedLoopOptions {
            q0: 0.1,
            qd0: 0.5,
            ..ClosedLoopOptions::default()
        };
        let run = simulate_closed_loop(&model, &ctrl, &t, &[0.1; 5], &opts).unwrap();
        assert!(
            (run.u[0] - 3.0 * (10.0 * 0.0 - 0.5)).abs() < 1e-9,
            "{}",
            run.u[0]
        );
        assert_eq!(run.qd[0], 0.5);
    }

    #[test]
    fn bad_options_are_named() {
        let model = AxisModel::new(&AxisParams::inertia_only(1.0)).unwrap();
        let ctrl = pd(1.0, 1.0, 1);
        let t = vec![0.0, 1e-3, 3e-3];
        let err = simulate_closed_loop(&model, &ctrl, &t, &[0.0; 3], &Default::default());
        assert!(err.unwrap_err().to_string().contains("uniform"));
        let t = times(3, 1e-3);
        let err = simulate_closed_loop(&model, &ctrl, &t, &[0.0; 2], &Default::default());
        assert!(err.unwrap_err().to_string().contains("q_ref"));
        let bad = Controller { kp: -1.0, ..ctrl };
        let err = simulate_closed_loop(&model, &bad, &t, &[0.0; 3], &Default::default());
        assert!(err.unwrap_err().to_string().contains("controller.kp"));
    }
}

//! Integrator tests on problems with known solutions.

use super::*;
use nalgebra::SVector;

/// Harmonic oscillator x'' = -x, x(0) = 1, x'(0) = 0: x = cos t.
struct Oscillator;
impl System<2> for Oscillator {
    type Mode = ();
    fn initial_mode(&self, _: f64, _: &SVector<f64, 2>) {}
    fn derivative(&self, _: f64, y: &SVector<f64, 2>, _: ()) -> SVector<f64, 2> {
        SVector::from([y[1], -y[0]])
    }
}

fn grid(t_end: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| k as f64 * t_end / n as f64).collect()
}

fn osc_error(method: Method, n: usize) -> f64 {
    let t = grid(10.0, n);
    let out = integrate(&Oscillator, &t, SVector::from([1.0, 0.0]), method).unwrap();
    out.states
        .iter()
        .zip(&t)
        .map(|(y, &t)| (y[0] - t.cos()).abs())
        .fold(0.0, f64::max)
}

#[test]
fn rk4_is_fourth_order() {
    let e1 = osc_error(Method::RK4, 200);
    let e2 = osc_error(Method::RK4, 400);
    let ratio = e1 / e2;
    assert!((ratio - 16.0).abs() < 16.0 * 0.05, "ratio {ratio}");
}

#[test]
fn adaptive_meets_its_tolerance_and_counts() {
    for rtol in [1e-6, 1e-9, 1e-12] {
        let t = grid(10.0, 100);
        let out = integrate(
            &Oscillator,
            &t,
            SVector::from([1.0, 0.0]),
            Method::adaptive(rtol),
        )
        .unwrap();
        let err = out
            .states
            .iter()
            .zip(&t)
            .map(|(y, &t)| (y[0] - t.cos()).abs())
            .fold(0.0, f64::max);
        // Global error stays within a small multiple of the per-step tolerance times the span.
        assert!(err < 50.0 * rtol, "rtol {rtol}: error {err}");
        assert_eq!(
            out.stats.evaluations,
            7 * (out.stats.steps + out.stats.rejected)
        );
        assert!(out.stats.h_max >= out.stats.h_min && out.stats.h_min > 0.0);
    }
}

/// Free fall with a floor: y'' = -g, guard y >= 0, the event is at sqrt(2 h0 / g).
struct Fall;
#[derive(Debug, Clone, Copy, PartialEq)]
enum FallMode {
    Falling,
    Resting,
}
impl System<2> for Fall {
    type Mode = FallMode;
    fn initial_mode(&self, _: f64, _: &SVector<f64, 2>) -> FallMode {
        FallMode::Falling
    }
    fn derivative(&self, _: f64, y: &SVector<f64, 2>, m: FallMode) -> SVector<f64, 2> {
        match m {
            FallMode::Falling => SVector::from([y[1], -9.81]),
            FallMode::Resting => SVector::zeros(),
        }
    }
    fn guard(&self, _: f64, y: &SVector<f64, 2>, m: FallMode) -> f64 {
        match m {
            FallMode::Falling => y[0],
            FallMode::Resting => 1.0,
        }
    }
    fn switch(&self, _: f64, y: &SVector<f64, 2>, _: FallMode) -> (SVector<f64, 2>, FallMode) {
        (SVector::from([y[0], 0.0]), FallMode::Resting)
    }
}

#[test]
fn events_are_located_to_round_off() {
    let t_hit = (2.0f64 / 9.81).sqrt();
    for method in [Method::RK4, Method::adaptive(1e-10)] {
        // Sample finely after the hit: velocity 0 from t_hit on, and position 0 (within the
        // root tolerance) because the polynomial step is exact for constant acceleration.
        let t = grid(1.0, 7);
        let out = integrate(&Fall, &t, SVector::from([1.0, 0.0]), method).unwrap();
        assert_eq!(out.stats.events, 1, "{method:?}");
        assert_eq!(*out.modes.last().unwrap(), FallMode::Resting);
        assert!(out.states.last().unwrap()[0].abs() < 1e-13, "{method:?}");
        // Before the hit the state is the exact parabola.
        for (y, &tk) in out.states.iter().zip(&t) {
            if tk < t_hit {
                assert!((y[0] - (1.0 - 0.5 * 9.81 * tk * tk)).abs() < 1e-12);
            }
        }
    }
}

/// x' = u(t) with a piecewise-constant u: stepping onto every breakpoint makes RK4 exact.
struct Staircase;
impl System<1> for Staircase {
    type Mode = ();
    fn initial_mode(&self, _: f64, _: &SVector<f64, 1>) {}
    fn derivative(&self, t: f64, _: &SVector<f64, 1>, _: ()) -> SVector<f64, 1> {
        SVector::from([if t < 0.3337 { 1.0 } else { -2.0 }])
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        (t < 0.3337).then_some(0.3337)
    }
}

#[test]
fn breakpoints_are_stepped_onto() {
    for method in [Method::RK4, Method::adaptive(1e-8)] {
        let t = grid(1.0, 10);
        let out = integrate(&Staircase, &t, SVector::from([0.0]), method).unwrap();
        let exact = 0.3337 - 2.0 * (1.0 - 0.3337);
        assert!((out.states[10][0] - exact).abs() < 1e-14, "{method:?}");
        assert_eq!(out.stats.breakpoints, 1);
    }
}

/// x' = |sin(t)| via a clock state: the corner at t = pi is a kink. Located, RK4 stays
/// fourth-order; the test compares the error ratio when the step halves.
struct Corner;
impl System<2> for Corner {
    type Mode = ();
    fn initial_mode(&self, _: f64, _: &SVector<f64, 2>) {}
    fn derivative(&self, _: f64, y: &SVector<f64, 2>, _: ()) -> SVector<f64, 2> {
        SVector::from([1.0, y[0].sin().abs()])
    }
    fn kink(&self, y: &SVector<f64, 2>) -> f64 {
        y[0].sin()
    }
}

#[test]
fn kinks_keep_rk4_fourth_order() {
    let err = |n: usize| {
        let t = grid(5.0, n);
        let out = integrate(&Corner, &t, SVector::from([0.0, 0.0]), Method::RK4).unwrap();
        assert_eq!(out.stats.kinks, 1);
        // integral of |sin| over [0, 5] = 2 + (1 - cos(5 - pi))... = 2 + 1 + cos(5)
        let exact = 2.0 + 1.0 + 5.0f64.cos();
        (out.states[n][1] - exact).abs()
    };
    let ratio = err(37) / err(74);
    assert!(ratio > 12.0, "ratio {ratio}");
}

#[test]
fn bad_options_are_rejected() {
    let t = grid(1.0, 2);
    let y0 = SVector::from([1.0, 0.0]);
    assert!(integrate(
        &Oscillator,
        &t,
        y0,
        Method::Rk4 {
            steps_per_sample: 0
        }
    )
    .is_err());
    let e = integrate(&Oscillator, &t, y0, Method::adaptive(0.0)).unwrap_err();
    assert!(e.to_string().contains("rtol"));
}

#[test]
fn dense_input_edges_exhaust_the_budget_quickly_and_are_named() {
    use crate::{simulate, Input, Params, SimOptions};
    let input = Input::parse("square:amp=0.4,period=1e-9", 0.2).unwrap();
    let opts = SimOptions {
        t_end: 0.2,
        ..SimOptions::default()
    };
    let started = std::time::Instant::now();
    let err = simulate(&Params::paper(), &input, &opts)
        .unwrap_err()
        .to_string();
    assert!(started.elapsed().as_secs_f64() < 5.0);
    assert!(
        err.contains("budget of 301000 integrator steps") && err.contains("discontinuities"),
        "{err}"
    );
    // the same profile at a sane period runs
    let input = Input::parse("square:amp=0.4,period=0.05", 0.2).unwrap();
    assert!(simulate(&Params::paper(), &input, &opts).is_ok());
}

#[test]
fn a_fixed_step_that_turns_the_crank_over_a_radian_is_refused_not_returned_as_nonsense() {
    use crate::{simulate, Input, Method, Params, SimError, SimOptions};
    // 10 kA into the paper's motor: the crank spins up past 1000 rad/s, where a 1 ms step
    // turns it over a radian; RK4 used to return theta ~ 1e111 rad without a word.
    let input = Input::parse("sine:amp=1e4,freq=1", 2.0).unwrap();
    let err = simulate(&Params::paper(), &input, &SimOptions::default()).unwrap_err();
    let SimError::Unresolved { t, h, .. } = &err else {
        panic!("{err}")
    };
    assert!(*t > 0.0 && *t < 2.0 && (*h - 1e-3).abs() < 1e-12, "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("rad in one step") && msg.contains("--method adaptive"),
        "{msg}"
    );
    // Up to the refused step the run was resolved: the same run stopped just before it
    // returns every sample with steps under a radian.
    let opts = SimOptions {
        t_end: (t / 1e-3).floor() * 1e-3,
        ..SimOptions::default()
    };
    let tr = simulate(&Params::paper(), &input, &opts).unwrap().trace;
    assert!(tr.theta.windows(2).all(|w| (w[1] - w[0]).abs() <= 1.0));
    // Ten RK4 steps per sample follow the same motion further.
    let fine = SimOptions {
        method: Method::Rk4 {
            steps_per_sample: 10,
        },
        t_end: opts.t_end + 0.01,
        ..SimOptions::default()
    };
    assert!(simulate(&Params::paper(), &input, &fine).is_ok());
}

/// The event search stops at the round-off of the event's time t + tau (or 1e-12 of the
/// step, if coarser), not of tau: a crossing right at the step's start (the usual case just
/// after a stick-slip switch) took 200 trials when the search went to the round-off of tau
/// itself; a crossing inside the step is still found to a few ulps of t + tau.
#[test]
fn an_event_is_located_to_the_round_off_of_its_time_in_few_trials() {
    let (t, h) = (0.75, 1e-3);
    let mut trials = 0;
    let at_start = super::locate(
        |tau| {
            trials += 1;
            -tau
        },
        t,
        h,
        0.0,
        -h,
    );
    assert!(
        at_start > 0.0 && at_start <= 8.0 * f64::EPSILON * t,
        "{at_start}"
    );
    assert!(trials <= 64, "{trials} trials");
    let root = 0.3141592653589793e-3;
    let mut trials = 0;
    let inside = super::locate(
        |tau| {
            trials += 1;
            (root - tau) * (1.0 + 1e3 * tau)
        },
        t,
        h,
        root,
        (root - h) * (1.0 + 1.0),
    );
    assert!((root - inside) * (1.0 + 1e3 * inside) <= 0.0, "f(tau) <= 0");
    assert!(
        (inside - root).abs() <= 8.0 * f64::EPSILON * t,
        "{}",
        inside - root
    );
    assert!(trials <= 64, "{trials} trials");
}

/// x' = -1 with an event at x = 0 whose switch keeps the mode and leaves x at 0: the guard
/// is negative again at once, a Zeno loop at one instant. The driver must stop with
/// `Chattering` (not spin until its step budget), at every sample period: the event search
/// resolves the step's start only to 1e-12 of the step, so "the same instant" is judged at
/// that resolution too.
struct Zeno;
impl System<1> for Zeno {
    type Mode = ();
    fn initial_mode(&self, _: f64, _: &SVector<f64, 1>) {}
    fn derivative(&self, _: f64, _: &SVector<f64, 1>, _: ()) -> SVector<f64, 1> {
        SVector::from([-1.0])
    }
    fn guard(&self, _: f64, y: &SVector<f64, 1>, _: ()) -> f64 {
        y[0]
    }
    fn switch(&self, _: f64, _: &SVector<f64, 1>, _: ()) -> (SVector<f64, 1>, ()) {
        (SVector::from([0.0]), ())
    }
}

#[test]
fn an_event_that_retriggers_at_once_is_chattering_at_any_step() {
    for dt in [1e-3, 0.02, 0.1] {
        let t: Vec<f64> = (0..=20).map(|k| k as f64 * dt).collect();
        let out = integrate(&Zeno, &t, SVector::from([0.5 * dt * 20.0]), Method::RK4);
        match out {
            Err(SimError::Chattering { t: at }) => {
                assert!(
                    (at - 10.0 * dt).abs() <= 1e-9 * dt.max(1.0),
                    "dt {dt}: at {at}"
                )
            }
            other => panic!("dt {dt}: {other:?}"),
        }
    }
}

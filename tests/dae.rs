//! An independent two-coordinate formulation (phi, theta) with a Lagrange multiplier (the
//! paper's Eq. 27 in the corrected sign convention of docs/physics.md#misprints, item 1),
//! written here from the Lagrangian without any of sc-core's dynamics, against the reduced
//! Eq. 35. The formulation lives in the test-support crate ([`sc_workspace_tests::Dae`])
//! because the identification sweep (tests/identify_sweep.rs) generates its traces with it
//! ([`sc_workspace_tests::dae_trace`]).

use sc_core::effects::CrankViscousDamping;
use sc_core::integrate::{integrate, Method};
use sc_core::{simulate, Input, Params, SimOptions};
use sc_workspace_tests::{dae_trace, grid, max_abs_diff, Dae};

/// Runs both formulations; returns (max |theta diff|, max |omega diff|, max constraint drift,
/// friction events of the reduced run).
fn compare(p: &Params, spec: &str, omega0: f64) -> (f64, f64, f64, u64) {
    let input = Input::parse(spec, 2.0).unwrap();
    let times = grid(2.0, 1e-3);
    // Consistent initial rod state: phi = asin(r sin th / l), phi_dot = k th_dot (th = 0 here).
    let (r, l) = (p.mechanism.r, p.mechanism.l);
    let sys = Dae::new(p, &input);
    let dae = integrate(
        &sys,
        &times,
        sys.consistent_state(0.0, omega0),
        Method::adaptive(1e-12),
    )
    .unwrap();
    let opts = SimOptions {
        method: Method::adaptive(1e-12),
        omega0,
        ..SimOptions::default()
    };
    let red = simulate(p, &input, &opts).unwrap();
    let omega = red.trace.omega.as_ref().unwrap();
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for (k, y) in dae.states.iter().enumerate() {
        worst.0 = worst.0.max((y[1] - red.trace.theta[k]).abs());
        worst.1 = worst.1.max((y[3] - omega[k]).abs());
        worst.2 = worst.2.max((r * y[1].sin() - l * y[0].sin()).abs());
    }
    (worst.0, worst.1, worst.2, red.stats.events)
}

#[test]
fn agrees_with_the_reduced_model_on_the_paper_run() {
    let (dth, dw, drift, _) = compare(&Params::paper(), "const:0.4", 0.0);
    println!("Sec. 5.2: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s, constraint drift {drift:.1e} m");
    assert!(dth <= 1e-8, "theta differs by {dth:e} rad");
    assert!(dw <= 1e-6);
    assert!(drift <= 1e-10);
}

#[test]
fn agrees_under_a_reversing_input_with_a_slider_load() {
    let mut p = Params::paper();
    p.load.f_e = 0.5;
    let (dth, dw, drift, reversals) = compare(&p, "sine:amp=0.8,freq=1.5", 0.0);
    assert!(
        reversals >= 3,
        "the input must reverse the crank ({reversals} events)"
    );
    println!("reversing sine, F_E = 0.5 N: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s, drift {drift:.1e} m");
    assert!(dth <= 1e-8, "theta differs by {dth:e} rad");
    assert!(dw <= 1e-6);
    assert!(drift <= 1e-10);
}

#[test]
fn agrees_with_crank_viscous_damping() {
    let mut p = Params::paper();
    p.effects.crank_viscous_damping = Some(CrankViscousDamping { c_d: 4e-4 });
    let (dth, dw, drift, _) = compare(&p, "square:amp=0.5,period=1", 0.0);
    println!("square, C_d = 4e-4 N m s/rad: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s, drift {drift:.1e} m");
    assert!(dth <= 1e-8, "theta differs by {dth:e} rad");
    assert!(dw <= 1e-6);
    assert!(drift <= 1e-10);
    // The damping is visible: without it the crank ends elsewhere.
    let undamped = dae_trace(
        &Params::paper(),
        &Input::parse("square:amp=0.5,period=1", 2.0).unwrap(),
        2.0,
        1e-3,
        1e-10,
    );
    let damped = dae_trace(
        &p,
        &Input::parse("square:amp=0.5,period=1", 2.0).unwrap(),
        2.0,
        1e-3,
        1e-10,
    );
    assert!(max_abs_diff(&undamped.theta, &damped.theta) > 1e-2);
}

#[test]
fn dae_trace_samples_the_held_input_and_matches_the_reduced_trace() {
    let mut p = Params::paper();
    p.mechanism.m3 = 0.5;
    p.effects.crank_viscous_damping = Some(CrankViscousDamping { c_d: 2e-4 });
    let opts = SimOptions {
        t_end: 2.5,
        dt: 20e-3,
        method: Method::adaptive(1e-11),
        ..SimOptions::default()
    };
    let input = Input::parse("chirp:amp=0.6,f0=0.2,f1=4", 2.5)
        .unwrap()
        .held(&opts.sample_times().unwrap());
    let tr = dae_trace(&p, &input, 2.5, 20e-3, 1e-11);
    assert_eq!(tr.len(), 126);
    assert!(tr.alpha.is_none() && tr.x_b.is_none() && tr.v_b.is_none());
    for (t, iq) in tr.t.iter().zip(&tr.iq) {
        assert_eq!(*iq, input.iq(*t));
    }
    let red = simulate(&p, &input, &opts).unwrap().trace;
    let dth = max_abs_diff(&tr.theta, &red.theta);
    let dw = max_abs_diff(tr.omega.as_ref().unwrap(), red.omega.as_ref().unwrap());
    println!("held reversing chirp at 20 ms, C_d = 2e-4: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s");
    assert!(dth <= 1e-7, "theta differs by {dth:e} rad");
    assert!(dw <= 1e-5);
}

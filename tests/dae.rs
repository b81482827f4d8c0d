//! An independent two-coordinate formulation (phi, theta) with a Lagrange multiplier (the
//! paper's Eq. 27 in the corrected sign convention of docs/physics.md#misprints, item 1),
//! written here from the Lagrangian without any of sc-core's dynamics, against the reduced
//! Eq. 35. The formulation lives in the test-support crate ([`sc_workspace_tests::Dae`])
//! because the identification sweep (tests/identify_sweep.rs) generates its traces with it
//! ([`sc_workspace_tests::dae_trace`]), and the diagnosis sweep (tests/diagnose_sweep.rs) with
//! its hybrid form carrying every catalogue effect, static friction and the current lag
//! ([`sc_workspace_tests::HybridDae`], [`sc_workspace_tests::hybrid_dae_trace`]); the last two
//! tests check that form effect by effect against the reduced model.

use sc_core::effects::CrankViscousDamping;
use sc_core::integrate::{integrate, Method};
use sc_core::{simulate, Input, Params, SimOptions};
use sc_workspace_tests::{dae_trace, grid, hybrid_dae_trace, max_abs_diff, Dae};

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

/// The effects of the catalogue at clearly visible strengths, with the key whose sign is
/// flipped in the sign check (None: the current lag, whose check drops the lag instead).
const EFFECTS: [(&str, &str, Option<&str>); 10] = [
    ("crank_viscous_damping", r#"{"c_d": 1e-3}"#, Some("c_d")),
    ("slider_coulomb_friction", r#"{"f_c": 0.3}"#, Some("f_c")),
    ("slider_viscous_friction", r#"{"c_s": 2.0}"#, Some("c_s")),
    (
        "motor_coulomb_friction",
        r#"{"tau_c": 0.01}"#,
        Some("tau_c"),
    ),
    ("external_slider_force", r#"{"f_e": 1.0}"#, Some("f_e")),
    (
        "crank_imbalance",
        r#"{"mu_e": 0.002, "psi": 1.1}"#,
        Some("mu_e"),
    ),
    (
        "torque_ripple",
        r#"{"a": 0.01, "k": 6, "psi": 0.4}"#,
        Some("a"),
    ),
    ("torque_constant_error", r#"{"eps": 0.05}"#, Some("eps")),
    ("current_lag", r#"{"t_c": 0.005}"#, None),
    ("slider_spring", r#"{"k_s": 30.0, "x0": 0.23}"#, Some("k_s")),
];

/// Params with one effect; `flip`: the effect's key negated (or, for the lag, dropped).
fn with_effect(id: &str, member: &str, flip: Option<&str>) -> Params {
    let mut v: serde_json::Value = serde_json::from_str(member).unwrap();
    if let Some(k) = flip {
        v[k] = serde_json::json!(-v[k].as_f64().unwrap());
    }
    let mut p = Params::paper();
    p.effects = serde_json::from_value(serde_json::json!({ id: v })).unwrap();
    p
}

/// (max |dtheta|, max |domega|) of the hybrid DAE run of `dae_p` against the reduced model of
/// `red_p`, over `times`.
fn hybrid_vs_reduced(dae_p: &Params, red_p: &Params, input: &Input, times: &[f64]) -> (f64, f64) {
    let dae = hybrid_dae_trace(dae_p, input, None, times, 1e-12);
    let opts = SimOptions {
        t_end: *times.last().unwrap(),
        dt: times[1] - times[0],
        method: Method::adaptive(1e-12),
        ..SimOptions::default()
    };
    let red = simulate(red_p, input, &opts).unwrap().trace;
    (
        max_abs_diff(&dae.theta, &red.theta),
        max_abs_diff(dae.omega.as_ref().unwrap(), red.omega.as_ref().unwrap()),
    )
}

/// Every catalogue effect, written on the two coordinates in the DAE, against sc-core's reduced
/// model with the same effect, over 1 s of a reversing multisine (both at rtol 1e-12): theta
/// within 1e-9 rad and omega within 1e-8 rad/s. A physics check of both formulations: with the
/// effect's sign flipped in the DAE only (the lag: dropped), they disagree by at least 1000
/// times the bound, so the check would catch a wrong sign in either.
#[test]
fn hybrid_dae_agrees_with_the_reduced_model_for_every_effect() {
    let input = Input::parse("multisine:amp=0.9,freqs=0.7;1.9;3.1,offset=0.15", 1.0).unwrap();
    let times = grid(1.0, 1e-3);
    // The reversals: the friction terms change sign and the crank may stick.
    let plain = simulate(
        &Params::paper(),
        &input,
        &SimOptions {
            t_end: 1.0,
            method: Method::adaptive(1e-12),
            ..SimOptions::default()
        },
    )
    .unwrap();
    assert!(plain.stats.events >= 2, "{} events", plain.stats.events);
    let (bound_th, bound_w) = (1e-9, 1e-8);
    let (dth, dw) = hybrid_vs_reduced(&Params::paper(), &Params::paper(), &input, &times);
    println!("| effect | max dtheta | max domega | flipped: max dtheta | max domega |");
    println!("|---|---|---|---|---|");
    println!("| (none) | {dth:.1e} | {dw:.1e} | - | - |");
    assert!(
        dth <= bound_th && dw <= bound_w,
        "no effect: {dth:e} {dw:e}"
    );
    for (id, member, key) in EFFECTS {
        let p = with_effect(id, member, None);
        let (dth, dw) = hybrid_vs_reduced(&p, &p, &input, &times);
        let flipped = match key {
            Some(k) => with_effect(id, member, Some(k)),
            None => Params::paper(),
        };
        let (fth, fw) = hybrid_vs_reduced(&flipped, &p, &input, &times);
        println!("| {id} | {dth:.1e} | {dw:.1e} | {fth:.1e} | {fw:.1e} |");
        assert!(dth <= bound_th, "{id}: theta differs by {dth:e} rad");
        assert!(dw <= bound_w, "{id}: omega differs by {dw:e} rad/s");
        assert!(
            fth >= 1e3 * bound_th && fw >= 1e3 * bound_w,
            "{id}: with the sign flipped the formulations still agree ({fth:e} rad, {fw:e} rad/s)"
        );
    }
}

/// The hybrid DAE holds a crank by static friction like the reduced model: a constant current
/// too small to overcome the Coulomb capacity leaves it at rest, and a step above it releases
/// it at the step.
#[test]
fn hybrid_dae_sticks_and_releases() {
    let p = with_effect("motor_coulomb_friction", r#"{"tau_c": 0.05}"#, None);
    let input = Input::parse("steps:t=0;0.3,v=0.05;0.3", 0.8).unwrap();
    let times = grid(0.8, 1e-3);
    let tr = hybrid_dae_trace(&p, &input, None, &times, 1e-12);
    let w = tr.omega.as_ref().unwrap();
    assert!(w[..300].iter().all(|x| *x == 0.0), "held before the step");
    assert!(w[400] > 0.1, "released by the step");
    let (dth, dw) = hybrid_vs_reduced(&p, &p, &input, &times);
    assert!(dth <= 1e-8 && dw <= 1e-6, "{dth:e} {dw:e}");
}

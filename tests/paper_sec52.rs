//! The paper's Sec. 5.2 run (iq = 0.4 A for 2 s from rest, paper parameters, F_B = 0.1 N Coulomb
//! friction) against the reference table of docs/physics.md#reference-run (independent derivation,
//! rtol 1e-10, event-exact friction), with the paper's RK4 at 1 ms and with the adaptive pair.

use sc_core::dynamics::SliderFrictionReading;
use sc_core::integrate::Method;
use sc_core::{simulate, Input, Params, SimOptions};

/// (t s, theta rad, omega rad/s), printed to 8 decimals.
const TABLE: [(f64, f64, f64); 4] = [
    (0.5, 6.93983366, 10.67736580),
    (1.0, 14.08477511, 12.03962895),
    (1.5, 21.65439969, 22.52347404),
    (2.0, 29.38250370, 14.37601377),
];

fn worst(method: Method) -> (f64, f64) {
    let input = Input::parse("const:0.4", 2.0).unwrap();
    let opts = SimOptions {
        method,
        ..SimOptions::default()
    };
    let sim = simulate(&Params::paper(), &input, &opts).unwrap();
    let omega = sim.trace.omega.as_ref().unwrap();
    let mut w = (0.0f64, 0.0f64);
    for (t, th, om) in TABLE {
        let k = (t / opts.dt).round() as usize;
        assert_eq!(sim.trace.t[k], t);
        w.0 = w.0.max((sim.trace.theta[k] - th).abs());
        w.1 = w.1.max((omega[k] - om).abs());
    }
    w
}

#[test]
fn rk4_at_1ms_matches_the_table() {
    let (dth, dw) = worst(Method::RK4);
    println!("RK4 1 ms: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s");
    assert!(dth <= 2e-8, "{dth:e}");
    assert!(dw <= 2e-7, "{dw:e}");
}

#[test]
fn adaptive_matches_the_table_to_its_last_digit() {
    let (dth, dw) = worst(Method::adaptive(1e-12));
    println!(
        "Dormand-Prince rtol 1e-12: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s"
    );
    // The table is rounded to 5e-9 and was itself computed at rtol 1e-10.
    assert!(dth <= 1e-8, "{dth:e}");
    assert!(dw <= 2e-8, "{dw:e}");
}

#[test]
fn mean_speed_over_the_last_revolution() {
    let input = Input::parse("const:0.4", 2.0).unwrap();
    let sim = simulate(
        &Params::paper(),
        &input,
        &SimOptions {
            method: Method::adaptive(1e-12),
            ..SimOptions::default()
        },
    )
    .unwrap();
    let tr = &sim.trace;
    let th_end = *tr.theta.last().unwrap();
    // First sample within the last revolution, then interpolate its crossing time linearly.
    let k = tr
        .theta
        .iter()
        .position(|&th| th >= th_end - 2.0 * std::f64::consts::PI)
        .unwrap();
    let target = th_end - 2.0 * std::f64::consts::PI;
    let frac = (target - tr.theta[k - 1]) / (tr.theta[k] - tr.theta[k - 1]);
    let t_start = tr.t[k - 1] + frac * (tr.t[k] - tr.t[k - 1]);
    let mean = 2.0 * std::f64::consts::PI / (2.0 - t_start);
    println!("mean speed over the last revolution = {mean:.5} rad/s");
    assert!((mean - 14.93289).abs() < 2e-4, "{mean}");
}

/// The literal reading of the table's F_B = 0.100 N, a constant push along +X.
#[test]
fn literal_constant_push_reading() {
    let input = Input::parse("const:0.4", 2.0).unwrap();
    let opts = SimOptions {
        method: Method::adaptive(1e-12),
        friction: SliderFrictionReading::ConstantPush,
        ..SimOptions::default()
    };
    let sim = simulate(&Params::paper(), &input, &opts).unwrap();
    let th = *sim.trace.theta.last().unwrap();
    println!("constant-push reading: theta(2 s) = {th:.6} rad");
    assert!((th - 29.5848).abs() < 1e-4, "{th}");
}

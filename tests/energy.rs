//! Energy and work-energy balances of the reduced model (Eq. 35). These fail if M, (1/2) M',
//! the gravity term, a force lever or any effect's term is wrong.

use sc_core::integrate::Method;
use sc_core::{Input, Model, Params};
use sc_workspace_tests::{grid, WithWork};

/// The paper's parameters without motor damping and slider friction (gravity stays on).
fn lossless() -> Params {
    let mut p = Params::paper();
    p.motor.bm = 0.0;
    p.load.f_b = 0.0;
    p
}

/// Largest |T + V - e0| over the states, J.
fn max_energy_change(sys: &WithWork, states: &[nalgebra::SVector<f64, 4>], e0: f64) -> f64 {
    states
        .iter()
        .map(|y| (sys.energy(y) - e0).abs())
        .fold(0.0, f64::max)
}

/// iq = 0, Bm = 0, no friction, gravity on, initial speed: T + V is constant.
#[test]
fn energy_is_conserved_without_input_and_losses() {
    let p = lossless();
    let model = Model::new(&p).unwrap();
    let input = Input::constant(0.0);
    let sys = WithWork::new(&model, &input);
    let times = grid(2.0, 1e-3);
    let sol = sys.run(&times, 0.3, 25.0, Method::adaptive(1e-12));
    let e0 = sys.energy(&sol.states[0]);
    let drift = max_energy_change(&sys, &sol.states, e0) / e0;
    println!("max |E - E0| / E0 over 2 s (adaptive, rtol 1e-12) = {drift:.2e}");
    assert!(drift <= 1e-8, "energy drift {drift:e}");
    // The paper's RK4 at 1 ms conserves it to its own order.
    let rk = sys.run(&times, 0.3, 25.0, Method::RK4);
    let drift_rk4 = max_energy_change(&sys, &rk.states, e0) / e0;
    println!("max |E - E0| / E0 over 2 s (RK4, dt 1 ms) = {drift_rk4:.2e}");
    assert!(drift_rk4 <= 1e-6, "RK4 energy drift {drift_rk4:e}");
}

/// Slow crank: gravity swings it back and forth (a pendulum through the dead centres).
#[test]
fn energy_is_conserved_through_reversals() {
    let p = lossless();
    let model = Model::new(&p).unwrap();
    let input = Input::constant(0.0);
    let sys = WithWork::new(&model, &input);
    let times = grid(3.0, 1e-3);
    let sol = sys.run(&times, -1.2, 0.0, Method::adaptive(1e-12));
    let e0 = sys.energy(&sol.states[0]);
    let scale = 0.5 * p.mechanism.m2 * p.g * p.mechanism.r; // the gravity swing, J
    let drift = max_energy_change(&sys, &sol.states, e0) / scale;
    let reversals = sol.stats.events;
    println!("pendulum: {reversals} reversals, max |E - E0| / (m2 g r / 2) = {drift:.2e}");
    assert!(reversals >= 4, "the crank must swing back and forth");
    assert!(drift <= 1e-8, "energy drift {drift:e}");
}

fn work_balance(p: &Params, input: &Input, theta0: f64, omega0: f64) -> (f64, u64) {
    let model = Model::new(p).unwrap();
    let sys = WithWork::new(&model, input);
    let times = grid(2.0, 1e-3);
    let sol = sys.run(&times, theta0, omega0, Method::adaptive(1e-12));
    let e0 = sys.energy(&sol.states[0]);
    let worst = sol
        .states
        .iter()
        .map(|y| (sys.energy(y) - e0 - y[3]).abs())
        .fold(0.0, f64::max);
    (worst, sol.stats.events)
}

/// The Sec. 5.2 run: motor input, Bm, slider Coulomb friction. Energy gained = work done.
#[test]
fn work_energy_balance_closes_on_the_paper_run() {
    let input = Input::parse("const:0.4", 2.0).unwrap();
    let (err, _) = work_balance(&Params::paper(), &input, 0.0, 0.0);
    println!("Sec. 5.2 run: max |E - E0 - W| = {err:.2e} J");
    assert!(err <= 1e-9, "work-energy balance off by {err:e} J");
}

/// All ten catalogue effects at once under a reversing square input (friction stops, sticks
/// and reversals included): the balance still closes.
#[test]
fn work_energy_balance_closes_with_all_effects() {
    let mut p = Params::paper();
    p.load.f_e = 0.3;
    p.effects = serde_json::from_str(
        r#"{"crank_viscous_damping": {"c_d": 3.145e-4},
            "slider_coulomb_friction": {"f_c": 0.2}, "slider_viscous_friction": {"c_s": 1.5},
            "motor_coulomb_friction": {"tau_c": 0.01}, "external_slider_force": {"f_e": 0.5},
            "crank_imbalance": {"mu_e": 0.001, "psi": 0.3},
            "torque_ripple": {"a": 0.005, "k": 6, "psi": 0.2},
            "torque_constant_error": {"eps": 0.05}, "current_lag": {"t_c": 0.004},
            "slider_spring": {"k_s": 20.0, "x0": 0.23}}"#,
    )
    .unwrap();
    let input = Input::parse("square:amp=0.4,period=0.8", 2.0).unwrap();
    let (err, events) = work_balance(&p, &input, 0.0, 0.0);
    println!(
        "all ten effects, square input: {events} friction events, max |E - E0 - W| = {err:.2e} J"
    );
    assert!(events >= 4, "the square input must reverse the crank");
    assert!(err <= 1e-9, "work-energy balance off by {err:e} J");
}

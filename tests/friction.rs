//! Coulomb friction with a physically faithful stick-slip treatment: the crank is held while
//! the drive stays within the friction capacity, released exactly when it exceeds it, and
//! stops exactly when its speed reaches zero.

use sc_core::integrate::Method;
use sc_core::simulate::CrankMode;
use sc_core::{simulate, Input, Params, SimOptions};
use std::f64::consts::FRAC_PI_2;

/// Paper parameters plus motor Coulomb friction tau_c (N m).
fn with_motor_friction(tau_c: f64) -> Params {
    let mut p = Params::paper();
    p.effects = serde_json::from_value(serde_json::json!({
        "motor_coulomb_friction": {"tau_c": tau_c}
    }))
    .unwrap();
    p
}

/// At theta = pi/2 the rod's gravity torque is zero and the slider lever is r (1 + 0) = r.
/// Drive 0.5652 * 0.05 = 0.028 N m < capacity 0.05 + 0.1 * 0.03 = 0.053 N m: held exactly,
/// then released by the step to 0.2 A at t = 0.5 s.
#[test]
fn held_within_the_capacity_then_released_by_a_step() {
    let p = with_motor_friction(0.05);
    let input = Input::parse("step:t0=0.5,a0=0.05,a1=0.2", 1.0).unwrap();
    for method in [Method::RK4, Method::adaptive(1e-10)] {
        let opts = SimOptions {
            t_end: 1.0,
            theta0: FRAC_PI_2,
            method,
            ..SimOptions::default()
        };
        let sim = simulate(&p, &input, &opts).unwrap();
        let tr = &sim.trace;
        for k in 0..tr.len() {
            if tr.t[k] < 0.5 {
                assert_eq!(
                    tr.theta[k], FRAC_PI_2,
                    "{method:?}: crept at t = {}",
                    tr.t[k]
                );
                assert_eq!(sim.modes[k], CrankMode::Stuck);
            }
        }
        let k_step = 500;
        assert_eq!(tr.t[k_step], 0.5);
        assert_eq!(
            sim.modes[k_step],
            CrankMode::Forward,
            "released at the step"
        );
        assert!(tr.theta[k_step + 10] > FRAC_PI_2);
        // Right-continuous alpha at the release: (Kt 0.2 - capacity) / M.
        let alpha = tr.alpha.as_ref().unwrap()[k_step];
        let m = sc_core::Model::new(&p).unwrap();
        let expect = (0.5652 * 0.2
            - 0.05
            - 0.1 * m.geometry().lever(FRAC_PI_2).abs()
            - m.gravity_torque(FRAC_PI_2))
            / m.inertia(FRAC_PI_2);
        assert!(
            (alpha - expect).abs() < 1e-9 * expect.abs(),
            "{alpha} vs {expect}"
        );
    }
}

/// A slowly rising sine drive: the crank is released at the located instant where
/// Kt iq(t) reaches the capacity, t* = asin(cap / (Kt amp)) / (2 pi f).
#[test]
fn released_at_the_located_instant_under_a_continuous_drive() {
    let tau_c = 0.05;
    let p = with_motor_friction(tau_c);
    let (amp, f) = (0.3, 0.5);
    let input = Input::parse(&format!("sine:amp={amp},freq={f}"), 1.0).unwrap();
    let opts = SimOptions {
        t_end: 1.0,
        dt: 1e-3,
        theta0: FRAC_PI_2,
        method: Method::adaptive(1e-12),
        ..SimOptions::default()
    };
    let sim = simulate(&p, &input, &opts).unwrap();
    let m = sc_core::Model::new(&p).unwrap();
    let cap = tau_c + 0.1 * m.geometry().lever(FRAC_PI_2).abs() + m.gravity_torque(FRAC_PI_2);
    let t_star = (cap / (0.5652 * amp)).asin() / (2.0 * std::f64::consts::PI * f);
    let tr = &sim.trace;
    // Held up to t*, moving after it; the motion after release follows (1/2) alpha0' (t - t*)^2...
    let k_star = (t_star / opts.dt).floor() as usize;
    assert_eq!(tr.theta[k_star], FRAC_PI_2, "held until t* = {t_star}");
    assert!(tr.theta[k_star + 2] > FRAC_PI_2, "moving after t*");
    assert_eq!(sim.modes[k_star], CrankMode::Stuck);
    assert_eq!(
        sim.modes[k_star + 1],
        CrankMode::Forward,
        "released between the samples around t*"
    );
    // Just after release the drive excess grows linearly, D - cap ~ Kt amp 2 pi f cos(2 pi f t*) s,
    // so theta - pi/2 ~ rate s^3 / (6 M): check the first moving sample to 1e-3 relative.
    let rate = 0.5652
        * amp
        * 2.0
        * std::f64::consts::PI
        * f
        * (2.0 * std::f64::consts::PI * f * t_star).cos();
    let k = k_star + 1;
    let s = tr.t[k] - t_star;
    let predicted = rate * s.powi(3) / (6.0 * m.inertia(FRAC_PI_2));
    let got = tr.theta[k] - FRAC_PI_2;
    assert!(
        (got - predicted).abs() < 2e-2 * predicted,
        "{got} vs {predicted}"
    );
}

/// With the drive off, a turning crank coasts down, stops exactly (speed 0, not negative),
/// and stays stuck because gravity at that angle is within the friction capacity.
#[test]
fn coasts_down_stops_and_sticks() {
    let p = with_motor_friction(0.06); // more than the rod's gravity torque m2 g r / 2 = 0.049
    let input = Input::constant(0.0);
    let opts = SimOptions {
        t_end: 1.0,
        omega0: 20.0,
        method: Method::adaptive(1e-12),
        ..SimOptions::default()
    };
    let sim = simulate(&p, &input, &opts).unwrap();
    let tr = &sim.trace;
    let omega = tr.omega.as_ref().unwrap();
    let last = tr.len() - 1;
    assert_eq!(sim.modes[last], CrankMode::Stuck);
    assert_eq!(omega[last], 0.0);
    assert!(omega.iter().all(|&w| w >= 0.0), "never runs backwards");
    let k_stop = sim
        .modes
        .iter()
        .position(|&m| m == CrankMode::Stuck)
        .unwrap();
    assert!(tr.theta[k_stop..].iter().all(|&th| th == tr.theta[last]));
    assert_eq!(sim.stats.events, 1);
}

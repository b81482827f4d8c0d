//! Tests of the axis kind: the regressor against the equation, energy balance, exact
//! solutions, stick-slip, convergence order and the JSON.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::regressor::{columns_of, params_from};
use super::*;
use crate::integrate::Method;
use crate::mechanism::Mechanism;
use crate::{Input, Params, SimOptions};

fn all_effects(rng: &mut ChaCha8Rng) -> AxisParams {
    let mut p = AxisParams::inertia_only(rng.random_range(1.0..100.0));
    p.effects = AxisEffects {
        viscous_friction: Some(ViscousFriction {
            f_v: rng.random_range(0.0..200.0),
        }),
        coulomb_friction: Some(CoulombFriction {
            f_c: rng.random_range(0.0..20.0),
        }),
        offset_force: Some(OffsetForce {
            f_0: rng.random_range(-5.0..5.0),
        }),
        asymmetric_friction: Some(AsymmetricFriction {
            f_c_pos: rng.random_range(0.0..3.0),
            f_c_neg: rng.random_range(0.0..3.0),
            f_v_pos: rng.random_range(-20.0..20.0),
            f_v_neg: rng.random_range(-20.0..20.0),
        }),
        position_ripple: Some(PositionRipple {
            a: rng.random_range(0.0..3.0),
            period: rng.random_range(0.001..0.05),
            psi: rng.random_range(-3.0..3.0),
        }),
    };
    p
}

/// `X p - u` is the model's equation residual at random states, every effect on.
#[test]
fn regressor_reproduces_the_equation() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..2000 {
        let p = all_effects(&mut rng);
        let model = AxisModel::new(&p).unwrap();
        let (cols, coef) = columns_of(&p);
        let q = rng.random_range(-0.2..0.2);
        let qd = rng.random_range(-0.3..0.3) * rng.random_range(0.0..1.0_f64).round();
        let qdd = rng.random_range(-5.0..5.0);
        let u = rng.random_range(-100.0..100.0);
        let xp: f64 = cols
            .iter()
            .zip(&coef)
            .map(|(c, v)| c.value(q, qd, qdd) * v)
            .sum();
        let r = model.equation_residual(q, qd, qdd, u);
        assert!(
            (xp - u - r).abs() < 1e-9 * (1.0 + u.abs()),
            "{xp} - {u} vs {r}"
        );
        // And the coefficients map back to the same parameters.
        let back = params_from(&cols, &coef);
        assert_eq!(back.effects.identifiers(), p.effects.identifiers());
        let (_, coef2) = columns_of(&back);
        for (a, b) in coef.iter().zip(&coef2) {
            assert!((a - b).abs() < 1e-12 * (1.0 + a.abs()));
        }
    }
}

/// Work-energy balance along a simulated trajectory with stick-slip: the change of
/// (1/2) m q_d^2 + V(q) equals the integral of the non-conservative power.
#[test]
fn energy_balance_with_stick_slip() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..4 {
        let mut p = all_effects(&mut rng);
        p.mechanism.m = 10.0;
        let model = AxisModel::new(&p).unwrap();
        let force = Input::parse("multisine:amp=60,freqs=0.5;1;2;3", 4.0).unwrap();
        let opts = SimOptions {
            t_end: 4.0,
            dt: 1e-4,
            method: Method::Rk4 {
                steps_per_sample: 1,
            },
            ..SimOptions::default()
        };
        let sim = simulate_axis(&model, &force, &opts).unwrap();
        let energy = |k: usize| model.kinetic_energy(sim.qd[k]) + model.potential_energy(sim.q[k]);
        let mut work = 0.0;
        let mut worst: f64 = 0.0;
        for k in 1..sim.t.len() {
            let h = sim.t[k] - sim.t[k - 1];
            // trapezoid on the power, with u held at its sample values (smooth input)
            let pw0 = model.power(sim.qd[k - 1], force.iq(sim.t[k - 1]));
            let pw1 = model.power(sim.qd[k], force.iq(sim.t[k]));
            work += 0.5 * h * (pw0 + pw1);
            worst = worst.max((energy(k) - energy(0) - work).abs());
        }
        let scale = sim.qd.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let stuck = sim
            .modes
            .iter()
            .filter(|m| **m == crate::simulate::CrankMode::Stuck);
        assert!(stuck.count() > 0 || scale > 0.0);
        assert!(worst < 1e-4 * (1.0 + 0.5 * 10.0 * scale * scale), "{worst}");
    }
}

/// Coulomb friction holds the axis while |u - f_0| <= f_c, and above it the exact solution
/// q_d = (u - f_c - f_0)/f_v (1 - exp(-f_v t / m)) follows.
#[test]
fn coulomb_stick_and_slide_exactly() {
    let mut p = AxisParams::inertia_only(95.0);
    p.effects.viscous_friction = Some(ViscousFriction { f_v: 200.0 });
    p.effects.coulomb_friction = Some(CoulombFriction { f_c: 20.0 });
    p.effects.offset_force = Some(OffsetForce { f_0: -3.0 });
    let model = AxisModel::new(&p).unwrap();
    let opts = SimOptions {
        t_end: 2.0,
        dt: 1e-3,
        ..SimOptions::default()
    };
    // 16 N: |16 + 3| < 20, stuck
    let held = simulate_axis(&model, &Input::constant(16.0), &opts).unwrap();
    assert!(held.q.iter().all(|q| *q == 0.0));
    // -24 N: |-24 + 3| > 20 backward; 40 N forward
    for u in [40.0, -24.0] {
        let sim = simulate_axis(&model, &Input::constant(u), &opts).unwrap();
        let drive: f64 = u + 3.0; // u - f_0
        let net = drive - 20.0 * drive.signum();
        for (k, t) in sim.t.iter().enumerate() {
            let exact = net / 200.0 * (1.0 - (-200.0 * t / 95.0).exp());
            assert!((sim.qd[k] - exact).abs() < 1e-9, "u {u} t {t}");
        }
    }
}

/// Asymmetric friction: a square force settles at different speeds each way,
/// (U - f_c_pos)/(f_v + f_v_pos) forward and -(U - f_c_neg)/(f_v + f_v_neg) backward.
#[test]
fn asymmetric_friction_steady_speeds() {
    let mut p = AxisParams::inertia_only(1.0);
    p.effects.viscous_friction = Some(ViscousFriction { f_v: 50.0 });
    p.effects.asymmetric_friction = Some(AsymmetricFriction {
        f_c_pos: 5.0,
        f_c_neg: 9.0,
        f_v_pos: 10.0,
        f_v_neg: -10.0,
    });
    let model = AxisModel::new(&p).unwrap();
    let opts = SimOptions {
        t_end: 4.0,
        dt: 1e-3,
        ..SimOptions::default()
    };
    let sim = simulate_axis(
        &model,
        &Input::parse("square:amp=30,period=2", 4.0).unwrap(),
        &opts,
    )
    .unwrap();
    let at = |t: f64| sim.qd[(t / 1e-3).round() as usize];
    assert!((at(0.99) - 25.0 / 60.0).abs() < 1e-9, "{}", at(0.99));
    assert!((at(1.99) + 21.0 / 40.0).abs() < 1e-9, "{}", at(1.99));
}

/// The shared RK4 keeps fourth order on the axis (smooth case: viscous, offset, ripple).
#[test]
fn rk4_is_fourth_order_on_the_axis() {
    let mut p = AxisParams::inertia_only(2.0);
    p.effects.viscous_friction = Some(ViscousFriction { f_v: 3.0 });
    p.effects.offset_force = Some(OffsetForce { f_0: 0.5 });
    p.effects.position_ripple = Some(PositionRipple {
        a: 4.0,
        period: 0.2,
        psi: 0.3,
    });
    let model = AxisModel::new(&p).unwrap();
    let force = Input::parse("sine:amp=20,freq=1", 1.0).unwrap();
    let run = |steps| {
        let opts = SimOptions {
            t_end: 1.0,
            dt: 0.05,
            method: Method::Rk4 {
                steps_per_sample: steps,
            },
            ..SimOptions::default()
        };
        simulate_axis(&model, &force, &opts).unwrap().q
    };
    let reference = run(512);
    let err = |q: Vec<f64>| {
        q.iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let e1 = err(run(4));
    let e2 = err(run(8));
    let order = (e1 / e2).log2();
    assert!((3.6..4.4).contains(&order), "order {order} ({e1}, {e2})");
}

#[test]
fn json_kinds_are_checked() {
    let text = AxisParams::emps_reference().to_json_pretty();
    // An axis file where a slider-crank's is needed, and the other way round.
    let e = Params::from_json_str(&text).unwrap_err().to_string();
    assert!(e.contains("`axis`") && e.contains("`slider_crank`"), "{e}");
    let e = AxisParams::from_json_str(&Params::paper().to_json_pretty())
        .unwrap_err()
        .to_string();
    assert!(e.contains("`slider_crank`"), "{e}");
    let e = AxisParams::from_json_str(r#"{"kind": "axis", "mechanism": {"m": 1, "r": 2}}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field `r`"), "{e}");
    let e = Params::from_json_str(r#"{"kind": "gantry"}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("gantry"), "{e}");
    let e = AxisParams::from_json_str(
        r#"{"kind": "axis", "mechanism": {"m": 1},
            "effects": {"coulomb_friction": {"f_c": -2}}}"#,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("effects.coulomb_friction.f_c"), "{e}");
    // A result file's "parameters" member is accepted.
    let wrapped = format!("{{\"method\": \"ls\", \"parameters\": {text}}}");
    assert_eq!(
        AxisParams::from_json_str(&wrapped).unwrap(),
        AxisParams::emps_reference()
    );
}

//! Convergence order of the paper's RK4 on the Sec. 5.2 run (friction included: the slider's
//! dead centres are located step boundaries), and sampled-trace consistency: finite
//! differences of x_B, theta and omega match v_B, omega and alpha.

use sc_core::integrate::Method;
use sc_core::{simulate, Input, Params, SimOptions};
use sc_workspace_tests::max_abs_diff;

fn theta_at(method: Method, dt: f64) -> Vec<f64> {
    let input = Input::parse("const:0.4", 2.0).unwrap();
    let opts = SimOptions {
        dt,
        method,
        ..SimOptions::default()
    };
    simulate(&Params::paper(), &input, &opts)
        .unwrap()
        .trace
        .theta
}

#[test]
fn rk4_error_falls_sixteenfold_when_the_step_halves() {
    // Output every 10 ms; RK4 steps of 2, 1, 0.5 and 0.25 ms.
    let reference = theta_at(Method::adaptive(1e-13), 0.01);
    let errors: Vec<f64> = [5u32, 10, 20, 40]
        .iter()
        .map(|&n| {
            let th = theta_at(
                Method::Rk4 {
                    steps_per_sample: n,
                },
                0.01,
            );
            max_abs_diff(&th, &reference)
        })
        .collect();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        println!(
            "RK4 error {:.2e} -> {:.2e} rad: ratio {ratio:.2}",
            w[0], w[1]
        );
        assert!((ratio - 16.0).abs() <= 0.2 * 16.0, "ratio {ratio}");
    }
}

/// Largest error of central differences of (x_B, theta, omega) against (v_B, omega, alpha).
fn fd_errors(dt: f64) -> [f64; 3] {
    let mut p = Params::paper();
    p.load.f_b = 0.0; // no friction corners: every channel is smooth
    let input = Input::parse("sine:offset=0.3,amp=0.3,freq=2", 1.0).unwrap();
    let opts = SimOptions {
        t_end: 1.0,
        dt,
        method: Method::adaptive(1e-13),
        ..SimOptions::default()
    };
    let tr = simulate(&p, &input, &opts).unwrap().trace;
    let cd = |v: &[f64]| -> Vec<f64> { v.windows(3).map(|w| (w[2] - w[0]) / (2.0 * dt)).collect() };
    let inner = |v: &[f64]| v[1..v.len() - 1].to_vec();
    let (omega, alpha) = (tr.omega.as_ref().unwrap(), tr.alpha.as_ref().unwrap());
    let (x_b, v_b) = (tr.x_b.as_ref().unwrap(), tr.v_b.as_ref().unwrap());
    [
        max_abs_diff(&cd(x_b), &inner(v_b)),
        max_abs_diff(&cd(&tr.theta), &inner(omega)),
        max_abs_diff(&cd(omega), &inner(alpha)),
    ]
}

/// Central differences of the sampled trace converge to its derivative channels at second
/// order: the channels are the derivatives of what the trace samples.
#[test]
fn sampled_channels_are_consistent_derivatives() {
    let coarse = fd_errors(4e-4);
    let fine = fd_errors(2e-4);
    for (i, name) in ["v_B", "omega", "alpha"].iter().enumerate() {
        let ratio = coarse[i] / fine[i];
        println!(
            "FD of the trace vs {name}: {:.2e} -> {:.2e}, ratio {ratio:.2}",
            coarse[i], fine[i]
        );
        assert!((ratio - 4.0).abs() < 0.8, "{name}: ratio {ratio}");
    }
    assert!(fine[0] < 2e-5, "v_B error {}", fine[0]);
}

//! central_difference: exact on quadratics, second order on a sine.

use super::super::central_difference;

#[test]
fn exact_on_quadratics_interior_and_ends() {
    let dt = 0.01;
    let (a, b, c) = (0.7, -1.3, 2.9);
    let t: Vec<f64> = (0..50).map(|k| 0.3 + k as f64 * dt).collect();
    let x: Vec<f64> = t.iter().map(|&t| a + b * t + c * t * t).collect();
    let d = central_difference(&x, dt);
    assert_eq!(d.len(), x.len());
    for (k, (&tk, &dk)) in t.iter().zip(&d).enumerate() {
        let exact = b + 2.0 * c * tk;
        assert!((dk - exact).abs() < 1e-10, "sample {k}: {dk} vs {exact}");
    }
}

/// Largest error of the central difference of sin(w t) on [0, 1] s, interior and ends.
fn sine_errors(dt: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * 3.0;
    let n = (1.0 / dt).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let x: Vec<f64> = t.iter().map(|&t| (w * t).sin()).collect();
    let d = central_difference(&x, dt);
    let err: Vec<f64> = t
        .iter()
        .zip(&d)
        .map(|(&t, &d)| (d - w * (w * t).cos()).abs())
        .collect();
    let interior = err[1..n - 1].iter().fold(0.0_f64, |m, &e| m.max(e));
    (interior, err[0].max(err[n - 1]))
}

#[test]
fn second_order_convergence_on_a_sine() {
    let (i1, e1) = sine_errors(1e-3);
    let (i2, e2) = sine_errors(5e-4);
    let (ri, re) = (i1 / i2, e1 / e2);
    assert!((ri - 4.0).abs() < 0.05, "interior error ratio {ri}");
    assert!((re - 4.0).abs() < 0.1, "end error ratio {re}");
    // Interior error is dt^2 w^3 / 6 at the extreme.
    let w = 2.0 * std::f64::consts::PI * 3.0;
    let predicted = 1e-6 * w.powi(3) / 6.0;
    assert!(
        (i1 / predicted - 1.0).abs() < 0.01,
        "interior error {i1}, predicted {predicted}"
    );
}

#[test]
fn short_inputs() {
    assert!(central_difference(&[], 0.1).is_empty());
    assert_eq!(central_difference(&[3.0], 0.1), vec![0.0]);
    let d = central_difference(&[1.0, 2.0], 0.5);
    assert_eq!(d, vec![2.0, 2.0]);
    let d = central_difference(&[0.0, 1.0, 4.0], 1.0); // t^2 at t = 0, 1, 2
    assert_eq!(d, vec![0.0, 2.0, 4.0]);
}

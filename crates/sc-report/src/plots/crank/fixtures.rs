//! Sample and hostile [`Curves`] for the tests of the slider-crank figures and the timeline.

use std::f64::consts::{PI, TAU};

use sc_core::diagnose::{CandidateBar, Curves, HoldoutCurves};

/// Two held-out pieces (a tail and a validation trace whose clocks overlap) with a sine
/// omega, a baseline that misses a position-dependent torque and an extended model that
/// catches most of it; ten candidates with mixed signs and 1e6 magnitudes.
pub(crate) fn sample_curves() -> Curves {
    let piece = |name: &str, t0: f64, n: usize| {
        let t: Vec<f64> = (0..n).map(|i| t0 + i as f64 * 0.005).collect();
        let omega = |t: f64, err: f64| 8.0 + 3.0 * (2.0 * PI * 0.7 * t).sin() + err * t.sin();
        let theta = |t: f64, err: f64| {
            8.0 * t - 3.0 / (2.0 * PI * 0.7) * (2.0 * PI * 0.7 * t).cos() + err * t * t
        };
        let residual_t: Vec<f64> = t[5..n - 5].to_vec();
        let angle: Vec<f64> = residual_t
            .iter()
            .map(|&t| theta(t, 0.0).rem_euclid(TAU))
            .collect();
        let ripple = |a: f64, k: f64| 0.4 * k * (6.0 * a).sin() + 0.05 * (37.0 * a).cos();
        HoldoutCurves {
            name: name.to_string(),
            theta_measured: t
                .iter()
                .map(|&t| theta(t, 0.0) + 0.01 * (50.0 * t).sin())
                .collect(),
            theta_baseline: t.iter().map(|&t| theta(t, -0.3)).collect(),
            theta_extended: t.iter().map(|&t| theta(t, -0.02)).collect(),
            omega_measured: t
                .iter()
                .map(|&t| omega(t, 0.0) + 0.05 * (80.0 * t).sin())
                .collect(),
            omega_baseline: t.iter().map(|&t| omega(t, -0.8)).collect(),
            omega_extended: t.iter().map(|&t| omega(t, -0.05)).collect(),
            residual_baseline: angle.iter().map(|&a| ripple(a, 1.0)).collect(),
            residual_extended: angle.iter().map(|&a| ripple(a, 0.1)).collect(),
            residual_angle: angle,
            residual_t,
            t,
        }
    };
    let bars = [
        ("coulomb_friction", -1.2e6, true),
        ("viscous_friction", -350.0, true),
        ("torque_ripple (k = 6)", -4.2e4, true),
        ("torque_ripple (k = 2)", 12.0, false),
        ("stribeck", -3.0, false),
        ("backlash", 2.5e6, false),
        ("link_compliance", 0.4, false),
        ("motor_inertia_offset", -8.0, false),
        ("slider_friction (position dependent)", 950.0, false),
        ("gravity_offset", 0.0, false),
    ];
    Curves {
        holdout: vec![
            piece("run1.csv (held out)", 8.0, 800),
            piece("val1.csv", 0.0, 1200),
        ],
        candidates: bars
            .iter()
            .map(|&(label, delta_bic, selected)| CandidateBar {
                label: label.to_string(),
                delta_bic,
                selected,
            })
            .collect(),
        threshold: -10.0,
    }
}

/// Curves with everything that can go wrong: NaN and inf, absurd magnitudes, ragged and
/// single-sample series, a constant series, a piece without times, NaN threshold.
pub(crate) fn hostile_curves() -> Curves {
    let nasty = vec![
        1.0,
        f64::NAN,
        f64::INFINITY,
        1e308,
        -1e308,
        2.0,
        f64::NEG_INFINITY,
    ];
    let ragged = HoldoutCurves {
        name: "ragged".repeat(50),
        t: vec![0.0, 0.1, f64::NAN, 0.3, 0.4, 0.5, 0.6],
        theta_measured: nasty.clone(),
        theta_baseline: vec![1e300, -1e300],
        theta_extended: vec![],
        omega_measured: vec![3.0; 7],
        omega_baseline: vec![f64::NAN; 7],
        omega_extended: vec![3.0],
        residual_t: vec![0.2],
        residual_angle: vec![-1.0, 100.0, f64::NAN],
        residual_baseline: nasty.clone(),
        residual_extended: vec![5.0],
    };
    let no_time = HoldoutCurves {
        name: "no time".into(),
        t: vec![f64::NAN; 3],
        theta_measured: vec![1.0; 3],
        ..HoldoutCurves::default()
    };
    let bar = |label: &str, delta_bic: f64| CandidateBar {
        label: label.into(),
        delta_bic,
        selected: true,
    };
    Curves {
        holdout: vec![ragged, no_time, HoldoutCurves::default()],
        candidates: vec![
            bar("nan", f64::NAN),
            bar("inf", f64::INFINITY),
            bar("huge", -1e308),
            bar("-inf", f64::NEG_INFINITY),
            bar("", 1e-300),
            bar(&"x".repeat(300), -5.0),
        ],
        threshold: f64::NAN,
    }
}

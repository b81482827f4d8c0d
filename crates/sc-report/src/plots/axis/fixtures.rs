//! A sample and a hostile set of [`AxisCurves`] and [`Summary`] for the tests of the axis
//! figures.

use std::f64::consts::PI;

use sc_core::axis::diagnose::AxisCurves;

use super::{BinnedMeans, RungBar, Summary};

/// Two held-out records (the second's clock overlapping the first's) of a sine velocity
/// with Coulomb and viscous friction the inertia-only model misses, a few rest gaps and a
/// pulse train in the final residual; a five-rung ladder. In closed loop, a quantised sine
/// tracking error of about 20 µm, simulated off by ±0.8 µm, and a closed-loop force off by
/// ±1.5 N (RMS position error 0.800 µm, RMS force error 1.50 N).
pub(super) fn sample() -> (AxisCurves, Summary) {
    let mut c = AxisCurves::default();
    for (t0, n) in [(0.0, 1500), (0.0, 900)] {
        let vt: Vec<f64> = (0..n).map(|i| t0 + i as f64 * 0.005).collect();
        let v: Vec<f64> = vt
            .iter()
            .map(|t| 0.12 * (2.0 * PI * 0.4 * t).sin())
            .collect();
        let moving: Vec<usize> = (0..n).filter(|&i| v[i].abs() > 0.002).collect();
        let t: Vec<f64> = moving.iter().map(|&i| vt[i]).collect();
        let q_dd = |t: f64| 0.12 * 2.0 * PI * 0.4 * (2.0 * PI * 0.4 * t).cos();
        let friction = |v: f64| 25.0 * v.signum() + 200.0 * v;
        let pulse = |t: f64| if (t % 0.48) < 0.02 { 15.0 } else { 0.0 };
        let force: Vec<f64> = moving
            .iter()
            .map(|&i| 95.0 * q_dd(vt[i]) + friction(v[i]) + pulse(vt[i]))
            .collect();
        let base: Vec<f64> = t.iter().map(|&t| 95.0 * q_dd(t)).collect();
        let fin: Vec<f64> = moving
            .iter()
            .map(|&i| 95.0 * q_dd(vt[i]) + friction(v[i]) + 0.5 * (7.0 * vt[i]).sin())
            .collect();
        c.residual_baseline
            .push(force.iter().zip(&base).map(|(f, p)| f - p).collect());
        c.residual_final
            .push(force.iter().zip(&fin).map(|(f, p)| f - p).collect());
        c.velocity_final.push(
            vt.iter()
                .zip(&v)
                .map(|(t, v)| v + 0.004 * t.sin())
                .collect(),
        );
        // Closed loop, all samples (at rest too), the errors alternating every 0.5 s.
        let sign = |i: usize| if (i / 100) % 2 == 0 { 1.0 } else { -1.0 };
        let tracking: Vec<f64> = vt
            .iter()
            .map(|t| (20e-6 * (2.0 * PI * 0.4 * t + 0.6).sin() / 5e-8).round() * 5e-8)
            .collect();
        let cl_force: Vec<f64> = vt
            .iter()
            .zip(&v)
            .map(|(&t, &v)| 95.0 * q_dd(t) + friction(v))
            .collect();
        c.closed_loop_tracking_final.push(
            tracking
                .iter()
                .enumerate()
                .map(|(i, q)| q + 0.8e-6 * sign(i))
                .collect(),
        );
        c.closed_loop_force_final.push(
            cl_force
                .iter()
                .enumerate()
                .map(|(i, u)| u + 1.5 * sign(i))
                .collect(),
        );
        c.closed_loop_tracking.push(tracking);
        c.closed_loop_force.push(cl_force);
        c.closed_loop_t.push(vt.clone());
        c.force.push(force);
        c.predicted_baseline.push(base);
        c.predicted_final.push(fin);
        c.t.push(t);
        c.velocity.push(v);
        c.velocity_t.push(vt);
    }
    let centres: Vec<f64> = (0..12).map(|k| -0.13 + k as f64 * 0.0236).collect();
    let binned = |step: f64| BinnedMeans {
        mean: centres
            .iter()
            .map(|&v| step * v.signum() + 200.0 * v)
            .collect(),
        count: vec![400; 12],
        centres: centres.clone(),
    };
    let rung = |label: &str, force_rms, velocity_rms, delta_bic| RungBar {
        label: label.into(),
        force_rms,
        velocity_rms,
        delta_bic,
    };
    let summary = Summary {
        names: vec!["pulses.csv".into(), "other.csv".into()],
        rungs: vec![
            rung("inertia only", 38.9, Some(0.477), None),
            rung("+ viscous_friction", 10.5, Some(0.0173), Some(-381.5)),
            rung("+ coulomb_friction", 5.44, Some(0.0158), Some(-201.6)),
            rung("+ offset_force", 4.35, Some(0.00645), Some(-65.5)),
            rung("+ asymmetric_friction", 4.09, Some(0.0049), Some(-96.6)),
        ],
        binned: [binned(25.0), binned(0.5)],
        final_effects: 4,
        closed_loop: true,
    };
    (c, summary)
}

/// Curves and a summary with everything that can go wrong: NaN and inf, absurd values,
/// ragged and single-sample records, records missing from some curves, a failed simulation.
pub(super) fn hostile() -> (AxisCurves, Summary) {
    let nasty = vec![
        1.0,
        f64::NAN,
        f64::INFINITY,
        1e308,
        -1e308,
        2.0,
        f64::NEG_INFINITY,
    ];
    let c = AxisCurves {
        t: vec![
            vec![0.0, 0.1, f64::NAN, 0.3, 0.4, 0.5, 0.6],
            vec![f64::NAN; 3],
            vec![],
        ],
        force: vec![nasty.clone(), vec![1.0]],
        predicted_baseline: vec![vec![1e300, -1e300]],
        predicted_final: vec![],
        velocity_t: vec![vec![0.0, 0.2, 0.1], vec![1.0]],
        velocity: vec![nasty.clone()],
        velocity_final: vec![vec![f64::NAN; 2]],
        residual_baseline: vec![nasty.clone(), vec![3.0]],
        residual_final: vec![vec![5.0]],
        labels: vec!["x".repeat(300)],
        ladder_force_rms: vec![f64::NAN],
        closed_loop_t: vec![
            vec![0.0, 0.1, 0.2, f64::INFINITY, 0.4, 0.5, 0.6],
            vec![],
            vec![2.0],
        ],
        closed_loop_tracking: vec![nasty.clone(), vec![1.0]],
        closed_loop_tracking_final: vec![vec![1e300, -1e300, f64::NAN]],
        closed_loop_force: vec![],
        closed_loop_force_final: vec![nasty.clone(), vec![], vec![f64::NAN]],
    };
    let rung = |force_rms, velocity_rms, delta_bic| RungBar {
        label: "y".repeat(200),
        force_rms,
        velocity_rms,
        delta_bic,
    };
    let summary = Summary {
        names: vec![],
        rungs: vec![
            rung(f64::NAN, None, None),
            rung(f64::INFINITY, Some(0.0), Some(f64::NAN)),
            rung(1e308, Some(-1.0), Some(-1e308)),
            rung(0.0, Some(1e-300), Some(f64::INFINITY)),
            rung(3.0, Some(f64::NAN), Some(2.0)),
        ],
        binned: [
            BinnedMeans {
                centres: vec![f64::NAN, 1.0],
                mean: vec![1.0, f64::INFINITY, 3.0],
                count: vec![0, 5],
            },
            BinnedMeans::default(),
        ],
        final_effects: 0,
        closed_loop: false,
    };
    (c, summary)
}

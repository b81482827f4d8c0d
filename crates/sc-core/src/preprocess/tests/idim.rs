//! idim on a synthetic record with known derivatives and a known inverse model.

use super::super::{idim, IdimOptions, Prepared};
use super::{lstsq, sine_fit};
use std::f64::consts::PI;

/// (amplitude m, frequency Hz, phase rad) of the motion's sines.
const MOTION: [(f64, f64, f64); 3] = [(0.05, 0.3, 0.0), (0.02, 0.7, 1.0), (0.01, 1.9, 2.0)];

/// q, qd, qdd of the motion at time t.
fn motion(t: f64) -> (f64, f64, f64) {
    MOTION
        .iter()
        .fold((0.0, 0.0, 0.0), |(q, qd, qdd), &(a, f, p)| {
            let w = 2.0 * PI * f;
            let s = (w * t + p).sin();
            let c = (w * t + p).cos();
            (q + a * s, qd + a * w * c, qdd - a * w * w * s)
        })
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

#[test]
fn synthetic_record_derivatives_decimation_and_inverse_model() {
    let (m, fv, f0) = (95.0, 200.0, -3.0);
    let n = 10_001; // 10 s at 1 kHz
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let (mut q, mut qd, mut qdd) = (Vec::new(), Vec::new(), Vec::new());
    for &tk in &t {
        let (a, b, c) = motion(tk);
        q.push(a);
        qd.push(b);
        qdd.push(c);
    }
    let u: Vec<f64> = (0..n).map(|k| m * qdd[k] + fv * qd[k] + f0).collect();
    let p = idim(&t, &q, &u, &[("qd_true", &qd)], &IdimOptions::default()).unwrap();

    // The documented automatic choices at 1 kHz.
    let r = &p.report;
    assert_eq!(r.order, 4);
    assert_eq!(r.cutoff_hz, 100.0);
    assert!((r.sample_rate_hz - 1000.0).abs() < 1e-9);
    assert_eq!(r.decimate, 5);
    assert!((r.trim_s - 0.1).abs() < 1e-15);
    assert_eq!(r.trimmed_samples_each_end, 100);
    assert_eq!(r.samples_in, n);
    // Kept: 100, 105, ..., 9900.
    assert_eq!(r.samples_out, (9900 - 100) / 5 + 1);
    assert_eq!(p.index.len(), r.samples_out);
    assert_eq!(p.index[0], 100);
    assert_eq!(*p.index.last().unwrap(), 9900);
    assert!(p.index.windows(2).all(|w| w[1] - w[0] == 5));
    for col in [&p.t, &p.q, &p.qd, &p.qdd, &p.u, &p.others[0].1] {
        assert_eq!(col.len(), r.samples_out);
    }
    assert_eq!(p.others[0].0, "qd_true");
    for (i, &k) in p.index.iter().enumerate() {
        assert_eq!(p.t[i], t[k]);
    }

    // Derivatives against the analytic ones at the kept instants. Expected errors: the
    // central difference's (w dt)^2 / 6 ~ 2e-5 for qd, (2 w dt)^2 / 6 ~ 1e-4 for qdd (two
    // differences: a stencil of half-width 2), the filter's |H|^2 - 1 ~ 1e-14 at 2 Hz.
    let tol = |x: &[f64]| 5e-4 * max_abs(x);
    for (i, &k) in p.index.iter().enumerate() {
        assert!((p.q[i] - q[k]).abs() < 1e-6 * max_abs(&q), "q at {k}");
        assert!(
            (p.qd[i] - qd[k]).abs() < tol(&qd),
            "qd at {k}: {} vs {}",
            p.qd[i],
            qd[k]
        );
        assert!(
            (p.qdd[i] - qdd[k]).abs() < tol(&qdd),
            "qdd at {k}: {} vs {}",
            p.qdd[i],
            qdd[k]
        );
        assert!(
            (p.others[0].1[i] - qd[k]).abs() < 1e-6 * max_abs(&qd),
            "qd_true at {k}"
        );
    }

    // Inverse model by least squares on the prepared record.
    let ones = vec![1.0; p.t.len()];
    let est = lstsq(&[&p.qdd, &p.qd, &ones], &p.u);
    for (name, e, truth) in [("m", est[0], m), ("f_v", est[1], fv), ("f0", est[2], f0)] {
        assert!(((e - truth) / truth).abs() < 1e-3, "{name}: {e} vs {truth}");
    }
}

#[test]
fn u_and_other_columns_get_the_same_filter_as_q() {
    // One signal with content at and above the cutoff, fed as q, u and an extra column: the
    // three prepared columns are identical (parallel filtering), and the 100 Hz component
    // comes out at the squared Butterworth gain 1/2.
    let n = 3001;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let x: Vec<f64> = t
        .iter()
        .map(|&t| (2.0 * PI * 2.0 * t).sin() + 0.3 * (2.0 * PI * 100.0 * t).sin())
        .collect();
    let opts = IdimOptions {
        decimate: Some(1),
        ..IdimOptions::default()
    };
    let p = idim(&t, &x, &x, &[("x", &x)], &opts).unwrap();
    assert_eq!(p.q, p.u);
    assert_eq!(p.q, p.others[0].1);
    let residual: Vec<f64> =
        p.t.iter()
            .zip(&p.q)
            .map(|(&t, &q)| q - (2.0 * PI * 2.0 * t).sin())
            .collect();
    let (amp, phase) = sine_fit(&p.t, &residual, 100.0);
    assert!(
        (amp - 0.15).abs() < 1e-4,
        "100 Hz amplitude {amp}, expected 0.3 / 2"
    );
    assert!(phase.abs() < 1e-4, "phase {phase}");
}

#[test]
fn explicit_options_are_used_as_given() {
    let n = 2000;
    let t: Vec<f64> = (0..n).map(|k| 0.5 + k as f64 * 2e-3).collect(); // 500 Hz, t0 = 0.5 s
    let q: Vec<f64> = t.iter().map(|&t| (2.0 * PI * t).sin()).collect();
    let opts = IdimOptions {
        order: 2,
        cutoff_hz: Some(40.0),
        decimate: Some(3),
        trim_s: Some(0.05),
        held_force: false,
    };
    let p = idim(&t, &q, &q, &[], &opts).unwrap();
    let r = &p.report;
    assert_eq!((r.order, r.cutoff_hz, r.decimate), (2, 40.0, 3));
    assert!((r.sample_rate_hz - 500.0).abs() < 1e-6);
    assert_eq!(r.trimmed_samples_each_end, 25);
    assert_eq!(p.index[0], 25);
    assert!(*p.index.last().unwrap() <= n - 1 - 25);
    assert_eq!(r.samples_out, (n - 50 - 1) / 3 + 1);
    assert!(p.others.is_empty());
    // Automatic values at 500 Hz: cutoff min(100, 0.2 fs) = 100 Hz, decimate 2, trim 0.1 s.
    let p = idim(&t, &q, &q, &[], &IdimOptions::default()).unwrap();
    let r = &p.report;
    assert!((r.cutoff_hz - 100.0).abs() < 1e-9); // 0.2 fs, fs from a rounded step
    assert_eq!((r.decimate, r.trimmed_samples_each_end), (2, 50));
    // At 100 Hz: cutoff 20 Hz, decimate 2, trim 0.5 s = 50 samples.
    let t100: Vec<f64> = (0..n).map(|k| k as f64 * 1e-2).collect();
    let p = idim(&t100, &q, &q, &[], &IdimOptions::default()).unwrap();
    let r = &p.report;
    assert!((r.cutoff_hz - 20.0).abs() < 1e-9);
    assert_eq!((r.decimate, r.trimmed_samples_each_end), (2, 50));
}

#[test]
fn report_serialises_with_stable_names() {
    let n = 500;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let q: Vec<f64> = t.iter().map(|&t| t * t).collect();
    let p = idim(&t, &q, &q, &[], &IdimOptions::default()).unwrap();
    let v = serde_json::to_value(&p.report).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    for key in [
        "order",
        "cutoff_hz",
        "sample_rate_hz",
        "decimate",
        "trim_s",
        "trimmed_samples_each_end",
        "samples_in",
        "samples_out",
        "filter",
        "derivative",
    ] {
        assert!(keys.contains(&key), "missing {key} in {keys:?}");
    }
    assert_eq!(v["filter"], "butterworth forward-backward (zero phase)");
    assert_eq!(v["derivative"], "central differences");
}

/// A pure inertia driven by a force held over each sample period (zero-order hold), integrated
/// exactly: with `held_force` the prepared force equals m times the prepared acceleration to
/// round-off; as recorded, it leads by half a sample (an error of order dt u_dot).
#[test]
fn a_held_force_is_aligned_with_the_acceleration() {
    let (n, dt, m) = (4001, 1e-3, 20.0);
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let u: Vec<f64> = t
        .iter()
        .map(|&t| 150.0 * (2.0 * PI * 0.7 * t).sin() + 60.0 * (2.0 * PI * 9.0 * t).cos())
        .collect();
    // Exact ZOH solution of m q_dd = u.
    let (mut q, mut v) = (vec![0.0; n], 0.0);
    for k in 0..n - 1 {
        q[k + 1] = q[k] + v * dt + u[k] * dt * dt / (2.0 * m);
        v += u[k] * dt / m;
    }
    let worst = |p: &Prepared| {
        p.u.iter()
            .zip(&p.qdd)
            .map(|(u, a)| (u - m * a).abs())
            .fold(0.0, f64::max)
    };
    let held = IdimOptions {
        held_force: true,
        ..IdimOptions::default()
    };
    let aligned = idim(&t, &q, &u, &[], &held).unwrap();
    let recorded = idim(&t, &q, &u, &[], &IdimOptions::default()).unwrap();
    assert_eq!(
        aligned.report.force_alignment,
        "held: (u[k-2] + 3 u[k-1] + 3 u[k] + u[k+1]) / 8"
    );
    assert_eq!(recorded.report.force_alignment, "as recorded");
    eprintln!(
        "max |u - m qdd|: aligned {:.2e} N, as recorded {:.2e} N",
        worst(&aligned),
        worst(&recorded)
    );
    // Round-off of q (~1e-16 relative of a few metres) through two differences over dt^2.
    assert!(worst(&aligned) < 1e-5, "aligned: {}", worst(&aligned));
    // Half a sample of a 150 N, 0.7 Hz and a 60 N, 9 Hz force: about dt/2 |u_dot| ~ 1.7 N.
    assert!(worst(&recorded) > 0.5, "as recorded: {}", worst(&recorded));
}

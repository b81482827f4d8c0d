//! filtfilt_lowpass against scipy and against the Butterworth response.

use super::super::filtfilt_lowpass;
use super::sine_fit;
use std::f64::consts::PI;

const FIXTURE: &str = include_str!("../../../tests/fixtures/filtfilt_scipy.csv");

/// The fixture's columns by name (first line a comment, then the header).
fn fixture() -> Vec<(String, Vec<f64>)> {
    let mut lines = FIXTURE.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for line in lines {
        for (j, v) in line.split(',').enumerate() {
            cols[j].push(v.parse().unwrap());
        }
    }
    header.into_iter().zip(cols).collect()
}

#[test]
fn matches_scipy_sosfiltfilt_including_the_edges() {
    let cols = fixture();
    let x = &cols.iter().find(|(n, _)| n == "x").unwrap().1;
    assert_eq!(x.len(), 400);
    let cases = [
        (4, 100.0, "y_o4_c100"),
        (2, 50.0, "y_o2_c50"),
        (3, 180.0, "y_o3_c180"),
        (6, 25.0, "y_o6_c25"),
    ];
    for (order, fc, name) in cases {
        let reference = &cols.iter().find(|(n, _)| n == name).unwrap().1;
        let y = filtfilt_lowpass(x, order, fc, 1000.0).unwrap();
        let scale = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let errs: Vec<f64> = y
            .iter()
            .zip(reference)
            .map(|(a, b)| (a - b).abs() / scale)
            .collect();
        let edge = errs[..30]
            .iter()
            .chain(&errs[370..])
            .fold(0.0_f64, |m, &e| m.max(e));
        let interior = errs[30..370].iter().fold(0.0_f64, |m, &e| m.max(e));
        eprintln!("{name}: interior {interior:.2e}, edges {edge:.2e}");
        // Round-off only (measured: below 1e-14 everywhere), edges included: sci-rs pads like
        // scipy (odd extension, 3 x ntaps, steady-state initial conditions).
        assert!(
            interior < 1e-11,
            "{name}: interior relative error {interior:e}"
        );
        assert!(edge < 1e-11, "{name}: edge relative error {edge:e}");
    }
}

#[test]
fn the_fixture_columns_are_really_filtered() {
    // Guards the comparison above against a degenerate fixture: every reference column
    // differs from the raw signal and from the others.
    let cols = fixture();
    let x = &cols[1].1;
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()))
    };
    for (i, (name, y)) in cols.iter().enumerate().skip(2) {
        assert!(dist(x, y) > 0.1, "{name} equals the input");
        for (other, z) in cols.iter().skip(i + 1) {
            assert!(dist(y, z) > 0.01, "{name} equals {other}");
        }
    }
}

/// A sine of `f_hz` (amplitude 1, phase 0) at 1 kHz for `seconds`, and its filtfilt output.
fn filtered_sine(f_hz: f64, seconds: f64, order: usize, fc: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let fs = 1000.0;
    let n = (seconds * fs) as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / fs).collect();
    let x: Vec<f64> = t.iter().map(|&t| (2.0 * PI * f_hz * t).sin()).collect();
    let y = filtfilt_lowpass(&x, order, fc, fs).unwrap();
    (t, x, y)
}

/// The squared magnitude of a digital Butterworth low-pass designed by the bilinear transform
/// with prewarping: 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 order)); filtfilt applies
/// it twice.
fn butterworth_gain_squared(f: f64, fc: f64, fs: f64, order: i32) -> f64 {
    let r = (PI * f / fs).tan() / (PI * fc / fs).tan();
    1.0 / (1.0 + r.powi(2 * order))
}

#[test]
fn zero_phase_and_unit_gain_well_below_the_cutoff() {
    let (t, x, y) = filtered_sine(5.0, 10.0, 4, 100.0);
    let (a, b) = (1000, t.len() - 1000); // interior: 1 s from each end
                                         // Cross-correlation over lags -20..=20 samples peaks at lag 0.
    let xcorr = |lag: isize| -> f64 { (a..b).map(|k| x[k] * y[(k as isize + lag) as usize]).sum() };
    let best = (-20..=20_isize)
        .max_by(|&p, &q| xcorr(p).total_cmp(&xcorr(q)))
        .unwrap();
    assert_eq!(best, 0, "cross-correlation peak at lag {best}");
    // Sub-sample check: the fitted phase of the output is that of the input (0).
    let (amp, phase) = sine_fit(&t[a..b], &y[a..b], 5.0);
    assert!((amp - 1.0).abs() < 1e-3, "amplitude {amp}");
    assert!(phase.abs() < 1e-9, "phase {phase} rad");
}

#[test]
fn gain_is_the_squared_butterworth_magnitude() {
    for (order, fc, f) in [
        (4, 100.0, 100.0),
        (2, 50.0, 50.0),
        (4, 100.0, 60.0),
        (4, 100.0, 200.0),
        (3, 180.0, 250.0),
    ] {
        let (t, _, y) = filtered_sine(f, 4.0, order, fc);
        let (a, b) = (500, t.len() - 500);
        let (amp, phase) = sine_fit(&t[a..b], &y[a..b], f);
        let expected = butterworth_gain_squared(f, fc, 1000.0, order as i32);
        if f == fc {
            assert!((expected - 0.5).abs() < 1e-15); // -6.02 dB at the cutoff
        }
        assert!(
            (amp - expected).abs() < 1e-3 * expected.max(1e-2),
            "order {order}, cutoff {fc} Hz, at {f} Hz: gain {amp}, expected {expected}"
        );
        assert!(
            phase.abs() < 1e-6,
            "order {order} at {f} Hz: phase {phase} rad"
        );
    }
}

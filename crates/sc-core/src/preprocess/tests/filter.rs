//! The forward-backward filter (preprocess/filter.rs): filtfilt_lowpass against scipy
//! (tests/fixtures/filtfilt_scipy.csv and butter_scipy.json) and against the Butterworth
//! response; sosfilt, the initial states, the padding and sosfiltfilt against their defining
//! properties; no panic on any input.

use super::super::butter::{lowpass_sections, Section};
use super::super::filter::{
    lfilter_zi, odd_extension, padlen, sosfilt, sosfilt_zi, sosfiltfilt, LowPass, MIN_CUTOFF_RATIO,
};
use super::super::{filtfilt_lowpass, PreprocessError, MAX_ORDER};
use super::butter::{fixture as butter_fixture, floats, response};
use super::sine_fit;
use proptest::prelude::*;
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
        // Round-off only (measured: below 1e-14 everywhere), edges included: the filter pads
        // like scipy (odd extension, 3 x ntaps, steady-state initial conditions).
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

#[test]
fn matches_scipy_sosfiltfilt_for_orders_1_to_6_down_to_1e_3_of_nyquist() {
    // butter_scipy.json: orders 1-6, cutoffs 1e-3, 0.02, 0.2 and 0.9 of the Nyquist frequency,
    // lengths just above the padding and 120 (1000 for orders 4 and 5 at 1e-3), every sample
    // compared (the record is mostly edge for the short ones).
    let doc = butter_fixture();
    let x = floats(&doc["x"]);
    let cases = doc["filtfilt"].as_array().expect("filtfilt cases");
    assert_eq!(cases.len(), 74);
    let mut worst = (0.0_f64, String::new());
    for case in cases {
        let order = case["order"].as_u64().unwrap() as usize;
        let (cutoff_hz, fs_hz) = (
            case["cutoff_hz"].as_f64().unwrap(),
            case["fs_hz"].as_f64().unwrap(),
        );
        let n = case["n"].as_u64().unwrap() as usize;
        let reference = floats(&case["y"]);
        let filter = LowPass::new(order, cutoff_hz, fs_hz).unwrap();
        assert_eq!(
            filter_pad(&filter),
            case["padlen"].as_u64().unwrap() as usize
        );
        let y = filtfilt_lowpass(&x[..n], order, cutoff_hz, fs_hz).unwrap();
        assert_eq!(y.len(), n);
        let scale = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let err = y
            .iter()
            .zip(&reference)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs() / scale));
        if err >= worst.0 {
            worst = (
                err,
                format!("order {order}, {cutoff_hz} Hz at {fs_hz} Hz, n {n}"),
            );
        }
        assert!(
            err <= 1e-11,
            "order {order}, cutoff {cutoff_hz} Hz at {fs_hz} Hz, n = {n}: relative error {err:e}"
        );
    }
    eprintln!(
        "sosfiltfilt: largest relative deviation from scipy {:.2e} ({})",
        worst.0, worst.1
    );
}

/// The padding of a designed filter, through the error its `apply` gives one sample short.
fn filter_pad(filter: &LowPass) -> usize {
    for n in 0..100 {
        if filter.apply("x", &vec![1.0; n]).is_ok() {
            return n - 1;
        }
    }
    unreachable!("no length up to 100 is accepted")
}

/// The recurrence of one section written out: y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2]
/// - a1 y[n-1] - a2 y[n-2], from rest.
fn difference_equation(s: &Section, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; x.len()];
    for n in 0..x.len() {
        let at = |v: &[f64], k: usize| if n >= k { v[n - k] } else { 0.0 };
        y[n] = s.b[0] * x[n] + s.b[1] * at(x, 1) + s.b[2] * at(x, 2)
            - s.a[1] * at(&y, 1)
            - s.a[2] * at(&y, 2);
    }
    y
}

/// A short deterministic test signal.
fn wiggle(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = k as f64;
            1.5 + 0.01 * t + (0.3 * t).sin() + 0.5 * (1.7 * t).cos()
        })
        .collect()
}

#[test]
fn sosfilt_runs_the_difference_equations_of_the_cascade() {
    let sos = lowpass_sections(5, 0.3);
    let x = wiggle(200);
    let mut y = x.clone();
    let mut zi = vec![[0.0; 2]; sos.len()];
    sosfilt(&sos, &mut zi, &mut y);
    let expected = sos
        .iter()
        .fold(x.clone(), |v, s| difference_equation(s, &v));
    for (k, (a, b)) in y.iter().zip(&expected).enumerate() {
        assert!((a - b).abs() < 1e-13, "sample {k}: {a} vs {b}");
    }
    // the final states carry on: two chunks filter as one record
    let (mut head, mut tail) = (x[..77].to_vec(), x[77..].to_vec());
    let mut z = vec![[0.0; 2]; sos.len()];
    sosfilt(&sos, &mut z, &mut head);
    sosfilt(&sos, &mut z, &mut tail);
    head.extend(tail);
    assert_eq!(head, y);
}

#[test]
fn section_initial_state_is_the_step_steady_state_on_both_pivots() {
    // |1 + a1| >= |a2| (no row swap) and |1 + a1| < |a2| (swap); a real pole; a pole pair near 1
    let sections = [
        Section {
            b: [0.2, 0.4, 0.2],
            a: [1.0, -0.3, 0.2],
        },
        Section {
            b: [1.0, 2.0, 1.0],
            a: [1.0, -1.6, 0.7],
        },
        Section {
            b: [0.5, 0.5, 0.0],
            a: [1.0, -0.4, 0.0],
        },
        lowpass_sections(2, 1e-3)[0],
    ];
    for s in &sections {
        let zi = lfilter_zi(s);
        let dc = (s.b[0] + s.b[1] + s.b[2]) / (s.a[0] + s.a[1] + s.a[2]);
        // closed form of the fixed point
        let rhs = [s.b[1] - s.a[1] * s.b[0], s.b[2] - s.a[2] * s.b[0]];
        let z0 = (rhs[0] + rhs[1]) / (1.0 + s.a[1] + s.a[2]);
        let cond = 1.0 / (1.0 + s.a[1] + s.a[2]);
        assert!(
            (zi[0] - z0).abs() <= 1e-15 * cond * z0.abs(),
            "{s:?}: {zi:?}"
        );
        // a unit step from zi stays at the DC gain and leaves the state where it was
        let mut z = vec![zi];
        let mut y = vec![1.0; 50];
        sosfilt(std::slice::from_ref(s), &mut z, &mut y);
        for v in &y {
            assert!(
                (v - dc).abs() <= 1e-15 * cond * dc.abs(),
                "{s:?}: {v} vs DC gain {dc}"
            );
        }
        assert!((z[0][0] - zi[0]).abs() <= 1e-15 * cond * zi[0].abs().max(1.0));
    }
}

#[test]
fn cascade_initial_states_hold_a_step_steady() {
    for (order, wn) in [(1, 0.2), (4, 0.2), (5, 0.05), (6, 0.9), (10, 0.3)] {
        let sos = lowpass_sections(order, wn);
        let mut zi = sosfilt_zi(&sos);
        let dc: f64 = sos
            .iter()
            .map(|s| (s.b[0] + s.b[1] + s.b[2]) / (s.a[0] + s.a[1] + s.a[2]))
            .product();
        assert!((dc - 1.0).abs() < 1e-13, "order {order}: DC gain {dc}");
        // a step of 2.5 from zi * 2.5: the output is 2.5 * DC at every sample
        for z in &mut zi {
            z[0] *= 2.5;
            z[1] *= 2.5;
        }
        let mut y = vec![2.5; 100];
        sosfilt(&sos, &mut zi, &mut y);
        for (k, v) in y.iter().enumerate() {
            assert!(
                (v - 2.5 * dc).abs() < 1e-13,
                "order {order}, sample {k}: {v}"
            );
        }
    }
}

#[test]
fn odd_extension_continues_a_line_through_each_end() {
    let x = [1.0, 2.0, 4.0, 7.0];
    assert_eq!(
        odd_extension(&x, 2).unwrap(),
        [-2.0, 0.0, 1.0, 2.0, 4.0, 7.0, 10.0, 12.0]
    );
    assert_eq!(odd_extension(&x, 3).unwrap().len(), 10);
    assert_eq!(odd_extension(&x, 0).unwrap(), x);
    assert!(odd_extension(&x, 4).is_none());
    assert!(odd_extension(&[], 0).is_none());
    // a straight line is extended as itself
    let line: Vec<f64> = (0..10).map(|k| 0.5 + 0.25 * k as f64).collect();
    let ext = odd_extension(&line, 6).unwrap();
    for (k, v) in ext.iter().enumerate() {
        assert_eq!(*v, 0.5 + 0.25 * (k as f64 - 6.0));
    }
}

#[test]
fn sosfiltfilt_needs_more_samples_than_the_padding() {
    let sos = lowpass_sections(4, 0.2);
    let (zi, pad) = (sosfilt_zi(&sos), padlen(&sos));
    assert_eq!(pad, 15);
    assert!(sosfiltfilt(&sos, &zi, pad, &wiggle(15)).is_none());
    assert_eq!(sosfiltfilt(&sos, &zi, pad, &wiggle(16)).unwrap().len(), 16);
}

/// The DC gain's rounding error grows as the poles crowd z = 1: about 1e-16 / |1 - p|^2 per
/// section, |1 - p| ~ pi wn / 2 (scipy's own design is off by 1e-11 at 1e-3 of Nyquist).
fn dc_tolerance(wn: f64) -> f64 {
    (1e-15 / (wn * wn)).max(1e-14)
}

#[test]
fn a_constant_passes_unchanged() {
    for order in 1..=MAX_ORDER {
        for wn in [1e-3, 0.02, 0.2, 0.5, 0.9] {
            let x = vec![-3.75; 200];
            let y = filtfilt_lowpass(&x, order, wn * 500.0, 1000.0).unwrap();
            let err = y
                .iter()
                .fold(0.0_f64, |m, v| m.max((v + 3.75).abs() / 3.75));
            assert!(
                err < 2.0 * dc_tolerance(wn),
                "order {order}, wn {wn}: relative error {err:e}"
            );
        }
    }
}

#[test]
fn a_ramp_passes_unchanged_away_from_the_ends() {
    // Zero phase and unit DC gain: a ramp's steady state is the ramp itself, and the odd
    // extension continues it past the ends. The states start at the steady state of a step,
    // not of a ramp, so a transient of the size slope x (group delay) starts at each end of
    // the padded record and decays with the slowest pole.
    let slope = 0.5;
    let x: Vec<f64> = (0..2000).map(|k| 3.0 + slope * k as f64).collect();
    for order in [1, 2, 4, 6] {
        let y = filtfilt_lowpass(&x, order, 100.0, 1000.0).unwrap();
        let err: Vec<f64> = y
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs() / slope)
            .collect();
        // 500 samples from the ends the slowest pole (radius below 0.9) has decayed by 1e-23
        let interior = err[500..1500].iter().fold(0.0_f64, |m, &e| m.max(e));
        let ends = err.iter().fold(0.0_f64, |m, &e| m.max(e));
        assert!(
            interior < 1e-10,
            "order {order}: interior error {interior:e} samples of rise"
        );
        // scipy's edge errors for these cases are 0.01-0.03 samples of rise
        assert!(
            ends < 0.05,
            "order {order}: edge error {ends} samples of rise"
        );
        assert!(err[0] > err[100], "order {order}: the transient decays");
    }
}

#[test]
fn half_power_at_the_cutoff_for_one_pass_and_a_quarter_for_filtfilt() {
    // |H(f_c)| = 1 / sqrt(2) for the designed sections; forward-backward squares it: a sine at
    // the cutoff comes out at half its amplitude.
    for order in 1..=MAX_ORDER {
        for wn in [0.02, 0.1, 0.37, 0.8] {
            let sos = lowpass_sections(order, wn);
            let h = response(&sos, PI * wn).norm();
            assert!(
                (h - 0.5f64.sqrt()).abs() < 1e-13,
                "order {order}, wn {wn}: |H| = {h}"
            );
        }
    }
    for order in [1, 4, 6] {
        let (t, x, y) = filtered_sine(100.0, 4.0, order, 100.0);
        let (a, b) = (500, t.len() - 500);
        let dev = (a..b).fold(0.0_f64, |m, k| m.max((y[k] - 0.5 * x[k]).abs()));
        assert!(
            dev < 1e-12,
            "order {order}: the output is x / 2 within {dev:e}"
        );
        let (amp, _) = sine_fit(&t[a..b], &y[a..b], 100.0);
        assert!(
            (amp - 0.5).abs() < 1e-12,
            "order {order}: amplitude at the cutoff {amp}"
        );
    }
}

#[test]
fn every_accepted_design_is_finite_and_stable_enough_to_filter() {
    // the extremes the checks let through: the lowest cutoff ratio and the largest cutoff
    // below the Nyquist frequency
    let x = wiggle(400);
    for order in 1..=MAX_ORDER {
        for cutoff in [
            MIN_CUTOFF_RATIO * 500.0,
            0.5 * 500.0,
            f64::from_bits(500f64.to_bits() - 1),
        ] {
            let y = filtfilt_lowpass(&x, order, cutoff, 1000.0)
                .unwrap_or_else(|e| panic!("order {order}, cutoff {cutoff}: {e}"));
            assert!(
                y.iter().all(|v| v.is_finite() && v.abs() < 10.0),
                "order {order}, {cutoff}"
            );
        }
    }
    // just below the ratio: refused
    let e = filtfilt_lowpass(&x, 4, 0.99 * MIN_CUTOFF_RATIO * 500.0, 1000.0).unwrap_err();
    assert!(matches!(e, PreprocessError::CutoffRatio { .. }), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Random finite records and valid designs never panic and give finite output of the same
    /// length, bounded by a few times the input (the odd extension at most triples it; the
    /// filter overshoots by tens of percent).
    #[test]
    fn random_valid_inputs_never_panic_and_stay_finite(
        order in 1..=MAX_ORDER,
        log_ratio in (MIN_CUTOFF_RATIO.log10())..0.0_f64,
        log_fs in -3.0..6.0_f64,
        extra in 1..200_usize,
        scale in prop_oneof![Just(1.0), Just(1e-6), Just(1e6)],
        seed in any::<u64>(),
    ) {
        let fs = 10f64.powf(log_fs);
        let cutoff = (10f64.powf(log_ratio) * 0.5 * fs).min(0.5 * fs * (1.0 - 1e-12));
        prop_assume!(cutoff >= MIN_CUTOFF_RATIO * 0.5 * fs);
        let pad = padlen(&lowpass_sections(order, cutoff / (0.5 * fs)));
        let n = pad + extra;
        let mut state = seed;
        let x: Vec<f64> = (0..n)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                scale * ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0)
            })
            .collect();
        let y = filtfilt_lowpass(&x, order, cutoff, fs);
        prop_assert!(y.is_ok(), "order {}, cutoff {} Hz at {} Hz: {:?}", order, cutoff, fs, y);
        let y = y.unwrap();
        prop_assert_eq!(y.len(), n);
        let peak = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for v in &y {
            prop_assert!(v.is_finite() && v.abs() <= 20.0 * peak, "{} against a peak {}", v, peak);
        }
        // one sample short of the padding: an error, not a panic
        let short = filtfilt_lowpass(&x[..pad], order, cutoff, fs);
        prop_assert!(
            matches!(short, Err(PreprocessError::TooShort { .. })),
            "expected TooShort, got {:?}",
            short
        );
    }
}

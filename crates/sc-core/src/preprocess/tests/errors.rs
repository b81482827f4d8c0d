//! Every error path, by its message.

use super::super::{filtfilt_lowpass, idim, IdimOptions, PreprocessError};

fn record(n: usize) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let q: Vec<f64> = t.iter().map(|&t| (6.0 * t).sin()).collect();
    (t, q)
}

fn idim_err(
    t: &[f64],
    q: &[f64],
    u: &[f64],
    others: &[(&str, &[f64])],
    opts: &IdimOptions,
) -> String {
    match idim(t, q, u, others, opts) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{p}` not in: {msg}");
    }
}

#[test]
fn option_errors_name_the_option_and_value() {
    let (t, q) = record(1000);
    let with = |f: &dyn Fn(&mut IdimOptions)| {
        let mut o = IdimOptions::default();
        f(&mut o);
        idim_err(&t, &q, &q, &[], &o)
    };
    assert_has(&with(&|o| o.order = 0), &["`order` = 0", "1 to 10"]);
    assert_has(&with(&|o| o.order = 11), &["`order` = 11"]);
    assert_has(
        &with(&|o| o.cutoff_hz = Some(500.0)),
        &["`cutoff_hz` = 500 Hz", "Nyquist", "500 Hz"],
    );
    assert_has(
        &with(&|o| o.cutoff_hz = Some(600.0)),
        &["`cutoff_hz` = 600"],
    );
    assert_has(&with(&|o| o.cutoff_hz = Some(-1.0)), &["`cutoff_hz` = -1"]);
    assert_has(
        &with(&|o| o.cutoff_hz = Some(f64::NAN)),
        &["`cutoff_hz` = NaN"],
    );
    assert_has(&with(&|o| o.decimate = Some(0)), &["`decimate` = 0"]);
    assert_has(&with(&|o| o.trim_s = Some(-0.5)), &["`trim_s` = -0.5"]);
    assert_has(
        &with(&|o| o.trim_s = Some(f64::INFINITY)),
        &["`trim_s` = inf"],
    );
}

#[test]
fn data_errors_name_the_column_and_sample() {
    let (t, q) = record(1000);
    let short = &q[..999];
    assert_has(
        &idim_err(&t, &q, short, &[], &IdimOptions::default()),
        &["`u` has 999", "`t` has 1000"],
    );
    assert_has(
        &idim_err(&t, short, &q, &[], &IdimOptions::default()),
        &["`q` has 999"],
    );
    assert_has(
        &idim_err(&t, &q, &q, &[("current", short)], &IdimOptions::default()),
        &["`current` has 999"],
    );

    let mut bad = q.clone();
    bad[7] = f64::NAN;
    assert_has(
        &idim_err(&t, &bad, &q, &[], &IdimOptions::default()),
        &["`q`", "sample 7", "NaN"],
    );
    assert_has(
        &idim_err(&t, &q, &q, &[("current", &bad)], &IdimOptions::default()),
        &["`current`", "sample 7"],
    );
    bad[7] = f64::NEG_INFINITY;
    assert_has(
        &idim_err(&t, &q, &bad, &[], &IdimOptions::default()),
        &["`u`", "sample 7", "-inf"],
    );
    let mut tb = t.clone();
    tb[3] = f64::NAN;
    assert_has(
        &idim_err(&tb, &q, &q, &[], &IdimOptions::default()),
        &["`t`", "sample 3"],
    );
}

#[test]
fn time_errors_name_the_first_offending_sample() {
    let (mut t, q) = record(1000);
    t[50] += 0.2e-3; // steps 49->50 and 50->51 are off by 20 %
    let msg = idim_err(&t, &q, &q, &[], &IdimOptions::default());
    assert_has(
        &msg,
        &[
            "`t` is not uniformly sampled",
            "sample 49",
            "t = 0.049 s",
            "1 %",
        ],
    );
    // 0.5 % jitter is accepted.
    let (mut t, q) = record(1000);
    t[50] += 0.005e-3;
    assert!(idim(&t, &q, &q, &[], &IdimOptions::default()).is_ok());

    let (t, q) = record(1000);
    let rev: Vec<f64> = t.iter().rev().copied().collect();
    assert_has(
        &idim_err(&rev, &q, &q, &[], &IdimOptions::default()),
        &["`t`", "must increase"],
    );
}

#[test]
fn too_short_records() {
    // 200 samples at 1 kHz: 100 trimmed at each end leaves nothing.
    let (t, q) = record(200);
    let msg = idim_err(&t, &q, &q, &[], &IdimOptions::default());
    assert_has(
        &msg,
        &[
            "too few samples",
            "of 200",
            "trimming 100",
            "`trim_s`",
            "at least 20",
        ],
    );
    // Decimation by 50 of the 800 samples left: 16.
    let (t, q) = record(1000);
    let o = IdimOptions {
        decimate: Some(50),
        ..IdimOptions::default()
    };
    assert_has(
        &idim_err(&t, &q, &q, &[], &o),
        &["16 left", "decimating by 50"],
    );
    // Fewer than 20 samples at all.
    let (t, q) = record(10);
    assert_has(
        &idim_err(&t, &q, &q, &[], &IdimOptions::default()),
        &["`t` has 10 samples"],
    );
    // Absurd options give errors, not panics.
    let (t, q) = record(1000);
    for o in [
        IdimOptions {
            trim_s: Some(1e300),
            ..IdimOptions::default()
        },
        IdimOptions {
            decimate: Some(usize::MAX),
            ..IdimOptions::default()
        },
    ] {
        let e = idim(&t, &q, &q, &[], &o).unwrap_err();
        assert!(matches!(e, PreprocessError::TooFewSamples { .. }), "{e}");
    }
}

#[test]
fn filtfilt_lowpass_errors() {
    let x: Vec<f64> = (0..100).map(|k| k as f64).collect();
    let msg = |r: Result<Vec<f64>, PreprocessError>| r.unwrap_err().to_string();
    assert_has(
        &msg(filtfilt_lowpass(&x, 0, 100.0, 1000.0)),
        &["`order` = 0"],
    );
    assert_has(
        &msg(filtfilt_lowpass(&x, 4, 500.0, 1000.0)),
        &["`cutoff_hz` = 500", "Nyquist"],
    );
    assert_has(&msg(filtfilt_lowpass(&x, 4, 100.0, 0.0)), &["`fs_hz` = 0"]);
    assert_has(
        &msg(filtfilt_lowpass(&x, 4, 100.0, f64::NAN)),
        &["`fs_hz` = NaN"],
    );
    // Order 4: two sections, 5 taps, 15 samples of padding at each end.
    assert_has(
        &msg(filtfilt_lowpass(&x[..15], 4, 100.0, 1000.0)),
        &["`x` has 15 samples", "at least 16"],
    );
    assert!(filtfilt_lowpass(&x[..16], 4, 100.0, 1000.0).is_ok());
    let mut bad = x.clone();
    bad[42] = f64::INFINITY;
    assert_has(
        &msg(filtfilt_lowpass(&bad, 4, 100.0, 1000.0)),
        &["`x`", "sample 42", "inf"],
    );
}

#[test]
fn a_cutoff_far_below_nyquist_is_an_error_not_a_panic() {
    // a 1e-18 s sample period (the default cutoff 100 Hz is 2e-16 of the Nyquist frequency):
    // the poles round onto z = 1 for such a design (sci-rs, the filter before the own one,
    // panicked on it)
    let t: Vec<f64> = (0..400).map(|k| k as f64 * 1e-18).collect();
    let q: Vec<f64> = (0..400).map(|k| (k as f64 * 0.01).sin()).collect();
    let u = vec![1.0; 400];
    let msg = idim_err(&t, &q, &u, &[], &IdimOptions::default());
    assert_has(&msg, &["cutoff_hz", "1e-6 of the Nyquist", "seconds"]);
    for fs in [1e12, 1e17, 1e300] {
        let e = filtfilt_lowpass(&q, 4, 100.0, fs).unwrap_err().to_string();
        assert_has(&e, &["1e-6 of the Nyquist"]);
    }
}

//! Unit tests of the input profiles.

use super::*;
use std::io::Write;

fn parse(spec: &str) -> Input {
    match Input::parse(spec, 2.0) {
        Ok(input) => input,
        Err(e) => panic!("{spec}: {e}"),
    }
}

fn err(spec: &str) -> String {
    match Input::parse(spec, 2.0) {
        Ok(input) => panic!("{spec} parsed as {input:?}"),
        Err(e) => e.to_string(),
    }
}

fn assert_close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
}

fn csv_err(text: &str) -> String {
    match parse_csv("iq.csv", text.as_bytes()) {
        Ok(input) => panic!("parsed as {input:?}"),
        Err(e) => e.to_string(),
    }
}

// ---- values -----------------------------------------------------------------------------

#[test]
fn const_value() {
    let input = parse(" const: 0.4 ");
    assert_eq!(input, Input::constant(0.4));
    assert_eq!(input.iq(-1.0), 0.4);
    assert_eq!(input.iq(1e6), 0.4);
    assert_eq!(input.next_breakpoint(0.0), None);
}

#[test]
fn step_values_and_breakpoint() {
    let input = parse("step:t0=0.5,a0=0.1,a1=0.4");
    assert_eq!(input.iq(0.0), 0.1);
    assert_eq!(input.iq(0.499_999), 0.1);
    assert_eq!(input.iq(0.5), 0.4);
    assert_eq!(input.iq(3.0), 0.4);
    assert_eq!(input.next_breakpoint(0.0), Some(0.5));
    assert_eq!(input.next_breakpoint(0.5), None);
    assert_eq!(input.breakpoints(0.0, 0.5), vec![0.5]);
    assert_eq!(input.breakpoints(0.5, 1.0), Vec::<f64>::new());
    assert_eq!(input.breakpoints(0.0, 0.4), Vec::<f64>::new());
    // a0 defaults to 0
    assert_eq!(parse("step:t0=1,a1=2").iq(0.0), 0.0);
}

#[test]
fn steps_values_and_breakpoints() {
    let input = parse("steps: t = 0 ; 1.3 ; 2.6 , v = 0.2;0.4;0.6");
    assert_eq!(input.iq(-0.1), 0.0);
    assert_eq!(input.iq(0.0), 0.2);
    assert_eq!(input.iq(1.299), 0.2);
    assert_eq!(input.iq(1.3), 0.4);
    assert_eq!(input.iq(2.6), 0.6);
    assert_eq!(input.iq(100.0), 0.6);
    assert_eq!(input.next_breakpoint(-1.0), Some(0.0));
    assert_eq!(input.next_breakpoint(0.0), Some(1.3));
    assert_eq!(input.next_breakpoint(1.3), Some(2.6));
    assert_eq!(input.next_breakpoint(2.6), None);
    assert_eq!(input.breakpoints(0.0, 2.6), vec![1.3, 2.6]);
    assert_eq!(input.breakpoints(-1.0, 10.0), vec![0.0, 1.3, 2.6]);
    assert_eq!(input.breakpoints(1.3, 1.3), Vec::<f64>::new());
    assert_eq!(input.breakpoints(2.0, 1.0), Vec::<f64>::new());
}

#[test]
fn sine_values() {
    let input = parse("sine:offset=0.3,amp=0.2,freq=1,phase=0");
    assert_close(input.iq(0.0), 0.3, 1e-15);
    assert_close(input.iq(0.25), 0.5, 1e-15);
    assert_close(input.iq(0.75), 0.1, 1e-15);
    let shifted = parse("sine:amp=0.2,freq=2,phase=1.5707963267948966");
    assert_close(shifted.iq(0.0), 0.2, 1e-15); // offset defaults to 0
    assert_close(shifted.iq(0.25), -0.2, 1e-15);
    assert_eq!(input.next_breakpoint(0.0), None);
    assert!(input.breakpoints(0.0, 10.0).is_empty());
}

#[test]
fn square_values() {
    let input = parse("square:amp=0.4,period=1");
    for (t, want) in [
        (0.0, 0.4),
        (0.25, 0.4),
        (0.499, 0.4),
        (0.5, -0.4),
        (0.99, -0.4),
        (1.0, 0.4),
        (7.5, -0.4),
    ] {
        assert_eq!(input.iq(t), want, "t = {t}");
    }
    let skew = parse("square:amp=1,period=2,offset=0.5,duty=0.25");
    assert_eq!(skew.iq(0.0), 1.5);
    assert_eq!(skew.iq(0.49), 1.5);
    assert_eq!(skew.iq(0.5), -0.5);
    assert_eq!(skew.iq(1.99), -0.5);
    assert_eq!(skew.iq(2.0), 1.5);
}

#[test]
fn square_edges_computed_as_k_times_period() {
    let (period, duty) = (0.1, 0.3);
    let input = Input::Square {
        amp: 1.0,
        period,
        offset: 0.0,
        duty,
    };
    for k in 0..2000 {
        let start = k as f64 * period;
        assert_eq!(input.iq(start), 1.0, "k = {k}");
        assert_eq!(input.iq(start + duty * period), -1.0, "k = {k}");
    }
}

/// Walk 0..10 s by next_breakpoint: strictly increasing, two edges per period, the value
/// at each edge already the new one.
fn square_walk(period: f64, duty: f64) -> usize {
    let input = Input::Square {
        amp: 1.0,
        period,
        offset: 0.0,
        duty,
    };
    let mut t = 0.0;
    let mut count = 0;
    let mut level = input.iq(t);
    while let Some(b) = input.next_breakpoint(t).filter(|&b| b <= 10.0) {
        assert!(b > t, "{b} after {t}");
        let new_level = input.iq(b);
        assert_eq!(new_level, -level, "value at edge {b} must be the new one");
        assert_eq!(input.iq(0.5 * (t + b)), level, "value between edges");
        level = new_level;
        t = b;
        count += 1;
    }
    assert_eq!(input.breakpoints(0.0, 10.0).len(), count);
    count
}

#[test]
fn square_walk_two_edges_per_period() {
    assert_eq!(square_walk(1.0, 0.5), 20);
    assert_eq!(square_walk(0.25, 0.3), 80);
    assert_eq!(square_walk(0.1, 0.5), 200);
    assert_eq!(square_walk(0.1, 0.7), 200);
    assert_eq!(square_walk(2.5, 0.01), 8);
}

#[test]
fn square_breakpoints_open_closed() {
    let input = parse("square:amp=1,period=1,duty=0.5");
    assert_eq!(input.breakpoints(0.5, 1.5), vec![1.0, 1.5]);
    assert_eq!(input.breakpoints(0.0, f64::INFINITY), Vec::<f64>::new());
}

#[test]
fn chirp_values_and_frequency() {
    let input = parse("chirp:amp=0.4,f0=0.2,f1=8,offset=0.1,T=2");
    assert_close(input.iq(0.0), 0.1, 1e-15);
    // t = 1: phase = 2 pi (0.2 + 7.8 / 4) = 2 pi 2.15, sin(2 pi 0.15) = 0.809016994...
    assert_close(input.iq(1.0), 0.1 + 0.4 * 0.809_016_994_374_947_5, 1e-12);
    let (f0, f1, duration) = (0.2, 8.0, 2.0);
    let h = 1e-6;
    for t in [0.0, 0.3, 1.0, 1.7, 2.0] {
        let dphase = chirp_phase(f0, f1, duration, t + h) - chirp_phase(f0, f1, duration, t - h);
        let freq = dphase / (2.0 * h) / (2.0 * PI);
        assert_close(freq, f0 + (f1 - f0) * t / duration, 1e-6);
    }
    assert_eq!(input.next_breakpoint(0.0), None);
}

#[test]
fn chirp_duration_defaults_to_t_end() {
    let input = Input::parse("chirp:amp=1,f0=0,f1=1", 5.0).unwrap();
    assert_eq!(
        input,
        Input::Chirp {
            amp: 1.0,
            f0: 0.0,
            f1: 1.0,
            offset: 0.0,
            duration: 5.0
        }
    );
    assert_eq!(input.to_string(), "chirp:amp=1,f0=0,f1=1,offset=0,T=5");
}

#[test]
fn multisine_schroeder_phases_and_values() {
    let phases: Vec<f64> = (1..=3).map(|k| schroeder_phase(k, 3)).collect();
    assert_close(phases[0], 0.0, 1e-15);
    assert_close(phases[1], -2.0 * PI / 3.0, 1e-15);
    assert_close(phases[2], -2.0 * PI, 1e-15);
    let input = parse("multisine:amp=0.6,freqs=1;2;3");
    // t = 0: 0.2 (sin 0 + sin(-2pi/3) + sin(-2pi)) = -0.2 sqrt(3)/2
    assert_close(input.iq(0.0), -0.173_205_080_756_887_7, 1e-12);
    // t = 0.25: 0.2 (sin(pi/2) + sin(pi/3) + sin(-pi/2)) = 0.2 sqrt(3)/2
    assert_close(input.iq(0.25), 0.173_205_080_756_887_7, 1e-12);
    let offset = parse("multisine:amp=0.5,freqs=2,offset=0.1");
    assert_close(offset.iq(0.125), 0.6, 1e-15);
    assert_eq!(input.next_breakpoint(0.0), None);
    assert!(input.breakpoints(0.0, 10.0).is_empty());
}

#[test]
fn hand_built_invalid_inputs_do_not_panic() {
    let inputs = [
        Input::Square {
            amp: 1.0,
            period: 0.0,
            offset: 0.0,
            duty: 0.5,
        },
        Input::Square {
            amp: 1.0,
            period: -1.0,
            offset: 0.0,
            duty: 2.0,
        },
        Input::Steps {
            t: vec![2.0, 1.0, 3.0],
            v: vec![1.0],
        },
        Input::Multisine {
            amp: 1.0,
            freqs: vec![],
            offset: 0.0,
        },
        Input::Csv {
            file: String::new(),
            t: vec![],
            iq: vec![],
        },
    ];
    for input in &inputs {
        for t in [
            f64::NAN,
            f64::NEG_INFINITY,
            -1.0,
            0.0,
            2.5,
            1e300,
            f64::INFINITY,
        ] {
            let _ = input.iq(t);
            let _ = input.next_breakpoint(t);
            let _ = input.breakpoints(t, 10.0);
            let _ = input.breakpoints(0.0, t);
        }
    }
}

// ---- display ----------------------------------------------------------------------------

#[test]
fn display_round_trip() {
    let specs = [
        ("const:0.4", "const:0.4"),
        ("step:t0=0.5,a1=0.4", "step:t0=0.5,a0=0,a1=0.4"),
        (
            "steps:t=0;1.3;2.6,v=0.2;0.4;0.6",
            "steps:t=0;1.3;2.6,v=0.2;0.4;0.6",
        ),
        (
            "sine:amp=0.2,offset=0.3,freq=1",
            "sine:offset=0.3,amp=0.2,freq=1,phase=0",
        ),
        (
            "square:amp=0.4,period=1",
            "square:amp=0.4,period=1,offset=0,duty=0.5",
        ),
        (
            "chirp:amp=0.4,f0=0.2,f1=8",
            "chirp:amp=0.4,f0=0.2,f1=8,offset=0,T=2",
        ),
        (
            "multisine:amp=0.5,freqs=0.5;1;2;4;8",
            "multisine:amp=0.5,freqs=0.5;1;2;4;8,offset=0",
        ),
        (
            "sine:amp=0.1234567890123,freq=1e-7,phase=-3.1",
            "sine:offset=0,amp=0.1234567890123,freq=0.0000001,phase=-3.1",
        ),
    ];
    for (spec, canonical) in specs {
        let input = parse(spec);
        assert_eq!(input.to_string(), canonical);
        // T is explicit in the canonical form, so any t_end round-trips.
        assert_eq!(Input::parse(canonical, 99.0).unwrap(), input, "{spec}");
    }
}

// ---- spec errors ------------------------------------------------------------------------

#[test]
fn error_missing_key() {
    let msg = err("sine:amp=0.2");
    assert_eq!(
        msg,
        "input spec `sine:amp=0.2`: missing required key `freq` \
         (expected: sine:offset=..,amp=..,freq=..,phase=..)"
    );
    assert!(err("step:a1=1").contains("missing required key `t0`"));
    assert!(err("steps:t=1").contains("missing required key `v`"));
    assert!(err("multisine:amp=1").contains("missing required key `freqs`"));
    assert!(err("chirp:amp=1,f0=1").contains("missing required key `f1`"));
    assert!(err("square:period=1").contains("missing required key `amp`"));
}

#[test]
fn error_not_a_number() {
    assert_eq!(
        err("sine:amp=x,freq=1"),
        "input spec `sine:amp=x,freq=1`: key `amp`: `x` is not a number"
    );
    assert!(err("steps:t=0;y,v=1;2").contains("key `t`: `y` is not a number"));
    assert!(err("steps:t=0;,v=1;2").contains("key `t`: empty value"));
    assert!(err("sine:amp=,freq=1").contains("key `amp`: empty value"));
    assert_eq!(
        err("const:abc"),
        "input spec `const:abc`: `abc` is not a number"
    );
    assert!(err("const:").contains("empty value"));
}

#[test]
fn error_not_finite() {
    for (spec, key) in [
        ("sine:amp=nan,freq=1", "amp"),
        ("sine:amp=1,freq=inf", "freq"),
        ("multisine:amp=1,freqs=1;-inf", "freqs"),
        ("step:t0=NaN,a1=1", "t0"),
    ] {
        let msg = err(spec);
        assert!(msg.contains(&format!("key `{key}`")), "{msg}");
        assert!(msg.contains("is not finite"), "{msg}");
    }
    assert!(err("const:inf").contains("`inf` is not finite"));
}

#[test]
fn error_unknown_profile() {
    assert_eq!(
        err("foo:1"),
        "input spec `foo:1`: unknown profile `foo` \
         (known: const, step, steps, sine, square, chirp, multisine, sines, csv)"
    );
    assert!(err("0.4").contains("expected `PROFILE:PARAMETERS`"));
}

#[test]
fn error_unknown_key() {
    assert_eq!(
        err("sine:ampl=1,freq=1"),
        "input spec `sine:ampl=1,freq=1`: unknown key `ampl` for sine \
         (known: offset, amp, freq, phase)"
    );
    // keys are case-sensitive: chirp's duration is `T`
    assert!(err("chirp:amp=1,f0=0,f1=1,t=2").contains("unknown key `t` for chirp"));
}

#[test]
fn error_syntax() {
    assert!(err("sine:amp=1,amp=2,freq=1").contains("key `amp` is given more than once"));
    assert!(err("sine:amp 1,freq=1").contains("`amp 1` is not `key=value`"));
    assert!(err("sine:amp=1,,freq=1").contains("empty entry"));
    assert!(err("sine:amp=1,freq=1,").contains("empty entry"));
    assert!(err("csv:").contains("missing file name"));
}

#[test]
fn error_out_of_range() {
    assert!(err("square:amp=1,period=0").contains("key `period` = 0: must be > 0"));
    assert!(err("square:amp=1,period=-1").contains("key `period` = -1"));
    assert!(err("square:amp=1,period=1,duty=1").contains("key `duty` = 1"));
    assert!(err("square:amp=1,period=1,duty=0").contains("key `duty` = 0"));
    assert!(err("chirp:amp=1,f0=0,f1=1,T=0").contains("key `T` = 0"));
    let msg = Input::parse("chirp:amp=1,f0=0,f1=1", 0.0)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("key `T`") && msg.contains("t_end"), "{msg}");
}

#[test]
fn error_steps_lists() {
    assert!(err("steps:t=0;1,v=1").contains("keys `t` and `v` must have the same number"));
    let msg = err("steps:t=0;2;1,v=1;2;3");
    assert!(
        msg.contains("key `t`: time 1 is not greater than the previous 2"),
        "{msg}"
    );
    assert!(err("steps:t=0;0,v=1;2").contains("strictly increasing"));
}

// ---- csv --------------------------------------------------------------------------------

#[test]
fn csv_from_temp_file() {
    let mut file = tempfile::NamedTempFile::new().unwrap();
    write!(
        file,
        "# recorded current\r\n current , iq , t \r\n\r\n0.9, 0.2, 0\r\n# pause\r\n\
         0.8,0.4,1.3\r\n  \r\n0.7 , 0.6 , 2.6\r\n"
    )
    .unwrap();
    let path = file.path().to_str().unwrap().to_string();
    let input = Input::parse(&format!("csv: {path} "), 2.0).unwrap();
    assert_eq!(
        input,
        Input::Csv {
            file: path.clone(),
            t: vec![0.0, 1.3, 2.6],
            iq: vec![0.2, 0.4, 0.6],
        }
    );
    assert_eq!(input.to_string(), format!("csv:{path}"));
    assert_eq!(input.iq(-0.5), 0.0);
    assert_eq!(input.iq(0.0), 0.2);
    assert_eq!(input.iq(1.299), 0.2);
    assert_eq!(input.iq(1.3), 0.4);
    assert_eq!(input.iq(2.6), 0.6);
    assert_eq!(input.iq(50.0), 0.6);
    assert_eq!(input.next_breakpoint(0.0), Some(1.3));
    assert_eq!(input.next_breakpoint(2.6), None);
    assert_eq!(input.breakpoints(-1.0, 2.6), vec![0.0, 1.3, 2.6]);
}

#[test]
fn csv_cannot_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.csv");
    let path = path.to_str().unwrap();
    let msg = Input::parse(&format!("csv:{path}"), 1.0)
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with(&format!("{path}: cannot read: ")), "{msg}");
}

#[test]
fn csv_not_a_number_names_line_and_column() {
    // physical lines: 1 comment, 2 header, 3 blank, 4-5 rows, 6 comment, 7 bad row
    let text = "# c\nt,iq\n\n0,1\n1,2\n# c\n2,abc\n";
    assert_eq!(
        csv_err(text),
        "iq.csv line 7, column 2 (`iq`): `abc` is not a number"
    );
    let msg = csv_err("iq, t\n1, 0\n2, nan\n");
    assert_eq!(
        msg,
        "iq.csv line 3, column 2 (`t`): `nan` is not finite (nan and inf are not allowed)"
    );
    let msg = csv_err("t,x,iq\n0,1\n");
    assert!(
        msg.contains("line 2, column 3 (`iq`): missing value"),
        "{msg}"
    );
    let msg = csv_err("t,iq\n0,\n");
    assert!(
        msg.contains("line 2, column 2 (`iq`): empty value"),
        "{msg}"
    );
}

#[test]
fn csv_line_numbers_with_crlf_and_bom() {
    let text = "\u{feff}# c\r\n\r\nt,iq\r\n\r\n# x\r\n0,1\r\n1,zz\r\n";
    assert_eq!(
        csv_err(text),
        "iq.csv line 7, column 2 (`iq`): `zz` is not a number"
    );
}

#[test]
fn csv_not_increasing() {
    let text = "t,iq\n0,0\n0.1,1\n0.2,1\n0.3,1\n0.4,1\n0.5,1\n0.6,1\n# back\n0.5,2\n";
    assert_eq!(
        csv_err(text),
        "iq.csv line 10: time 0.5 is not greater than the previous 0.6 \
         (t must be strictly increasing)"
    );
}

#[test]
fn csv_missing_column() {
    assert_eq!(
        csv_err("t, current\n0,1\n"),
        "iq.csv: missing column `iq` (header has: t, current)"
    );
    assert!(csv_err("time,iq\n0,1\n").contains("missing column `t`"));
}

#[test]
fn csv_file_problems() {
    assert!(csv_err("").contains("empty file"));
    assert!(csv_err("# only comments\n").contains("empty file"));
    assert!(csv_err("t,iq\n# nothing\n").contains("no data rows"));
    assert!(csv_err("t,iq,t\n0,1,2\n").contains("column `t` appears more than once"));
    let msg = match parse_csv("iq.csv", b"t,iq\n0,1\n1,\xff\n") {
        Ok(input) => panic!("parsed as {input:?}"),
        Err(e) => e.to_string(),
    };
    assert_eq!(msg, "iq.csv line 3, column 2 (`iq`): not valid UTF-8");
    let msg = match parse_csv("iq.csv", b"# c\nt,\xffiq\n0,1\n") {
        Ok(input) => panic!("parsed as {input:?}"),
        Err(e) => e.to_string(),
    };
    assert_eq!(msg, "iq.csv: header (line 2), column 2: not valid UTF-8");
}

/// The O(1) table lookup agrees with a binary search on uniform, jittered and irregular grids,
/// at the grid points, between them, outside and at non-finite times.
#[test]
fn table_lookup_matches_binary_search() {
    use super::count_le;
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let grids: Vec<Vec<f64>> = vec![
        (0..1000).map(|k| k as f64 * 1e-3).collect(),
        (0..300)
            .map(|k| 0.5 + k as f64 * 0.02 + 1e-4 * (k as f64).sin())
            .collect(),
        {
            let mut t = 0.0;
            (0..200)
                .map(|_| {
                    t += rng.random_range(1e-4..0.5);
                    t
                })
                .collect()
        },
        vec![1.0],
        vec![0.0, 0.0, 1.0, 1.0, 2.0],
    ];
    for g in &grids {
        let (lo, hi) = (g[0] - 1.0, g[g.len() - 1] + 1.0);
        let mut probes: Vec<f64> = g.clone();
        probes.extend((0..2000).map(|_| rng.random_range(lo..hi)));
        probes.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        for t in probes {
            assert_eq!(count_le(g, t), g.partition_point(|&x| x <= t), "t = {t}");
        }
    }
    assert_eq!(count_le(&[], 1.0), 0);
}

#[test]
fn negative_and_zero_frequencies_are_errors() {
    let msg = err("chirp:amp=0.4,f0=-1,f1=8");
    assert!(msg.contains("key `f0` = -1: must not be negative"), "{msg}");
    let msg = err("chirp:amp=0.4,f0=1,f1=-8");
    assert!(msg.contains("key `f1` = -8"), "{msg}");
    let msg = err("sine:amp=0.2,freq=-2");
    assert!(
        msg.contains("key `freq` = -2: must not be negative"),
        "{msg}"
    );
    let msg = err("multisine:amp=0.5,freqs=-1;0");
    assert!(msg.contains("key `freqs` = -1"), "{msg}");
    let msg = err("multisine:amp=0.5,freqs=1;0");
    assert!(msg.contains("key `freqs` = 0: must be > 0 Hz"), "{msg}");
    // a 0 Hz start of a chirp and a constant sine are fine
    parse("chirp:amp=0.4,f0=0,f1=8");
    parse("sine:amp=0.2,freq=0");
}

#[test]
fn absurd_csv_profile_values_are_refused_by_line() {
    let msg = csv_err("t,iq\n0,0.4\n0.5,1e300\n");
    assert!(
        msg.contains("line 3, column 2 (`iq`)") && msg.contains("implausibly"),
        "{msg}"
    );
}

/// A linear (first-order-hold) table interpolates between its samples, holds its end values
/// and has no breakpoints.
#[test]
fn linear_table_interpolates_without_breakpoints() {
    let lin = Input::Linear {
        file: "(test)".into(),
        t: vec![0.0, 1.0, 3.0],
        iq: vec![0.0, 1.0, -1.0],
    };
    assert_eq!(lin.iq(-1.0), 0.0);
    assert_eq!(lin.iq(0.5), 0.5);
    assert_eq!(lin.iq(2.0), 0.0);
    assert_eq!(lin.iq(2.5), -0.5);
    assert_eq!(lin.iq(9.0), -1.0);
    assert_eq!(lin.next_breakpoint(0.0), None);
    assert!(lin.breakpoints(0.0, 3.0).is_empty());
    assert_eq!(lin.to_string(), "linear:(test)");
}

/// Issue 16 (found by sc-fuzz): a frequency of 1e308 Hz made 2 pi f overflow to inf and the
/// current NaN; a spec's numbers are bounded in size, and a long spec is quoted cut short.
#[test]
fn absurd_spec_numbers_are_refused_and_long_specs_are_quoted_short() {
    let err = Input::parse("multisine:amp=0.5,freqs=1;1e308;7", 1.0).unwrap_err();
    assert!(err.to_string().contains("implausibly large"), "{err}");
    let err = Input::parse("multisine:amp=0.5,freqs=1;3e6", 1.0).unwrap_err();
    assert!(err.to_string().contains("at most 1e6 Hz"), "{err}");
    let err = Input::parse("sine:offset=1e308,amp=1,freq=1", 1.0).unwrap_err();
    assert!(err.to_string().contains("`offset`"), "{err}");
    // 1e6 Hz and 1e9 A are still accepted (the limits are generous).
    assert!(Input::parse("multisine:amp=1e9,freqs=1e6", 1.0).is_ok());
    let long = "step:t0=0.1,a0=0,a1=0.4".repeat(100);
    let err = Input::parse(&long, 1.0).unwrap_err().to_string();
    assert!(err.len() < 400, "{} bytes: {err}", err.len());
    assert!(err.contains("(2300 characters)"), "{err}");
}

#[test]
fn samples_read_as_the_same_csv_table() {
    let t = vec![0.0, 0.1, 0.25, 1.0 / 3.0, 2.0];
    let iq = vec![0.4, -0.2, 1e-3, 0.1 + 0.2, 0.0];
    let mut text = String::from("t,theta,iq\n");
    for (a, b) in t.iter().zip(&iq) {
        text.push_str(&format!("{a},0,{b}\n"));
    }
    let from_file = parse_csv("run.csv", text.as_bytes()).unwrap();
    let from_samples = Input::from_samples("run.csv", t.clone(), iq.clone()).unwrap();
    assert_eq!(from_samples, from_file);
    // Piecewise constant, 0 before the first sample, the last value holds; every row a
    // breakpoint (those in (0, 2]: the first row is at 0, the last at 2).
    assert_eq!(from_samples.iq(-1.0), 0.0);
    assert_eq!(from_samples.iq(0.1), -0.2);
    assert_eq!(from_samples.iq(0.3), 1e-3);
    assert_eq!(from_samples.iq(5.0), 0.0);
    assert_eq!(
        from_samples.breakpoints(0.0, 2.0),
        vec![0.1, 0.25, 1.0 / 3.0, 2.0]
    );
    assert_eq!(from_samples.to_string(), "csv:run.csv");
    let one = Input::from_samples("one", vec![0.5], vec![0.3]).unwrap();
    assert_eq!((one.iq(0.4), one.iq(0.5)), (0.0, 0.3));
}

#[test]
fn samples_are_checked_as_a_csv_table_is() {
    let bad = |t: Vec<f64>, iq: Vec<f64>| Input::from_samples("tr", t, iq).unwrap_err().to_string();
    let e = bad(vec![0.0, 1.0], vec![0.4]);
    assert!(e.starts_with("tr: `t` has 2 samples and `iq` 1"), "{e}");
    let e = bad(vec![], vec![]);
    assert!(e.contains("no samples"), "{e}");
    let e = bad(vec![0.0, f64::NAN], vec![0.0, 0.0]);
    assert!(e.contains("sample 1 (`t`): `NaN` is not finite"), "{e}");
    let e = bad(vec![0.0, 1.0], vec![0.0, f64::INFINITY]);
    assert!(e.contains("sample 1 (`iq`): `inf` is not finite"), "{e}");
    let e = bad(vec![0.0, 1.0], vec![2e9, 0.0]);
    assert!(
        e.contains("sample 0 (`iq`)") && e.contains("implausibly large"),
        "{e}"
    );
    let e = bad(vec![0.0, 1e-310], vec![0.0, 0.0]);
    assert!(e.contains("subnormal"), "{e}");
    let e = bad(vec![0.0, 0.2, 0.1], vec![0.0, 0.0, 0.0]);
    assert!(
        e.contains("sample 2: time 0.1 is not greater than the previous 0.2"),
        "{e}"
    );
    // The same limits as a file's cells.
    let file = csv_err("t,iq\n0,2e9\n");
    assert!(file.contains("implausibly large"), "{file}");
}

/// `sines:` sums its components, each with its own amplitude and phase; the spec round-trips
/// and mismatched lists are named.
#[test]
fn sines_sum_their_components() {
    let spec = "sines:offset=0.1,freqs=0.5;2,amps=0.2;0.05,phases=0;1.5";
    let input = Input::parse(spec, 2.0).unwrap();
    for t in [0.0, 0.13, 0.7, 1.9] {
        let want = 0.1 + 0.2 * (2.0 * PI * 0.5 * t).sin() + 0.05 * (2.0 * PI * 2.0 * t + 1.5).sin();
        assert!((input.iq(t) - want).abs() < 1e-15, "{t}");
    }
    assert_eq!(input.next_breakpoint(0.0), None);
    assert_eq!(Input::parse(&input.to_string(), 2.0).unwrap(), input);
    let msg = err("sines:freqs=1;2,amps=0.1,phases=0;0");
    assert!(
        msg.contains("freqs has 2, amps has 1, phases has 2"),
        "{msg}"
    );
    assert!(err("sines:freqs=0,amps=0.1,phases=0").contains("freqs"));
    assert!(err("sines:freqs=1,amps=0.1").contains("phases"));
}

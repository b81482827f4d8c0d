//! Unit tests of the trace reader.

use super::*;
use crate::{simulate, Input, Params, SimOptions};
use std::io::Write;

fn opts(min_samples: usize) -> ReadOptions {
    ReadOptions {
        min_samples,
        ..ReadOptions::default()
    }
}

fn read(text: &str) -> (Trace, Vec<String>) {
    Trace::read_csv_str(text, "run.csv", &opts(1)).unwrap()
}

fn err(text: &str) -> String {
    err_with(text, &opts(1))
}

fn err_with(text: &str, o: &ReadOptions) -> String {
    match Trace::read_csv_str(text, "run.csv", o) {
        Ok(tr) => panic!("read {tr:?}"),
        Err(e) => e.to_string(),
    }
}

fn paper_run() -> Trace {
    let input = Input::parse("const:0.4", 2.0).unwrap();
    simulate(&Params::paper(), &input, &SimOptions::default())
        .unwrap()
        .trace
}

fn csv_text(tr: &Trace) -> String {
    let mut out = Vec::new();
    tr.write_csv(&mut out).unwrap();
    String::from_utf8(out).unwrap()
}

fn same_bits(a: &Trace, b: &Trace) {
    let (ca, cb) = (a.columns(), b.columns());
    assert_eq!(
        ca.iter().map(|c| c.0).collect::<Vec<_>>(),
        cb.iter().map(|c| c.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in ca.iter().zip(&cb) {
        assert_eq!(x.len(), y.len(), "{name}");
        for (i, (u, v)) in x.iter().zip(y.iter()).enumerate() {
            assert_eq!(u.to_bits(), v.to_bits(), "{name}[{i}]: {u} vs {v}");
        }
    }
}

// ---- round trip -------------------------------------------------------------------------

#[test]
fn round_trip_through_a_file_is_bit_for_bit() {
    let tr = paper_run();
    let mut file = tempfile::NamedTempFile::new().unwrap();
    tr.write_csv(&mut file).unwrap();
    file.flush().unwrap();
    let (back, notes) = Trace::read_csv_file(file.path(), &ReadOptions::default()).unwrap();
    same_bits(&tr, &back);
    assert!(notes.is_empty(), "{notes:?}");
    // and from text, with only the required columns
    let slim = Trace {
        omega: None,
        alpha: None,
        x_b: None,
        v_b: None,
        ..tr.clone()
    };
    let (back, notes) = Trace::read_csv_str(&csv_text(&slim), "slim", &opts(10)).unwrap();
    same_bits(&slim, &back);
    assert!(notes.is_empty(), "{notes:?}");
}

#[test]
fn columns_in_any_order_with_whitespace() {
    let (tr, notes) = read(" iq , omega ,t,  theta\n0.4, 1, 0, 0.5\n0.5, 2, 0.1, 0.6\n");
    assert_eq!(tr.t, vec![0.0, 0.1]);
    assert_eq!(tr.theta, vec![0.5, 0.6]);
    assert_eq!(tr.iq, vec![0.4, 0.5]);
    assert_eq!(tr.omega, Some(vec![1.0, 2.0]));
    assert_eq!(tr.alpha, None);
    assert!(notes.is_empty(), "{notes:?}");
}

// ---- comments, blank lines, line numbers ------------------------------------------------

#[test]
fn comment_and_blank_lines_are_skipped_and_counted_in_line_numbers() {
    // physical lines: 1 comment, 2 blank, 3 header, 4 row, 5 comment, 6 blanks only,
    // 7 row, 8 empty, 9 bad row
    let text = "# rig 3, 2024-05-01\n\nt,theta,iq\n0,0,0.4\n# pause\n   \n0.1,0.1,0.4\n\n\
                0.2,x,0.4\n";
    assert_eq!(
        err(text),
        "run.csv line 9, column 2 (`theta`): `x` is not a number"
    );
    let good = text.replace("0.2,x,0.4", "0.2,0.2,0.4");
    let (tr, notes) = read(&good);
    assert_eq!(tr.len(), 3);
    assert_eq!(notes, vec!["skipped 2 comment lines and 3 blank lines"]);
    // CRLF and a byte-order mark do not shift the lines
    let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n"));
    assert_eq!(
        err(&crlf),
        "run.csv line 9, column 2 (`theta`): `x` is not a number"
    );
    let (_, notes) = read("# one\nt,theta,iq\n0,0,0\n");
    assert_eq!(notes, vec!["skipped 1 comment line"]);
}

#[test]
fn a_preamble_is_not_guessed() {
    let msg = err("Recorded by rig 3\nt,theta,iq\n0,0,0.4\n");
    assert_eq!(
        msg,
        "run.csv line 1: the header lacks the required columns `t`, `theta`, `iq` \
         (header has: `Recorded by rig 3`); the first line that is not blank or a `#` \
         comment must be the header with columns t, theta, iq (and optionally omega, alpha, \
         x_b, v_b); comment out any preamble with `#`"
    );
    let msg = err("# c\n\ntime,theta,iq\n0,0,0.4\n");
    assert!(
        msg.starts_with(
            "run.csv line 3: the header lacks the required column `t` \
             (header has: `time`, `theta`, `iq`);"
        ),
        "{msg}"
    );
    let msg = err("# t,theta,iq\n0,0,0.4\n0.1,0.1,0.4\n");
    assert!(
        msg.starts_with(
            "run.csv line 2: the header lacks the required columns `t`, `theta`, `iq` \
             (header has: `0`, `0`, `0.4`); the comment on line 1 looks like the header: \
             remove its `#` (numpy.savetxt writes its header as a comment unless given \
             comments='');"
        ),
        "{msg}"
    );
    let msg = err("t,Theta,IQ\n0,0,0.4\n");
    assert!(
        msg.contains(
            "columns `theta`, `iq` (header has: `t`, `Theta`, `IQ`); names are \
             case-sensitive (`Theta` is not `theta`, `IQ` is not `iq`);"
        ),
        "{msg}"
    );
}

// ---- extra columns, trailing commas -------------------------------------------------------

#[test]
fn an_index_column_and_other_columns_are_ignored_with_a_note() {
    // pandas' to_csv writes an unnamed index column first
    let (tr, notes) = read(",t,theta,iq,temp\n0,0,0.1,0.4,21.5\n1,0.001,0.2,0.4,x\n");
    assert_eq!(tr.t, vec![0.0, 0.001]);
    assert_eq!(tr.theta, vec![0.1, 0.2]);
    assert_eq!(
        notes,
        vec![
            "ignored column 1 (no name), column 5 `temp` (not trace columns; the trace \
             columns are t, theta, omega, alpha, iq, x_b, v_b)"
        ]
    );
    let (_, notes) = read("index,t,theta,iq\n0,0,0,0\n1,1,1,1\n");
    assert!(
        notes[0].starts_with("ignored column 1 `index`"),
        "{notes:?}"
    );
}

#[test]
fn trailing_commas_are_accepted() {
    let (tr, notes) = read("t,theta,iq,\n0,0,0.4,\n0.1,0.1,0.4,\n");
    assert_eq!(tr.t, vec![0.0, 0.1]);
    assert_eq!(
        notes,
        vec!["trailing commas: the empty last column is ignored"]
    );
    // rows with trailing commas under a header without
    let (tr, notes) = read("t,theta,iq\n0,0,0.4,\n0.1,0.1,0.4,,\n");
    assert_eq!(tr.iq, vec![0.4, 0.4]);
    assert_eq!(
        notes,
        vec!["2 rows have empty fields beyond the header (trailing commas): ignored"]
    );
    // but not data beyond the header
    assert_eq!(
        err("t,theta,iq\n0,0,0.4\n0.1,0.1,0.4,7\n"),
        "run.csv line 3, column 4: `7` is beyond the last header column (the header has \
         3 columns; only empty extra fields, i.e. trailing commas, are accepted)"
    );
}

// ---- values -----------------------------------------------------------------------------

#[test]
fn bad_required_values_name_file_line_and_column() {
    let cases = [
        (
            "t,theta,iq\n0,0,0.4\n0.1,,0.4\n",
            "line 3, column 2 (`theta`): empty value (expected a number)",
        ),
        (
            "t,theta,iq\n0,0,0.4\n0.1,nan,0.4\n",
            "line 3, column 2 (`theta`): `nan` is not finite (nan and inf are not allowed)",
        ),
        (
            "t,theta,iq\n0,0,0.4\n0.1,0.1,inf\n",
            "line 3, column 3 (`iq`): `inf` is not finite (nan and inf are not allowed)",
        ),
        (
            "t,theta,iq\n0,0,0.4\n0.1,0.1,1e999\n",
            "line 3, column 3 (`iq`): `1e999` is not finite (nan and inf are not allowed)",
        ),
        (
            "t,theta,iq\n0,0,0.4\nzero,0.1,0.4\n",
            "line 3, column 1 (`t`): `zero` is not a number",
        ),
        (
            "t,theta,iq\n0,0,0.4\n0.1,0.1\n",
            "line 3, column 3 (`iq`): missing value (the row is too short)",
        ),
        (
            "theta,iq,t\n0,0.4,0\n0.1,0.4,0.1 s\n",
            "line 3, column 3 (`t`): `0.1 s` is not a number",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(err(text), format!("run.csv {expected}"), "{text:?}");
    }
}

#[test]
fn bad_optional_values_are_errors_too() {
    assert_eq!(
        err("t,theta,iq,omega\n0,0,0.4,1\n0.1,0.1,0.4,fast\n"),
        "run.csv line 3, column 4 (`omega`): `fast` is not a number"
    );
    assert_eq!(
        err("t,theta,iq,x_b\n0,0,0.4,-inf\n"),
        "run.csv line 2, column 4 (`x_b`): `-inf` is not finite (nan and inf are not allowed)"
    );
    assert_eq!(
        err("t,theta,iq,v_b\n0,0,0.4\n"),
        "run.csv line 2, column 4 (`v_b`): missing value (the row is too short)"
    );
}

#[test]
fn partially_missing_optional_columns_are_dropped_with_a_note() {
    let text = "t,theta,omega,alpha,iq,v_b\n\
                0,0,1,,0.4,nan\n\
                0.1,0.1,NaN,,0.4,NAN\n\
                0.2,0.2,1.2,,0.4,\n\
                0.3,0.3,,,0.4,nan\n\
                0.4,0.4,1.4,,0.4,\n";
    let (tr, notes) = read(text);
    assert_eq!(tr.omega, None);
    assert_eq!(tr.alpha, None);
    assert_eq!(tr.v_b, None);
    assert_eq!(
        notes,
        vec![
            "omega: empty or nan in 2 of 5 rows (first at line 3): column dropped, treated \
             as not measured (it is estimated from theta or omega instead)",
            "alpha: empty or nan in every row: not measured",
            "v_b: empty or nan in every row: not measured",
        ]
    );
    let (tr, notes) = read("t,theta,iq,x_b\n0,0,0.4,0.2\n0.1,0.1,0.4,\n");
    assert_eq!(tr.x_b, None);
    assert_eq!(
        notes,
        vec![
            "x_b: empty or nan in 1 of 2 rows (first at line 3): column dropped, treated as \
             not measured"
        ]
    );
}

// ---- time, counts, sizes ----------------------------------------------------------------

#[test]
fn time_must_increase() {
    assert_eq!(
        err("t,theta,iq\n0,0,0\n0.1,0,0\n# resync\n0.1,0,0\n"),
        "run.csv line 5: time 0.1 is not greater than the previous 0.1 \
         (t must be strictly increasing)"
    );
    assert!(err("t,theta,iq\n0.2,0,0\n0.1,0,0\n")
        .contains("line 3: time 0.1 is not greater than the previous 0.2"));
}

#[test]
fn too_few_samples_and_empty_files() {
    let text = "t,theta,iq\n0,0,0\n0.1,0,0\n0.2,0,0\n";
    assert_eq!(
        err_with(text, &ReadOptions::default()),
        "run.csv: 3 samples found, at least 10 are needed"
    );
    assert_eq!(
        err("t,theta,iq\n# nothing yet\n"),
        "run.csv: 0 samples found, at least 1 are needed"
    );
    assert_eq!(
        err(""),
        "run.csv: empty file (expected a header line with columns t, theta, iq)"
    );
    assert!(err("# only\n\n  \n").contains("empty file"));
    assert_eq!(
        err("t,theta,iq,theta\n0,0,0,0\n"),
        "run.csv line 1: column `theta` appears more than once in the header \
         (columns 2 and 4)"
    );
}

#[test]
fn unreadable_and_malformed_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.csv");
    let msg = Trace::read_csv_file(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with(&format!("{}: cannot read: ", path.display())),
        "{msg}"
    );
    let msg = Trace::read_csv_file(dir.path(), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("cannot read"), "{msg}");

    let mut file = tempfile::NamedTempFile::new().unwrap();
    file.write_all(b"t,theta,iq\n0,0,0\n0.1,\xff,0\n").unwrap();
    file.flush().unwrap();
    let msg = Trace::read_csv_file(file.path(), &opts(1))
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        format!(
            "{} line 3, column 2 (`theta`): not valid UTF-8",
            file.path().display()
        )
    );
    let msg = match parse("h.csv", b"# c\nt,\xfftheta,iq\n0,0,0\n", &opts(1)) {
        Ok(_) => panic!(),
        Err(e) => e.to_string(),
    };
    assert_eq!(msg, "h.csv: header (line 2), column 2: not valid UTF-8");
}

#[test]
fn counts_are_converted() {
    let text = "t,theta,iq\n0,0,0\n0.001,1,0\n0.002,3,0\n0.003,1024,0\n";
    let o = ReadOptions {
        counts_per_rev: Some(4096.0),
        min_samples: 1,
        ..ReadOptions::default()
    };
    let (tr, notes) = Trace::read_csv_str(text, "enc.csv", &o).unwrap();
    for (th, c) in tr.theta.iter().zip([0.0, 1.0, 3.0, 1024.0]) {
        assert_eq!(th.to_bits(), (c * TAU / 4096.0).to_bits());
    }
    assert_eq!(tr.theta[3], std::f64::consts::FRAC_PI_2);
    assert_eq!(
        notes,
        vec![
            "theta converted from encoder counts: theta = counts * 2 pi / 4096 rad (only \
             theta; omega and alpha, if present, must already be in rad/s and rad/s^2)"
        ]
    );
    for bad in [0.0, -4096.0, f64::NAN, f64::INFINITY] {
        let o = ReadOptions {
            counts_per_rev: Some(bad),
            min_samples: 1,
            ..ReadOptions::default()
        };
        let msg = err_with(text, &o);
        assert!(
            msg.starts_with(&format!(
                "run.csv: option `counts_per_rev` = {bad}: must be"
            )),
            "{msg}"
        );
    }
}

// ---- wrapped angles -------------------------------------------------------------------------

#[test]
fn wrapped_theta_is_unwrapped_to_the_original() {
    let tr = paper_run();
    let turns = (tr.theta.last().unwrap() / TAU).floor() as usize;
    for (range, wrap) in [
        ("[0, 2 pi)", (|x: f64| x.rem_euclid(TAU)) as fn(f64) -> f64),
        ("[-pi, pi]", |x: f64| x - TAU * (x / TAU).round()),
    ] {
        let wrapped = Trace {
            theta: tr.theta.iter().map(|&x| wrap(x)).collect(),
            ..tr.clone()
        };
        let (back, notes) = Trace::read_csv_str(&csv_text(&wrapped), "w.csv", &opts(10)).unwrap();
        for (i, (a, b)) in back.theta.iter().zip(&tr.theta).enumerate() {
            assert!((a - b).abs() < 1e-12, "{range} sample {i}: {a} vs {b}");
        }
        let jumps = if range == "[0, 2 pi)" {
            turns
        } else {
            turns + 1
        };
        assert_eq!(
            notes,
            vec![format!(
                "theta looked wrapped to {range}: unwrapped ({jumps} jumps)"
            )]
        );
        assert_eq!(back.omega, tr.omega); // the other columns untouched
    }
}

#[test]
fn wrapped_counts_are_unwrapped() {
    // 4096-count encoder wrapping at 4096, turning at 40 counts per sample
    let n = 300;
    let counts: Vec<i64> = (0..n).map(|i| 40 * i as i64).collect();
    let mut text = String::from("t,theta,iq\n");
    for (i, c) in counts.iter().enumerate() {
        text.push_str(&format!("{},{},0.4\n", i as f64 * 0.001, c % 4096));
    }
    let o = ReadOptions {
        counts_per_rev: Some(4096.0),
        min_samples: 10,
        ..ReadOptions::default()
    };
    let (tr, notes) = Trace::read_csv_str(&text, "enc.csv", &o).unwrap();
    for (th, c) in tr.theta.iter().zip(&counts) {
        assert!((th - *c as f64 * TAU / 4096.0).abs() < 1e-12, "{th} vs {c}");
    }
    assert_eq!(notes.len(), 2);
    assert!(notes[0].starts_with("theta converted from encoder counts"));
    assert_eq!(
        notes[1],
        "theta looked wrapped to [0, 2 pi): unwrapped (2 jumps)"
    );
}

#[test]
fn continuous_or_foreign_angles_are_left_as_is() {
    // within [0, 2 pi) but continuous: nothing to do
    let (tr, notes) = read("t,theta,iq\n0,0.5,0\n1,3,0\n2,6,0\n3,3.5,0\n");
    assert_eq!(tr.theta, vec![0.5, 3.0, 6.0, 3.5]);
    assert!(notes.is_empty(), "{notes:?}");
    // degrees wrapped to [0, 360): not guessed, but warned about
    let (tr, notes) = read("t,theta,iq\n0,350,0\n1,10,0\n2,30,0\n");
    assert_eq!(tr.theta, vec![350.0, 10.0, 30.0]);
    assert_eq!(
        notes,
        vec![
            "theta has 2 steps larger than pi between consecutive samples but does not stay \
             within one turn: left as is (theta must be in rad, sampled fast enough that it \
             moves less than half a turn per sample)"
        ]
    );
    // an ambiguous unwrapping is flagged
    let (tr, notes) = read("t,theta,iq\n0,0,0\n1,2,0\n2,4,0\n3,6,0\n4,1.7,0\n");
    assert!((tr.theta[4] - (1.7 + TAU)).abs() < 1e-15);
    assert!(notes[0].contains("caution: after unwrapping theta still moves up to 2.000 rad"));
}

#[test]
fn absurd_and_subnormal_cells_are_refused_with_line_and_column() {
    let e = err("t,theta,iq\n0,0,0.4\n0.001,0,1e200\n");
    assert_eq!(
        e,
        "run.csv line 3, column 3 (`iq`): `1e200` is implausibly large for `iq` (|iq| must \
         be at most 1e6 A): a logger glitch, a corrupt cell or a wrong unit"
    );
    let e = err("t,theta,iq\n0,0,0.4\n0.001,1e308,0.4\n");
    assert!(
        e.contains("line 3, column 2 (`theta`)") && e.contains("`1e308`"),
        "{e}"
    );
    let e = err("t,theta,iq\n0,0,0.4\n0.001,0,1e-320\n");
    assert!(
        e.contains("line 3, column 3 (`iq`): `1e-320` is a subnormal"),
        "{e}"
    );
    let e = err("t,theta,omega,iq\n0,0,5e9,0.4\n");
    assert!(
        e.contains("`omega`") && e.contains("at most 1e7 rad/s"),
        "{e}"
    );
}

#[test]
fn implausible_time_columns_are_refused_and_milliseconds_noted() {
    let rows = |dt: f64, n: usize| {
        let mut s = String::from("t,theta,iq\n");
        for i in 0..n {
            s.push_str(&format!("{},{},0.4\n", i as f64 * dt, i as f64 * 1e-3));
        }
        s
    };
    // microseconds of a 500 Hz logger read as seconds
    let e = err(&rows(2000.0, 200));
    assert!(
        e.starts_with("run.csv: column `t`:") && e.contains("microseconds"),
        "{e}"
    );
    // steps of 2e-18 s
    let e = err(&rows(2e-18, 200));
    assert!(e.contains("median time step is 2.000e-18 s"), "{e}");
    // milliseconds: accepted with a caution naming the unit, or converted by time_scale
    let (_, notes) = read(&rows(2.0, 200));
    assert!(
        notes.iter().any(|n| n.contains("milliseconds")),
        "{notes:?}"
    );
    let o = ReadOptions {
        time_scale: 1e-3,
        ..opts(1)
    };
    let (tr, notes) = Trace::read_csv_str(&rows(2.0, 200), "run.csv", &o).unwrap();
    assert!((tr.t[1] - 2e-3).abs() < 1e-15);
    assert_eq!(notes, vec!["t converted to seconds: t = t_file * 1e-3 s"]);
    let o = ReadOptions {
        time_scale: 0.0,
        ..opts(1)
    };
    assert!(err_with(&rows(2.0, 20), &o).contains("time_scale"));
    // one glitched timestamp
    let mut text = rows(1e-3, 20);
    text.push_str("0.0190000000000001,0,0.4\n");
    let e = err(&text);
    assert!(
        e.contains("sample 20") && e.contains("glitched timestamp"),
        "{e}"
    );
}

#[test]
fn validate_refuses_absurd_samples_by_column_and_index() {
    let mut tr = paper_run();
    tr.iq[7] = 1e200;
    let e = tr.validate("py", 2).unwrap_err().to_string();
    assert!(
        e.starts_with("py: column `iq`, sample 7: `1e200` is implausibly large"),
        "{e}"
    );
    let mut tr = paper_run();
    tr.theta[3] = 1e-310;
    let e = tr.validate("py", 2).unwrap_err().to_string();
    assert!(
        e.contains("column `theta`, sample 3") && e.contains("subnormal"),
        "{e}"
    );
}

#[test]
fn a_stray_quote_gives_a_short_message_naming_the_line() {
    let mut text = String::from("t,theta,iq\n0,0,0.4\n0.001,\"0,0.4\n");
    for i in 2..30_000 {
        text.push_str(&format!("{},{},0.4\n", i as f64 * 1e-3, i as f64 * 1e-4));
    }
    let e = err(&text);
    assert!(e.len() <= 300, "{} chars: {e}", e.len());
    assert!(
        e.contains("line 3, column 2 (`theta`)") && e.contains("unbalanced"),
        "{e}"
    );
}

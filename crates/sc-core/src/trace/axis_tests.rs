//! Unit tests of the axis record reader.

use super::*;
use crate::Trace;
use std::path::PathBuf;

fn opts(min_samples: usize) -> ReadOptions {
    ReadOptions {
        min_samples,
        ..ReadOptions::default()
    }
}

fn read(text: &str) -> (AxisTrace, Vec<String>) {
    AxisTrace::read_csv_str(text, "axis.csv", &opts(1)).unwrap()
}

fn err_with(text: &str, name: &str, o: &ReadOptions) -> String {
    match AxisTrace::read_csv_str(text, name, o) {
        Ok(tr) => panic!("read {tr:?}"),
        Err(e) => e.to_string(),
    }
}

fn err(text: &str) -> String {
    err_with(text, "axis.csv", &opts(1))
}

fn emps(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file)
}

// ---- the EMPS benchmark files ---------------------------------------------------------------

#[test]
fn both_emps_files_load_without_editing() {
    let (est, notes) =
        AxisTrace::read_csv_file(&emps("emps_estimation.csv"), &ReadOptions::default()).unwrap();
    assert_eq!(est.len(), 24841);
    assert_eq!(notes, vec!["column `force` read as the drive u (N)"]);
    assert!(est.others.is_empty(), "{:?}", est.others.len());
    assert_eq!((est.t[0], est.q[0], est.u[0]), (0.0, 7.45e-06, 89.23443221));
    assert_eq!(
        est.q_ref.as_ref().map(|r| (r.len(), r[1])),
        Some((24841, 0.00012172102))
    );
    assert!((est.t[24840] - 24.84).abs() < 1e-3, "{}", est.t[24840]);

    let (val, notes) =
        AxisTrace::read_csv_file(&emps("emps_validation_pulses.csv"), &ReadOptions::default())
            .unwrap();
    assert_eq!(val.len(), 24841);
    assert_eq!(notes, vec!["column `force` read as the drive u (N)"]);
    assert_eq!(val.others.len(), 1);
    let (name, pulses) = &val.others[0];
    assert_eq!(name, "pulses");
    assert_eq!(pulses.len(), 24841);
    let top = pulses.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    assert!(top > 0.0 && top <= 5.0 + 1e-9, "{top}");
    assert!(pulses.iter().all(|&p| p >= -1e-9));
}

// ---- the drive and its names ----------------------------------------------------------------

#[test]
fn the_drive_is_u_or_force_or_torque() {
    let (tr, notes) = read("t,q,u\n0,0,1.5\n0.1,0.01,2.5\n");
    assert_eq!(tr.u, vec![1.5, 2.5]);
    assert_eq!(tr.q_ref, None);
    assert!(notes.is_empty(), "{notes:?}");
    let (tr, notes) = read("force,t,q\n1.5,0,0\n2.5,0.1,0.01\n");
    assert_eq!(
        (tr.t, tr.q, tr.u),
        (vec![0.0, 0.1], vec![0.0, 0.01], vec![1.5, 2.5])
    );
    assert_eq!(notes, vec!["column `force` read as the drive u (N)"]);
    let (tr, notes) = read("t,q,torque\n0,0,-0.2\n0.1,0.01,0.3\n");
    assert_eq!(tr.u, vec![-0.2, 0.3]);
    assert_eq!(notes, vec!["column `torque` read as the drive u (N m)"]);
}

#[test]
fn two_drive_columns_are_an_error_naming_both() {
    assert_eq!(
        err("t,q,u,force\n0,0,1,1\n"),
        "axis.csv line 1: columns 3 (`u`) and 4 (`force`) are one column under two names \
         (`u`, `force`, `torque` are names of one column): keep one of them"
    );
    let msg = err("# rig\ntorque,t,q,force\n0,0,1,1\n");
    assert!(
        msg.starts_with("axis.csv line 2: columns 1 (`torque`) and 4 (`force`) are one column"),
        "{msg}"
    );
    // one name twice is a repeated column
    assert_eq!(
        err("t,q,force,force\n0,0,1,1\n"),
        "axis.csv line 1: column `force` appears more than once in the header (columns 3 and 4)"
    );
}

// ---- header ---------------------------------------------------------------------------------

#[test]
fn a_missing_column_is_named_with_the_header() {
    assert_eq!(
        err("t,position,force\n0,0,1\n"),
        "axis.csv line 1: the header lacks the required column `q` (header has: `t`, \
         `position`, `force`); the first line that is not blank or a `#` comment must be the \
         header with columns t, q, u (or force or torque) (and optionally q_ref); comment out \
         any preamble with `#`"
    );
    let msg = err("t,q,q_ref\n0,0,0\n");
    assert!(
        msg.starts_with(
            "axis.csv line 1: the header lacks the required column `u` (header has: `t`, `q`, \
             `q_ref`);"
        ),
        "{msg}"
    );
    let msg = err("T,q,Force\n0,0,1\n");
    assert!(
        msg.contains(
            "columns `t`, `u` (header has: `T`, `q`, `Force`); names are case-sensitive \
             (`T` is not `t`, `Force` is not `force`);"
        ),
        "{msg}"
    );
    let msg = err("# t,q,force\n0,0,1\n");
    assert!(
        msg.contains("; the comment on line 1 looks like the header: remove its `#`"),
        "{msg}"
    );
    assert_eq!(
        err("# nothing\n\n"),
        "axis.csv: empty file (expected a header line with columns t, q, u)"
    );
}

// ---- values ---------------------------------------------------------------------------------

#[test]
fn a_bad_cell_is_named_like_the_slider_crank_reader_names_it() {
    let o = opts(1);
    assert_eq!(
        err_with("t,q,u\n0,0,1\n0.1,x,1\n", "bad.csv", &o),
        "bad.csv line 3, column 2 (`q`): `x` is not a number"
    );
    // the same cell under the slider-crank reader
    let sc = Trace::read_csv_str("t,theta,iq\n0,0,1\n0.1,x,1\n", "bad.csv", &o).unwrap_err();
    assert_eq!(
        sc.to_string(),
        "bad.csv line 3, column 2 (`theta`): `x` is not a number"
    );
    let cases = [
        (
            "t,q,force\n0,0,1\n0.1,,1\n",
            "line 3, column 2 (`q`): empty value (expected a number)",
        ),
        (
            "t,q,force\n0,0,1\n0.1,0,nan\n",
            "line 3, column 3 (`force`): `nan` is not finite (nan and inf are not allowed)",
        ),
        (
            "t,q,u\n0,0,1\n0.1,0\n",
            "line 3, column 3 (`u`): missing value (the row is too short)",
        ),
        (
            "t,q,u,q_ref\n0,0,1,0\n0.1,0,1,ref\n",
            "line 3, column 4 (`q_ref`): `ref` is not a number",
        ),
        (
            "t,q,u\n0,0,1\n0.1,0,1,7\n",
            "line 3, column 4: `7` is beyond the last header column (the header has 3 \
             columns; only empty extra fields, i.e. trailing commas, are accepted)",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(err(text), format!("axis.csv {expected}"), "{text:?}");
    }
}

#[test]
fn time_must_increase_and_enough_rows() {
    assert_eq!(
        err("t,q,u\n0,0,0\n0.1,0,0\n# resync\n0.1,0,0\n"),
        "axis.csv line 5: time 0.1 is not greater than the previous 0.1 \
         (t must be strictly increasing)"
    );
    assert_eq!(
        err_with(
            "t,q,u\n0,0,0\n0.1,0,0\n",
            "axis.csv",
            &ReadOptions::default()
        ),
        "axis.csv: 2 samples found, at least 10 are needed"
    );
    assert_eq!(
        err("t,q,u\n"),
        "axis.csv: 0 samples found, at least 1 are needed"
    );
}

#[test]
fn q_ref_not_measured_everywhere_is_dropped_with_a_note() {
    let (tr, notes) = read("t,q,q_ref,u\n0,0,0,1\n0.1,0,,1\n0.2,0,0.1,1\n");
    assert_eq!(tr.q_ref, None);
    assert_eq!(
        notes,
        vec![
            "q_ref: empty or nan in 1 of 3 rows (first at line 3): column dropped, treated as \
             not measured"
        ]
    );
    let (tr, notes) = read("t,q,q_ref,u\n0,0,nan,1\n0.1,0,,1\n");
    assert_eq!(tr.q_ref, None);
    assert_eq!(
        notes,
        vec!["q_ref: empty or nan in every row: not measured"]
    );
}

// ---- other columns --------------------------------------------------------------------------

#[test]
fn numeric_other_columns_are_kept_and_the_rest_ignored_with_a_note() {
    let text = ",t,q,u,label,pulses,temp,pulses,\n\
                0,0,0,1,run a,0,21.5,1,\n\
                1,0.1,0,1,run a,5,x,1,\n";
    let (tr, notes) = read(text);
    assert_eq!(tr.others, vec![("pulses".to_string(), vec![0.0, 5.0])]);
    assert_eq!(
        notes,
        vec![
            "ignored column 1 (no name): an unnamed or index column",
            "ignored column 5 `label`: line 2: `run a` is not a number (other columns are \
             kept only if every cell is a finite number)",
            "ignored column 7 `temp`: line 3: `x` is not a number (other columns are kept \
             only if every cell is a finite number)",
            "ignored column 8 `pulses`: repeats the name of column 6",
            "trailing commas: the empty last column is ignored",
        ]
    );
    // an index column by name, an empty and a nan column, and a short row
    let (tr, notes) = read("index,t,q,u,note,gap,w\n0,0,0,1,,nan,3\n1,0.1,0,1,,1\n");
    assert!(tr.others.is_empty(), "{:?}", tr.others);
    assert_eq!(notes.len(), 4, "{notes:?}");
    assert_eq!(
        notes[0],
        "ignored column 1 `index`: an unnamed or index column"
    );
    assert!(notes[1].starts_with("ignored column 5 `note`: line 2: empty value"));
    assert!(notes[2].starts_with("ignored column 6 `gap`: line 2: `nan` is not finite"));
    assert!(notes[3].starts_with("ignored column 7 `w`: line 3: missing value"));
}

// ---- file shape -----------------------------------------------------------------------------

#[test]
fn comment_and_blank_lines_are_skipped_and_counted() {
    // physical lines: 1 comment, 2 blank, 3 header, 4 row, 5 comment, 6 blanks, 7 row, 8 empty,
    // 9 bad row
    let text = "# EMPS, 1 kHz\n\nt,q,force\n0,0,1\n# pause\n  \n0.1,0.1,1\n\n0.2,0.2,?\n";
    assert_eq!(
        err(text),
        "axis.csv line 9, column 3 (`force`): `?` is not a number"
    );
    let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n"));
    assert_eq!(
        err(&crlf),
        "axis.csv line 9, column 3 (`force`): `?` is not a number"
    );
    let (tr, notes) = read(&text.replace('?', "1"));
    assert_eq!(tr.len(), 3);
    assert_eq!(
        notes,
        vec![
            "skipped 2 comment lines and 3 blank lines",
            "column `force` read as the drive u (N)"
        ]
    );
}

#[test]
fn counts_convert_q_only() {
    let o = ReadOptions {
        counts_per_rev: Some(4096.0),
        min_samples: 1,
        ..ReadOptions::default()
    };
    let (tr, notes) =
        AxisTrace::read_csv_str("t,q,q_ref,u\n0,0,0,0\n0.1,1024,1.5,0\n", "enc.csv", &o).unwrap();
    assert_eq!(tr.q, vec![0.0, std::f64::consts::FRAC_PI_2]);
    assert_eq!(tr.q_ref, Some(vec![0.0, 1.5]));
    assert_eq!(
        notes,
        vec![
            "q converted from encoder counts: q = counts * 2 pi / 4096 rad (only q; q_ref, if \
             present, must already be in rad)"
        ]
    );
    // no unwrapping for an axis: a jump stays
    let (tr, notes) = read("t,q,u\n0,6.2,0\n0.1,0.1,0\n");
    assert_eq!(tr.q, vec![6.2, 0.1]);
    assert!(notes.is_empty(), "{notes:?}");
    let bad = ReadOptions {
        counts_per_rev: Some(0.0),
        min_samples: 1,
        ..ReadOptions::default()
    };
    assert!(err_with("t,q,u\n0,0,0\n", "enc.csv", &bad)
        .starts_with("enc.csv: option `counts_per_rev` = 0: must be"));
}

#[test]
fn unreadable_files_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.csv");
    let msg = AxisTrace::read_csv_file(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with(&format!("{}: cannot read: ", path.display())),
        "{msg}"
    );
    let msg = match parse("h.csv", b"t,q,u\n0,0,0\n0.1,\xff,0\n", &opts(1)) {
        Ok(_) => panic!(),
        Err(e) => e.to_string(),
    };
    assert_eq!(msg, "h.csv line 3, column 2 (`q`): not valid UTF-8");
}

// ---- in memory ------------------------------------------------------------------------------

fn sample() -> AxisTrace {
    AxisTrace {
        t: vec![0.0, 0.001, 0.002, 0.003],
        q: vec![1e-5, 2.2e-5, 3.1e-5, 0.1 + 0.2],
        u: vec![89.2, -3.5, 1e-300, 95.0],
        q_ref: Some(vec![1e-4, 1.2e-4, 1.4e-4, 1.6e-4]),
        others: vec![("pulses".into(), vec![0.0, 5.0, 0.0, 2.5])],
    }
}

#[test]
fn write_then_read_is_bit_for_bit() {
    let tr = sample();
    let mut out = Vec::new();
    tr.write_csv(&mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("t,q,q_ref,u,pulses\n"), "{text}");
    let (back, notes) = AxisTrace::read_csv_str(&text, "back.csv", &opts(4)).unwrap();
    assert!(notes.is_empty(), "{notes:?}");
    let bits = |a: &AxisTrace| -> Vec<(String, Vec<u64>)> {
        a.columns()
            .iter()
            .map(|(n, v)| (n.to_string(), v.iter().map(|x| x.to_bits()).collect()))
            .collect()
    };
    assert_eq!(bits(&back), bits(&tr));
}

#[test]
fn slice_cuts_every_column_and_never_panics() {
    let tr = sample();
    let part = tr.slice(1..3);
    assert_eq!(part.t, vec![0.001, 0.002]);
    assert_eq!(part.q_ref, Some(vec![1.2e-4, 1.4e-4]));
    assert_eq!(part.others[0].1, vec![5.0, 0.0]);
    assert_eq!(tr.slice(2..99).len(), 2);
    assert!(tr.slice(7..9).is_empty());
    #[allow(clippy::reversed_empty_ranges)]
    let backwards = tr.slice(3..1);
    assert!(backwards.is_empty());
}

#[test]
fn validate_names_the_column() {
    let check = |tr: &AxisTrace| tr.validate("emps", 1).unwrap_err().to_string();
    sample().validate("emps", 4).unwrap();
    let mut tr = sample();
    tr.others[0].1.pop();
    assert_eq!(
        check(&tr),
        "emps: column `pulses` has 3 samples but `t` has 4"
    );
    let mut tr = sample();
    tr.q[2] = f64::INFINITY;
    assert_eq!(
        check(&tr),
        "emps: column `q`, sample 2: inf is not finite (nan and inf are not allowed)"
    );
    let mut tr = sample();
    tr.t[3] = 0.0;
    assert!(check(&tr).starts_with("emps: sample 3: t = 0 is not greater"));
    let mut tr = sample();
    tr.others.push(("force".into(), vec![0.0; 4]));
    assert_eq!(
        check(&tr),
        "emps: other column `force`: the name of an axis column (t, q, u, force, torque, q_ref)"
    );
    let mut tr = sample();
    tr.others.push(("pulses".into(), vec![0.0; 4]));
    assert!(check(&tr).contains("the name of an earlier column of `others`"));
    let mut tr = sample();
    tr.others[0].0 = String::new();
    assert!(check(&tr).contains("an empty or index name"));
    assert_eq!(
        sample().validate("emps", 5).unwrap_err().to_string(),
        "emps: 4 samples found, at least 5 are needed"
    );
}

#[test]
fn an_absurd_force_or_position_is_refused() {
    let e = err("t,q,force\n0,0,1\n0.001,0,1e200\n");
    assert!(
        e.starts_with("axis.csv line 3, column 3 (`force`): `1e200` is implausibly large"),
        "{e}"
    );
    let e = err("t,q,u\n0,0,1\n0.001,1e308,1\n");
    assert!(e.contains("line 3, column 2 (`q`)"), "{e}");
    // an other column with an absurd cell is not kept (so it cannot be a known force)
    let (tr, notes) = read("t,q,u,f_ext\n0,0,1,0\n0.001,0,1,1e300\n");
    assert!(tr.others.is_empty());
    assert!(
        notes
            .iter()
            .any(|n| n.contains("f_ext") && n.contains("implausibly")),
        "{notes:?}"
    );
}

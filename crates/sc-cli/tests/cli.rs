//! End-to-end tests of the `sc` binary.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Output;

const PAPER_PARAMS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/paper_params.json");
/// theta(2 s) of the paper's Sec. 5.2 run, rad.
const THETA_END: f64 = 29.38250370;
const HEADER: &str = "t,theta,omega,alpha,iq,x_b,v_b";

fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).expect("UTF-8 output")
}

/// `sc simulate ARGS --out DIR/trace.csv`; returns the output and the target path.
fn simulate_to(dir: &Path, args: &[&str]) -> (Output, PathBuf) {
    let target = dir.join("trace.csv");
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", path_str(&target)]);
    (sc(&all), target)
}

/// Rows of a trace CSV as numbers (header checked).
fn rows(csv: &str) -> Vec<Vec<f64>> {
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(HEADER));
    lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

fn last_theta(csv: &str) -> f64 {
    rows(csv).last().unwrap()[1]
}

fn paper_json() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(PAPER_PARAMS).unwrap()).unwrap()
}

#[test]
fn default_run_writes_the_paper_trace() {
    let dir = tempfile::tempdir().unwrap();
    let (out, target) = simulate_to(dir.path(), &[]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(out.stdout.is_empty());
    let csv = std::fs::read_to_string(&target).unwrap();
    let rows = rows(&csv);
    assert_eq!(rows.len(), 2001);
    assert!(rows.iter().all(|r| r.len() == 7));
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(rows[2000][0], 2.0);
    assert!((last_theta(&csv) - THETA_END).abs() < 1e-6);
    assert_dir_holds(dir.path(), &["trace.csv"]);

    // One summary line on stderr.
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("sc simulate: 2001 samples, t = 0..2 s, dt = 0.001 s, RK4"));
    assert!(err.contains("input const:0.4"), "{err}");
    assert!(err.contains("theta(end) = 29.382504 rad"), "{err}");
    assert!(err.contains("dead-centre kinks"), "{err}");
    assert!(err
        .trim_end()
        .ends_with(&format!("-> {}", target.display())));
}

#[test]
fn without_out_the_trace_goes_to_stdout() {
    let out = sc(&["simulate"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = stdout(&out);
    assert_eq!(rows(&csv).len(), 2001);
    assert!((last_theta(&csv) - THETA_END).abs() < 1e-6);
    assert!(stderr(&out).starts_with("sc simulate: 2001 samples"));
    assert!(stderr(&out).trim_end().ends_with("-> stdout"));

    let dir = tempfile::tempdir().unwrap();
    let (_, target) = simulate_to(dir.path(), &[]);
    assert_eq!(std::fs::read_to_string(target).unwrap(), csv);
}

#[test]
fn paper_params_file_gives_the_same_bytes_as_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let default = sc(&["simulate"]);
    let from_file = sc(&["simulate", "--params", PAPER_PARAMS]);
    assert!(from_file.status.success(), "{}", stderr(&from_file));
    assert_eq!(default.stdout, from_file.stdout);

    // A result file (parameters under "parameters") is accepted too.
    let result = dir.path().join("result.json");
    let wrapped = serde_json::json!({"parameters": paper_json(), "rms": 0.0});
    std::fs::write(&result, wrapped.to_string()).unwrap();
    let from_result = sc(&["simulate", "--params", path_str(&result)]);
    assert!(from_result.status.success(), "{}", stderr(&from_result));
    assert_eq!(default.stdout, from_result.stdout);
}

#[test]
fn bad_parameters_name_the_problem_and_write_nothing() {
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = paper_json();
        f(&mut v);
        v.to_string()
    };
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "l_le_r.json",
            edit(&|v| v["mechanism"]["l"] = 0.02.into()),
            vec!["mechanism.l", "greater than r"],
        ),
        (
            "negative_mass.json",
            edit(&|v| v["mechanism"]["m3"] = (-0.6).into()),
            vec!["mechanism.m3", "negative"],
        ),
        (
            "unknown_key.json",
            edit(&|v| v["motor"]["kv"] = 1.0.into()),
            vec!["unknown field `kv`"],
        ),
        (
            "missing_key.json",
            edit(&|v| {
                v["load"].as_object_mut().unwrap().remove("f_b");
            }),
            vec!["missing field `f_b`"],
        ),
        (
            "not_json.json",
            "{\"mechanism\":\n  oops".to_string(),
            vec!["line 2", "column"],
        ),
    ];
    for (name, text, needles) in cases {
        let dir = tempfile::tempdir().unwrap();
        let params = dir.path().join(name);
        std::fs::write(&params, text).unwrap();
        let (out, _) = simulate_to(dir.path(), &["--params", path_str(&params)]);
        let mut needles = needles;
        needles.push(name); // the message names the file
        assert_fails_with(&out, &needles);
        assert_dir_holds(dir.path(), &[name]);
    }

    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_params.json");
    let (out, _) = simulate_to(dir.path(), &["--params", path_str(&missing)]);
    assert_fails_with(&out, &[path_str(&missing), "No such file"]);
    assert_dir_holds(dir.path(), &[]);
}

#[test]
fn bad_options_fail_clearly_and_write_nothing() {
    let cases: &[(&[&str], &[&str])] = &[
        (&["--dt", "3"], &["`dt` = 3", "must not exceed t_end"]),
        (&["--dt", "0"], &["`dt` = 0", "positive"]),
        (&["--t-end", "-1"], &["`t_end` = -1", "positive"]),
        (&["--t-end", "nan"], &["`t_end`"]),
        (
            &["--input", "sine:amp=0.2"],
            &["input spec `sine:amp=0.2`", "missing required key `freq`"],
        ),
        (&["--input", "ramp:1"], &["unknown profile `ramp`"]),
        (
            &["--input", "csv:no_such_input.csv"],
            &["no_such_input.csv", "cannot read"],
        ),
        (&["--method", "adaptive", "--rtol", "2"], &["`rtol` = 2"]),
        (&["--steps-per-sample", "0"], &["`steps_per_sample` = 0"]),
    ];
    for (args, needles) in cases {
        let dir = tempfile::tempdir().unwrap();
        let (out, _) = simulate_to(dir.path(), args);
        assert_fails_with(&out, needles);
        assert_dir_holds(dir.path(), &[]);
    }
}

#[test]
fn unwritable_out_fails_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("no_such_dir").join("trace.csv");
    let out = sc(&["simulate", "--out", path_str(&target)]);
    assert_fails_with(&out, &["cannot write", "no_such_dir", "does not exist"]);
    assert_dir_holds(dir.path(), &[]);

    let out = sc(&["simulate", "--out", path_str(dir.path())]);
    assert_fails_with(&out, &["is a directory"]);
    assert_dir_holds(dir.path(), &[]);
}

#[test]
fn a_failed_run_leaves_an_existing_out_file_intact() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("trace.csv");
    std::fs::write(&target, "keep me").unwrap();
    let params = dir.path().join("bad.json");
    std::fs::write(&params, "{}").unwrap();
    for args in [
        vec!["--params", path_str(&params)],
        vec!["--dt", "5"],
        vec!["--input", "square:amp=0.4,period=-1"],
        vec!["--omega0", "1e300", "--theta0", "1e308"], // fails inside the integrator
    ] {
        let (out, _) = simulate_to(dir.path(), &args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stderr(&out));
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        assert_dir_holds(dir.path(), &["bad.json", "trace.csv"]);
    }
    // A successful run replaces it.
    let (out, _) = simulate_to(dir.path(), &[]);
    assert!(out.status.success());
    assert!(std::fs::read_to_string(&target)
        .unwrap()
        .starts_with(HEADER));
}

#[test]
fn adaptive_agrees_with_rk4() {
    let rk4 = sc(&["simulate"]);
    let adaptive = sc(&["simulate", "--method", "adaptive"]);
    assert!(adaptive.status.success(), "{}", stderr(&adaptive));
    assert!(stderr(&adaptive).contains("adaptive Dormand-Prince 5(4) (rtol 1e-10, atol 1e-12)"));
    let a = last_theta(&stdout(&adaptive));
    let r = last_theta(&stdout(&rk4));
    assert!((a - r).abs() < 1e-6, "adaptive {a} vs rk4 {r}");
    assert!((a - THETA_END).abs() < 1e-6);
}

#[test]
fn options_change_the_run() {
    let out = sc(&[
        "simulate",
        "--t-end",
        "1",
        "--dt",
        "0.02",
        "--steps-per-sample",
        "4",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = stdout(&out);
    let rows = rows(&csv);
    assert_eq!(rows.len(), 51);
    assert_eq!(rows[50][0], 1.0);
    assert!(stderr(&out).contains("RK4 (4 steps/sample)"));

    let push = sc(&["simulate", "--fb-reading", "constant-push"]);
    let theta = last_theta(&stdout(&push));
    assert!((theta - 29.5848).abs() < 1e-3, "{theta}");

    let start = sc(&[
        "simulate", "--theta0", "-1.5", "--omega0", "2", "--t-end", "0.01",
    ]);
    assert!(start.status.success(), "{}", stderr(&start));
    let first = &rows_of(&start)[0];
    assert_eq!((first[1], first[2]), (-1.5, 2.0));
}

fn rows_of(out: &Output) -> Vec<Vec<f64>> {
    rows(&stdout(out))
}

#[test]
fn tolerances_with_rk4_are_reported_as_ignored() {
    let out = sc(&["simulate", "--rtol", "1e-6", "--t-end", "0.01"]);
    assert!(out.status.success());
    assert!(stderr(&out).contains("warning: --rtol/--atol applies only to --method adaptive"));
}

#[test]
fn usage_errors_keep_clap_behaviour() {
    for args in [
        &["simulate", "--dt", "abc"][..],
        &["simulate", "--method", "euler"],
        &["simulate", "--no-such-option"],
        &["frobnicate"],
        &[],
    ] {
        let out = sc(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = stderr(&out);
        assert!(err.contains("--help"), "{args:?}: {err}");
    }
}

#[test]
fn help_and_version() {
    let out = sc(&["--help"]);
    assert!(out.status.success());
    let top = stdout(&out);
    assert!(top.contains("slider-crank") && top.contains("Eq. 35"));
    assert!(top.contains("simulate"));

    for flag in ["--help", "-h"] {
        let out = sc(&["simulate", flag]);
        assert!(out.status.success());
        let help = stdout(&out);
        for form in [
            "const:0.4",
            "step:t0=0.5,a0=0,a1=0.4",
            "steps:t=0;1.3;2.6,v=0.2;0.4;0.6",
            "sine:offset=0.3,amp=0.2,freq=1,phase=0",
            "square:amp=0.4,period=1,offset=0,duty=0.5",
            "chirp:amp=0.4,f0=0.2,f1=8,offset=0,T=<t_end>",
            "multisine:amp=0.5,freqs=0.5;1;2;4;8,offset=0",
            "csv:FILE",
        ] {
            assert!(help.contains(form), "{flag}: missing {form}");
        }
        for column in [
            "t (s)",
            "theta (rad",
            "omega (rad/s)",
            "alpha (rad/s^2)",
            "iq (A",
            "x_b (m",
            "v_b (m/s",
        ] {
            assert!(help.contains(column), "{flag}: missing {column}");
        }
        for option in [
            "--params",
            "--input",
            "--t-end",
            "--dt",
            "--out",
            "--method",
            "--rtol",
            "--atol",
            "--steps-per-sample",
            "--theta0",
            "--omega0",
            "--fb-reading",
        ] {
            assert!(help.contains(option), "{flag}: missing {option}");
        }
        assert!(help.contains("sc simulate --out data/paper_sec52.csv"));
    }

    let out = sc(&["--version"]);
    assert!(out.status.success());
    assert!(stdout(&out).starts_with(concat!("sc ", env!("CARGO_PKG_VERSION"))));
}

#[test]
fn measurement_options_make_a_realistic_trace() {
    let run = |extra: &[&str]| {
        let mut args = vec!["simulate", "--dt", "0.02", "--t-end", "1"];
        args.extend_from_slice(extra);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_sc"))
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let noisy = run(&[
        "--noise-theta",
        "1e-3",
        "--counts-per-rev",
        "4096",
        "--no-alpha",
        "--no-slider",
        "--seed",
        "4",
    ]);
    assert!(noisy.starts_with("t,theta,omega,iq\n"), "{noisy}");
    assert_eq!(
        noisy,
        run(&[
            "--noise-theta",
            "1e-3",
            "--counts-per-rev",
            "4096",
            "--no-alpha",
            "--no-slider",
            "--seed",
            "4"
        ])
    );
    assert_ne!(
        noisy,
        run(&[
            "--noise-theta",
            "1e-3",
            "--counts-per-rev",
            "4096",
            "--no-alpha",
            "--no-slider",
            "--seed",
            "5"
        ])
    );
    assert!(run(&["--no-omega", "--no-alpha"]).starts_with("t,theta,iq,x_b,v_b\n"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sc"))
        .args(["simulate", "--noise-omega", "-1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--noise-omega"));
}

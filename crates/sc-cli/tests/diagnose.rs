//! `sc diagnose` from the command line: the paper's story on the built-in data, the report's
//! stable fields, the extended parameters re-simulating, plots, and bad input.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_dir_holds, assert_fails_with, path_str, sc, stderr};
use serde_json::Value;

fn story() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper_story.csv")
}

/// The README's first command: the paper's story names the damping, measures the gain and
/// writes a report whose extended parameters `sc simulate` accepts; the plots are written.
#[test]
fn paper_story_report_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report.json");
    let plots = dir.path().join("plots");
    let run = sc(&[
        "diagnose",
        path_str(&story()),
        "--out",
        path_str(&out),
        "--plots",
        path_str(&plots),
    ]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("verdict: effects_found"), "{err}");
    assert!(err.contains("crank_viscous_damping"), "{err}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for key in ["baseline", "findings", "extended", "verdict", "summary"] {
        assert!(r.get(key).is_some(), "report lacks {key}");
    }
    for key in ["theta_rms", "omega_rms", "fit_percent"] {
        assert!(r["baseline"]["holdout"][key].is_number(), "{key}");
        assert!(r["extended"]["holdout"][key].is_number(), "{key}");
    }
    assert!(r["baseline"]["residual_tests"]["whiteness"]["p_value"].is_number());
    let f = &r["findings"][0];
    assert_eq!(f["effect"], "crank_viscous_damping");
    let c_d = f["parameters"]["c_d"].as_f64().unwrap();
    assert!((c_d - 3.145e-4).abs() < 0.05 * 3.145e-4, "c_d {c_d}");
    assert!(f["stderr"]["c_d"].as_f64().unwrap() > 0.0);
    for key in [
        "omega_rms_before",
        "omega_rms_after",
        "fit_percent_before",
        "fit_percent_after",
        "delta_bic",
    ] {
        assert!(f["gain"][key].is_number(), "gain.{key}");
    }
    assert!(f["gain"]["delta_bic"].as_f64().unwrap() < -10.0);
    assert!(f["confounded_with"].is_array());
    assert_eq!(r["verdict"], "effects_found");
    // The extended parameters re-simulate.
    let params = dir.path().join("extended.json");
    std::fs::write(&params, r["extended"]["parameters"].to_string()).unwrap();
    let sim = sc(&[
        "simulate",
        "--params",
        path_str(&params),
        "--t-end",
        "0.1",
        "--out",
        path_str(&dir.path().join("sim.csv")),
    ]);
    assert!(sim.status.success(), "{}", stderr(&sim));
    assert_dir_holds(
        &plots,
        &[
            "compare.png",
            "compare.svg",
            "gain.png",
            "gain.svg",
            "residual_angle.png",
            "residual_angle.svg",
            "residual_time.png",
            "residual_time.svg",
        ],
    );
}

/// A validation file instead of a held-out tail, and a restricted effect list.
#[test]
fn validate_and_effects_options() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    let run = sc(&[
        "diagnose",
        path_str(&story()),
        "--validate",
        path_str(&story()),
        "--effects",
        "torque_ripple,slider_spring",
        "--out",
        path_str(&out),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let roles: Vec<&str> = r["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["role"].as_str().unwrap())
        .collect();
    assert_eq!(roles, ["estimation", "holdout"]);
    for c in r["candidates"].as_array().unwrap() {
        let e = c["effect"].as_str().unwrap();
        assert!(e == "torque_ripple" || e == "slider_spring", "{e}");
    }
    // Neither explains a damping: nothing may be claimed.
    assert_ne!(r["verdict"], "effects_found", "{}", r["summary"]);
}

#[test]
fn bad_input_fails_clearly_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    let s = path_str(&story()).to_string();
    let o = path_str(&out).to_string();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["diagnose", &s, "--effects", "gremlins", "--out", &o],
            vec!["unknown effect `gremlins`"],
        ),
        (
            vec!["diagnose", &s, "--holdout", "1.5", "--out", &o],
            vec!["--holdout", "between 0 and 1"],
        ),
        (
            vec!["diagnose", &s, "--free", "m9", "--out", &o],
            vec!["--free", "m9"],
        ),
        (
            vec!["diagnose", "no/such.csv", "--out", &o],
            vec!["no/such.csv"],
        ),
        (
            vec!["diagnose", &s, "--max-effects", "0", "--out", &o],
            vec!["--max-effects"],
        ),
        (
            vec!["diagnose", &s, "--intersample", "linear", "--out", &o],
            vec!["--intersample", "linear", "zoh, foh, auto"],
        ),
    ];
    for (args, needles) in cases {
        assert_fails_with(&sc(&args), &needles);
    }
    // A trace too short to hold out names the file.
    let short = dir.path().join("short.csv");
    let mut text = String::from("t,theta,iq\n");
    for k in 0..30 {
        text.push_str(&format!("{},{},0.4\n", k as f64 * 1e-3, k as f64 * 1e-3));
    }
    std::fs::write(&short, text).unwrap();
    assert_fails_with(
        &sc(&["diagnose", path_str(&short), "--out", &o]),
        &["short.csv"],
    );
    assert_dir_holds(dir.path(), &["short.csv"]);
}

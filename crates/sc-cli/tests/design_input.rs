//! `sc design-input` from the command line: a design from a real diagnosis report, the table
//! `sc simulate` runs, and the errors of bad use.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_dir_holds, assert_fails_with, path_str, sc, stderr};
use serde_json::Value;

fn story() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper_story.csv")
}

/// The paper story's report (written once per test into `dir`).
fn report(dir: &Path) -> PathBuf {
    let out = dir.join("report.json");
    let run = sc(&["diagnose", path_str(&story()), "--out", path_str(&out)]);
    assert!(run.status.success(), "{}", stderr(&run));
    out
}

#[test]
fn designs_from_the_paper_story_and_simulate_runs_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let rep = report(dir.path());
    let table = dir.path().join("next.csv");
    let summary = dir.path().join("design.json");
    let run = sc(&[
        "design-input",
        path_str(&rep),
        "--out",
        path_str(&table),
        "--summary",
        path_str(&summary),
    ]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("rivals: crank_viscous_damping"), "{err}");
    assert!(err.contains("weakest pair's expected delta BIC"), "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["chosen"], "designed", "{s}");
    assert!(s["input"].as_str().unwrap().starts_with("sines:"), "{s}");
    let designed = s["designed"]["min_delta_bic"].as_f64().unwrap();
    let menu = s["menu"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m["discrimination"]["min_delta_bic"].as_f64())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(designed > menu, "{designed} {menu}");
    assert!(s["gain_over_menu"].as_f64().unwrap() > 0.0);
    assert!(s["origin"]["likeness_before"].as_f64().unwrap() > 0.99);
    let limit = s["limits"]["max_current_a"].as_f64().unwrap();
    let text = std::fs::read_to_string(&table).unwrap();
    assert!(text.starts_with("t,iq\n"));
    for line in text.lines().skip(1) {
        let iq: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert!(iq.abs() <= limit + 1e-12, "{line}");
    }
    // `sc simulate` runs the table.
    let sim = dir.path().join("sim.csv");
    let input = format!("csv:{}", table.display());
    let run = sc(&[
        "simulate",
        "--input",
        &input,
        "--t-end",
        "3.6",
        "--dt",
        "0.02",
        "--out",
        path_str(&sim),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert_dir_holds(
        dir.path(),
        &["report.json", "next.csv", "design.json", "sim.csv"],
    );
}

#[test]
fn bad_use_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("next.csv");
    let out_s = path_str(&out);
    // A missing report, and a file that is not JSON.
    let missing = dir.path().join("none.json");
    assert_fails_with(
        &sc(&["design-input", path_str(&missing), "--out", out_s]),
        &["cannot read", "none.json"],
    );
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\n  \"mechanism\": oops\n}\n").unwrap();
    assert_fails_with(
        &sc(&["design-input", path_str(&bad), "--out", out_s]),
        &["bad.json", "not a report's JSON", "line 2"],
    );
    // A report without a confounded group needs --rivals; unknown rivals and a ripple
    // without its order are named.
    let rep = report(dir.path());
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    for f in v["findings"].as_array_mut().unwrap() {
        f["confounded_with"] = Value::Array(Vec::new());
    }
    let lone = dir.path().join("lone.json");
    std::fs::write(&lone, serde_json::to_string(&v).unwrap()).unwrap();
    assert_fails_with(
        &sc(&["design-input", path_str(&lone), "--out", out_s]),
        &["lone.json", "--rivals"],
    );
    assert_fails_with(
        &sc(&[
            "design-input",
            path_str(&rep),
            "--rivals",
            "crank_viscous_damping,gremlins",
            "--out",
            out_s,
        ]),
        &["unknown effect \"gremlins\"", "motor_coulomb_friction"],
    );
    assert_fails_with(
        &sc(&[
            "design-input",
            path_str(&rep),
            "--rivals",
            "crank_viscous_damping,torque_ripple",
            "--out",
            out_s,
        ]),
        &["torque_ripple:K"],
    );
    assert_fails_with(
        &sc(&[
            "design-input",
            path_str(&rep),
            "--max-current",
            "-1",
            "--out",
            out_s,
        ]),
        &["--max-current must be a positive number"],
    );
    let mut axis = v.clone();
    axis["mechanism"] = Value::from("axis");
    let axis_file = dir.path().join("axis.json");
    std::fs::write(&axis_file, serde_json::to_string(&axis).unwrap()).unwrap();
    assert_fails_with(
        &sc(&["design-input", path_str(&axis_file), "--out", out_s]),
        &["axis.json", "parameters"],
    );
    assert_fails_with(
        &sc(&[
            "design-input",
            path_str(&rep),
            "--stroke",
            "0.2",
            "--out",
            out_s,
        ]),
        &["--stroke applies to an axis report only"],
    );
    // An unwritable table fails before any work.
    assert_fails_with(
        &sc(&[
            "design-input",
            path_str(&rep),
            "--out",
            path_str(&dir.path().join("no/such/dir.csv")),
        ]),
        &["does not exist"],
    );
    assert!(!out.exists());
}

fn emps(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file)
}

/// An axis report (EMPS): an open-loop force profile that tells the final model's asymmetric
/// friction from an offset force in its place, within the force limit, the speed limit and
/// the stroke. A Coulomb friction against an offset force is inseparable there: the
/// asymmetric friction's columns hold sgn(q_d).
#[test]
fn designs_a_force_profile_for_the_emps_axis() {
    let dir = tempfile::tempdir().unwrap();
    let rep = dir.path().join("emps.json");
    let run = sc(&[
        "diagnose",
        "--mechanism",
        "axis",
        path_str(&emps("emps_estimation.csv")),
        "--validate",
        path_str(&emps("emps_validation_pulses.csv")),
        "--out",
        path_str(&rep),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let table = dir.path().join("force.csv");
    let summary = dir.path().join("design.json");
    let mut args = vec![
        "design-input",
        path_str(&rep),
        "--out",
        path_str(&table),
        "--summary",
        path_str(&summary),
    ];
    // The axis needs its rivals and limits.
    assert_fails_with(&sc(&args), &["--rivals"]);
    let mut nested = args.clone();
    args.extend(["--rivals", "asymmetric_friction,offset_force"]);
    assert_fails_with(&sc(&args), &["--max-force"]);
    let limits = [
        "--max-force",
        "150",
        "--max-speed",
        "0.3",
        "--stroke",
        "0.2",
    ];
    args.extend(limits);
    nested.extend(["--rivals", "coulomb_friction,offset_force"]);
    nested.extend(limits);
    let run = sc(&nested);
    assert!(run.status.success(), "{}", stderr(&run));
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["chosen"], "none", "{s}");
    assert_eq!(s["inseparable"][0][0], "coulomb_friction", "{s}");
    let run = sc(&args);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["chosen"], "designed", "{s}");
    let d = &s["designed"];
    assert_eq!(d["within_limits"], true, "{d}");
    assert!(d["peak_travel"].as_f64().unwrap() <= 0.2, "{d}");
    assert!(d["peak_speed"].as_f64().unwrap() <= 0.3, "{d}");
    assert!(s["gain_over_menu"].as_f64().unwrap() > 0.0, "{s}");
    let text = std::fs::read_to_string(&table).unwrap();
    assert!(text.starts_with("t,u\n"));
    for line in text.lines().skip(1) {
        let u: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert!(u.abs() <= 150.0 + 1e-9, "{line}");
    }
    assert_eq!(text.lines().count(), 4002);
}

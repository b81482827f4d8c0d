//! `sc diagnose --mechanism axis` from the command line on the real EMPS records: the report's
//! stable fields, the kind taken from --params, and bad input.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_dir_holds, assert_fails_with, path_str, sc, stderr};
use serde_json::Value;

fn emps(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file)
}

/// The README's EMPS command: the ladder, the reference comparison and the pulses.
#[test]
fn emps_report_fields() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("emps.json");
    let run = sc(&[
        "diagnose",
        "--mechanism",
        "axis",
        path_str(&emps("emps_estimation.csv")),
        "--validate",
        path_str(&emps("emps_validation_pulses.csv")),
        "--reference",
        path_str(&emps("emps_reference.json")),
        "--out",
        path_str(&out),
    ]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("verdict: unexplained_residual"), "{err}");
    assert!(err.contains("column `pulses`"), "{err}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for key in [
        "mechanism",
        "verdict",
        "summary",
        "effects",
        "ladder",
        "parameters",
        "candidates",
        "reference",
        "residual",
        "data",
        "notes",
        "elapsed_s",
    ] {
        assert!(r.get(key).is_some(), "report lacks {key}");
    }
    assert_eq!(r["mechanism"], "axis");
    assert_eq!(r["parameters"]["kind"], "axis");
    let rungs = r["ladder"].as_array().unwrap();
    assert_eq!(rungs[0]["effects"].as_array().unwrap().len(), 0);
    for rung in rungs {
        for key in [
            "heldout_rms_force",
            "heldout_rms_velocity",
            "estimation_rms_force",
        ] {
            assert!(rung[key].is_number(), "{key}");
        }
    }
    for k in ["m", "f_v", "f_c", "f_0"] {
        let d = r["reference"]["parameters"][k]["difference_percent"]
            .as_f64()
            .unwrap();
        assert!(d.abs() < 2.0, "{k}: {d}");
    }
    assert_eq!(r["data"]["preprocessing"]["order"], 4);
    assert_eq!(r["data"]["preprocessing"]["decimate"], 5);
    // The final parameters are an axis params file: feed them back as the reference.
    let params = dir.path().join("final.json");
    std::fs::write(&params, r["parameters"].to_string()).unwrap();
    let again = sc(&[
        "diagnose",
        path_str(&emps("emps_estimation.csv")),
        "--params",
        path_str(&params),
        "--reference",
        path_str(&params),
        "--max-effects",
        "1",
        "--out",
        path_str(&dir.path().join("again.json")),
    ]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(
        stderr(&again).contains("Axis diagnosis"),
        "kind taken from --params"
    );
}

#[test]
fn axis_bad_input_is_named() {
    let est = emps("emps_estimation.csv");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    let base = [
        "diagnose",
        "--mechanism",
        "axis",
        path_str(&est),
        "--out",
        path_str(&out),
    ];
    let with = |more: &[&str]| {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(more);
        sc(&v)
    };
    assert_fails_with(&with(&["--free", "m1"]), &["--free", "slider-crank only"]);
    assert_fails_with(
        &with(&["--intersample", "foh"]),
        &["--intersample", "slider-crank only"],
    );
    assert_fails_with(
        &with(&["--effects", "torque_ripple"]),
        &["torque_ripple", "not an axis effect", "viscous_friction"],
    );
    assert_fails_with(
        &with(&["--known-force", "pulses"]),
        &["--known-force pulses", "no record has a column `pulses`"],
    );
    assert_fails_with(&with(&["--cutoff", "900"]), &["cutoff"]);
    assert_fails_with(
        &sc(&["diagnose", "--mechanism", "gantry", path_str(&est)]),
        &["gantry"],
    );
    // A slider-crank trace read as an axis: the missing columns are named.
    let crank = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper_story.csv");
    assert_fails_with(
        &sc(&["diagnose", "--mechanism", "axis", path_str(&crank)]),
        &["paper_story.csv", "`q`"],
    );
    // Axis-only flags on a slider-crank run.
    assert_fails_with(
        &sc(&["diagnose", path_str(&crank), "--known-force", "x"]),
        &["--known-force", "axis only"],
    );
    assert_dir_holds(dir.path(), &[]);
}

#[test]
fn effects_lists_the_axis_catalogue() {
    let run = sc(&["effects", "--mechanism", "axis", "--json"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let cat: Value = serde_json::from_slice(&run.stdout).unwrap();
    let ids: Vec<&str> = cat
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap())
        .collect();
    assert_eq!(
        ids,
        [
            "viscous_friction",
            "coulomb_friction",
            "offset_force",
            "asymmetric_friction",
            "position_ripple"
        ]
    );
}

/// `sc simulate` with an axis parameter file writes an axis record that `sc diagnose` reads
/// back, recovering the parameters it was simulated with.
#[test]
fn simulate_then_diagnose_an_axis() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("axis.csv");
    let sim = sc(&[
        "simulate",
        "--params",
        path_str(&emps("emps_reference.json")),
        "--input",
        "square:amp=60,period=2",
        "--t-end",
        "4",
        "--out",
        path_str(&rec),
    ]);
    assert!(sim.status.success(), "{}", stderr(&sim));
    assert!(stderr(&sim).contains("sc simulate (axis)"));
    let text = std::fs::read_to_string(&rec).unwrap();
    assert!(text.starts_with("t,q,u,qd,qdd\n"), "{}", &text[..40]);
    let out = dir.path().join("r.json");
    let run = sc(&[
        "diagnose",
        "--mechanism",
        "axis",
        path_str(&rec),
        "--out",
        path_str(&out),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let p = &r["parameters"];
    let close = |v: &Value, want: f64, tol: f64| {
        let v = v.as_f64().unwrap();
        assert!((v - want).abs() <= tol * want.abs(), "{v} vs {want}");
    };
    close(&p["mechanism"]["m"], 95.1089, 0.01);
    close(&p["effects"]["viscous_friction"]["f_v"], 203.5034, 0.02);
    close(&p["effects"]["coulomb_friction"]["f_c"], 20.3935, 0.02);
    close(&p["effects"]["offset_force"]["f_0"], -3.1648, 0.03);
    // Slider-crank measurement options are refused for an axis.
    assert_fails_with(
        &sc(&[
            "simulate",
            "--params",
            path_str(&emps("emps_reference.json")),
            "--noise-theta",
            "0.1",
        ]),
        &["--noise-theta", "slider-crank only"],
    );
}

/// `sc identify --mechanism axis`: IDIM-LS of the benchmark's model reproduces the published
/// values; the result file re-simulates; slider-crank options are refused.
#[test]
fn identify_an_axis_by_idim_ls() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fit.json");
    let run = sc(&[
        "identify",
        "--mechanism",
        "axis",
        path_str(&emps("emps_estimation.csv")),
        "--out",
        path_str(&out),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(r["method"], "idim-ls");
    for (k, want) in [
        ("m", 95.1089),
        ("f_v", 203.5034),
        ("f_c", 20.3935),
        ("f_0", -3.1648),
    ] {
        let v = r["estimates"][k].as_f64().unwrap();
        assert!((v - want).abs() < 0.02 * want.abs(), "{k}: {v}");
        assert!(r["stderr"][k].as_f64().unwrap() > 0.0);
    }
    let sim = sc(&["simulate", "--params", path_str(&out), "--t-end", "0.5"]);
    assert!(sim.status.success(), "{}", stderr(&sim));
    let asym = sc(&[
        "identify",
        "--mechanism",
        "axis",
        path_str(&emps("emps_estimation.csv")),
        "--effects",
        "asymmetric_friction",
    ]);
    assert_fails_with(&asym, &["asymmetric_friction refines"]);
    let rga = sc(&[
        "identify",
        "--mechanism",
        "axis",
        path_str(&emps("emps_estimation.csv")),
        "--rga",
    ]);
    assert_fails_with(&rga, &["--rga", "slider-crank only"]);
}

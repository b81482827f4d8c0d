//! The closed loop from the command line (issue 17): `sc simulate` following a reference or
//! replaying a record, `sc identify --method idim-ls|idim-iv|didim`, and the errors of bad use.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_fails_with, path_str, sc, stderr};
use serde_json::Value;

fn emps(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file)
}

/// `sc simulate --reference` replays the validation record, pulses included, and reports the
/// errors against it; the CSV reads back as an axis record with the reference.
#[test]
fn simulate_replays_a_record_in_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cl.csv");
    let run = sc(&[
        "simulate",
        "--params",
        path_str(&emps("emps_closed_loop.json")),
        "--reference",
        path_str(&emps("emps_validation_pulses.csv")),
        "--added-drive",
        "pulses",
        "--out",
        path_str(&out),
    ]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("closed loop, pd controller"), "{err}");
    let rms: f64 = err
        .split("RMS position error ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(rms < 5e-6, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.starts_with("t,q,q_ref,u,qd,q_true,pulses\n"),
        "{}",
        &text[..80]
    );
    assert_eq!(text.lines().count(), 24842);
}

/// Following a reference profile (`--input` is q_ref in m), with sensor noise in the loop.
#[test]
fn simulate_follows_a_reference_profile() {
    let run = sc(&[
        "simulate",
        "--params",
        path_str(&emps("emps_closed_loop.json")),
        "--input",
        "sine:amp=0.05,freq=0.5",
        "--t-end",
        "2",
        "--sensor-noise",
        "1e-6",
        "--seed",
        "4",
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let text = String::from_utf8(run.stdout).unwrap();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // t, q, q_ref, u, qd, q_true. At t = 2 s the reference passes 0 at its top speed (and no
    // acceleration), and the position loop lags it by the ramp's following error: qd / k_p
    // plus the force the motion needs over the loop's stiffness,
    // (f_v qd + f_c + f_0) / (g k_v k_p) (1.017 mm in all, 36 µm of it the force's).
    assert_eq!(last[0], 2.0);
    let (lag, qd) = (last[2] - last[5], last[4]);
    let stiffness = 35.15065188248547 * 243.45 * 160.18;
    let expected = qd / 160.18 + (203.5034 * qd + 20.3935 - 3.1648) / stiffness;
    assert!(
        (lag - expected).abs() < 5e-6,
        "{lag} vs {expected}: {last:?}"
    );
}

/// The three methods write their JSON; the closed-loop ones report their iterations and every
/// one its closed-loop errors.
#[test]
fn identify_by_each_method() {
    let dir = tempfile::tempdir().unwrap();
    for method in ["idim-ls", "idim-iv", "didim"] {
        let out = dir.path().join(format!("{method}.json"));
        let run = sc(&[
            "identify",
            "--method",
            method,
            "--params",
            path_str(&emps("emps_closed_loop.json")),
            path_str(&emps("emps_estimation.csv")),
            "--out",
            path_str(&out),
        ]);
        assert!(run.status.success(), "{}", stderr(&run));
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(r["method"], method);
        let m = r["estimates"]["m"].as_f64().unwrap();
        assert!((m - 95.1).abs() < 1.0, "{method}: {m}");
        let cl = &r["closed_loop"][0];
        assert!(cl["rms_position"].as_f64().unwrap() < 5e-6, "{cl}");
        if method == "idim-ls" {
            assert!(r.get("converged").is_none());
        } else {
            assert_eq!(r["converged"], true);
            assert!(!r["iterations"].as_array().unwrap().is_empty());
        }
    }
}

#[test]
fn closed_loop_misuse_is_named() {
    let est = emps("emps_estimation.csv");
    // A closed-loop method without a controller.
    let run = sc(&[
        "identify",
        "--mechanism",
        "axis",
        "--method",
        "didim",
        path_str(&est),
    ]);
    assert_fails_with(&run, &["--method didim", "controller"]);
    // An axis method on a slider-crank.
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper_sec52.csv");
    let run = sc(&["identify", "--method", "idim-iv", path_str(&paper)]);
    assert_fails_with(&run, &["idim-iv", "--mechanism axis"]);
    // A slider-crank method on an axis.
    let run = sc(&[
        "identify",
        "--mechanism",
        "axis",
        "--method",
        "varpro",
        path_str(&est),
    ]);
    assert_fails_with(&run, &["idim-ls, idim-iv or didim"]);
    // A reference record without q_ref.
    let dir = tempfile::tempdir().unwrap();
    let bare = dir.path().join("bare.csv");
    let rows: String = (0..12)
        .map(|k| format!("{},0,0\n", k as f64 * 1e-3))
        .collect();
    std::fs::write(&bare, format!("t,q,u\n{rows}")).unwrap();
    let run = sc(&[
        "simulate",
        "--params",
        path_str(&emps("emps_closed_loop.json")),
        "--reference",
        path_str(&bare),
    ]);
    assert_fails_with(&run, &["bare.csv", "q_ref"]);
    // Closed-loop flags without a controller.
    let run = sc(&[
        "simulate",
        "--params",
        path_str(&emps("emps_reference.json")),
        "--reference",
        path_str(&est),
    ]);
    assert_fails_with(&run, &["--reference", "controller"]);
    // A column that is not there.
    let run = sc(&[
        "identify",
        "--method",
        "didim",
        "--params",
        path_str(&emps("emps_closed_loop.json")),
        "--added-drive",
        "nope",
        path_str(&est),
    ]);
    assert_fails_with(&run, &["nope"]);
    // A bad controller names its field.
    let bad = dir.path().join("bad.json");
    let text = std::fs::read_to_string(emps("emps_closed_loop.json"))
        .unwrap()
        .replace("\"kp\": 160.18", "\"kp\": -1");
    std::fs::write(&bad, text).unwrap();
    let run = sc(&["simulate", "--params", path_str(&bad), "--t-end", "0.1"]);
    assert_fails_with(&run, &["controller.kp"]);
}

//! End-to-end tests of `sc identify` (the real binary) on the paper's Sec. 5.2 trace
//! (data/paper_sec52.csv: RK4 at 1 ms, iq = 0.4 A, 2 s, with the model's exact alpha).

mod common;
use common::*;

use std::path::{Path, PathBuf};

use serde_json::Value;

const PAPER_TRACE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/paper_sec52.csv");
/// The paper's m1, m2, m3 (kg), r, l (m).
const TRUTH: [(&str, f64); 5] = [
    ("m1", 0.232),
    ("m2", 0.332),
    ("m3", 0.600),
    ("r", 0.030),
    ("l", 0.217),
];
/// theta(2 s) of the paper's Sec. 5.2 run, rad.
const THETA_END: f64 = 29.38250370;
/// The documented top-level keys of the result JSON.
const KEYS: [&str; 14] = [
    "method",
    "parameters",
    "estimate",
    "stderr",
    "correlation",
    "condition_number",
    "fitness",
    "rms",
    "history",
    "seed",
    "elapsed_s",
    "evaluations",
    "inputs",
    "warnings",
];

/// `sc identify ARGS` with the result on stdout, parsed.
fn identify(args: &[&str]) -> (Value, String) {
    let mut all = vec!["identify"];
    all.extend_from_slice(args);
    let out = sc(&all);
    let err = stderr(&out);
    assert!(out.status.success(), "{args:?}: {err}");
    let json = serde_json::from_slice(&out.stdout).expect("the result is JSON");
    (json, err)
}

/// Largest relative error of the estimates of `names` against the paper's values.
fn worst_rel_error(result: &Value, names: &[&str]) -> f64 {
    names
        .iter()
        .map(|n| {
            let truth = TRUTH.iter().find(|(k, _)| k == n).unwrap().1;
            let est = result["estimate"][n].as_f64().unwrap_or(f64::NAN);
            (est - truth).abs() / truth
        })
        .fold(0.0, f64::max)
}

const ALL5: [&str; 5] = ["m1", "m2", "m3", "r", "l"];
const MASSES: [&str; 3] = ["m1", "m2", "m3"];

/// Write the columns t, theta, iq of the paper's trace (no omega, no alpha) to DIR/NAME.
fn theta_only_trace(dir: &Path, name: &str) -> PathBuf {
    let text = std::fs::read_to_string(PAPER_TRACE).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, theta, iq) = (col("t"), col("theta"), col("iq"));
    let mut out = String::from("t,theta,iq\n");
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        out.push_str(&format!("{},{},{}\n", f[t], f[theta], f[iq]));
    }
    let path = dir.join(name);
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn rga_recovers_the_paper_parameters_and_the_result_simulates() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("r.json");
    let out = sc(&["identify", "--rga", PAPER_TRACE, "--out", path_str(&target)]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(out.stdout.is_empty(), "the result goes to --out");
    assert_dir_holds(dir.path(), &["r.json"]);

    let result: Value = serde_json::from_str(&std::fs::read_to_string(&target).unwrap()).unwrap();
    for key in KEYS {
        assert!(result.get(key).is_some(), "missing key {key}: {result}");
    }
    for key in ["equation", "theta", "omega"] {
        assert!(
            result["rms"][key].is_number(),
            "rms.{key}: {}",
            result["rms"]
        );
    }
    assert_eq!(result["method"], "rga");
    assert_eq!(result["seed"], 0);
    assert!(result["elapsed_s"].as_f64().unwrap() > 0.0);
    assert_eq!(result["inputs"][0]["samples"], 2001);
    assert_eq!(result["inputs"][0]["file"], PAPER_TRACE);
    let history = result["history"].as_array().unwrap();
    assert_eq!(
        history.len(),
        31,
        "the initial population and 30 generations"
    );
    assert_eq!(result["history_genes"], serde_json::json!(["r", "l"]));
    for n in ALL5 {
        assert!(result["stderr"][n].is_number(), "stderr.{n}");
        assert!(result["correlation"][n][n].is_number(), "correlation.{n}");
    }

    // parameters.mechanism carries the estimates; measured worst relative error 2.4e-15.
    let mech = &result["parameters"]["mechanism"];
    for (name, truth) in TRUTH {
        let v = mech[name].as_f64().unwrap();
        assert!((v - truth).abs() <= 1e-3 * truth, "{name} = {v}");
        assert_eq!(result["estimate"][name], mech[name]);
    }
    let worst = worst_rel_error(&result, &ALL5);
    assert!(worst < 1e-9, "worst relative error {worst:e}");
    assert!(result["rms"]["equation"].as_f64().unwrap() < 1e-12);
    assert!(result["rms"]["theta"].as_f64().unwrap() < 1e-9);

    // The summary on stderr.
    let first = err.lines().next().unwrap();
    assert!(
        first.starts_with("sc identify: method rga (seed 0), 2001 samples from 1 file, "),
        "{err}"
    );
    assert!(
        first.contains(" evaluations in ") && first.ends_with(&format!("-> {}", target.display()))
    );
    for line in [
        "  m1 = 0.232000 kg  ± ",
        "  m2 = 0.332000 kg  ± ",
        "  m3 = 0.600000 kg  ± ",
        "  r = 0.030000 m  ± ",
        "  l = 0.217000 m  ± ",
    ] {
        assert!(err.contains(line), "expected `{line}` in: {err}");
    }
    assert!(err.contains("(stderr)\n"), "{err}");
    assert!(err.contains("\nrms: equation "), "{err}");
    assert!(
        err.contains(" N m, theta ") && err.contains(" rad/s\n"),
        "{err}"
    );
    assert!(err.contains("\ncondition number: "), "{err}");

    // The result file is a parameter file for `sc simulate`: it re-runs the paper's trace.
    let sim = sc(&["simulate", "--params", path_str(&target)]);
    assert!(sim.status.success(), "{}", stderr(&sim));
    let csv = String::from_utf8(sim.stdout).unwrap();
    let last = csv.lines().last().unwrap();
    let theta: f64 = last.split(',').nth(1).unwrap().parse().unwrap();
    assert!((theta - THETA_END).abs() < 1e-6, "theta(2 s) = {theta}");
}

#[test]
fn the_same_seed_gives_the_same_result() {
    let (a, _) = identify(&["--rga", PAPER_TRACE, "--seed", "7"]);
    let (b, _) = identify(&["--method", "rga", PAPER_TRACE, "--seed", "7"]);
    assert_eq!(a["estimate"], b["estimate"]);
    assert_eq!(a["history"], b["history"]);
    assert_eq!(a["seed"], 7);
    let (c, _) = identify(&["--rga", PAPER_TRACE, "--seed", "8"]);
    assert_ne!(a["history"], c["history"], "another seed, another run");
    assert!(worst_rel_error(&c, &ALL5) < 1e-9);
}

#[test]
fn varpro_and_rls_recover_the_masses() {
    // varpro: measured worst relative error 0 (exact to the last bit).
    let (v, err) = identify(&["--method", "varpro", PAPER_TRACE]);
    assert_eq!(v["method"], "varpro");
    assert_eq!(v["seed"], Value::Null);
    let worst = worst_rel_error(&v, &ALL5);
    assert!(worst < 1e-9, "varpro: {worst:e}");
    assert!(
        err.starts_with("sc identify: method varpro, 2001 samples"),
        "{err}"
    );

    // rls with the paper's r, l from the default params: measured 5.7e-9.
    let (r, err) = identify(&["--rls", PAPER_TRACE]);
    assert_eq!(r["method"], "rls");
    assert_eq!(r["seed"], Value::Null);
    let names: Vec<&str> = r["estimate"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(names, ["m1", "m2", "m3"]);
    let worst = worst_rel_error(&r, &MASSES);
    assert!(worst < 1e-6, "rls: {worst:e}");
    assert_eq!(
        r["history"].as_array().unwrap().len(),
        2001,
        "one estimate per sample"
    );
    assert!(
        err.starts_with("sc identify: method rls, 2001 samples"),
        "{err}"
    );

    // with the damping of Eq. 49 (none in this trace): c_d is estimated near 0.
    let (d, err) = identify(&["--rls", PAPER_TRACE, "--with-damping"]);
    assert!(worst_rel_error(&d, &MASSES) < 1e-6, "{}", d["estimate"]);
    let c_d = d["estimate"]["c_d"].as_f64().unwrap();
    assert!(c_d.abs() < 1e-9, "c_d = {c_d}");
    assert!(
        err.contains("  c_d = ") && err.contains(" N m s/rad  ± "),
        "{err}"
    );
    assert!(d["parameters"]["effects"]["crank_viscous_damping"]["c_d"].is_number());
}

#[test]
fn a_trace_without_omega_and_alpha_is_differentiated() {
    let dir = tempfile::tempdir().unwrap();
    let trace = theta_only_trace(dir.path(), "theta_only.csv");
    for method in ["rga", "varpro"] {
        let (result, err) = identify(&["--method", method, path_str(&trace)]);
        // Measured worst relative error 6.6e-6 for both.
        let worst = worst_rel_error(&result, &ALL5);
        assert!(worst < 1e-4, "{method}: {worst:e}: {}", result["estimate"]);
        let input = &result["inputs"][0];
        let samples = input["samples"].as_u64().unwrap();
        assert!(
            samples < 2001 && samples > 1900,
            "trimmed at the ends: {samples}"
        );
        let notes = input["notes"].as_array().unwrap();
        assert!(
            notes
                .iter()
                .any(|n| n.as_str().unwrap().contains("derivatives estimated")),
            "{notes:?}"
        );
        assert!(
            err.contains(&format!("note: {}: derivatives estimated", trace.display())),
            "{err}"
        );
    }
    // RLS: measured 6.3e-7.
    let (result, _) = identify(&["--rls", path_str(&trace)]);
    let worst = worst_rel_error(&result, &MASSES);
    assert!(worst < 1e-5, "rls: {worst:e}");
}

#[test]
fn bad_input_fails_clearly_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let no_iq = dir.path().join("no_iq.csv");
    std::fs::write(&no_iq, "t,theta,omega\n0,0,0\n0.001,0,0\n").unwrap();
    let missing = dir.path().join("no_such_trace.csv");
    let target = dir.path().join("r.json");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec![path_str(&missing)],
            vec!["no_such_trace.csv", "cannot read"],
        ),
        (
            vec![path_str(&no_iq)],
            vec!["no_iq.csv", "line 1", "required column `iq`"],
        ),
        (
            vec!["--free", "m1,m4", PAPER_TRACE],
            vec!["--free", "unknown parameter `m4`"],
        ),
        (
            vec!["--bounds", "r=0.05", PAPER_TRACE],
            vec!["--bounds item `r=0.05`", "NAME=LO:HI"],
        ),
        (
            vec!["--bounds", "r=0.01:0.05,l=0.5:0.1", PAPER_TRACE],
            vec!["--bounds item `l=0.5:0.1`", "lower bound"],
        ),
        (
            vec!["--bounds", "x=0:1", PAPER_TRACE],
            vec!["--bounds item `x=0:1`", "unknown parameter `x`"],
        ),
        (
            vec!["--bounds", "r=0:abc", PAPER_TRACE],
            vec!["`abc` is not a number"],
        ),
        (
            vec!["--rls", "--free", "m1,m2,m3,r", PAPER_TRACE],
            vec!["RLS", "fix r and l"],
        ),
        (
            vec!["--rga", "--pop", "3", PAPER_TRACE],
            vec!["--pop", "even"],
        ),
        (
            vec!["--rls", "--forgetting", "1.5", PAPER_TRACE],
            vec!["--forgetting", "(0, 1]"],
        ),
        (
            vec!["--method", "varpro", "--grid", "1", PAPER_TRACE],
            vec!["--grid"],
        ),
        (
            vec!["--counts-per-rev", "0", PAPER_TRACE],
            vec!["paper_sec52.csv", "counts_per_rev"],
        ),
    ];
    for (args, needles) in cases {
        let mut all = vec!["identify"];
        all.extend_from_slice(&args);
        all.extend_from_slice(&["--out", path_str(&target)]);
        let out = sc(&all);
        assert_fails_with(&out, &needles);
        assert_dir_holds(dir.path(), &["no_iq.csv"]);
    }

    // A failed run leaves an existing result untouched.
    std::fs::write(&target, "keep me").unwrap();
    let out = sc(&[
        "identify",
        "--rls",
        "--free",
        "r",
        PAPER_TRACE,
        "--out",
        path_str(&target),
    ]);
    assert_fails_with(&out, &["RLS"]);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
    assert_dir_holds(dir.path(), &["no_iq.csv", "r.json"]);
}

#[test]
fn options_of_other_methods_are_reported_as_ignored() {
    let (result, err) = identify(&["--rls", PAPER_TRACE, "--pop", "10", "--grid", "5"]);
    assert_eq!(result["method"], "rls");
    assert!(
        err.contains("warning: --pop does not apply to --method rls; ignored"),
        "{err}"
    );
    assert!(
        err.contains("warning: --grid does not apply to --method rls; ignored"),
        "{err}"
    );
    let (_, err) = identify(&[
        "--rga",
        PAPER_TRACE,
        "--p0",
        "1e6",
        "--gens",
        "5",
        "--pop",
        "10",
    ]);
    assert!(
        err.contains("warning: --p0 does not apply to --method rga; ignored"),
        "{err}"
    );
    assert!(!err.contains("--gens"), "{err}");
    // The default (varpro) is deterministic: a seed does not apply.
    let (result, err) = identify(&[PAPER_TRACE, "--seed", "3"]);
    assert_eq!(result["method"], "varpro");
    assert!(
        err.contains("warning: --seed does not apply to --method varpro; ignored"),
        "{err}"
    );
}

#[test]
fn gene_options_change_the_run() {
    let (result, _) = identify(&[
        "--method",
        "rga-paper",
        PAPER_TRACE,
        "--pop",
        "20",
        "--gens",
        "3",
        "--seed",
        "1",
        "--mutation",
        "0.1",
        "--no-progress",
    ]);
    assert_eq!(result["method"], "rga-paper");
    assert_eq!(result["history"].as_array().unwrap().len(), 4);
    assert_eq!(result["history_genes"], serde_json::json!(ALL5));
    assert_eq!(result["seed"], 1);
}

#[test]
fn usage_errors_keep_clap_behaviour() {
    for args in [
        &["identify"][..],
        &["identify", "--rga", "--rls", PAPER_TRACE],
        &["identify", "--rls", "--method", "varpro", PAPER_TRACE],
        &["identify", "--method", "simplex", PAPER_TRACE],
        &["identify", "--pop", "many", PAPER_TRACE],
        &["identify", "--no-such-option", PAPER_TRACE],
    ] {
        let out = sc(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&out).contains("--help"),
            "{args:?}: {}",
            stderr(&out)
        );
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn help_explains_the_methods_and_the_result() {
    let out = sc(&["identify", "--help"]);
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for word in [
        "Eq. 35",
        "rga ",
        "rga-paper",
        "rls ",
        "varpro",
        "Eqs. 45-47",
        "Sec. 3.1",
        "t (s), theta (rad",
        "iq (A",
        "omega (rad/s), alpha (rad/s^2)",
        "Savitzky-Golay",
        "sc identify --rga data/paper_sec52.csv",
        "sc identify --rls data/paper_sec52.csv --with-damping",
        "sc identify --method varpro trace.csv --free m1,m2,m3,r,l,c_d --out fit.json",
    ] {
        assert!(help.contains(word), "missing `{word}` in:\n{help}");
    }
    for key in KEYS.iter().chain(&["equation", "theta", "omega"]) {
        assert!(help.contains(key), "missing key `{key}`");
    }
    for option in [
        "--rga",
        "--rls",
        "--method",
        "--params",
        "--free",
        "--with-damping",
        "--bounds",
        "--seed",
        "--pop",
        "--gens",
        "--crossover",
        "--mutation",
        "--d ",
        "--grid",
        "--p0",
        "--forgetting",
        "--counts-per-rev",
        "--out",
        "--no-progress",
    ] {
        assert!(help.contains(option), "missing option {option}");
    }
    let top = sc(&["--help"]);
    assert!(String::from_utf8(top.stdout).unwrap().contains("identify"));
}

#[test]
fn refine_and_slider_stages_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let trace = theta_only_trace(dir.path(), "theta_only.csv");
    let (result, err) = identify(&["--refine", path_str(&trace)]);
    assert_eq!(result["method"], "varpro+refine");
    let r = &result["refine"];
    assert!(r["cost_after"].as_f64().unwrap() <= r["cost_before"].as_f64().unwrap());
    assert!(err.contains("output-error refinement"), "{err}");
    assert!(worst_rel_error(&result, &ALL5) < 1e-4);
    // The shipped trace has x_b and v_b: used by default, ignored with --no-slider.
    let (with, err) = identify(&[PAPER_TRACE]);
    assert!(
        with["slider"]["samples"].as_u64().unwrap() > 0,
        "{}",
        with["slider"]
    );
    assert!(err.contains("slider data used"), "{err}");
    let (without, _) = identify(&["--no-slider", PAPER_TRACE]);
    assert!(without.get("slider").is_none());
}

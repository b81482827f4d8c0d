//! The hidden-effect sweep of `sc_core::diagnose::diagnose` (docs/diagnose-accuracy.md).
//!
//! A measurement, not a pass/fail test: it generates traces with known hidden effects (the
//! truth integrated by the adaptive integrator, the profile sampled and held like a digital
//! drive, then quantised, noised and with omega measured or not), diagnoses each with the
//! defaults, scores what was named against what was hidden, and prints one machine-readable
//! line per case (`SWEEP_CASE {json}`) and the aggregate tables in Markdown. The only
//! assertion is that every diagnose call returns Ok, without panicking, within the timeout.
//!
//! ```text
//! cargo test --release --test diagnose_sweep -- --ignored --nocapture
//! ```
//!
//! Environment: `SC_SWEEP_SEEDS` (seeds per scenario, default 3), `SC_SWEEP_ONLY` (run only
//! the scenarios whose id contains this substring; for re-running a part), `SC_SWEEP_TIMEOUT`
//! (seconds per case, default 30).
//!
//! Each case runs in a child process (this binary with `SC_SWEEP_CHILD=index:seed`), so that a
//! call that never returns is killed at the timeout and reported instead of stopping the sweep.
//! The wall time of each call is measured in the child around `diagnose` alone.
//!
//! `SC_SWEEP_EXPORT=DIR` also exports every case for an outside scorer and for other tools
//! (bench/peers/README.md, "sc diagnose side by side"): the parent writes `DIR/params.json`
//! (the known parameters diagnose is given, what a user passes as `--params`) and at the end
//! `DIR/manifest.json` (each case's category, difficulty, hidden effects with their parameters,
//! expected verdict and acceptable groups; [`acceptable_groups`]); each child writes
//! `DIR/traces/<case>.csv` (the measured trace exactly as diagnosed, sc's trace CSV) and
//! `DIR/sc/<case>.json` (sc's full report, as the CLI writes it). `<case>` is the scenario id
//! and the seed, filesystem-safe ([`case_file_id`]). Unset, nothing changes.

use std::collections::{BTreeMap, HashMap};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

use sc_core::diagnose::candidates::{all, all_columns};
use sc_core::diagnose::design::Design;
use sc_core::diagnose::pieces::Piece;
use sc_core::diagnose::report::unexplained;
use sc_core::diagnose::separate::likeness;
use sc_core::diagnose::{diagnose, DiagnoseOptions, Report};
use sc_core::identify::data::linear_columns;
use sc_core::integrate::Method;
use sc_core::measure::Measurement;
use sc_core::{Input, Params, SimOptions, Trace};
use sc_workspace_tests::{run_child, ChildOutcome, Generated, SweepEnv};
use serde_json::json;

/// The input profiles (docs/formats.md#input-specs), rotated over the scenarios.
const INPUTS: [&str; 6] = [
    "const:0.4",
    "steps:t=0;0.5;1;1.5,v=0.2;0.5;0.3;0.6",
    "sine:offset=0.3,amp=0.3,freq=1",
    "square:amp=0.5,period=1",
    "chirp:amp=0.5,f0=0.2,f1=5,offset=0.2",
    "multisine:amp=1.2,freqs=0.5;1;2;4,offset=0.2",
];

/// The catalogue, in catalogue order, with the linear parameter that is scored.
const EFFECTS: [(&str, &str); 10] = [
    ("crank_viscous_damping", "c_d"),
    ("slider_coulomb_friction", "f_c"),
    ("slider_viscous_friction", "c_s"),
    ("motor_coulomb_friction", "tau_c"),
    ("external_slider_force", "f_e"),
    ("crank_imbalance", "mu_e"),
    ("torque_ripple", "a"),
    ("torque_constant_error", "eps"),
    ("current_lag", "t_c"),
    ("slider_spring", "k_s"),
];

const PSIS: [f64; 5] = [0.0, 1.1, 2.4, -0.8, -2.2];
const RIPPLE_K: [u32; 3] = [3, 6, 8];

/// How a trace is measured.
#[derive(Debug, Clone, Copy)]
struct Meas {
    dt: f64,
    t_end: f64,
    counts: Option<u32>,
    theta_noise: f64,
    omega_noise: Option<f64>,
}

const fn ms1(counts: u32, theta_noise: f64, omega_noise: Option<f64>) -> Meas {
    Meas {
        dt: 1e-3,
        t_end: 2.0,
        counts: Some(counts),
        theta_noise,
        omega_noise,
    }
}

const fn ms20(counts: u32, theta_noise: f64, omega_noise: Option<f64>) -> Meas {
    Meas {
        dt: 20e-3,
        t_end: 4.0,
        counts: Some(counts),
        theta_noise,
        omega_noise,
    }
}

/// Measurement settings per sample period (index 0: 1 ms / 2 s, 1: 20 ms / 4 s), rotated.
const MEAS: [[Meas; 4]; 2] = [
    [
        ms1(4096, 0.0, Some(0.01)),
        ms1(4096, 2e-4, None),
        ms1(1024, 0.0, None),
        ms1(4096, 1e-3, Some(0.01)),
    ],
    [
        ms20(4096, 0.0, Some(0.01)),
        ms20(4096, 5e-4, None),
        ms20(1024, 0.0, Some(0.01)),
        ms20(4096, 1e-3, None),
    ],
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Single,
    Pair,
    Null,
    Unexplained,
}

impl Kind {
    fn as_str(self) -> &'static str {
        match self {
            Kind::Single => "single",
            Kind::Pair => "pair",
            Kind::Null => "null",
            Kind::Unexplained => "unexplained",
        }
    }
}

/// One scenario (run once per seed).
#[derive(Debug, Clone)]
struct Scenario {
    id: String,
    kind: Kind,
    /// The `effects` JSON object of the truth.
    effects: String,
    /// Hidden catalogue effects.
    hidden: Vec<&'static str>,
    /// For single effects: the scored parameter key and its true value.
    truth: Option<(&'static str, f64)>,
    /// For the ripple: the true k.
    ripple_k: Option<u32>,
    strength: &'static str,
    input: &'static str,
    meas: Meas,
}

fn short(input: &str) -> &str {
    input.split(':').next().unwrap_or(input)
}

fn dt_label(dt: f64) -> &'static str {
    if dt < 5e-3 {
        "1ms"
    } else {
        "20ms"
    }
}

/// The JSON member of effect `id` at strength `strong`, variant `v` (phase and k rotation),
/// with its scored value.
fn effect_member(id: &str, strong: bool, v: usize) -> (String, f64, Option<u32>) {
    let s = |a: f64, b: f64| if strong { a } else { b };
    match id {
        "crank_viscous_damping" => {
            let c = s(1e-3, 3e-4);
            (format!(r#""{id}": {{"c_d": {c:e}}}"#), c, None)
        }
        "slider_coulomb_friction" => {
            let f = s(0.3, 0.1);
            (format!(r#""{id}": {{"f_c": {f:e}}}"#), f, None)
        }
        "slider_viscous_friction" => {
            let c = s(2.0, 0.7);
            (format!(r#""{id}": {{"c_s": {c:e}}}"#), c, None)
        }
        "motor_coulomb_friction" => {
            let t = s(0.01, 0.004);
            (format!(r#""{id}": {{"tau_c": {t:e}}}"#), t, None)
        }
        "external_slider_force" => {
            let f = s(1.0, -0.4);
            (format!(r#""{id}": {{"f_e": {f:e}}}"#), f, None)
        }
        "crank_imbalance" => {
            let m = s(0.002, 0.0008);
            let psi = PSIS[v % PSIS.len()];
            (
                format!(r#""{id}": {{"mu_e": {m:e}, "psi": {psi:e}}}"#),
                m,
                None,
            )
        }
        "torque_ripple" => {
            let a = s(0.01, 0.004);
            let k = RIPPLE_K[v % RIPPLE_K.len()];
            let psi = PSIS[(v + 1) % PSIS.len()];
            (
                format!(r#""{id}": {{"a": {a:e}, "k": {k}, "psi": {psi:e}}}"#),
                a,
                Some(k),
            )
        }
        "torque_constant_error" => {
            let e = s(0.05, -0.03);
            (format!(r#""{id}": {{"eps": {e:e}}}"#), e, None)
        }
        "current_lag" => {
            let t = s(0.005, 0.002);
            (format!(r#""{id}": {{"t_c": {t:e}}}"#), t, None)
        }
        "slider_spring" => {
            let k = s(30.0, 10.0);
            (format!(r#""{id}": {{"k_s": {k:e}, "x0": 0.23}}"#), k, None)
        }
        other => panic!("unknown effect {other}"),
    }
}

fn scenarios() -> Vec<Scenario> {
    let mut out = Vec::new();
    // Each effect alone, at two strengths and both sample periods, each with two inputs;
    // inputs and measurement settings rotate (every effect sees every input).
    for (i, (id, key)) in EFFECTS.iter().enumerate() {
        for s in 0..2 {
            for d in 0..2 {
                for r in 0..2 {
                    let v = 4 * r + 2 * s + d;
                    let (member, value, k) = effect_member(id, s == 0, v);
                    let input = INPUTS[(i + 3 * s + d + 2 * r) % INPUTS.len()];
                    let meas = MEAS[d][(i + s + 2 * d + r) % 4];
                    let strength = if s == 0 { "strong" } else { "moderate" };
                    out.push(Scenario {
                        id: format!(
                            "single/{id}/{strength}/{}/{}",
                            short(input),
                            dt_label(meas.dt)
                        ),
                        kind: Kind::Single,
                        effects: format!("{{{member}}}"),
                        hidden: vec![id],
                        truth: Some((key, value)),
                        ripple_k: k,
                        strength,
                        input,
                        meas,
                    });
                }
            }
        }
    }
    // Two effects at once (the clearly visible strength), both sample periods.
    let pairs: [(&str, &str); 8] = [
        ("crank_viscous_damping", "torque_ripple"),
        ("slider_coulomb_friction", "crank_imbalance"),
        ("slider_spring", "current_lag"),
        ("torque_constant_error", "external_slider_force"),
        ("motor_coulomb_friction", "slider_viscous_friction"),
        ("torque_ripple", "crank_imbalance"),
        ("crank_viscous_damping", "slider_spring"),
        ("current_lag", "crank_imbalance"),
    ];
    for (p, (a, b)) in pairs.iter().enumerate() {
        for d in 0..2 {
            let v = p + d;
            let (ma, _, _) = effect_member(a, true, v);
            let (mb, _, _) = effect_member(b, true, v + 2);
            let input = INPUTS[(p + 2 * d) % INPUTS.len()];
            let meas = MEAS[d][(p + d) % 4];
            let (ia, ib) = (
                EFFECTS.iter().find(|e| e.0 == *a).unwrap().0,
                EFFECTS.iter().find(|e| e.0 == *b).unwrap().0,
            );
            out.push(Scenario {
                id: format!("pair/{a}+{b}/{}/{}", short(input), dt_label(meas.dt)),
                kind: Kind::Pair,
                effects: format!("{{{ma}, {mb}}}"),
                hidden: vec![ia, ib],
                truth: None,
                ripple_k: None,
                strength: "strong",
                input,
                meas,
            });
        }
    }
    // Null traces: every input at both sample periods.
    for (j, input) in INPUTS.iter().enumerate() {
        for d in 0..2 {
            let meas = MEAS[d][(j + d) % 4];
            out.push(Scenario {
                id: format!("null/{}/{}", short(input), dt_label(meas.dt)),
                kind: Kind::Null,
                effects: "{}".into(),
                hidden: Vec::new(),
                truth: None,
                ripple_k: None,
                strength: "-",
                input,
                meas,
            });
        }
    }
    // Unexplained: hidden current pulses (not in the recorded iq), three inputs, both periods.
    for (j, input) in [INPUTS[0], INPUTS[2], INPUTS[5]].iter().enumerate() {
        for d in 0..2 {
            let meas = MEAS[d][(j + 2 * d) % 4];
            out.push(Scenario {
                id: format!("unexplained/pulses/{}/{}", short(input), dt_label(meas.dt)),
                kind: Kind::Unexplained,
                effects: "{}".into(),
                hidden: Vec::new(),
                truth: None,
                ripple_k: None,
                strength: "-",
                input,
                meas,
            });
        }
    }
    out
}

/// The hidden current pulses: (start s, duration s, amplitude A): 60 ms long, +0.25 A and
/// -0.2 A alternately, starting every 0.23 to 0.37 s (irregularly) from t = 0.13 s.
fn pulses(t_end: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    let mut t = 0.13;
    let mut k = 0usize;
    while t < t_end {
        out.push((t, 0.06, [0.25, -0.2][k % 2]));
        t += 0.23 + 0.035 * ((7 * k) % 5) as f64;
        k += 1;
    }
    out
}

/// The measured trace of the pulse scenario: the truth driven by the held profile plus the
/// pulses, with the recorded iq (the held profile without them), then measured.
fn pulse_trace(input: &str, meas: Meas, seed: u64, ideal: bool) -> Trace {
    let opts = SimOptions {
        t_end: meas.t_end,
        dt: meas.dt,
        method: Method::adaptive(1e-10),
        ..SimOptions::default()
    };
    let times = opts.sample_times().expect("options");
    let recorded: Vec<f64> = {
        let held = Input::parse(input, meas.t_end).expect("spec").held(&times);
        times.iter().map(|t| held.iq(*t)).collect()
    };
    let ps = pulses(meas.t_end);
    let driven: Vec<f64> = times
        .iter()
        .zip(&recorded)
        .map(|(t, iq)| {
            iq + ps
                .iter()
                .filter(|(p, w, _)| *t >= *p - 1e-9 && *t < p + w - 1e-9)
                .map(|(_, _, a)| a)
                .sum::<f64>()
        })
        .collect();
    let truth_input = Input::Csv {
        file: "(held profile + hidden pulses)".into(),
        t: times.clone(),
        iq: driven,
    };
    let mut clean = sc_core::simulate(&Params::paper(), &truth_input, &opts)
        .expect("simulation")
        .trace;
    clean.iq = recorded;
    let m = if ideal {
        Measurement {
            drop_alpha: true,
            drop_slider: true,
            seed,
            ..Measurement::default()
        }
    } else {
        Measurement {
            counts_per_rev: meas.counts,
            theta_noise: meas.theta_noise,
            omega_noise: meas.omega_noise.unwrap_or(0.0),
            drop_omega: meas.omega_noise.is_none(),
            drop_alpha: true,
            drop_slider: true,
            seed,
        }
    };
    m.apply(&clean)
}

fn generated<'a>(sc: &'a Scenario, seed: u64, ideal: bool) -> Generated<'a> {
    Generated {
        effects: &sc.effects,
        input: sc.input,
        t_end: sc.meas.t_end,
        dt: sc.meas.dt,
        counts_per_rev: if ideal { None } else { sc.meas.counts },
        theta_noise: if ideal { 0.0 } else { sc.meas.theta_noise },
        omega_noise: if ideal {
            Some(0.0)
        } else {
            sc.meas.omega_noise
        },
        seed,
    }
}

fn trace_of(sc: &Scenario, seed: u64, ideal: bool) -> Trace {
    match sc.kind {
        Kind::Unexplained => pulse_trace(sc.input, sc.meas, seed, ideal),
        _ => generated(sc, seed, ideal).trace(),
    }
}

/// How much the hidden effects change the true omega on the held-out tail (last 30 %):
/// RMS(omega - omega_null) / RMS(omega_null) there.
fn visibility(sc: &Scenario, nulls: &mut HashMap<String, Vec<f64>>) -> f64 {
    let key = format!("{}|{}", sc.input, sc.meas.dt);
    let null = nulls
        .entry(key)
        .or_insert_with(|| {
            let n = Scenario {
                kind: Kind::Null,
                effects: "{}".into(),
                ..sc.clone()
            };
            trace_of(&n, 0, true).omega.expect("omega")
        })
        .clone();
    let w = trace_of(sc, 0, true).omega.expect("omega");
    let start = (0.7 * w.len() as f64) as usize;
    let rms = |x: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = x.collect();
        (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt()
    };
    let d = rms(&mut (start..w.len()).map(|i| w[i] - null[i]));
    let base = rms(&mut (start..w.len()).map(|i| null[i]));
    d / base
}

/// The score of one case.
#[derive(Debug, Clone)]
struct Case {
    sc: Scenario,
    seed: u64,
    visibility: f64,
    error: Option<String>,
    verdict: String,
    /// (effect, confounded_with, ranked_by, delta BIC).
    findings: Vec<(String, Vec<String>, String, f64)>,
    found_first: Vec<String>,
    found_group: Vec<String>,
    missed: Vec<String>,
    true_findings: usize,
    false_findings: Vec<String>,
    /// (estimate, stderr, relative error, within 3 stderr) of the scored parameter.
    param: Option<(f64, Option<f64>, f64, bool)>,
    ripple_k_found: Option<u32>,
    residual_remains: bool,
    /// Held-out equation-error RMS over its replica's, baseline and extended model.
    residual_ratio: (f64, f64),
    /// Every finding with its parameters and standard errors (for the JSON line).
    findings_detail: serde_json::Value,
    omega_rms: (f64, f64),
    elapsed_s: f64,
}

fn score(sc: &Scenario, seed: u64, vis: f64, rep: &Report, elapsed_s: f64) -> Case {
    let findings: Vec<(String, Vec<String>, String, f64)> = rep
        .findings
        .iter()
        .map(|f| {
            (
                f.effect.clone(),
                f.confounded_with.clone(),
                f.ranked_by.clone(),
                f.gain.delta_bic,
            )
        })
        .collect();
    let mut found_first = Vec::new();
    let mut found_group = Vec::new();
    let mut missed = Vec::new();
    for h in &sc.hidden {
        if rep.findings.iter().any(|f| f.effect == *h) {
            found_first.push(h.to_string());
        } else if rep
            .findings
            .iter()
            .any(|f| f.confounded_with.iter().any(|c| c == h))
        {
            found_group.push(h.to_string());
        } else {
            missed.push(h.to_string());
        }
    }
    let mut true_findings = 0;
    let mut false_findings = Vec::new();
    for f in &rep.findings {
        let named = std::iter::once(&f.effect).chain(&f.confounded_with);
        if named.clone().any(|n| sc.hidden.contains(&n.as_str())) {
            true_findings += 1;
        } else {
            false_findings.push(f.effect.clone());
        }
    }
    let mut param = None;
    let mut ripple_k_found = None;
    if let (Kind::Single, Some((key, truth))) = (sc.kind, sc.truth) {
        if let Some(f) = rep.findings.iter().find(|f| f.effect == sc.hidden[0]) {
            if let Some(est) = f.parameters.get(key) {
                let se = f.stderr.get(key).copied().filter(|s| s.is_finite());
                let rel = (est - truth) / truth.abs();
                let within = se.is_some_and(|s| (est - truth).abs() <= 3.0 * s);
                param = Some((*est, se, rel, within));
            }
            if sc.ripple_k.is_some() {
                ripple_k_found = f.parameters.get("k").map(|k| k.round() as u32);
            }
        }
    }
    let ratio =
        |t: &sc_core::diagnose::report::ResidualTests| t.equation_rms / t.replica_equation_rms;
    let findings_detail = serde_json::Value::Array(
        rep.findings
            .iter()
            .map(|f| {
                json!({
                    "effect": f.effect,
                    "confounded_with": f.confounded_with,
                    "ranked_by": f.ranked_by,
                    "delta_bic": f.gain.delta_bic,
                    "parameters": f.parameters,
                    "stderr": f.stderr,
                    "omega_rms_before": f.gain.omega_rms_before,
                    "omega_rms_after": f.gain.omega_rms_after,
                })
            })
            .collect(),
    );
    Case {
        sc: sc.clone(),
        seed,
        visibility: vis,
        error: None,
        verdict: rep.verdict.as_str().into(),
        findings,
        found_first,
        found_group,
        missed,
        true_findings,
        false_findings,
        param,
        ripple_k_found,
        residual_remains: unexplained(&rep.extended.residual_tests),
        residual_ratio: (
            ratio(&rep.baseline.residual_tests),
            ratio(&rep.extended.residual_tests),
        ),
        findings_detail,
        omega_rms: (
            rep.baseline.holdout.omega_rms,
            rep.extended.holdout.omega_rms,
        ),
        elapsed_s,
    }
}

fn failed(sc: &Scenario, seed: u64, vis: f64, error: String, elapsed_s: f64) -> Case {
    Case {
        sc: sc.clone(),
        seed,
        visibility: vis,
        error: Some(error),
        verdict: "error".into(),
        findings: Vec::new(),
        found_first: Vec::new(),
        found_group: Vec::new(),
        missed: sc.hidden.iter().map(|h| h.to_string()).collect(),
        true_findings: 0,
        false_findings: Vec::new(),
        param: None,
        ripple_k_found: None,
        residual_remains: false,
        residual_ratio: (f64::NAN, f64::NAN),
        findings_detail: serde_json::Value::Array(Vec::new()),
        omega_rms: (f64::NAN, f64::NAN),
        elapsed_s,
    }
}

fn case_json(c: &Case) -> serde_json::Value {
    let m = c.sc.meas;
    json!({
        "id": c.sc.id,
        "kind": c.sc.kind.as_str(),
        "seed": c.seed,
        "hidden": c.sc.hidden,
        "effects": serde_json::from_str::<serde_json::Value>(&c.sc.effects).unwrap(),
        "strength": c.sc.strength,
        "input": c.sc.input,
        "dt": m.dt,
        "t_end": m.t_end,
        "counts_per_rev": m.counts,
        "theta_noise": m.theta_noise,
        "omega_noise": m.omega_noise,
        "visibility": c.visibility,
        "error": c.error,
        "verdict": c.verdict,
        "findings": c.findings_detail,
        "found_first": c.found_first,
        "found_in_group": c.found_group,
        "missed": c.missed,
        "true_findings": c.true_findings,
        "false_findings": c.false_findings,
        "param": c.param.map(|(est, se, rel, within)| json!({
            "key": c.sc.truth.map(|t| t.0),
            "truth": c.sc.truth.map(|t| t.1),
            "estimate": est, "stderr": se, "rel_error": rel, "within_3_stderr": within
        })),
        "ripple_k": c.sc.ripple_k,
        "ripple_k_found": c.ripple_k_found,
        "structured_residual_remains": c.residual_remains,
        "residual_ratio_baseline": c.residual_ratio.0,
        "residual_ratio_extended": c.residual_ratio.1,
        "omega_rms_baseline": c.omega_rms.0,
        "omega_rms_extended": c.omega_rms.1,
        "elapsed_s": c.elapsed_s,
    })
}

/// Run one case; with `export`, also write its trace and sc's report there (module docs).
fn run_case(sc: &Scenario, seed: u64, vis: f64, export: Option<&Path>) -> Case {
    let trace = match catch_unwind(AssertUnwindSafe(|| trace_of(sc, seed, false))) {
        Ok(t) => t,
        Err(_) => return failed(sc, seed, vis, "trace generation panicked".into(), 0.0),
    };
    if let Some(dir) = export {
        let path = dir
            .join("traces")
            .join(format!("{}.csv", case_file_id(sc, seed)));
        let file = std::fs::File::create(&path).expect("create the trace CSV");
        trace
            .write_csv(std::io::BufWriter::new(file))
            .expect("write the trace CSV");
    }
    let est = [(sc.id.clone(), trace)];
    let start = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| {
        diagnose(&est, &[], &Params::paper(), &DiagnoseOptions::new(seed))
    }));
    let elapsed = start.elapsed().as_secs_f64();
    if let (Some(dir), Ok(Ok((rep, _)))) = (export, &r) {
        // As `sc diagnose --out` writes it: pretty JSON and a newline.
        let path = dir
            .join("sc")
            .join(format!("{}.json", case_file_id(sc, seed)));
        let json = serde_json::to_string_pretty(rep).expect("report JSON");
        std::fs::write(&path, format!("{json}\n")).expect("write the report");
    }
    match r {
        Ok(Ok((rep, _))) => score(sc, seed, vis, &rep, elapsed),
        Ok(Err(e)) => failed(sc, seed, vis, format!("Err: {e}"), elapsed),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "(non-string panic)".into());
            failed(sc, seed, vis, format!("panic: {msg}"), elapsed)
        }
    }
}

// ---------- aggregates ----------

fn frac(a: usize, b: usize) -> String {
    if b == 0 {
        "-".into()
    } else {
        format!("{a}/{b} ({:.0} %)", 100.0 * a as f64 / b as f64)
    }
}

/// Nearest-rank percentile of `v` (sorted copy), q in [0, 1].
fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let k = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[k - 1]
}

fn recall_row(label: &str, cases: &[&Case], effect: Option<&str>) -> String {
    let mut n = 0;
    let mut first = 0;
    let mut either = 0;
    for c in cases {
        for h in &c.sc.hidden {
            if effect.is_some_and(|e| e != *h) {
                continue;
            }
            n += 1;
            if c.found_first.iter().any(|x| x == h) {
                first += 1;
                either += 1;
            } else if c.found_group.iter().any(|x| x == h) {
                either += 1;
            }
        }
    }
    format!(
        "| {label} | {n} | {} | {} | {} |",
        frac(first, n),
        frac(either, n),
        frac(n - either, n)
    )
}

fn print_tables(cases: &[Case]) {
    let ok: Vec<&Case> = cases.iter().filter(|c| c.error.is_none()).collect();
    let of = |k: Kind| -> Vec<&Case> { ok.iter().copied().filter(|c| c.sc.kind == k).collect() };
    let singles = of(Kind::Single);
    let pairs = of(Kind::Pair);
    let nulls = of(Kind::Null);
    let unexpl = of(Kind::Unexplained);
    let with_effects: Vec<&Case> = singles.iter().chain(&pairs).copied().collect();
    let dt_is = |c: &&Case, d: &str| dt_label(c.sc.meas.dt) == d;

    println!("\n## Sweep summary\n");
    println!(
        "cases: {} ({} single, {} pair, {} null, {} unexplained), errors/panics: {}\n",
        cases.len(),
        singles.len(),
        pairs.len(),
        nulls.len(),
        unexpl.len(),
        cases.iter().filter(|c| c.error.is_some()).count()
    );

    println!("### Effect sizes: change of the true held-out omega (visibility)\n");
    println!("RMS(omega - omega_null) / RMS(omega_null) over the last 30 % of the noise-free truth, per scenario.\n");
    println!("| effect | strength | scenarios | min | median | max |");
    println!("|---|---|---|---|---|---|");
    let vis_row = |label: &str, strength: &str, cs: &[&Case]| {
        let mut seen: Vec<&str> = Vec::new();
        let mut v = Vec::new();
        for c in cs {
            if !seen.contains(&c.sc.id.as_str()) {
                seen.push(&c.sc.id);
                v.push(c.visibility);
            }
        }
        if !v.is_empty() {
            println!(
                "| {label} | {strength} | {} | {:.3} | {:.3} | {:.3} |",
                v.len(),
                percentile(&v, 0.0),
                percentile(&v, 0.5),
                percentile(&v, 1.0)
            );
        }
    };
    for (id, _) in EFFECTS {
        for st in ["strong", "moderate"] {
            let cs: Vec<&Case> = singles
                .iter()
                .copied()
                .filter(|c| c.sc.hidden[0] == id && c.sc.strength == st)
                .collect();
            vis_row(id, st, &cs);
        }
    }
    vis_row("(pairs)", "strong", &pairs);
    vis_row("(hidden pulses)", "-", &unexpl);

    println!("\n### Recall per effect, single-effect cases\n");
    println!("| effect | n | found first | first or in group | missed |");
    println!("|---|---|---|---|---|");
    for (id, _) in EFFECTS {
        println!("{}", recall_row(id, &singles, Some(id)));
    }
    println!("{}", recall_row("**all**", &singles, None));

    println!(
        "\n### Recall per effect and sample period, single-effect cases (first / first or group)\n"
    );
    println!("| effect | 1 ms first | 1 ms first or group | 20 ms first | 20 ms first or group |");
    println!("|---|---|---|---|---|");
    let cell = |cs: &[&Case], id: Option<&str>| -> (String, String) {
        let row = recall_row("", cs, id);
        let parts: Vec<&str> = row.split('|').map(str::trim).collect();
        (parts[3].to_string(), parts[4].to_string())
    };
    for id in EFFECTS.iter().map(|e| Some(e.0)).chain([None]) {
        let a: Vec<&Case> = singles
            .iter()
            .copied()
            .filter(|c| dt_is(c, "1ms"))
            .collect();
        let b: Vec<&Case> = singles
            .iter()
            .copied()
            .filter(|c| dt_is(c, "20ms"))
            .collect();
        let (a1, a2) = cell(&a, id);
        let (b1, b2) = cell(&b, id);
        println!(
            "| {} | {a1} | {a2} | {b1} | {b2} |",
            id.unwrap_or("**all**")
        );
    }

    println!("\n### Recall by strength, single-effect cases\n");
    println!("| strength | n | found first | first or in group | missed |");
    println!("|---|---|---|---|---|");
    for s in ["strong", "moderate"] {
        let cs: Vec<&Case> = singles
            .iter()
            .copied()
            .filter(|c| c.sc.strength == s)
            .collect();
        println!("{}", recall_row(s, &cs, None));
    }

    println!("\n### Recall per sample period, all cases with hidden catalogue effects\n");
    println!("| dt | n (hidden effects) | found first | first or in group | missed |");
    println!("|---|---|---|---|---|");
    for d in ["1ms", "20ms"] {
        let cs: Vec<&Case> = with_effects
            .iter()
            .copied()
            .filter(|c| dt_is(c, d))
            .collect();
        println!("{}", recall_row(d, &cs, None));
    }
    println!("{}", recall_row("**all**", &with_effects, None));

    println!("\n### Two-effect cases\n");
    println!("| pair | dt | input | seeds | both found first | both first or group | per effect first (a / b) | false findings |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut pair_ids: Vec<&str> = pairs.iter().map(|c| c.sc.id.as_str()).collect();
    pair_ids.dedup();
    for pid in pair_ids {
        let cs: Vec<&Case> = pairs.iter().copied().filter(|c| c.sc.id == pid).collect();
        let sc = &cs[0].sc;
        let both_first = cs.iter().filter(|c| c.found_first.len() == 2).count();
        let both_any = cs.iter().filter(|c| c.missed.is_empty()).count();
        let fa = cs
            .iter()
            .filter(|c| c.found_first.iter().any(|x| x == sc.hidden[0]))
            .count();
        let fb = cs
            .iter()
            .filter(|c| c.found_first.iter().any(|x| x == sc.hidden[1]))
            .count();
        let ff: usize = cs.iter().map(|c| c.false_findings.len()).sum();
        println!(
            "| {} + {} | {} | {} | {} | {} | {} | {fa} / {fb} | {ff} |",
            sc.hidden[0],
            sc.hidden[1],
            dt_label(sc.meas.dt),
            short(sc.input),
            cs.len(),
            frac(both_first, cs.len()),
            frac(both_any, cs.len()),
        );
    }

    println!("\n### Precision\n");
    println!("| cases | findings | containing a hidden effect | precision |");
    println!("|---|---|---|---|");
    let prec = |label: &str, cs: &[&Case]| {
        let all: usize = cs.iter().map(|c| c.findings.len()).sum();
        let t: usize = cs.iter().map(|c| c.true_findings).sum();
        println!(
            "| {label} | {all} | {t} | {} |",
            if all == 0 {
                "-".to_string()
            } else {
                format!("{:.1} %", 100.0 * t as f64 / all as f64)
            }
        );
    };
    prec("single", &singles);
    prec("pair", &pairs);
    prec("single + pair", &with_effects);
    prec("all (incl. null, unexplained)", &ok);
    for d in ["1ms", "20ms"] {
        let cs: Vec<&Case> = ok.iter().copied().filter(|c| dt_is(c, d)).collect();
        prec(&format!("all at {d}"), &cs);
    }

    println!("\n### False findings (effect named, no hidden effect in its group)\n");
    let mut ffc: BTreeMap<String, usize> = BTreeMap::new();
    for c in &ok {
        for f in &c.false_findings {
            *ffc.entry(format!("{} in {} cases", f, c.sc.kind.as_str()))
                .or_default() += 1;
        }
    }
    println!("| false finding | count |");
    println!("|---|---|");
    for (k, v) in &ffc {
        println!("| {k} | {v} |");
    }

    println!("\n### Null traces (false-positive rate) and unexplained traces (verdicts)\n");
    println!("| cases | dt | n | no_significant_effect | effects_found | unexplained_residual | FP rate (verdict != no_significant_effect) |");
    println!("|---|---|---|---|---|---|---|");
    let verdicts = |label: &str, d: &str, cs: &[&Case]| {
        let n = cs.len();
        let v = |s: &str| cs.iter().filter(|c| c.verdict == s).count();
        let nse = v("no_significant_effect");
        println!(
            "| {label} | {d} | {n} | {} | {} | {} | {} |",
            v("no_significant_effect"),
            v("effects_found"),
            v("unexplained_residual"),
            frac(n - nse, n)
        );
    };
    for (label, set) in [("null", &nulls), ("unexplained", &unexpl)] {
        for d in ["1ms", "20ms"] {
            let cs: Vec<&Case> = set.iter().copied().filter(|c| dt_is(c, d)).collect();
            verdicts(label, d, &cs);
        }
        verdicts(label, "all", set);
    }
    println!("\nper scenario:\n");
    println!("| scenario | dt | verdicts (per seed) | findings |");
    println!("|---|---|---|---|");
    let mut ids: Vec<&str> = nulls
        .iter()
        .chain(&unexpl)
        .map(|c| c.sc.id.as_str())
        .collect();
    ids.dedup();
    for id in ids {
        let cs: Vec<&&Case> = nulls
            .iter()
            .chain(&unexpl)
            .filter(|c| c.sc.id == id)
            .collect();
        let vs: Vec<&str> = cs.iter().map(|c| c.verdict.as_str()).collect();
        let fs: Vec<String> = cs
            .iter()
            .flat_map(|c| c.findings.iter().map(|f| f.0.clone()))
            .collect();
        println!(
            "| {} | {} | {} | {} |",
            id,
            dt_label(cs[0].sc.meas.dt),
            vs.join(", "),
            if fs.is_empty() {
                "-".into()
            } else {
                fs.join(", ")
            }
        );
    }
    let ue_ok = unexpl
        .iter()
        .filter(|c| c.verdict == "unexplained_residual")
        .count();
    let ue_rem = unexpl
        .iter()
        .filter(|c| c.verdict == "effects_found" && c.residual_remains)
        .count();
    let null_ok = nulls
        .iter()
        .filter(|c| c.verdict == "no_significant_effect")
        .count();
    println!(
        "\nverdict accuracy: null {} ; unexplained {} (plus {} effects_found with a structured \
         residual remaining)",
        frac(null_ok, nulls.len()),
        frac(ue_ok, unexpl.len()),
        ue_rem
    );
    let eff_ok = with_effects
        .iter()
        .filter(|c| c.verdict == "effects_found")
        .count();
    println!(
        "cases with hidden effects and verdict effects_found: {}",
        frac(eff_ok, with_effects.len())
    );

    println!("\n### What was named first in single-effect cases (leader of the first finding)\n");
    println!("| hidden | named first (count) |");
    println!("|---|---|");
    for (id, _) in EFFECTS {
        let mut m: BTreeMap<String, usize> = BTreeMap::new();
        for c in singles.iter().filter(|c| c.sc.hidden[0] == id) {
            let lead = c
                .findings
                .first()
                .map_or("(none)".to_string(), |f| f.0.clone());
            *m.entry(lead).or_default() += 1;
        }
        let s: Vec<String> = m.iter().map(|(k, v)| format!("{k} ({v})")).collect();
        println!("| {id} | {} |", s.join(", "));
    }

    println!("\n### Confounded groups reported with the hidden effect (single-effect cases)\n");
    println!("| hidden | groups (leader + confounded: count) |");
    println!("|---|---|");
    for (id, _) in EFFECTS {
        let mut m: BTreeMap<String, usize> = BTreeMap::new();
        for c in singles.iter().filter(|c| c.sc.hidden[0] == id) {
            for f in &c.findings {
                if !f.1.is_empty() {
                    *m.entry(format!("{} + {}", f.0, f.1.join(" + ")))
                        .or_default() += 1;
                }
            }
        }
        let s: Vec<String> = m.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        println!(
            "| {id} | {} |",
            if s.is_empty() {
                "-".into()
            } else {
                s.join("; ")
            }
        );
    }

    println!("\n### Parameter accuracy (single effects found first)\n");
    println!("| effect | parameter | n | median abs rel error | 90th pct abs rel error | within 3 stderr |");
    println!("|---|---|---|---|---|---|");
    for (id, key) in EFFECTS {
        let ps: Vec<(f64, bool)> = singles
            .iter()
            .filter(|c| c.sc.hidden[0] == id)
            .filter_map(|c| c.param.map(|p| (p.2.abs(), p.3)))
            .collect();
        let errs: Vec<f64> = ps.iter().map(|p| p.0).collect();
        let within = ps.iter().filter(|p| p.1).count();
        println!(
            "| {id} | {key} | {} | {} | {} | {} |",
            ps.len(),
            if errs.is_empty() {
                "-".into()
            } else {
                format!("{:.1} %", 100.0 * percentile(&errs, 0.5))
            },
            if errs.is_empty() {
                "-".into()
            } else {
                format!("{:.1} %", 100.0 * percentile(&errs, 0.9))
            },
            frac(within, ps.len())
        );
    }
    let rk: Vec<&&Case> = singles
        .iter()
        .filter(|c| c.ripple_k_found.is_some())
        .collect();
    let rk_ok = rk
        .iter()
        .filter(|c| c.ripple_k_found == c.sc.ripple_k)
        .count();
    println!(
        "\ntorque_ripple found first with the right k: {}",
        frac(rk_ok, rk.len())
    );

    println!("\n### Timing (wall time of one diagnose call; failed calls excluded)\n");
    println!("| dt | n | median s | max s |");
    println!("|---|---|---|---|");
    for d in ["1ms", "20ms"] {
        let ts: Vec<f64> = ok
            .iter()
            .filter(|c| dt_label(c.sc.meas.dt) == d)
            .map(|c| c.elapsed_s)
            .collect();
        println!(
            "| {d} | {} | {:.2} | {:.2} |",
            ts.len(),
            percentile(&ts, 0.5),
            ts.iter().copied().fold(0.0, f64::max)
        );
    }
}

/// The float of `v[key]` (NaN when null: JSON has no infinity).
fn num(v: &serde_json::Value, key: &str) -> f64 {
    v.get(key).and_then(|x| x.as_f64()).unwrap_or(f64::NAN)
}

fn strings(v: &serde_json::Value, key: &str) -> Vec<String> {
    v.get(key)
        .and_then(|x| x.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

/// A case back from the child's JSON line.
fn case_from_json(sc: &Scenario, seed: u64, v: &serde_json::Value) -> Case {
    let findings = v["findings"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|f| {
                    (
                        f["effect"].as_str().unwrap_or("").to_string(),
                        strings(f, "confounded_with"),
                        f["ranked_by"].as_str().unwrap_or("").to_string(),
                        num(f, "delta_bic"),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let param = v.get("param").filter(|p| !p.is_null()).map(|p| {
        (
            num(p, "estimate"),
            p.get("stderr").and_then(|x| x.as_f64()),
            num(p, "rel_error"),
            p["within_3_stderr"].as_bool().unwrap_or(false),
        )
    });
    Case {
        sc: sc.clone(),
        seed,
        visibility: f64::NAN,
        error: v["error"].as_str().map(String::from),
        verdict: v["verdict"].as_str().unwrap_or("").to_string(),
        findings,
        found_first: strings(v, "found_first"),
        found_group: strings(v, "found_in_group"),
        missed: strings(v, "missed"),
        true_findings: v["true_findings"].as_u64().unwrap_or(0) as usize,
        false_findings: strings(v, "false_findings"),
        param,
        ripple_k_found: v["ripple_k_found"].as_u64().map(|k| k as u32),
        residual_remains: v["structured_residual_remains"].as_bool().unwrap_or(false),
        residual_ratio: (
            num(v, "residual_ratio_baseline"),
            num(v, "residual_ratio_extended"),
        ),
        findings_detail: v["findings"].clone(),
        omega_rms: (num(v, "omega_rms_baseline"), num(v, "omega_rms_extended")),
        elapsed_s: num(v, "elapsed_s"),
    }
}

/// Run one case in a child process (this test binary, `SC_SWEEP_CHILD=index:seed`), so that a
/// diagnose call that never returns is killed after `timeout_s` and counted as a failure
/// instead of stopping the sweep.
fn run_isolated(index: usize, sc: &Scenario, seed: u64, timeout_s: f64) -> Case {
    match run_child("diagnose_sweep", index, seed, timeout_s) {
        ChildOutcome::Result(line, _) => match serde_json::from_str(&line) {
            Ok(v) => case_from_json(sc, seed, &v),
            Err(e) => failed(sc, seed, f64::NAN, format!("bad child output: {e}"), 0.0),
        },
        ChildOutcome::Timeout(t) => failed(
            sc,
            seed,
            f64::NAN,
            format!("timeout: no result after {t:.0} s (killed)"),
            t,
        ),
        ChildOutcome::NoResult(status, el) => failed(
            sc,
            seed,
            f64::NAN,
            format!("child exited ({status}) without a result"),
            el,
        ),
    }
}

// ---------- export (SC_SWEEP_EXPORT) ----------

/// The export directory, if `SC_SWEEP_EXPORT` is set (and not empty).
fn export_dir() -> Option<PathBuf> {
    std::env::var_os("SC_SWEEP_EXPORT")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// The case's file name stem: scenario id and seed, '/' and '+' (and anything else that is not
/// alphanumeric, '-', '.' or '_') replaced by '_'.
fn case_file_id(sc: &Scenario, seed: u64) -> String {
    let safe: String = sc
        .id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '.' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{safe}_s{seed}")
}

/// Canonical correlation at or above which a catalogue effect is an acceptable stand-in for a
/// hidden one.
const ACCEPTABLE_LIKENESS: f64 = 0.99;

/// The acceptable groups of a scenario, one per hidden effect, decided from the physics before
/// the tool runs, by this rule: the group of hidden effect h is {h} plus every other catalogue
/// candidate c whose regressor columns, on the noise-free truth of this case (the true
/// trajectory with exact theta, omega and alpha, `Generated::clean`), have a canonical
/// correlation >= 0.99 with h's columns once the baseline's mass columns (m1, m2, m3) are
/// projected out (`separate::likeness`, the measure the diagnosis itself uses for "alike").
/// The design mirrors `diagnose::run` (the baseline's linear columns of the default free set,
/// every catalogue column, the base indices of the masses), built at the true parameters
/// (`Params::paper()` with the hidden effects). A hidden ripple is represented by its true
/// k; as a stand-in, `torque_ripple` joins a group when a ripple of some order k is alike
/// (a report names the ripple by its identifier; an order-1 ripple is the same torque as a
/// crank imbalance, so it is an honest stand-in for one). The
/// current lag's column is the derivative of the lagged torque in T_c at the true T_c when it
/// is hidden, else at 2 ms (the value the diagnosis uses when it has none). The null and
/// out-of-catalogue scenarios have no hidden effect and no group. Noise-free, so the same for
/// every seed.
fn acceptable_groups(sc: &Scenario) -> Vec<Vec<String>> {
    if sc.hidden.is_empty() {
        return Vec::new();
    }
    let g = generated(sc, 0, true);
    let truth = g.truth();
    let clean = g.clean();
    let base_cols = linear_columns(&DiagnoseOptions::new(0).free.free);
    let columns = all_columns(&base_cols);
    let design = Design::new(&truth, &[Piece::exact(&sc.id, clean)], &columns)
        .expect("the truth is a valid mechanism");
    let base: Vec<usize> = base_cols.iter().filter_map(|c| design.index(*c)).collect();
    let true_k = truth.effects.torque_ripple.map(|e| e.k);
    let t_c = truth.effects.current_lag.map_or(2e-3, |e| e.t_c);
    let cands = all();
    sc.hidden
        .iter()
        .map(|h| {
            let hc = cands
                .iter()
                .find(|c| c.id == *h && (c.k.is_none() || c.k == true_k))
                .expect("a hidden effect is a candidate");
            let mut group = vec![h.to_string()];
            for c in cands.iter().filter(|c| c.id != *h) {
                if !group.iter().any(|g| g == c.id)
                    && likeness(&design, &base, hc, c, t_c) >= ACCEPTABLE_LIKENESS
                {
                    group.push(c.id.to_string());
                }
            }
            group
        })
        .collect()
}

/// One case of the manifest, in the outside scorer's format
/// (bench/peers/score_diagnose.py).
fn manifest_case(sc: &Scenario, seed: u64, groups: &[Vec<String>]) -> serde_json::Value {
    let (category, verdict) = match sc.kind {
        Kind::Single => ("single", "effects_found"),
        Kind::Pair => ("combo", "effects_found"),
        Kind::Null => ("null", "no_significant_effect"),
        Kind::Unexplained => ("ooc", "unexplained_residual"),
    };
    let effects: serde_json::Value = serde_json::from_str(&sc.effects).expect("effects JSON");
    let hidden: Vec<serde_json::Value> = sc
        .hidden
        .iter()
        .map(|h| json!({"effect": h, "parameters": effects[*h]}))
        .collect();
    json!({
        "id": case_file_id(sc, seed),
        "scenario": sc.id,
        "seed": seed,
        "category": category,
        "difficulty": format!("{}/{}/{}", sc.strength, short(sc.input), dt_label(sc.meas.dt)),
        "hidden_effects": hidden,
        "expected": {
            "verdict": verdict,
            "effects": sc.hidden,
            "acceptable_groups": groups,
        },
    })
}

#[test]
#[ignore = "the accuracy sweep (minutes): cargo test --release --test diagnose_sweep -- --ignored --nocapture"]
fn diagnose_sweep() {
    let all = scenarios();
    // Child mode: one case, its result as one JSON line.
    let env = SweepEnv::read();
    let export = export_dir();
    if let Some((i, seed)) = env.child {
        let c = run_case(&all[i], seed, f64::NAN, export.as_deref());
        println!("SWEEP_RESULT {}", case_json(&c));
        return;
    }
    if let Some(dir) = &export {
        for sub in ["traces", "sc"] {
            std::fs::create_dir_all(dir.join(sub)).expect("create the export directory");
        }
        let params = serde_json::to_string_pretty(&Params::paper()).expect("params JSON");
        std::fs::write(dir.join("params.json"), format!("{params}\n")).expect("params.json");
    }
    let mut manifest = Vec::new();
    let (seeds, timeout_s) = (env.seeds, env.timeout_s);
    let chosen: Vec<(usize, &Scenario)> = env.chosen(&all, |s| &s.id);
    eprintln!(
        "diagnose sweep: {} scenarios x {seeds} seeds, {} threads, {timeout_s} s timeout per case",
        chosen.len(),
        rayon::current_num_threads()
    );
    let start = Instant::now();
    let mut nulls = HashMap::new();
    let mut cases = Vec::new();
    for &(i, sc) in &chosen {
        let vis = visibility(sc, &mut nulls);
        // Decided from the noise-free truth before any case of the scenario runs.
        let groups = export.as_ref().map(|_| acceptable_groups(sc));
        for s in 0..seeds {
            let seed = 1 + s + 100 * i as u64;
            let mut c = run_isolated(i, sc, seed, timeout_s);
            c.visibility = vis;
            println!("SWEEP_CASE {}", case_json(&c));
            cases.push(c);
            if let Some(g) = &groups {
                manifest.push(manifest_case(sc, seed, g));
            }
        }
    }
    if let Some(dir) = &export {
        let m = json!({
            "source": "tests/diagnose_sweep.rs (SC_SWEEP_EXPORT)",
            "params": "params.json",
            "cases": manifest,
        });
        let text = serde_json::to_string_pretty(&m).expect("manifest JSON");
        std::fs::write(dir.join("manifest.json"), format!("{text}\n")).expect("manifest.json");
        eprintln!("exported {} cases to {}", manifest.len(), dir.display());
    }
    let total = start.elapsed().as_secs_f64();
    print_tables(&cases);
    println!(
        "\nsweep wall time: {total:.1} s ({} diagnose calls)",
        cases.len()
    );
    let bad: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            c.error
                .as_ref()
                .map(|e| format!("{} seed {}: {e}", c.sc.id, c.seed))
        })
        .collect();
    if !bad.is_empty() {
        println!("\n### Failed calls\n");
        for b in &bad {
            println!("- {b}");
        }
    }
    assert!(bad.is_empty(), "diagnose failed:\n{}", bad.join("\n"));
}

//! The hidden-effect sweep of `sc_core::diagnose::diagnose` (docs/diagnose-accuracy.md).
//!
//! A measurement, not a pass/fail test: it generates traces with known hidden effects, diagnoses
//! each with the defaults, scores what was named against what was hidden, and prints one
//! machine-readable line per case (`SWEEP_CASE {json}`), the aggregate tables in Markdown and a
//! headline (`SWEEP_SUMMARY {json}`). The only assertion is that every diagnose call returns Ok,
//! without panicking, within the timeout.
//!
//! ```text
//! SC_SWEEP_SEEDS=1 cargo test --release --test diagnose_sweep -- --ignored --nocapture
//! ```
//!
//! **No inverse crime.** The truth is not sc-core's reduced model: it is the two-coordinate
//! constrained formulation of tests/support ([`hybrid_dae_trace`]: phi and theta with a
//! Lagrange multiplier, every catalogue effect written as forces on the two coordinates, static
//! friction, the current lag as a fifth state; tests/dae.rs checks it against the reduced model
//! effect by effect), integrated by the adaptive integrator at rtol 1e-10, driven by the profile
//! sampled and held like a digital drive, then quantised, noised and with omega measured or not
//! (the MEAS table: mild and harsh theta noise, 1024 or 4096 counts per revolution, omega with
//! noise or missing).
//!
//! **Base parameters.** Each scenario's mechanism (m1, m2, m3, r, l) is the paper's scaled by
//! factors drawn uniformly in [0.8, 1.2], deterministic from the scenario's index
//! ([`base_factors`]). diagnose is given what a user would pass as `--params`
//! ([`known_params`]): the true motor, load, g and geometry (r, l), with the nominal (paper)
//! masses. The slider spring's free length follows l (x0 = l + 13 mm).
//!
//! **Cases** (one seed each with `SC_SWEEP_SEEDS=1`, 156 in all): every catalogue effect alone
//! at two strengths, both sample periods (1 ms over 2 s, 20 ms over 4 s), two inputs each,
//! rotating over the six INPUTS (80); twelve pairs at both periods (24); null traces, every
//! input at both periods with two measurement settings (24); and seven kinds of disturbance
//! outside the catalogue, each under two inputs at both periods (28), expected verdict
//! `unexplained_residual` ([`disturbance`], sizes there): hidden current pulses (not in the
//! recorded iq), a slider load periodic in the slider position (wavelength 30 mm, 1 N), torque
//! bursts (8 Hz, 0.05 N m, raised-cosine windows of 0.25 s), a dead zone of 0.08 A in the
//! delivered current (only under inputs that change sign), current ripple at 7.3 Hz in time
//! (0.05 A), a friction bump at one crank angle (0.04 N m, width 0.15 rad), and raised-cosine
//! force pulses on the slider (50 ms, +3 N and -2.5 N).
//!
//! **Strengths.** Two fixed levels per effect (`effect_member`), kept from the earlier sweep:
//! *strong*, a level at which the effect changes the noise-free held-out omega by at least
//! about 1 % on every scenario (the visibility table, printed each run, is the check), and
//! *moderate*, 0.3 to 0.4 times strong (with the sign flipped for F_E and eps, so both signs
//! are tested). The rule is this visibility floor, not an equation-error signal-to-noise ratio:
//! a moderate ripple (visibility ~0.5 %) is meant to be near the edge.
//!
//! **Scores.** Recall (first hand, or inside a reported confounded group), precision, the
//! verdicts of null and out-of-catalogue traces, and for single effects named first hand the
//! scored parameter (c_d, f_c, c_s, tau_c, f_e, mu_e, a, eps, t_c, k_s; |a| and |mu_e|
//! compared) with its relative error and whether it lies within 2 and within 3 of the report's
//! standard errors (`findings[i].stderr[key]`).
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
//! (bench/peers/README.md, "sc diagnose side by side"): the parent writes
//! `DIR/params/<case>.json` per case (the known parameters diagnose is given, what a user
//! passes as `--params`; the base parameters vary per case, so there is no common params.json)
//! and at the end `DIR/manifest.json` (each case's category, difficulty, hidden effects with
//! their parameters, expected verdict and acceptable groups, [`acceptable_groups`]; its
//! `params` path, the true mechanism, and the out-of-catalogue kind); each child writes
//! `DIR/traces/<case>.csv` (the measured trace exactly as diagnosed, sc's trace CSV) and
//! `DIR/sc/<case>.json` (sc's full report, as the CLI writes it). `<case>` is the scenario id
//! and the seed, filesystem-safe ([`case_file_id`]). Unset, nothing changes.

use std::collections::BTreeMap;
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
use sc_core::measure::Measurement;
use sc_core::{Input, Params, SimOptions, Trace};
use sc_workspace_tests::{hybrid_dae_trace, run_child, ChildOutcome, Disturbance, SweepEnv};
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
    /// The base parameters' factors (m1, m2, m3, r, l), each in [0.8, 1.2] ([`base_factors`]).
    base: [f64; 5],
    /// The out-of-catalogue kind (unexplained scenarios), else "-".
    ooc: &'static str,
}

impl Scenario {
    /// A scenario that hides no catalogue effect (a null trace, or a disturbance outside the
    /// catalogue of kind `ooc`).
    fn without_effects(
        id: String,
        kind: Kind,
        input: &'static str,
        meas: Meas,
        base: [f64; 5],
        ooc: &'static str,
    ) -> Scenario {
        Scenario {
            id,
            kind,
            effects: "{}".into(),
            hidden: Vec::new(),
            truth: None,
            ripple_k: None,
            strength: "-",
            input,
            meas,
            base,
            ooc,
        }
    }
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
fn effect_member(id: &str, strong: bool, v: usize, base: [f64; 5]) -> (String, f64, Option<u32>) {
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
            let x0 = spring_x0(base);
            (
                format!(r#""{id}": {{"k_s": {k:e}, "x0": {x0:e}}}"#),
                k,
                None,
            )
        }
        other => panic!("unknown effect {other}"),
    }
}

/// The base parameters' factors (m1, m2, m3, r, l) of scenario `index`: each uniform in
/// [0.8, 1.2], deterministic (SplitMix64 of the index and the parameter's position).
fn base_factors(index: usize) -> [f64; 5] {
    let mut out = [1.0; 5];
    for (j, f) in out.iter_mut().enumerate() {
        let mut z = (index as u64 * 5 + j as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        *f = 0.8 + 0.4 * (z >> 11) as f64 / (1u64 << 53) as f64;
    }
    out
}

/// The paper's parameters with the mechanism scaled by `base` (no effects).
fn base_params(base: [f64; 5]) -> Params {
    let mut p = Params::paper();
    let m = &mut p.mechanism;
    m.m1 *= base[0];
    m.m2 *= base[1];
    m.m3 *= base[2];
    m.r *= base[3];
    m.l *= base[4];
    p
}

/// The slider spring's free length: 13 mm beyond the rod length (the paper's l = 0.217 m gives
/// x0 = 0.23 m), so the spring acts alike whatever l is.
fn spring_x0(base: [f64; 5]) -> f64 {
    let l = Params::paper().mechanism.l * base[4];
    ((l + 0.013) * 1e6).round() / 1e6
}

/// The out-of-catalogue kinds, each with the two inputs it is run under (chosen so that no
/// catalogue shape can stand in for it under that input: the dead zone only under inputs that
/// change sign, where it is not a gain change or a constant torque).
const OOC: [(&str, [&str; 2]); 7] = [
    ("current_pulses", [INPUTS[0], INPUTS[5]]),
    ("periodic_slider_load", [INPUTS[0], INPUTS[1]]),
    ("torque_bursts", [INPUTS[0], INPUTS[2]]),
    ("current_dead_zone", [INPUTS[4], INPUTS[5]]),
    ("current_ripple", [INPUTS[0], INPUTS[1]]),
    ("friction_bump", [INPUTS[0], INPUTS[2]]),
    ("slider_pulses", [INPUTS[2], INPUTS[5]]),
];

/// The out-of-catalogue disturbance of kind `kind` over `t_end` s (sizes in the module docs).
fn disturbance(kind: &str, t_end: f64) -> Disturbance {
    // Irregular starts: every 0.23 to 0.37 s from t = 0.13 s.
    let starts = || {
        let mut out = Vec::new();
        let mut t = 0.13;
        let mut k = 0usize;
        while t < t_end {
            out.push((k, t));
            t += 0.23 + 0.035 * ((7 * k) % 5) as f64;
            k += 1;
        }
        out
    };
    match kind {
        "current_pulses" => Disturbance::CurrentPulses(
            starts()
                .into_iter()
                .map(|(k, t)| (t, 0.06, [0.25, -0.2][k % 2]))
                .collect(),
        ),
        "periodic_slider_load" => Disturbance::PeriodicSliderLoad {
            amp: 1.0,
            wavelength: 0.03,
            psi: 0.3,
        },
        "torque_bursts" => Disturbance::TorqueBursts {
            windows: starts()
                .into_iter()
                .step_by(2)
                .map(|(_, t)| (t, 0.25))
                .collect(),
            amp: 0.05,
            freq: 8.0,
        },
        "current_dead_zone" => Disturbance::CurrentDeadZone { width: 0.08 },
        "current_ripple" => Disturbance::CurrentRipple {
            amp: 0.05,
            freq: 7.3,
            psi: 0.5,
        },
        "friction_bump" => Disturbance::FrictionBump {
            peak: 0.04,
            theta0: 1.0,
            width: 0.15,
        },
        "slider_pulses" => Disturbance::SliderPulses(
            starts()
                .into_iter()
                .map(|(k, t)| (t, 0.05, [3.0, -2.5][k % 2]))
                .collect(),
        ),
        other => panic!("unknown out-of-catalogue kind {other}"),
    }
}

fn scenarios() -> Vec<Scenario> {
    let mut out: Vec<Scenario> = Vec::new();
    // Each effect alone, at two strengths and both sample periods, each with two inputs;
    // inputs and measurement settings rotate (every effect sees every input).
    for (i, (id, key)) in EFFECTS.iter().enumerate() {
        for s in 0..2 {
            for d in 0..2 {
                for r in 0..2 {
                    let base = base_factors(out.len());
                    let v = 4 * r + 2 * s + d;
                    let (member, value, k) = effect_member(id, s == 0, v, base);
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
                        base,
                        ooc: "-",
                    });
                }
            }
        }
    }
    // Two effects at once (the clearly visible strength), both sample periods.
    let pairs: [(&str, &str); 12] = [
        ("crank_viscous_damping", "torque_ripple"),
        ("slider_coulomb_friction", "crank_imbalance"),
        ("slider_spring", "current_lag"),
        ("torque_constant_error", "external_slider_force"),
        ("motor_coulomb_friction", "slider_viscous_friction"),
        ("torque_ripple", "crank_imbalance"),
        ("crank_viscous_damping", "slider_spring"),
        ("current_lag", "crank_imbalance"),
        ("slider_viscous_friction", "torque_constant_error"),
        ("external_slider_force", "motor_coulomb_friction"),
        ("slider_coulomb_friction", "current_lag"),
        ("crank_imbalance", "slider_spring"),
    ];
    for (p, (a, b)) in pairs.iter().enumerate() {
        for d in 0..2 {
            let base = base_factors(out.len());
            let v = p + d;
            let (ma, _, _) = effect_member(a, true, v, base);
            let (mb, _, _) = effect_member(b, true, v + 2, base);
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
                base,
                ooc: "-",
            });
        }
    }
    // Null traces: every input at both sample periods, two measurement settings each.
    for (j, input) in INPUTS.iter().enumerate() {
        for d in 0..2 {
            for m in 0..2 {
                let meas = MEAS[d][(j + d + 2 * m) % 4];
                out.push(Scenario::without_effects(
                    format!("null/{}/{}/m{}", short(input), dt_label(meas.dt), m),
                    Kind::Null,
                    input,
                    meas,
                    base_factors(out.len()),
                    "-",
                ));
            }
        }
    }
    // Out of the catalogue: seven kinds of disturbance, two inputs each, both periods.
    for (j, (kind, inputs)) in OOC.iter().enumerate() {
        for (q, input) in inputs.iter().enumerate() {
            for d in 0..2 {
                let meas = MEAS[d][(j + q + 2 * d) % 4];
                out.push(Scenario::without_effects(
                    format!("unexplained/{kind}/{}/{}", short(input), dt_label(meas.dt)),
                    Kind::Unexplained,
                    input,
                    meas,
                    base_factors(out.len()),
                    kind,
                ));
            }
        }
    }
    out
}

/// The truth of a scenario: the varied base parameters with the hidden effects.
fn truth_params(sc: &Scenario) -> Params {
    let mut p = base_params(sc.base);
    p.effects = serde_json::from_str(&sc.effects).expect("effects JSON");
    p
}

/// The known parameters handed to diagnose (what a user passes as `--params`): the true motor,
/// load, g and geometry (r, l), with the nominal (paper) masses, and no effects.
fn known_params(sc: &Scenario) -> Params {
    let truth = base_params(sc.base);
    let mut p = Params::paper();
    p.mechanism.r = truth.mechanism.r;
    p.mechanism.l = truth.mechanism.l;
    p
}

/// The noise-free truth of a scenario: the two-coordinate DAE ([`hybrid_dae_trace`], not the
/// reduced model that diagnoses it) at rtol 1e-10, driven by the profile sampled and held like
/// a digital drive, with its out-of-catalogue disturbance if any (`with_disturbance`); every
/// channel exact, iq the recorded (held) command.
fn clean_trace(sc: &Scenario, with_disturbance: bool) -> Trace {
    let opts = SimOptions {
        t_end: sc.meas.t_end,
        dt: sc.meas.dt,
        ..SimOptions::default()
    };
    let times = opts.sample_times().expect("options");
    let input = Input::parse(sc.input, sc.meas.t_end)
        .expect("input spec")
        .held(&times);
    let dist = (with_disturbance && sc.kind == Kind::Unexplained)
        .then(|| disturbance(sc.ooc, sc.meas.t_end));
    hybrid_dae_trace(&truth_params(sc), &input, dist, &times, 1e-10)
}

/// The trace as diagnosed: the truth measured (quantised, noised, omega dropped or not, no
/// alpha and no slider channels); `ideal`: exact theta and omega.
fn trace_of(sc: &Scenario, seed: u64, ideal: bool) -> Trace {
    let clean = clean_trace(sc, true);
    let m = if ideal {
        Measurement {
            drop_alpha: true,
            drop_slider: true,
            seed,
            ..Measurement::default()
        }
    } else {
        Measurement {
            counts_per_rev: sc.meas.counts,
            theta_noise: sc.meas.theta_noise,
            omega_noise: sc.meas.omega_noise.unwrap_or(0.0),
            drop_omega: sc.meas.omega_noise.is_none(),
            drop_alpha: true,
            drop_slider: true,
            seed,
        }
    };
    m.apply(&clean)
}

/// How much the hidden effects (or the disturbance) change the true omega on the held-out tail
/// (last 30 %): RMS(omega - omega_null) / RMS(omega_null) there, the null being the same
/// scenario without them.
fn visibility(sc: &Scenario) -> f64 {
    let n = Scenario {
        effects: "{}".into(),
        ..sc.clone()
    };
    let null = clean_trace(&n, false).omega.expect("omega");
    let w = clean_trace(sc, true).omega.expect("omega");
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
    /// The scored parameter: (estimate, stderr, relative error, within 2 stderr, within 3
    /// stderr); |a| and |mu_e| compared for the ripple and the imbalance.
    param: Option<(f64, Option<f64>, f64, bool, bool)>,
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
                // A ripple or an imbalance may be reported with the opposite amplitude and
                // the phase shifted by pi: the same term.
                let est = if matches!(key, "a" | "mu_e") {
                    est.abs()
                } else {
                    *est
                };
                let truth = if matches!(key, "a" | "mu_e") {
                    truth.abs()
                } else {
                    truth
                };
                let rel = (est - truth) / truth.abs();
                let within = |n: f64| se.is_some_and(|s| (est - truth).abs() <= n * s);
                param = Some((est, se, rel, within(2.0), within(3.0)));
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
        "out_of_catalogue": c.sc.ooc,
        "base_factors": c.sc.base,
        "error": c.error,
        "verdict": c.verdict,
        "findings": c.findings_detail,
        "found_first": c.found_first,
        "found_in_group": c.found_group,
        "missed": c.missed,
        "true_findings": c.true_findings,
        "false_findings": c.false_findings,
        "param": c.param.map(|(est, se, rel, within2, within3)| json!({
            "key": c.sc.truth.map(|t| t.0),
            "truth": c.sc.truth.map(|t| t.1),
            "estimate": est, "stderr": se, "rel_error": rel, "within_2_stderr": within2,
            "within_3_stderr": within3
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
        diagnose(&est, &[], &known_params(sc), &DiagnoseOptions::new(seed))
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
    for (kind, _) in OOC {
        let cs: Vec<&Case> = unexpl
            .iter()
            .copied()
            .filter(|c| c.sc.ooc == kind)
            .collect();
        vis_row(&format!("(out of catalogue: {kind})"), "-", &cs);
    }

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

    println!("\n### Out-of-catalogue kinds (expected verdict unexplained_residual)\n");
    println!(
        "| kind | n | unexplained_residual | effects_found | no_significant_effect | findings |"
    );
    println!("|---|---|---|---|---|---|");
    for (kind, _) in OOC {
        let cs: Vec<&Case> = unexpl
            .iter()
            .copied()
            .filter(|c| c.sc.ooc == kind)
            .collect();
        let v = |s: &str| cs.iter().filter(|c| c.verdict == s).count();
        let mut fs: BTreeMap<String, usize> = BTreeMap::new();
        for c in &cs {
            for f in &c.findings {
                *fs.entry(f.0.clone()).or_default() += 1;
            }
        }
        let fs: Vec<String> = fs.iter().map(|(k, n)| format!("{k} ({n})")).collect();
        println!(
            "| {kind} | {} | {} | {} | {} | {} |",
            cs.len(),
            v("unexplained_residual"),
            v("effects_found"),
            v("no_significant_effect"),
            if fs.is_empty() {
                "-".into()
            } else {
                fs.join(", ")
            }
        );
    }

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

    println!("\n### Parameter accuracy and standard-error coverage (single effects found first)\n");
    println!("The scored parameter of the hidden effect when it is named first hand (|a| and |mu_e| compared); coverage: |estimate - truth| within 2 and within 3 of the report's stderr.\n");
    println!("| effect | parameter | n | median abs rel error | 90th pct abs rel error | within 2 stderr | within 3 stderr |");
    println!("|---|---|---|---|---|---|---|");
    let param_row = |label: &str, key: &str, cs: &mut dyn Iterator<Item = &&Case>| {
        let ps: Vec<(f64, bool, bool)> = cs
            .filter_map(|c| c.param.map(|p| (p.2.abs(), p.3, p.4)))
            .collect();
        let errs: Vec<f64> = ps.iter().map(|p| p.0).collect();
        let w2 = ps.iter().filter(|p| p.1).count();
        let w3 = ps.iter().filter(|p| p.2).count();
        let pct = |q: f64| {
            if errs.is_empty() {
                "-".to_string()
            } else {
                format!("{:.1} %", 100.0 * percentile(&errs, q))
            }
        };
        println!(
            "| {label} | {key} | {} | {} | {} | {} | {} |",
            ps.len(),
            pct(0.5),
            pct(0.9),
            frac(w2, ps.len()),
            frac(w3, ps.len())
        );
    };
    for (id, key) in EFFECTS {
        param_row(
            id,
            key,
            &mut singles.iter().filter(|c| c.sc.hidden[0] == id),
        );
    }
    param_row("**all**", "-", &mut singles.iter());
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
    headline(cases, &ok);
}

/// The headline figures: a Markdown list and one machine-readable `SWEEP_SUMMARY {json}` line.
fn headline(cases: &[Case], ok: &[&Case]) {
    let ratio = |a: usize, b: usize| {
        if b == 0 {
            f64::NAN
        } else {
            a as f64 / b as f64
        }
    };
    let with_effects: Vec<&Case> = ok
        .iter()
        .copied()
        .filter(|c| matches!(c.sc.kind, Kind::Single | Kind::Pair))
        .collect();
    let all_findings: usize = ok.iter().map(|c| c.findings.len()).sum();
    let true_findings: usize = ok.iter().map(|c| c.true_findings).sum();
    let recall = |d: Option<&str>| {
        let cs: Vec<&&Case> = with_effects
            .iter()
            .filter(|c| d.is_none_or(|d| dt_label(c.sc.meas.dt) == d))
            .collect();
        let n: usize = cs.iter().map(|c| c.sc.hidden.len()).sum();
        let m: usize = cs
            .iter()
            .map(|c| c.found_first.len() + c.found_group.len())
            .sum();
        (m, n)
    };
    let of = |k: Kind| -> Vec<&Case> { ok.iter().copied().filter(|c| c.sc.kind == k).collect() };
    let nulls = of(Kind::Null);
    let null_fp = nulls
        .iter()
        .filter(|c| c.verdict != "no_significant_effect")
        .count();
    let unexpl = of(Kind::Unexplained);
    let ue_ok = unexpl
        .iter()
        .filter(|c| c.verdict == "unexplained_residual")
        .count();
    let verdict_ok = cases
        .iter()
        .filter(|c| {
            c.verdict
                == match c.sc.kind {
                    Kind::Single | Kind::Pair => "effects_found",
                    Kind::Null => "no_significant_effect",
                    Kind::Unexplained => "unexplained_residual",
                }
        })
        .count();
    let params: Vec<(f64, bool, bool)> = ok
        .iter()
        .filter_map(|c| c.param.map(|p| (p.2.abs(), p.3, p.4)))
        .collect();
    let errs: Vec<f64> = params.iter().map(|p| p.0).collect();
    let w2 = params.iter().filter(|p| p.1).count();
    let w3 = params.iter().filter(|p| p.2).count();
    let times: Vec<f64> = ok.iter().map(|c| c.elapsed_s).collect();
    let (r1, n1) = recall(Some("1ms"));
    let (r20, n20) = recall(Some("20ms"));
    let (ra, na) = recall(None);
    println!("\n### Headline\n");
    println!(
        "- precision (findings naming a hidden effect or its group): {true_findings}/{all_findings} ({:.1} %)",
        100.0 * ratio(true_findings, all_findings)
    );
    println!(
        "- recall (first or in group): {} ; 1 ms {} ; 20 ms {}",
        frac(ra, na),
        frac(r1, n1),
        frac(r20, n20)
    );
    println!("- null false positives: {}", frac(null_fp, nulls.len()));
    println!(
        "- out of catalogue -> unexplained_residual: {}",
        frac(ue_ok, unexpl.len())
    );
    println!("- verdict accuracy: {}", frac(verdict_ok, cases.len()));
    println!(
        "- scored parameter (single, named first): n {}, median abs rel error {:.1} %, within 2 stderr {}, within 3 stderr {}",
        params.len(),
        100.0 * percentile(&errs, 0.5),
        frac(w2, params.len()),
        frac(w3, params.len())
    );
    println!(
        "- time per diagnose call: median {:.2} s, max {:.2} s",
        percentile(&times, 0.5),
        times.iter().copied().fold(0.0, f64::max)
    );
    println!(
        "SWEEP_SUMMARY {}",
        json!({
            "cases": cases.len(),
            "errors": cases.len() - ok.len(),
            "precision": ratio(true_findings, all_findings),
            "recall": ratio(ra, na),
            "recall_1ms": ratio(r1, n1),
            "recall_20ms": ratio(r20, n20),
            "null_false_positive_rate": ratio(null_fp, nulls.len()),
            "ooc_unexplained_rate": ratio(ue_ok, unexpl.len()),
            "verdict_accuracy": ratio(verdict_ok, cases.len()),
            "param_n": params.len(),
            "param_median_abs_rel_error": percentile(&errs, 0.5),
            "stderr_coverage_2": ratio(w2, params.len()),
            "stderr_coverage_3": ratio(w3, params.len()),
            "time_median_s": percentile(&times, 0.5),
            "time_max_s": times.iter().copied().fold(0.0, f64::max),
        })
    );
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
            p["within_2_stderr"].as_bool().unwrap_or(false),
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
/// trajectory of the DAE with exact theta, omega and alpha, [`clean_trace`]), have a canonical
/// correlation >= 0.99 with h's columns once the baseline's mass columns (m1, m2, m3) are
/// projected out (`separate::likeness`, the measure the diagnosis itself uses for "alike").
/// The design mirrors `diagnose::run` (the baseline's linear columns of the default free set,
/// every catalogue column, the base indices of the masses), built at the true parameters
/// (the case's varied base parameters with the hidden effects, [`truth_params`]). A hidden ripple is represented by its true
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
    let truth = truth_params(sc);
    let clean = clean_trace(sc, true);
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
        "params": format!("params/{}.json", case_file_id(sc, seed)),
        "out_of_catalogue": (sc.kind == Kind::Unexplained).then_some(sc.ooc),
        "true_mechanism": truth_params(sc).mechanism,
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
        for sub in ["traces", "sc", "params"] {
            std::fs::create_dir_all(dir.join(sub)).expect("create the export directory");
        }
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
    let mut cases = Vec::new();
    for &(i, sc) in &chosen {
        let vis = visibility(sc);
        // Decided from the noise-free truth before any case of the scenario runs.
        let groups = export.as_ref().map(|_| acceptable_groups(sc));
        for s in 0..seeds {
            let seed = 1 + s + 100 * i as u64;
            let mut c = run_isolated(i, sc, seed, timeout_s);
            c.visibility = vis;
            println!("SWEEP_CASE {}", case_json(&c));
            cases.push(c);
            if let (Some(g), Some(dir)) = (&groups, &export) {
                // The known parameters of this case, as a user passes them (`--params`).
                let params = serde_json::to_string_pretty(&known_params(sc)).expect("params JSON");
                let path = dir
                    .join("params")
                    .join(format!("{}.json", case_file_id(sc, seed)));
                std::fs::write(&path, format!("{params}\n")).expect("the case's params");
                manifest.push(manifest_case(sc, seed, g));
            }
        }
    }
    if let Some(dir) = &export {
        let m = json!({
            "source": "tests/diagnose_sweep.rs (SC_SWEEP_EXPORT)",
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

/// The scenario list (no diagnosis, CI-sized): at least 150 cases with one seed; every effect
/// alone under every input at both sample periods; at least six out-of-catalogue kinds; the
/// base parameters varied within +-20 % and the known parameters the true geometry with the
/// nominal masses; ids unique.
#[test]
fn scenario_list_covers_the_conditions() {
    let all = scenarios();
    assert!(all.len() >= 150, "{} scenarios", all.len());
    let mut ids: Vec<&str> = all.iter().map(|s| s.id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), all.len(), "scenario ids are unique");
    for (id, _) in EFFECTS {
        for input in INPUTS {
            assert!(
                all.iter()
                    .any(|s| s.kind == Kind::Single && s.hidden == [id] && s.input == input),
                "{id} under {input}"
            );
        }
        for dt in [1e-3, 20e-3] {
            assert!(all
                .iter()
                .any(|s| s.kind == Kind::Single && s.hidden == [id] && s.meas.dt == dt));
        }
    }
    let mut kinds: Vec<&str> = all
        .iter()
        .filter(|s| s.kind == Kind::Unexplained)
        .map(|s| s.ooc)
        .collect();
    kinds.dedup();
    assert!(kinds.len() >= 6, "{kinds:?}");
    let paper = Params::paper();
    let mut spread = [(f64::MAX, f64::MIN); 5];
    for s in &all {
        for (j, f) in s.base.iter().enumerate() {
            assert!((0.8..=1.2).contains(f), "{}: factor {f}", s.id);
            spread[j] = (spread[j].0.min(*f), spread[j].1.max(*f));
        }
        let known = known_params(s);
        let truth = truth_params(s);
        truth.validate().expect("a valid truth");
        assert_eq!(known.mechanism.r, truth.mechanism.r);
        assert_eq!(known.mechanism.l, truth.mechanism.l);
        assert_eq!(known.mechanism.m1, paper.mechanism.m1);
        assert!(known.effects.is_empty());
    }
    for (lo, hi) in spread {
        assert!(
            lo < 0.85 && hi > 1.15,
            "factors spread over the range: {lo} {hi}"
        );
    }
}

/// One out-of-catalogue trace of each kind: the DAE integrates it, and the disturbance changes
/// the noise-free crank motion.
#[test]
fn every_disturbance_is_visible() {
    let all = scenarios();
    for (kind, _) in OOC {
        let sc = all
            .iter()
            .find(|s| s.ooc == kind && s.meas.dt > 5e-3)
            .expect("a 20 ms case");
        let v = visibility(sc);
        println!("{kind}: visibility {v:.3}");
        assert!(v > 1e-3, "{kind}: visibility {v}");
    }
}

//! The hidden-effect sweep of the axis diagnosis `sc_core::axis::diagnose::diagnose_axis`
//! (docs/axis-diagnose-accuracy.md).
//!
//! A measurement, not a pass/fail test: it generates axis records with known hidden effects
//! (the recipe of `tests/axis_diagnose.rs`: a 20 kg axis driven by a 150 N multisine force, 20 s
//! at 1 kHz, the force sampled and held, q quantised, Gaussian noise on the recorded force),
//! diagnoses each with the default options, scores what was named against what was hidden, and
//! prints one machine-readable line per call (`SWEEP_CASE {json}`) and the aggregate tables in
//! Markdown. The only assertion is that every call returns Ok, without panicking, within the
//! timeout.
//!
//! ```text
//! SC_SWEEP_SEEDS=3 cargo test --release --test axis_diagnose_sweep -- --ignored --nocapture
//! ```
//!
//! Environment: `SC_SWEEP_SEEDS` (seeds per scenario, default 3; the null and friction-base
//! scenarios run five times as many), `SC_SWEEP_ONLY` (run only the scenarios whose id
//! contains this substring), `SC_SWEEP_TIMEOUT` (seconds per call, default 30),
//! `SC_SWEEP_HELD_FORCE` (set: every call reads the force as held over each sample,
//! `--held-force`).
//!
//! Each call runs in a child process (this binary with `SC_SWEEP_CHILD=index:seed`), so that a
//! call that never returns is killed at the timeout and reported instead of stopping the sweep.
//! The wall time of each call is measured in the child around `diagnose_axis` alone.
//!
//! Strengths are set by the RMS of the effect's force along the noise-free trajectory of the
//! record without it (the "base"), in units of the reference force noise sigma_ref = 0.5 N:
//! weak = 0.2 sigma_ref (0.1 N RMS, near the detection limit at 1 um / 0.5 N), clear = 2
//! sigma_ref (1 N RMS). They are the same forces at every measurement setting, so the other
//! settings show what the quantisation and the larger noise cost.
//!
//! Measurement settings: encoder resolution 1 um or 10 um x force noise 0.5 N or 2 N, the force
//! held 1 ms like the recipe; plus a control setting (1 um, 0.5 N, the force held only 0.1 ms)
//! that shows what the half-sample lag of the 1 ms hold costs.

use sc_workspace_tests::{run_child, ChildOutcome, SweepEnv};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::{
    simulate_axis, AsymmetricFriction, AxisModel, AxisParams, CoulombFriction, OffsetForce,
    PositionRipple, ViscousFriction,
};
use sc_core::{Input, SimOptions};

const T_END: f64 = 20.0;
const DRIVE: &str = "multisine:amp=150,freqs=0.2;0.45;0.9;1.7;3.1";
/// The reference force noise, N: strengths are multiples of it.
const SIGMA_REF: f64 = 0.5;
/// Effect force RMS, N: weak and clear.
const WEAK: f64 = 0.2 * SIGMA_REF;
const CLEAR: f64 = 2.0 * SIGMA_REF;
/// The friction base (the values of tests/axis_diagnose.rs).
const BASE_FV: f64 = 60.0;
const BASE_FC: f64 = 12.0;
const MASS: f64 = 20.0;
/// Ripple phases, rotated over the seeds.
const PSIS: [f64; 5] = [0.4, 1.9, -1.2, 2.8, -2.5];
/// Ripple periods, m.
const PERIODS: [f64; 2] = [0.02, 0.1];

/// How a record is measured.
#[derive(Debug, Clone, Copy)]
struct Meas {
    /// Encoder resolution, m.
    res: f64,
    /// Force noise sigma, N.
    sigma: f64,
    /// The drive force is held this long, s: 1 ms (the 1 kHz sample period, as a digital drive
    /// and tests/axis_diagnose.rs do; the applied force then lags the recorded one by half a
    /// sample on average), or 0.1 ms for the control setting that nearly removes the lag.
    hold: f64,
}

const fn ms(res: f64, sigma: f64, hold: f64) -> Meas {
    Meas { res, sigma, hold }
}

/// The four measurement settings, then the control (1 um, 0.5 N, force held 0.1 ms).
const MEAS: [Meas; 5] = [
    ms(1e-6, 0.5, 1e-3),
    ms(10e-6, 0.5, 1e-3),
    ms(1e-6, 2.0, 1e-3),
    ms(10e-6, 2.0, 1e-3),
    ms(1e-6, 0.5, 1e-4),
];

fn meas_label(m: Meas) -> String {
    let hold = if m.hold < 0.5e-3 { "/hold0.1ms" } else { "" };
    format!("{:.0}um/{}N{hold}", m.res * 1e6, m.sigma)
}

/// The record without the tested effect.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Base {
    /// u = m q_dd.
    Inertia,
    /// + f_v q_d + f_c sgn(q_d) (60 N s/m, 12 N).
    Friction,
    /// + f_c sgn(q_d) only (to test viscous friction on top of Coulomb friction).
    CoulombOnly,
    /// + f_v q_d only (to test Coulomb friction on top of viscous friction).
    ViscousOnly,
}

/// The tested effect, with its unit (the parameter is scaled to the strength).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Added {
    Viscous,
    Coulomb,
    Offset,
    /// Viscous asymmetry: f_v_pos = +d, f_v_neg = -d (a force d |q_d|).
    AsymViscous,
    /// Coulomb asymmetry: f_c_pos = c, f_c_neg = 0 (a force c [q_d > 0]).
    AsymCoulomb,
    Ripple(f64),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Family {
    Null,
    Alone,
    OnFriction,
    FrictionBase,
    Pulses,
}

impl Family {
    fn as_str(self) -> &'static str {
        match self {
            Family::Null => "null",
            Family::Alone => "alone",
            Family::OnFriction => "on_friction",
            Family::FrictionBase => "friction_base",
            Family::Pulses => "pulses",
        }
    }
}

#[derive(Debug, Clone)]
struct Scenario {
    id: String,
    family: Family,
    base: Base,
    added: Option<Added>,
    /// Catalogue name of the tested effect ("-" for null and pulses).
    effect: &'static str,
    strength: &'static str,
    /// Target RMS of the tested effect's force along the base trajectory, N.
    target: f64,
    /// Effects in the truth.
    hidden: Vec<&'static str>,
    /// What a correct diagnosis names (by the diagnosis's design: a Coulomb asymmetry is the
    /// offset's on moving data).
    expected: Vec<&'static str>,
    /// Pulse amplitude, N (outside the catalogue).
    pulse: Option<f64>,
    meas: Meas,
    /// Seed multiplier (null and friction base: 5).
    reps: u64,
}

fn base_effects(b: Base) -> Vec<&'static str> {
    match b {
        Base::Inertia => vec![],
        Base::Friction => vec!["viscous_friction", "coulomb_friction"],
        Base::CoulombOnly => vec!["coulomb_friction"],
        Base::ViscousOnly => vec!["viscous_friction"],
    }
}

fn added_id(a: Added) -> &'static str {
    match a {
        Added::Viscous => "viscous_friction",
        Added::Coulomb => "coulomb_friction",
        Added::Offset => "offset_force",
        Added::AsymViscous | Added::AsymCoulomb => "asymmetric_friction",
        Added::Ripple(_) => "position_ripple",
    }
}

fn added_label(a: Added) -> String {
    match a {
        Added::AsymViscous => "asymmetric_friction(viscous)".into(),
        Added::AsymCoulomb => "asymmetric_friction(coulomb)".into(),
        Added::Ripple(p) => format!("position_ripple(P={p})"),
        other => added_id(other).into(),
    }
}

fn sorted(mut v: Vec<&'static str>) -> Vec<&'static str> {
    let order = |e: &str| {
        sc_core::axis::AXIS_EFFECTS
            .iter()
            .position(|x| *x == e)
            .unwrap_or(99)
    };
    v.sort_by_key(|e| order(e));
    v.dedup();
    v
}

fn scenarios() -> Vec<Scenario> {
    let mut out = Vec::new();
    let strengths = [("weak", WEAK), ("clear", CLEAR)];
    for meas in MEAS {
        let ml = meas_label(meas);
        out.push(Scenario {
            id: format!("null/{ml}"),
            family: Family::Null,
            base: Base::Inertia,
            added: None,
            effect: "-",
            strength: "-",
            target: 0.0,
            hidden: vec![],
            expected: vec![],
            pulse: None,
            meas,
            reps: 5,
        });
        let alone = [
            Added::Viscous,
            Added::Coulomb,
            Added::Offset,
            Added::AsymViscous,
            Added::Ripple(PERIODS[0]),
            Added::Ripple(PERIODS[1]),
        ];
        for a in alone {
            for (s, v) in strengths {
                out.push(Scenario {
                    id: format!("alone/{}/{s}/{ml}", added_label(a)),
                    family: Family::Alone,
                    base: Base::Inertia,
                    added: Some(a),
                    effect: added_id(a),
                    strength: s,
                    target: v,
                    hidden: vec![added_id(a)],
                    expected: vec![added_id(a)],
                    pulse: None,
                    meas,
                    reps: 1,
                });
            }
        }
        out.push(Scenario {
            id: format!("friction_base/{ml}"),
            family: Family::FrictionBase,
            base: Base::Friction,
            added: None,
            effect: "viscous+coulomb",
            strength: "-",
            target: 0.0,
            hidden: base_effects(Base::Friction),
            expected: base_effects(Base::Friction),
            pulse: None,
            meas,
            reps: 5,
        });
        let on = [
            (Added::Viscous, Base::CoulombOnly),
            (Added::Coulomb, Base::ViscousOnly),
            (Added::Offset, Base::Friction),
            (Added::AsymViscous, Base::Friction),
            (Added::AsymCoulomb, Base::Friction),
            (Added::Ripple(PERIODS[0]), Base::Friction),
            (Added::Ripple(PERIODS[1]), Base::Friction),
        ];
        for (a, b) in on {
            for (s, v) in strengths {
                let mut hidden = base_effects(Base::Friction);
                hidden.push(added_id(a));
                let mut expected = hidden.clone();
                if a == Added::AsymCoulomb {
                    expected.pop();
                    expected.push("offset_force");
                }
                out.push(Scenario {
                    id: format!("on_friction/{}/{s}/{ml}", added_label(a)),
                    family: Family::OnFriction,
                    base: b,
                    added: Some(a),
                    effect: added_id(a),
                    strength: s,
                    target: v,
                    hidden: sorted(hidden),
                    expected: sorted(expected),
                    pulse: None,
                    meas,
                    reps: 1,
                });
            }
        }
        for b in [Base::Inertia, Base::Friction] {
            for (s, amp) in [("weak", 2.0), ("clear", 8.0)] {
                let bl = if b == Base::Inertia {
                    "inertia"
                } else {
                    "friction"
                };
                out.push(Scenario {
                    id: format!("pulses/{bl}/{s}/{ml}"),
                    family: Family::Pulses,
                    base: b,
                    added: None,
                    effect: "-",
                    strength: s,
                    target: 0.0,
                    hidden: base_effects(b),
                    expected: base_effects(b),
                    pulse: Some(amp),
                    meas,
                    reps: 1,
                });
            }
        }
    }
    out
}

fn base_params(b: Base) -> AxisParams {
    let mut p = AxisParams::inertia_only(MASS);
    if matches!(b, Base::Friction | Base::ViscousOnly) {
        p.effects.viscous_friction = Some(ViscousFriction { f_v: BASE_FV });
    }
    if matches!(b, Base::Friction | Base::CoulombOnly) {
        p.effects.coulomb_friction = Some(CoulombFriction { f_c: BASE_FC });
    }
    p
}

/// The force applied to the axis: the drive plus `disturbance(t)`, sampled and held every
/// `hold` s; the 1 kHz sample times; the recorded drive at them (without the disturbance).
fn drive_and_times(disturbance: &dyn Fn(f64) -> f64, hold: f64) -> (Input, Vec<f64>, Vec<f64>) {
    let drive = Input::parse(DRIVE, T_END).expect("drive");
    let times: Vec<f64> = (0..=(T_END * 1000.0) as usize)
        .map(|k| k as f64 * 1e-3)
        .collect();
    let recorded: Vec<f64> = times.iter().map(|t| drive.iq(*t)).collect();
    let n_hold = (T_END / hold).round() as usize;
    let held_t: Vec<f64> = (0..=n_hold).map(|k| k as f64 * hold).collect();
    let total = Input::Csv {
        file: "drive + disturbance".into(),
        iq: held_t
            .iter()
            .map(|t| drive.iq(*t) + disturbance(*t))
            .collect(),
        t: held_t,
    };
    (total, times, recorded)
}

/// Noise-free (q, q_d) of `params` under the drive (+ disturbance).
fn truth(params: &AxisParams, disturbance: &dyn Fn(f64) -> f64, hold: f64) -> (Vec<f64>, Vec<f64>) {
    let (total, _, _) = drive_and_times(disturbance, hold);
    let model = AxisModel::new(params).expect("valid truth");
    let opts = SimOptions {
        t_end: T_END,
        dt: 1e-3,
        ..SimOptions::default()
    };
    let sim = simulate_axis(&model, &total, &opts).expect("simulation");
    (sim.q, sim.qd)
}

/// The force of the tested effect with unit parameter (a = 1 N for the ripple) at a state.
fn unit_force(a: Added, q: f64, qd: f64, psi: f64) -> f64 {
    let pos = if qd > 0.0 { 1.0 } else { 0.0 };
    match a {
        Added::Viscous => qd,
        Added::Coulomb => qd.signum() * if qd == 0.0 { 0.0 } else { 1.0 },
        Added::Offset => 1.0,
        Added::AsymViscous => qd.abs(),
        Added::AsymCoulomb => pos,
        Added::Ripple(period) => (std::f64::consts::TAU * q / period + psi).sin(),
    }
}

fn rms_of(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n.max(1) as f64).sqrt()
}

fn psi_of(seed: u64) -> f64 {
    PSIS[(seed % PSIS.len() as u64) as usize]
}

/// The truth of a scenario at a seed: the parameters and the tested effect's unit parameter
/// value (its scale), plus the RMS of its force along the truth's own trajectory.
fn truth_params(sc: &Scenario, seed: u64) -> (AxisParams, f64) {
    let mut p = base_params(sc.base);
    let Some(a) = sc.added else {
        return (p, 0.0);
    };
    let psi = psi_of(seed);
    // Scale: the unit effect's RMS along the base's trajectory.
    let (q, qd) = truth(&p, &|_| 0.0, 1e-3);
    let unit = rms_of((0..q.len()).map(|k| unit_force(a, q[k], qd[k], psi)));
    let k = sc.target / unit;
    let fx = &mut p.effects;
    match a {
        Added::Viscous => fx.viscous_friction = Some(ViscousFriction { f_v: k }),
        Added::Coulomb => fx.coulomb_friction = Some(CoulombFriction { f_c: k }),
        Added::Offset => fx.offset_force = Some(OffsetForce { f_0: -k }),
        Added::AsymViscous => {
            fx.asymmetric_friction = Some(AsymmetricFriction {
                f_c_pos: 0.0,
                f_c_neg: 0.0,
                f_v_pos: k,
                f_v_neg: -k,
            })
        }
        Added::AsymCoulomb => {
            fx.asymmetric_friction = Some(AsymmetricFriction {
                f_c_pos: k,
                f_c_neg: 0.0,
                f_v_pos: 0.0,
                f_v_neg: 0.0,
            })
        }
        Added::Ripple(period) => fx.position_ripple = Some(PositionRipple { a: k, period, psi }),
    }
    (p, k)
}

/// The pulses outside the catalogue: `amp` N for 30 ms every 0.7 s (tests/axis_diagnose.rs).
fn pulse_fn(amp: Option<f64>) -> impl Fn(f64) -> f64 {
    move |t: f64| match amp {
        Some(a) if (t % 0.7) < 0.03 => a,
        _ => 0.0,
    }
}

/// A measured record: (t, q quantised, u noisy, pulses column).
struct Rec {
    t: Vec<f64>,
    q: Vec<f64>,
    u: Vec<f64>,
    pulses: Vec<f64>,
    /// Force RMS of the tested effect along the truth's trajectory, N.
    effect_rms: f64,
    /// Travel and max speed of the truth.
    travel: f64,
    vmax: f64,
}

fn record(sc: &Scenario, seed: u64) -> (Rec, AxisParams) {
    let (params, _) = truth_params(sc, seed);
    let dist = pulse_fn(sc.pulse);
    let (_, times, recorded) = drive_and_times(&dist, sc.meas.hold);
    let (q, qd) = truth(&params, &dist, sc.meas.hold);
    let effect_rms = sc.added.map_or(0.0, |a| {
        let (_, k) = truth_params(sc, seed);
        let psi = psi_of(seed);
        let sign = if a == Added::Offset { -1.0 } else { 1.0 };
        rms_of((0..q.len()).map(|i| sign * k * unit_force(a, q[i], qd[i], psi)))
    });
    let (lo, hi) = q
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let vmax = qd.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sigma = sc.meas.sigma;
    // Box-Muller normal deviates, as in tests/axis_diagnose.rs.
    let mut noise = move || {
        let (a, b): (f64, f64) = (rng.random_range(1e-300..1.0), rng.random_range(0.0..1.0));
        sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let res = sc.meas.res;
    let qm = q.iter().map(|q| (q / res).round() * res).collect();
    let u = recorded.iter().map(|u| u + noise()).collect();
    let pulses = times.iter().map(|t| dist(*t)).collect();
    (
        Rec {
            t: times,
            q: qm,
            u,
            pulses,
            effect_rms,
            travel: hi - lo,
            vmax,
        },
        params,
    )
}

/// The truth in the diagnosis's column space (moving data: a Coulomb asymmetry is a symmetric
/// Coulomb level plus an offset).
fn truth_columns(p: &AxisParams) -> BTreeMap<&'static str, f64> {
    let fx = &p.effects;
    let fv = fx.viscous_friction.map_or(0.0, |e| e.f_v);
    let fc = fx.coulomb_friction.map_or(0.0, |e| e.f_c);
    let f0 = fx.offset_force.map_or(0.0, |e| e.f_0);
    let a = fx.asymmetric_friction.unwrap_or(AsymmetricFriction {
        f_c_pos: 0.0,
        f_c_neg: 0.0,
        f_v_pos: 0.0,
        f_v_neg: 0.0,
    });
    let mut m = BTreeMap::new();
    m.insert("m", p.mechanism.m);
    m.insert("f_v", fv);
    m.insert("f_c", fc + 0.5 * (a.f_c_pos + a.f_c_neg));
    m.insert("f_0", f0 + 0.5 * (a.f_c_pos - a.f_c_neg));
    m.insert("f_v_pos", fv + a.f_v_pos);
    m.insert("f_v_neg", fv + a.f_v_neg);
    if let Some(r) = fx.position_ripple {
        m.insert("a_cos_psi", r.a * r.psi.cos());
        m.insert("a_sin_psi", r.a * r.psi.sin());
    }
    m
}

/// The effect a column belongs to.
fn column_effect(col: &str) -> &'static str {
    match col {
        "m" => "mass",
        "f_v" => "viscous_friction",
        "f_c" => "coulomb_friction",
        "f_0" => "offset_force",
        "f_v_pos" | "f_v_neg" | "f_c_pos" | "f_c_neg" => "asymmetric_friction",
        "a_cos_psi" | "a_sin_psi" => "position_ripple",
        _ => "?",
    }
}

/// The headline parameter of the tested effect: (name, truth, estimate, stderr), from the
/// final model, when the effect (or its design equivalent) was found.
fn headline(
    sc: &Scenario,
    p: &AxisParams,
    rep: &AxisReport,
) -> Vec<(String, f64, f64, Option<f64>)> {
    let last = rep.ladder.last().expect("baseline");
    let (est, se) = (&last.estimates, &last.stderr);
    let tc = truth_columns(p);
    let found = |e: &str| rep.effects.contains(&e);
    let col = |name: &'static str| -> Option<(String, f64, f64, Option<f64>)> {
        let e = est.get(name)?;
        Some((
            name.to_string(),
            tc[name],
            *e,
            se.get(name).copied().filter(|s| s.is_finite()),
        ))
    };
    let mut out = Vec::new();
    match sc.added {
        None if sc.family == Family::FrictionBase => {
            if found("viscous_friction") {
                out.extend(col("f_v"));
            }
            if found("coulomb_friction") {
                out.extend(col("f_c"));
            }
        }
        None => {}
        Some(Added::Viscous) if found("viscous_friction") => {
            if let Some(x) = col("f_v") {
                out.push(x);
            } else if let (Some(a), Some(b)) = (est.get("f_v_pos"), est.get("f_v_neg")) {
                // asymmetric friction replaced the viscous column: its mean
                out.push((
                    "f_v (mean of f_v_pos, f_v_neg)".into(),
                    tc["f_v"],
                    0.5 * (a + b),
                    None,
                ));
            }
        }
        Some(Added::Coulomb) if found("coulomb_friction") => out.extend(col("f_c")),
        Some(Added::Offset) if found("offset_force") => out.extend(col("f_0")),
        Some(Added::AsymViscous) if found("asymmetric_friction") => {
            if let (Some(a), Some(b)) = (est.get("f_v_pos"), est.get("f_v_neg")) {
                let s = match (se.get("f_v_pos"), se.get("f_v_neg")) {
                    (Some(x), Some(y)) => Some(0.5 * x.hypot(*y)),
                    _ => None,
                };
                let t = 0.5 * (tc["f_v_pos"] - tc["f_v_neg"]);
                out.push(("(f_v_pos - f_v_neg)/2".into(), t, 0.5 * (a - b), s));
            }
        }
        Some(Added::AsymCoulomb) if found("offset_force") => out.extend(col("f_0")),
        Some(Added::Ripple(period)) if found("position_ripple") => {
            if let Some(r) = rep.parameters.effects.position_ripple {
                let a = p.effects.position_ripple.map_or(f64::NAN, |t| t.a);
                out.push(("a".into(), a, r.a, None));
                out.push(("period".into(), period, r.period, None));
            }
        }
        _ => {}
    }
    out
}

/// One call's score, as the JSON line.
fn score(sc: &Scenario, seed: u64, rec: &Rec, p: &AxisParams, rep: &AxisReport, el: f64) -> Value {
    let found: Vec<&str> = rep.effects.clone();
    let missed: Vec<&str> = sc
        .expected
        .iter()
        .copied()
        .filter(|e| !found.contains(e))
        .collect();
    let false_f: Vec<&str> = found
        .iter()
        .copied()
        .filter(|e| !sc.expected.contains(e))
        .collect();
    // Every column of the final model that belongs to the mass or to an expected effect that
    // was found, against the truth in column space.
    let last = rep.ladder.last().expect("baseline");
    let tc = truth_columns(p);
    let mut params = Vec::new();
    for (name, e) in &last.estimates {
        let eff = column_effect(name);
        if eff != "mass" && !sc.expected.contains(&eff) {
            continue;
        }
        let Some(t) = tc.get(name) else { continue };
        let s = last.stderr.get(name).copied().unwrap_or(f64::NAN);
        params.push(json!({
            "column": name, "effect": eff, "truth": t, "estimate": e, "stderr": s,
            "rel_error": if *t != 0.0 { (e - t) / t.abs() } else { f64::NAN },
            "within_3_stderr": (e - t).abs() <= 3.0 * s,
            "z": (e - t) / s,
        }));
    }
    let head: Vec<Value> = headline(sc, p, rep)
        .into_iter()
        .map(|(name, t, e, s)| {
            json!({"name": name, "truth": t, "estimate": e, "stderr": s,
                   "rel_error": (e - t) / t.abs(),
                   "within_3_stderr": s.map(|s| (e - t).abs() <= 3.0 * s)})
        })
        .collect();
    let loc = &rep.residual.localized;
    let ladder: Vec<Value> = rep
        .ladder
        .iter()
        .map(|r| {
            json!({"added": r.added, "heldout_rms_force": r.heldout_rms_force,
                   "delta_bic": r.delta_bic, "heldout_rms_velocity": r.heldout_rms_velocity})
        })
        .collect();
    let next: Vec<Value> = {
        // The forward selection's last step (the backward step's removal trials aside).
        let forward = rep.candidates.iter().filter(|c| !c.removal);
        let step = forward.clone().map(|c| c.step).max().unwrap_or(0);
        forward
            .filter(|c| c.step == step)
            .map(|c| json!({"effect": c.effect, "delta_bic": c.delta_bic, "period": c.period}))
            .collect()
    };
    json!({
        "id": sc.id,
        "family": sc.family.as_str(),
        "effect": sc.effect,
        "strength": sc.strength,
        "meas": meas_label(sc.meas),
        "seed": seed,
        "truth": serde_json::to_value(p).expect("params serialise"),
        "hidden": sc.hidden,
        "expected": sc.expected,
        "effect_rms": rec.effect_rms,
        "travel": rec.travel,
        "vmax": rec.vmax,
        "error": Value::Null,
        "verdict": rep.verdict.as_str(),
        "found": found,
        "missed": missed,
        "false": false_f,
        "params": params,
        "final_estimates": last.estimates,
        "final_stderr": last.stderr,
        "headline": head,
        "ripple": rep.parameters.effects.position_ripple.map(|r| json!({"a": r.a, "period": r.period, "psi": r.psi})),
        "ladder": ladder,
        "rejected_next": next,
        "heldout_rms_force": rep.residual.heldout_rms_force,
        "estimation_rms_force": rep.residual.estimation_rms_force,
        "ratio": rep.residual.ratio,
        "localized": loc.localized,
        "flagged": loc.flagged,
        "energy_fraction": loc.energy_fraction,
        "coincides_with": loc.coincides_with.iter().map(|c| c.column.clone()).collect::<Vec<_>>(),
        "held_pays": rep.force_timing.as_ref().map(|f| f.held_pays),
        "elapsed_s": el,
    })
}

fn failed(sc: &Scenario, seed: u64, kind: &str, msg: String, el: f64) -> Value {
    json!({
        "id": sc.id, "family": sc.family.as_str(), "effect": sc.effect,
        "strength": sc.strength, "meas": meas_label(sc.meas), "seed": seed,
        "hidden": sc.hidden, "expected": sc.expected,
        "error": format!("{kind}: {msg}"), "error_kind": kind, "verdict": "error",
        "found": [], "missed": sc.expected, "false": [], "params": [], "headline": [],
        "elapsed_s": el,
    })
}

fn run_case(sc: &Scenario, seed: u64) -> Value {
    let made = catch_unwind(AssertUnwindSafe(|| record(sc, seed)));
    let Ok((rec, params)) = made else {
        return failed(sc, seed, "panic", "record generation panicked".into(), 0.0);
    };
    let r = AxisRecord {
        name: "generated",
        t: &rec.t,
        q: &rec.q,
        u: &rec.u,
        q_ref: None,
        others: if sc.pulse.is_some() {
            vec![("pulses", rec.pulses.as_slice())]
        } else {
            vec![]
        },
    };
    // SC_SWEEP_HELD_FORCE: read the force as held over each sample (`--held-force`).
    let mut opts = AxisDiagnoseOptions::default();
    opts.idim.held_force = std::env::var_os("SC_SWEEP_HELD_FORCE").is_some();
    let start = Instant::now();
    let out = catch_unwind(AssertUnwindSafe(|| diagnose_axis(&[r], None, &opts)));
    let el = start.elapsed().as_secs_f64();
    match out {
        Ok(Ok((rep, _))) => score(sc, seed, &rec, &params, &rep, el),
        Ok(Err(e)) => failed(sc, seed, "error", e.to_string(), el),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failed(sc, seed, "panic", msg, el)
        }
    }
}

/// Run one call in a child process (`SC_SWEEP_CHILD=index:seed`), killed after `timeout_s`.
fn run_isolated(index: usize, sc: &Scenario, seed: u64, timeout_s: f64) -> Value {
    match run_child("axis_diagnose_sweep", index, seed, timeout_s) {
        ChildOutcome::Result(line, _) => serde_json::from_str(&line)
            .unwrap_or_else(|e| failed(sc, seed, "error", format!("bad child output: {e}"), 0.0)),
        ChildOutcome::Timeout(t) => failed(
            sc,
            seed,
            "timeout",
            format!("no result after {t:.0} s (killed)"),
            t,
        ),
        ChildOutcome::NoResult(status, el) => failed(
            sc,
            seed,
            "panic",
            format!("child exited ({status}) without a result"),
            el,
        ),
    }
}

// ---------------------------------------------------------------------------------------------
// Tables

fn frac(a: usize, n: usize) -> String {
    if n == 0 {
        "-".into()
    } else {
        format!("{a}/{n} ({:.0} %)", 100.0 * a as f64 / n as f64)
    }
}

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1} %", 100.0 * v)
    } else {
        "-".into()
    }
}

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * p).round() as usize]
}

fn strs(v: &Value, key: &str) -> Vec<String> {
    v.get(key)
        .and_then(|x| x.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

fn s<'a>(v: &'a Value, key: &str) -> &'a str {
    v.get(key).and_then(|x| x.as_str()).unwrap_or("")
}

fn f(v: &Value, key: &str) -> f64 {
    v.get(key).and_then(|x| x.as_f64()).unwrap_or(f64::NAN)
}

fn ok(v: &Value) -> bool {
    v.get("error").is_none_or(|e| e.is_null())
}

/// Recall / precision counts over calls: (expected effects, found of them, findings, true).
fn counts(cs: &[&Value]) -> (usize, usize, usize, usize) {
    let (mut e, mut fe, mut all, mut t) = (0, 0, 0, 0);
    for c in cs {
        let exp = strs(c, "expected");
        let found = strs(c, "found");
        e += exp.len();
        fe += exp.iter().filter(|x| found.contains(x)).count();
        all += found.len();
        t += found.iter().filter(|x| exp.contains(x)).count();
    }
    (e, fe, all, t)
}

/// Did the call find the tested effect (its expected name)?
fn tested_found(c: &Value) -> bool {
    let found = strs(c, "found");
    let eff = s(c, "effect");
    if s(c, "id").contains("asymmetric_friction(coulomb)") {
        found.iter().any(|x| x == "offset_force")
    } else {
        found.iter().any(|x| x == eff)
    }
}

/// The scenario's label without the measurement part.
fn label(c: &Value) -> String {
    let id = s(c, "id");
    let suffix = format!("/{}", s(c, "meas"));
    id.strip_suffix(&suffix).unwrap_or(id).to_string()
}

fn print_tables(cases: &[Value], all_sc: &[Scenario]) {
    let good: Vec<&Value> = cases.iter().filter(|c| ok(c)).collect();
    let meas: Vec<String> = MEAS.iter().map(|m| meas_label(*m)).collect();
    // The four measurement settings with the force held 1 ms ("all" below), without the control.
    let control = meas_label(MEAS[4]);
    let main: Vec<&Value> = good
        .iter()
        .copied()
        .filter(|c| s(c, "meas") != control)
        .collect();
    let fam = |c: &Value, f: Family| s(c, "family") == f.as_str();
    let errors = cases
        .iter()
        .filter(|c| s(c, "error_kind") == "error")
        .count();
    let panics = cases
        .iter()
        .filter(|c| s(c, "error_kind") == "panic")
        .count();
    let timeouts = cases
        .iter()
        .filter(|c| s(c, "error_kind") == "timeout")
        .count();
    println!("\n## Axis diagnosis sweep\n");
    println!(
        "calls: {} ({} scenarios), errors: {errors}, panics: {panics}, timeouts: {timeouts}",
        cases.len(),
        all_sc.len()
    );

    // Headline per measurement setting.
    println!("\n### Headline, per measurement setting (encoder resolution / force noise)\n");
    println!("| measure | {} | all four held 1 ms |", meas.join(" | "));
    println!("|---|{}---|", "---|".repeat(meas.len()));
    let row = |name: &str, cell: &dyn Fn(&[&Value]) -> String| {
        let mut cells = Vec::new();
        for m in &meas {
            let cs: Vec<&Value> = good.iter().copied().filter(|c| s(c, "meas") == m).collect();
            cells.push(cell(&cs));
        }
        cells.push(cell(&main));
        println!("| {name} | {} |", cells.join(" | "));
    };
    let tested = |strength: &'static str| {
        move |cs: &[&Value]| {
            let t: Vec<&&Value> = cs
                .iter()
                .filter(|c| {
                    (fam(c, Family::Alone) || fam(c, Family::OnFriction))
                        && s(c, "strength") == strength
                })
                .collect();
            frac(t.iter().filter(|c| tested_found(c)).count(), t.len())
        }
    };
    row(
        "recall of the tested effect, weak (0.1 N RMS)",
        &tested("weak"),
    );
    row(
        "recall of the tested effect, clear (1 N RMS)",
        &tested("clear"),
    );
    row(
        "recall, all expected effects (incl. the friction base)",
        &|cs| {
            let (e, fe, _, _) = counts(cs);
            frac(fe, e)
        },
    );
    row("precision (findings that were expected)", &|cs| {
        let (_, _, all, t) = counts(cs);
        frac(t, all)
    });
    row(
        "null: false-positive rate (verdict != no_significant_effect)",
        &|cs| {
            let n: Vec<&&Value> = cs.iter().filter(|c| fam(c, Family::Null)).collect();
            frac(
                n.iter()
                    .filter(|c| s(c, "verdict") != "no_significant_effect")
                    .count(),
                n.len(),
            )
        },
    );
    row("friction base: exactly {viscous, coulomb}", &|cs| {
        let n: Vec<&&Value> = cs.iter().filter(|c| fam(c, Family::FrictionBase)).collect();
        frac(
            n.iter()
                .filter(|c| strs(c, "missed").is_empty() && strs(c, "false").is_empty())
                .count(),
            n.len(),
        )
    });
    row("pulses: verdict unexplained_residual", &|cs| {
        let n: Vec<&&Value> = cs.iter().filter(|c| fam(c, Family::Pulses)).collect();
        frac(
            n.iter()
                .filter(|c| s(c, "verdict") == "unexplained_residual")
                .count(),
            n.len(),
        )
    });
    row("time per call, median / max (s)", &|cs| {
        let t: Vec<f64> = cs.iter().map(|c| f(c, "elapsed_s")).collect();
        format!(
            "{:.2} / {:.2}",
            percentile(&t, 0.5),
            t.iter().copied().fold(0.0, f64::max)
        )
    });

    // Per family.
    for (title, set) in [
        ("the four measurement settings, force held 1 ms", &main),
        (
            "control setting: 1 um, 0.5 N, force held 0.1 ms",
            &good
                .iter()
                .copied()
                .filter(|c| s(c, "meas") == control)
                .collect::<Vec<&Value>>(),
        ),
    ] {
        println!("\n### Per scenario family ({title})\n");
        println!("| family | calls | recall (expected found) | precision | verdicts (nse / found / unexplained) | median abs rel err, headline | headline within 3 se | m within 3 se | time median / max s |");
        println!("|---|---|---|---|---|---|---|---|---|");
        let key = |c: &Value| match s(c, "family") {
            "alone" | "on_friction" => format!("{}/{}", s(c, "family"), effect_key(c)),
            other => other.to_string(),
        };
        let mut families: Vec<String> = Vec::new();
        for c in set.iter() {
            let k = key(c);
            if !families.contains(&k) {
                families.push(k);
            }
        }
        for k in &families {
            let cs: Vec<&Value> = set.iter().copied().filter(|c| &key(c) == k).collect();
            family_row(k, &cs);
        }
    }

    // Recall of the tested effect per scenario and measurement.
    println!("\n### Recall of the tested effect, per scenario and measurement setting\n");
    println!("Cells: calls that named the tested effect (for the Coulomb asymmetry: the offset, its design equivalent) / calls.\n");
    println!(
        "| scenario | effect RMS along truth, N | {} |",
        meas.join(" | ")
    );
    println!("|---|---|{}", "---|".repeat(meas.len()));
    let mut labels: Vec<String> = Vec::new();
    for c in good
        .iter()
        .filter(|c| fam(c, Family::Alone) || fam(c, Family::OnFriction))
    {
        let l = label(c);
        if !labels.contains(&l) {
            labels.push(l);
        }
    }
    for l in &labels {
        let cs: Vec<&Value> = good.iter().copied().filter(|c| &label(c) == l).collect();
        let rms: Vec<f64> = cs.iter().map(|c| f(c, "effect_rms")).collect();
        let cells: Vec<String> = meas
            .iter()
            .map(|m| {
                let t: Vec<&&Value> = cs.iter().filter(|c| s(c, "meas") == m).collect();
                let n = t.iter().filter(|c| tested_found(c)).count();
                format!("{n}/{}", t.len())
            })
            .collect();
        println!(
            "| {l} | {:.3} - {:.3} | {} |",
            rms.iter().copied().fold(f64::INFINITY, f64::min),
            rms.iter().copied().fold(0.0, f64::max),
            cells.join(" | ")
        );
    }

    // False findings.
    println!("\n### False findings (named, not expected), by family and effect named\n");
    println!("| family | effect named | count | in scenarios |");
    println!("|---|---|---|---|");
    let mut ff: BTreeMap<(String, String), (usize, Vec<String>)> = BTreeMap::new();
    for c in &good {
        for x in strs(c, "false") {
            let e = ff
                .entry((s(c, "family").to_string(), x))
                .or_insert((0, Vec::new()));
            e.0 += 1;
            let l = s(c, "id").to_string();
            if !e.1.contains(&l) {
                e.1.push(l);
            }
        }
    }
    for ((fa, x), (n, ids)) in &ff {
        let shown: Vec<&str> = ids.iter().take(6).map(|x| x.as_str()).collect();
        let more = if ids.len() > 6 {
            format!(" (+{} more)", ids.len() - 6)
        } else {
            String::new()
        };
        println!("| {fa} | {x} | {n} | {}{more} |", shown.join(", "));
    }

    // Verdicts of null, friction base and pulses per measurement.
    println!("\n### Null, friction base and pulses: verdicts per measurement setting\n");
    println!("| scenario | calls | no_significant_effect | effects_found | unexplained_residual | effects named (count) | pulses column named |");
    println!("|---|---|---|---|---|---|---|");
    let mut ids: Vec<String> = Vec::new();
    for c in good
        .iter()
        .filter(|c| fam(c, Family::Null) || fam(c, Family::FrictionBase) || fam(c, Family::Pulses))
    {
        let id = s(c, "id").to_string();
        if !ids.contains(&id) {
            ids.push(id);
        }
    }
    for id in &ids {
        let cs: Vec<&Value> = good.iter().copied().filter(|c| s(c, "id") == id).collect();
        let v = |x: &str| cs.iter().filter(|c| s(c, "verdict") == x).count();
        let mut named: BTreeMap<String, usize> = BTreeMap::new();
        for c in &cs {
            for e in strs(c, "found") {
                *named.entry(e).or_default() += 1;
            }
        }
        let named: Vec<String> = named.iter().map(|(k, n)| format!("{k} ({n})")).collect();
        let col = cs
            .iter()
            .filter(|c| strs(c, "coincides_with").iter().any(|x| x == "pulses"))
            .count();
        println!(
            "| {id} | {} | {} | {} | {} | {} | {} |",
            cs.len(),
            v("no_significant_effect"),
            v("effects_found"),
            v("unexplained_residual"),
            if named.is_empty() {
                "-".into()
            } else {
                named.join(", ")
            },
            if s(cs[0], "family") == "pulses" {
                format!("{col}/{}", cs.len())
            } else {
                "-".into()
            }
        );
    }

    // Parameter accuracy.
    println!("\n### Parameter accuracy of the tested effect (calls that found it)\n");
    println!("Headline parameter: f_v, f_c, f_0; (f_v_pos - f_v_neg)/2 for the viscous asymmetry (its standard error taken as half the root sum of squares of the two); f_0 for the Coulomb asymmetry (truth (f_c_pos - f_c_neg)/2); amplitude a and period for the ripple (no standard error reported).\n");
    println!("| scenario | parameter | setting | n | median abs rel error | 90th pct abs rel error | within 3 se |");
    println!("|---|---|---|---|---|---|---|");
    let setting = |c: &Value| {
        if s(c, "meas") == control {
            "control (hold 0.1 ms)"
        } else {
            "four held 1 ms"
        }
    };
    let mut keys: Vec<(String, String, &str)> = Vec::new();
    for c in &good {
        for h in c["headline"].as_array().into_iter().flatten() {
            let k = (param_group(c), s(h, "name").to_string(), setting(c));
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    keys.sort();
    for (g, name, st) in &keys {
        let hs: Vec<&Value> = good
            .iter()
            .filter(|c| &param_group(c) == g && setting(c) == *st)
            .flat_map(|c| c["headline"].as_array().into_iter().flatten())
            .filter(|h| s(h, "name") == name)
            .collect();
        let errs: Vec<f64> = hs.iter().map(|h| f(h, "rel_error").abs()).collect();
        let with_se: Vec<&&Value> = hs
            .iter()
            .filter(|h| h["within_3_stderr"].is_boolean())
            .collect();
        let within = with_se
            .iter()
            .filter(|h| h["within_3_stderr"].as_bool() == Some(true))
            .count();
        println!(
            "| {g} | {name} | {st} | {} | {} | {} | {} |",
            hs.len(),
            pct(percentile(&errs, 0.5)),
            pct(percentile(&errs, 0.9)),
            frac(within, with_se.len())
        );
    }

    // Standard-error coverage by column.
    println!(
        "\n### Standard-error coverage (truth within 3 reported standard errors), per column\n"
    );
    println!("Columns of the final model that belong to the mass or to an expected effect that was found. \"Right model\": the final model's effects are exactly the expected ones.\n");
    println!("| column | meas | right model: within 3 se | right model: median abs z | other models: within 3 se |");
    println!("|---|---|---|---|---|");
    let mut cols: Vec<String> = Vec::new();
    for c in &good {
        for p in c["params"].as_array().into_iter().flatten() {
            let k = s(p, "column").to_string();
            if !cols.contains(&k) {
                cols.push(k);
            }
        }
    }
    for col in &cols {
        for m in meas
            .iter()
            .map(|m| m.as_str())
            .chain(["all four held 1 ms"])
        {
            let (mut r, mut rw, mut o, mut ow, mut zs) = (0, 0, 0, 0, Vec::new());
            let set = if m.starts_with("all") { &main } else { &good };
            for c in set
                .iter()
                .filter(|c| m.starts_with("all") || s(c, "meas") == m)
            {
                let right = strs(c, "missed").is_empty() && strs(c, "false").is_empty();
                for p in c["params"].as_array().into_iter().flatten() {
                    if s(p, "column") != col {
                        continue;
                    }
                    let w = p["within_3_stderr"].as_bool() == Some(true);
                    if right {
                        r += 1;
                        rw += w as usize;
                        zs.push(f(p, "z").abs());
                    } else {
                        o += 1;
                        ow += w as usize;
                    }
                }
            }
            if r + o == 0 {
                continue;
            }
            println!(
                "| {col} | {m} | {} | {:.1} | {} |",
                frac(rw, r),
                percentile(&zs, 0.5),
                frac(ow, o)
            );
        }
    }

    // Ripple periods.
    println!("\n### Position ripple: period found\n");
    println!("| scenario | calls | ripple named | period within 1 % | period found (median) | amplitude rel error (median) |");
    println!("|---|---|---|---|---|---|");
    let mut rl: Vec<String> = Vec::new();
    for c in good.iter().filter(|c| s(c, "effect") == "position_ripple") {
        let l = s(c, "id").to_string();
        if !rl.contains(&l) {
            rl.push(l);
        }
    }
    for l in &rl {
        let cs: Vec<&Value> = good.iter().copied().filter(|c| s(c, "id") == l).collect();
        let truth: f64 = if l.contains("P=0.02") {
            PERIODS[0]
        } else {
            PERIODS[1]
        };
        let named: Vec<&&Value> = cs.iter().filter(|c| tested_found(c)).collect();
        let periods: Vec<f64> = named.iter().map(|c| f(&c["ripple"], "period")).collect();
        let close = periods
            .iter()
            .filter(|p| ((*p - truth) / truth).abs() < 0.01)
            .count();
        let aerr: Vec<f64> = named
            .iter()
            .flat_map(|c| c["headline"].as_array().into_iter().flatten())
            .filter(|h| s(h, "name") == "a")
            .map(|h| f(h, "rel_error"))
            .collect();
        println!(
            "| {l} | {} | {} | {} | {} | {} |",
            cs.len(),
            named.len(),
            close,
            if periods.is_empty() {
                "-".into()
            } else {
                format!("{:.4}", percentile(&periods, 0.5))
            },
            pct(percentile(&aerr, 0.5))
        );
    }

    // Timing.
    println!("\n### Timing (wall time of one diagnose_axis call)\n");
    println!("| family | calls | median s | max s |");
    println!("|---|---|---|---|");
    for fa in [
        Family::Null,
        Family::Alone,
        Family::FrictionBase,
        Family::OnFriction,
        Family::Pulses,
    ] {
        let t: Vec<f64> = good
            .iter()
            .filter(|c| fam(c, fa))
            .map(|c| f(c, "elapsed_s"))
            .collect();
        println!(
            "| {} | {} | {:.3} | {:.3} |",
            fa.as_str(),
            t.len(),
            percentile(&t, 0.5),
            t.iter().copied().fold(0.0, f64::max)
        );
    }
}

/// The tested effect with its variant (asymmetry kind, ripple period).
fn effect_key(c: &Value) -> String {
    let id = s(c, "id");
    id.split('/').nth(1).unwrap_or("").to_string()
}

/// Scenario without the measurement and seed, for the parameter table.
fn param_group(c: &Value) -> String {
    match s(c, "family") {
        "alone" | "on_friction" => label(c),
        other => other.to_string(),
    }
}

fn family_row(k: &str, cs: &[&Value]) {
    let (e, fe, all, t) = counts(cs);
    let v = |x: &str| cs.iter().filter(|c| s(c, "verdict") == x).count();
    let hs: Vec<&Value> = cs
        .iter()
        .flat_map(|c| c["headline"].as_array().into_iter().flatten())
        .filter(|h| s(h, "name") != "period")
        .collect();
    let errs: Vec<f64> = hs.iter().map(|h| f(h, "rel_error").abs()).collect();
    let with_se: Vec<&&Value> = hs
        .iter()
        .filter(|h| h["within_3_stderr"].is_boolean())
        .collect();
    let within = with_se
        .iter()
        .filter(|h| h["within_3_stderr"].as_bool() == Some(true))
        .count();
    let ms: Vec<&Value> = cs
        .iter()
        .flat_map(|c| c["params"].as_array().into_iter().flatten())
        .filter(|p| s(p, "column") == "m")
        .collect();
    let mw = ms
        .iter()
        .filter(|p| p["within_3_stderr"].as_bool() == Some(true))
        .count();
    let ts: Vec<f64> = cs.iter().map(|c| f(c, "elapsed_s")).collect();
    println!(
        "| {k} | {} | {} | {} | {} / {} / {} | {} | {} | {} | {:.2} / {:.2} |",
        cs.len(),
        frac(fe, e),
        frac(t, all),
        v("no_significant_effect"),
        v("effects_found"),
        v("unexplained_residual"),
        pct(percentile(&errs, 0.5)),
        frac(within, with_se.len()),
        frac(mw, ms.len()),
        percentile(&ts, 0.5),
        ts.iter().copied().fold(0.0, f64::max)
    );
}

#[test]
#[ignore = "the axis accuracy sweep (about two minutes): SC_SWEEP_SEEDS=3 cargo test --release --test axis_diagnose_sweep -- --ignored --nocapture"]
fn axis_diagnose_sweep() {
    let all = scenarios();
    let env = SweepEnv::read();
    if let Some((i, seed)) = env.child {
        let c = run_case(&all[i], seed);
        println!("SWEEP_RESULT {c}");
        return;
    }
    let (seeds, timeout_s) = (env.seeds, env.timeout_s);
    let chosen: Vec<(usize, &Scenario)> = env.chosen(&all, |s| &s.id);
    eprintln!(
        "axis diagnose sweep: {} scenarios, {seeds} seeds (x5 for null and friction base), {timeout_s} s timeout per call",
        chosen.len()
    );
    let start = Instant::now();
    let mut cases = Vec::new();
    for &(i, sc) in &chosen {
        for k in 0..seeds * sc.reps {
            let seed = 1 + k + 100 * i as u64;
            let c = run_isolated(i, sc, seed, timeout_s);
            println!("SWEEP_CASE {c}");
            cases.push(c);
        }
    }
    let total = start.elapsed().as_secs_f64();
    let sc_used: Vec<Scenario> = chosen.iter().map(|(_, s)| (*s).clone()).collect();
    print_tables(&cases, &sc_used);
    println!(
        "\nsweep wall time: {total:.1} s ({} diagnose_axis calls)",
        cases.len()
    );
    let bad: Vec<String> = cases
        .iter()
        .filter(|c| !ok(c))
        .map(|c| format!("{} seed {}: {}", s(c, "id"), c["seed"], s(c, "error")))
        .collect();
    if !bad.is_empty() {
        println!("\n### Failed calls\n");
        for b in &bad {
            println!("- {b}");
        }
    }
    assert!(bad.is_empty(), "diagnose_axis failed:\n{}", bad.join("\n"));
}

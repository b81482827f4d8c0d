//! IDIM-LS, IDIM-IV and DIDIM on a synthetic closed loop (issue 17).
//!
//! The record is generated here, by another formulation than sc's: RK4 at 0.1 ms with a smooth
//! Coulomb friction `f_c tanh(q_d / 1e-4 m/s)` and the controller law written out, following
//! the EMPS estimation record's own reference. Gaussian noise on the position the controller
//! reads enters the loop, as on the rig, and the logged position is what it read (rounded to
//! the EMPS encoder's 5e-8 m lattice).

use std::path::Path;

use sc_core::axis::closed_loop_id::AxisMethod;
use sc_core::axis::diagnose::AxisRecord;
use sc_core::axis::identify::{identify_axis_with, AxisIdentifyOptions};
use sc_core::axis::Controller;
use sc_core::preprocess::IdimOptions;
use sc_core::trace::{AxisTrace, ReadOptions};

const TRUTH: [(&str, f64); 4] = [
    ("m", 95.1089),
    ("f_v", 203.5034),
    ("f_c", 20.3935),
    ("f_0", -3.1648),
];

fn reference() -> (Vec<f64>, Vec<f64>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/emps/emps_estimation.csv");
    let tr = AxisTrace::read_csv_file(&path, &ReadOptions::default())
        .unwrap()
        .0;
    let dt = 1e-3;
    let n = tr.t.len();
    ((0..n).map(|k| k as f64 * dt).collect(), tr.q_ref.unwrap())
}

fn gauss(state: &mut u64) -> f64 {
    // Box-Muller on a 64-bit LCG: independent of the crate's generator.
    let mut uni = || {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let (a, b) = (uni(), uni());
    (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

/// (q logged, force logged) of the closed loop with sensor noise `sigma`, m.
fn generate(t: &[f64], q_ref: &[f64], sigma: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let [m, f_v, f_c, f_0] = TRUTH.map(|(_, v)| v);
    let (g, kp, kv, dt) = (35.15065188248547, 160.18, 243.45, 1e-3);
    let accel = |qd: f64, u: f64| (u - f_v * qd - f_c * (qd / 1e-5).tanh() - f_0) / m;
    let (mut q, mut qd) = (q_ref[0], 0.0);
    let mut state = seed.wrapping_add(1);
    let mut read: Vec<f64> = Vec::new();
    let (mut qs, mut us) = (Vec::new(), Vec::new());
    for k in 0..t.len() {
        let r = ((q + sigma * gauss(&mut state)) / 5e-8).round() * 5e-8;
        read.push(r);
        let back = read[k.saturating_sub(2)];
        let u = g * kv * (kp * (q_ref[k] - r) - (r - back) / (2.0 * dt));
        qs.push(r);
        us.push(u);
        let h = dt / 50.0;
        for _ in 0..50 {
            let k1 = (qd, accel(qd, u));
            let k2 = (qd + 0.5 * h * k1.1, accel(qd + 0.5 * h * k1.1, u));
            let k3 = (qd + 0.5 * h * k2.1, accel(qd + 0.5 * h * k2.1, u));
            let k4 = (qd + h * k3.1, accel(qd + h * k3.1, u));
            q += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            qd += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
    }
    (qs, us)
}

/// The generated record with its reference.
fn synthetic<'a>(t: &'a [f64], q: &'a [f64], u: &'a [f64], q_ref: &'a [f64]) -> AxisRecord<'a> {
    AxisRecord {
        name: "synthetic",
        t,
        q,
        u,
        q_ref: Some(q_ref),
        others: vec![],
    }
}

/// The generator's digital controller holds its force between samples: the preprocessing is
/// told so.
fn held_force() -> IdimOptions {
    IdimOptions {
        held_force: true,
        ..IdimOptions::default()
    }
}

/// The EMPS controller reading exact positions (no lattice in the fit's loop).
fn exact_reading() -> Controller {
    Controller {
        position_quantum: None,
        ..Controller::emps()
    }
}

fn benchmark_effects() -> Vec<String> {
    ["viscous_friction", "coulomb_friction", "offset_force"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// Identify the synthetic record (sensor noise `sigma`, seed) by `method`. The force was held
/// between samples by the generator's digital controller, so the preprocessing is told so
/// (`held_force`); the controller reads exact positions here (no lattice in the fit's loop).
fn identify(
    method: AxisMethod,
    sigma: f64,
    seed: u64,
) -> sc_core::axis::identify::AxisIdentification {
    identify_with(method, sigma, seed, true)
}

/// [`identify`], IDIM-LS's derivative sensitivity on or off.
fn identify_with(
    method: AxisMethod,
    sigma: f64,
    seed: u64,
    derivative_sensitivity: bool,
) -> sc_core::axis::identify::AxisIdentification {
    let (t, q_ref) = reference();
    let (q, u) = generate(&t, &q_ref, sigma, seed);
    let rec = synthetic(&t, &q, &u, &q_ref);
    let opts = AxisIdentifyOptions {
        method,
        idim: held_force(),
        controller: Some(exact_reading()),
        derivative_sensitivity,
        ..AxisIdentifyOptions::default()
    };
    identify_axis_with(&[rec], &benchmark_effects(), &opts).unwrap()
}

/// The closed-loop bias of least squares, and its removal. Sensor noise of 0.5 µm on the
/// position the controller reads gives IDIM-LS an RMS force residual of 3 N, like EMPS's
/// 2.3 N. Through the loop that noise reaches both the differentiated acceleration and the
/// force, and IDIM-LS's mass comes out 0.7 % low: more than 5 of its standard errors, on every
/// seed. IDIM-IV and DIDIM, whose regressors come from the simulated loop, recover the mass
/// within 2 of their (cluster-robust) standard errors and every parameter within 0.5 %; DIDIM
/// every parameter within 3 standard errors; and their closed-loop force error is below
/// IDIM-LS's. Measured (seeds 1-3): LS m at -6.4 to -6.5 se of its own fit; IV and DIDIM m
/// within 1 se. IDIM-LS's derivative sensitivity (the fit repeated with the cutoff lowered)
/// moves its mass up, towards the truth, and with that shift in its standard errors the mass
/// is within 3 of them.
#[test]
fn idim_ls_is_biased_in_closed_loop_and_iv_and_didim_are_not() {
    for seed in 1..=3 {
        let plain = identify_with(AxisMethod::IdimLs, 5e-7, seed, false);
        let z = (plain.estimates["m"] - TRUTH[0].1) / plain.stderr["m"];
        let ls = identify(AxisMethod::IdimLs, 5e-7, seed);
        let z_widened = (ls.estimates["m"] - TRUTH[0].1) / ls.stderr["m"];
        eprintln!(
            "seed {seed}: IDIM-LS m = {:.4} ({z:+.1} se of its fit, {z_widened:+.1} se widened)",
            ls.estimates["m"]
        );
        assert!(z < -5.0, "seed {seed}: LS mass {z} se");
        assert_eq!(ls.estimates, plain.estimates);
        let shift = ls.derivative_sensitivity.as_ref().unwrap().shift["m"];
        assert!(shift > 0.0, "seed {seed}: shift {shift}");
        assert!(z_widened.abs() < 3.0, "seed {seed}: widened {z_widened} se");
        for method in [AxisMethod::IdimIv, AxisMethod::Didim] {
            let r = identify(method, 5e-7, seed);
            assert_eq!(r.converged, Some(true), "{method:?}");
            assert!(
                r.iterations.len() <= 10,
                "{method:?}: {}",
                r.iterations.len()
            );
            for (name, truth) in TRUTH {
                let (v, se) = (r.estimates[name], r.stderr[name]);
                eprintln!(
                    "seed {seed}: {:?} {name} = {v:.4} +- {se:.4} ({:+.2} se)",
                    method,
                    (v - truth) / se
                );
                // The mass, which the loop biases, within 2 standard errors for both; DIDIM's
                // every parameter within 3. IDIM-IV keeps the preprocessing's own bias of the
                // friction (f_v -0.15 %, f_c +0.14 % on noise-free data, shared with IDIM-LS),
                // which at this noise is 1-4 of its standard errors: within 0.5 %.
                let k = if name == "m" { 2.0 } else { 3.0 };
                if name == "m" || method == AxisMethod::Didim {
                    assert!((v - truth).abs() < k * se, "{method:?} {name}: {v} +- {se}");
                }
                assert!(
                    (v - truth).abs() < 5e-3 * truth.abs(),
                    "{method:?} {name}: {v}"
                );
            }
            let (cl, cl_ls) = (&r.closed_loop[0], &ls.closed_loop[0]);
            assert!(
                cl.rms_force <= cl_ls.rms_force,
                "{method:?}: {cl:?} vs {cl_ls:?}"
            );
        }
    }
}

/// On noise-free data DIDIM, an output error on the force, recovers the truth to 0.04 %
/// (0.022 % measured): the generator's smooth Coulomb friction (tanh over 1e-5 m/s) is what is
/// left.
#[test]
fn didim_recovers_noise_free_parameters() {
    let r = identify(AxisMethod::Didim, 0.0, 0);
    assert_eq!(r.converged, Some(true), "{} iterations", r.iterations.len());
    for (name, truth) in TRUTH {
        let v = r.estimates[name];
        assert!(
            (v - truth).abs() < 4e-4 * truth.abs(),
            "{name}: {v} vs {truth}"
        );
    }
}

/// IDIM-IV and DIDIM without a controller, or on a record without its reference, say so.
#[test]
fn closed_loop_methods_need_a_controller_and_a_reference() {
    let (t, q_ref) = reference();
    let (q, u) = generate(&t[..3000], &q_ref[..3000], 0.0, 0);
    let mut rec = AxisRecord {
        name: "synthetic",
        t: &t[..3000],
        q: &q,
        u: &u,
        q_ref: Some(&q_ref[..3000]),
        others: vec![],
    };
    let mut opts = AxisIdentifyOptions {
        method: AxisMethod::Didim,
        ..AxisIdentifyOptions::default()
    };
    let err = identify_axis_with(&[rec.clone()], &benchmark_effects(), &opts).unwrap_err();
    assert!(err.to_string().contains("controller"), "{err}");
    opts.controller = Some(Controller::emps());
    rec.q_ref = None;
    let err = identify_axis_with(&[rec], &benchmark_effects(), &opts).unwrap_err();
    assert!(err.to_string().contains("q_ref"), "{err}");
}

/// The diagnosis with the controller known: on the synthetic closed loop the three methods'
/// masses disagree (least squares is biased by the loop), so the diagnosis chooses a
/// closed-loop method, and every rung carries its closed-loop errors.
#[test]
fn the_diagnosis_chooses_a_closed_loop_method_when_least_squares_is_biased() {
    use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions};
    let (t, q_ref) = reference();
    let (q, u) = generate(&t, &q_ref, 5e-7, 1);
    let rec = synthetic(&t, &q, &u, &q_ref);
    let opts = AxisDiagnoseOptions {
        idim: held_force(),
        controller: Some(exact_reading()),
        ..AxisDiagnoseOptions::default()
    };
    let (report, curves) = diagnose_axis(&[rec], None, &opts).unwrap();
    eprintln!("{}", report.summary);
    let section = report.closed_loop.as_ref().unwrap();
    assert!(!section.estimates_agree);
    assert!(
        ["idim-iv", "didim"].contains(&section.chosen),
        "{}",
        section.chosen
    );
    assert!(report.ladder.iter().all(|r| r.closed_loop.is_some()));
    let last = report.ladder.last().unwrap().closed_loop.as_ref().unwrap();
    let first = report.ladder[0].closed_loop.as_ref().unwrap();
    assert!(last.heldout_rms_force() < first.heldout_rms_force());
    assert_eq!(curves.closed_loop_t.len(), 1);
    assert_eq!(
        curves.closed_loop_t[0].len(),
        curves.closed_loop_force_final[0].len()
    );
}

/// The error bars of the three methods over seeds and noise levels (run by hand, printed as a
/// table; docs/guide-cli.md quotes it): the share of parameters within 2 and 3 standard errors
/// of the truth, and the median |error| in standard errors.
///
/// `cargo test --release --test axis_closed_loop_id -- --ignored --nocapture coverage`
#[test]
#[ignore]
fn coverage_over_seeds() {
    let seeds: u64 = std::env::var("SC_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    println!("| sensor noise | method | within 2 se | within 3 se | median |z| | worst |z| | mass bias (%) | spread / stderr (m, f_v, f_c, f_0) |");
    println!("|---|---|---|---|---|---|---|---|");
    for sigma in [2e-7, 5e-7, 2e-6] {
        for method in [AxisMethod::IdimLs, AxisMethod::IdimIv, AxisMethod::Didim] {
            let mut z = Vec::new();
            let mut bias = 0.0;
            let (mut est, mut se) = (vec![Vec::new(); 4], vec![0.0; 4]);
            for seed in 1..=seeds {
                let r = identify(method, sigma, 100 + seed);
                for (i, (name, truth)) in TRUTH.iter().enumerate() {
                    z.push(((r.estimates[*name] - truth) / r.stderr[*name]).abs());
                    est[i].push(r.estimates[*name]);
                    se[i] += r.stderr[*name] / seeds as f64;
                }
                bias += (r.estimates["m"] - TRUTH[0].1) / TRUTH[0].1 * 100.0 / seeds as f64;
            }
            // The spread over seeds against the mean reported standard error, per parameter.
            let spread: Vec<String> = est
                .iter()
                .zip(&se)
                .map(|(v, s)| {
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    let var =
                        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
                    format!("{:.2}", var.sqrt() / s)
                })
                .collect();
            let n = z.len() as f64;
            let within = |k: f64| z.iter().filter(|v| **v <= k).count() as f64 / n * 100.0;
            let mut sorted = z.clone();
            sorted.sort_by(f64::total_cmp);
            println!(
                "| {sigma:e} m | {} | {:.0} % | {:.0} % | {:.2} | {:.1} | {bias:+.2} | {} |",
                method.name(),
                within(2.0),
                within(3.0),
                sorted[sorted.len() / 2],
                sorted[sorted.len() - 1],
                spread.join(", ")
            );
        }
    }
}

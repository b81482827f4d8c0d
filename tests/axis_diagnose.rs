//! Hidden-effect tests of the axis diagnosis: generated records with a known effect (or none,
//! or a disturbance outside the catalogue), measured like a real axis (encoder quantisation,
//! noise on the force), and the diagnosis must find exactly what was hidden.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::{
    simulate_axis, AsymmetricFriction, AxisModel, AxisParams, CoulombFriction, OffsetForce,
    PositionRipple, ViscousFriction,
};
use sc_core::diagnose::Verdict;
use sc_core::{Input, SimOptions};

const T_END: f64 = 20.0;

/// A record of `params` driven by a multisine force (plus `disturbance(t)` acting on the axis
/// but not in the recorded force), at 1 kHz: q quantised to 1 um, force noise 0.5 N. The
/// force is held over each 1 ms sample, as a digital controller applies it.
fn record(
    params: &AxisParams,
    seed: u64,
    disturbance: impl Fn(f64) -> f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    record_held(params, seed, disturbance, 1e-3)
}

/// [`record`] with the applied force held over `hold` s (1 ms: as recorded; shorter: a force
/// that changes within the sample period, recorded at the sample instants).
fn record_held(
    params: &AxisParams,
    seed: u64,
    disturbance: impl Fn(f64) -> f64,
    hold: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    record_measured(params, seed, disturbance, hold, 1e-6)
}

/// [`record_held`] with q quantised to `quantum` m.
fn record_measured(
    params: &AxisParams,
    seed: u64,
    disturbance: impl Fn(f64) -> f64,
    hold: f64,
    quantum: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let drive = Input::parse("multisine:amp=150,freqs=0.2;0.45;0.9;1.7;3.1", T_END).unwrap();
    let times: Vec<f64> = (0..=(T_END * 1000.0) as usize)
        .map(|k| k as f64 * 1e-3)
        .collect();
    let steps: Vec<f64> = (0..=(T_END / hold).round() as usize)
        .map(|k| k as f64 * hold)
        .collect();
    let total = Input::Csv {
        file: "drive + disturbance".into(),
        t: steps.clone(),
        iq: steps
            .iter()
            .map(|t| drive.iq(*t) + disturbance(*t))
            .collect(),
    };
    let model = AxisModel::new(params).unwrap();
    let opts = SimOptions {
        t_end: T_END,
        dt: 1e-3,
        ..SimOptions::default()
    };
    let sim = simulate_axis(&model, &total, &opts).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Box-Muller normal deviates, sigma 0.5 N.
    let mut noise = move || {
        let (a, b): (f64, f64) = (rng.random_range(1e-300..1.0), rng.random_range(0.0..1.0));
        0.5 * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let q = sim
        .q
        .iter()
        .map(|q| (q / quantum).round() * quantum)
        .collect();
    let u = times.iter().map(|t| drive.iq(*t) + noise()).collect();
    (times, q, u)
}

fn diagnose(params: &AxisParams, disturbance: impl Fn(f64) -> f64) -> AxisReport {
    diagnose_record(
        record(params, 7, disturbance),
        &AxisDiagnoseOptions::default(),
    )
}

/// A generated record `(t, q, u)` as the diagnosis and identification read it.
fn generated<'a>(t: &'a [f64], q: &'a [f64], u: &'a [f64]) -> AxisRecord<'a> {
    AxisRecord {
        name: "generated",
        t,
        q,
        u,
        q_ref: None,
        others: vec![],
    }
}

/// The diagnosis of one generated record `(t, q, u)` (its summary printed).
fn diagnose_record(
    (t, q, u): (Vec<f64>, Vec<f64>, Vec<f64>),
    opts: &AxisDiagnoseOptions,
) -> AxisReport {
    let (report, _) = diagnose_axis(&[generated(&t, &q, &u)], None, opts).unwrap();
    eprintln!("{}", report.summary);
    report
}

fn base() -> AxisParams {
    AxisParams::inertia_only(20.0)
}

fn with_friction() -> AxisParams {
    let mut p = base();
    p.effects.viscous_friction = Some(ViscousFriction { f_v: 60.0 });
    p.effects.coulomb_friction = Some(CoulombFriction { f_c: 12.0 });
    p
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn null_axis_is_no_significant_effect() {
    let r = diagnose(&base(), |_| 0.0);
    assert_eq!(r.verdict, Verdict::NoSignificantEffect, "{}", r.summary);
    assert!(r.effects.is_empty());
    assert!(rel(r.parameters.mechanism.m, 20.0) < 0.01);
}

#[test]
fn viscous_and_coulomb_are_found_and_sized() {
    let r = diagnose(&with_friction(), |_| 0.0);
    assert_eq!(r.verdict, Verdict::EffectsFound, "{}", r.summary);
    let mut found = r.effects.clone();
    found.sort();
    assert_eq!(found, ["coulomb_friction", "viscous_friction"]);
    let fx = r.parameters.effects;
    assert!(rel(fx.viscous_friction.unwrap().f_v, 60.0) < 0.02);
    assert!(rel(fx.coulomb_friction.unwrap().f_c, 12.0) < 0.05);
    // Each rung predicts the held-out force and simulated velocity better.
    for w in r.ladder.windows(2) {
        assert!(w[1].heldout_rms_force < w[0].heldout_rms_force);
        assert!(w[1].heldout_rms_velocity.unwrap() < w[0].heldout_rms_velocity.unwrap());
    }
}

#[test]
fn offset_is_found() {
    let mut p = with_friction();
    p.effects.offset_force = Some(OffsetForce { f_0: -4.0 });
    let r = diagnose(&p, |_| 0.0);
    assert!(r.effects.contains(&"offset_force"), "{}", r.summary);
    assert!(!r.effects.contains(&"asymmetric_friction"), "{}", r.summary);
    assert!((r.parameters.effects.offset_force.unwrap().f_0 + 4.0).abs() < 0.4);
}

#[test]
fn asymmetric_viscous_friction_is_kept_only_when_there_and_takes_no_offset_along() {
    let mut p = with_friction();
    p.effects.asymmetric_friction = Some(AsymmetricFriction {
        f_c_pos: 0.0,
        f_c_neg: 0.0,
        f_v_pos: 15.0,
        f_v_neg: -15.0,
    });
    let r = diagnose(&p, |_| 0.0);
    assert!(r.effects.contains(&"asymmetric_friction"), "{}", r.summary);
    // On this record an offset pays before the asymmetry is tried (it takes part of it); the
    // backward step drops it once the asymmetry is in, so no offset is reported.
    assert!(!r.effects.contains(&"offset_force"), "{}", r.summary);
    assert!(r.parameters.effects.offset_force.is_none());
    let a = r.parameters.effects.asymmetric_friction.unwrap();
    assert!(
        rel(a.f_v_pos, 75.0) < 0.03 && rel(a.f_v_neg, 45.0) < 0.03,
        "{a:?}"
    );
    // and the symmetric axis does not get it
    let r = diagnose(&with_friction(), |_| 0.0);
    assert!(!r.effects.contains(&"asymmetric_friction"), "{}", r.summary);
}

#[test]
fn position_ripple_is_found_with_its_period() {
    let mut p = with_friction();
    p.effects.position_ripple = Some(PositionRipple {
        a: 6.0,
        period: 0.02,
        psi: 0.4,
    });
    let r = diagnose(&p, |_| 0.0);
    assert!(r.effects.contains(&"position_ripple"), "{}", r.summary);
    let e = r.parameters.effects.position_ripple.unwrap();
    assert!(rel(e.period, 0.02) < 0.02 && rel(e.a, 6.0) < 0.1, "{e:?}");
    // The components, within 3 of standard errors that carry the period's uncertainty.
    let last = r.ladder.last().unwrap();
    for (name, truth) in [
        ("a_cos_psi", 6.0 * 0.4f64.cos()),
        ("a_sin_psi", 6.0 * 0.4f64.sin()),
    ] {
        let (v, se) = (last.estimates[name], last.stderr[name]);
        eprintln!(
            "{name} = {v:.4} ± {se:.4} (truth {truth:.4}); period {}",
            e.period
        );
        assert!(
            (v - truth).abs() <= 3.0 * se,
            "{name}: {v} ± {se}, truth {truth}"
        );
    }
}

#[test]
fn force_pulses_outside_the_catalogue_are_unexplained() {
    // 8 N pulses of 30 ms every 0.7 s, in the last 30 % (the held-out part) as everywhere.
    let pulses = |t: f64| if (t % 0.7) < 0.03 { 8.0 } else { 0.0 };
    let r = diagnose(&with_friction(), pulses);
    assert_eq!(r.verdict, Verdict::UnexplainedResidual, "{}", r.summary);
}

#[test]
fn an_axis_that_never_moves_is_an_error_not_a_fit() {
    let t: Vec<f64> = (0..2000).map(|k| k as f64 * 1e-3).collect();
    let q = vec![0.0; t.len()];
    let u = vec![3.0; t.len()];
    let rec = AxisRecord {
        name: "stuck.csv",
        t: &t,
        q: &q,
        u: &u,
        q_ref: None,
        others: vec![],
    };
    let err = diagnose_axis(&[rec], None, &AxisDiagnoseOptions::default()).unwrap_err();
    assert!(err.to_string().contains("never moves"), "{err}");
}

/// The force's timing: a force held over each sample is recognised (the report's
/// `force_timing` says the held reading pays) and `held_force` then sizes viscous friction
/// better; a force that changes within the sample period is not taken for a held one. Where
/// the held reading pays, the final model's error bars include the shift between the two
/// readings' estimates, so the as-recorded mass and friction, biased by the half-sample lag
/// beyond their own fit's error bars, are covered.
#[test]
fn a_held_force_is_recognised_and_a_smooth_one_is_not() {
    let run = |hold: f64, held_force: bool| {
        let mut opts = AxisDiagnoseOptions::default();
        opts.idim.held_force = held_force;
        diagnose_record(record_held(&with_friction(), 7, |_| 0.0, hold), &opts)
    };
    let held = run(1e-3, false);
    let timing = held.force_timing.as_ref().unwrap();
    assert!(timing.held_pays, "{}", held.summary);
    assert!(timing.heldout_rms_force_held < timing.heldout_rms_force_as_recorded);
    let last = held.ladder.last().unwrap();
    assert_eq!(
        timing.shift.keys().collect::<Vec<_>>(),
        last.estimates.keys().collect::<Vec<_>>()
    );
    for (name, truth) in [("m", 20.0), ("f_v", 60.0), ("f_c", 12.0)] {
        let (v, se, d) = (last.estimates[name], last.stderr[name], timing.shift[name]);
        let own = (se * se - d * d).sqrt();
        eprintln!("{name} = {v:.4} ± {own:.4} (fit) ± {se:.4} (with the timing shift {d:+.4})");
        assert!((v - truth).abs() <= 3.0 * se, "{name}: {v} ± {se}");
        // The shift points towards the truth.
        assert!(
            (v + d - truth).abs() < (v - truth).abs(),
            "{name}: {v} {d:+}"
        );
        let finding = held.findings.iter().find_map(|f| f.stderr.get(name));
        if let Some(f) = finding {
            assert_eq!(*f, se, "{name}: the finding's stderr is the widened one");
        }
    }
    let f_v = |r: &AxisReport| r.parameters.effects.viscous_friction.unwrap().f_v;
    let aligned = run(1e-3, true);
    assert!(aligned.force_timing.is_none());
    let prep = aligned.data.preprocessing.as_ref().unwrap();
    assert!(prep.force_alignment.starts_with("held"));
    assert!(
        rel(f_v(&aligned), 60.0) < 0.5 * rel(f_v(&held), 60.0),
        "f_v {} aligned, {} as recorded",
        f_v(&aligned),
        f_v(&held)
    );
    let smooth = run(1e-4, false);
    assert!(
        !smooth.force_timing.as_ref().unwrap().held_pays,
        "{}",
        smooth.summary
    );
    assert!(smooth.force_timing.as_ref().unwrap().shift.is_empty());
}

/// Both mechanism kinds write one report schema: the same top-level keys with the same
/// meaning (`mechanism`, `verdict`, `baseline` and `extended` with their `parameters`, ordered
/// `findings` with `effect`, `parameters`, `stderr`, `gain`, `confounded_with` and
/// `ranked_by`, `residual`, `candidates`), and the axis findings agree with its ladder.
#[test]
fn both_kinds_write_one_report_schema() {
    let axis = diagnose(&with_friction(), |_| 0.0);
    let crank = sc_core::diagnose::diagnose(
        &[(
            "generated".into(),
            sc_workspace_tests::Generated {
                effects: r#"{"crank_viscous_damping": {"c_d": 3.145e-4}}"#,
                input: "const:0.4",
                t_end: 4.0,
                dt: 0.02,
                counts_per_rev: Some(4096),
                theta_noise: 0.0,
                omega_noise: Some(0.01),
                seed: 1,
            }
            .trace(),
        )],
        &[],
        &sc_core::Params::paper(),
        &sc_core::diagnose::DiagnoseOptions::new(0),
    )
    .unwrap()
    .0;
    let (a, c) = (
        serde_json::to_value(&axis).unwrap(),
        serde_json::to_value(&crank).unwrap(),
    );
    assert_eq!(a["mechanism"], "axis");
    assert_eq!(c["mechanism"], "slider_crank");
    for r in [&a, &c] {
        for key in [
            "verdict",
            "summary",
            "baseline",
            "findings",
            "extended",
            "residual",
            "candidates",
            "data",
            "notes",
            "elapsed_s",
        ] {
            assert!(r.get(key).is_some(), "{} lacks {key}", r["mechanism"]);
        }
        assert!(r["baseline"]["parameters"].is_object());
        assert!(r["extended"]["parameters"]["effects"].is_object());
        let findings = r["findings"].as_array().unwrap();
        assert!(!findings.is_empty(), "{}", r["summary"]);
        for f in findings {
            for key in [
                "effect",
                "parameters",
                "stderr",
                "gain",
                "confounded_with",
                "ranked_by",
            ] {
                assert!(
                    f.get(key).is_some(),
                    "a {} finding lacks {key}",
                    r["mechanism"]
                );
            }
            // a finding's parameters are its effect's in the extended model
            let e = f["effect"].as_str().unwrap();
            let ext = &r["extended"]["parameters"]["effects"][e];
            for (k, v) in f["parameters"].as_object().unwrap() {
                assert_eq!(&ext[k], v, "{e}.{k}");
            }
            assert!(f["gain"]["delta_bic"].as_f64().unwrap() < -10.0);
        }
    }
    // The axis findings follow the ladder: the effects in the order added, each rung's
    // held-out force figures, stderr by coefficient name.
    let names: Vec<&str> = axis.findings.iter().map(|f| f.effect).collect();
    assert_eq!(names, axis.effects);
    for f in &axis.findings {
        let k = axis
            .ladder
            .iter()
            .position(|r| r.added == Some(f.effect))
            .unwrap();
        assert_eq!(
            f.gain.heldout_rms_force_after,
            axis.ladder[k].heldout_rms_force
        );
        assert_eq!(
            f.gain.heldout_rms_force_before,
            axis.ladder[k - 1].heldout_rms_force
        );
        assert!(f.gain.heldout_rms_force_after < f.gain.heldout_rms_force_before);
    }
    let f_v = &axis.findings[names.iter().position(|e| *e == "viscous_friction").unwrap()];
    assert!(f_v.stderr["f_v"] > 0.0 && f_v.stderr["f_v"] < 0.05 * f_v.parameters["f_v"]);
    assert_eq!(
        serde_json::to_value(&axis.baseline.parameters).unwrap(),
        serde_json::to_value(&axis.ladder[0].parameters).unwrap()
    );
    assert_eq!(c["residual"], c["extended"]["residual_tests"]);
}

/// The errors in the variables of IDIM-LS: a 10 um encoder's quantisation, differentiated
/// twice, biases the mass low by several of the fit's own standard errors (the force is held
/// 0.1 ms, so no half-sample lag adds to it). The derivative sensitivity (the fit repeated
/// with the cutoff lowered 1.5 times) moves the mass up, towards the truth, and its shift in
/// the standard errors covers the bias, in identification and in the diagnosis alike. On a
/// 1 um encoder the shift is small and the error bars stay near the fit's own.
#[test]
fn a_quantised_encoder_biases_the_mass_and_the_error_bars_say_so() {
    use sc_core::axis::identify::{identify_axis_with, AxisIdentifyOptions};
    let truth = with_friction();
    let effects: Vec<String> = ["viscous_friction", "coulomb_friction"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let identify = |quantum: f64, sensitivity: bool| {
        let (t, q, u) = record_measured(&truth, 11, |_| 0.0, 1e-4, quantum);
        let opts = AxisIdentifyOptions {
            derivative_sensitivity: sensitivity,
            ..AxisIdentifyOptions::default()
        };
        identify_axis_with(&[generated(&t, &q, &u)], &effects, &opts).unwrap()
    };
    let z =
        |r: &sc_core::axis::identify::AxisIdentification| (r.estimates["m"] - 20.0) / r.stderr["m"];

    let plain = identify(1e-5, false);
    assert!(plain.derivative_sensitivity.is_none());
    assert!(z(&plain) < -3.0, "the bias shows: z = {}", z(&plain));
    let widened = identify(1e-5, true);
    assert_eq!(widened.estimates, plain.estimates);
    let sens = widened.derivative_sensitivity.as_ref().unwrap();
    assert!(
        (sens.alternate_cutoff_hz - 100.0 / 1.5).abs() < 1e-9,
        "{sens:?}"
    );
    let bias = plain.estimates["m"] - 20.0;
    // The lower cutoff differentiates less noise: the mass moves up by most of its bias.
    assert!(
        sens.shift["m"] > 0.5 * bias.abs(),
        "shift {} bias {bias}",
        sens.shift["m"]
    );
    assert!(z(&widened).abs() <= 3.0, "z = {}", z(&widened));
    assert!(widened
        .notes
        .iter()
        .any(|n| n.starts_with("derivative sensitivity")));
    eprintln!(
        "10 um: m = {:.4} ± {:.4} (z {:.1}) -> ± {:.4} (z {:.1}), shift {:+.4}",
        plain.estimates["m"],
        plain.stderr["m"],
        z(&plain),
        widened.stderr["m"],
        z(&widened),
        sens.shift["m"]
    );

    // A fine encoder: the error bars barely change.
    let (fine_plain, fine) = (identify(1e-6, false), identify(1e-6, true));
    assert!(z(&fine).abs() <= 3.0, "z = {}", z(&fine));
    eprintln!(
        "1 um: m = {:.4} ± {:.4} (z {:.1}) -> ± {:.4} (z {:.1})",
        fine.estimates["m"],
        fine_plain.stderr["m"],
        z(&fine_plain),
        fine.stderr["m"],
        z(&fine)
    );
    assert!(
        fine.stderr["m"] < 2.0 * fine_plain.stderr["m"],
        "{} {}",
        fine.stderr["m"],
        fine_plain.stderr["m"]
    );

    // The diagnosis reports the same shift and widens the final model's error bars.
    let report = diagnose_record(
        record_measured(&truth, 11, |_| 0.0, 1e-4, 1e-5),
        &AxisDiagnoseOptions::default(),
    );
    let last = report.ladder.last().unwrap();
    let sens = report.derivative_sensitivity.as_ref().unwrap();
    assert!(sens.shift["m"] > 0.0, "{sens:?}");
    assert!(
        (last.estimates["m"] - 20.0).abs() <= 3.0 * last.stderr["m"],
        "m = {} ± {}",
        last.estimates["m"],
        last.stderr["m"]
    );
}

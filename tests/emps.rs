//! The EMPS benchmark's real records (data/emps/, Janot, Gautier, Brunot 2019): the axis
//! diagnosis tells the story the benchmark documents, and the benchmark's reference model is
//! reproduced within 2 %.

use std::path::Path;

use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::AxisParams;
use sc_core::diagnose::Verdict;
use sc_core::trace::{AxisTrace, ReadOptions};

fn read(file: &str) -> (String, AxisTrace) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/emps")
        .join(file);
    let (trace, _) = AxisTrace::read_csv_file(&path, &ReadOptions::default()).unwrap();
    (file.to_string(), trace)
}

fn record((name, tr): &(String, AxisTrace)) -> AxisRecord<'_> {
    AxisRecord::of(name, tr)
}

fn run(validate: bool, known_force: Option<&str>) -> AxisReport {
    let est = read("emps_estimation.csv");
    let val = read("emps_validation_pulses.csv");
    let opts = AxisDiagnoseOptions {
        reference: Some(AxisParams::emps_reference()),
        known_force: known_force.map(String::from),
        ..AxisDiagnoseOptions::default()
    };
    let vals = [record(&val)];
    let (report, _) = diagnose_axis(&[record(&est)], validate.then_some(&vals[..]), &opts).unwrap();
    eprintln!("{}", report.summary);
    report
}

/// The benchmark's protocol: identify on the estimation record, judge on the validation record.
#[test]
fn emps_ladder_reference_and_pulses() {
    let report = run(true, None);
    // The reference model, within 2 % of each published value, with standard errors.
    let b = report.reference.as_ref().unwrap();
    assert_eq!(b.parameters.len(), 4);
    for (k, c) in &b.parameters {
        assert!(c.difference_percent.abs() < 2.0, "{k}: {c:?}");
        assert!(c.stderr > 0.0 && c.stderr.is_finite() && c.stderr >= c.stderr_white);
    }
    // The ladder: viscous, Coulomb friction and the offset named in turn, then the viscous
    // asymmetry; each pays on the held-out record and lowers both the force and the
    // simulated-velocity error.
    let added: Vec<&str> = report.ladder.iter().filter_map(|r| r.added).collect();
    assert_eq!(
        &added[..3],
        ["viscous_friction", "coulomb_friction", "offset_force"]
    );
    for w in report.ladder.windows(2).filter(|w| w[1].added.is_some()) {
        assert!(w[1].delta_bic.unwrap() < -10.0);
        assert!(w[1].heldout_rms_force < w[0].heldout_rms_force);
        assert!(w[1].heldout_rms_velocity.unwrap() < w[0].heldout_rms_velocity.unwrap());
    }
    // Asymmetric friction was tried on top, and is kept only because it pays.
    assert!(report
        .candidates
        .iter()
        .any(|c| c.effect == "asymmetric_friction"));
    if let Some(r) = report
        .ladder
        .iter()
        .find(|r| r.added == Some("asymmetric_friction"))
    {
        assert!(r.delta_bic.unwrap() < -10.0);
        // It takes over the offset, which the backward step then drops: its return would
        // not pay, and the held-out force error stays within 1 %.
        let last = report.ladder.last().unwrap();
        assert_eq!(last.removed, Some("offset_force"), "{}", report.summary);
        assert!(last.delta_bic.unwrap() > -10.0 && last.delta_bic.unwrap() < 10.0);
        let before = &report.ladder[report.ladder.len() - 2];
        assert!(last.heldout_rms_force < 1.01 * before.heldout_rms_force);
        assert_eq!(
            report.effects,
            [
                "viscous_friction",
                "coulomb_friction",
                "asymmetric_friction"
            ]
        );
    }
    // The validation pulses: a localized residual, no catalogue effect, named by its column.
    assert_eq!(report.verdict, Verdict::UnexplainedResidual);
    let l = &report.residual.localized;
    assert!(
        l.localized && l.energy_fraction > 0.5 && l.time_fraction < 0.15,
        "{l:?}"
    );
    let c = &l.coincides_with[0];
    assert_eq!(c.column, "pulses");
    assert!(c.in_flagged * 10 >= c.changes * 9, "{c:?}");
    // The force's timing: read as held over each sample (the controller's zero-order hold),
    // the final model predicts the validation force markedly better.
    let timing = report.force_timing.as_ref().unwrap();
    assert!(timing.held_pays, "{}", report.summary);
    assert!(
        timing.heldout_rms_force_held < 0.7 * timing.heldout_rms_force_as_recorded,
        "{timing:?}"
    );
}

/// Held-out tail of the estimation record alone: the same effects, nothing unexplained.
#[test]
fn emps_estimation_alone() {
    let report = run(false, None);
    assert!(
        report
            .effects
            .starts_with(&["viscous_friction", "coulomb_friction"]),
        "{:?}",
        report.effects
    );
    assert!(!report.residual.localized.localized);
    let b = report.reference.as_ref().unwrap();
    for (k, c) in &b.parameters {
        assert!(c.difference_percent.abs() < 5.0, "{k}: {c:?}");
    }
}

/// The pulses as a known force: the report says what they do to the residual.
#[test]
fn emps_pulses_as_a_known_force() {
    let without = run(true, None);
    let with = run(true, Some("pulses"));
    assert_eq!(with.data.known_force.as_deref(), Some("pulses"));
    assert!(with
        .notes
        .iter()
        .any(|n| n.contains("emps_estimation.csv") && n.contains("pulses")));
    // The column enters the force balance, and the report compares the final model's held-out
    // error with it and without it. (On EMPS a steady force on the cart does not explain the
    // residual: the pulses show as short transients at their edges.)
    let k = with.known_force.as_ref().unwrap();
    assert_eq!(k.column, "pulses");
    assert!((k.heldout_rms_force_with - with.residual.heldout_rms_force).abs() < 1e-12);
    assert!((k.heldout_rms_force_without - without.residual.heldout_rms_force).abs() < 1e-12);
    assert_eq!(k.effects_without, without.effects);
    // A steady force on the cart makes the prediction worse, and the report says so.
    assert!(
        k.heldout_rms_force_with > k.heldout_rms_force_without,
        "{k:?}"
    );
    assert!(with.summary.contains("does not explain"));
    assert!(with.summary.contains("Known force `pulses`"));
    assert!(without.known_force.is_none());
}

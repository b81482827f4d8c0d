//! The crank-angle encoder's zero (`Params::theta_offset`, docs/physics.md "The encoder's
//! zero"): the dynamics run in the mechanical angle, the encoder reads it plus the offset.
//! `simulate` writes the reading, identification subtracts a known offset, and the diagnosis
//! estimates it with every model: a misplaced zero is measured, not mistaken for an effect,
//! and the half count of an encoder that rounds down, hidden by noise, no longer passes for
//! a damping.

use sc_core::diagnose::{diagnose, DiagnoseOptions, Report, Verdict};
use sc_core::identify::varpro::VarproOptions;
use sc_core::identify::{identify, values_of, EquationData, FreeSet, Method};
use sc_core::{Params, Trace};
use sc_workspace_tests::{paper_trace, Generated};
use std::f64::consts::TAU;

fn with_offset(offset: f64) -> Params {
    Params {
        theta_offset: offset,
        ..Params::paper()
    }
}

#[test]
fn simulate_writes_the_reading_and_runs_the_mechanics() {
    let plain = paper_trace(&Params::paper());
    let read = paper_trace(&with_offset(0.3));
    assert_eq!(plain.len(), read.len());
    for i in 0..plain.len() {
        assert_eq!(read.theta[i], plain.theta[i] + 0.3, "sample {i}");
    }
    // The motion itself is the same bits: the offset only changes what the encoder says.
    assert_eq!(read.omega, plain.omega);
    assert_eq!(read.alpha, plain.alpha);
    assert_eq!(read.x_b, plain.x_b);
    assert_eq!(read.v_b, plain.v_b);
}

#[test]
fn params_json_carries_the_zero_only_when_set() {
    let json = with_offset(-0.01).to_json_pretty();
    assert!(json.contains("\"theta_offset\": -0.01"), "{json}");
    assert_eq!(Params::from_json_str(&json).unwrap().theta_offset, -0.01);
    assert!(!Params::paper().to_json_pretty().contains("theta_offset"));
    let bad = with_offset(4.0).validate().unwrap_err().to_string();
    assert!(bad.contains("theta_offset"), "{bad}");
}

/// A known zero is subtracted before the equation error: with it the masses and the geometry
/// come back to 1e-6; taken as 0, the same 0.3 rad leaves every mass percents off.
#[test]
fn identification_subtracts_a_known_zero() {
    let truth = with_offset(0.3);
    let tr = paper_trace(&truth);
    let free = FreeSet::paper(false);
    let worst = |template: &Params| {
        let data = EquationData::new(&[("paper", &tr)], template).unwrap();
        let fit = identify(
            &data,
            &free,
            &Method::Varpro(VarproOptions::default()),
            |_| true,
        )
        .unwrap();
        assert_eq!(fit.params.theta_offset, template.theta_offset);
        let t = values_of(&truth);
        fit.free
            .iter()
            .zip(&fit.estimate)
            .map(|(p, e)| (e - t[p.index()]).abs() / t[p.index()])
            .fold(0.0, f64::max)
    };
    let known = worst(&truth);
    let ignored = worst(&Params::paper());
    assert!(known < 1e-6, "with the zero known: worst error {known:.2e}");
    assert!(
        ignored > 1e-2,
        "with the zero taken as 0: worst error {ignored:.2e}"
    );
}

fn run(trace: Trace) -> Report {
    diagnose(
        &[("generated".into(), trace)],
        &[],
        &Params::paper(),
        &DiagnoseOptions::new(0),
    )
    .expect("diagnose runs")
    .0
}

/// An encoder homed 13 counts off the dead centre (a 4096-count lattice, still visible, so
/// the reader centres the counts): nothing is hidden, and the diagnosis says so, with the zero
/// measured.
#[test]
fn a_misplaced_zero_is_measured_not_named() {
    let q = TAU / 4096.0;
    let mut tr = Generated {
        effects: "{}",
        input: "multisine:amp=1.2,freqs=0.5;1;2;4,offset=0.2",
        t_end: 2.0,
        dt: 1e-3,
        counts_per_rev: Some(4096),
        theta_noise: 0.0,
        omega_noise: Some(0.01),
        seed: 3,
    }
    .trace();
    tr.theta.iter_mut().for_each(|t| *t += 13.0 * q);
    let r = run(tr);
    assert_eq!(r.verdict, Verdict::NoSignificantEffect, "{}", r.summary);
    let z = r.encoder_zero.expect("refined");
    // The encoder rounds down and the reader takes each count's middle, so on average it
    // reads the crank plus the 13 counts.
    let truth = 13.0 * q;
    assert!(
        (z.theta_offset_rad - truth).abs() < 3.0 * z.stderr_rad,
        "zero {:.4e} +- {:.1e} against {truth:.4e}",
        z.theta_offset_rad,
        z.stderr_rad
    );
    assert!(z.stderr_rad < 0.1 * truth, "{z:?}");
    assert_eq!(r.extended.parameters.theta_offset, z.theta_offset_rad);
    assert!(r.summary.contains("encoder_zero"), "{}", r.summary);
}

/// The sweep's case that the zero fixed (docs/diagnose-accuracy.md, session 21): an encoder
/// that rounds down to 4096 counts under 1 mrad of noise, which hides its lattice, reads half
/// a count low; a torque-constant error hidden under current steps. Without the zero the
/// diagnosis added a damping that is not there and the torque constant came out 56 % high.
#[test]
fn the_hidden_half_count_is_not_taken_for_a_damping() {
    let q = TAU / 4096.0;
    let r = run(Generated {
        effects: r#"{"torque_constant_error": {"eps": 0.05}}"#,
        input: "steps:t=0;0.5;1;1.5,v=0.2;0.5;0.3;0.6",
        t_end: 2.0,
        dt: 1e-3,
        counts_per_rev: Some(4096),
        theta_noise: 1e-3,
        omega_noise: Some(0.01),
        seed: 5601,
    }
    .trace());
    let ids: Vec<&str> = r.findings.iter().map(|f| f.effect.as_str()).collect();
    assert_eq!(ids, ["torque_constant_error"], "{}", r.summary);
    let f = &r.findings[0];
    let (eps, se) = (f.parameters["eps"], f.stderr["eps"]);
    assert!((eps - 0.05).abs() < 3.0 * se, "eps {eps} +- {se:.1e}");
    let z = r.encoder_zero.expect("refined");
    assert!(
        (z.theta_offset_rad + 0.5 * q).abs() < 3.0 * z.stderr_rad,
        "zero {:.3e} +- {:.1e} against {:.3e}",
        z.theta_offset_rad,
        z.stderr_rad,
        -0.5 * q
    );
}

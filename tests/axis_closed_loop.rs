//! Closed-loop EMPS (issue 17): the benchmark's controller reproduces the logged force from the
//! logged positions, the published model under that controller follows the records, and
//! IDIM-LS, IDIM-IV and DIDIM agree on them.

use std::path::Path;

use sc_core::axis::closed_loop_id::AxisMethod;
use sc_core::axis::controller::ControlLaw;
use sc_core::axis::diagnose::AxisRecord;
use sc_core::axis::identify::{identify_axis_with, AxisIdentifyOptions};
use sc_core::axis::{simulate_closed_loop, AxisModel, AxisParams, ClosedLoopOptions, Controller};
use sc_core::trace::{AxisTrace, ReadOptions};

fn read(file: &str) -> AxisTrace {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/emps")
        .join(file);
    AxisTrace::read_csv_file(&path, &ReadOptions::default())
        .unwrap()
        .0
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

fn pulses(tr: &AxisTrace) -> Option<&[f64]> {
    tr.others
        .iter()
        .find(|(n, _)| n == "pulses")
        .map(|(_, v)| v.as_slice())
}

/// The controller law fed the logged q and q_ref, plus the pulses as volts at the drive.
fn law_force(tr: &AxisTrace, ctrl: &Controller, with_pulses: bool) -> Vec<f64> {
    let q_ref = tr.q_ref.as_ref().unwrap();
    let dt = (tr.t[tr.t.len() - 1] - tr.t[0]) / (tr.t.len() - 1) as f64;
    let mut law = ControlLaw::new(ctrl, dt);
    let added = pulses(tr).filter(|_| with_pulses);
    (0..tr.t.len())
        .map(|k| law.force(q_ref[k], tr.q[k]) + added.map_or(0.0, |p| ctrl.gain * p[k]))
        .collect()
}

/// The controller law, fed the logged q and q_ref, gives the logged force. On the estimation
/// record a two-sample velocity difference leaves 0.13 N RMS (0.24 % of the force) and one
/// sample 1.8 N. On the validation record the force includes the pulses as volts at the drive:
/// without them the law misses by over 100 N, with them by 1.8 N (the pulses act as 5.07 V
/// rather than 5: 178.3 N where the law adds 175.8).
#[test]
fn the_emps_controller_law_reproduces_the_logged_force() {
    let est = read("emps_estimation.csv");
    let scale = rms(&est.u, &vec![0.0; est.u.len()]);
    let two = rms(
        &law_force(&est, &Controller::emps(), true)[2..],
        &est.u[2..],
    );
    let one_tap = Controller {
        velocity_taps: 1,
        ..Controller::emps()
    };
    let one = rms(&law_force(&est, &one_tap, true)[2..], &est.u[2..]);
    eprintln!(
        "estimation: RMS law error {two:.4} N (2 taps), {one:.4} N (1 tap), force RMS {scale:.2} N"
    );
    assert!(two < 0.15 && two < 0.003 * scale, "{two}");
    assert!(one > 10.0 * two, "{one} vs {two}");

    let val = read("emps_validation_pulses.csv");
    let with = rms(
        &law_force(&val, &Controller::emps(), true)[2..],
        &val.u[2..],
    );
    let without = rms(
        &law_force(&val, &Controller::emps(), false)[2..],
        &val.u[2..],
    );
    eprintln!("validation: RMS law error {with:.4} N with the pulses, {without:.2} N without");
    assert!(with < 2.0, "{with}");
    assert!(without > 100.0, "{without}");
}

/// The published model (M, Fv, Fc, offset) in closed loop under the benchmark's controller,
/// driven by each record's reference (and the validation record's pulses), stays stable and
/// follows the measured position to within 5 µm RMS: under 1 % of the loop's own tracking
/// error (0.58 mm RMS). The simulated force is within 5 N RMS of the logged one (the force
/// itself is 54-58 N RMS). Each run starts from the record's first position, moving at its
/// first difference's speed. Measured: 1.62 µm / 2.47 N (estimation), 2.37 µm / 3.18 N
/// (validation).
#[test]
fn the_published_model_in_closed_loop_follows_the_records() {
    let model = AxisModel::new(&AxisParams::emps_reference()).unwrap();
    for file in ["emps_estimation.csv", "emps_validation_pulses.csv"] {
        let tr = read(file);
        let q_ref = tr.q_ref.as_ref().unwrap();
        let opts = ClosedLoopOptions {
            q0: tr.q[0],
            qd0: (tr.q[1] - tr.q[0]) / (tr.t[1] - tr.t[0]),
            added_drive: pulses(&tr),
            ..ClosedLoopOptions::default()
        };
        let run = simulate_closed_loop(&model, &Controller::emps(), &tr.t, q_ref, &opts).unwrap();
        let (e_q, e_u, track) = (rms(&run.q, &tr.q), rms(&run.u, &tr.u), rms(&tr.q, q_ref));
        let worst = run
            .q
            .iter()
            .zip(&tr.q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{file}: closed-loop RMS position error {e_q:.3e} m (max {worst:.3e}), force {e_u:.3} N; \
             the loop's tracking error {track:.3e} m"
        );
        assert!(e_q < 5e-6 && e_q < 0.01 * track, "{e_q}");
        assert!(worst < 1e-4, "{worst}");
        assert!(e_u < 5.0, "{e_u}");
    }
}

/// The three identification methods on the real estimation record, with the benchmark's
/// controller: IDIM-IV and DIDIM converge within a few iterations, every pair of estimates
/// agrees within 2 combined standard errors (at the EMPS encoder's resolution the loop does not
/// bias least squares measurably), and each estimate in closed loop on the validation record,
/// pulses included, misses the position by under 3 µm RMS and the force by under 4 N RMS.
/// Measured: LS m 95.107, IV 95.174, DIDIM 94.921 (stderr 0.52-0.53); validation 2.33-2.37 µm,
/// 3.12-3.19 N.
#[test]
fn the_three_methods_agree_on_emps() {
    let est = read("emps_estimation.csv");
    let val = read("emps_validation_pulses.csv");
    let effects: Vec<String> = ["viscous_friction", "coulomb_friction", "offset_force"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut results = Vec::new();
    for method in [AxisMethod::IdimLs, AxisMethod::IdimIv, AxisMethod::Didim] {
        let opts = AxisIdentifyOptions {
            method,
            controller: Some(Controller::emps()),
            ..AxisIdentifyOptions::default()
        };
        let r = identify_axis_with(&[AxisRecord::of("est", &est)], &effects, &opts).unwrap();
        if method != AxisMethod::IdimLs {
            assert_eq!(r.converged, Some(true), "{method:?}");
            assert!(r.iterations.len() <= 10, "{method:?}");
        }
        let model = AxisModel::new(&r.parameters).unwrap();
        let opts = ClosedLoopOptions {
            q0: val.q[0],
            qd0: (val.q[1] - val.q[0]) / (val.t[1] - val.t[0]),
            added_drive: pulses(&val),
            ..ClosedLoopOptions::default()
        };
        let q_ref = val.q_ref.as_ref().unwrap();
        let run = simulate_closed_loop(&model, &Controller::emps(), &val.t, q_ref, &opts).unwrap();
        let (e_q, e_u) = (rms(&run.q, &val.q), rms(&run.u, &val.u));
        eprintln!(
            "{method:?}: {:?} +- {:?}; validation {e_q:.3e} m, {e_u:.3} N",
            r.estimates, r.stderr
        );
        assert!(e_q < 3e-6 && e_u < 4.0, "{method:?}: {e_q} m, {e_u} N");
        results.push(r);
    }
    for (i, a) in results.iter().enumerate() {
        for b in &results[i + 1..] {
            for (k, va) in &a.estimates {
                let se = a.stderr[k].hypot(b.stderr[k]);
                assert!(
                    (va - b.estimates[k]).abs() < 2.0 * se,
                    "{k}: {} vs {}",
                    a.method,
                    b.method
                );
            }
        }
    }
}

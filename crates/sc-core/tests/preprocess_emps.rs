//! IDIM-LS on the real EMPS estimation record (A. Janot, M. Gautier, M. Brunot, "Data Set and
//! Reference Models of EMPS", Nonlinear System Identification Benchmarks, 2019; see
//! `data/emps/README.md`): `sc_core::preprocess::idim` with its defaults, then least squares of
//! the force on [qdd, qd, sign(qd), 1], must give the benchmark's published inverse model.

use nalgebra::{DMatrix, DVector};
use sc_core::preprocess::{idim, IdimOptions};

/// Published reference values: M (kg), Fv (N s/m), Fc (N), offset (N).
const PUBLISHED: [(&str, f64); 4] = [
    ("M", 95.1089),
    ("Fv", 203.5034),
    ("Fc", 20.3935),
    ("offset", -3.1648),
];

/// The same pipeline in scipy/numpy (`tests/fixtures/emps_idim_scipy.py`, scipy 1.17.1):
/// (trim in samples, [M, Fv, Fc, offset]).
const SCIPY: [(usize, [f64; 4]); 2] = [
    (
        100,
        [
            95.18142841771731,
            204.4242636010157,
            20.301877885890363,
            -3.175515211067818,
        ],
    ),
    (
        50,
        [
            95.18070085918146,
            204.26096538024797,
            20.32140083022366,
            -3.172837713190887,
        ],
    ),
];

/// Columns t, q, q_ref, force of the estimation record.
fn read_emps() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/emps/emps_estimation.csv"
    );
    let mut rd = csv::Reader::from_path(path).expect("open emps_estimation.csv");
    let header = rd.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (it, iq, iforce) = (col("t"), col("q"), col("force"));
    let (mut t, mut q, mut force) = (Vec::new(), Vec::new(), Vec::new());
    for rec in rd.records() {
        let rec = rec.unwrap();
        t.push(rec[it].parse().unwrap());
        q.push(rec[iq].parse().unwrap());
        force.push(rec[iforce].parse().unwrap());
    }
    (t, q, force)
}

/// Least squares of the prepared force on [qdd, qd, sign(qd), 1].
fn inverse_model(qdd: &[f64], qd: &[f64], force: &[f64]) -> Vec<f64> {
    let x = DMatrix::from_fn(qd.len(), 4, |i, j| match j {
        0 => qdd[i],
        1 => qd[i],
        2 => qd[i].signum(),
        _ => 1.0,
    });
    let y = DVector::from_column_slice(force);
    let p = x.svd(true, true).solve(&y, 1e-12).unwrap();
    p.iter().copied().collect()
}

#[test]
fn preprocess_emps_idim_ls_matches_the_published_model() {
    let (t, q, force) = read_emps();
    assert_eq!(t.len(), 24841);
    let p = idim(&t, &q, &force, &[], &IdimOptions::default()).unwrap();
    let r = &p.report;
    eprintln!("{}", serde_json::to_string(r).unwrap());
    // The documented practice: 4th order, 100 Hz, decimation 5 (the clock runs at 999.976 Hz).
    assert_eq!((r.order, r.cutoff_hz, r.decimate), (4, 100.0, 5));
    assert!((r.sample_rate_hz - 1000.0).abs() < 0.1);
    assert_eq!(r.trimmed_samples_each_end, 100);

    let est = inverse_model(&p.qdd, &p.qd, &p.u);
    for ((name, published), e) in PUBLISHED.iter().zip(&est) {
        let rel = (e - published) / published;
        eprintln!(
            "{name}: {e:.4} (published {published}, {:+.2} %)",
            100.0 * rel
        );
        assert!(rel.abs() < 0.02, "{name} = {e}, published {published}");
    }
}

#[test]
fn preprocess_emps_agrees_with_the_scipy_pipeline() {
    let (t, q, force) = read_emps();
    for (trim, reference) in SCIPY {
        // trim_s chosen to round to `trim` samples at the record's 1000.01 Hz.
        let opts = IdimOptions {
            trim_s: Some(trim as f64 * 1e-3),
            ..IdimOptions::default()
        };
        let p = idim(&t, &q, &force, &[], &opts).unwrap();
        assert_eq!(p.report.trimmed_samples_each_end, trim);
        let est = inverse_model(&p.qdd, &p.qd, &p.u);
        for ((name, _), (e, r)) in PUBLISHED.iter().zip(est.iter().zip(reference)) {
            assert!(
                ((e - r) / r).abs() < 1e-8,
                "trim {trim}, {name}: {e} vs scipy {r}"
            );
        }
    }
}

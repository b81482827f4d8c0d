//! The EMPS benchmark's real records (data/emps/, Janot, Gautier, Brunot 2019): the axis
//! diagnosis tells the story the benchmark documents, and the benchmark's reference model is
//! reproduced within 2 %.

use std::path::Path;

use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::diagnose::Verdict;

struct Rec {
    name: String,
    t: Vec<f64>,
    q: Vec<f64>,
    u: Vec<f64>,
    others: Vec<(String, Vec<f64>)>,
}

fn read(file: &str) -> Rec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/emps")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for row in lines {
        for (k, v) in row.split(',').enumerate() {
            cols[k].push(v.parse().unwrap());
        }
    }
    let col = |n: &str| cols[header.iter().position(|h| h == n).unwrap()].clone();
    Rec {
        name: file.into(),
        t: col("t"),
        q: col("q"),
        u: col("force"),
        others: header
            .iter()
            .filter(|h| !["t", "q", "q_ref", "force"].contains(&h.as_str()))
            .map(|h| (h.clone(), col(h)))
            .collect(),
    }
}

fn record(r: &Rec) -> AxisRecord<'_> {
    AxisRecord {
        name: &r.name,
        t: &r.t,
        q: &r.q,
        u: &r.u,
        others: r
            .others
            .iter()
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect(),
    }
}

#[test]
fn emps_ladder_reference_and_pulses() {
    let est = read("emps_estimation.csv");
    let val = read("emps_validation_pulses.csv");
    let (report, _) = diagnose_axis(
        &[record(&est)],
        Some(&[record(&val)]),
        &AxisDiagnoseOptions {
            reference: Some(sc_core::axis::AxisParams::emps_reference()),
            ..AxisDiagnoseOptions::default()
        },
    )
    .unwrap();
    eprintln!("{}", report.summary);
    eprintln!(
        "{}",
        serde_json::to_string_pretty(&report.residual.localized).unwrap()
    );
    let b = report.reference.as_ref().unwrap();
    for (k, c) in &b.parameters {
        assert!(c.difference_percent.abs() < 2.0, "{k}: {c:?}");
        assert!(c.stderr > 0.0 && c.stderr.is_finite());
    }
    assert!(
        report.effects.contains(&"viscous_friction")
            || report.effects.contains(&"asymmetric_friction")
    );
    assert!(report.effects.contains(&"offset_force"));
    assert_eq!(report.verdict, Verdict::UnexplainedResidual);
    assert!(report.residual.localized.localized);
}

//! The axis on the real EMPS records (docs/guide-cli.md#real-data-emps): the whole diagnosis (IDIM-LS
//! preprocessing of both records, the ladder over the axis catalogue, the open-loop velocity
//! simulation of every rung, the reference fit and the localization test), the same with the
//! benchmark's controller known (every rung also in closed loop, and the three identification
//! methods compared), the identification of the benchmark's model alone by IDIM-LS, IDIM-IV and
//! DIDIM, and one closed-loop simulation of the estimation record (24,841 samples).
//!
//! Run: `cargo bench -p sc-core --bench axis`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use sc_core::axis::closed_loop_id::AxisMethod;
use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::identify::{
    identify_axis, identify_axis_with, AxisIdentifyOptions, BENCHMARK_EFFECTS,
};
use sc_core::axis::{simulate_closed_loop, AxisModel, AxisParams, ClosedLoopOptions, Controller};
use sc_core::preprocess::IdimOptions;
use sc_core::trace::{AxisTrace, ReadOptions};

fn read(file: &str) -> AxisTrace {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file);
    AxisTrace::read_csv_file(&path, &ReadOptions::default())
        .unwrap()
        .0
}

fn bench(c: &mut Criterion) {
    let est = read("emps_estimation.csv");
    let val = read("emps_validation_pulses.csv");
    let mut g = c.benchmark_group("axis_emps");
    g.sample_size(10);
    let opts = AxisDiagnoseOptions {
        reference: Some(AxisParams::emps_reference()),
        ..AxisDiagnoseOptions::default()
    };
    g.bench_function("diagnose_with_validation", |b| {
        b.iter(|| {
            let e = [AxisRecord::of("est", &est)];
            let v = [AxisRecord::of("val", &val)];
            diagnose_axis(&e, Some(&v), &opts).unwrap()
        })
    });
    let closed = AxisDiagnoseOptions {
        controller: Some(Controller::emps()),
        added_drive: Some("pulses".into()),
        ..opts.clone()
    };
    g.bench_function("diagnose_with_validation_closed_loop", |b| {
        b.iter(|| {
            let e = [AxisRecord::of("est", &est)];
            let v = [AxisRecord::of("val", &val)];
            diagnose_axis(&e, Some(&v), &closed).unwrap()
        })
    });
    let effects: Vec<String> = BENCHMARK_EFFECTS.iter().map(|s| s.to_string()).collect();
    g.bench_function("identify_idim_ls", |b| {
        b.iter(|| {
            identify_axis(
                &[AxisRecord::of("est", &est)],
                &effects,
                &IdimOptions::default(),
            )
            .unwrap()
        })
    });
    for (name, method) in [
        ("identify_idim_iv", AxisMethod::IdimIv),
        ("identify_didim", AxisMethod::Didim),
    ] {
        let opts = AxisIdentifyOptions {
            method,
            controller: Some(Controller::emps()),
            ..AxisIdentifyOptions::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| identify_axis_with(&[AxisRecord::of("est", &est)], &effects, &opts).unwrap())
        });
    }
    let model = AxisModel::new(&AxisParams::emps_reference()).unwrap();
    let q_ref = est.q_ref.clone().unwrap();
    let cl = ClosedLoopOptions {
        q0: est.q[0],
        ..ClosedLoopOptions::default()
    };
    g.bench_function("simulate_closed_loop", |b| {
        b.iter(|| simulate_closed_loop(&model, &Controller::emps(), &est.t, &q_ref, &cl).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

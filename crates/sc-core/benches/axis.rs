//! The axis on the real EMPS records (docs/guide-cli.md#real-data-emps): the whole diagnosis (IDIM-LS
//! preprocessing of both records, the ladder over the axis catalogue, the open-loop velocity
//! simulation of every rung, the reference fit and the localization test), and the IDIM-LS
//! identification of the benchmark's model alone.
//!
//! Run: `cargo bench -p sc-core --bench axis`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::identify::{identify_axis, BENCHMARK_EFFECTS};
use sc_core::axis::AxisParams;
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

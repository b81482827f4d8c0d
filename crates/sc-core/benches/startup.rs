//! Criterion benchmarks of the steps of `sc identify` around the fit, on the paper's Sec. 5.2
//! trace (data/paper_sec52.csv, 2001 samples): reading the CSV, the preparation for the fit
//! (the encoder lattice search, the derivatives where needed), the expansion columns, and the
//! re-simulation behind the report's `rms`. The fit itself is in `benches/fitness.rs`.
//!
//! Run: `cargo bench -p sc-core --bench startup`. Figures go to BENCHMARKS.md.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use sc_core::identify::job::{prepare_for_fit, Intersample};
use sc_core::identify::report::resimulation_rms;
use sc_core::identify::EquationData;
use sc_core::{Params, ReadOptions, Trace};
use std::hint::black_box;

fn startup(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper_sec52.csv");
    let opts = ReadOptions::default();
    let (trace, _) = Trace::read_csv_file(&path, &opts).expect("the paper trace");
    let params = Params::paper();
    let mut g = c.benchmark_group("startup");
    g.bench_function("read the CSV (2001 rows, 7 columns)", |b| {
        b.iter(|| black_box(Trace::read_csv_file(&path, &opts).unwrap()))
    });
    g.bench_function("prepare for the fit (lattice search)", |b| {
        b.iter(|| black_box(prepare_for_fit(trace.clone()).unwrap()))
    });
    g.bench_function("expansion columns (EquationData::new)", |b| {
        b.iter(|| black_box(EquationData::new(&[("paper", &trace)], &params).unwrap()))
    });
    g.bench_function("re-simulation for rms (RK4, held current)", |b| {
        b.iter(|| black_box(resimulation_rms(&params, &[&trace], Intersample::Zoh)))
    });
    g.finish();
}

criterion_group!(benches, startup);
criterion_main!(benches);

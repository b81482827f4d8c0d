//! Criterion benchmarks of the identification hot paths on the paper's Sec. 5.2 trace
//! (2001 samples): the equation-error sum of squares (the paper RGA's fitness), the normal
//! equations of the masses (the default RGA's fitness), one pass of residuals, and whole runs
//! of the default (varpro) and both RGAs.
//!
//! Run: `cargo bench -p sc-core --bench fitness`. Figures go to BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sc_core::identify::data::linear_columns;
use sc_core::identify::rga::RgaOptions;
use sc_core::identify::varpro::VarproOptions;
use sc_core::identify::{identify, values_of, EquationData, FreeSet, Method, Param};
use sc_core::integrate::Method as Integrator;
use sc_core::{simulate, Input, Params, SimOptions};
use std::hint::black_box;

fn data() -> EquationData {
    let opts = SimOptions {
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let tr = simulate(
        &Params::paper(),
        &Input::parse("const:0.4", 2.0).unwrap(),
        &opts,
    )
    .unwrap()
    .trace;
    EquationData::new(&[("paper", &tr)], &Params::paper()).unwrap()
}

fn fitness(c: &mut Criterion) {
    let d = data();
    let v = values_of(&Params::paper());
    let mut g = c.benchmark_group("equation_error");
    g.throughput(Throughput::Elements(d.len() as u64));
    g.bench_function("sse (paper RGA fitness)", |b| {
        b.iter(|| black_box(d.sse(black_box(&v))))
    });
    let cols = linear_columns(&[Param::M1, Param::M2, Param::M3]);
    g.bench_function("normal equations m1..m3 (default RGA fitness)", |b| {
        b.iter(|| black_box(d.normal_equations(black_box(&v), &cols)))
    });
    let mut out = vec![0.0; d.len()];
    g.bench_function("residuals (one pass, fast path)", |b| {
        b.iter(|| black_box(d.residuals(black_box(&v), &mut out)))
    });
    g.finish();
}

fn whole_runs(c: &mut Criterion) {
    let d = data();
    let free = FreeSet::paper(false);
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("rga-paper 200 x 100", |b| {
        b.iter(|| {
            let m = Method::RgaPaper(RgaOptions {
                seed: 1,
                ..RgaOptions::default()
            });
            black_box(identify(&d, &free, &m, |_| true).unwrap())
        })
    });
    g.bench_function("varpro default (grid 10 x 10 + reduced LM)", |b| {
        b.iter(|| {
            let m = Method::Varpro(VarproOptions::default());
            black_box(identify(&d, &free, &m, |_| true).unwrap())
        })
    });
    g.bench_function("rga (40 x 30 + polish)", |b| {
        b.iter(|| black_box(identify(&d, &free, &Method::default_rga(1), |_| true).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, fitness, whole_runs);
criterion_main!(benches);

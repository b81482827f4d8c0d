//! The whole catalogue on a 2 s trace at 1 ms (issue target: <= 2 s on the 2-core machine):
//! `sc_core::diagnose::diagnose` with its defaults on a generated trace (multisine current,
//! a hidden torque ripple, a 4096-count encoder, omega with noise), and on a null trace.
//!
//! Run: `cargo bench -p sc-core --bench diagnose`.

use criterion::{criterion_group, criterion_main, Criterion};
use sc_core::diagnose::{diagnose, DiagnoseOptions};
use sc_core::integrate::Method;
use sc_core::measure::Measurement;
use sc_core::{simulate, Input, Params, SimOptions, Trace};

fn trace(effects: &str) -> Trace {
    let mut truth = Params::paper();
    truth.effects = serde_json::from_str(effects).unwrap();
    let opts = SimOptions {
        t_end: 2.0,
        dt: 1e-3,
        method: Method::adaptive(1e-10),
        ..SimOptions::default()
    };
    let input = Input::parse("multisine:amp=1.2,freqs=0.5;1;2;4,offset=0.2", 2.0)
        .unwrap()
        .held(&opts.sample_times().unwrap());
    let clean = simulate(&truth, &input, &opts).unwrap().trace;
    Measurement {
        counts_per_rev: Some(4096),
        omega_noise: 0.01,
        drop_alpha: true,
        drop_slider: true,
        seed: 1,
        ..Measurement::default()
    }
    .apply(&clean)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("diagnose_2s_1ms");
    g.sample_size(10);
    for (name, effects) in [
        (
            "torque_ripple",
            r#"{"torque_ripple": {"a": 0.01, "k": 6, "psi": 0.3}}"#,
        ),
        ("null", "{}"),
    ] {
        let tr = trace(effects);
        g.bench_function(name, |b| {
            b.iter(|| {
                diagnose(
                    &[("bench".into(), tr.clone())],
                    &[],
                    &Params::paper(),
                    &DiagnoseOptions::new(0),
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

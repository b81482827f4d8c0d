//! The design of a 4 s, 1 ms experiment (issue target: <= 10 s on 2 cores):
//! `sc_core::experiment::design_input` with its defaults for the paper story's group (a crank
//! damping, a motor Coulomb torque and a torque-constant error, each fitted to a constant
//! current), the data measured by a 4096-count encoder with omega noise of 0.01 rad/s.
//!
//! Run: `cargo bench -p sc-core --bench design`.

use criterion::{criterion_group, criterion_main, Criterion};
use sc_core::diagnose::candidates::all;
use sc_core::diagnose::report::MeasurementModel;
use sc_core::experiment::{design_input, DesignOptions, Limits, Noise, Problem, Rival};
use sc_core::regressor::Column;
use sc_core::Params;

fn rival(id: &str, effects: &str) -> Rival {
    let mut p = Params::paper();
    p.effects = serde_json::from_str(effects).unwrap();
    Rival {
        candidate: all().into_iter().find(|c| c.id == id).unwrap(),
        params: Some(p),
    }
}

fn problem() -> Problem {
    Problem {
        rivals: vec![
            rival(
                "crank_viscous_damping",
                r#"{"crank_viscous_damping": {"c_d": 3.145e-4}}"#,
            ),
            rival(
                "motor_coulomb_friction",
                r#"{"motor_coulomb_friction": {"tau_c": 0.0048}}"#,
            ),
            rival(
                "torque_constant_error",
                r#"{"torque_constant_error": {"eps": -0.021}}"#,
            ),
        ],
        base: vec![Column::M1, Column::M2, Column::M3],
        limits: Limits {
            max_current_a: 0.4,
            max_speed_rad_s: 33.0,
            duration_s: 4.0,
            dt_s: 1e-3,
            omega_measured: true,
        },
        noise: Noise {
            equation_rms: 5e-4,
            effective_fraction: 0.75,
        },
        measurement: Some(MeasurementModel {
            counts_per_rev: Some(4096),
            theta_noise_rad: 0.0,
            omega_noise_rad_s: 0.01,
            omega_measured: true,
        }),
    }
}

fn bench(c: &mut Criterion) {
    let p = problem();
    let mut g = c.benchmark_group("design_input");
    g.sample_size(10);
    g.bench_function("4 s at 1 ms, three rivals (defaults)", |b| {
        b.iter(|| design_input(&p, &DesignOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Accuracy of the identification methods over seeds on the paper's Table 1 case (noise-free
//! Sec. 5.2 trace: iq = 0.4 A, 2 s, dt = 1 ms, exact alpha). Prints, per method, the worst
//! relative parameter error of each seed, its median and maximum, how many seeds land within
//! 1e-3 and 2e-2 on all five parameters, and the wall time per run.
//!
//! Run: `cargo run --release -p sc-core --example rga_spread [seeds]` (default 20).

use std::time::Instant;

use sc_core::identify::rga::RgaOptions;
use sc_core::identify::varpro::VarproOptions;
use sc_core::identify::{identify, values_of, EquationData, FreeSet, Method};
use sc_core::integrate::Method as Integrator;
use sc_core::{simulate, Input, Params, SimOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seeds: u64 = std::env::args().nth(1).map_or(Ok(20), |s| s.parse())?;
    let truth = Params::paper();
    let opts = SimOptions {
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let tr = simulate(&truth, &Input::parse("const:0.4", 2.0)?, &opts)?.trace;
    let data = EquationData::new(&[("sec52", &tr)], &Params::paper())?;
    let free = FreeSet::paper(false);
    let t = values_of(&truth);
    type MakeMethod = Box<dyn Fn(u64) -> Method>;
    let methods: Vec<(&str, MakeMethod)> = vec![
        (
            "rga (default: 40 x 30, masses by LS, polish)",
            Box::new(Method::default_rga),
        ),
        (
            "rga-paper (200 x 100, Sec. 3.1)",
            Box::new(|seed| {
                Method::RgaPaper(RgaOptions {
                    seed,
                    ..RgaOptions::default()
                })
            }),
        ),
        (
            "varpro (deterministic grid 41 x 41 + polish)",
            Box::new(|_| Method::Varpro(VarproOptions::default())),
        ),
    ];
    for (name, make) in &methods {
        let mut worst = Vec::new();
        let start = Instant::now();
        for seed in 0..seeds {
            let fit = identify(&data, &free, &make(seed), |_| true)?;
            let w = fit
                .free
                .iter()
                .zip(&fit.estimate)
                .map(|(p, e)| (e - t[p.index()]).abs() / t[p.index()].abs())
                .fold(0.0, f64::max);
            worst.push(w);
        }
        let per_run = start.elapsed().as_secs_f64() / seeds as f64;
        let mut sorted = worst.clone();
        sorted.sort_by(f64::total_cmp);
        let within = |tol: f64| worst.iter().filter(|w| **w < tol).count();
        println!("{name}:");
        println!(
            "  worst-parameter error: median {:.2e}, max {:.2e}; within 1e-3: {}/{seeds}, within 2e-2: {}/{seeds}; {:.3} s per run",
            sorted[sorted.len() / 2],
            sorted[sorted.len() - 1],
            within(1e-3),
            within(2e-2),
            per_run
        );
        println!(
            "  per seed: {}",
            worst
                .iter()
                .map(|w| format!("{w:.1e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    Ok(())
}

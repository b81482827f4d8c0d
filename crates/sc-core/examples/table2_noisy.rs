//! The paper's Table 2 setting: the Sec. 5.2 run sampled at dt = 20 ms for 4 s, Gaussian noise
//! on theta and omega (seeded), alpha estimated from the measured omega (the paper's practice),
//! with C_d = 3.145e-4 N m s/rad hidden in the data. Identifies with the default RGA, then with
//! output-error refinement, then with slider data, and prints each estimate with its standard
//! error and its error in standard errors.
//!
//! Run: `cargo run --release -p sc-core --example table2_noisy [seed]`.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sc_core::effects::CrankViscousDamping;
use sc_core::identify::job::{self, Stages};
use sc_core::identify::{values_of, EquationData, FreeSet, Method};
use sc_core::integrate::Method as Integrator;
use sc_core::{simulate, Input, Params, SimOptions, Trace};

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random(), rng.random());
    (-2.0 * (1.0 - u1).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed: u64 = std::env::args().nth(1).map_or(Ok(1), |s| s.parse())?;
    let mut truth = Params::paper();
    truth.effects.crank_viscous_damping = Some(CrankViscousDamping { c_d: 3.145e-4 });
    let opts = SimOptions {
        t_end: 4.0,
        dt: 0.02,
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let clean = simulate(&truth, &Input::parse("const:0.4", 4.0)?, &opts)?.trace;
    let rng = ChaCha8Rng::seed_from_u64(seed);
    let (s_th, s_w, s_x) = (
        2.0 * std::f64::consts::PI / 4096.0 / 12f64.sqrt(),
        0.01,
        1e-5,
    );
    let noisy = |with_slider: bool, rng: &mut ChaCha8Rng| Trace {
        t: clean.t.clone(),
        theta: clean.theta.iter().map(|v| v + s_th * gauss(rng)).collect(),
        omega: Some(
            clean
                .omega
                .as_ref()
                .unwrap()
                .iter()
                .map(|v| v + s_w * gauss(rng))
                .collect(),
        ),
        alpha: None,
        iq: clean.iq.clone(),
        x_b: with_slider.then(|| {
            clean
                .x_b
                .as_ref()
                .unwrap()
                .iter()
                .map(|v| v + s_x * gauss(rng))
                .collect()
        }),
        v_b: with_slider.then(|| {
            clean
                .v_b
                .as_ref()
                .unwrap()
                .iter()
                .map(|v| v + 10.0 * s_x * gauss(rng))
                .collect()
        }),
    };
    let t = values_of(&truth);
    let free = FreeSet::paper(true);
    for (label, slider, refine) in [
        ("equation error", false, false),
        ("+ refine", false, true),
        ("+ slider x_b, v_b", true, false),
        ("+ slider + refine", true, true),
    ] {
        let raw = noisy(slider, &mut rng.clone());
        let (tr, notes) = job::prepare(raw)?;
        let data = EquationData::new(&[("t2", &tr)], &Params::paper())?;
        let out = job::run(
            &data,
            &[&tr],
            &free,
            &Method::default_rga(seed),
            Stages { refine, slider },
            |_| true,
        )?;
        let f = &out.fit;
        let refined = out.refine.map_or(String::new(), |r| {
            format!(
                ", output-error cost {:.4e} -> {:.4e}",
                r.cost_before, r.cost_after
            )
        });
        println!(
            "{label}: condition {:.2e}{refined}; {}",
            f.uncertainty.condition,
            notes.first().map_or("", |s| s.as_str())
        );
        for (i, p) in f.free.iter().enumerate() {
            let (e, se) = (f.estimate[i], f.uncertainty.stderr[i]);
            let truth_v = t[p.index()];
            println!(
                "  {:>4} = {e:.5e} ± {se:.1e}   truth {truth_v:.4e}   error {:+.2} se, {:+.2e} rel",
                p.name(),
                (e - truth_v) / se,
                (e - truth_v) / truth_v
            );
        }
    }
    Ok(())
}

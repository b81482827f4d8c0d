//! Probe `sc_core::diagnose` on a generated trace with a hidden effect.
//!
//! Run: `cargo run --release -p sc-core --example diagnose_probe -- '<effects json>' <input> <dt> <t_end> <theta_noise> <omega_noise|none> [seed]`
//! e.g. `... -- '{"crank_viscous_damping":{"c_d":3.145e-4}}' const:0.4 0.02 2 4.4e-4 0.01`.

use sc_core::diagnose::{diagnose, DiagnoseOptions};
use sc_core::integrate::Method as Integrator;
use sc_core::measure::Measurement;
use sc_core::{simulate, Input, Params, SimOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let effects = a.get(1).map_or("{}", |s| s.as_str());
    let input = a.get(2).map_or("const:0.4", |s| s.as_str());
    let dt: f64 = a.get(3).map_or(Ok(1e-3), |s| s.parse())?;
    let t_end: f64 = a.get(4).map_or(Ok(2.0), |s| s.parse())?;
    let th_noise: f64 = a.get(5).map_or(Ok(0.0), |s| s.parse())?;
    let w_noise: Option<f64> = match a.get(6).map(|s| s.as_str()) {
        Some("none") => None,
        Some(s) => Some(s.parse()?),
        None => Some(0.0),
    };
    let seed: u64 = a.get(7).map_or(Ok(1), |s| s.parse())?;
    let counts: Option<u32> = a.get(8).map(|s| s.parse()).transpose()?;
    let mut truth = Params::paper();
    truth.effects = serde_json::from_str(effects)?;
    let opts = SimOptions {
        t_end,
        dt,
        method: Integrator::adaptive(1e-10),
        ..SimOptions::default()
    };
    // A digital drive: the profile sampled at dt and held (the trace's iq is right-continuous).
    let held = Input::parse(input, t_end)?.held(&opts.sample_times()?);
    let clean = simulate(&truth, &held, &opts)?.trace;
    let m = Measurement {
        counts_per_rev: counts,
        theta_noise: th_noise,
        omega_noise: w_noise.unwrap_or(0.0),
        drop_omega: w_noise.is_none(),
        drop_alpha: true,
        drop_slider: true,
        seed,
    };
    let tr = m.apply(&clean);
    let t0 = std::time::Instant::now();
    let (rep, _) = diagnose(
        &[("probe".into(), tr)],
        &[],
        &Params::paper(),
        &DiagnoseOptions::new(seed),
    )?;
    let el = t0.elapsed().as_secs_f64();
    for c in &rep.candidates {
        if c.variant.is_some() && c.delta_bic_output.is_none() {
            continue;
        }
        println!(
            "  {:<26} {:<8} {:>12.1} {:>12.1} {:>10.3e} {}",
            c.effect,
            c.variant.clone().unwrap_or_default(),
            c.delta_bic.unwrap_or(f64::NAN),
            c.delta_bic_output.unwrap_or(f64::NAN),
            c.omega_rms.unwrap_or(f64::NAN),
            c.note.clone().unwrap_or_default()
        );
    }
    println!("baseline omega rms {:.3e}", rep.baseline.holdout.omega_rms);
    let rt = &rep.baseline.residual_tests;
    println!(
        "baseline eq rms {:.3e} replica {:.3e} n_eff {:.1} white p {:.2e} struct p {:?}",
        rt.equation_rms,
        rt.replica_equation_rms,
        rt.effective_samples,
        rt.whiteness.p_value,
        rt.structure
            .iter()
            .map(|b| format!("{:.1e}", b.p_value))
            .collect::<Vec<_>>()
    );
    let rt = &rep.extended.residual_tests;
    println!(
        "extended eq rms {:.3e} replica {:.3e} n_eff {:.1}",
        rt.equation_rms, rt.replica_equation_rms, rt.effective_samples
    );
    for n in &rep.notes {
        println!("note: {n}");
    }
    println!("verdict {:?}  ({el:.3} s)\n{}", rep.verdict, rep.summary);
    Ok(())
}

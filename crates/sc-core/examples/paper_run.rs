//! Embedding sc-core: simulate the paper's Sec. 5.2 run (iq = 0.4 A for 2 s) with the paper's
//! RK4 at 1 ms and with the adaptive integrator, and compare with the reference table of
//! docs/physics.md#reference-run.
//!
//! Run with `cargo run -p sc-core --example paper_run`.

use sc_core::{simulate, Input, Method, Params, SimOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = Params::paper();
    let input = Input::parse("const:0.4", 2.0)?;
    // (t, theta, omega) from docs/physics.md#reference-run (rtol 1e-10, event-exact friction).
    let reference = [
        (0.5, 6.93983366, 10.67736580),
        (1.0, 14.08477511, 12.03962895),
        (1.5, 21.65439969, 22.52347404),
        (2.0, 29.38250370, 14.37601377),
    ];
    for (name, method) in [
        ("RK4, dt = 1 ms", Method::RK4),
        ("Dormand-Prince, rtol 1e-12", Method::adaptive(1e-12)),
    ] {
        let opts = SimOptions {
            method,
            ..SimOptions::default()
        };
        let sim = simulate(&params, &input, &opts)?;
        let tr = &sim.trace;
        let omega = tr.omega.as_ref().expect("simulations carry omega");
        println!("{name}: {:?}", sim.stats);
        for (t, th_ref, w_ref) in reference {
            let k = (t / opts.dt).round() as usize;
            println!(
                "  t = {t:.1} s  theta = {:.8} (ref {th_ref:.8}, diff {:+.1e})  omega = {:.8} (ref {w_ref:.8}, diff {:+.1e})",
                tr.theta[k],
                tr.theta[k] - th_ref,
                omega[k],
                omega[k] - w_ref
            );
        }
    }
    Ok(())
}

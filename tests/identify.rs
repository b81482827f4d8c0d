//! Identification reproduces the paper's Table 1 case (noise-free, iq = 0.4 A, 2 s, dt = 1 ms)
//! and Eq. 49's damping, and is bit-identical for any thread count. Traces come from the
//! adaptive integrator at rtol 1e-12 (not the fitted model at the same step), with the exact
//! alpha of the model at each sample.

use sc_core::identify::rga::RgaOptions;
use sc_core::identify::rls::RlsOptions;
use sc_core::identify::varpro::VarproOptions;
use sc_core::identify::{identify, values_of, EquationData, FreeSet, Method, Param};
use sc_core::Params;
use sc_workspace_tests::paper_trace;

/// Template: the paper's known motor and load; the free values are overwritten by the fit.
fn data_for(truth: &Params) -> EquationData {
    let tr = paper_trace(truth);
    EquationData::new(&[("paper", &tr)], &Params::paper()).unwrap()
}

fn worst_rel_error(fit: &sc_core::identify::Fit, truth: &Params) -> f64 {
    let t = values_of(truth);
    fit.free
        .iter()
        .zip(&fit.estimate)
        .map(|(p, e)| (e - t[p.index()]).abs() / t[p.index()].abs())
        .fold(0.0, f64::max)
}

#[test]
fn varpro_recovers_table_1_to_1e_6() {
    let truth = Params::paper();
    let data = data_for(&truth);
    let fit = identify(
        &data,
        &FreeSet::paper(false),
        &Method::Varpro(VarproOptions::default()),
        |_| true,
    )
    .unwrap();
    let err = worst_rel_error(&fit, &truth);
    println!(
        "varpro: worst relative error {err:.1e}, rms {:.1e} N m, {} evaluations",
        fit.rms, fit.evaluations
    );
    assert!(err < 1e-6, "{err:e}: {:?}", fit.estimate);
}

#[test]
fn default_rga_recovers_table_1_for_19_of_20_seeds() {
    let truth = Params::paper();
    let data = data_for(&truth);
    let free = FreeSet::paper(false);
    let mut good = 0;
    let mut worst = Vec::new();
    for seed in 0..20 {
        let fit = identify(&data, &free, &Method::default_rga(seed), |_| true).unwrap();
        let err = worst_rel_error(&fit, &truth);
        worst.push(err);
        if err < 1e-3 {
            good += 1;
        }
    }
    worst.sort_by(f64::total_cmp);
    println!(
        "default RGA over 20 seeds: {good} within 1e-3; median worst error {:.1e}, max {:.1e}",
        worst[10], worst[19]
    );
    assert!(good >= 19, "{good}/20: {worst:?}");
}

#[test]
fn rls_recovers_the_masses_with_exact_alpha() {
    let truth = Params::paper();
    let data = data_for(&truth);
    let free = FreeSet::from_names(&["m1", "m2", "m3"]).unwrap();
    let fit = identify(&data, &free, &Method::Rls(RlsOptions::default()), |_| true).unwrap();
    let err = worst_rel_error(&fit, &truth);
    println!("RLS masses: worst relative error {err:.1e}");
    assert!(err < 1e-6, "{err:e}: {:?}", fit.estimate);
}

#[test]
fn damping_of_table_2_is_recovered() {
    let mut truth = Params::paper();
    truth.effects.crank_viscous_damping =
        Some(sc_core::effects::CrankViscousDamping { c_d: 3.145e-4 });
    let data = data_for(&truth);
    let free = FreeSet::paper(true);
    for method in [
        Method::Varpro(VarproOptions::default()),
        Method::default_rga(1),
    ] {
        let fit = identify(&data, &free, &method, |_| true).unwrap();
        let err = worst_rel_error(&fit, &truth);
        let c_d = fit.estimate[fit.free.iter().position(|p| *p == Param::Cd).unwrap()];
        println!(
            "{}: C_d = {c_d:.6e}, worst relative error {err:.1e}",
            method.name()
        );
        assert!(err < 1e-6, "{}: {err:e}", method.name());
    }
    // RLS with the geometry known: masses and C_d.
    let free = FreeSet::from_names(&["m1", "m2", "m3", "c_d"]).unwrap();
    let fit = identify(&data, &free, &Method::Rls(RlsOptions::default()), |_| true).unwrap();
    assert!(worst_rel_error(&fit, &truth) < 1e-6);
}

#[test]
fn rga_and_varpro_are_bit_identical_for_any_thread_count() {
    let data = data_for(&Params::paper());
    let free = FreeSet::paper(false);
    let run = |threads: usize, method: &Method| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| identify(&data, &free, method, |_| true).unwrap())
    };
    for method in [
        Method::default_rga(3),
        // A grid large enough for the pool (sc_core::parallel), and the default one, which
        // runs on the calling thread.
        Method::Varpro(VarproOptions {
            grid: 30,
            starts: 3,
        }),
        Method::Varpro(VarproOptions::default()),
        Method::RgaPaper(RgaOptions {
            population: 40,
            generations: 10,
            seed: 3,
            ..RgaOptions::default()
        }),
    ] {
        let (a, b) = (run(1, &method), run(2, &method));
        assert_eq!(a.estimate, b.estimate, "{}", method.name());
        assert_eq!(
            serde_json::to_string(&a.history).unwrap(),
            serde_json::to_string(&b.history).unwrap()
        );
    }
}

/// The paper's RGA improves monotonically (elitism) but is not asserted to converge: its
/// spread over seeds is reported in BENCHMARKS.md.
#[test]
fn paper_rga_is_elitist() {
    let data = data_for(&Params::paper());
    let opts = RgaOptions {
        population: 50,
        generations: 20,
        seed: 11,
        ..RgaOptions::default()
    };
    let fit = identify(
        &data,
        &FreeSet::paper(false),
        &Method::RgaPaper(opts),
        |_| true,
    )
    .unwrap();
    let sc_core::identify::History::Generations(h) = &fit.history else {
        panic!()
    };
    assert_eq!(h.len(), 21);
    assert!(h.windows(2).all(|w| w[1].best_fitness >= w[0].best_fitness));
    assert!(h[20].best_fitness > h[0].best_fitness);
}

//! The stages after the equation-error fit: output-error refinement and slider measurements,
//! on noisy traces at 1 ms where the derivatives must be estimated. Each test measures the
//! parameter errors with and without the stage, and requires the stage to help.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sc_core::identify::job::{self, Intersample, IntersampleChoice, Stages};
use sc_core::identify::{values_of, EquationData, Fit, FreeSet, Method};
use sc_core::integrate::Method as Integrator;
use sc_core::{simulate, Input, Params, SimOptions, Trace};

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random(), rng.random());
    (-2.0 * (1.0 - u1).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The Sec. 5.2 run at 1 ms with encoder-like noise on theta (4096 counts/rev, uniform
/// quantisation level), omega and alpha not measured; optional slider channels with noise.
fn noisy_trace(slider: bool, seed: u64) -> Trace {
    let opts = SimOptions {
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let clean = simulate(
        &Params::paper(),
        &Input::parse("const:0.4", 2.0).unwrap(),
        &opts,
    )
    .unwrap()
    .trace;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let s_th = 2.0 * std::f64::consts::PI / 4096.0 / 12f64.sqrt();
    let mut noisy =
        |v: &[f64], s: f64| -> Vec<f64> { v.iter().map(|x| x + s * gauss(&mut rng)).collect() };
    let theta = noisy(&clean.theta, s_th);
    let x_b = noisy(clean.x_b.as_ref().unwrap(), 1e-5);
    let v_b = noisy(clean.v_b.as_ref().unwrap(), 1e-3);
    let mut tr = Trace {
        t: clean.t.clone(),
        theta,
        omega: None,
        alpha: None,
        iq: clean.iq.clone(),
        x_b: None,
        v_b: None,
    };
    // Derivatives first (from theta), then attach the slider channels on the trimmed samples.
    let (mut done, _) = job::prepare(tr.clone()).unwrap();
    if slider {
        let offset = (tr.len() - done.len()) / 2;
        let n = done.len();
        let cut = |v: Vec<f64>| v[offset..offset + n].to_vec();
        done.x_b = Some(cut(x_b));
        done.v_b = Some(cut(v_b));
    }
    tr = done;
    tr
}

fn worst(fit: &Fit) -> f64 {
    let t = values_of(&Params::paper());
    fit.free
        .iter()
        .zip(&fit.estimate)
        .map(|(p, e)| (e - t[p.index()]).abs() / t[p.index()])
        .fold(0.0, f64::max)
}

fn run(tr: &Trace, stages: Stages) -> Fit {
    let data = EquationData::new(&[("noisy", tr)], &Params::paper()).unwrap();
    job::run(
        &data,
        &[tr],
        &FreeSet::paper(false),
        &Method::default_rga(0),
        stages,
        |_| true,
    )
    .unwrap()
    .fit
}

#[test]
fn output_error_refinement_reduces_the_bias_of_differentiated_noise() {
    let tr = noisy_trace(false, 1);
    let eq = run(
        &tr,
        Stages {
            refine: false,
            slider: false,
        },
    );
    let re = run(
        &tr,
        Stages {
            refine: true,
            slider: false,
        },
    );
    let (e0, e1) = (worst(&eq), worst(&re));
    println!(
        "worst relative error: equation error {e0:.2e}, refined {e1:.2e} ({})",
        re.method
    );
    assert_eq!(re.method, "rga+refine");
    assert!(e1 < e0, "refinement must help: {e1:e} vs {e0:e}");
}

#[test]
fn slider_measurements_pin_the_geometry() {
    let tr = noisy_trace(true, 2);
    let without = run(
        &tr,
        Stages {
            refine: false,
            slider: false,
        },
    );
    let with = run(
        &tr,
        Stages {
            refine: false,
            slider: true,
        },
    );
    let se = |f: &Fit, k: usize| f.uncertainty.stderr[k];
    println!(
        "stderr of r: {:.1e} -> {:.1e} m, of l: {:.1e} -> {:.1e} m; worst error {:.2e} -> {:.2e}; condition {:.1e} -> {:.1e}",
        se(&without, 3), se(&with, 3), se(&without, 4), se(&with, 4), worst(&without), worst(&with),
        without.uncertainty.condition, with.uncertainty.condition
    );
    assert!(se(&with, 3) < 0.5 * se(&without, 3) && se(&with, 4) < 0.5 * se(&without, 4));
    let t = values_of(&Params::paper());
    for k in [3, 4] {
        let err = (with.estimate[k] - t[k]).abs();
        assert!(
            err < 4.0 * se(&with, k),
            "parameter {k}: error {err:e}, stderr {:e}",
            se(&with, k)
        );
    }
}

/// The paper's Table 2 setting: 20 ms for 4 s, noise on theta (encoder-like) and omega
/// (0.01 rad/s), alpha differentiated from omega (12 % error at this rate), C_d = 3.145e-4
/// hidden and free. With the slider measured (x_b 1e-5 m, v_b 1e-4 m/s noise) and output-error
/// refinement, every parameter lands within 1 % and within 3 of its reported standard errors.
/// (Crank data alone, refined, land within 6 % and half a standard error; the equation error
/// alone is biased beyond its uncertainty: `cargo run --release -p sc-core --example
/// table2_noisy` and docs/guide-cli.md#identification-accuracy-measured.)
#[test]
fn table_2_setting_with_slider_data_and_refinement() {
    let mut truth = Params::paper();
    truth.effects.crank_viscous_damping =
        Some(sc_core::effects::CrankViscousDamping { c_d: 3.145e-4 });
    let opts = SimOptions {
        t_end: 4.0,
        dt: 0.02,
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let clean = simulate(&truth, &Input::parse("const:0.4", 4.0).unwrap(), &opts)
        .unwrap()
        .trace;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let s_th = 2.0 * std::f64::consts::PI / 4096.0 / 12f64.sqrt();
    let mut noisy =
        |v: &[f64], s: f64| -> Vec<f64> { v.iter().map(|x| x + s * gauss(&mut rng)).collect() };
    let raw = Trace {
        t: clean.t.clone(),
        theta: noisy(&clean.theta, s_th),
        omega: Some(noisy(clean.omega.as_ref().unwrap(), 0.01)),
        alpha: None,
        iq: clean.iq.clone(),
        x_b: Some(noisy(clean.x_b.as_ref().unwrap(), 1e-5)),
        v_b: Some(noisy(clean.v_b.as_ref().unwrap(), 1e-4)),
    };
    let (tr, _) = job::prepare(raw).unwrap();
    let data = EquationData::new(&[("t2", &tr)], &Params::paper()).unwrap();
    let stages = Stages {
        refine: true,
        slider: true,
    };
    let fit = job::run(
        &data,
        &[&tr],
        &FreeSet::paper(true),
        &Method::default_rga(1),
        stages,
        |_| true,
    )
    .unwrap()
    .fit;
    let t = values_of(&truth);
    let worst = fit
        .free
        .iter()
        .zip(&fit.estimate)
        .map(|(p, e)| (e - t[p.index()]).abs() / t[p.index()])
        .fold(0.0, f64::max);
    println!(
        "Table 2 setting, slider + refine: worst relative error {worst:.2e}: {:?}",
        fit.estimate
    );
    assert!(worst < 1e-2, "{worst:e}");
    // Issue 3 (ii): each estimate lies inside its reported uncertainty (3 standard errors;
    // the larger of the Gauss-Newton and the window sandwich's figures).
    for ((p, e), se) in fit
        .free
        .iter()
        .zip(&fit.estimate)
        .zip(&fit.uncertainty.stderr)
    {
        let z = (e - t[p.index()]) / se;
        println!(
            "  {} = {e:.6e} +- {se:.1e}: {z:+.2} standard errors",
            p.name()
        );
        assert!(z.abs() <= 3.0, "{}: {z:+.2} standard errors", p.name());
    }
}

/// Issue 13: on a nearly noise-free square wave, where the held input is exact, refinement
/// (multiple shooting) reaches the truth from an equation-error estimate that the
/// differentiated speed biased (at 10 ms the samples whose Savitzky-Golay window straddles a
/// current reversal are left out, but the smoothing still bends the rest), with C_d free
/// too, and never ends worse than its start by its own criterion.
///
/// Measured: 2.4e-6 (C_d fixed) and 7.4e-6 (C_d free) worst relative error, from 20 % and
/// 69 %. (Before the finite-difference step of the masses and C_d, bounded below only, was
/// made finite, their Jacobian columns were secants to zero: the solver crept along the
/// valley at 5 % per iteration and stopped at 0.78 % and 8.8 %.)
#[test]
fn refinement_reaches_the_truth_on_a_noise_free_square_wave() {
    for damping in [false, true] {
        let mut truth = Params::paper();
        if damping {
            truth.effects.crank_viscous_damping =
                Some(sc_core::effects::CrankViscousDamping { c_d: 3.0e-4 });
        }
        let opts = SimOptions {
            t_end: 3.0,
            dt: 0.01,
            method: Integrator::adaptive(1e-12),
            ..SimOptions::default()
        };
        let input = Input::parse("square:amp=0.3,period=0.5,offset=0.4", 3.0).unwrap();
        let clean = simulate(&truth, &input, &opts).unwrap().trace;
        // Noise far below an encoder's, but above the simulator's own floor (its friction
        // corners are located to about 1e-10 rad, below which the output error is not a
        // smooth function of the parameters).
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut noisy =
            |v: &[f64], s: f64| -> Vec<f64> { v.iter().map(|x| x + s * gauss(&mut rng)).collect() };
        let raw = Trace {
            theta: noisy(&clean.theta, 1e-7),
            omega: Some(noisy(clean.omega.as_ref().unwrap(), 1e-6)),
            alpha: None,
            x_b: None,
            v_b: None,
            ..clean
        };
        let prepared = job::prepare_for_fit(raw).unwrap();
        let (tr, fitted) = (prepared.trace, &prepared.fitted[0]);
        assert!(
            fitted.len() < tr.len(),
            "samples straddling the steps are left out"
        );
        let t = values_of(&truth);
        let data = EquationData::new(&[("square", fitted)], &Params::paper()).unwrap();
        let free = FreeSet::paper(damping);
        let go = |refine| {
            job::run(
                &data,
                &[&tr],
                &free,
                &Method::Varpro(Default::default()),
                Stages {
                    refine,
                    slider: false,
                },
                |_| true,
            )
            .unwrap()
        };
        let (eq, re) = (go(false), go(true));
        let worst = |f: &Fit| {
            f.free
                .iter()
                .zip(&f.estimate)
                .map(|(p, e)| (e - t[p.index()]).abs() / t[p.index()])
                .fold(0.0, f64::max)
        };
        let (e0, e1) = (worst(&eq.fit), worst(&re.fit));
        let costs = re.refine.unwrap();
        println!(
            "square wave, c_d free {damping}: equation error {e0:.2e}, refined {e1:.2e}; cost {:.3e} -> {:.3e}",
            costs.cost_before, costs.cost_after
        );
        for ((p, e), se) in re
            .fit
            .free
            .iter()
            .zip(&re.fit.estimate)
            .zip(&re.fit.uncertainty.stderr)
        {
            println!(
                "  {} = {e:.6e} +- {se:.1e} (truth {:.6e})",
                p.name(),
                t[p.index()]
            );
        }
        assert!(costs.cost_after <= costs.cost_before);
        assert!(e0 > 1e-1, "the start is biased: {e0:e}");
        assert!(e1 < 1e-4, "refined {e1:e} from {e0:e}");
    }
}

/// Issue 13: the reading of the current between samples. A chirp at 1 ms with theta alone
/// (omega, alpha differentiated), once held at the samples (a drive logging its set-point)
/// and once continuous: `auto` picks the right reading for each by the equation error, and
/// the wrong reading would bias the masses by tens of per cent even without noise.
#[test]
fn the_intersample_reading_is_chosen_by_the_data() {
    let truth = Params::paper();
    let spec = "chirp:amp=0.6,f0=0.2,f1=3";
    let continuous = Input::parse(spec, 2.0).unwrap();
    let grid: Vec<f64> = (0..=2000).map(|i| i as f64 * 1e-3).collect();
    let held = Input::Csv {
        file: "(held)".into(),
        iq: grid.iter().map(|t| continuous.iq(*t)).collect(),
        t: grid.clone(),
    };
    let opts = SimOptions {
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    for (input, want) in [(&held, Intersample::Zoh), (&continuous, Intersample::Foh)] {
        let clean = simulate(&truth, input, &opts).unwrap().trace;
        let raw = Trace {
            omega: None,
            alpha: None,
            x_b: None,
            v_b: None,
            ..clean
        };
        let prepared = job::prepare_for_fit(raw).unwrap();
        let datas: Vec<(Intersample, EquationData)> = [Intersample::Zoh, Intersample::Foh]
            .into_iter()
            .map(|r| {
                let fitted = &prepared.fitted[r as usize];
                (r, EquationData::new(&[("chirp", fitted)], &truth).unwrap())
            })
            .collect();
        let free = FreeSet::paper(false);
        let run = |choice: IntersampleChoice| {
            let pick: Vec<(Intersample, EquationData)> = datas
                .iter()
                .filter(|(r, _)| choice.readings().contains(r))
                .cloned()
                .collect();
            job::run_readings(
                choice,
                &pick,
                None,
                job::Traces {
                    completed: &[&prepared.trace],
                    measured: &[&prepared.measured],
                },
                &free,
                &Method::Varpro(Default::default()),
                Stages::default(),
                |_| true,
            )
            .unwrap()
        };
        let auto = run(IntersampleChoice::Auto);
        let report = auto.intersample.as_ref().unwrap();
        println!(
            "{want:?} data: auto used {:?}, equation SSE {:?}, worst error {:.2e}",
            report.used,
            report.equation_sse,
            worst(&auto.fit)
        );
        assert_eq!(report.used, want);
        assert!(worst(&auto.fit) < 0.02, "{}", worst(&auto.fit));
        let wrong = match want {
            Intersample::Zoh => IntersampleChoice::Foh,
            Intersample::Foh => IntersampleChoice::Zoh,
        };
        assert!(
            worst(&run(wrong).fit) > 0.2,
            "the wrong reading biases the fit"
        );
    }
}

/// Issue 13: the output error simulates the current as the chosen reading says (held, or
/// linear between samples), so refinement on a continuous chirp is not biased by a held
/// reading, nor on a held one by a linear reading. θ and ω with mild noise at 1 ms.
#[test]
fn refinement_simulates_the_chosen_reading() {
    let truth = Params::paper();
    let continuous = Input::parse("chirp:amp=0.6,f0=0.2,f1=3", 2.0).unwrap();
    let grid: Vec<f64> = (0..=2000).map(|i| i as f64 * 1e-3).collect();
    let held = continuous.held(&grid);
    let opts = SimOptions {
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for (input, want) in [(&held, Intersample::Zoh), (&continuous, Intersample::Foh)] {
        let clean = simulate(&truth, input, &opts).unwrap().trace;
        let mut noisy =
            |v: &[f64], s: f64| -> Vec<f64> { v.iter().map(|x| x + s * gauss(&mut rng)).collect() };
        let raw = Trace {
            theta: noisy(&clean.theta, 1e-4),
            omega: Some(noisy(clean.omega.as_ref().unwrap(), 1e-3)),
            alpha: None,
            x_b: None,
            v_b: None,
            ..clean
        };
        let prepared = job::prepare_for_fit(raw).unwrap();
        let datas: Vec<(Intersample, EquationData)> = [Intersample::Zoh, Intersample::Foh]
            .into_iter()
            .map(|r| {
                let fitted = &prepared.fitted[r as usize];
                (r, EquationData::new(&[("chirp", fitted)], &truth).unwrap())
            })
            .collect();
        let run = |choice: IntersampleChoice| {
            let pick: Vec<(Intersample, EquationData)> = datas
                .iter()
                .filter(|(r, _)| choice.readings().contains(r))
                .cloned()
                .collect();
            job::run_readings(
                choice,
                &pick,
                None,
                job::Traces {
                    completed: &[&prepared.trace],
                    measured: &[&prepared.measured],
                },
                &FreeSet::paper(false),
                &Method::Varpro(Default::default()),
                Stages {
                    refine: true,
                    slider: false,
                },
                |_| true,
            )
            .unwrap()
        };
        let out = run(IntersampleChoice::Auto);
        let wrong = run(match want {
            Intersample::Zoh => IntersampleChoice::Foh,
            Intersample::Foh => IntersampleChoice::Zoh,
        });
        let used = out.intersample.as_ref().unwrap().used;
        let (right, bad) = (worst(&out.fit), worst(&wrong.fit));
        println!("{want:?} data: used {used:?}, refined worst error {right:.2e} (the other reading {bad:.2e})");
        assert_eq!(used, want);
        assert!(right < 0.03 && right < 0.5 * bad, "{right:e} vs {bad:e}");
    }
}

/// Issue 13, error bars of the equation error: on a trace whose derivatives are estimated
/// from a noisy angle (1 ms, theta alone, noise 1e-3 rad), the equation error is biased by
/// the differentiated noise. Refitting with a differentiator window half as long again moves
/// the estimates, and the default folds that shift into its standard errors (in quadrature):
/// the truth then lies within them, where the figures of one fit claim too much.
#[test]
fn derivative_sensitivity_widens_the_equation_errors_error_bars() {
    let truth = Params::paper();
    let opts = SimOptions {
        t_end: 2.0,
        dt: 1e-3,
        method: Integrator::adaptive(1e-12),
        ..SimOptions::default()
    };
    let clean = simulate(&truth, &Input::parse("const:0.4", 2.0).unwrap(), &opts)
        .unwrap()
        .trace;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let raw = Trace {
        theta: clean
            .theta
            .iter()
            .map(|x| x + 1e-3 * gauss(&mut rng))
            .collect(),
        omega: None,
        alpha: None,
        x_b: None,
        v_b: None,
        ..clean
    };
    let prepared = job::prepare_for_fit(raw).unwrap();
    let named = [("noisy", &prepared)];
    let choice = IntersampleChoice::Auto;
    let datas = job::equation_datas(choice, &named, &Params::paper()).unwrap();
    let (alt, windows) = job::alternate_datas(choice, &named, &Params::paper()).unwrap();
    assert!(windows.1 > windows.0);
    let run = |alternates: Option<(&[job::ReadingData], job::HalfWindows)>| {
        job::run_readings(
            choice,
            &datas,
            alternates,
            job::Traces {
                completed: &[&prepared.trace],
                measured: &[&prepared.measured],
            },
            &FreeSet::paper(false),
            &Method::Varpro(Default::default()),
            Stages::default(),
            |_| true,
        )
        .unwrap()
    };
    let (plain, wide) = (run(None), run(Some((&alt, windows))));
    assert!(plain.derivative_sensitivity.is_none());
    let sens = wide.derivative_sensitivity.as_ref().unwrap();
    assert_eq!(plain.fit.estimate, wide.fit.estimate);
    let t = values_of(&truth);
    let z = |f: &Fit| -> f64 {
        f.free
            .iter()
            .zip(&f.estimate)
            .zip(&f.uncertainty.stderr)
            .map(|((p, e), se)| ((e - t[p.index()]) / se).abs())
            .fold(0.0, f64::max)
    };
    for (j, p) in wide.fit.free.iter().enumerate() {
        let (se0, se1) = (
            plain.fit.uncertainty.stderr[j],
            wide.fit.uncertainty.stderr[j],
        );
        let d = sens.shift[p.name()];
        assert!((se1 - se0.hypot(d)).abs() <= 1e-12 * se1, "{}", p.name());
    }
    println!(
        "worst error {:.2e}: {:.1} standard errors without the sensitivity, {:.1} with",
        worst(&wide.fit),
        z(&plain.fit),
        z(&wide.fit)
    );
    assert!(z(&plain.fit) > 3.0, "the single fit claims too much here");
    assert!(z(&wide.fit) <= 3.0);
    assert!(wide
        .fit
        .warnings
        .iter()
        .any(|w| w.contains("derivative sensitivity")));
}

#[test]
fn the_replica_check_sees_the_bias_of_counts_corrects_it_and_keeps_error_bars_that_hold() {
    use sc_core::measure::Measurement;
    use sc_workspace_tests::dae_trace;
    // The truth from the two-coordinate formulation (not the reduced model that identifies
    // it), a square wave of current at 1 ms, the angle on a 4096-count encoder, omega not
    // measured: the equation error differentiates slow, structured quantisation noise.
    let truth = Params::paper();
    let input = Input::parse("square:amp=0.5,period=1", 2.0).unwrap();
    let clean = dae_trace(&truth, &input, 2.0, 1e-3, 1e-10);
    let raw = Measurement {
        counts_per_rev: Some(4096),
        drop_omega: true,
        drop_alpha: true,
        drop_slider: true,
        ..Measurement::default()
    }
    .apply(&clean);
    let prepared = job::prepare_for_fit(raw).unwrap();
    assert!(prepared.lattice.is_some_and(|l| l.counts == 4096));
    let named = [("counts", &prepared)];
    let (free, method) = (FreeSet::paper(false), Method::Varpro(Default::default()));
    let choice = IntersampleChoice::Auto;
    let out = job::run_prepared(
        choice,
        &named,
        &truth,
        &free,
        &method,
        Stages::default(),
        |_| true,
    )
    .unwrap();
    // The same job without the replica check (the derivative sensitivity kept).
    let datas = job::equation_datas(choice, &named, &truth).unwrap();
    let alt = job::alternate_datas(choice, &named, &truth).unwrap();
    let plain = job::run_readings(
        choice,
        &datas,
        Some((&alt.0, alt.1)),
        job::Traces {
            completed: &[&prepared.trace],
            measured: &[&prepared.measured],
        },
        &free,
        &method,
        Stages::default(),
        |_| true,
    )
    .unwrap();
    assert!(plain.replica_check.is_none());
    let check = out.replica_check.as_ref().expect("differentiated: checked");
    // An exact lattice without noise draws nothing at random: one replica.
    assert_eq!(check.replicas, 1);
    let t = values_of(&truth);
    let mut z_plain = 0.0f64;
    let mut z_out = 0.0f64;
    for (j, p) in out.fit.free.iter().enumerate() {
        let (se0, se1) = (
            plain.fit.uncertainty.stderr[j],
            out.fit.uncertainty.stderr[j],
        );
        let (d, s) = (check.shift[p.name()], check.spread[p.name()]);
        assert_eq!(check.uncorrected[p.name()], plain.fit.estimate[j]);
        // The correction: the estimate minus the shift, half the shift kept in the stderr.
        assert!((out.fit.estimate[j] - (plain.fit.estimate[j] - d)).abs() <= 1e-15);
        assert!(
            (se1 - se0.hypot(0.5 * d).max(s)).abs() <= 1e-12 * se1,
            "{}",
            p.name()
        );
        let err0 = plain.fit.estimate[j] - t[p.index()];
        let err1 = out.fit.estimate[j] - t[p.index()];
        // The replica predicts the bias: the same sign, within a factor of two, so the
        // correction takes the estimate closer to the truth.
        assert!(
            d * err0 > 0.0 && (d / err0) > 0.5 && (d / err0) < 2.0,
            "{}",
            p.name()
        );
        assert!(err1.abs() < err0.abs(), "{}", p.name());
        z_plain = z_plain.max((err0 / se0).abs());
        z_out = z_out.max((err1 / se1).abs());
        println!(
            "{}: error {err0:+.3e} -> {err1:+.3e}, replica shift {d:+.3e} (spread {s:.1e}), \
             se {se0:.2e} -> {se1:.2e}",
            p.name()
        );
    }
    println!("worst: {z_plain:.1} standard errors without the replica check, {z_out:.1} with");
    assert!(z_out <= 2.0, "{z_out}");
    assert!(z_out < z_plain);
    // The equation error is re-evaluated at the corrected estimate.
    assert!(out.fit.sse.is_finite() && out.fit.sse != plain.fit.sse);
}

/// The Table 2 setting: 101 samples at 20 ms of a constant current, the angle on a
/// 4096-count encoder, omega measured with noise, C_d free. The data cannot fix six
/// parameters: the report must say which it does not determine (no estimate presented as
/// identified when it is not), and every one it calls identified must hold within 3 of its
/// standard errors.
#[test]
fn the_table_2_setting_names_what_its_data_cannot_determine() {
    use sc_core::effects::CrankViscousDamping;
    use sc_core::identify::report::Report;
    use sc_core::measure::Measurement;
    use sc_workspace_tests::dae_trace;
    let mut truth = Params::paper();
    truth.effects.crank_viscous_damping = Some(CrankViscousDamping { c_d: 3.145e-4 });
    let input = Input::parse("const:0.4", 2.0).unwrap();
    let clean = dae_trace(&truth, &input, 2.0, 0.02, 1e-10);
    assert_eq!(clean.len(), 101);
    let raw = Measurement {
        counts_per_rev: Some(4096),
        omega_noise: 0.01,
        drop_alpha: true,
        drop_slider: true,
        seed: 3,
        ..Measurement::default()
    }
    .apply(&clean);
    let prepared = job::prepare_for_fit(raw).unwrap();
    let named = [("table2", &prepared)];
    let out = job::run_prepared(
        IntersampleChoice::Auto,
        &named,
        &truth,
        &FreeSet::paper(true),
        &Method::Varpro(Default::default()),
        Stages::default(),
        |_| true,
    )
    .unwrap();
    let report = Report::of_outcome(&out, &[&prepared.trace], Vec::new(), None, 0.0);
    let id = &report.identifiability;
    let t = values_of(&truth);
    for (j, p) in out.fit.free.iter().enumerate() {
        let (est, se) = (out.fit.estimate[j], out.fit.uncertainty.stderr[j]);
        let z = (est - t[p.index()]) / se;
        println!(
            "{}: {est:.4e} +- {se:.2e} (truth {:.4e}, {z:+.1} se): {}",
            p.name(),
            t[p.index()],
            id.verdict[p.name()]
        );
        if id.verdict[p.name()] == "identified" {
            assert!(
                z.abs() <= 3.0,
                "{} called identified, {z:.1} se off",
                p.name()
            );
        }
    }
    let missing = id.not_identified();
    assert!(!missing.is_empty(), "six parameters from 101 const samples");
    let w = report
        .warnings
        .iter()
        .find(|w| w.starts_with("not identifiable from these data"))
        .expect("a warning names them");
    assert!(missing.iter().all(|n| w.contains(n)), "{w}");
    let dir = id.free_direction.as_ref().expect("a finite covariance");
    let norm: f64 = dir.values().map(|x| x * x).sum();
    assert!((norm - 1.0).abs() < 1e-9);
    println!("{w}");
}

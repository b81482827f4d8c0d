//! The hidden-effect suite's fast subset (CI): generated traces hide a catalogue effect (or
//! two, or none, or a disturbance the catalogue does not have), and `sc diagnose` must name it
//! (alone or in the right confounded group), recover its parameters within the stated
//! tolerance, name nothing on null traces, and give the right verdict. The full sweep with
//! precision, recall and the false-positive rate is `tests/diagnose_sweep.rs`
//! (docs/diagnose-accuracy.md).

use sc_core::diagnose::{diagnose, DiagnoseOptions, Report, Verdict};
use sc_core::identify::job::IntersampleChoice;
use sc_core::{Input, Params, Trace};
use sc_workspace_tests::Generated;

const ENCODER: Option<u32> = Some(4096);

fn run(trace: Trace) -> Report {
    let (report, _) = diagnose(
        &[("generated".into(), trace)],
        &[],
        &Params::paper(),
        &DiagnoseOptions::new(0),
    )
    .expect("diagnose runs");
    report
}

fn case(effects: &str, input: &str, dt: f64, t_end: f64, omega_noise: Option<f64>) -> Report {
    run(Generated {
        effects,
        input,
        t_end,
        dt,
        counts_per_rev: ENCODER,
        theta_noise: 0.0,
        omega_noise,
        seed: 1,
    }
    .trace())
}

/// The effects a report names: each finding's effect, then its confounded group.
fn named(r: &Report) -> Vec<(String, Vec<String>)> {
    r.findings
        .iter()
        .map(|f| (f.effect.clone(), f.confounded_with.clone()))
        .collect()
}

/// A finding's group: its effect, then the effects confounded with it.
fn group(f: &sc_core::diagnose::Finding) -> Vec<&str> {
    std::iter::once(f.effect.as_str())
        .chain(f.confounded_with.iter().map(|s| s.as_str()))
        .collect()
}

/// The first finding, which must name `a` and `b` in one group (leader or confounded).
fn grouped<'a>(r: &'a Report, a: &str, b: &str) -> &'a sc_core::diagnose::Finding {
    let f = &r.findings[0];
    let g = group(f);
    assert!(g.contains(&a) && g.contains(&b), "{g:?}\n{}", r.summary);
    f
}

/// The finding that names `id` first; panics with the report's summary otherwise.
fn first<'a>(r: &'a Report, id: &str) -> &'a sc_core::diagnose::Finding {
    r.findings
        .iter()
        .find(|f| f.effect == id)
        .unwrap_or_else(|| panic!("{id} not named first: {:?}\n{}", named(r), r.summary))
}

fn close(r: &Report, id: &str, key: &str, truth: f64, rel: f64) {
    let f = first(r, id);
    let v = f.parameters[key];
    assert!(
        (v - truth).abs() <= rel * truth.abs(),
        "{id}.{key} = {v} against {truth} (tolerance {rel})\n{}",
        r.summary
    );
}

const MULTISINE: &str = "multisine:amp=1.2,freqs=0.5;1;2;4,offset=0.2";

/// The paper's own story (Table 2): iq = 0.4 A, 20 ms samples, a 4096-count encoder and a
/// noisy speed, a hidden C_d = 3.145e-4 N m s/rad. Under a constant current the data cannot
/// tell the damping from a constant torque; sc says so, puts the damping first, proposes an
/// input that separates them, and measures the gain.
#[test]
fn paper_story_names_the_damping() {
    let r = case(
        r#"{"crank_viscous_damping": {"c_d": 3.145e-4}}"#,
        "const:0.4",
        0.02,
        4.0,
        Some(0.01),
    );
    assert_eq!(r.verdict, Verdict::EffectsFound, "{}", r.summary);
    let f = &r.findings[0];
    assert_eq!(f.effect, "crank_viscous_damping", "{:?}", named(&r));
    close(&r, "crank_viscous_damping", "c_d", 3.145e-4, 0.05);
    assert!(f.gain.omega_rms_after < 0.2 * f.gain.omega_rms_before);
    assert!(f.gain.delta_bic < -10.0);
    if !f.confounded_with.is_empty() {
        assert!(
            f.separation.is_some(),
            "a confounded group proposes an input"
        );
    }
    assert!(r
        .extended
        .parameters
        .effects
        .crank_viscous_damping
        .is_some());
}

#[test]
fn null_traces_name_nothing() {
    for (input, dt, t_end) in [(MULTISINE, 1e-3, 2.0), ("const:0.4", 0.02, 4.0)] {
        let r = case("{}", input, dt, t_end, Some(0.01));
        assert_eq!(
            r.verdict,
            Verdict::NoSignificantEffect,
            "{input} at {dt} s: {:?}\n{}",
            named(&r),
            r.summary
        );
        assert!(r.findings.is_empty());
    }
}

#[test]
fn torque_ripple_with_its_order() {
    let r = case(
        r#"{"torque_ripple": {"a": 0.01, "k": 6, "psi": 0.3}}"#,
        MULTISINE,
        1e-3,
        2.0,
        Some(0.01),
    );
    close(&r, "torque_ripple", "a", 0.01, 0.05);
    assert_eq!(first(&r, "torque_ripple").parameters["k"], 6.0);
}

#[test]
fn slider_coulomb_friction_without_a_speed_sensor() {
    let r = case(
        r#"{"slider_coulomb_friction": {"f_c": 0.3}}"#,
        MULTISINE,
        1e-3,
        2.0,
        None,
    );
    close(&r, "slider_coulomb_friction", "f_c", 0.3, 0.1);
}

#[test]
fn external_force_current_lag_and_torque_constant() {
    let r = case(
        r#"{"external_slider_force": {"f_e": 1.0}}"#,
        "square:amp=0.5,period=1",
        1e-3,
        2.0,
        Some(0.01),
    );
    close(&r, "external_slider_force", "f_e", 1.0, 0.05);
    let r = case(
        r#"{"current_lag": {"t_c": 0.005}}"#,
        "square:amp=0.5,period=1",
        1e-3,
        2.0,
        Some(0.01),
    );
    close(&r, "current_lag", "t_c", 0.005, 0.2);
}

/// A 2 ms current lag under a 1 Hz sine at 20 ms samples: each sample period the held current
/// steps and the delivered torque follows it within a tenth of the period. The output error
/// sees it only when every window starts its torque where the record's earlier commands
/// brought it, and when the fast and the slow windows are weighted alike (one noise level per
/// record): with each window started at its own command's steady torque, or weighted by its
/// own fourth differences (mostly motion at 20 ms), the lag came out 5 % short and the
/// verdict `unexplained_residual` (docs/diagnose-accuracy.md, session 14).
#[test]
fn a_short_current_lag_at_20_ms_is_named_and_sized() {
    let r = case(
        r#"{"current_lag": {"t_c": 0.002}}"#,
        "sine:offset=0.3,amp=0.3,freq=1",
        20e-3,
        4.0,
        Some(0.01),
    );
    assert_eq!(r.verdict, Verdict::EffectsFound, "{}", r.summary);
    close(&r, "current_lag", "t_c", 0.002, 0.03);
    let f = first(&r, "current_lag");
    assert!(
        (f.parameters["t_c"] - 0.002).abs() < 3.0 * f.stderr["t_c"],
        "{f:?}"
    );
}

/// With the masses free, a torque-constant error (1 + eps) K_t iq scales the inertia, which
/// the masses absorb, and the known motor damping and friction by 1 / (1 + eps), which a crank
/// damping half mimics: the equation error's columns are alike (a canonical correlation near
/// 1), but the known J_m and the slider friction are not scaled, and the output error tells
/// them apart. Each rival is refitted in the finding's place at the final model
/// (`diagnose::regroup`): the damping predicts far worse, so the error is named alone, and
/// exactly.
#[test]
fn torque_constant_error_is_told_from_damping_by_the_output_error() {
    for eps in [0.05, -0.05] {
        let r = case(
            &format!(r#"{{"torque_constant_error": {{"eps": {eps}}}}}"#),
            MULTISINE,
            1e-3,
            2.0,
            Some(0.01),
        );
        assert_eq!(r.findings.len(), 1, "{eps}: {:?}\n{}", named(&r), r.summary);
        close(&r, "torque_constant_error", "eps", eps, 0.01);
        let f = first(&r, "torque_constant_error");
        assert!(
            !f.confounded_with
                .contains(&"crank_viscous_damping".to_string()),
            "{eps}: {:?}",
            named(&r)
        );
        assert!(f.gain.omega_rms_after < 0.05 * f.gain.omega_rms_before);
    }
}

#[test]
fn slider_spring() {
    let r = case(
        r#"{"slider_spring": {"k_s": 30.0, "x0": 0.23}}"#,
        MULTISINE,
        1e-3,
        2.0,
        Some(0.01),
    );
    close(&r, "slider_spring", "k_s", 30.0, 0.15);
    close(&r, "slider_spring", "x0", 0.23, 0.02);
}

#[test]
fn two_effects_are_both_named() {
    let r = case(
        r#"{"torque_ripple": {"a": 0.01, "k": 6, "psi": 0.3},
            "slider_coulomb_friction": {"f_c": 0.3}}"#,
        MULTISINE,
        1e-3,
        2.0,
        Some(0.01),
    );
    close(&r, "torque_ripple", "a", 0.01, 0.1);
    close(&r, "slider_coulomb_friction", "f_c", 0.3, 0.15);
}

/// The class the equation-error selection missed: a 20 ms record without a speed sensor,
/// where the twice-differentiated angle is as noisy as the effect. The output error with
/// each window's state estimated judges the model on the measured angle, and finds the
/// damping (the sweep's case `single/crank_viscous_damping/moderate/chirp/20ms`, with a
/// measured speed, was `no_significant_effect` under the equation-error selection).
#[test]
fn twenty_ms_without_omega_is_judged_on_the_measured_angle() {
    let r = case(
        r#"{"crank_viscous_damping": {"c_d": 3e-4}}"#,
        "chirp:amp=0.5,f0=0.2,f1=5,offset=0.2",
        20e-3,
        4.0,
        None,
    );
    assert_eq!(r.verdict, Verdict::EffectsFound, "{}", r.summary);
    close(&r, "crank_viscous_damping", "c_d", 3e-4, 0.1);
    let f = first(&r, "crank_viscous_damping");
    let se = f.stderr["c_d"];
    assert!((f.parameters["c_d"] - 3e-4).abs() < 3.0 * se, "{f:?}");
}

/// A refit never ends worse than the model it extends: on a null trace every shortlisted
/// candidate's held-out output-error delta BIC is finite and the verdict says nothing
/// significant (the nested start holds the new effect at zero).
#[test]
fn a_null_square_wave_at_20_ms_names_nothing() {
    let r = case("{}", "square:amp=0.5,period=1", 20e-3, 4.0, Some(0.01));
    assert!(r.findings.is_empty(), "{:?}\n{}", named(&r), r.summary);
    assert_eq!(r.verdict, Verdict::NoSignificantEffect, "{}", r.summary);
    for c in r.candidates.iter().filter(|c| c.delta_bic_output.is_some()) {
        assert!(c.delta_bic_output.unwrap().is_finite(), "{c:?}");
    }
}

/// Under a constant forward current the Coulomb torque sgn(th_d) and the torque-constant
/// error Kt iq are the same column: sc must report them together, not pick one.
#[test]
fn constant_current_confounds_coulomb_torque_and_torque_constant() {
    let r = case(
        r#"{"motor_coulomb_friction": {"tau_c": 0.01}}"#,
        "const:0.4",
        1e-3,
        2.0,
        Some(0.01),
    );
    let f = grouped(&r, "motor_coulomb_friction", "torque_constant_error");
    let sep = f.separation.as_ref().expect("an input that separates them");
    assert!(sep.separable, "{sep:?}");
    // The weakest pair's expected delta BIC: the wrong rivals would be rejected.
    assert!(sep.delta_bic.is_some_and(|d| d > 10.0), "{sep:?}");
    assert!(sep.delta_bic >= sep.menu_delta_bic, "{sep:?}");
}

/// Current pulses the trace does not record (a disturbance the catalogue has no term for):
/// nothing in the catalogue may be claimed as its cause.
#[test]
fn a_disturbance_outside_the_catalogue_is_unexplained() {
    let g = Generated {
        effects: "{}",
        input: "sine:offset=0.4,amp=0.2,freq=1",
        t_end: 2.0,
        dt: 1e-3,
        counts_per_rev: ENCODER,
        theta_noise: 0.0,
        omega_noise: Some(0.01),
        seed: 1,
    };
    let opts = sc_core::SimOptions {
        t_end: g.t_end,
        dt: g.dt,
        method: sc_core::integrate::Method::adaptive(1e-10),
        ..sc_core::SimOptions::default()
    };
    let times = opts.sample_times().unwrap();
    let profile = Input::parse(g.input, g.t_end).unwrap();
    let recorded: Vec<f64> = times.iter().map(|t| profile.iq(*t)).collect();
    // 40 ms pulses of 0.3 A every 0.25 s.
    let driven: Vec<f64> = times
        .iter()
        .zip(&recorded)
        .map(|(t, iq)| iq + if (t % 0.25) < 0.04 { 0.3 } else { 0.0 })
        .collect();
    let input = Input::Csv {
        file: "(pulses)".into(),
        t: times.clone(),
        iq: driven,
    };
    let mut clean = sc_core::simulate(&g.truth(), &input, &opts).unwrap().trace;
    clean.iq = recorded;
    let trace = sc_core::measure::Measurement {
        counts_per_rev: ENCODER,
        omega_noise: 0.01,
        drop_alpha: true,
        drop_slider: true,
        seed: 1,
        ..Default::default()
    }
    .apply(&clean);
    let r = run(trace);
    assert_eq!(
        r.verdict,
        Verdict::UnexplainedResidual,
        "{:?}\n{}",
        named(&r),
        r.summary
    );
    // With a structured residual left, nothing is named as a cause.
    assert!(r.findings.is_empty(), "{:?}", named(&r));
}

/// The sweep's last null false positive: an encoder's counts (rounded down) with noise on top
/// hide the lattice from the steps, and the half count left as a crank-angle offset was named
/// an external slider force. The lattice is found under the noise and each count read as its
/// middle.
#[test]
fn a_null_trace_with_noise_on_its_counts_names_nothing() {
    let r = run(Generated {
        effects: "{}",
        input: "steps:t=0;0.5;1;1.5,v=0.2;0.5;0.3;0.6",
        t_end: 2.0,
        dt: 1e-3,
        counts_per_rev: ENCODER,
        theta_noise: 2e-4,
        omega_noise: None,
        seed: 9801,
    }
    .trace());
    assert!(r.findings.is_empty(), "{:?}\n{}", named(&r), r.summary);
    assert_eq!(r.verdict, Verdict::NoSignificantEffect, "{}", r.summary);
}

/// A ripple of one period per revolution, A sin(theta + psi), is a crank imbalance's torque
/// -mu_e g cos(theta + psi') exactly: whichever leads, the other is in its group (judged at
/// the final model, beside a second effect that a model lacking it would blur).
#[test]
fn an_imbalance_is_grouped_with_its_exact_equivalent() {
    let r = case(
        r#"{"crank_imbalance": {"mu_e": 0.002, "psi": -2.2},
            "slider_coulomb_friction": {"f_c": 0.3}}"#,
        "steps:t=0;0.5;1;1.5,v=0.2;0.5;0.3;0.6",
        1e-3,
        2.0,
        Some(0.01),
    );
    let f = r
        .findings
        .iter()
        .find(|f| group(f).contains(&"crank_imbalance"))
        .unwrap_or_else(|| panic!("no imbalance: {:?}\n{}", named(&r), r.summary));
    assert!(group(f).contains(&"torque_ripple"), "{:?}", named(&r));
    close(&r, "slider_coulomb_friction", "f_c", 0.3, 0.15);
}

/// Torque bursts (8 Hz under raised-cosine windows, not a catalogue shape) on a 20 ms record
/// under a sine current: the twice-differentiated angle is too noisy for the equation error to
/// show them (its RMS stays near its replica's), but the measured angle and speed do. The
/// held-out output error of the model is judged against the model's own replicas
/// (`output_ratio`), and the verdict is `unexplained_residual` (the sweep's case
/// `unexplained/torque_bursts/sine/20ms`, `no_significant_effect` before).
#[test]
fn torque_bursts_at_20_ms_are_unexplained_by_the_measured_channels() {
    use sc_workspace_tests::{hybrid_dae_trace, Disturbance};
    let (t_end, dt) = (4.0, 0.02);
    let opts = sc_core::SimOptions {
        t_end,
        dt,
        ..sc_core::SimOptions::default()
    };
    let times = opts.sample_times().unwrap();
    let input = Input::parse("sine:offset=0.3,amp=0.3,freq=1", t_end)
        .unwrap()
        .held(&times);
    let windows: Vec<(f64, f64)> = (0..7).map(|k| (0.13 + 0.55 * k as f64, 0.25)).collect();
    let bursts = Disturbance::TorqueBursts {
        windows,
        amp: 0.05,
        freq: 8.0,
    };
    let clean = hybrid_dae_trace(&Params::paper(), &input, Some(bursts), &times, 1e-10);
    let m = sc_core::measure::Measurement {
        counts_per_rev: ENCODER,
        omega_noise: 0.01,
        drop_alpha: true,
        drop_slider: true,
        seed: 1,
        ..sc_core::measure::Measurement::default()
    };
    let r = run(m.apply(&clean));
    assert_eq!(r.verdict, Verdict::UnexplainedResidual, "{}", r.summary);
    assert!(r.findings.is_empty(), "{}", r.summary);
    let section = if r.findings.is_empty() && r.partial_findings.is_empty() {
        &r.baseline
    } else {
        &r.extended
    };
    let t = &section.residual_tests;
    let ratio = t.output_ratio.expect("computed");
    assert!(ratio > 2.0, "{ratio}");
    // The equation error alone would not have said so.
    assert!(
        t.equation_rms < 1.5 * t.replica_equation_rms,
        "{} against {}",
        t.equation_rms,
        t.replica_equation_rms
    );
}

/// A current logged as samples of a continuous signal (a sampled analog current; here its
/// samples joined by straight lines, which the `foh` reading reproduces exactly). Read as
/// linear between samples (`intersample: Foh`), the diagnosis names nothing on a null trace.
/// Read as held, the default, the same null trace is simulated half a sample late, and the
/// diagnosis does not call it clean. `Auto` keeps the linear reading there, and names a hidden
/// damping with its value under it; on the held trace of the same profile it keeps `zoh`.
#[test]
fn a_continuous_current_is_read_as_linear_between_samples() {
    let generated = |effects| Generated {
        effects,
        input: "chirp:amp=0.6,f0=0.2,f1=3",
        t_end: 2.0,
        dt: 1e-3,
        counts_per_rev: ENCODER,
        theta_noise: 0.0,
        omega_noise: Some(0.01),
        seed: 1,
    };
    let diagnose_as = |trace: Trace, reading| {
        let opts = DiagnoseOptions {
            intersample: reading,
            ..DiagnoseOptions::new(0)
        };
        diagnose(&[("record".into(), trace)], &[], &Params::paper(), &opts)
            .expect("diagnose runs")
            .0
    };
    let read_as = |r: &Report, name: &str| r.data.iter().all(|d| d.intersample == name);
    let kept_note = |r: &Report| r.notes.iter().any(|n| n.starts_with("intersample auto"));

    let null = generated("{}").trace_linear();
    let linear = diagnose_as(null.clone(), IntersampleChoice::Foh);
    assert_eq!(
        linear.verdict,
        Verdict::NoSignificantEffect,
        "{:?}\n{}",
        named(&linear),
        linear.summary
    );
    assert!(read_as(&linear, "foh") && !kept_note(&linear));
    let held = diagnose_as(null.clone(), IntersampleChoice::Zoh);
    assert!(read_as(&held, "zoh"));
    assert_ne!(
        held.verdict,
        Verdict::NoSignificantEffect,
        "{}",
        held.summary
    );
    let auto = diagnose_as(null, IntersampleChoice::Auto);
    assert!(
        read_as(&auto, "foh") && kept_note(&auto),
        "{:?}",
        auto.notes
    );
    assert_eq!(
        auto.verdict,
        Verdict::NoSignificantEffect,
        "{}",
        auto.summary
    );

    let damped = generated(r#"{"crank_viscous_damping": {"c_d": 1e-3}}"#);
    let r = diagnose_as(damped.trace_linear(), IntersampleChoice::Auto);
    assert!(read_as(&r, "foh"), "{:?}", r.notes);
    assert_eq!(r.verdict, Verdict::EffectsFound, "{}", r.summary);
    assert_eq!(
        r.findings[0].effect,
        "crank_viscous_damping",
        "{:?}",
        named(&r)
    );
    close(&r, "crank_viscous_damping", "c_d", 1e-3, 0.05);
    let r = diagnose_as(damped.trace(), IntersampleChoice::Auto);
    assert!(read_as(&r, "zoh") && kept_note(&r), "{:?}", r.notes);
    assert_eq!(
        r.findings[0].effect,
        "crank_viscous_damping",
        "{:?}",
        named(&r)
    );
}

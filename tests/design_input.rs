//! Proof by re-measurement (`sc design-input`, `sc_core::experiment`): a generated trace hides an
//! effect under a constant current, where the diagnosis can only name a confounded group; the
//! designer proposes an input from the report alone; the true mechanism is simulated under it
//! and measured as before (a 4096-count encoder, a noisy speed, the current held between
//! samples), and the diagnosis of that new trace must name the hidden effect first with its
//! rivals out of its group, or ranked by the data. The designed input must separate the
//! rivals better than the best profile of the old fixed menu under the same limits.
//!
//! The truth is integrated by the adaptive Dormand-Prince integrator (rtol 1e-10), not by the
//! RK4 the designer and the diagnosis simulate with.

use sc_core::diagnose::{diagnose, DiagnoseOptions, Report};
use sc_core::experiment::from_report::{self, Overrides};
use sc_core::experiment::{design_for_report, DesignOptions, Summary};
use sc_core::Params;
use sc_workspace_tests::Generated;

fn measured<'a>(effects: &'a str, input: &'a str, dt: f64, t_end: f64) -> Generated<'a> {
    Generated {
        effects,
        input,
        t_end,
        dt,
        counts_per_rev: Some(4096),
        theta_noise: 0.0,
        omega_noise: Some(0.01),
        seed: 1,
    }
}

fn diagnosed(g: &Generated) -> Report {
    diagnose(
        &[("generated".into(), g.trace())],
        &[],
        &Params::paper(),
        &DiagnoseOptions::new(0),
    )
    .expect("diagnose runs")
    .0
}

fn named(r: &Report) -> Vec<(String, Vec<String>, String)> {
    r.findings
        .iter()
        .chain(&r.partial_findings)
        .map(|f| {
            (
                f.effect.clone(),
                f.confounded_with.clone(),
                f.ranked_by.clone(),
            )
        })
        .collect()
}

/// Diagnose the constant-current trace, check that `hidden` sits in the first finding's
/// confounded group with `rivals`, design from the report, re-measure and diagnose again.
fn remeasure(
    hidden: &str,
    effects: &str,
    dt: f64,
    t_end: f64,
    rivals: &[&str],
) -> (Summary, Report) {
    let before = diagnosed(&measured(effects, "const:0.4", dt, t_end));
    let f = &before.findings[0];
    let group: Vec<&str> = std::iter::once(f.effect.as_str())
        .chain(f.confounded_with.iter().map(|s| s.as_str()))
        .collect();
    for id in std::iter::once(&hidden).chain(rivals) {
        assert!(
            group.contains(id),
            "{id} not in the group {group:?}\n{}",
            before.summary
        );
    }
    let json = serde_json::to_value(&before).unwrap();
    let s = design_for_report(&json, &Overrides::default(), &DesignOptions::default())
        .expect("a design");
    let after = diagnosed(&measured(effects, &s.design.input, dt, t_end));
    (s, after)
}

/// The hidden effect is named first; every rival is out of its group or ranked by the data
/// (`allowed`: rivals the designer declared inseparable, which may stay).
fn resolved(hidden: &str, s: &Summary, after: &Report, allowed: &[&str]) {
    let f = after
        .findings
        .first()
        .unwrap_or_else(|| panic!("nothing named: {}", after.summary));
    assert_eq!(f.effect, hidden, "{:?}\n{}", named(after), after.summary);
    let by_data = !f.ranked_by.starts_with("catalogue order");
    for other in &f.confounded_with {
        assert!(
            by_data || allowed.contains(&other.as_str()),
            "{other} still confounded, {}: {:?}",
            f.ranked_by,
            named(after)
        );
    }
    let d = &s.design;
    let menu = d
        .menu
        .iter()
        .filter_map(|m| m.discrimination.as_ref())
        .filter_map(|x| x.min_delta_bic)
        .fold(f64::NEG_INFINITY, f64::max);
    let designed = d.designed.min_delta_bic.expect("separable pairs");
    assert_eq!(d.chosen, "designed", "{:?}", d.notes);
    assert!(
        designed > menu,
        "designed {designed} against the best menu profile {menu}"
    );
    assert!(d.designed.within_limits);
    assert!(d.designed.peak_input <= d.limits.max_current_a + 1e-12);
    assert!(d
        .iq_a
        .iter()
        .all(|v| v.abs() <= d.limits.max_current_a + 1e-12));
}

/// The paper's story (Table 2: 0.4 A, 20 ms, C_d hidden): damping, motor Coulomb torque and
/// torque-constant error are confounded under a constant current.
#[test]
fn the_paper_story_damping_is_told_from_coulomb_and_torque_constant() {
    let hidden = "crank_viscous_damping";
    let (s, after) = remeasure(
        hidden,
        r#"{"crank_viscous_damping": {"c_d": 3.145e-4}}"#,
        0.02,
        4.0,
        &["motor_coulomb_friction", "torque_constant_error"],
    );
    resolved(hidden, &s, &after, &[]);
    let c_d = after.findings[0].parameters["c_d"];
    assert!((c_d / 3.145e-4 - 1.0).abs() < 0.05, "{c_d}");
}

/// A motor Coulomb torque under a constant current at 1 ms: the diagnosis puts the damping
/// first (catalogue order); under the designed input the Coulomb torque is named.
#[test]
fn a_motor_coulomb_torque_is_told_from_damping_and_torque_constant() {
    let hidden = "motor_coulomb_friction";
    let (s, after) = remeasure(
        hidden,
        r#"{"motor_coulomb_friction": {"tau_c": 0.01}}"#,
        1e-3,
        2.0,
        &["crank_viscous_damping", "torque_constant_error"],
    );
    resolved(hidden, &s, &after, &[]);
}

/// A torque-constant error at 20 ms: confounded with a (negative) damping.
#[test]
fn a_torque_constant_error_is_told_from_damping() {
    let hidden = "torque_constant_error";
    let (s, after) = remeasure(
        hidden,
        r#"{"torque_constant_error": {"eps": 0.05}}"#,
        0.02,
        4.0,
        &["crank_viscous_damping"],
    );
    resolved(hidden, &s, &after, &[]);
    let eps = after.findings[0].parameters["eps"];
    assert!((eps / 0.05 - 1.0).abs() < 0.05, "{eps}");
}

/// An external slider force against a crank imbalance at 20 ms (the data rank them, but only
/// in sample).
#[test]
fn an_external_slider_force_is_told_from_a_crank_imbalance() {
    let hidden = "external_slider_force";
    let (s, after) = remeasure(
        hidden,
        r#"{"external_slider_force": {"f_e": 0.15}}"#,
        0.02,
        4.0,
        &["crank_imbalance"],
    );
    resolved(hidden, &s, &after, &[]);
}

/// A weak crank imbalance at 20 ms: the diagnosis names an external slider force, with the
/// imbalance and a k = 1 torque ripple in its group. A k = 1 ripple has the imbalance's
/// columns exactly (both are sin and cos of theta): the designer says no input separates those
/// two, and separates the force from them.
#[test]
fn a_crank_imbalance_is_told_from_an_external_force_but_not_from_a_first_order_ripple() {
    let hidden = "crank_imbalance";
    let (s, after) = remeasure(
        hidden,
        r#"{"crank_imbalance": {"mu_e": 0.0008, "psi": 2.0}}"#,
        0.02,
        4.0,
        &["external_slider_force", "torque_ripple"],
    );
    // A k = 1 ripple and an imbalance span the same columns (sin and cos of theta): each
    // imitates the other under every profile, in both directions.
    let pair = |a: &str, b: &str| (a.to_string(), b.to_string());
    assert_eq!(
        s.design.inseparable,
        vec![
            pair("crank_imbalance", "torque_ripple (k = 1)"),
            pair("torque_ripple (k = 1)", "crank_imbalance")
        ]
    );
    resolved(hidden, &s, &after, &["torque_ripple"]);
    assert!(!after.findings[0]
        .confounded_with
        .contains(&"external_slider_force".to_string()));
}

/// The limits hold, the table and the spec agree, and a user-named rival without a fitted
/// model is only refitted (said in a note).
#[test]
fn limits_and_named_rivals() {
    let before = diagnosed(&measured(
        r#"{"crank_viscous_damping": {"c_d": 3.145e-4}}"#,
        "const:0.4",
        0.02,
        4.0,
    ));
    let json = serde_json::to_value(&before).unwrap();
    let o = Overrides {
        rivals: Some(vec![
            "crank_viscous_damping".into(),
            "slider_viscous_friction".into(),
        ]),
        max_current_a: Some(0.3),
        max_speed_rad_s: Some(12.0),
        duration_s: Some(2.0),
        ..Overrides::default()
    };
    let (problem, origin) = from_report::problem(&json, &o).unwrap();
    assert_eq!(
        origin.rivals,
        ["crank_viscous_damping", "slider_viscous_friction"]
    );
    assert!(problem.rivals[0].params.is_some() && problem.rivals[1].params.is_none());
    let s = design_for_report(&json, &o, &DesignOptions::default()).unwrap();
    let d = &s.design;
    assert!(d.designed.within_limits, "{:?}", d.designed);
    assert!(d.designed.peak_speed <= 12.0);
    assert!(d.iq_a.iter().all(|v| v.abs() <= 0.3 + 1e-12));
    assert_eq!(d.t_s.len(), 101);
    assert!(d
        .notes
        .iter()
        .any(|n| n.contains("slider_viscous_friction")));
    // Only the damping is simulated: one pair.
    assert_eq!(d.designed.pairs.len(), 1);
    let input = sc_core::Input::parse(&d.input, 2.0).unwrap();
    for (t, iq) in d.t_s.iter().zip(&d.iq_a) {
        assert!((input.iq(*t) - iq).abs() < 1e-12, "{t}");
    }
    // Bit-identical for the same seed.
    let again = design_for_report(&json, &o, &DesignOptions::default()).unwrap();
    assert_eq!(again.design.iq_a, d.iq_a);
}

/// The five cases over noise seeds (minutes): how often the re-measured diagnosis names the
/// hidden effect first with its rivals out of its group or ranked by the data, and how often
/// the design beats the best menu profile.
///
/// `cargo test --profile test --test design_input -- --ignored --nocapture`
#[test]
#[ignore = "the re-measurement sweep over seeds (minutes)"]
fn remeasurement_sweep() {
    let cases: [(&str, &str, f64, f64, &[&str]); 5] = [
        (
            "crank_viscous_damping",
            r#"{"crank_viscous_damping": {"c_d": 3.145e-4}}"#,
            0.02,
            4.0,
            &[],
        ),
        (
            "motor_coulomb_friction",
            r#"{"motor_coulomb_friction": {"tau_c": 0.01}}"#,
            1e-3,
            2.0,
            &[],
        ),
        (
            "torque_constant_error",
            r#"{"torque_constant_error": {"eps": 0.05}}"#,
            0.02,
            4.0,
            &[],
        ),
        (
            "external_slider_force",
            r#"{"external_slider_force": {"f_e": 0.15}}"#,
            0.02,
            4.0,
            &[],
        ),
        (
            "crank_imbalance",
            r#"{"crank_imbalance": {"mu_e": 0.0008, "psi": 2.0}}"#,
            0.02,
            4.0,
            &["torque_ripple"],
        ),
    ];
    let seeds: u64 = std::env::var("SC_SWEEP_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4);
    let (mut grouped, mut resolved_n, mut beats, mut menu_resolved) = (0, 0, 0, 0);
    for (hidden, effects, dt, t_end, allowed) in cases {
        for seed in 1..=seeds {
            let g = Generated {
                seed,
                ..measured(effects, "const:0.4", dt, t_end)
            };
            let before = diagnosed(&g);
            let Some(f) = before.findings.first() else {
                println!("{hidden} seed {seed}: nothing named before");
                continue;
            };
            if f.confounded_with.is_empty() {
                println!("{hidden} seed {seed}: no group before ({})", f.effect);
                continue;
            }
            grouped += 1;
            let json = serde_json::to_value(&before).unwrap();
            let s =
                design_for_report(&json, &Overrides::default(), &DesignOptions::default()).unwrap();
            let after = diagnosed(&Generated {
                input: &s.design.input,
                ..g
            });
            let judge = |r: &Report| {
                r.findings.first().is_some_and(|f| {
                    f.effect == hidden
                        && (!f.ranked_by.starts_with("catalogue order")
                            || f.confounded_with
                                .iter()
                                .all(|c| allowed.contains(&c.as_str())))
                })
            };
            let ok = judge(&after);
            let best = s.design.best_menu.clone().unwrap_or_default();
            let under_menu = diagnosed(&Generated { input: &best, ..g });
            let menu_ok = judge(&under_menu);
            menu_resolved += usize::from(menu_ok);
            let menu = s
                .design
                .menu
                .iter()
                .filter_map(|m| m.discrimination.as_ref())
                .filter_map(|x| x.min_delta_bic)
                .fold(f64::NEG_INFINITY, f64::max);
            let better = s.design.designed.min_delta_bic.is_some_and(|d| d > menu);
            resolved_n += usize::from(ok);
            beats += usize::from(better);
            println!(
                "{hidden} seed {seed}: {} designed {:.1} menu {menu:.1} ({}); after {:?}; \
                 under the menu profile {:?}",
                if ok { "resolved" } else { "NOT resolved" },
                s.design.designed.min_delta_bic.unwrap_or(f64::NAN),
                if menu_ok {
                    "resolves"
                } else {
                    "does not resolve"
                },
                named(&after),
                named(&under_menu)
            );
        }
    }
    println!(
        "SWEEP: {resolved_n} of {grouped} groups resolved by the design, {menu_resolved} by \
         the best menu profile; the design's expected delta BIC beat the menu's in {beats}"
    );
}

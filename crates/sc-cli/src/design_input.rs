//! `sc design-input`: design the experiment that tells apart the rival explanations a
//! diagnosis could not separate (a finding's confounded group, or effects named with
//! `--rivals`), within the rig's limits, and write it as a `csv:` input table.

use std::io::Write;
use std::path::PathBuf;

use sc_core::experiment::from_report::{AxisOverrides, Overrides};
use sc_core::experiment::{design_for_axis_report, design_for_report, DesignOptions, Summary};
use sc_core::Params;

use crate::error::{context, Result};
use crate::output::Sink;

const LONG_ABOUT: &str = "\
Design the next experiment: the input current under which the rival explanations of a
diagnosis (a finding and the effects confounded with it, or the effects named with --rivals)
would predict measurably different data, within the rig's limits.

Each rival is the report's extended model with that effect in the finding's place, as the
diagnosis fitted it. For every ordered pair (one simulated as the truth, the other refitted to
its data with the free masses), the misfit in the equation-error noise the measurement would
leave under that input (a replica: simulated, measured like the diagnosed data, differentiated
alike) is the expected chi-square; on the diagnosis's effective sample size, an expected
delta BIC. The design maximises the weakest pair's evidence (D_s-optimality of the group's
parameters as a second term): an offset plus sines on octave frequencies with their own
amplitudes and phases, never above the current limit, held at each sample; searched by the
crate's genetic algorithm from the old menu's multisine, then polished. Runs above the speed
limit are infeasible. The fixed menu of profiles the diagnosis used to propose is scored the
same way under the same limits, and the better of the two is proposed.";

const AFTER_HELP: &str = "\
Outputs:
  --out FILE.csv   the input table (t, iq): the current commanded at each sample, held to the
                   next; `sc simulate --input csv:FILE.csv` runs it
  JSON (--summary FILE, or standard output): input (the --input spec: sines:... or the menu
                   profile), chosen (designed | menu | none), designed {pairs [{truth, fitted,
                   chi2, evidence, delta_bic, separable, likeness}], min_delta_bic, d_s,
                   likeness, peak_input, peak_speed, within_limits, noise}, menu,
                   best_menu, gain_over_menu, inseparable, limits, noise, origin
                   {finding, rivals, likeness_before, report_proposal, notes}, evaluations,
                   elapsed_s, notes
Defaults from the report: the current limit is the largest |iq| of the diagnosed data, the speed
limit 1.5 times its fastest |omega|, the duration and sample period its own.

An axis report (`sc diagnose --mechanism axis`) gets an open-loop force profile (the table's
columns t, u in N): name the rivals (--rivals coulomb_friction,offset_force; the first one in
the report's model is simulated as the truth) and give --max-force (N), --max-speed (m/s) and
--stroke (m); the duration defaults to 4 s and dt to 1 ms.

Examples:
  sc diagnose data/paper_story.csv --out report.json
  sc design-input report.json --out next.csv
  sc design-input report.json --rivals slider_spring,torque_ripple:2 --max-current 0.5 \\
      --max-speed 25 --duration 4 --dt 0.001 --out next.csv --summary design.json";

/// Design the experiment that separates a diagnosis's confounded effects.
#[derive(Debug, clap::Args)]
#[command(long_about = LONG_ABOUT, after_help = AFTER_HELP)]
pub struct Args {
    /// The diagnosis report (`sc diagnose --out REPORT.json`)
    #[arg(value_name = "REPORT.json")]
    report: PathBuf,

    /// The known model (geometry, masses, motor) in place of the report's extended model; the
    /// report's effects are kept
    #[arg(long, value_name = "P.json")]
    params: Option<PathBuf>,

    /// The rivals, comma separated (`torque_ripple:K` for a ripple of order K) [default: the
    /// first finding with a confounded group, and that group]
    #[arg(long, value_name = "A,B,..", value_delimiter = ',')]
    rivals: Option<Vec<String>>,

    /// The finding whose group to separate (0-based, findings then partial findings)
    #[arg(long, value_name = "N")]
    finding: Option<usize>,

    /// Current limit, A [default: the largest |iq| of the diagnosed data]
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    max_current: Option<f64>,

    /// Speed limit, rad/s (an axis: m/s) [default: 1.5 times the fastest |omega| of the
    /// diagnosed data; an axis: required]
    #[arg(long, value_name = "RAD_S", allow_negative_numbers = true)]
    max_speed: Option<f64>,

    /// An axis: the force limit, N
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    max_force: Option<f64>,

    /// An axis: the stroke (largest travel), m
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    stroke: Option<f64>,

    /// Duration of the experiment, s [default: the diagnosed data's]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,

    /// Sample period, s [default: the diagnosed data's]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    dt: Option<f64>,

    /// Whether omega will be measured [default: as in the diagnosed data]
    #[arg(long, value_name = "true|false")]
    omega_measured: Option<bool>,

    /// Seed of the search
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,

    /// The search's population (even, >= 4)
    #[arg(long, value_name = "N", default_value_t = DesignOptions::default().population)]
    population: usize,

    /// The search's generations
    #[arg(long, value_name = "N", default_value_t = DesignOptions::default().generations)]
    generations: usize,

    /// Write the input table (t, iq) to FILE.csv (replaced atomically)
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,

    /// Write the JSON summary to FILE [default: standard output] (replaced atomically)
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<()> {
    let name = args.report.display().to_string();
    let text = std::fs::read_to_string(&args.report)
        .map_err(|e| context(format!("cannot read {name}"), e))?;
    let report: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{name}: not a report's JSON: {e}"))?;
    let params = args
        .params
        .as_ref()
        .map(|p| Params::from_json_file(p))
        .transpose()?;
    for (flag, v) in [
        ("--max-current", args.max_current),
        ("--max-speed", args.max_speed),
        ("--max-force", args.max_force),
        ("--stroke", args.stroke),
        ("--duration", args.duration),
        ("--dt", args.dt),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{flag} must be a positive number, got {v}").into());
            }
        }
    }
    let overrides = Overrides {
        finding: args.finding,
        rivals: args.rivals.clone(),
        params,
        max_current_a: args.max_current,
        max_speed_rad_s: args.max_speed,
        duration_s: args.duration,
        dt_s: args.dt,
        omega_measured: args.omega_measured,
    };
    let opts = DesignOptions {
        seed: args.seed,
        population: args.population,
        generations: args.generations,
        ..DesignOptions::default()
    };
    let table = Sink::open_file(&args.out, "--out")?;
    let json_sink = match &args.summary {
        Some(p) => Sink::open_file(p, "--summary")?,
        None => Sink::Stdout,
    };
    if report.get("mechanism").and_then(|m| m.as_str()) == Some("axis") {
        for (flag, given) in [
            ("--max-current", args.max_current.is_some()),
            ("--params", args.params.is_some()),
            ("--finding", args.finding.is_some()),
            ("--omega-measured", args.omega_measured.is_some()),
        ] {
            if given {
                return Err(format!("{flag} applies to a slider-crank report only").into());
            }
        }
        let limits = AxisOverrides {
            max_force_n: args.max_force,
            stroke_m: args.stroke,
        };
        let s = design_for_axis_report(&report, &overrides, &limits, &opts)
            .map_err(|e| format!("{name}: {e}"))?;
        let table_name = table.name();
        table.write(|w| -> std::io::Result<()> {
            writeln!(w, "t,u")?;
            for (t, u) in s.design.t_s.iter().zip(&s.design.u_n) {
                writeln!(w, "{t},{u}")?;
            }
            Ok(())
        })?;
        let json = serde_json::to_string_pretty(&s)?;
        let json_name = json_sink.name();
        json_sink.write(|w| writeln!(w, "{json}"))?;
        let d = &s.design;
        eprint!(
            "rivals: {}\nproposed ({}): {}\nweakest pair's expected delta BIC: designed {}, best \
             menu profile {}\ntable written to {table_name}, summary to {json_name} ({} \
             evaluations, {:.2} s)\n",
            s.origin.rivals.join(", "),
            d.chosen,
            d.input,
            d.designed
                .min_delta_bic
                .map_or_else(|| "-".to_string(), |v| format!("{v:.1}")),
            d.best_menu.as_deref().unwrap_or("none within the limits"),
            d.evaluations,
            d.elapsed_s
        );
        return Ok(());
    }
    for (flag, given) in [
        ("--max-force", args.max_force.is_some()),
        ("--stroke", args.stroke.is_some()),
    ] {
        if given {
            return Err(format!("{flag} applies to an axis report only").into());
        }
    }
    let s = design_for_report(&report, &overrides, &opts).map_err(|e| format!("{name}: {e}"))?;
    let table_name = table.name();
    table.write(|w| write_table(w, &s))?;
    let json = serde_json::to_string_pretty(&s)?;
    let json_name = json_sink.name();
    json_sink.write(|w| writeln!(w, "{json}"))?;
    eprint!("{}", human(&s, &table_name, &json_name));
    Ok(())
}

/// The `csv:` table: a header, then one row per sample.
fn write_table(w: &mut dyn Write, s: &Summary) -> std::io::Result<()> {
    writeln!(w, "t,iq")?;
    for (t, iq) in s.design.t_s.iter().zip(&s.design.iq_a) {
        writeln!(w, "{t},{iq}")?;
    }
    Ok(())
}

/// The summary for a person.
fn human(s: &Summary, table: &str, json: &str) -> String {
    let d = &s.design;
    let mut out = format!("rivals: {}\n", s.origin.rivals.join(", "));
    let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.1}"));
    match d.chosen {
        "none" => out.push_str(
            "no input separates these rivals: each imitates the others under every profile tried\n",
        ),
        chosen => {
            out.push_str(&format!("proposed ({chosen}): {}\n", d.input));
            out.push_str(&format!(
                "weakest pair's expected delta BIC: designed {}, best menu profile {} ({})\n",
                fmt(d.designed.min_delta_bic),
                fmt(d
                    .menu
                    .iter()
                    .find(|m| Some(&m.input) == d.best_menu.as_ref())
                    .and_then(|m| m.discrimination.as_ref())
                    .and_then(|x| x.min_delta_bic)),
                d.best_menu.as_deref().unwrap_or("none within the limits"),
            ));
        }
    }
    if let (Some(before), Some(after)) = (s.origin.likeness_before, d.designed.likeness) {
        out.push_str(&format!(
            "likeness (1: indistinguishable): {before:.4} on the diagnosed data, {after:.4} under the design\n"
        ));
    }
    for (a, b) in &d.inseparable {
        out.push_str(&format!("inseparable: {a} and {b}\n"));
    }
    for n in s.origin.notes.iter().chain(&d.notes) {
        out.push_str(&format!("note: {n}\n"));
    }
    out.push_str(&format!(
        "input table written to {table}, summary to {json} ({} evaluations, {:.2} s)\n",
        d.evaluations, d.elapsed_s
    ));
    out
}

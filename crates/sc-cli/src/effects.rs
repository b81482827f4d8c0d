//! `sc effects`: list the catalogue of physical effects (docs/formats.md#effect-catalogue) that parameter files,
//! simulation and diagnosis use.

use std::io::Write;

use sc_core::effects::catalogue::{axis_catalogue, catalogue, EffectInfo, Enters};

use crate::error::{context, Result};

const LONG_ABOUT: &str = "\
List the catalogue of physical effects: each is an extra term of the paper's Eq. 35, keyed in a
parameter file's \"effects\" object by its identifier, with its parameters (JSON keys, units,
search bounds) and whether the equation is linear in them (then it has a regressor column).";

const AFTER_HELP: &str = "\
`sc effects --mechanism axis` lists the direct-drive axis's catalogue (docs/guide-cli.md#real-data-emps).

Example parameter file fragment:
  \"effects\": {\"crank_viscous_damping\": {\"c_d\": 3.145e-4},
              \"torque_ripple\": {\"a\": 0.005, \"k\": 6, \"psi\": 0.0}}";

/// List the catalogue of physical effects (identifiers, parameters, units, bounds)
#[derive(Debug, clap::Args)]
#[command(long_about = LONG_ABOUT, after_help = AFTER_HELP)]
pub struct Args {
    /// Print the catalogue as JSON (identifier, term, enters, params, columns) instead of a table
    #[arg(long)]
    json: bool,

    /// Which catalogue: slider_crank (the default) or axis (a direct-drive axis)
    #[arg(long, value_name = "KIND", default_value = "slider_crank")]
    mechanism: String,
}

/// Run `sc effects`.
pub fn run(args: &Args) -> Result<()> {
    let cat = match args.mechanism.as_str() {
        "slider_crank" | "slider-crank" => catalogue(),
        "axis" => axis_catalogue(),
        other => return Err(format!("--mechanism {other}: expected slider_crank or axis").into()),
    };
    let text = if args.json {
        serde_json::to_string_pretty(&cat)? + "\n"
    } else {
        table(&cat)
    };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| context("cannot write stdout", e))?;
    Ok(())
}

/// The catalogue as a plain-text table.
fn table(cat: &[EffectInfo]) -> String {
    let mut s = String::new();
    for e in cat {
        let enters = match e.enters {
            Enters::CrankTorque => "crank torque",
            Enters::SliderForce => "slider force (through xB')",
            Enters::MotorTorque => "motor torque",
            Enters::AxisForce => "axis force",
        };
        s += &format!("{}  [{enters}]\n    {}\n", e.id, e.term);
        for p in &e.params {
            s += &format!(
                "    {:<6} {:<26} bounds {} .. {}{}\n",
                p.key,
                p.unit,
                p.bounds.0,
                p.bounds.1,
                if p.linear { "  (linear)" } else { "" }
            );
        }
        if !e.columns.is_empty() {
            s += &format!("    regressor columns: {}\n", e.columns.join(", "));
        }
    }
    s
}

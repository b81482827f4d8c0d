//! `sc`: the command line of the slider-crank servo toolkit. Each subcommand lives in its own
//! module; this file holds the clap tree and the error report.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod design_input;
mod diagnose;
mod diagnose_axis;
mod effects;
mod error;
mod identify;
mod inputs;
mod output;
mod simulate;

/// Model, simulate, identify and diagnose servo-driven slider-crank mechanisms.
#[derive(Debug, Parser)]
#[command(
    name = "sc",
    version,
    long_about = "\
sc models, simulates and identifies servo-driven slider-crank mechanisms: a crank, rod and
slider driven by a field-oriented PM servomotor with q-axis current iq. The mechanism is
reduced to the crank angle theta by the paper's Eq. 35,
    M(th) th_dd + (1/2) M'(th) th_d^2 + Bm th_d + (1/2) m2 g r cos th = Kt iq + (F_E + F_B) xB'(th),
which sc integrates to encoder traces (t, theta, iq, ...) and fits to measured ones.",
    after_help = "Run `sc <COMMAND> --help` for the options of a command."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Work budget: integrator steps allowed per output sample of every simulation and
    /// re-simulation (plus 1e5 per run), edges of the input and friction events included
    /// [default: 1000]. A run beyond it stops with an error naming the cause.
    #[arg(long, global = true, value_name = "N")]
    max_steps_per_sample: Option<u64>,
}

#[derive(Debug, Subcommand)]
enum Command {
    Simulate(simulate::Args),
    Identify(identify::Args),
    Diagnose(diagnose::Args),
    DesignInput(design_input::Args),
    Effects(effects::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(n) = cli.max_steps_per_sample {
        sc_core::integrate::budget::set_steps_per_sample(n);
    }
    let argv: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let result = inputs::register(&argv).and_then(|()| match &cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Identify(args) => identify::run(args),
        Command::Diagnose(args) => diagnose::run(args),
        Command::DesignInput(args) => design_input::run(args),
        Command::Effects(args) => effects::run(args),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", error::report(&*err));
            ExitCode::FAILURE
        }
    }
}

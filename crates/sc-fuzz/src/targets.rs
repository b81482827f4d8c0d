//! The fuzz targets: each takes a mutated input (bytes) and a variant number (which options
//! to use), runs one entry point of sc-core as the CLI and the wheel do, and checks what came
//! back. A rejection must carry a message of reasonable length; an accepted input must give
//! finite, consistent results. Anything else is a finding ([`Check`]'s `Err`).

use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::identify::{identify_axis, BENCHMARK_EFFECTS};
use sc_core::axis::AxisParams;
use sc_core::diagnose::{diagnose, DiagnoseOptions};
use sc_core::identify::job::{self, IntersampleChoice, Stages};
use sc_core::identify::report::{InputFile, Report};
use sc_core::identify::settings::{self, MethodName, MethodSettings};
use sc_core::params::Kind;
use sc_core::preprocess::IdimOptions;
use sc_core::trace::AxisTrace;
use sc_core::{simulate, Input, Params, ReadOptions, SimOptions, Trace};

use crate::mutate::Mode;
use crate::seeds;

/// What a target made of an input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Accepted, and the results passed the checks.
    Accepted,
    /// Refused with a clear error: its message.
    Rejected(String),
}

/// A target's judgement: `Err` says what is wrong (silent nonsense or an unclear error).
pub type Check = Result<Verdict, String>;

/// One fuzz target.
pub struct Target {
    /// Its name (`sc-fuzz NAME`).
    pub name: &'static str,
    /// How its inputs are mutated.
    pub mode: Mode,
    /// A numeric target (identification, diagnosis, simulation): slow, run fewer times.
    pub numeric: bool,
    /// Its seed corpus.
    pub seeds: fn() -> Vec<Vec<u8>>,
    /// One run.
    pub run: fn(&[u8], u64) -> Check,
}

/// Every target.
pub const TARGETS: &[Target] = &[
    Target {
        name: "crank_csv",
        mode: Mode::Text,
        numeric: false,
        seeds: || seeds::crank_csvs(40),
        run: crank_csv,
    },
    Target {
        name: "axis_csv",
        mode: Mode::Text,
        numeric: false,
        seeds: || seeds::axis_csvs(40),
        run: axis_csv,
    },
    Target {
        name: "params_json",
        mode: Mode::Text,
        numeric: false,
        seeds: seeds::params_jsons,
        run: params_json,
    },
    Target {
        name: "input_spec",
        mode: Mode::Text,
        numeric: false,
        seeds: seeds::specs,
        run: input_spec,
    },
    Target {
        name: "input_csv",
        mode: Mode::Text,
        numeric: false,
        seeds: seeds::profile_csvs,
        run: input_csv,
    },
    Target {
        name: "simulate",
        mode: Mode::Text,
        numeric: true,
        seeds: seeds::specs,
        run: simulate_spec,
    },
    Target {
        name: "identify",
        mode: Mode::Values,
        numeric: true,
        seeds: || seeds::crank_csvs(150),
        run: identify_crank,
    },
    Target {
        name: "diagnose",
        mode: Mode::Values,
        numeric: true,
        seeds: || seeds::crank_csvs(150),
        run: diagnose_crank,
    },
    Target {
        name: "identify_axis",
        mode: Mode::Values,
        numeric: true,
        seeds: || seeds::axis_csvs(3000),
        run: identify_axis_record,
    },
    Target {
        name: "diagnose_axis",
        mode: Mode::Values,
        numeric: true,
        seeds: || seeds::axis_csvs(3000),
        run: diagnose_axis_record,
    },
];

/// The target named `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// Longest error message accepted, bytes (a message that quotes a whole file is a finding).
pub const MAX_MESSAGE: usize = 2_000;

/// A rejection with `message`: fine if the message is non-empty and short.
fn rejected(message: impl std::fmt::Display) -> Check {
    let m = message.to_string();
    if m.trim().is_empty() {
        return Err("an empty error message".into());
    }
    if m.len() > MAX_MESSAGE {
        return Err(format!(
            "an error message of {} bytes: {}...",
            m.len(),
            m.chars().take(300).collect::<String>()
        ));
    }
    Ok(Verdict::Rejected(m))
}

/// `Err` naming `what` unless every value is finite.
fn finite(what: &str, v: &[f64]) -> Result<(), String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!("{what}[{i}] = {} accepted", v[i])),
        None => Ok(()),
    }
}

/// The read options of variant `v`: counts, a time scale, or the defaults.
fn read_options(v: u64) -> ReadOptions {
    ReadOptions {
        counts_per_rev: (v % 7 == 3).then_some(4096.0),
        time_scale: if v % 11 == 5 { 1e-3 } else { 1.0 },
        ..ReadOptions::default()
    }
}

/// The checks of an accepted record: finite columns of one length, t strictly increasing.
fn check_record(t: &[f64], columns: &[(&str, &[f64])], min: usize) -> Result<(), String> {
    if t.len() < min {
        return Err(format!("{} samples accepted (fewest {min})", t.len()));
    }
    if let Some(w) = t
        .windows(2)
        .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(format!("t not increasing at sample {w} accepted"));
    }
    for (name, c) in columns {
        if c.len() != t.len() {
            return Err(format!(
                "column {name}: {} values for {} times",
                c.len(),
                t.len()
            ));
        }
        finite(name, c)?;
    }
    Ok(())
}

fn read_crank(data: &[u8], v: u64) -> Result<Trace, Check> {
    let opts = read_options(v);
    match Trace::read_csv_bytes(data, "fuzz.csv", &opts) {
        Ok((tr, _)) => {
            check_record(&tr.t, &tr.columns(), opts.min_samples).map_err(Err)?;
            Ok(tr)
        }
        Err(e) => Err(rejected(e)),
    }
}

fn read_axis(data: &[u8], v: u64) -> Result<AxisTrace, Check> {
    let opts = read_options(v);
    match AxisTrace::read_csv_bytes(data, "fuzz.csv", &opts) {
        Ok((tr, _)) => {
            check_record(&tr.t, &tr.columns(), opts.min_samples).map_err(Err)?;
            Ok(tr)
        }
        Err(e) => Err(rejected(e)),
    }
}

fn crank_csv(data: &[u8], v: u64) -> Check {
    read_crank(data, v)
        .map(|_| Verdict::Accepted)
        .or_else(|c| c)
}

fn axis_csv(data: &[u8], v: u64) -> Check {
    read_axis(data, v).map(|_| Verdict::Accepted).or_else(|c| c)
}

/// Params JSON of either kind, dispatched on its `kind` as the CLI does: accepted params
/// validate and survive a round trip through their JSON.
fn params_json(data: &[u8], _v: u64) -> Check {
    let Ok(text) = std::str::from_utf8(data) else {
        return Ok(Verdict::Rejected(
            "not UTF-8 (the CLI reads params as text)".into(),
        ));
    };
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => return rejected(e),
    };
    match Kind::of_json(&value) {
        Err(e) => rejected(e),
        Ok(Kind::Axis) => match AxisParams::from_json_str(text) {
            Err(e) => rejected(e),
            Ok(p) => {
                let again = AxisParams::from_json_str(&p.to_json_pretty()).map_err(|e| {
                    format!("an accepted axis params file fails its round trip: {e}")
                })?;
                if again != p {
                    return Err("axis params change in a JSON round trip".into());
                }
                Ok(Verdict::Accepted)
            }
        },
        Ok(_) => match Params::from_json_str(text) {
            Err(e) => rejected(e),
            Ok(p) => {
                p.validate()
                    .map_err(|e| format!("accepted params fail validation: {e}"))?;
                let again = Params::from_json_str(&p.to_json_pretty())
                    .map_err(|e| format!("accepted params fail their round trip: {e}"))?;
                if again != p {
                    return Err("params change in a JSON round trip".into());
                }
                Ok(Verdict::Accepted)
            }
        },
    }
}

/// An accepted profile gives a finite current everywhere on [0, t_end] and finitely many
/// breakpoints there.
fn check_input(input: &Input, t_end: f64) -> Result<(), String> {
    let iq: Vec<f64> = (0..=64)
        .map(|k| input.iq(t_end * k as f64 / 64.0))
        .collect();
    finite("iq", &iq)?;
    let mut t = 0.0;
    for _ in 0..64 {
        match input.next_breakpoint(t) {
            Some(b) if b < t_end => {
                if b.partial_cmp(&t) != Some(std::cmp::Ordering::Greater) {
                    return Err(format!("breakpoint {b} not after {t}"));
                }
                finite("iq at a breakpoint", &[input.iq(b)])?;
                t = b;
            }
            _ => break,
        }
    }
    Ok(())
}

/// A mutant as a spec: UTF-8 (a spec is a command-line argument), and not `csv:` (which
/// would read whatever path the mutant names; the `input_csv` target covers the tables).
fn spec_text(data: &[u8]) -> Result<&str, Check> {
    let spec = std::str::from_utf8(data).map_err(|_| {
        Ok(Verdict::Rejected(
            "not UTF-8 (a spec is a command-line argument)".into(),
        ))
    })?;
    if spec.trim_start().starts_with("csv") {
        return Err(Ok(Verdict::Rejected(
            "csv: specs name files (the input_csv target)".into(),
        )));
    }
    Ok(spec)
}

fn input_spec(data: &[u8], v: u64) -> Check {
    let spec = match spec_text(data) {
        Ok(s) => s,
        Err(c) => return c,
    };
    let t_end = [0.2, 1.0, 5.0][(v % 3) as usize];
    match Input::parse(spec, t_end) {
        Err(e) => rejected(e),
        Ok(input) => check_input(&input, t_end).map(|()| Verdict::Accepted),
    }
}

fn input_csv(data: &[u8], _v: u64) -> Check {
    match Input::read_csv_bytes(data, "profile.csv") {
        Err(e) => rejected(e),
        Ok(input) => check_input(&input, 2.0).map(|()| Verdict::Accepted),
    }
}

/// `sc simulate --input SPEC` with the paper's parameters, 0.2 s at 2 ms.
fn simulate_spec(data: &[u8], v: u64) -> Check {
    let spec = match spec_text(data) {
        Ok(s) => s,
        Err(c) => return c,
    };
    let opts = SimOptions {
        t_end: 0.2,
        dt: 0.002,
        method: if v % 2 == 0 {
            sc_core::Method::Rk4 {
                steps_per_sample: 1 + (v % 3) as u32,
            }
        } else {
            sc_core::Method::Adaptive {
                rtol: 1e-8,
                atol: 1e-10,
            }
        },
        ..SimOptions::default()
    };
    let input = match Input::parse(spec, opts.t_end) {
        Ok(i) => i,
        Err(e) => return rejected(e),
    };
    match simulate(&Params::paper(), &input, &opts) {
        Err(e) => rejected(e),
        Ok(sim) => {
            check_record(&sim.trace.t, &sim.trace.columns(), 2)?;
            Ok(Verdict::Accepted)
        }
    }
}

/// `sc identify TRACE` (the default method, or rga; refinement on in one variant in five).
fn identify_crank(data: &[u8], v: u64) -> Check {
    let trace = match read_crank(data, v) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let prepared = match job::prepare_for_fit(trace) {
        Ok(p) => p,
        Err(e) => return rejected(e),
    };
    let name = if v % 3 == 1 {
        MethodName::Rga
    } else {
        MethodName::Varpro
    };
    let method = MethodSettings {
        gens: Some(8),
        ..MethodSettings::default()
    }
    .method(name)
    .map_err(|e| format!("the default method is refused: {e}"))?;
    let free = settings::free_set(name, None, false).map_err(|e| e.to_string())?;
    let stages = Stages {
        refine: v % 5 == 2,
        slider: true,
    };
    let outcome = job::run_prepared(
        IntersampleChoice::Auto,
        &[("fuzz.csv", &prepared)],
        &Params::paper(),
        &free,
        &method,
        stages,
        |_| true,
    );
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => return rejected(e),
    };
    finite("estimate", &outcome.fit.estimate)?;
    let input = InputFile {
        file: "fuzz.csv".into(),
        samples: prepared.trace.len(),
        notes: prepared.notes.clone(),
    };
    let report = Report::of_outcome(&outcome, &[&prepared.trace], vec![input], None, 0.0);
    serde_json::from_str::<serde_json::Value>(&report.to_json_pretty())
        .map_err(|e| format!("the report is not JSON: {e}"))?;
    Ok(Verdict::Accepted)
}

/// `sc diagnose TRACE` (refinement off in two variants in three: it is the slow part).
fn diagnose_crank(data: &[u8], v: u64) -> Check {
    let trace = match read_crank(data, v) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let mut opts = DiagnoseOptions::new(v);
    opts.refine = v % 3 == 0;
    opts.max_effects = 2;
    match diagnose(&[("fuzz.csv".into(), trace)], &[], &Params::paper(), &opts) {
        Err(e) => rejected(e),
        Ok((report, _)) => {
            serde_json::to_string(&report).map_err(|e| format!("the report is not JSON: {e}"))?;
            Ok(Verdict::Accepted)
        }
    }
}

fn identify_axis_record(data: &[u8], v: u64) -> Check {
    let trace = match read_axis(data, v) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let effects: Vec<String> = BENCHMARK_EFFECTS.iter().map(|s| s.to_string()).collect();
    match identify_axis(
        &[AxisRecord::of("fuzz.csv", &trace)],
        &effects,
        &IdimOptions::default(),
    ) {
        Err(e) => rejected(e),
        Ok(id) => {
            let est: Vec<f64> = id.estimates.values().copied().collect();
            finite("estimate", &est)?;
            Ok(Verdict::Accepted)
        }
    }
}

fn diagnose_axis_record(data: &[u8], v: u64) -> Check {
    let trace = match read_axis(data, v) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let opts = AxisDiagnoseOptions::default();
    match diagnose_axis(&[AxisRecord::of("fuzz.csv", &trace)], None, &opts) {
        Err(e) => rejected(e),
        Ok((report, _)) => {
            serde_json::to_string(&report).map_err(|e| format!("the report is not JSON: {e}"))?;
            Ok(Verdict::Accepted)
        }
    }
}

//! `sc-fuzz TARGET --runs N`: fuzz one target (or `all`) and print the figures; exit 1 on a
//! panic or a failed check, 3 on a hang (the watchdog's exit). See the crate docs.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use sc_fuzz::targets::{self, TARGETS};

/// Mutation fuzzing of sc's parsers and numeric front door.
#[derive(Debug, Parser)]
#[command(name = "sc-fuzz")]
struct Cli {
    /// The target (crank_csv, axis_csv, params_json, input_spec, input_csv, simulate,
    /// identify, diagnose, identify_axis, diagnose_axis) or `all`
    target: String,
    /// Mutants per target [default: 10000 for a parser, 100 for a numeric target]
    #[arg(long)]
    runs: Option<u64>,
    /// Mutator seed
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Longest a single run may take, s (wall and process CPU time: a starved run is no hang)
    #[arg(long, default_value_t = 5.0)]
    limit_s: f64,
    /// Print the first distinct rejection messages
    #[arg(long)]
    show_rejections: bool,
    /// Directory for the inputs that panic, hang or fail a check
    #[arg(long, default_value = "target/fuzz-crashes")]
    crashes: PathBuf,
    /// Replay this saved input through the target instead of fuzzing: each of the first
    /// `--variants` option variants in turn, printing its outcome and wall time
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Print a progress line to stderr every N runs (0: never)
    #[arg(long, default_value_t = 0)]
    progress: u64,
    /// Option variants to replay (0, 1, … N-1); 2310 covers every residue the targets read
    #[arg(long, default_value_t = 4)]
    variants: u64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let chosen: Vec<&targets::Target> = if cli.target == "all" {
        TARGETS.iter().collect()
    } else if let Some(t) = targets::target(&cli.target) {
        vec![t]
    } else {
        let names: Vec<&str> = TARGETS.iter().map(|t| t.name).collect();
        eprintln!(
            "error: unknown target `{}` (known: {}, all)",
            cli.target,
            names.join(", ")
        );
        return ExitCode::FAILURE;
    };
    if let Some(path) = &cli.replay {
        return replay(&chosen, path, cli.variants);
    }
    let mut bad = false;
    for t in chosen {
        let opts = sc_fuzz::Options {
            runs: cli.runs.unwrap_or(if t.numeric { 100 } else { 10_000 }),
            seed: cli.seed,
            limit: Duration::from_secs_f64(cli.limit_s),
            crashes: Some(cli.crashes.clone()),
            progress: cli.progress,
        };
        let s = sc_fuzz::run(t, &opts);
        println!("{}", s.line(t.name));
        if cli.show_rejections {
            for m in &s.messages {
                println!("  rejected: {}", m.chars().take(300).collect::<String>());
            }
        }
        for (what, input) in s
            .panics
            .iter()
            .map(|(m, i)| (format!("panic: {m}"), i))
            .chain(
                s.findings
                    .iter()
                    .map(|(m, i)| (format!("failed check: {m}"), i)),
            )
        {
            bad = true;
            println!(
                "  {what}\n    input: {:?}",
                String::from_utf8_lossy(&input[..input.len().min(200)])
            );
        }
    }
    if bad {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Replay one saved input through `chosen` targets, variant by variant; exit 1 on a panic
/// or a failed check.
fn replay(chosen: &[&targets::Target], path: &std::path::Path, variants: u64) -> ExitCode {
    let input = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    };
    let mut bad = false;
    for t in chosen {
        for v in 0..variants {
            let t0 = std::time::Instant::now();
            let outcome = sc_fuzz::run_one(t, &input, v);
            let took = t0.elapsed();
            let what = match outcome {
                Ok(Ok(targets::Verdict::Accepted)) => "accepted".to_string(),
                Ok(Ok(targets::Verdict::Rejected(m))) => {
                    format!("rejected: {}", m.chars().take(120).collect::<String>())
                }
                Ok(Err(m)) => {
                    bad = true;
                    format!("FAILED CHECK: {m}")
                }
                Err(m) => {
                    bad = true;
                    format!("PANIC: {m}")
                }
            };
            println!("{} v={v}: {:.3} s {what}", t.name, took.as_secs_f64());
        }
    }
    if bad {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

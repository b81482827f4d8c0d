//! The bounded fuzz run of CI (issue 16): every target, a few thousand mutants per parser and
//! a few dozen per numeric target, each run under the time limit, with no panic, no hang and
//! no failed check; and the replay of every saved input in `regressions/`.
//!
//! The long runs (10^6 per parser, 10^4 per numeric target) are made with the binary:
//! `cargo run --release -p sc-fuzz -- all --runs N` (docs/guide-cli.md#fuzzing-sc-fuzz).

use std::path::Path;
use std::time::{Duration, Instant};

use sc_fuzz::targets::{self, TARGETS};

/// Longest a single run may take (the bound).
const LIMIT: Duration = Duration::from_secs(5);

fn report(name: &str, s: &sc_fuzz::Summary) -> String {
    let mut out = s.line(name);
    for (m, input) in s.panics.iter().chain(&s.findings) {
        out.push_str(&format!(
            "\n  {m}\n    input: {:?}",
            String::from_utf8_lossy(&input[..input.len().min(300)])
        ));
    }
    out
}

#[test]
fn every_target_survives_a_bounded_run() {
    let runs = |t: &targets::Target| -> u64 {
        let env = if t.numeric {
            "SC_FUZZ_NUMERIC_RUNS"
        } else {
            "SC_FUZZ_PARSER_RUNS"
        };
        std::env::var(env)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(if t.numeric { 12 } else { 3_000 })
    };
    let mut failures = Vec::new();
    for t in TARGETS {
        let opts = sc_fuzz::Options {
            runs: runs(t),
            seed: 1,
            limit: LIMIT,
            crashes: None,
            progress: 0,
        };
        let s = sc_fuzz::run(t, &opts);
        eprintln!("{}", s.line(t.name));
        assert!(s.runs == opts.runs, "{}", t.name);
        // The mutants reach past the reader: some accepted, some rejected.
        // A run over the limit in wall time and in CPU time (as the watchdog judges a hang).
        let slow = s.slowest > LIMIT && s.slowest_cpu > LIMIT;
        if !s.panics.is_empty() || !s.findings.is_empty() || slow {
            failures.push(report(t.name, &s));
        }
        assert!(s.accepted > 0, "{}: nothing accepted", t.name);
        assert!(s.rejected > 0 || t.numeric, "{}: nothing rejected", t.name);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The option variants a saved input is replayed with: 0..4, and the `N` of a `.vN.` in its
/// name (the variant the fuzzer found it with; e.g. `v10` reads theta as encoder counts).
fn variants(path: &Path) -> Vec<u64> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let mut vs: Vec<u64> = (0..4).collect();
    vs.extend(
        name.split('.')
            .filter_map(|part| part.strip_prefix('v')?.parse::<u64>().ok())
            .filter(|v| *v >= 4),
    );
    vs
}

/// Every saved input under `regressions/<target>/` (crashes, hangs and failed checks found
/// by earlier runs, and the issue's own cases) now runs within the limit with no panic and
/// no failed check.
#[test]
fn saved_inputs_stay_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("regressions");
    let mut replayed = 0;
    let mut failures = Vec::new();
    for t in TARGETS {
        let dir = root.join(t.name);
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let path = e.unwrap().path();
            let input = std::fs::read(&path).unwrap();
            for v in variants(&path) {
                let started = Instant::now();
                let outcome = sc_fuzz::run_one(t, &input, v);
                let took = started.elapsed();
                match outcome {
                    Ok(Ok(_)) if took <= LIMIT => {}
                    Ok(Ok(_)) => failures.push(format!("{}: {took:?}", path.display())),
                    Ok(Err(what)) => failures.push(format!("{}: {what}", path.display())),
                    Err(panic) => failures.push(format!("{}: panic: {panic}", path.display())),
                }
            }
            replayed += 1;
        }
    }
    assert!(replayed >= 8, "only {replayed} saved inputs");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

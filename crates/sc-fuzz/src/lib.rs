//! sc-fuzz: mutation fuzzing of sc's parsers and numeric front door on stable Rust (issue 16).
//!
//! A coverage-blind but structure-aware fuzzer: each [`targets::Target`] has a seed corpus of
//! valid inputs ([`seeds`]); the [`mutate::Mutator`] edits them (bytes, numbers, lines,
//! columns); [`run`] feeds every mutant to the target under a watchdog and a panic catcher.
//! A run records:
//! - a **panic** (caught, the input saved, the run goes on);
//! - a **hang**: a run longer than the time limit, in wall time and in the CPU time the
//!   process used meanwhile, so that a run starved by other processes is not a hang (the
//!   watchdog saves the input and stops the process with exit code 3: a hang cannot be
//!   interrupted from inside);
//! - a **finding**: a target's check failed (an accepted input gave non-finite or inconsistent
//!   results, or an error message was empty or huge).
//!
//! Saved inputs go to the crash directory as `<kind>-<target>-<hash>.v<variant>.bin`, the
//! variant being the option set the target derived from it (counts, time scale, refine …);
//! copied into `crates/sc-fuzz/regressions/<target>/`, they are replayed by the crate's tests
//! with variants 0..4 and the one in the name. `sc-fuzz TARGET --replay FILE --variants N`
//! replays one by hand.

pub mod mutate;
pub mod seeds;
pub mod targets;

use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mutate::Mutator;
use targets::{Target, Verdict};

/// Options of a fuzz run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Mutants to run.
    pub runs: u64,
    /// Seed of the mutator (and of the variants).
    pub seed: u64,
    /// Longest a single run may take.
    pub limit: Duration,
    /// Where crashing, hanging and failing inputs are saved (none: not saved).
    pub crashes: Option<PathBuf>,
    /// Print a progress line to stderr every this many runs (0: never).
    pub progress: u64,
}

/// What a fuzz run found.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Runs made.
    pub runs: u64,
    /// Inputs accepted (their results passed the checks).
    pub accepted: u64,
    /// Inputs rejected with a clear error.
    pub rejected: u64,
    /// Panics: (message, input).
    pub panics: Vec<(String, Vec<u8>)>,
    /// Failed checks: (what, input).
    pub findings: Vec<(String, Vec<u8>)>,
    /// The first distinct rejection messages (at most [`SAMPLE_MESSAGES`]), for a look at
    /// what the errors say.
    pub messages: Vec<String>,
    /// Longest single run.
    pub slowest: Duration,
    /// Most process CPU time a single run used (all threads; zero where the clock is
    /// unreadable): on a busy machine the wall time of a run says little.
    pub slowest_cpu: Duration,
    /// Wall time of the whole run.
    pub elapsed: Duration,
}

impl Summary {
    /// One line of figures.
    pub fn line(&self, target: &str) -> String {
        format!(
            "{target}: {} runs in {:.1} s ({:.0}/s): {} accepted, {} rejected, {} panics, \
             {} failed checks; slowest run {:.3} s wall, {:.3} s CPU",
            self.runs,
            self.elapsed.as_secs_f64(),
            self.runs as f64 / self.elapsed.as_secs_f64().max(1e-9),
            self.accepted,
            self.rejected,
            self.panics.len(),
            self.findings.len(),
            self.slowest.as_secs_f64(),
            self.slowest_cpu.as_secs_f64()
        )
    }
}

/// How many distinct rejection messages a [`Summary`] keeps.
pub const SAMPLE_MESSAGES: usize = 40;

/// The run in progress, for the watchdog: when it started (wall and process CPU time) and
/// its input and option variant.
struct Current {
    started: Instant,
    cpu_started: Option<Duration>,
    input: Vec<u8>,
    variant: u64,
    busy: bool,
    done: bool,
}

/// CPU time used so far by this process, all threads (user + system), from
/// `/proc/self/stat`; `None` where that file is unreadable (then the watchdog uses wall time).
pub fn process_cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: split after it.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // Fields 14 and 15 of the file (utime, stime) are the 12th and 13th after the name.
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    // The kernel reports in USER_HZ, which is 100 on every Linux ABI.
    Some(Duration::from_millis(ticks * 10))
}

/// Whether a run that started at `started` (process CPU time `cpu_started`) has hung.
///
/// A hang burns CPU: a run is hung once both its wall time and the CPU time the process used
/// meanwhile exceed `limit`. A run starved of CPU by other processes is therefore not
/// called hung. A run that burns no CPU (a deadlock) is hung after 20 × `limit` of wall time.
pub fn hung(started: Instant, cpu_started: Option<Duration>, limit: Duration) -> bool {
    let wall = started.elapsed();
    if wall <= limit {
        return false;
    }
    if wall > limit * 20 {
        return true;
    }
    match (cpu_started, process_cpu_time()) {
        (Some(c0), Some(c1)) => c1.saturating_sub(c0) > limit,
        _ => true,
    }
}

/// FNV-1a of `data`, for file names.
fn hash(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Save `input` (run with variant `v`) as `<kind>-<target>-<hash>.v<v>.bin` in `dir`; returns
/// the path.
pub fn save(dir: &Path, kind: &str, target: &str, input: &[u8], v: u64) -> Option<PathBuf> {
    std::fs::create_dir_all(dir).ok()?;
    let path = dir.join(format!("{kind}-{target}-{:016x}.v{v}.bin", hash(input)));
    std::fs::write(&path, input).ok()?;
    Some(path)
}

/// Run `input` through `target` with variant `v`, catching a panic (its message).
pub fn run_one(target: &Target, input: &[u8], v: u64) -> Result<targets::Check, String> {
    panic::catch_unwind(AssertUnwindSafe(|| (target.run)(input, v))).map_err(|payload| {
        payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

/// Fuzz `target` with `opts`.
pub fn run(target: &Target, opts: &Options) -> Summary {
    let seeds = (target.seeds)();
    let mut mutator = Mutator::new(opts.seed, target.mode);
    let current = Arc::new(Mutex::new(Current {
        started: Instant::now(),
        cpu_started: None,
        input: Vec::new(),
        variant: 0,
        busy: false,
        done: false,
    }));
    let watchdog = {
        let current = Arc::clone(&current);
        let (limit, crashes, name) = (opts.limit, opts.crashes.clone(), target.name);
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(20));
            let c = current.lock().unwrap_or_else(|e| e.into_inner());
            if c.done {
                return;
            }
            if c.busy && hung(c.started, c.cpu_started, limit) {
                let saved = crashes
                    .as_deref()
                    .and_then(|d| save(d, "hang", name, &c.input, c.variant));
                eprintln!(
                    "HANG: {name}: a run took longer than {limit:?}; input saved to {saved:?}:\n{}",
                    String::from_utf8_lossy(&c.input[..c.input.len().min(400)])
                );
                std::process::exit(3);
            }
        })
    };
    // Panics are caught and counted; the default hook would print each one.
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let mut s = Summary::default();
    let started = Instant::now();
    for k in 0..opts.runs {
        if opts.progress > 0 && k > 0 && k % opts.progress == 0 {
            eprintln!(
                "{}: {k} runs in {:.0} s (slowest {:.2} s wall, {:.2} s CPU)",
                target.name,
                started.elapsed().as_secs_f64(),
                s.slowest.as_secs_f64(),
                s.slowest_cpu.as_secs_f64()
            );
        }
        let seed = &seeds[mutator.below(seeds.len())];
        let input = if k < seeds.len() as u64 {
            seeds[k as usize].clone()
        } else {
            mutator.mutate(seed, &seeds)
        };
        let v = mutator.below(1 << 20) as u64;
        {
            let mut c = current.lock().unwrap_or_else(|e| e.into_inner());
            c.started = Instant::now();
            c.cpu_started = process_cpu_time();
            c.input.clone_from(&input);
            c.variant = v;
            c.busy = true;
        }
        let cpu0 = process_cpu_time();
        let t0 = Instant::now();
        let outcome = run_one(target, &input, v);
        s.slowest = s.slowest.max(t0.elapsed());
        if let (Some(c0), Some(c1)) = (cpu0, process_cpu_time()) {
            s.slowest_cpu = s.slowest_cpu.max(c1.saturating_sub(c0));
        }
        current.lock().unwrap_or_else(|e| e.into_inner()).busy = false;
        s.runs += 1;
        match outcome {
            Ok(Ok(Verdict::Accepted)) => s.accepted += 1,
            Ok(Ok(Verdict::Rejected(m))) => {
                s.rejected += 1;
                if s.messages.len() < SAMPLE_MESSAGES && !s.messages.contains(&m) {
                    s.messages.push(m);
                }
            }
            Ok(Err(what)) => {
                if let Some(d) = &opts.crashes {
                    save(d, "finding", target.name, &input, v);
                }
                s.findings.push((what, input));
            }
            Err(message) => {
                if let Some(d) = &opts.crashes {
                    save(d, "panic", target.name, &input, v);
                }
                s.panics.push((message, input));
            }
        }
    }
    s.elapsed = started.elapsed();
    panic::set_hook(hook);
    current.lock().unwrap_or_else(|e| e.into_inner()).done = true;
    let _ = watchdog.join();
    s
}

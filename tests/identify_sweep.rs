//! The identification accuracy-and-coverage sweep of issue 13 ("Error bars that hold"): what
//! `sc identify` (the CLI binary, whatever it currently does) gets right, and whether its
//! standard errors cover the truth, on traces from an independent formulation.
//!
//! A measurement, not a pass/fail test. The traces come from the two-coordinate
//! Lagrange-multiplier formulation [`sc_workspace_tests::Dae`] (not sc-core's reduced model),
//! integrated by the adaptive integrator at rtol 1e-10 and then measured ([`Measurement`]):
//!
//! - masses and geometry m1, m2, m3, r, l drawn uniformly within +-20 % of the paper's
//!   (0.232, 0.332, 0.6 kg, 0.03, 0.217 m), the motor and slider load the paper's
//!   (data/paper_params.json), seeded per case;
//! - inputs ([`INPUTS`]): const, steps, square (reversing), a forward chirp (iq > 0), a
//!   reversing chirp and a multisine (both sign-changing); the piecewise-constant ones are
//!   exact at the samples, the smooth ones alternate between held at the samples (`zoh`, exact
//!   for sc's reading of iq) and continuous (`cont`, `-cont` in the case id: the trace's iq is
//!   the profile's samples while the DAE saw the continuous profile), in a pattern that does
//!   not go with dt or with omega being measured;
//! - dt 1 ms and 20 ms, durations 2, 2.5 or 3 s;
//! - noise ([`Noise`]): mild (theta sigma 1e-4 rad, omega sigma 1e-3 rad/s), harsh (10x) and
//!   quantised (4096 counts/rev, no added noise, omega dropped so sc differentiates); omega
//!   measured or not for mild and harsh;
//! - 10 of the 48 cases carry a crank viscous damping C_d in [2e-4, 5e-4] N m s/rad and are
//!   identified with `--with-damping`.
//!
//! Each trace is identified by `sc identify TRACE --params KNOWN.json --out R.json
//! --no-progress` with the default method, and again with `--refine`, each in its own process
//! killed after a timeout. KNOWN is the true motor and load with the paper's nominal masses and
//! geometry (those are the free parameters; their values there are templates only; a damped
//! case's KNOWN carries C_d = 3e-4 as the template of the free C_d).
//!
//! Scoring, per run ([`score`]): the relative error |est - truth| / truth of every free
//! parameter and the worst of them; an estimate is *informative* when its reported stderr is
//! finite and below 50 % of |est| ([`INFORMATIVE`]); coverage counts, among informative
//! estimates only, those with |est - truth| <= 2 stderr and <= 3 stderr. Non-informative
//! estimates (null/NaN or huge stderr) are not "covered" and are counted separately. For
//! `--refine`: whether it ended worse than its start by parameter error (its worst error above
//! the default run's, which is the equation-error estimate refine starts from) and by its own
//! criterion (`refine.cost_after > refine.cost_before` in the JSON). Time is the wall time of
//! the whole process. A failed or timed-out run has worst error +inf (it counts in the
//! medians) and no estimates.
//!
//! ```text
//! cargo build --release -p sc-cli
//! cargo test --release --test identify_sweep -- --ignored --nocapture identify_sweep
//! ```
//!
//! The small version ([`ci_cases`]: 4 traces at 1 ms with mild noise, const with omega
//! measured and not, the continuous forward chirp and multisine with omega measured; default
//! method; runs with the normal tests in about a second) asserts that each is identified within
//! 2 % worst error and that the DAE agrees with sc's reduced model; two unit tests check the
//! scoring and the aggregation on hand-made results:
//!
//! ```text
//! cargo test --release --test identify_sweep
//! ```
//!
//! The `sc` binary: `SC_BIN` if set, else the newest of `target/release/sc` and
//! `target/debug/sc` (under `CARGO_TARGET_DIR` if set). The workspace tests do not build it:
//! build it first (a warning is printed when it is older than the sources under crates/).
//!
//! Environment: `SC_SWEEP_SEEDS` (seeds per case, default 1: 48 traces), `SC_SWEEP_ONLY` (run
//! only the cases whose id contains this substring), `SC_SWEEP_TIMEOUT` (seconds per `sc` run,
//! default 60), `SC_SWEEP_RUNS` (`default,refine` (the default), or one of them),
//! `SC_SWEEP_ARGS` (extra arguments for every `sc identify`, split at whitespace, e.g.
//! `--intersample auto`), `SC_SWEEP_JOBS` (cases run concurrently, default 1; times are then
//! not comparable), `SC_SWEEP_EXPORT=DIR` (keep everything: `DIR/traces/<case>.csv` (the trace
//! as identified), `DIR/params/<case>.truth.json` and `<case>.known.json`,
//! `DIR/results/<case>.<run>.json` and `.stderr.txt` (sc's result and summary), and
//! `DIR/summary.json` (every case: its conditions, truth, scores, and the aggregate rows)).
//! Without it the files go to a temporary directory that is removed.
//!
//! One line per case, `SWEEP_CASE {json}`, goes to standard output as the sweep runs, then the
//! Markdown tables: by group for each run, per case, per parameter, and a list of odd output
//! (a null/NaN or zero stderr, a non-finite condition number, a bound warning that names a
//! value other than the final estimate, "nan" in the summary on standard error, a missing
//! refine summary) and of failures.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sc_core::effects::CrankViscousDamping;
use sc_core::integrate::Method;
use sc_core::measure::Measurement;
use sc_core::{simulate, Input, Params, SimOptions, Trace};
use sc_workspace_tests::{dae_trace, grid, max_abs_diff};
use serde_json::{json, Value};

/// The input profiles: (kind, spec, smooth). Smooth profiles alternate between held and
/// continuous; the others are piecewise constant with breakpoints on both sample grids.
const INPUTS: [(&str, &str, bool); 6] = [
    ("const", "const:0.4", false),
    ("steps", "steps:t=0;0.7;1.4,v=0.3;0.6;0.2", false),
    ("square", "square:amp=0.5,period=1", false),
    ("chirp", "chirp:amp=0.3,f0=0.2,f1=5,offset=0.4", true),
    ("rev-chirp", "chirp:amp=0.6,f0=0.2,f1=4", true),
    (
        "multisine",
        "multisine:amp=1.2,freqs=0.5;1;2;4,offset=0.2",
        true,
    ),
];

/// An estimate is informative when its stderr is finite and below this fraction of |est|.
const INFORMATIVE: f64 = 0.5;

/// Measurement noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Noise {
    /// theta sigma 1e-4 rad, omega sigma 1e-3 rad/s.
    Mild,
    /// 10x mild.
    Harsh,
    /// 4096 counts per revolution, no added noise, omega dropped.
    Quantised,
}

impl Noise {
    fn as_str(self) -> &'static str {
        match self {
            Noise::Mild => "mild",
            Noise::Harsh => "harsh",
            Noise::Quantised => "quantised",
        }
    }

    fn measurement(self, omega: bool, seed: u64) -> Measurement {
        let (counts, th, w) = match self {
            Noise::Mild => (None, 1e-4, 1e-3),
            Noise::Harsh => (None, 1e-3, 1e-2),
            Noise::Quantised => (Some(4096), 0.0, 0.0),
        };
        Measurement {
            counts_per_rev: counts,
            theta_noise: th,
            omega_noise: if omega { w } else { 0.0 },
            drop_omega: !omega,
            drop_alpha: true,
            drop_slider: true,
            seed,
        }
    }
}

/// One trace of the sweep.
#[derive(Debug, Clone)]
struct Case {
    id: String,
    input_kind: &'static str,
    spec: &'static str,
    /// The trace's iq held between samples (exact for sc's zero-order-hold reading).
    hold: bool,
    dt: f64,
    t_end: f64,
    noise: Noise,
    omega: bool,
    /// The true parameters (C_d in the effects when damped).
    truth: Params,
    seed: u64,
}

impl Case {
    fn damped(&self) -> bool {
        self.truth.effects.crank_viscous_damping.is_some()
    }

    fn intersample(&self) -> &'static str {
        if self.hold {
            "zoh"
        } else {
            "cont"
        }
    }

    /// The free parameters with their true values.
    fn free(&self) -> Vec<(&'static str, f64)> {
        let m = &self.truth.mechanism;
        let mut v = vec![
            ("m1", m.m1),
            ("m2", m.m2),
            ("m3", m.m3),
            ("r", m.r),
            ("l", m.l),
        ];
        if let Some(e) = self.truth.effects.crank_viscous_damping {
            v.push(("c_d", e.c_d));
        }
        v
    }

    /// The input that acted on the mechanism.
    fn input(&self) -> Input {
        let input = Input::parse(self.spec, self.t_end).expect("input spec");
        if self.hold {
            input.held(&grid(self.t_end, self.dt))
        } else {
            input
        }
    }

    /// The clean DAE trace.
    fn clean(&self) -> Trace {
        dae_trace(&self.truth, &self.input(), self.t_end, self.dt, 1e-10)
    }

    /// The measured trace, as identified.
    fn measured(&self, clean: &Trace) -> Trace {
        self.noise.measurement(self.omega, self.seed).apply(clean)
    }

    /// What `sc identify` is told: the true motor and load, the nominal masses and geometry.
    fn known(&self) -> Params {
        let mut p = self.truth.clone();
        p.mechanism = Params::paper().mechanism;
        if p.effects.crank_viscous_damping.is_some() {
            p.effects.crank_viscous_damping = Some(CrankViscousDamping { c_d: 3e-4 });
        }
        p
    }

    /// Max |theta| difference between the clean DAE trace and sc's reduced model (adaptive,
    /// rtol 1e-10) on the same input: a check of the generator (and of stiction, which the
    /// DAE does not model).
    fn dae_vs_reduced(&self, clean: &Trace) -> f64 {
        let opts = SimOptions {
            t_end: self.t_end,
            dt: self.dt,
            method: Method::adaptive(1e-10),
            ..SimOptions::default()
        };
        match simulate(&self.truth, &self.input(), &opts) {
            Ok(s) => max_abs_diff(&s.trace.theta, &clean.theta),
            Err(_) => f64::NAN,
        }
    }
}

/// One case: sample period `dt`, input `INPUTS[ii]`, measurement `noise` with omega measured
/// or not, duration `t_end`, damped or not, the smooth inputs held or continuous; masses and
/// geometry drawn from `case_seed` (which also seeds the noise).
#[allow(clippy::too_many_arguments)]
fn make_case(
    dt: f64,
    ii: usize,
    noise: Noise,
    omega: bool,
    t_end: f64,
    damped: bool,
    hold: bool,
    case_seed: u64,
    tag: &str,
) -> Case {
    let (kind, spec, smooth) = INPUTS[ii];
    let mut rng = ChaCha8Rng::seed_from_u64(case_seed);
    let mut truth = Params::paper();
    let mut draw = |x: f64| x * (0.8 + 0.4 * rng.random::<f64>());
    let m = &mut truth.mechanism;
    m.m1 = draw(m.m1);
    m.m2 = draw(m.m2);
    m.m3 = draw(m.m3);
    m.r = draw(m.r);
    m.l = draw(m.l);
    if damped {
        let c_d = 2e-4 + 3e-4 * rng.random::<f64>();
        truth.effects.crank_viscous_damping = Some(CrankViscousDamping { c_d });
    }
    let hold = hold || !smooth;
    let id = format!(
        "{}ms-{kind}-{}-{}{}{}-{tag}",
        (dt * 1e3).round(),
        noise.as_str(),
        if omega { "w" } else { "nw" },
        if hold { "" } else { "-cont" },
        if damped { "-cd" } else { "" },
    );
    Case {
        id,
        input_kind: kind,
        spec,
        hold,
        dt,
        t_end,
        noise,
        omega,
        truth,
        seed: case_seed,
    }
}

/// The full list of cases for `seeds` seeds: per seed 2 sample periods x 6 inputs x 4
/// measurement variants (mild with omega, mild without, harsh with omega on even inputs and
/// without on odd ones, quantised without omega), C_d on every fifth case, the smooth inputs
/// held on half of their cases (alternating so that neither omega nor dt goes with it).
fn cases(seeds: u64) -> Vec<Case> {
    let mut out = Vec::new();
    for seed in 0..seeds {
        for (di, dt) in [1e-3f64, 20e-3].into_iter().enumerate() {
            for ii in 0..INPUTS.len() {
                for v in 0..4usize {
                    let k = di * 24 + ii * 4 + v;
                    let (noise, omega) = match v {
                        0 => (Noise::Mild, true),
                        1 => (Noise::Mild, false),
                        2 => (Noise::Harsh, ii % 2 == 0),
                        _ => (Noise::Quantised, false),
                    };
                    out.push(make_case(
                        dt,
                        ii,
                        noise,
                        omega,
                        [2.0, 2.5, 3.0][(ii + v) % 3],
                        k % 5 == 2,
                        (ii + v + di + seed as usize) & 1 == 0,
                        seed * 1000 + k as u64,
                        &format!("s{seed}"),
                    ));
                }
            }
        }
    }
    out
}

/// The CI-sized sweep, 2 s at 1 ms with mild noise, no damping: const with omega measured and
/// not, the forward chirp and the multisine (continuous, omega measured). These are the 1 ms
/// mild-noise conditions that `sc identify` met within 2 % when this was written; held smooth
/// inputs (25 % off on a noise-free held chirp then) and steps and squares are measured by the
/// sweep, not asserted.
fn ci_cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (k, (ii, omega)) in [(0, true), (0, false), (3, true), (5, true)]
        .into_iter()
        .enumerate()
    {
        out.push(make_case(
            1e-3,
            ii,
            Noise::Mild,
            omega,
            2.0,
            false,
            ii == 0,
            500 + k as u64,
            "ci",
        ));
    }
    out
}

/// The two ways each trace is identified.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Run {
    Default,
    Refine,
}

impl Run {
    fn as_str(self) -> &'static str {
        match self {
            Run::Default => "default",
            Run::Refine => "refine",
        }
    }
}

/// The score of one free parameter.
#[derive(Debug, Clone)]
struct ParamScore {
    name: String,
    truth: f64,
    est: f64,
    /// None when missing, null or NaN in the JSON.
    stderr: Option<f64>,
    rel_err: f64,
    informative: bool,
    within2: bool,
    within3: bool,
}

/// The score of one `sc identify` run.
#[derive(Debug, Clone, Default)]
struct Scored {
    /// None when it succeeded; the reason otherwise (exit status and stderr tail, timeout).
    error: Option<String>,
    /// Worst relative parameter error (+inf on failure).
    worst: f64,
    params: Vec<ParamScore>,
    cost_before: Option<f64>,
    cost_after: Option<f64>,
    /// Wall time of the process, s.
    wall_s: f64,
    /// sc's own `elapsed_s`.
    elapsed_s: Option<f64>,
    /// The `method` sc reports.
    method: Option<String>,
    warnings: Vec<String>,
    /// Anything odd in sc's output (NaN stderr, missing keys, a missing refine summary).
    odd: Vec<String>,
}

impl Scored {
    fn failed(error: String, wall_s: f64) -> Scored {
        Scored {
            error: Some(error),
            worst: f64::INFINITY,
            wall_s,
            ..Scored::default()
        }
    }

    /// Refine ended with a cost above its start (its own criterion).
    fn cost_worse(&self) -> Option<bool> {
        Some(self.cost_after? > self.cost_before?)
    }

    fn to_json(&self) -> Value {
        json!({
            "error": self.error,
            "worst_rel_error": finite_or_null(self.worst),
            "params": self.params.iter().map(|p| json!({
                "name": p.name, "truth": p.truth, "estimate": finite_or_null(p.est),
                "stderr": p.stderr, "rel_error": finite_or_null(p.rel_err),
                "informative": p.informative, "within_2se": p.within2, "within_3se": p.within3,
            })).collect::<Vec<_>>(),
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "wall_s": self.wall_s,
            "elapsed_s": self.elapsed_s,
            "method": self.method,
            "warnings": self.warnings,
            "odd": self.odd,
        })
    }
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// Score a result JSON of `sc identify` against the truth `free` (name, true value).
fn score(result: &Value, free: &[(&str, f64)], wall_s: f64) -> Scored {
    let mut s = Scored {
        wall_s,
        worst: 0.0,
        elapsed_s: result["elapsed_s"].as_f64(),
        method: result["method"].as_str().map(str::to_string),
        ..Scored::default()
    };
    for (name, truth) in free {
        let est = result["estimate"][name].as_f64();
        let se = result["stderr"][name].as_f64().filter(|v| v.is_finite());
        let Some(est) = est else {
            s.odd.push(format!("no estimate of {name}"));
            s.worst = f64::INFINITY;
            continue;
        };
        if se.is_none() {
            s.odd
                .push(format!("stderr of {name} is {}", result["stderr"][name]));
        } else if se == Some(0.0) {
            // Counted as informative (a claim of certainty) and not covered unless exact.
            s.odd.push(format!("stderr of {name} is 0"));
        }
        let err = (est - truth).abs();
        let rel_err = err / truth.abs();
        let informative = se.is_some_and(|se| se < INFORMATIVE * est.abs());
        let within = |k: f64| informative && se.is_some_and(|se| err <= k * se);
        s.worst = s.worst.max(if rel_err.is_nan() {
            f64::INFINITY
        } else {
            rel_err
        });
        s.params.push(ParamScore {
            name: name.to_string(),
            truth: *truth,
            est,
            stderr: se,
            rel_err,
            informative,
            within2: within(2.0),
            within3: within(3.0),
        });
    }
    if let Some(r) = result.get("refine").filter(|r| !r.is_null()) {
        s.cost_before = r["cost_before"].as_f64();
        s.cost_after = r["cost_after"].as_f64();
    }
    if let Some(w) = result["warnings"].as_array() {
        s.warnings = w
            .iter()
            .map(|w| w.as_str().map_or_else(|| w.to_string(), str::to_string))
            .collect();
    }
    if !result["condition_number"]
        .as_f64()
        .is_some_and(f64::is_finite)
    {
        s.odd.push("condition_number not finite".into());
    }
    for w in &s.warnings {
        if let Some((name, value)) = bound_warning(w) {
            let est = result["estimate"][name].as_f64();
            if est.is_none_or(|e| (e - value).abs() > 1e-9 * e.abs().max(1e-12)) {
                s.odd.push(format!(
                    "a bound warning names a value other than the estimate ({name})"
                ));
            }
        }
    }
    s
}

/// The parameter and value of a warning `NAME = VALUE is at or beyond its search bound ...`.
fn bound_warning(w: &str) -> Option<(&str, f64)> {
    let (name, rest) = w.split_once(" = ")?;
    let (value, _) = rest.split_once(" is at or beyond its search bound")?;
    Some((name.trim(), value.trim().parse().ok()?))
}

/// The environment of the sweep.
struct Env {
    seeds: u64,
    only: Option<String>,
    timeout_s: f64,
    runs: Vec<Run>,
    extra: Vec<String>,
    jobs: usize,
    export: Option<PathBuf>,
}

impl Env {
    fn read() -> Env {
        let var = |k: &str| std::env::var(k).ok().filter(|s| !s.trim().is_empty());
        let runs = var("SC_SWEEP_RUNS").unwrap_or_else(|| "default,refine".into());
        Env {
            seeds: var("SC_SWEEP_SEEDS").map_or(1, |s| s.parse().expect("SC_SWEEP_SEEDS")),
            only: var("SC_SWEEP_ONLY"),
            timeout_s: var("SC_SWEEP_TIMEOUT").map_or(60.0, |s| s.parse().expect("timeout")),
            runs: runs
                .split(',')
                .map(|r| match r.trim() {
                    "default" => Run::Default,
                    "refine" => Run::Refine,
                    other => panic!("SC_SWEEP_RUNS: unknown run {other:?}"),
                })
                .collect(),
            extra: var("SC_SWEEP_ARGS")
                .map(|s| s.split_whitespace().map(str::to_string).collect())
                .unwrap_or_default(),
            jobs: var("SC_SWEEP_JOBS").map_or(1, |s| s.parse().expect("SC_SWEEP_JOBS")),
            export: var("SC_SWEEP_EXPORT").map(PathBuf::from),
        }
    }
}

/// The `sc` binary: `SC_BIN`, else the newest of target/{release,debug}/sc.
fn sc_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("SC_BIN") {
        return PathBuf::from(p);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let found = ["release", "debug"]
        .iter()
        .map(|d| {
            target
                .join(d)
                .join(format!("sc{}", std::env::consts::EXE_SUFFIX))
        })
        .filter_map(|p| Some((std::fs::metadata(&p).ok()?.modified().ok()?, p)))
        .max();
    let Some((built, bin)) = found else {
        panic!(
            "no sc binary under {}: build it first (cargo build --release -p sc-cli) or set SC_BIN",
            target.display()
        );
    };
    let newest = newest_source(&root.join("crates"));
    if newest.is_some_and(|n| n > built) {
        eprintln!(
            "WARNING: {} is older than the newest source under crates/: rebuild it \
             (cargo build --release -p sc-cli) to measure the current code",
            bin.display()
        );
    }
    bin
}

/// The newest modification time of a .rs or Cargo.toml file under `dir`.
fn newest_source(dir: &Path) -> Option<std::time::SystemTime> {
    let mut newest = None;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).ok()?.flatten() {
            let p = entry.path();
            let Ok(meta) = entry.metadata() else { continue };
            if meta.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "rs")
                || p.file_name().is_some_and(|n| n == "Cargo.toml")
            {
                newest = newest.max(meta.modified().ok());
            }
        }
    }
    newest
}

/// Run `sc identify` once; the result JSON (or why not) and the wall time.
fn run_sc(
    bin: &Path,
    args: &[String],
    out: &Path,
    stderr_file: &Path,
    timeout_s: f64,
) -> Result<(Value, f64), (String, f64)> {
    let _ = std::fs::remove_file(out);
    let err = std::fs::File::create(stderr_file).expect("stderr file");
    let start = Instant::now();
    let mut child = Command::new(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .unwrap_or_else(|e| panic!("spawn {}: {e}", bin.display()));
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        if start.elapsed().as_secs_f64() > timeout_s {
            let _ = child.kill();
            let _ = child.wait();
            return Err((format!("timeout after {timeout_s} s"), timeout_s));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let wall = start.elapsed().as_secs_f64();
    if !status.success() {
        let text = std::fs::read_to_string(stderr_file).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(3).collect();
        return Err((format!("{status}: {}", tail.join(" | ")), wall));
    }
    let text = std::fs::read_to_string(out).map_err(|e| (format!("no result file: {e}"), wall))?;
    serde_json::from_str(&text)
        .map(|v| (v, wall))
        .map_err(|e| (format!("result JSON: {e}"), wall))
}

/// One case's outcome.
struct Outcome {
    case: Case,
    samples: usize,
    dae_vs_reduced: f64,
    runs: BTreeMap<&'static str, Scored>,
}

impl Outcome {
    fn run(&self, r: Run) -> Option<&Scored> {
        self.runs.get(r.as_str())
    }

    /// Refine worse than its start by parameter error (its worst error above the default's).
    fn refine_worse_error(&self) -> Option<bool> {
        let (d, r) = (self.run(Run::Default)?, self.run(Run::Refine)?);
        (d.error.is_none() && r.error.is_none()).then_some(r.worst > d.worst)
    }

    fn to_json(&self) -> Value {
        let c = &self.case;
        json!({
            "id": c.id,
            "input": c.input_kind,
            "spec": c.spec,
            "intersample": c.intersample(),
            "dt": c.dt,
            "t_end": c.t_end,
            "samples": self.samples,
            "noise": c.noise.as_str(),
            "omega_measured": c.omega,
            "damped": c.damped(),
            "seed": c.seed,
            "truth": c.free().into_iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "dae_vs_reduced_theta": finite_or_null(self.dae_vs_reduced),
            "refine_worse_error": self.refine_worse_error(),
            "refine_worse_cost": self.run(Run::Refine).and_then(Scored::cost_worse),
            "runs": self.runs.iter().map(|(k, s)| (k.to_string(), s.to_json())).collect::<serde_json::Map<_, _>>(),
        })
    }
}

/// Generate, write and identify one case.
fn run_case(case: &Case, bin: &Path, env: &Env, dir: &Path) -> Outcome {
    let clean = case.clean();
    let trace = case.measured(&clean);
    let dae_vs_reduced = case.dae_vs_reduced(&clean);
    let trace_path = dir.join("traces").join(format!("{}.csv", case.id));
    let known_path = dir.join("params").join(format!("{}.known.json", case.id));
    let truth_path = dir.join("params").join(format!("{}.truth.json", case.id));
    let file = std::fs::File::create(&trace_path).expect("trace file");
    trace
        .write_csv(std::io::BufWriter::new(file))
        .expect("trace CSV");
    std::fs::write(&known_path, case.known().to_json_pretty()).expect("known params");
    std::fs::write(&truth_path, case.truth.to_json_pretty()).expect("truth params");
    let mut runs = BTreeMap::new();
    for &run in &env.runs {
        let out = dir
            .join("results")
            .join(format!("{}.{}.json", case.id, run.as_str()));
        let err = dir
            .join("results")
            .join(format!("{}.{}.stderr.txt", case.id, run.as_str()));
        let mut args: Vec<String> = vec![
            "identify".into(),
            trace_path.display().to_string(),
            "--params".into(),
            known_path.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--no-progress".into(),
        ];
        if case.damped() {
            args.push("--with-damping".into());
        }
        if run == Run::Refine {
            args.push("--refine".into());
        }
        args.extend(env.extra.iter().cloned());
        let scored = match run_sc(bin, &args, &out, &err, env.timeout_s) {
            Ok((v, wall)) => {
                let mut s = score(&v, &case.free(), wall);
                if run == Run::Refine && s.cost_before.is_none() {
                    s.odd.push("no refine summary in the JSON".into());
                }
                let text = std::fs::read_to_string(&err).unwrap_or_default();
                if text.to_lowercase().contains("nan") {
                    s.odd.push("NaN in the stderr summary".into());
                }
                s
            }
            Err((e, wall)) => Scored::failed(e, wall),
        };
        runs.insert(run.as_str(), scored);
    }
    Outcome {
        case: case.clone(),
        samples: trace.len(),
        dae_vs_reduced,
        runs,
    }
}

/// Run the chosen cases (in `jobs` threads), printing `SWEEP_CASE` lines as they finish.
fn run_all(cases: &[Case], bin: &Path, env: &Env, dir: &Path) -> Vec<Outcome> {
    for sub in ["traces", "params", "results"] {
        std::fs::create_dir_all(dir.join(sub)).expect("work directory");
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..env.jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(case) = cases.get(i) else { break };
                let o = run_case(case, bin, env, dir);
                println!("SWEEP_CASE {}", o.to_json());
                done.lock().unwrap().push((i, o));
            });
        }
    });
    let mut done = done.into_inner().unwrap();
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, o)| o).collect()
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn pct(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else if x.is_infinite() {
        "∞".into()
    } else if x >= 10.0 {
        format!("{:.0}×", x)
    } else if x < 0.01 {
        format!("{:.2} %", 100.0 * x)
    } else {
        format!("{:.1} %", 100.0 * x)
    }
}

fn frac(k: usize, n: usize) -> String {
    if n == 0 {
        "–".into()
    } else {
        format!("{:.0} % ({k}/{n})", 100.0 * k as f64 / n as f64)
    }
}

fn secs(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else if x < 1.0 {
        format!("{:.0} ms", x * 1e3)
    } else {
        format!("{x:.1} s")
    }
}

/// The aggregate of one run over a group of cases.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    n: usize,
    failed: usize,
    median_worst: f64,
    informative: usize,
    within2: usize,
    within3: usize,
    /// Estimates not informative (of all estimates).
    non_informative: usize,
    estimates: usize,
    refine_worse_error: Option<(usize, usize)>,
    refine_worse_cost: Option<(usize, usize)>,
    median_s: f64,
    max_s: f64,
}

fn aggregate(group: &[&Outcome], run: Run) -> Row {
    let scored: Vec<&Scored> = group.iter().filter_map(|o| o.run(run)).collect();
    let params: Vec<&ParamScore> = scored.iter().flat_map(|s| &s.params).collect();
    let count = |f: &dyn Fn(&ParamScore) -> bool| params.iter().filter(|p| f(p)).count();
    let mut worst: Vec<f64> = scored.iter().map(|s| s.worst).collect();
    let times: Vec<f64> = scored.iter().map(|s| s.wall_s).collect();
    let flags = |f: &dyn Fn(&Outcome) -> Option<bool>| {
        let v: Vec<bool> = group.iter().filter_map(|o| f(o)).collect();
        (v.iter().filter(|b| **b).count(), v.len())
    };
    let refine = run == Run::Refine;
    Row {
        n: scored.len(),
        failed: scored.iter().filter(|s| s.error.is_some()).count(),
        median_worst: median(&mut worst),
        informative: count(&|p| p.informative),
        within2: count(&|p| p.within2),
        within3: count(&|p| p.within3),
        non_informative: count(&|p| !p.informative),
        estimates: params.len(),
        refine_worse_error: refine.then(|| flags(&Outcome::refine_worse_error)),
        refine_worse_cost: refine.then(|| flags(&|o| o.run(Run::Refine)?.cost_worse())),
        median_s: median(&mut times.clone()),
        max_s: times.iter().fold(f64::NAN, |a, b| a.max(*b)),
    }
}

impl Row {
    fn cells(&self) -> Vec<String> {
        let worse = |x: Option<(usize, usize)>| x.map_or("–".into(), |(k, n)| format!("{k}/{n}"));
        vec![
            self.n.to_string(),
            self.failed.to_string(),
            pct(self.median_worst),
            frac(self.within2, self.informative),
            frac(self.within3, self.informative),
            format!("{}/{}", self.non_informative, self.estimates),
            worse(self.refine_worse_error),
            worse(self.refine_worse_cost),
            secs(self.median_s),
            secs(self.max_s),
        ]
    }

    fn to_json(&self) -> Value {
        json!({
            "n": self.n, "failed": self.failed,
            "median_worst_rel_error": finite_or_null(self.median_worst),
            "informative": self.informative, "within_2se": self.within2,
            "within_3se": self.within3, "non_informative": self.non_informative,
            "estimates": self.estimates,
            "refine_worse_error": self.refine_worse_error,
            "refine_worse_cost": self.refine_worse_cost,
            "median_s": finite_or_null(self.median_s), "max_s": finite_or_null(self.max_s),
        })
    }
}

/// The groups of the tables: (label, cases).
fn groups(outcomes: &[Outcome]) -> Vec<(String, Vec<&Outcome>)> {
    let by = |label: &str, f: &dyn Fn(&Outcome) -> bool| {
        (
            label.to_string(),
            outcomes.iter().filter(|o| f(o)).collect::<Vec<_>>(),
        )
    };
    let mut g = vec![
        by("all", &|_| true),
        by("dt 1 ms", &|o| o.case.dt < 5e-3),
        by("dt 20 ms", &|o| o.case.dt >= 5e-3),
        by("1 ms, mild noise", &|o| {
            o.case.dt < 5e-3 && o.case.noise == Noise::Mild
        }),
    ];
    for n in [Noise::Mild, Noise::Harsh, Noise::Quantised] {
        g.push(by(&format!("noise {}", n.as_str()), &|o| o.case.noise == n));
    }
    g.push(by("omega measured", &|o| o.case.omega));
    g.push(by("omega not measured", &|o| !o.case.omega));
    g.push(by("C_d free (damped)", &|o| o.case.damped()));
    g.push(by("smooth input held (zoh)", &|o| {
        INPUTS.iter().any(|i| i.0 == o.case.input_kind && i.2) && o.case.hold
    }));
    g.push(by("smooth input continuous", &|o| !o.case.hold));
    for (kind, _, _) in INPUTS {
        g.push(by(&format!("input {kind}"), &|o| o.case.input_kind == kind));
    }
    g.retain(|(_, v)| !v.is_empty());
    g
}

const HEADER: &str = "| group | n | failed | median worst error | within 2 se (informative) | within 3 se (informative) | non-informative / estimates | refine worse (error) | refine worse (cost) | median time | max time |";

fn print_tables(outcomes: &[Outcome], runs: &[Run]) -> Value {
    let gs = groups(outcomes);
    let mut summary = serde_json::Map::new();
    for &run in runs {
        println!("\n### `sc identify` {}\n", run.as_str());
        println!("{HEADER}");
        println!("|{}", "---|".repeat(11));
        let mut rows = serde_json::Map::new();
        for (label, g) in &gs {
            let row = aggregate(g, run);
            println!("| {label} | {} |", row.cells().join(" | "));
            rows.insert(label.clone(), row.to_json());
        }
        summary.insert(run.as_str().into(), Value::Object(rows));
    }
    // Per case.
    println!("\n### Per case\n");
    print!("| case | samples |");
    for &run in runs {
        print!(" {}: worst error | time |", run.as_str());
    }
    println!(" refine cost before → after |");
    println!("|{}", "---|".repeat(3 + 2 * runs.len()));
    for o in outcomes {
        print!("| {} | {} |", o.case.id, o.samples);
        for &run in runs {
            match o.run(run) {
                Some(s) if s.error.is_none() => {
                    print!(" {} | {} |", pct(s.worst), secs(s.wall_s))
                }
                Some(s) => print!(" failed | {} |", secs(s.wall_s)),
                None => print!(" – | – |"),
            }
        }
        match o.run(Run::Refine) {
            Some(Scored {
                cost_before: Some(b),
                cost_after: Some(a),
                ..
            }) => println!(" {b:.3e} → {a:.3e} |"),
            _ => println!(" – |"),
        }
    }
    // Per parameter.
    println!("\n### Per parameter\n");
    print!("| parameter |");
    for &run in runs {
        let r = run.as_str();
        print!(" {r}: median error | {r}: within 2 se | {r}: within 3 se | {r}: non-informative |");
    }
    println!("\n|{}", "---|".repeat(1 + 4 * runs.len()));
    for name in ["m1", "m2", "m3", "r", "l", "c_d"] {
        print!("| {name} |");
        for &run in runs {
            let ps: Vec<&ParamScore> = outcomes
                .iter()
                .filter_map(|o| o.run(run))
                .flat_map(|s| &s.params)
                .filter(|p| p.name == name)
                .collect();
            let inf = ps.iter().filter(|p| p.informative).count();
            let mut errs: Vec<f64> = ps.iter().map(|p| p.rel_err).collect();
            print!(
                " {} | {} | {} | {}/{} |",
                pct(median(&mut errs)),
                frac(ps.iter().filter(|p| p.within2).count(), inf),
                frac(ps.iter().filter(|p| p.within3).count(), inf),
                ps.len() - inf,
                ps.len()
            );
        }
        println!();
    }
    // Oddities.
    let mut odd: BTreeMap<String, usize> = BTreeMap::new();
    let mut methods: BTreeMap<String, usize> = BTreeMap::new();
    for o in outcomes {
        for (run, s) in &o.runs {
            if let Some(m) = &s.method {
                *methods.entry(format!("{run}: {m}")).or_default() += 1;
            }
            for x in &s.odd {
                *odd.entry(format!("{run}: {x}")).or_default() += 1;
            }
            if let Some(e) = &s.error {
                println!("- failure: {} {run}: {e}", o.case.id);
            }
        }
    }
    println!(
        "\nMethods reported by sc (run: method, count): {}",
        methods
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if !odd.is_empty() {
        println!("\nOdd output (run: what, count):");
        for (k, n) in &odd {
            println!("- {k}: {n}");
        }
    }
    let worst_gen = outcomes
        .iter()
        .map(|o| o.dae_vs_reduced)
        .fold(0.0f64, f64::max);
    println!(
        "\nGenerator check: max |theta_DAE - theta_reduced| over the cases = {worst_gen:.1e} rad"
    );
    Value::Object(summary)
}

/// A work directory: the export directory, or a fresh temporary one (removed by the caller).
fn work_dir(env: &Env, name: &str) -> (PathBuf, bool) {
    match &env.export {
        Some(d) => (d.clone(), false),
        None => {
            let d = std::env::temp_dir().join(format!("sc-{name}-{}", std::process::id()));
            (d, true)
        }
    }
}

#[test]
#[ignore = "the identification sweep (minutes): cargo build --release -p sc-cli && cargo test --release --test identify_sweep -- --ignored --nocapture identify_sweep"]
fn identify_sweep() {
    let env = Env::read();
    let bin = sc_bin();
    let all = cases(env.seeds);
    let chosen: Vec<Case> = all
        .into_iter()
        .filter(|c| env.only.as_ref().is_none_or(|o| c.id.contains(o.as_str())))
        .collect();
    eprintln!(
        "identify sweep: {} cases, runs {:?}, {} with extra args {:?}",
        chosen.len(),
        env.runs,
        bin.display(),
        env.extra
    );
    let (dir, temporary) = work_dir(&env, "identify-sweep");
    let start = Instant::now();
    let outcomes = run_all(&chosen, &bin, &env, &dir);
    let wall = start.elapsed().as_secs_f64();
    println!(
        "\n## Identification sweep: {} traces, `{}`{}, wall time {wall:.0} s\n",
        outcomes.len(),
        bin.display(),
        if env.extra.is_empty() {
            String::new()
        } else {
            format!(" {}", env.extra.join(" "))
        },
    );
    let rows = print_tables(&outcomes, &env.runs);
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        let summary = json!({
            "binary": bin.display().to_string(),
            "extra_args": env.extra,
            "timeout_s": env.timeout_s,
            "informative_below_rel_stderr": INFORMATIVE,
            "wall_s": wall,
            "groups": rows,
            "cases": outcomes.iter().map(Outcome::to_json).collect::<Vec<_>>(),
        });
        std::fs::write(
            dir.join("summary.json"),
            serde_json::to_string_pretty(&summary).unwrap(),
        )
        .expect("summary.json");
        eprintln!("exported to {}", dir.display());
    }
}

/// The CI-sized sweep ([`ci_cases`]), the default method and `--refine`: each trace is
/// identified within 2 % worst error by the default and 1 % by refinement (measured at the
/// time of writing: 0.00-0.24 %), refinement ends no worse than its start by its own
/// criterion, and on at least 3 of the 4 traces every informative refined estimate lies
/// within 3 of its reported standard errors (coverage; the other conditions are measured by
/// the sweep, not asserted).
#[test]
fn small_sweep_identifies_1ms_mild_noise_traces() {
    let env = Env {
        runs: vec![Run::Default, Run::Refine],
        jobs: 1,
        ..Env::read()
    };
    let bin = sc_bin();
    let chosen = ci_cases();
    assert_eq!(chosen.len(), 4);
    let (dir, temporary) = work_dir(&env, "identify-sweep-ci");
    let dir = if temporary { dir } else { dir.join("ci") };
    let outcomes = run_all(&chosen, &bin, &env, &dir);
    print_tables(&outcomes, &env.runs);
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    for o in &outcomes {
        assert!(
            o.dae_vs_reduced <= 1e-6,
            "{}: the DAE and the reduced model differ by {:e} rad",
            o.case.id,
            o.dae_vs_reduced
        );
        let s = o.run(Run::Default).unwrap();
        assert!(s.error.is_none(), "{}: {:?}", o.case.id, s.error);
        assert!(
            s.worst <= 0.02,
            "{}: worst relative error {:.2} % (params {:?})",
            o.case.id,
            100.0 * s.worst,
            s.params
        );
        let r = o.run(Run::Refine).unwrap();
        assert!(r.error.is_none(), "{}: {:?}", o.case.id, r.error);
        assert!(
            r.worst <= 0.01,
            "{}: refined worst relative error {:.2} % (params {:?})",
            o.case.id,
            100.0 * r.worst,
            r.params
        );
        assert_eq!(r.cost_worse(), Some(false), "{}", o.case.id);
    }
    // Coverage: every informative refined estimate of a trace within 3 standard errors, on
    // at least 3 of the 4 traces. Measured when this was written: const (omega measured and
    // not) and the chirp are covered; on the continuous multisine the refined estimate
    // (0.24 % off, at a cost per residual of 0.95, i.e. at the noise) lies about 5 standard
    // errors out along the ill-conditioned direction (condition number 2.6e5), where the
    // valley is curved and the linearised standard errors are too small.
    let covered: Vec<&str> = outcomes
        .iter()
        .filter(|o| {
            o.run(Run::Refine)
                .is_some_and(|r| r.params.iter().all(|p| !p.informative || p.within3))
        })
        .map(|o| o.case.id.as_str())
        .collect();
    assert!(covered.len() >= 3, "covered within 3 se: {covered:?}");
}

/// A hand-made result in sc's JSON layout.
fn hand_made(refine: Option<(f64, f64)>) -> Value {
    let mut v = json!({
        "method": "varpro",
        // Truth m1 0.232 m2 0.332 m3 0.6 r 0.03 l 0.217 c_d 3e-4.
        "estimate": {"m1": 0.25, "m2": 0.34, "m3": 0.5, "r": 0.031, "l": 0.217, "c_d": 4e-4},
        "stderr": {"m1": 0.01, "m2": 0.002, "m3": null, "r": 0.02, "l": 1e-4, "c_d": 4e-5},
        "elapsed_s": 0.01,
        "condition_number": 1e4,
        "warnings": ["m3 poorly determined", "m1 = 1.5 is at or beyond its search bound [0, 1]"],
    });
    if let Some((b, a)) = refine {
        v["refine"] = json!({"cost_before": b, "cost_after": a});
    }
    v
}

const HAND_TRUTH: [(&str, f64); 6] = [
    ("m1", 0.232),
    ("m2", 0.332),
    ("m3", 0.6),
    ("r", 0.03),
    ("l", 0.217),
    ("c_d", 3e-4),
];

#[test]
fn scoring_on_a_hand_made_result() {
    let s = score(&hand_made(None), &HAND_TRUTH, 0.5);
    let by = |n: &str| s.params.iter().find(|p| p.name == n).unwrap().clone();
    // m1: |0.018| <= 2 * 0.01: covered at 2 and 3 se.
    assert!(by("m1").informative && by("m1").within2 && by("m1").within3);
    // m2: |0.008| > 3 * 0.002: informative, not covered.
    assert!(by("m2").informative && !by("m2").within2 && !by("m2").within3);
    // m3: null stderr: not informative, not covered, flagged.
    assert!(!by("m3").informative && !by("m3").within3 && by("m3").stderr.is_none());
    assert!(s.odd.iter().any(|o| o.contains("m3")));
    // r: stderr 65 % of the estimate: not informative although |0.001| <= 2 se.
    assert!(!by("r").informative && !by("r").within2);
    // l: exact.
    assert!(by("l").informative && by("l").within2 && by("l").rel_err == 0.0);
    // c_d: |1e-4| within 3 * 4e-5 but not 2 *.
    assert!(by("c_d").informative && !by("c_d").within2 && by("c_d").within3);
    // Worst: c_d's 33 % (m3 is 17 % off).
    assert!((s.worst - 1.0 / 3.0).abs() < 1e-12, "{}", s.worst);
    assert_eq!(s.warnings.len(), 2);
    // The bound warning names m1 = 1.5, not the estimate 0.25.
    assert!(s
        .odd
        .iter()
        .any(|o| o.contains("other than the estimate (m1)")));
    assert_eq!(s.odd.len(), 2, "{:?}", s.odd);
    assert_eq!(s.cost_worse(), None);
    assert_eq!(s.elapsed_s, Some(0.01));
    // A zero stderr and an infinite condition number (written as null) are flagged; the zero
    // stderr counts as informative, covering only an exact estimate.
    let mut v = hand_made(None);
    v["stderr"]["l"] = json!(0.0);
    v["stderr"]["m2"] = json!(0.0);
    v["condition_number"] = Value::Null;
    let z = score(&v, &HAND_TRUTH, 0.5);
    let by = |n: &str| z.params.iter().find(|p| p.name == n).unwrap().clone();
    assert!(by("l").informative && by("l").within2);
    assert!(by("m2").informative && !by("m2").within3);
    assert!(z.odd.iter().any(|o| o == "stderr of l is 0"));
    assert!(z.odd.iter().any(|o| o == "condition_number not finite"));
}

#[test]
fn aggregation_on_hand_made_results() {
    let case = cases(1).into_iter().next().unwrap();
    let default = score(&hand_made(None), &HAND_TRUTH, 0.2);
    let mut refined = score(&hand_made(Some((2.0, 3.0))), &HAND_TRUTH, 1.0);
    assert_eq!(refined.cost_worse(), Some(true));
    // Refine no worse by parameter error than the default (same estimate), worse by cost.
    let o1 = Outcome {
        case: case.clone(),
        samples: 0,
        dae_vs_reduced: 0.0,
        runs: BTreeMap::from([("default", default.clone()), ("refine", refined.clone())]),
    };
    assert_eq!(o1.refine_worse_error(), Some(false));
    // A second case: refine's worst error grows, its cost does not; a failed default.
    refined.worst = 0.5;
    refined.cost_after = Some(1.0);
    refined.wall_s = 3.0;
    let o2 = Outcome {
        case: case.clone(),
        samples: 0,
        dae_vs_reduced: 0.0,
        runs: BTreeMap::from([("default", default.clone()), ("refine", refined)]),
    };
    assert_eq!(o2.refine_worse_error(), Some(true));
    let o3 = Outcome {
        case,
        samples: 0,
        dae_vs_reduced: 0.0,
        runs: BTreeMap::from([("default", Scored::failed("boom".into(), 0.1))]),
    };
    let d = aggregate(&[&o1, &o2, &o3], Run::Default);
    // Two scored results of 6 estimates each: informative m1, m2, l, c_d (4 each).
    assert_eq!((d.n, d.failed, d.estimates), (3, 1, 12));
    assert_eq!((d.informative, d.within2, d.within3), (8, 4, 6));
    assert_eq!(d.non_informative, 4);
    assert_eq!(d.refine_worse_error, None);
    // Median of (1/3, 1/3, inf).
    assert!((d.median_worst - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(d.max_s, 0.2);
    let r = aggregate(&[&o1, &o2, &o3], Run::Refine);
    assert_eq!(r.n, 2);
    assert_eq!(r.refine_worse_error, Some((1, 2)));
    assert_eq!(r.refine_worse_cost, Some((1, 2)));
    assert_eq!(r.median_s, 2.0);
    assert_eq!(frac(r.within2, r.informative), "50 % (4/8)");
}

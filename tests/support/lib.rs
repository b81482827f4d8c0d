//! Shared helpers for the workspace-level integration tests in `tests/`: an energy-and-work
//! wrapper around the crank system, and small numeric utilities.

use nalgebra::SVector;
use sc_core::integrate::{integrate, Method, Solution, System};
use sc_core::simulate::{CrankMode, CrankSystem};
use sc_core::{Input, Model};

/// The crank system with a fourth state: the work W(t) done by the non-conservative torques,
/// W' = power(theta, theta_dot, tau) ([`Model::power`]). Along any trajectory the work-energy
/// balance says T + V - W is constant.
pub struct WithWork<'a> {
    /// The model.
    pub model: &'a Model,
    /// The wrapped system.
    pub inner: CrankSystem<'a>,
}

impl<'a> WithWork<'a> {
    /// Wrap a model and an input.
    pub fn new(model: &'a Model, input: &'a Input) -> Self {
        WithWork {
            model,
            inner: CrankSystem::new(model, input),
        }
    }

    /// Total mechanical energy T + V (J) at a state.
    pub fn energy(&self, y: &SVector<f64, 4>) -> f64 {
        self.model.kinetic_energy(y[0], y[1]) + self.model.potential_energy(y[0])
    }

    /// Integrate and return the solution (states with the work as the 4th component).
    pub fn run(
        &self,
        times: &[f64],
        theta0: f64,
        omega0: f64,
        method: Method,
    ) -> Solution<4, CrankMode> {
        integrate(
            self,
            times,
            SVector::from([theta0, omega0, 0.0, 0.0]),
            method,
        )
        .expect("integration succeeds")
    }
}

fn head(y: &SVector<f64, 4>) -> SVector<f64, 3> {
    SVector::from([y[0], y[1], y[2]])
}

impl System<4> for WithWork<'_> {
    type Mode = CrankMode;
    fn initial_mode(&self, t: f64, y: &SVector<f64, 4>) -> CrankMode {
        self.inner.initial_mode(t, &head(y))
    }
    fn derivative(&self, t: f64, y: &SVector<f64, 4>, mode: CrankMode) -> SVector<f64, 4> {
        let h = head(y);
        let d = self.inner.derivative(t, &h, mode);
        let omega = if mode == CrankMode::Stuck { 0.0 } else { y[1] };
        let p = self
            .model
            .power(y[0], omega, self.inner.motor_torque(t, &h));
        SVector::from([d[0], d[1], d[2], p])
    }
    fn guard(&self, t: f64, y: &SVector<f64, 4>, mode: CrankMode) -> f64 {
        self.inner.guard(t, &head(y), mode)
    }
    fn switch(&self, t: f64, y: &SVector<f64, 4>, mode: CrankMode) -> (SVector<f64, 4>, CrankMode) {
        let (h, m) = self.inner.switch(t, &head(y), mode);
        (SVector::from([h[0], h[1], h[2], y[3]]), m)
    }
    fn kink(&self, y: &SVector<f64, 4>) -> f64 {
        self.inner.kink(&head(y))
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.inner.next_breakpoint(t)
    }
}

/// Sample times k dt, k = 0..=n.
pub fn grid(t_end: f64, dt: f64) -> Vec<f64> {
    let n = (t_end / dt).round() as usize;
    (0..=n).map(|k| k as f64 * dt).collect()
}

/// Largest absolute difference of two equally long slices.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// How a generated trace is measured.
#[derive(Debug, Clone, Copy)]
pub struct Generated<'a> {
    /// Effects hidden in the truth, JSON (the `effects` object of docs/formats.md#params-json).
    pub effects: &'a str,
    /// Input profile spec (`--input`), sampled at `dt` and held like a digital drive.
    pub input: &'a str,
    /// Duration, s.
    pub t_end: f64,
    /// Sample period, s.
    pub dt: f64,
    /// Encoder counts per revolution (quantisation), if any.
    pub counts_per_rev: Option<u32>,
    /// Gaussian noise on theta, rad.
    pub theta_noise: f64,
    /// Gaussian noise on omega, rad/s; None: omega not measured.
    pub omega_noise: Option<f64>,
    /// Noise seed.
    pub seed: u64,
}

impl Generated<'_> {
    /// The truth: the paper's parameters with the hidden effects.
    pub fn truth(&self) -> sc_core::Params {
        let mut p = sc_core::Params::paper();
        p.effects = serde_json::from_str(self.effects).expect("effects JSON");
        p
    }

    /// The measured trace: the truth integrated by the adaptive Dormand-Prince integrator
    /// (rtol 1e-10, not the model being fitted at its step), then measured.
    pub fn trace(&self) -> sc_core::Trace {
        sc_core::measure::Measurement {
            counts_per_rev: self.counts_per_rev,
            theta_noise: self.theta_noise,
            omega_noise: self.omega_noise.unwrap_or(0.0),
            drop_omega: self.omega_noise.is_none(),
            drop_alpha: true,
            drop_slider: true,
            seed: self.seed,
        }
        .apply(&self.clean())
    }

    /// The truth before measurement: every channel exact, alpha the model's acceleration.
    pub fn clean(&self) -> sc_core::Trace {
        let opts = sc_core::SimOptions {
            t_end: self.t_end,
            dt: self.dt,
            method: Method::adaptive(1e-10),
            ..sc_core::SimOptions::default()
        };
        let input = Input::parse(self.input, self.t_end)
            .expect("input spec")
            .held(&opts.sample_times().expect("options"));
        sc_core::simulate(&self.truth(), &input, &opts)
            .expect("simulation")
            .trace
    }
}

/// What a sweep's child process gave back ([`run_child`]).
pub enum ChildOutcome {
    /// The `SWEEP_RESULT {json}` line's JSON text, and the wall time, s.
    Result(String, f64),
    /// Killed after the timeout, s.
    Timeout(f64),
    /// Exited without a result line (a panic): its exit status and wall time, s.
    NoResult(String, f64),
}

/// Run one case of an ignored sweep test in a child process: this test binary again, running
/// only `test` with `SC_SWEEP_CHILD=index:seed`, killed after `timeout_s`, so that a call that
/// never returns is counted as a failure instead of stopping the sweep. The child prints its
/// result as one line `SWEEP_RESULT {json}` (the harness may print `test ... ` before it).
pub fn run_child(test: &str, index: usize, seed: u64, timeout_s: f64) -> ChildOutcome {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let exe = std::env::current_exe().expect("test binary");
    let mut child = Command::new(exe)
        .args([
            test,
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("SC_SWEEP_CHILD", format!("{index}:{seed}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn the case");
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        if start.elapsed().as_secs_f64() > timeout_s {
            let _ = child.kill();
            let _ = child.wait();
            return ChildOutcome::Timeout(timeout_s);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    let mut out = String::new();
    if let Some(mut so) = child.stdout.take() {
        let _ = so.read_to_string(&mut out);
    }
    let tag = "SWEEP_RESULT ";
    let elapsed = start.elapsed().as_secs_f64();
    match out
        .lines()
        .find_map(|l| l.find(tag).map(|i| l[i + tag.len()..].to_string()))
    {
        Some(line) => ChildOutcome::Result(line, elapsed),
        None => ChildOutcome::NoResult(status.to_string(), elapsed),
    }
}

/// The environment of an ignored sweep test: `SC_SWEEP_CHILD=index:seed` (child mode, one
/// case), `SC_SWEEP_SEEDS` (default 3), `SC_SWEEP_TIMEOUT` in s (default 30) and
/// `SC_SWEEP_ONLY` (a substring of the scenario ids to run).
pub struct SweepEnv {
    /// The case to run in child mode.
    pub child: Option<(usize, u64)>,
    /// Seeds per scenario.
    pub seeds: u64,
    /// Seconds before a case is killed.
    pub timeout_s: f64,
    /// Only the scenarios whose id contains this.
    pub only: Option<String>,
}

impl SweepEnv {
    /// Read the variables.
    pub fn read() -> Self {
        let num = |key: &str| std::env::var(key).ok().and_then(|s| s.parse::<f64>().ok());
        SweepEnv {
            child: std::env::var("SC_SWEEP_CHILD").ok().map(|spec| {
                let (i, seed) = spec.split_once(':').expect("index:seed");
                (i.parse().expect("index"), seed.parse().expect("seed"))
            }),
            seeds: num("SC_SWEEP_SEEDS").map_or(3, |v| v as u64),
            timeout_s: num("SC_SWEEP_TIMEOUT").unwrap_or(30.0),
            only: std::env::var("SC_SWEEP_ONLY").ok(),
        }
    }

    /// The scenarios to run with their index in the full list (seeds depend on the index, so a
    /// filtered re-run reproduces).
    pub fn chosen<'a, S>(&self, all: &'a [S], id: impl Fn(&S) -> &str) -> Vec<(usize, &'a S)> {
        all.iter()
            .enumerate()
            .filter(|(_, s)| {
                self.only
                    .as_ref()
                    .is_none_or(|o| id(s).contains(o.as_str()))
            })
            .collect()
    }
}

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

/// An independent two-coordinate formulation of the slider-crank, state (phi, theta, phi_dot,
/// theta_dot) with a Lagrange multiplier for the loop constraint r sin theta = l sin phi (the
/// paper's Eq. 27 in the corrected sign convention of docs/physics.md#misprints, item 1), written from the
/// Lagrangian without any of sc-core's dynamics (only its integrator is used). It carries the
/// known slider load (Coulomb friction f_b, force f_e) and the one effect it models, crank
/// viscous damping C_d (`crank_viscous_damping`: a torque -C_d theta_dot on theta's generalised
/// force, Eq. 49). Any other effect in the parameters panics ([`Dae::new`]).
///
/// The slider's Coulomb friction is -f_b sgn(v_B), with no static friction (a crank that would
/// stick in sc's reduced model chatters here; the sweep checks agreement with the reduced model
/// case by case).
pub struct Dae<'a> {
    /// The parameters (mechanism, motor, load, g, and C_d from the effects).
    pub p: &'a sc_core::Params,
    /// The input current profile, A.
    pub input: &'a Input,
    /// Crank viscous damping C_d, N m s/rad (0 without the effect).
    pub c_d: f64,
}

impl<'a> Dae<'a> {
    /// The formulation for `p` driven by `input`. Panics on effects other than
    /// `crank_viscous_damping`.
    pub fn new(p: &'a sc_core::Params, input: &'a Input) -> Self {
        let ids = p.effects.identifiers();
        assert!(
            ids.iter().all(|id| *id == "crank_viscous_damping"),
            "the DAE models crank_viscous_damping only, got {ids:?}"
        );
        let c_d = p.effects.crank_viscous_damping.map_or(0.0, |e| e.c_d);
        Dae { p, input, c_d }
    }

    /// Slider velocity from the two coordinates (x_B = r cos theta + l cos phi), m/s.
    pub fn slider_velocity(&self, y: &SVector<f64, 4>) -> f64 {
        let m = &self.p.mechanism;
        -m.r * y[1].sin() * y[3] - m.l * y[0].sin() * y[2]
    }

    /// Accelerations (phi_dd, theta_dd) and the multiplier from
    /// [[M, Phi_Q^T], [Phi_Q, 0]] [Q_dd; lambda] = [Q_gen - N; gamma].
    pub fn solve(&self, t: f64, y: &SVector<f64, 4>) -> nalgebra::Vector3<f64> {
        let m = &self.p.mechanism;
        let (m1, m2, m3, r, l) = (m.m1, m.m2, m.m3, m.r, m.l);
        let (jm, bm, kt, g) = (self.p.motor.jm, self.p.motor.bm, self.p.motor.kt, self.p.g);
        let (phi, th, phid, thd) = (y[0], y[1], y[2], y[3]);
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = th.sin_cos();
        let a = m2 * l * l / 3.0 + m3 * l * l * sp * sp;
        let b = m1 * r * r / 2.0 + (m2 + m3) * r * r * st * st;
        let e = (m2 / 2.0 + m3) * r * l * st * sp;
        let kw = m3 * l * l * phid * phid * sp * cp
            + (m2 / 2.0 + m3) * r * l * thd * thd * ct * sp
            + 0.5 * m2 * g * l * cp;
        let pw = (m2 / 2.0 + m3) * r * l * phid * phid * st * cp
            + (m2 + m3) * r * r * thd * thd * st * ct;
        let vb = self.slider_velocity(y);
        let f = self.p.load.f_e - self.p.load.f_b * vb.signum();
        let q_gen = [
            -f * l * sp,
            kt * self.input.iq(t) - (bm + self.c_d) * thd - f * r * st,
        ];
        let gamma = r * st * thd * thd - l * sp * phid * phid;
        let mat = nalgebra::Matrix3::new(a, e, -l * cp, e, b + jm, r * ct, -l * cp, r * ct, 0.0);
        let rhs = nalgebra::Vector3::new(q_gen[0] - kw, q_gen[1] - pw, gamma);
        mat.lu()
            .solve(&rhs)
            .expect("the constrained system is regular for l > r")
    }

    /// The consistent state at crank angle `theta0` and speed `omega0`: phi = asin(r sin theta
    /// / l), phi_dot = r cos theta theta_dot / (l cos phi).
    pub fn consistent_state(&self, theta0: f64, omega0: f64) -> SVector<f64, 4> {
        let (r, l) = (self.p.mechanism.r, self.p.mechanism.l);
        let phi = (r * theta0.sin() / l).asin();
        let phid = r * theta0.cos() * omega0 / (l * phi.cos());
        SVector::from([phi, theta0, phid, omega0])
    }
}

impl System<4> for Dae<'_> {
    type Mode = ();
    fn initial_mode(&self, _: f64, _: &SVector<f64, 4>) {}
    fn derivative(&self, t: f64, y: &SVector<f64, 4>, _: ()) -> SVector<f64, 4> {
        let acc = self.solve(t, y);
        SVector::from([y[2], y[3], acc[0], acc[1]])
    }
    /// The slider velocity: its sign changes (dead centres and reversals of the crank) are the
    /// jumps of the Coulomb friction, step boundaries of the integrator.
    fn kink(&self, y: &SVector<f64, 4>) -> f64 {
        self.slider_velocity(y)
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.input.next_breakpoint(t)
    }
}

/// A trace of the [`Dae`] formulation from rest at theta = 0: integrated by sc-core's adaptive
/// Dormand-Prince integrator at relative tolerance `rtol` (atol = rtol 1e-2), sampled at
/// t = k dt up to `t_end`, with columns t, theta, omega and iq = `input.iq(t_k)`, the input's
/// value at each sample (exact for a held input, e.g. [`Input::held`] on the same grid; for a
/// continuous profile the trace's iq column is its samples, not what acted between them). No
/// alpha and no slider columns.
pub fn dae_trace(
    params: &sc_core::Params,
    input: &Input,
    t_end: f64,
    dt: f64,
    rtol: f64,
) -> sc_core::Trace {
    let times = grid(t_end, dt);
    let dae = Dae::new(params, input);
    let sol = integrate(
        &dae,
        &times,
        dae.consistent_state(0.0, 0.0),
        Method::adaptive(rtol),
    )
    .expect("the DAE integrates");
    sc_core::Trace {
        theta: sol.states.iter().map(|y| y[1]).collect(),
        omega: Some(sol.states.iter().map(|y| y[3]).collect()),
        alpha: None,
        iq: times.iter().map(|&t| input.iq(t)).collect(),
        x_b: None,
        v_b: None,
        t: times,
    }
}

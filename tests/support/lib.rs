//! Shared helpers for the workspace-level integration tests in `tests/`: an energy-and-work
//! wrapper around the crank system, the paper's Sec. 5.2 run, generated traces, the DAE
//! reference formulations, sweep harness helpers and small numeric utilities.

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

/// The paper's Sec. 5.2 run (iq = 0.4 A for 2 s at 1 ms) of `p`, integrated by the adaptive
/// Dormand-Prince integrator at rtol 1e-12 (not the fitted model at its step), every channel
/// exact (alpha the model's acceleration at each sample).
pub fn paper_trace(p: &sc_core::Params) -> sc_core::Trace {
    let opts = sc_core::SimOptions {
        method: Method::adaptive(1e-12),
        ..sc_core::SimOptions::default()
    };
    sc_core::simulate(p, &Input::parse("const:0.4", 2.0).unwrap(), &opts)
        .unwrap()
        .trace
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
        self.measured(&self.clean())
    }

    /// [`Generated::trace`] with the profile's samples joined by straight lines instead of
    /// held (a sampled continuous current, which the `foh` reading reproduces exactly).
    pub fn trace_linear(&self) -> sc_core::Trace {
        self.measured(&self.clean_with(true))
    }

    fn measured(&self, clean: &sc_core::Trace) -> sc_core::Trace {
        sc_core::measure::Measurement {
            counts_per_rev: self.counts_per_rev,
            theta_noise: self.theta_noise,
            omega_noise: self.omega_noise.unwrap_or(0.0),
            drop_omega: self.omega_noise.is_none(),
            drop_alpha: true,
            drop_slider: true,
            seed: self.seed,
        }
        .apply(clean)
    }

    /// The truth before measurement: every channel exact, alpha the model's acceleration.
    pub fn clean(&self) -> sc_core::Trace {
        self.clean_with(false)
    }

    /// [`Generated::clean`], the profile's samples held or (`linear`) joined by lines.
    fn clean_with(&self, linear: bool) -> sc_core::Trace {
        let opts = sc_core::SimOptions {
            t_end: self.t_end,
            dt: self.dt,
            method: Method::adaptive(1e-10),
            ..sc_core::SimOptions::default()
        };
        let held = Input::parse(self.input, self.t_end)
            .expect("input spec")
            .held(&opts.sample_times().expect("options"));
        let input = match held {
            Input::Csv { file, t, iq } if linear => Input::Linear { file, t, iq },
            other => other,
        };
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

/// A disturbance outside the effect catalogue, added to the [`Dae`]'s physics (the diagnosis
/// sweep's out-of-catalogue cases): none of them is a catalogue shape.
#[derive(Debug, Clone, PartialEq)]
pub enum Disturbance {
    /// Hidden current pulses `(start s, width s, amplitude A)` added to the delivered current
    /// (the recorded iq does not show them); their edges are breakpoints.
    CurrentPulses(Vec<(f64, f64, f64)>),
    /// A slider force `amp sin(2 pi x_B / wavelength + psi)` (N), periodic in the slider
    /// position (a wavy guide), not in the crank angle.
    PeriodicSliderLoad {
        /// N.
        amp: f64,
        /// m.
        wavelength: f64,
        /// rad.
        psi: f64,
    },
    /// Crank torque bursts: `amp sin(2 pi freq (t - t0))` under a raised-cosine window over each
    /// `(t0, width)` (N m, Hz, s).
    TorqueBursts {
        /// The windows `(t0 s, width s)`.
        windows: Vec<(f64, f64)>,
        /// N m.
        amp: f64,
        /// Hz.
        freq: f64,
    },
    /// A dead zone in the delivered current: `i -> sgn(i) max(|i| - width, 0)` (A).
    CurrentDeadZone {
        /// A.
        width: f64,
    },
    /// Current ripple at a fixed frequency in time: `i + amp sin(2 pi freq t + psi)` delivered.
    CurrentRipple {
        /// A.
        amp: f64,
        /// Hz.
        freq: f64,
        /// rad.
        psi: f64,
    },
    /// A friction bump at one crank angle: an extra Coulomb torque of capacity
    /// `peak exp(-wrap(theta - theta0)^2 / (2 width^2))` (N m) opposing the crank's motion.
    FrictionBump {
        /// N m.
        peak: f64,
        /// rad.
        theta0: f64,
        /// rad.
        width: f64,
    },
    /// Raised-cosine slider force pulses `(start s, width s, amplitude N)` along +X.
    SliderPulses(Vec<(f64, f64, f64)>),
}

fn raised_cosine(t: f64, t0: f64, w: f64) -> f64 {
    if t < t0 || t >= t0 + w {
        0.0
    } else {
        0.5 * (1.0 - (2.0 * std::f64::consts::PI * (t - t0) / w).cos())
    }
}

impl Disturbance {
    /// The delivered current for the commanded `iq` at `t`, A.
    pub fn current(&self, t: f64, iq: f64) -> f64 {
        match self {
            Disturbance::CurrentPulses(ps) => {
                iq + ps
                    .iter()
                    .filter(|(p, w, _)| t >= *p && t < p + w)
                    .map(|(_, _, a)| a)
                    .sum::<f64>()
            }
            Disturbance::CurrentDeadZone { width } => iq.signum() * (iq.abs() - width).max(0.0),
            Disturbance::CurrentRipple { amp, freq, psi } => {
                iq + amp * (2.0 * std::f64::consts::PI * freq * t + psi).sin()
            }
            _ => iq,
        }
    }

    /// An extra slider force along +X at slider position `x_b` and time `t`, N.
    pub fn slider_force(&self, t: f64, x_b: f64) -> f64 {
        match self {
            Disturbance::PeriodicSliderLoad {
                amp,
                wavelength,
                psi,
            } => amp * (2.0 * std::f64::consts::PI * x_b / wavelength + psi).sin(),
            Disturbance::SliderPulses(ps) => ps
                .iter()
                .map(|(t0, w, a)| a * raised_cosine(t, *t0, *w))
                .sum(),
            _ => 0.0,
        }
    }

    /// An extra smooth crank torque at `t`, N m.
    pub fn crank_torque(&self, t: f64) -> f64 {
        match self {
            Disturbance::TorqueBursts { windows, amp, freq } => windows
                .iter()
                .map(|(t0, w)| {
                    amp * raised_cosine(t, *t0, *w)
                        * (2.0 * std::f64::consts::PI * freq * (t - t0)).sin()
                })
                .sum(),
            _ => 0.0,
        }
    }

    /// An extra Coulomb capacity on the crank at angle `theta`, N m (>= 0).
    pub fn capacity(&self, theta: f64) -> f64 {
        match self {
            Disturbance::FrictionBump {
                peak,
                theta0,
                width,
            } => {
                let tau = 2.0 * std::f64::consts::PI;
                let d = (theta - theta0).rem_euclid(tau);
                let d = if d > std::f64::consts::PI { d - tau } else { d };
                peak * (-d * d / (2.0 * width * width)).exp()
            }
            _ => 0.0,
        }
    }

    /// The first edge of a pulse or window strictly after `t`.
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let edges: Vec<f64> = match self {
            Disturbance::CurrentPulses(ps) | Disturbance::SliderPulses(ps) => {
                ps.iter().flat_map(|(t0, w, _)| [*t0, t0 + w]).collect()
            }
            Disturbance::TorqueBursts { windows, .. } => {
                windows.iter().flat_map(|(t0, w)| [*t0, t0 + w]).collect()
            }
            _ => Vec::new(),
        };
        edges.into_iter().filter(|e| *e > t).min_by(f64::total_cmp)
    }
}

/// How the [`Dae`]'s Coulomb terms take their sign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CoulombSign {
    /// From the state: the slider's friction from sgn(v_B), the motor's from sgn(theta_dot)
    /// (the plain 4-state [`Dae`] system: no static friction).
    State,
    /// From a friction mode: `s` = +1 (crank turning forward), -1 (backward), 0 (off); the
    /// slider's friction takes s sgn(dx_B/dtheta) ([`HybridDae`]).
    Mode(f64),
}

/// An independent two-coordinate formulation of the slider-crank, state (phi, theta, phi_dot,
/// theta_dot) with a Lagrange multiplier for the loop constraint r sin theta = l sin phi (the
/// paper's Eq. 27 in the corrected sign convention of docs/physics.md#misprints, item 1), written from the
/// Lagrangian without any of sc-core's dynamics (only its integrator is used).
///
/// It carries the known slider load (Coulomb friction f_b, force f_e) and every catalogue
/// effect (docs/formats.md#effect-catalogue), each written as a force on the two coordinates:
/// a slider force F along +X enters through x_B = r cos theta + l cos phi as the generalised
/// forces (-F l sin phi, -F r sin theta) on (phi, theta), and the constraint carries it to the
/// crank; a crank torque enters theta's generalised force; the motor terms change the
/// delivered torque. Slider forces: the load f_e and `external_slider_force` (+F_E), the
/// Coulomb friction -(f_b + f_c) sgn(v_B) (`slider_coulomb_friction`), -c_s v_B
/// (`slider_viscous_friction`) and -k_s (x_B - x0) (`slider_spring`). Crank torques: -(B_m +
/// C_d) theta_dot (`crank_viscous_damping`, Eq. 49), -tau_c sgn(theta_dot)
/// (`motor_coulomb_friction`), -mu_e g cos(theta + psi) (`crank_imbalance`, the force of the
/// potential mu_e g sin(theta + psi)) and A sin(k theta + psi) (`torque_ripple`). Delivered
/// torque: (1 + eps) K_t i_q (`torque_constant_error`), which `current_lag` makes the target
/// of a first-order lag, tau' = ((1 + eps) K_t i_q - tau)/T_c, tau(0) = 0: a fifth state, so a
/// lagged drive needs [`HybridDae`] (the 4-state [`System`] here panics on it). An optional
/// out-of-catalogue [`Disturbance`] adds to these.
///
/// As a 4-state [`System`] (the identification sweep's generator, [`dae_trace`]) the Coulomb
/// terms take their sign from the state, with no static friction (a crank that would stick in
/// sc's reduced model chatters here). [`HybridDae`] adds static friction and the lag state.
pub struct Dae<'a> {
    /// The parameters (mechanism, motor, load, g, and the effects).
    pub p: &'a sc_core::Params,
    /// The input current profile (the commanded current), A.
    pub input: &'a Input,
    /// Crank viscous damping C_d, N m s/rad (0 without the effect).
    pub c_d: f64,
    /// An out-of-catalogue disturbance, if any.
    pub disturbance: Option<Disturbance>,
}

impl<'a> Dae<'a> {
    /// The formulation for `p` driven by `input`.
    pub fn new(p: &'a sc_core::Params, input: &'a Input) -> Self {
        let c_d = p.effects.crank_viscous_damping.map_or(0.0, |e| e.c_d);
        Dae {
            p,
            input,
            c_d,
            disturbance: None,
        }
    }

    /// With an out-of-catalogue disturbance.
    pub fn with_disturbance(mut self, d: Option<Disturbance>) -> Self {
        self.disturbance = d;
        self
    }

    /// Slider velocity from the two coordinates (x_B = r cos theta + l cos phi), m/s.
    pub fn slider_velocity(&self, y: &SVector<f64, 4>) -> f64 {
        let m = &self.p.mechanism;
        -m.r * y[1].sin() * y[3] - m.l * y[0].sin() * y[2]
    }

    /// Slider position x_B = r cos theta + l cos phi, m.
    pub fn slider_position(&self, y: &SVector<f64, 4>) -> f64 {
        let m = &self.p.mechanism;
        m.r * y[1].cos() + m.l * y[0].cos()
    }

    /// dx_B/dtheta along the constraint (phi' = r cos theta / (l cos phi)), m/rad.
    pub fn slider_lever(&self, y: &SVector<f64, 4>) -> f64 {
        let m = &self.p.mechanism;
        let (sp, cp) = y[0].sin_cos();
        let (st, ct) = y[1].sin_cos();
        -m.r * st - m.l * sp * (m.r * ct / (m.l * cp))
    }

    /// The torque the motor is told to deliver at `t` (the target of the lag), N m:
    /// (1 + eps) K_t times the delivered current (the command, changed by a disturbance).
    pub fn target_torque(&self, t: f64) -> f64 {
        let mut iq = self.input.iq(t);
        if let Some(d) = &self.disturbance {
            iq = d.current(t, iq);
        }
        let kt = self.p.motor.kt;
        match self.p.effects.torque_constant_error {
            Some(e) => (1.0 + e.eps) * kt * iq,
            None => kt * iq,
        }
    }

    /// Accelerations (phi_dd, theta_dd) and the multiplier from
    /// [[M, Phi_Q^T], [Phi_Q, 0]] [Q_dd; lambda] = [Q_gen - N; gamma], with the Coulomb signs
    /// from the state (no static friction) and the delivered torque without lag.
    pub fn solve(&self, t: f64, y: &SVector<f64, 4>) -> nalgebra::Vector3<f64> {
        self.solve_with(t, y, self.target_torque(t), CoulombSign::State)
    }

    /// [`Dae::solve`] with a delivered motor torque `tau_motor` (N m) and a choice of the
    /// Coulomb signs.
    pub fn solve_with(
        &self,
        t: f64,
        y: &SVector<f64, 4>,
        tau_motor: f64,
        sign: CoulombSign,
    ) -> nalgebra::Vector3<f64> {
        let m = &self.p.mechanism;
        let fx = &self.p.effects;
        let (m1, m2, m3, r, l) = (m.m1, m.m2, m.m3, m.r, m.l);
        let (jm, bm, g) = (self.p.motor.jm, self.p.motor.bm, self.p.g);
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
        // The signs of the slider's and the motor's Coulomb friction.
        let (sb, sm) = match sign {
            CoulombSign::State => (vb.signum(), thd.signum()),
            CoulombSign::Mode(s) => (s * self.slider_lever(y).signum(), s),
        };
        // The slider force along +X.
        let mut f = self.p.load.f_e - self.p.load.f_b * sb;
        if let Some(e) = fx.slider_coulomb_friction {
            f -= e.f_c * sb;
        }
        if let Some(e) = fx.external_slider_force {
            f += e.f_e;
        }
        if let Some(e) = fx.slider_viscous_friction {
            f -= e.c_s * vb;
        }
        if let Some(e) = fx.slider_spring {
            f -= e.k_s * (r * ct + l * cp - e.x0);
        }
        // The torque on theta besides the slider's.
        let mut tq = tau_motor - (bm + self.c_d) * thd;
        if let Some(e) = fx.motor_coulomb_friction {
            tq -= e.tau_c * sm;
        }
        if let Some(e) = fx.crank_imbalance {
            tq -= e.mu_e * g * (th + e.psi).cos();
        }
        if let Some(e) = fx.torque_ripple {
            tq += e.a * (e.k as f64 * th + e.psi).sin();
        }
        if let Some(d) = &self.disturbance {
            f += d.slider_force(t, r * ct + l * cp);
            tq += d.crank_torque(t);
            let cap = d.capacity(th);
            if cap != 0.0 {
                tq -= cap * sm;
            }
        }
        let q_gen = [-f * l * sp, tq - f * r * st];
        let gamma = r * st * thd * thd - l * sp * phid * phid;
        let mat = nalgebra::Matrix3::new(a, e, -l * cp, e, b + jm, r * ct, -l * cp, r * ct, 0.0);
        let rhs = nalgebra::Vector3::new(q_gen[0] - kw, q_gen[1] - pw, gamma);
        mat.lu()
            .solve(&rhs)
            .expect("the constrained system is regular for l > r")
    }

    /// Whether any Coulomb term acts on the slider (its sign changes at the dead centres).
    fn slider_coulomb(&self) -> bool {
        self.p.load.f_b > 0.0
            || self
                .p
                .effects
                .slider_coulomb_friction
                .is_some_and(|e| e.f_c > 0.0)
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
        assert!(
            self.p.effects.current_lag.is_none(),
            "a current lag needs the fifth state: use HybridDae"
        );
        let acc = self.solve(t, y);
        SVector::from([y[2], y[3], acc[0], acc[1]])
    }
    /// The slider velocity: its sign changes (dead centres and reversals of the crank) are the
    /// jumps of the Coulomb friction, step boundaries of the integrator.
    fn kink(&self, y: &SVector<f64, 4>) -> f64 {
        self.slider_velocity(y)
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let a = self.input.next_breakpoint(t);
        let b = self.disturbance.as_ref().and_then(|d| d.next_breakpoint(t));
        match (a, b) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

/// Friction mode of the [`HybridDae`]: the crank turning forward or backward, or held by
/// static friction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DaeMode {
    /// theta_dot > 0.
    Forward,
    /// theta_dot < 0.
    Backward,
    /// theta_dot = phi_dot = 0 held while the Coulomb capacity holds the rest of the load.
    Stuck,
}

/// The [`Dae`] as a hybrid 5-state system (phi, theta, phi_dot, theta_dot, tau): tau the
/// delivered motor torque under `current_lag` (tau' = (target - tau)/T_c, tau(0) = 0; constant
/// and unused without it), and static friction. While the crank turns, the mode fixes the
/// Coulomb signs (the slider's friction -(f_b + f_c) s sgn(dx_B/dtheta), the motor's
/// -tau_c s, a friction bump's likewise); at theta_dot = 0 (located) the crank stops, and stays
/// held while the theta acceleration with the Coulomb terms off, a_0, lies within the
/// deceleration the whole Coulomb capacity gives, a_c (both from the constrained system at rest,
/// so both are the torques divided by the same effective inertia); otherwise it slides off in
/// the direction of a_0. Release is located where |a_0| reaches a_c. The slider's dead centres
/// (dx_B/dtheta = 0) are step boundaries.
pub struct HybridDae<'a> {
    /// The formulation.
    pub dae: Dae<'a>,
    /// T_c, s, with `current_lag`.
    pub lag: Option<f64>,
}

fn head4(y: &SVector<f64, 5>) -> SVector<f64, 4> {
    SVector::from([y[0], y[1], y[2], y[3]])
}

impl<'a> HybridDae<'a> {
    /// The hybrid system of `dae`.
    pub fn new(dae: Dae<'a>) -> Self {
        let lag = dae.p.effects.current_lag.map(|e| e.t_c);
        HybridDae { dae, lag }
    }

    /// The delivered motor torque at `t` for state `y`, N m.
    pub fn motor_torque(&self, t: f64, y: &SVector<f64, 5>) -> f64 {
        match self.lag {
            Some(_) => y[4],
            None => self.dae.target_torque(t),
        }
    }

    /// (a_0, a_c) at rest: theta's acceleration with the Coulomb terms off, and the
    /// deceleration the Coulomb capacity adds when the crank moves forward (>= 0).
    fn rest_balance(&self, t: f64, y: &SVector<f64, 5>) -> (f64, f64) {
        let rest = SVector::from([y[0], y[1], 0.0, 0.0]);
        let tau = self.motor_torque(t, y);
        let a0 = self.dae.solve_with(t, &rest, tau, CoulombSign::Mode(0.0))[1];
        let a1 = self.dae.solve_with(t, &rest, tau, CoulombSign::Mode(1.0))[1];
        (a0, a0 - a1)
    }

    fn rest_mode(&self, t: f64, y: &SVector<f64, 5>) -> DaeMode {
        let (a0, ac) = self.rest_balance(t, y);
        if a0.abs() < ac * (1.0 + 1e-12) {
            DaeMode::Stuck
        } else if a0 > 0.0 {
            DaeMode::Forward
        } else {
            DaeMode::Backward
        }
    }

    /// The consistent state at rest at theta = 0 with tau = 0.
    pub fn rest_state(&self) -> SVector<f64, 5> {
        let y = self.dae.consistent_state(0.0, 0.0);
        SVector::from([y[0], y[1], y[2], y[3], 0.0])
    }

    /// The crank's acceleration theta_dd at `t` in state `y` and mode `mode`, rad/s^2.
    pub fn alpha(&self, t: f64, y: &SVector<f64, 5>, mode: DaeMode) -> f64 {
        self.derivative(t, y, mode)[3]
    }
}

impl System<5> for HybridDae<'_> {
    type Mode = DaeMode;
    fn initial_mode(&self, t: f64, y: &SVector<f64, 5>) -> DaeMode {
        if y[3] > 0.0 {
            DaeMode::Forward
        } else if y[3] < 0.0 {
            DaeMode::Backward
        } else {
            self.rest_mode(t, y)
        }
    }
    fn derivative(&self, t: f64, y: &SVector<f64, 5>, mode: DaeMode) -> SVector<f64, 5> {
        let tau_dot = match self.lag {
            Some(t_c) => (self.dae.target_torque(t) - y[4]) / t_c,
            None => 0.0,
        };
        let s = match mode {
            DaeMode::Forward => 1.0,
            DaeMode::Backward => -1.0,
            DaeMode::Stuck => return SVector::from([0.0, 0.0, 0.0, 0.0, tau_dot]),
        };
        let acc = self
            .dae
            .solve_with(t, &head4(y), self.motor_torque(t, y), CoulombSign::Mode(s));
        SVector::from([y[2], y[3], acc[0], acc[1], tau_dot])
    }
    fn guard(&self, t: f64, y: &SVector<f64, 5>, mode: DaeMode) -> f64 {
        match mode {
            DaeMode::Forward => y[3],
            DaeMode::Backward => -y[3],
            DaeMode::Stuck => {
                let (a0, ac) = self.rest_balance(t, y);
                ac * (1.0 + 1e-12) - a0.abs()
            }
        }
    }
    fn switch(&self, t: f64, y: &SVector<f64, 5>, _: DaeMode) -> (SVector<f64, 5>, DaeMode) {
        let rest = SVector::from([y[0], y[1], 0.0, 0.0, y[4]]);
        (rest, self.rest_mode(t, &rest))
    }
    /// The slider's dead centres (dx_B/dtheta = 0), the corners of its Coulomb friction.
    fn kink(&self, y: &SVector<f64, 5>) -> f64 {
        if self.dae.slider_coulomb() {
            self.dae.slider_lever(&head4(y))
        } else {
            1.0
        }
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.dae.next_breakpoint(t)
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

/// The noise-free trace of the [`HybridDae`] (every catalogue effect, static friction, the
/// current lag, an optional out-of-catalogue disturbance) from rest at theta = 0 with tau = 0:
/// sampled at `times`, integrated by sc-core's adaptive Dormand-Prince integrator at `rtol`.
/// Every channel: theta, omega, alpha (the DAE's theta_dd in the mode in force from the sample
/// on), x_B and v_B from the two coordinates, and iq = `input.iq(t_k)`, the recorded command
/// (a disturbance of the delivered current does not show in it).
pub fn hybrid_dae_trace(
    params: &sc_core::Params,
    input: &Input,
    disturbance: Option<Disturbance>,
    times: &[f64],
    rtol: f64,
) -> sc_core::Trace {
    let sys = HybridDae::new(Dae::new(params, input).with_disturbance(disturbance));
    let sol = integrate(&sys, times, sys.rest_state(), Method::adaptive(rtol))
        .expect("the DAE integrates");
    let mut tr = sc_core::Trace {
        theta: Vec::new(),
        omega: Some(Vec::new()),
        alpha: Some(Vec::new()),
        iq: Vec::new(),
        x_b: Some(Vec::new()),
        v_b: Some(Vec::new()),
        t: times.to_vec(),
    };
    for ((t, y), mode) in times.iter().zip(&sol.states).zip(&sol.modes) {
        let h = head4(y);
        tr.theta.push(y[1]);
        tr.omega.as_mut().unwrap().push(y[3]);
        tr.alpha.as_mut().unwrap().push(sys.alpha(*t, y, *mode));
        tr.iq.push(input.iq(*t));
        tr.x_b.as_mut().unwrap().push(sys.dae.slider_position(&h));
        tr.v_b
            .as_mut()
            .unwrap()
            .push(sys.dae.slider_velocity(&h) + 0.0);
    }
    tr
}

//! `sc simulate`: integrate Eq. 35 under a current profile and write the trace CSV.

use std::path::PathBuf;

use clap::ValueEnum;
use sc_core::axis::{
    simulate_axis, simulate_closed_loop, AxisModel, AxisParams, ClosedLoopOptions, Controller,
};
use sc_core::dynamics::SliderFrictionReading;
use sc_core::measure::Measurement;
use sc_core::params::Kind;
use sc_core::trace::{AxisTrace, ReadOptions};
use sc_core::{Input, Method, Params, SimOptions, Simulation};

use crate::error::Result;
use crate::output::Sink;

const LONG_ABOUT: &str = "\
Simulate the slider-crank (the paper's Eq. 35, plus any effects in the parameter file) under a
motor current profile iq(t), from rest at theta = 0 unless --theta0/--omega0 say otherwise, and
write the sampled trace as CSV. The defaults reproduce the paper's Sec. 5.2 run: its parameters,
iq = 0.4 A, 2 s sampled every 1 ms, fixed-step RK4 (theta(2 s) = 29.382504 rad).";

const AFTER_HELP: &str = "\
Input profiles (--input SPEC; times in s, frequencies in Hz, phases in rad, currents in A):
  const:0.4                                      0.4 A (the paper)
  step:t0=0.5,a0=0,a1=0.4                        a0 before t0, a1 from t0
  steps:t=0;1.3;2.6,v=0.2;0.4;0.6                v[i] on [t[i], t[i+1]), 0 before t[0]
  sine:offset=0.3,amp=0.2,freq=1,phase=0         offset + amp sin(2 pi f t + phase)
  square:amp=0.4,period=1,offset=0,duty=0.5      +amp while (t mod P) < duty P, else -amp (plus offset)
  chirp:amp=0.4,f0=0.2,f1=8,offset=0,T=<t_end>   offset + amp sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))
  multisine:amp=0.5,freqs=0.5;1;2;4;8,offset=0   offset + (amp/n) sum_k sin(2 pi f_k t + phi_k), Schroeder phases
  csv:FILE                                       piecewise constant from a CSV with columns t, iq
Quote specs that contain ';' for the shell. Every jump of iq(t) is a step boundary of the integrator.

Output CSV (header row first, one row per sample t = 0, dt, 2 dt, ... up to t_end), columns:
  t (s), theta (rad, crank angle from +X, counter-clockwise, unwrapped), omega (rad/s),
  alpha (rad/s^2), iq (A, the value from t on), x_b (m, slider position), v_b (m/s, slider velocity)
A one-line summary (final state, integrator statistics) goes to standard error.
Measurement options (--counts-per-rev, --noise-theta, --noise-omega, --no-omega, --no-alpha,
--no-slider, --seed) turn the ideal trace into a realistic one (the summary keeps the true state).

Examples:
  sc simulate --out data/paper_sec52.csv
  sc simulate --input \"square:amp=0.4,period=1\" --method adaptive --rtol 1e-10
  sc simulate --params my.json --t-end 5 --dt 0.02
  sc simulate --t-end 4 --dt 0.02 --noise-theta 4.4e-4 --noise-omega 0.01 --no-alpha --out noisy.csv
  sc simulate --params data/emps/emps_reference.json --input \"square:amp=60,period=2\" --t-end 4

With an axis parameter file (\"kind\": \"axis\", docs/guide-cli.md#real-data-emps) the input is the drive
force u in N, --theta0/--omega0 are q0 (m) and qd0 (m/s), and the CSV has columns t, q, u, qd,
qdd (the axis record format).

With an axis parameter file that has a \"controller\" (data/emps/emps_closed_loop.json) the axis runs
in closed loop: the input is the reference position q_ref(t) in m, sampled every --dt, or with
--reference RECORD.csv the record's own t and q_ref, from its first q moving at its first
difference's speed (the summary gives the simulation's RMS position and force errors against the
record). The CSV has columns t, q (as the controller read it), q_ref, u (the drive force), qd,
q_true. --open-loop ignores the controller.
  sc simulate --params data/emps/emps_closed_loop.json --reference data/emps/emps_estimation.csv
  sc simulate --params data/emps/emps_closed_loop.json --input \"sine:amp=0.05,freq=0.5\" --t-end 4";

/// Simulate a slider-crank under a current profile and write the trace as CSV.
#[derive(Debug, clap::Args)]
#[command(long_about = LONG_ABOUT, after_help = AFTER_HELP)]
pub struct Args {
    /// Parameter file, JSON in SI units [default: the paper's Sec. 5.1 values]
    ///
    /// Keys mechanism, motor, load, g and an optional effects object, as in
    /// data/paper_params.json. A result file of `sc identify` (with a "parameters"
    /// member) works too.
    #[arg(long, value_name = "P.json", verbatim_doc_comment)]
    params: Option<PathBuf>,

    /// Motor q-axis current command iq(t), A, as a profile SPEC (forms below)
    #[arg(long, value_name = "SPEC", default_value = "const:0.4")]
    input: String,

    /// End time of the run, s
    #[arg(
        long,
        value_name = "S",
        default_value_t = 2.0,
        allow_negative_numbers = true
    )]
    t_end: f64,

    /// Sample period of the trace, s (also the RK4 step, see --steps-per-sample)
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.001,
        allow_negative_numbers = true
    )]
    dt: f64,

    /// Write the trace CSV to FILE [default: standard output]
    ///
    /// The file is replaced atomically: a failed run leaves an existing FILE untouched.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,

    /// Integrator
    #[arg(long, value_enum, default_value_t = MethodArg::Rk4)]
    method: MethodArg,

    /// Relative tolerance per step (dimensionless), --method adaptive only [default: 1e-10]
    #[arg(long, value_name = "TOL", allow_negative_numbers = true)]
    rtol: Option<f64>,

    /// Absolute tolerance per step, rad and rad/s, --method adaptive only [default: rtol * 1e-2]
    #[arg(long, value_name = "TOL", allow_negative_numbers = true)]
    atol: Option<f64>,

    /// RK4 steps per output sample, --method rk4 only: the step is dt / N [default: 1]
    #[arg(long, value_name = "N")]
    steps_per_sample: Option<u32>,

    /// Initial crank angle, rad (from +X, counter-clockwise)
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    theta0: f64,

    /// Initial crank speed, rad/s
    #[arg(
        long,
        value_name = "RAD/S",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    omega0: f64,

    /// How the parameter load.f_b (N) is read
    #[arg(long, value_name = "READING", value_enum, default_value_t = FbReading::Coulomb)]
    fb_reading: FbReading,

    /// Measurement: encoder counts per revolution (theta rounded down to whole counts)
    #[arg(long, value_name = "N")]
    counts_per_rev: Option<u32>,

    /// Measurement: standard deviation of Gaussian noise added to theta, rad
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    noise_theta: f64,

    /// Measurement: standard deviation of Gaussian noise added to omega, rad/s
    #[arg(
        long,
        value_name = "RAD/S",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    noise_omega: f64,

    /// Measurement: omit the omega column (speed not measured)
    #[arg(long)]
    no_omega: bool,

    /// Measurement: omit the alpha column (a real encoder never gives it)
    #[arg(long)]
    no_alpha: bool,

    /// Measurement: omit the slider columns x_b, v_b (no linear scale)
    #[arg(long)]
    no_slider: bool,

    /// Seed of the measurement noise
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,

    /// Sample the input at --dt and hold it (a digital drive's zero-order hold), as the
    /// trace's iq column is read by `sc identify` and `sc diagnose`; without it a continuous
    /// profile (sine, chirp, multisine, sines) changes between samples
    #[arg(long)]
    hold: bool,

    /// Axis closed loop: replay this record's reference (its t and q_ref columns; q0 from its
    /// first q) and compare the simulation with its q and force
    #[arg(long, value_name = "RECORD.csv", verbatim_doc_comment)]
    reference: Option<PathBuf>,

    /// Axis closed loop: a --reference column added to the controller's output, in its drive
    /// units (the EMPS validation record's `pulses`, V)
    #[arg(long, value_name = "COLUMN", verbatim_doc_comment)]
    added_drive: Option<String>,

    /// Axis closed loop: standard deviation of Gaussian noise on the position the controller
    /// reads, m (it enters the loop; --seed sets it)
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    sensor_noise: Option<f64>,

    /// Axis: simulate open loop (the input is the force) even when the parameters have a
    /// controller
    #[arg(long)]
    open_loop: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Classical fixed-step Runge-Kutta 4, the paper's (steps of dt / --steps-per-sample).
    Rk4,
    /// Dormand-Prince 5(4) with error control (--rtol, --atol), for reference runs.
    Adaptive,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FbReading {
    /// Coulomb friction of the slider, F_B = -f_b sgn(v_B), opposing its motion.
    Coulomb,
    /// The literal reading: a constant push +f_b along +X (gives theta(2 s) = 29.5848 rad).
    ConstantPush,
}

impl Args {
    fn method(&self) -> Method {
        let warn = |option: &str, method: &str| {
            eprintln!("warning: {option} applies only to --method {method}; ignored");
        };
        match self.method {
            MethodArg::Rk4 => {
                if self.rtol.is_some() || self.atol.is_some() {
                    warn("--rtol/--atol", "adaptive");
                }
                Method::Rk4 {
                    steps_per_sample: self.steps_per_sample.unwrap_or(1),
                }
            }
            MethodArg::Adaptive => {
                if self.steps_per_sample.is_some() {
                    warn("--steps-per-sample", "rk4");
                }
                let rtol = self.rtol.unwrap_or(1e-10);
                Method::Adaptive {
                    rtol,
                    atol: self.atol.unwrap_or(rtol * 1e-2),
                }
            }
        }
    }

    fn options(&self) -> SimOptions {
        SimOptions {
            t_end: self.t_end,
            dt: self.dt,
            method: self.method(),
            theta0: self.theta0,
            omega0: self.omega0,
            friction: match self.fb_reading {
                FbReading::Coulomb => SliderFrictionReading::Coulomb,
                FbReading::ConstantPush => SliderFrictionReading::ConstantPush,
            },
            torque0: 0.0,
        }
    }
}

/// `sc simulate` with an axis parameter file (`"kind": "axis"`): the input is the force.
fn run_axis(args: &Args, path: &std::path::Path) -> Result<()> {
    let params = AxisParams::from_json_file(path)?;
    for (flag, given) in [
        ("--fb-reading", args.fb_reading != FbReading::Coulomb),
        ("--counts-per-rev", args.counts_per_rev.is_some()),
        ("--noise-theta", args.noise_theta != 0.0),
        ("--noise-omega", args.noise_omega != 0.0),
        ("--no-omega", args.no_omega),
        ("--no-alpha", args.no_alpha),
        ("--no-slider", args.no_slider),
    ] {
        if given {
            return Err(format!("{flag} applies to the slider-crank only, not to an axis").into());
        }
    }
    let closed = params.controller.filter(|_| !args.open_loop);
    for (flag, given) in [
        ("--reference", args.reference.is_some()),
        ("--added-drive", args.added_drive.is_some()),
        ("--sensor-noise", args.sensor_noise.is_some()),
    ] {
        if given && closed.is_none() {
            return Err(format!(
                "{flag} applies to a closed loop: an axis parameter file with a \"controller\" \
                 (and no --open-loop)"
            )
            .into());
        }
    }
    if let Some(ctrl) = closed {
        return run_closed_loop(args, &params, &ctrl);
    }
    let opts = args.options();
    opts.validate()?;
    let mut force = Input::parse(&args.input, opts.t_end)?;
    if args.hold {
        force = force.held(&opts.sample_times()?);
    }
    let sink = Sink::open(args.out.as_deref())?;
    let model = AxisModel::new(&params)?;
    let sim = simulate_axis(&model, &force, &opts)?;
    let trace = AxisTrace {
        t: sim.t.clone(),
        q: sim.q.clone(),
        u: sim.u.clone(),
        q_ref: None,
        others: vec![
            ("qd".into(), sim.qd.clone()),
            ("qdd".into(), sim.qdd.clone()),
        ],
    };
    let name = sink.name();
    sink.write(|w| trace.write_csv(w))?;
    let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    eprintln!(
        "sc simulate (axis): {} samples, t = 0..{} s, dt = {} s, force {force}; q(end) = {:.6} m, \
         qd(end) = {:.6} m/s; {} steps, {} friction events -> {name}",
        sim.t.len(),
        round9(last(&sim.t)),
        opts.dt,
        last(&sim.q),
        last(&sim.qd),
        sim.stats.steps,
        sim.stats.events,
    );
    Ok(())
}

/// `sc simulate` of an axis in closed loop under its controller.
fn run_closed_loop(args: &Args, params: &AxisParams, ctrl: &Controller) -> Result<()> {
    if args.hold {
        return Err(
            "--hold applies to an open-loop force input; a closed loop holds its \
                    controller's force by construction"
                .into(),
        );
    }
    let opts = args.options();
    let record = match &args.reference {
        Some(path) => {
            let (tr, _) = AxisTrace::read_csv_file(path, &ReadOptions::default())?;
            if tr.q_ref.is_none() {
                return Err(format!(
                    "{}: --reference needs a `q_ref` column (the closed loop's reference)",
                    path.display()
                )
                .into());
            }
            Some((path.display().to_string(), tr))
        }
        None => None,
    };
    let (t, q_ref, q0, qd0) = match &record {
        Some((_, tr)) => {
            // The record's first state unless --theta0/--omega0 say otherwise: its first
            // position, moving at its first difference's speed.
            let q0 = if args.theta0 != 0.0 {
                args.theta0
            } else {
                tr.q[0]
            };
            let qd0 = if args.omega0 != 0.0 {
                args.omega0
            } else {
                (tr.q[1] - tr.q[0]) / (tr.t[1] - tr.t[0])
            };
            (tr.t.clone(), tr.q_ref.clone().unwrap_or_default(), q0, qd0)
        }
        None => {
            opts.validate()?;
            let times = opts.sample_times()?;
            let input = Input::parse(&args.input, opts.t_end)?;
            let q_ref = times.iter().map(|&t| input.iq(t)).collect();
            (times, q_ref, args.theta0, args.omega0)
        }
    };
    let added = match (&args.added_drive, &record) {
        (None, _) => None,
        (Some(name), Some((file, tr))) => Some(
            tr.others
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, v)| v.as_slice())
                .ok_or_else(|| format!("--added-drive {name}: {file} has no column `{name}`"))?,
        ),
        (Some(_), None) => return Err("--added-drive names a column of --reference".into()),
    };
    let sink = Sink::open(args.out.as_deref())?;
    let model = AxisModel::new(params)?;
    let cl = ClosedLoopOptions {
        q0,
        qd0,
        method: opts.method,
        added_drive: added,
        sensor_noise: args.sensor_noise.unwrap_or(0.0),
        seed: args.seed,
    };
    let run = simulate_closed_loop(&model, ctrl, &t, &q_ref, &cl)?;
    let mut others = vec![
        ("qd".to_string(), run.qd.clone()),
        ("q_true".to_string(), run.q.clone()),
    ];
    if let (Some(name), Some(v)) = (&args.added_drive, added) {
        others.push((name.clone(), v.to_vec()));
    }
    let trace = AxisTrace {
        t: run.t.clone(),
        q: run.q_read.clone(),
        u: run.u.clone(),
        q_ref: Some(q_ref.clone()),
        others,
    };
    let name = sink.name();
    sink.write(|w| trace.write_csv(w))?;
    let rms = |a: &[f64], b: &[f64]| {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len().max(1) as f64).sqrt()
    };
    let compared = match &record {
        Some((file, tr)) => format!(
            "; against {file}: RMS position error {:.3e} m, RMS force error {:.3} N",
            rms(&run.q, &tr.q),
            rms(&run.u, &tr.u)
        ),
        None => String::new(),
    };
    let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    eprintln!(
        "sc simulate (axis, closed loop, {} controller): {} samples, t = {}..{} s; q(end) = \
         {:.6} m, q_ref(end) = {:.6} m; {} steps, {} friction events{compared} -> {name}",
        ctrl.kind.name(),
        run.t.len(),
        round9(run.t[0]),
        round9(last(&run.t)),
        last(&run.q),
        last(&q_ref),
        run.stats.steps,
        run.stats.events,
    );
    Ok(())
}

/// Run `sc simulate`.
pub fn run(args: &Args) -> Result<()> {
    if let Some(path) = &args.params {
        if crate::diagnose::kind_of_params(path)? == Kind::Axis {
            return run_axis(args, path);
        }
    }
    for (flag, given) in [
        ("--reference", args.reference.is_some()),
        ("--added-drive", args.added_drive.is_some()),
        ("--sensor-noise", args.sensor_noise.is_some()),
        ("--open-loop", args.open_loop),
    ] {
        if given {
            return Err(format!(
                "{flag} applies to an axis in closed loop (an axis parameter file with a \
                 \"controller\"), not to the slider-crank"
            )
            .into());
        }
    }
    let params = match &args.params {
        Some(path) => Params::from_json_file(path)?,
        None => Params::paper(),
    };
    let opts = args.options();
    // Check the options before the input spec, which uses t_end (the default chirp duration).
    opts.validate()?;
    let mut input = Input::parse(&args.input, opts.t_end)?;
    if args.hold {
        input = input.held(&opts.sample_times()?);
    }
    let measurement = Measurement {
        counts_per_rev: args.counts_per_rev,
        theta_noise: args.noise_theta,
        omega_noise: args.noise_omega,
        drop_omega: args.no_omega,
        drop_alpha: args.no_alpha,
        drop_slider: args.no_slider,
        seed: args.seed,
    };
    measurement.validate().map_err(|why| {
        let why = why
            .replace("`theta_noise`", "--noise-theta")
            .replace("`omega_noise`", "--noise-omega")
            .replace("`counts_per_rev`", "--counts-per-rev");
        format!("invalid measurement option: {why}")
    })?;
    let sink = Sink::open(args.out.as_deref())?;
    let sim = sc_core::simulate(&params, &input, &opts)?;
    let name = sink.name();
    let measured = measurement.apply(&sim.trace);
    sink.write(|w| measured.write_csv(w))?;
    eprintln!("{}", summary(&sim, &opts, &input, &name));
    Ok(())
}

/// The one-line report of a run.
fn summary(sim: &Simulation, opts: &SimOptions, input: &Input, out: &str) -> String {
    let tr = &sim.trace;
    let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    let omega_end = tr.omega.as_deref().map_or(f64::NAN, last);
    let s = &sim.stats;
    let method = match opts.method {
        Method::Rk4 { steps_per_sample } => {
            let plural = if steps_per_sample == 1 { "" } else { "s" };
            format!("RK4 ({steps_per_sample} step{plural}/sample)")
        }
        Method::Adaptive { rtol, atol } => {
            format!("adaptive Dormand-Prince 5(4) (rtol {rtol:e}, atol {atol:e})")
        }
    };
    let rejected = match opts.method {
        Method::Adaptive { .. } => format!(" ({} rejected)", s.rejected),
        Method::Rk4 { .. } => String::new(),
    };
    format!(
        "sc simulate: {} samples, t = 0..{} s, dt = {} s, {method}, input {input}; \
         theta(end) = {:.6} rad, omega(end) = {omega_end:.6} rad/s; \
         {} steps{rejected}, {} evaluations, {} friction events, {} dead-centre kinks -> {out}",
        tr.len(),
        round9(last(&tr.t)),
        opts.dt,
        last(&tr.theta),
        s.steps,
        s.evaluations,
        s.events,
        s.kinks,
    )
}

/// `x` to 9 decimals, so that k dt prints as 2 rather than 1.9999999999999998.
fn round9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

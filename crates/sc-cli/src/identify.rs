//! `sc identify`: fit the free parameters of Eq. 35 to measured traces and write the result JSON.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use sc_core::axis::closed_loop_id::AxisMethod;
use sc_core::axis::diagnose::AxisRecord;
use sc_core::axis::identify::{effect_names, identify_axis_with, AxisIdentifyOptions};
use sc_core::axis::AxisParams;
use sc_core::identify::job::{self, Intersample, IntersampleChoice, Stages};
use sc_core::identify::report::{InputFile, Report};
use sc_core::identify::rga::Generation;
use sc_core::identify::settings::{self, MethodName, MethodSettings};
use sc_core::identify::{Fit, FreeSet, IdentifyError, Method, Param};
use sc_core::params::Kind;
use sc_core::trace::{AxisTrace, ReadOptions};
use sc_core::{Params, Trace};
use sc_report::plots::identify::{axis_curves, crank_curves};

use crate::error::{context, BoxError, Result};
use crate::output::Sink;

const LONG_ABOUT: &str = "\
Identify the unknown parameters of a slider-crank from measured traces. Here that means fitting
the paper's Eq. 35 to the samples: for every sample i the equation error (Eq. 36)
    E_i = M(th) th_dd + (1/2) M'(th) th_d^2 + Bm th_d + (1/2) m2 g r cos th
          - Kt iq - (F_E + F_B) xB'(th)
is computed from the measured theta, omega, alpha and iq, and the free parameters (by default
the paper's m1, m2, m3, r, l of Table 1; with --with-damping also C_d of Eq. 49, Table 2) are
chosen to minimise sum E_i^2, i.e. to maximise the fitness D / sum E_i^2 (Eq. 37a). Everything
else (the motor Kt, Jm, Bm, the load f_b, f_e, g, and the parameters not free) is known and
comes from --params.

Methods (--method NAME, or --rga / --rls):
  varpro     the default: deterministic separable least squares (variable projection). A
             10 x 10 grid over (r, l) with the masses (and C_d) solved exactly at each point
             ranks starting points; from its best local minima a Levenberg-Marquardt on the
             reduced problem in (r, l) alone, the masses re-solved at every step, converges
  rga        GA over r and l only, with the masses (and C_d) solved exactly by least squares in
             every evaluation, then a local Levenberg-Marquardt polish
  rga-paper  the paper's Sec. 3.1 real-coded GA over all free parameters (population 200,
             100 generations, p_c = 1, p_m = 0.08), no polish
  rls        recursive least squares (Eqs. 45-47) for the masses (and C_d), with r and l known
             (taken from --params)";

const AFTER_HELP: &str = "\
Trace files (CSV, header row first, SI units, one sample per row, t strictly increasing):
  t (s), theta (rad, crank angle, unwrapped), iq (A, commanded q-axis current)     required
  omega (rad/s), alpha (rad/s^2)                                                   optional
When omega or alpha is absent (or nan), it is estimated from theta (alpha from a measured omega)
with a Savitzky-Golay smoothing differentiator whose window is chosen from the sample rate and
the noise; the half-window is trimmed from each end of the trace, and a note says so. Other
columns (x_b, v_b, an index) are ignored; comment lines (#), trailing commas, raw encoder counts
(--counts-per-rev) and angles wrapped to one turn are accepted. Several files are fitted together
(one set of parameters for all).

Result JSON (--out FILE, or standard output), top-level keys:
  method            rga, rga-paper, rls or varpro
  parameters        the full parameter object with the estimates written in; the result file
                    works as `sc simulate --params FILE`
  estimate          the free parameters by name: m1, m2, m3 (kg), r, l (m), c_d (N m s/rad)
  stderr            their standard errors (the larger of Gauss-Newton and a block sandwich)
  correlation       their correlations, by name pair
  condition_number  of the relatively scaled problem; large means some combination of the free
                    parameters is poorly determined (a warning names it)
  fitness           D / sum E_i^2 (Eq. 37a)
  rms               {equation (N m), theta (rad), omega (rad/s)}: the RMS equation error, and the
                    RMS errors of re-simulating every trace (on its own iq) with the estimate
  history           GA: one record per generation {generation, best_fitness, mean_fitness, best}
                    (genes named in history_genes); rls: the estimate after each sample
  seed              the GA seed (null for rls and varpro)
  elapsed_s         wall time of the identification, s
  evaluations       equation-error passes over the samples
  inputs            per file {file, samples, notes}
  warnings          e.g. an estimate at its search bound, a poorly determined combination
A summary (estimates with standard errors and units, RMS errors, warnings, notes) goes to
standard error, with a progress bar for the GA when standard error is a terminal.

Examples:
  sc identify data/paper_sec52.csv                                  (varpro, the default)
  sc identify --rga data/paper_sec52.csv
  sc identify --rls data/paper_sec52.csv --with-damping
  sc identify --method varpro trace.csv --free m1,m2,m3,r,l,c_d --out fit.json
  sc identify --mechanism axis data/emps/emps_estimation.csv     (IDIM-LS, the EMPS model)
  sc identify --method didim --params data/emps/emps_closed_loop.json data/emps/emps_estimation.csv
                                                  (DIDIM: closed-loop output error, the EMPS controller)
  sc identify data/paper_sec52.csv --out fit.json --html fit.html  (and a one-page report)";

/// Identify the parameters of a slider-crank from measured traces and write the result JSON.
#[derive(Debug, clap::Args)]
#[command(long_about = LONG_ABOUT, after_help = AFTER_HELP)]
#[command(group = clap::ArgGroup::new("method-choice").args(["rga", "rls", "method"]))]
pub struct Args {
    /// Trace CSV files (columns t, theta, iq; omega, alpha optional), fitted together
    #[arg(value_name = "TRACE.csv", required = true)]
    traces: Vec<PathBuf>,

    /// Same as --method rga
    #[arg(long)]
    rga: bool,

    /// Same as --method rls
    #[arg(long)]
    rls: bool,

    /// Identification method [default: varpro; idim-ls for an axis]
    #[arg(long, value_enum, value_name = "METHOD")]
    method: Option<MethodArg>,

    /// Known parameters, JSON in SI units [default: the paper's Sec. 5.1 values]
    ///
    /// The motor, load and g, and the values of the parameters that are not free (for rls
    /// the geometry r, l), as in data/paper_params.json. A result file of `sc identify`
    /// works too. For an axis, a params file whose "controller" is the records' (IDIM-IV,
    /// DIDIM and the closed-loop errors; data/emps/emps_closed_loop.json).
    #[arg(long, value_name = "P.json", verbatim_doc_comment)]
    params: Option<PathBuf>,

    /// Free parameters, comma separated, of m1, m2, m3, r, l, c_d [default: m1,m2,m3,r,l]
    ///
    /// The default is m1,m2,m3,r,l (the paper's Table 1), and m1,m2,m3 for rls, which
    /// needs r and l known. The others keep their values from --params.
    #[arg(
        long,
        value_name = "NAMES",
        value_delimiter = ',',
        verbatim_doc_comment
    )]
    free: Option<Vec<String>>,

    /// Free the crank damping c_d (Eq. 49) as well
    #[arg(long)]
    with_damping: bool,

    /// Search bounds NAME=LO:HI of free parameters, comma separated [default: the paper's]
    ///
    /// The default domains are the paper's Tables 1 and 2: m1, m2, m3 0:1 kg, r 0:0.1 m,
    /// l 0:1 m, c_d 0:0.001 N m s/rad. Example: --bounds r=0.01:0.05,l=0.1:0.5
    #[arg(
        long,
        value_name = "NAME=LO:HI",
        value_delimiter = ',',
        verbatim_doc_comment
    )]
    bounds: Option<Vec<String>>,

    /// Seed of the GA's random streams, rga and rga-paper only [default: 0]
    #[arg(long, value_name = "N")]
    seed: Option<u64>,

    /// GA population size (even), rga and rga-paper only [default: 40; 200 for rga-paper]
    #[arg(long, value_name = "N")]
    pop: Option<usize>,

    /// GA generations, rga and rga-paper only [default: 30; 100 for rga-paper]
    #[arg(long, value_name = "N")]
    gens: Option<usize>,

    /// GA crossover probability p_c, rga and rga-paper only [default: 1]
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    crossover: Option<f64>,

    /// GA mutation probability p_m per gene, rga and rga-paper only [default: 0.08]
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    mutation: Option<f64>,

    /// The constant D of the fitness D / sum E_i^2 (Eq. 37a), rga and rga-paper [default: 1]
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    d: Option<f64>,

    /// Grid points per free geometry parameter, varpro only [default: 10]
    #[arg(long, value_name = "N")]
    grid: Option<usize>,

    /// Initial RLS covariance P(0) = p0 I, rls only [default: 1e8]
    #[arg(long, value_name = "P0", allow_negative_numbers = true)]
    p0: Option<f64>,

    /// RLS forgetting factor lambda in (0, 1], rls only [default: 1]
    #[arg(long, value_name = "LAMBDA", allow_negative_numbers = true)]
    forgetting: Option<f64>,

    /// The traces' theta is in raw encoder counts, N per revolution (converted to rad)
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    counts_per_rev: Option<f64>,

    /// Seconds per unit of the traces' t column: 1e-3 if t is in milliseconds, 1e-6 in
    /// microseconds (t is multiplied by it as it is read) [default: 1, t in s]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    time_scale: Option<f64>,

    /// Write the result JSON to FILE [default: standard output]
    ///
    /// The file is replaced atomically: a failed run leaves an existing FILE untouched.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,

    /// Write a one-page HTML report to FILE: estimates with standard errors, fit statistics,
    /// notes, the measured records against the identified model, the parameters JSON;
    /// self-contained (inline SVG and CSS, no external request) and replaced atomically
    #[arg(long, value_name = "FILE", verbatim_doc_comment)]
    html: Option<PathBuf>,

    /// No progress bar on standard error
    #[arg(long)]
    no_progress: bool,

    /// Refine by output error: Levenberg-Marquardt on simulated versus measured theta and
    /// omega (RK4 in steps of at most 1 ms) over 0.5 s windows whose initial states are
    /// estimated too (multiple shooting), starting from the equation-error estimate; never
    /// worse than it by this cost. Robust where differentiated noise biases the equation
    /// error; slower.
    #[arg(long)]
    refine: bool,

    /// Ignore slider measurements (x_b, v_b columns). By default they are used when present:
    /// they pin the geometry r, l that crank data alone trades against the masses.
    #[arg(long)]
    no_slider: bool,

    /// How the logged iq behaves between samples: zoh (held from each sample to the next, a
    /// drive that logs its own set-point), foh (linear, a sampled continuous current), or
    /// auto (fit both, keep the one with the smaller equation error; the result's
    /// `intersample` says which). It sets the current that matches a differentiated
    /// acceleration
    #[arg(long, value_name = "zoh|foh|auto", default_value = "auto")]
    intersample: String,

    /// Mechanism kind: slider_crank, or axis (a direct-drive axis record: t, q, u|force|torque;
    /// identified by IDIM-LS, docs/guide-cli.md#real-data-emps) [default: the kind of --params]
    #[arg(long, value_name = "KIND", verbatim_doc_comment)]
    mechanism: Option<String>,

    /// Axis only: a record column added to the controller's output, in its drive units (the
    /// EMPS validation record's `pulses`, V), for the closed-loop simulation
    #[arg(long, value_name = "COLUMN", verbatim_doc_comment)]
    added_drive: Option<String>,

    /// Axis only: the effects to identify, comma separated [default: the EMPS benchmark's
    /// model, viscous_friction,coulomb_friction,offset_force; see `sc effects --mechanism axis`]
    #[arg(long, value_name = "LIST", value_delimiter = ',', verbatim_doc_comment)]
    effects: Option<Vec<String>>,

    #[command(flatten)]
    preprocess: crate::diagnose_axis::PreprocessArgs,
}

/// `sc identify --mechanism axis`: IDIM-LS, IDIM-IV or DIDIM of the chosen effects.
fn run_axis(args: &Args) -> Result<()> {
    let method = match args.method {
        None | Some(MethodArg::IdimLs) => AxisMethod::IdimLs,
        Some(MethodArg::IdimIv) => AxisMethod::IdimIv,
        Some(MethodArg::Didim) => AxisMethod::Didim,
        Some(_) => {
            return Err(
                "an axis is identified by --method idim-ls, idim-iv or didim; the \
                        other methods are the slider-crank's"
                    .into(),
            )
        }
    };
    for (flag, given) in [
        ("--rga", args.rga),
        ("--rls", args.rls),
        ("--free", args.free.is_some()),
        ("--with-damping", args.with_damping),
        ("--bounds", args.bounds.is_some()),
        ("--refine", args.refine),
        ("--seed", args.seed.is_some()),
    ] {
        if given {
            return Err(format!(
                "{flag} applies to the slider-crank only; an axis is identified by --method \
                 idim-ls|idim-iv|didim (--effects)"
            )
            .into());
        }
    }
    let effects = effect_names(args.effects.as_deref());
    let idim = args.preprocess.idim();
    let controller = match &args.params {
        Some(path) => AxisParams::from_json_file(path)?.controller,
        None => None,
    };
    if method != AxisMethod::IdimLs && controller.is_none() {
        return Err(format!(
            "--method {} simulates the closed loop: give --params with the records' controller \
             (an axis params file with a \"controller\" member, e.g. \
             data/emps/emps_closed_loop.json)",
            method.name()
        )
        .into());
    }
    if args.added_drive.is_some() && controller.is_none() {
        return Err("--added-drive needs a closed loop: give --params with a controller".into());
    }
    let options = AxisIdentifyOptions {
        idim: idim.clone(),
        method,
        controller,
        added_drive: args.added_drive.clone(),
        ..AxisIdentifyOptions::default()
    };
    let read = ReadOptions {
        counts_per_rev: args.counts_per_rev,
        time_scale: args.time_scale.unwrap_or(1.0),
        ..ReadOptions::default()
    };
    let sink = Sink::open(args.out.as_deref())?;
    let html = crate::output::html_sink(args.html.as_deref(), args.out.as_deref())?;
    let (recs, mut notes) =
        crate::diagnose::read_all(&args.traces, &read, AxisTrace::read_csv_file)?;
    let records: Vec<AxisRecord> = recs.iter().map(|(n, tr)| AxisRecord::of(n, tr)).collect();
    let mut result = identify_axis_with(&records, &effects, &options)?;
    notes.append(&mut result.notes);
    result.notes = notes;
    let page = html
        .as_ref()
        .map(|_| {
            let curves = axis_curves(&result.parameters, &records, &idim);
            sc_report::html::identification_page(&result, Some(&curves))
        })
        .transpose()
        .map_err(|e| format!("cannot render the HTML report: {e}"))?;
    crate::diagnose::write_report(sink, &result, |out| {
        let iterations = match result.converged {
            Some(c) => format!(
                ", {} iterations{}",
                result.iterations.len(),
                if c { "" } else { ", NOT converged" }
            ),
            None => String::new(),
        };
        let mut s = format!(
            "sc identify (axis, {}, {} samples, RMS force residual {:.3} N{iterations}):\n",
            result.method.to_uppercase(),
            result.samples,
            result.rms_force
        );
        for (k, v) in &result.estimates {
            s.push_str(&format!("  {k:<10} {v:>14.6} +- {:.6}\n", result.stderr[k]));
        }
        for c in &result.closed_loop {
            s.push_str(&format!(
                "  closed loop on {}: RMS position error {:.3e} m (the loop's tracking error \
                 {:.3e} m), RMS force error {:.3} N (force {:.2} N RMS)\n",
                c.file, c.rms_position, c.tracking_rms, c.rms_force, c.force_rms
            ));
        }
        s.push_str(&format!(
            "result written to {out} ({:.2} s)\n",
            result.elapsed_s
        ));
        s
    })?;
    crate::output::write_html(html, page)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// GA over r, l, masses solved exactly, then a polish.
    Rga,
    /// The paper's Sec. 3.1 RGA over all free parameters.
    RgaPaper,
    /// Recursive least squares (Eqs. 45-47) for the masses and C_d, r and l known.
    Rls,
    /// Deterministic separable least squares: grid over (r, l), then variable projection
    /// (the default).
    Varpro,
    /// Axis only: least squares on the inverse model (IDIM-LS, the EMPS benchmark's; the
    /// axis default).
    IdimLs,
    /// Axis only: instrumental variables from the simulated closed loop (needs the
    /// controller in --params and a q_ref column).
    IdimIv,
    /// Axis only: closed-loop output error on the force (DIDIM; needs the controller in
    /// --params and a q_ref column).
    Didim,
}

impl Args {
    fn method_arg(&self) -> MethodArg {
        match (self.rga, self.rls, self.method) {
            (true, _, _) => MethodArg::Rga,
            (_, true, _) => MethodArg::Rls,
            (_, _, Some(m)) => m,
            _ => MethodArg::Varpro,
        }
    }

    /// The method with its options; warns about options that do not apply.
    fn method(&self) -> Result<Method> {
        let name = match self.method_arg() {
            MethodArg::Rga => MethodName::Rga,
            MethodArg::RgaPaper => MethodName::RgaPaper,
            MethodArg::Rls => MethodName::Rls,
            MethodArg::Varpro => MethodName::Varpro,
            m @ (MethodArg::IdimLs | MethodArg::IdimIv | MethodArg::Didim) => {
                return Err(format!(
                    "--method {} applies to --mechanism axis only",
                    m.to_possible_value()
                        .map_or("?".into(), |v| v.get_name().to_string())
                )
                .into())
            }
        };
        let settings = MethodSettings {
            seed: self.seed,
            pop: self.pop,
            gens: self.gens,
            crossover: self.crossover,
            mutation: self.mutation,
            d: self.d,
            grid: self.grid,
            p0: self.p0,
            forgetting: self.forgetting,
        };
        for knob in settings.ignored(name) {
            eprintln!(
                "warning: --{} does not apply to --method {}; ignored",
                knob.replace('_', "-"),
                name.name()
            );
        }
        settings.method(name).map_err(option_error)
    }

    /// The free set from --free, --with-damping and --bounds.
    fn free_set(&self, method: &Method) -> Result<FreeSet> {
        let name = MethodName::parse(method.name()).map_err(option_error)?;
        let names: Option<Vec<&str>> = self
            .free
            .as_ref()
            .map(|v| v.iter().map(|s| s.as_str()).collect());
        let mut free = settings::free_set(name, names.as_deref(), self.with_damping)
            .map_err(|e| context("invalid --free", e))?;
        let mut seen = Vec::new();
        for item in self.bounds.iter().flatten() {
            let item = item.trim();
            if item.is_empty() {
                continue;
            }
            let (param, lo, hi) = parse_bound(item)
                .map_err(|why| format!("invalid --bounds item `{item}`: {why}"))?;
            if seen.contains(&param) {
                let msg = format!(
                    "invalid --bounds item `{item}`: bounds of `{}` are given twice",
                    param.name()
                );
                return Err(msg.into());
            }
            seen.push(param);
            if !free.is_free(param) {
                eprintln!(
                    "warning: --bounds item `{item}`: `{}` is not free; ignored",
                    param.name()
                );
            }
            free.bounds[param.index()] = (lo, hi);
        }
        free.validate()?;
        Ok(free)
    }
}

/// sc-core names a bad method option by its field (`pop`, `forgetting`, ...); name the flag.
fn option_error(err: IdentifyError) -> BoxError {
    match err {
        IdentifyError::Option { option, reason } => {
            format!("invalid option --{}: {reason}", option.replace('_', "-")).into()
        }
        err => err.into(),
    }
}

/// Parse `NAME=LO:HI`.
fn parse_bound(item: &str) -> std::result::Result<(Param, f64, f64), String> {
    let form = "expected NAME=LO:HI, e.g. r=0.01:0.05";
    let (name, range) = item.split_once('=').ok_or_else(|| form.to_string())?;
    let name = name.trim();
    let param = Param::from_name(name)
        .ok_or_else(|| format!("unknown parameter `{name}` (known: m1, m2, m3, r, l, c_d)"))?;
    let (lo, hi) = range.split_once(':').ok_or_else(|| form.to_string())?;
    let number = |text: &str| -> std::result::Result<f64, String> {
        let text = text.trim();
        match text.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(format!("`{text}` is not finite")),
            Err(_) => Err(format!("`{text}` is not a number")),
        }
    };
    let (lo, hi) = (number(lo)?, number(hi)?);
    if lo < 0.0 {
        return Err(format!(
            "the lower bound {lo} is negative, but `{name}` is >= 0"
        ));
    }
    if lo >= hi {
        return Err(format!(
            "the lower bound {lo} must be less than the upper {hi}"
        ));
    }
    Ok((param, lo, hi))
}

/// A trace as read and completed, with its notes.
struct Loaded {
    name: String,
    /// The trace prepared for the fit (its notes moved into `notes`).
    prepared: job::Prepared,
    notes: Vec<String>,
}

/// Read one trace and estimate its missing derivatives.
fn load(path: &std::path::Path, opts: &ReadOptions) -> Result<Loaded> {
    let name = path.display().to_string();
    let (trace, mut notes) = Trace::read_csv_file(path, opts)?;
    let mut p = job::prepare_for_fit(trace)
        .map_err(|e| context(format!("{name}: cannot estimate omega and alpha"), e))?;
    notes.append(&mut p.notes);
    Ok(Loaded {
        name,
        prepared: p,
        notes,
    })
}

/// Run `sc identify`.
pub fn run(args: &Args) -> Result<()> {
    let kind = crate::inputs::mechanism_kind(args.mechanism.as_deref(), args.params.as_deref())?;
    if kind == Kind::Axis {
        return run_axis(args);
    }
    for (flag, given) in [
        ("--effects", args.effects.is_some()),
        ("--added-drive", args.added_drive.is_some()),
    ]
    .into_iter()
    .chain(args.preprocess.given())
    {
        if given {
            return Err(format!("{flag} applies to --mechanism axis only").into());
        }
    }
    let method = args.method()?;
    let free = args.free_set(&method)?;
    let params = match &args.params {
        Some(path) => Params::from_json_file(path)?,
        None => Params::paper(),
    };
    let sink = Sink::open(args.out.as_deref())?;
    let html = crate::output::html_sink(args.html.as_deref(), args.out.as_deref())?;
    let read = ReadOptions {
        counts_per_rev: args.counts_per_rev,
        time_scale: args.time_scale.unwrap_or(1.0),
        ..ReadOptions::default()
    };
    let loaded = args
        .traces
        .iter()
        .map(|p| load(p, &read))
        .collect::<Result<Vec<_>>>()?;
    let choice = IntersampleChoice::parse(&args.intersample).map_err(option_error)?;
    let prepared: Vec<(&str, &job::Prepared)> = loaded
        .iter()
        .map(|l| (l.name.as_str(), &l.prepared))
        .collect();

    let (ga, seed) = match &method {
        Method::Rga(o) | Method::RgaPaper(o) => (Some(o.generations), Some(o.seed)),
        _ => (None, None),
    };
    let bar = ga
        .filter(|_| !args.no_progress && std::io::stderr().is_terminal())
        .map(progress_bar);
    let observe = |g: &Generation| {
        if let Some(bar) = &bar {
            bar.set_position(g.generation as u64);
            bar.set_message(format!("best fitness {:.4e}", g.best_fitness));
        }
        true
    };
    let traces: Vec<&Trace> = loaded.iter().map(|l| &l.prepared.trace).collect();
    let stages = Stages {
        refine: args.refine,
        slider: !args.no_slider,
    };
    let start = Instant::now();
    let outcome = job::run_prepared(choice, &prepared, &params, &free, &method, stages, observe);
    let elapsed_s = start.elapsed().as_secs_f64();
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let outcome = outcome.map_err(option_error)?;
    let fit = &outcome.fit;

    let inputs: Vec<InputFile> = loaded
        .iter()
        .map(|l| InputFile {
            file: l.name.clone(),
            samples: l.prepared.trace.len(),
            notes: l.notes.clone(),
        })
        .collect();
    let report = Report::of_outcome(&outcome, &traces, inputs, seed, elapsed_s);
    let page = html
        .as_ref()
        .map(|_| {
            let reading = outcome
                .intersample
                .as_ref()
                .map_or(Intersample::Zoh, |i| i.used);
            let named: Vec<(&str, &Trace)> = loaded
                .iter()
                .map(|l| (l.name.as_str(), &l.prepared.trace))
                .collect();
            let curves = crank_curves(&fit.params, &named, reading);
            sc_report::html::identification_page(&report, Some(&curves))
        })
        .transpose()
        .map_err(|e| format!("cannot render the HTML report: {e}"))?;
    let name = sink.name();
    sink.write(|w| writeln!(w, "{}", report.to_json_pretty()))?;
    eprint!("{}", summary(fit, &report, seed, &name));
    crate::output::write_html(html, page)
}

fn progress_bar(generations: usize) -> ProgressBar {
    let style =
        ProgressStyle::with_template("{prefix}generation {pos}/{len} [{bar:30}] {msg} ({elapsed})")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(generations as u64)
        .with_style(style)
        .with_prefix("sc identify: ")
        .with_message("best fitness -")
}

/// The unit of a parameter.
fn unit(p: Param) -> &'static str {
    match p {
        Param::M1 | Param::M2 | Param::M3 => "kg",
        Param::R | Param::L => "m",
        Param::Cd => "N m s/rad",
    }
}

/// A value with 6 decimals, or 6 significant digits when that would hide it.
fn value(x: f64) -> String {
    if x == 0.0 || x.abs() >= 1e-2 || !x.is_finite() {
        format!("{x:.6}")
    } else {
        format!("{x:.5e}")
    }
}

/// The human summary: a first line, the estimates, the RMS errors, the conditioning, the
/// warnings and the notes, one per line.
fn summary(fit: &Fit, report: &Report, seed: Option<u64>, out: &str) -> String {
    let files = report.inputs.len();
    let method = match seed {
        Some(seed) => format!("{} (seed {seed})", fit.method),
        None => fit.method.to_string(),
    };
    let mut s = format!(
        "sc identify: method {method}, {} samples from {files} file{}, {} evaluations in \
         {:.2} s -> {out}\n",
        fit.samples,
        if files == 1 { "" } else { "s" },
        fit.evaluations,
        report.elapsed_s,
    );
    for (i, (p, x)) in fit.free.iter().zip(&fit.estimate).enumerate() {
        let se = fit.uncertainty.stderr.get(i).copied().unwrap_or(f64::NAN);
        s += &format!(
            "  {} = {} {}  ± {se:.1e} (stderr)\n",
            p.name(),
            value(*x),
            unit(*p)
        );
    }
    let rms = &report.rms;
    s += &format!(
        "rms: equation {:.1e} N m, theta {:.1e} rad, omega {:.1e} rad/s\n",
        rms.equation, rms.theta, rms.omega
    );
    s += &format!("condition number: {:.1e}\n", report.condition_number);
    if let Some(g) = &report.slider {
        let changes: Vec<String> = fit
            .free
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let after = fit.uncertainty.stderr.get(i).copied().unwrap_or(f64::NAN);
                let before = g.stderr_without.get(i).copied().unwrap_or(f64::NAN);
                format!("{} {before:.1e} -> {after:.1e} {}", p.name(), unit(*p))
            })
            .collect();
        s += &format!(
            "slider data used ({} samples of x_b, v_b): stderr {}\n",
            g.samples,
            changes.join(", ")
        );
    }
    if let Some(r) = &report.refine {
        s += &format!(
            "output-error refinement: weighted cost {:.3e} -> {:.3e}\n",
            r.cost_before, r.cost_after
        );
    }
    for w in &report.warnings {
        s += &format!("warning: {w}\n");
    }
    for input in &report.inputs {
        for n in &input.notes {
            s += &format!("note: {}: {n}\n", input.file);
        }
    }
    s
}

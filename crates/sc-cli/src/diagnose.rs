//! `sc diagnose`: show what the simulation gets wrong on held-out data, name the physical
//! cause from the catalogue of effects, extend the model and measure the gain.

use std::path::{Path, PathBuf};

use sc_core::diagnose::{diagnose, DiagnoseOptions, Report};
use sc_core::identify::job::IntersampleChoice;
use sc_core::identify::settings::{self, MethodName};
use sc_core::identify::Method;
use sc_core::params::Kind;
use sc_core::trace::{ReadOptions, TraceError};
use sc_core::{Params, Trace};

use crate::error::{context, Result};
use crate::output::Sink;

const LONG_ABOUT: &str = "\
Diagnose a slider-crank model against measured traces:
  a. fit the baseline (the paper's Eq. 35 with the known motor and geometry; by default the
     masses m1, m2, m3 free) on the estimation data (each trace's first 70 %, or all of it with
     --validate), then refine it by output error;
  b. show what it gets wrong on the held-out data (each trace's last 30 %, or the --validate
     traces): simulated theta and omega (RMS, fit %), the equation error, its whiteness and its
     mean against crank angle, speed, the sign of v_B and iq;
  c. name the cause: every effect of the catalogue (`sc effects`) is fitted on top of the model
     and scored on the held-out data by delta BIC = n_eff ln(SSE_new / SSE_old) + delta_k ln n_eff
     (held-out equation error; n_eff the effective sample size of the noise, from the residual
     the model leaves on its own replica). The best pays below -10 when its refined model also
     predicts the held-out record better; forward selection repeats while effects pay
     (--max-effects);
  d. refine the extended model by output error (as the baseline) and report each effect's
     parameters with standard errors and the gain on the held-out data;
  e. say when effects are confounded on this data (and which input would separate them), when
     nothing pays (no_significant_effect) and when a structured residual remains that nothing in
     the catalogue explains (unexplained_residual).";

const AFTER_HELP: &str = "\
Report JSON (--out FILE, or standard output), stable top-level keys:
  baseline    {parameters, holdout: {theta_rms, omega_rms, fit_percent}, residual_tests}
  findings    [{effect, parameters, stderr, gain: {omega_rms_before, omega_rms_after,
              fit_percent_before, fit_percent_after, delta_bic, ...}, confounded_with,
              ranked_by, separation}]; empty with unexplained_residual
  partial_findings  with unexplained_residual: the effects added (shaped like findings), not
              named as causes (each may be the catalogue's nearest match to what is outside it)
  extended    {parameters, holdout, residual_tests}; `sc simulate --params` accepts the file's
              extended.parameters object
  verdict     effects_found | no_significant_effect | unexplained_residual
  summary     the paragraph printed to standard error
  candidates  every candidate's held-out delta BIC against the baseline
  criterion, data, notes, elapsed_s
With --plots DIR: compare, residual_time, residual_angle and gain, as PNG and SVG.\nWith --html FILE: one self-contained page of the report with those figures inline.

Examples:
  sc diagnose data/paper_story.csv
  sc diagnose run1.csv --validate run2.csv --effects crank_viscous_damping,motor_coulomb_friction
  sc diagnose trace.csv --params known.json --out report.json --plots plots/
  sc diagnose data/paper_story.csv --out report.json --html report.html
  sc diagnose --mechanism axis data/emps/emps_estimation.csv \\
      --validate data/emps/emps_validation_pulses.csv --reference data/emps/emps_reference.json

With --mechanism axis (a direct-drive axis, u = m q_dd + effects; docs/guide-cli.md#real-data-emps):
IDIM-LS preprocessing (4th-order Butterworth forward-backward, central differences,
decimation, trimmed edges), then the ladder of models by held-out delta BIC of the force
prediction error, each rung's simulated velocity error from the measured force, the benchmark's
model against the published values, and the localization test of what remains. Report keys:
mechanism, verdict, summary, effects, ladder, parameters, candidates, reference, residual, data,
notes, elapsed_s.";

/// Show what the model gets wrong on held-out data, name the cause, extend it, measure the gain.
#[derive(Debug, clap::Args)]
#[command(long_about = LONG_ABOUT, after_help = AFTER_HELP)]
pub struct Args {
    /// Trace CSV files (columns t, theta, iq; omega optional), diagnosed together
    #[arg(value_name = "TRACE.csv", required = true)]
    traces: Vec<PathBuf>,

    /// Known parameters, JSON in SI units [default: the paper's Sec. 5.1 values]
    ///
    /// The motor, load and g, and the values of the parameters the baseline does not fit.
    /// Effects given here are known: kept as given and not searched. With an axis parameter
    /// file ("kind": "axis") its kind selects --mechanism axis, and its "controller", if any,
    /// is the records' (closed-loop validation); its values are not used.
    #[arg(long, value_name = "P.json", verbatim_doc_comment)]
    params: Option<PathBuf>,

    /// Validation traces: held out whole (the estimation traces are then used whole)
    #[arg(long, value_name = "OTHER.csv", conflicts_with = "holdout")]
    validate: Vec<PathBuf>,

    /// Fraction of each trace's duration held out at its end
    #[arg(long, value_name = "FRACTION", default_value_t = 0.3)]
    holdout: f64,

    /// Effects to try: `all`, or identifiers comma separated (see `sc effects`)
    #[arg(
        long,
        value_name = "all|LIST",
        value_delimiter = ',',
        default_value = "all"
    )]
    effects: Vec<String>,

    /// The baseline's free parameters, of m1, m2, m3, r, l, c_d [default: m1,m2,m3]
    ///
    /// The geometry r, l comes from --params by default: it can be measured, and on crank
    /// data alone it trades off against the masses and the effects (the equivalent
    /// parameters of docs/physics.md#identifiability), which blurs the diagnosis. Free it with
    /// --free m1,m2,m3,r,l.
    #[arg(
        long,
        value_name = "NAMES",
        value_delimiter = ',',
        verbatim_doc_comment
    )]
    free: Option<Vec<String>>,

    /// Seed of the baseline's GA
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,

    /// Most effects to add [default: 3; 5 with --mechanism axis, its whole catalogue]
    #[arg(long, value_name = "N")]
    max_effects: Option<usize>,

    /// The traces' theta is in raw encoder counts, N per revolution (converted to rad)
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    counts_per_rev: Option<f64>,

    /// Seconds per unit of the traces' t column: 1e-3 if t is in milliseconds, 1e-6 in
    /// microseconds (t is multiplied by it as it is read) [default: 1, t in s]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    time_scale: Option<f64>,

    /// Write the report JSON to FILE [default: standard output] (replaced atomically)
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,

    /// Skip the output-error refinement of the baseline and the extended model (faster; the
    /// estimates are then the equation-error ones, biased by noise and coarse sampling)
    #[arg(long)]
    no_refine: bool,

    /// How the traces' iq behaves between samples, in every simulation of them: zoh (held
    /// from each sample to the next: a drive that logs its own set-point, sc simulate --hold)
    /// or foh (linear: a sampled continuous current, such as sc simulate's trace of a smooth
    /// profile without --hold), or auto (the diagnosis runs under both and keeps the one
    /// whose extended model has the smaller in-sample BIC on the estimation output error,
    /// with a note; twice the time).
    /// Simulating a continuous current as held delays it by half a sample, a model error the
    /// diagnosis would otherwise report [default: zoh]
    #[arg(long, value_name = "zoh|foh|auto")]
    intersample: Option<String>,

    /// Write plots (PNG and SVG) into DIR
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,

    /// Write a one-page HTML report to FILE: verdict, findings, figures, candidates, data and
    /// the parameters JSON; self-contained (inline SVG and CSS, no external request) and
    /// replaced atomically
    #[arg(long, value_name = "FILE", verbatim_doc_comment)]
    html: Option<PathBuf>,

    /// Mechanism kind: slider_crank, or axis (a direct-drive axis: columns t, q and u, or
    /// `force`/`torque`, e.g. the EMPS benchmark) [default: the kind of --params, else
    /// slider_crank]
    #[arg(long, value_name = "KIND", verbatim_doc_comment)]
    mechanism: Option<String>,

    /// Axis only: a record column added to the drive as a known force on the axis, N
    /// (e.g. `pulses` of the EMPS validation record)
    #[arg(long, value_name = "COLUMN")]
    known_force: Option<String>,

    /// Axis only: a reference model (axis params JSON, e.g. data/emps/emps_reference.json, the
    /// EMPS benchmark's published model) whose structure is fitted and compared value by value.
    /// With a "controller" member (data/emps/emps_closed_loop.json) the records' controller too,
    /// for the closed-loop validation
    #[arg(long, value_name = "REF.json", verbatim_doc_comment)]
    reference: Option<PathBuf>,

    /// Axis only: a record column added to the controller's output in its drive units, for the
    /// closed-loop validation (the EMPS validation record's `pulses`, V)
    #[arg(long, value_name = "COLUMN", verbatim_doc_comment)]
    added_drive: Option<String>,

    #[command(flatten)]
    preprocess: crate::diagnose_axis::PreprocessArgs,
}

/// Named records as read, and the readers' notes.
pub(crate) type Read<T> = (Vec<(String, T)>, Vec<String>);

/// A trace reader (`Trace::read_csv_file`, `AxisTrace::read_csv_file`).
pub(crate) type Reader<T> = fn(&Path, &ReadOptions) -> Result<(T, Vec<String>), TraceError>;

/// Read every file with `read`, prefixing its notes with the file.
pub(crate) fn read_all<T>(
    paths: &[PathBuf],
    opts: &ReadOptions,
    read: Reader<T>,
) -> Result<Read<T>> {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    for p in paths {
        let name = p.display().to_string();
        let (trace, more) = read(p, opts)?;
        notes.extend(more.into_iter().map(|n| format!("{name}: {n}")));
        out.push((name, trace));
    }
    Ok((out, notes))
}

impl Args {
    fn options(&self) -> Result<DiagnoseOptions> {
        let names: Vec<&str> = match &self.free {
            Some(v) => v.iter().map(|s| s.as_str()).collect(),
            None => vec!["m1", "m2", "m3"],
        };
        let free = settings::free_set(MethodName::Rga, Some(&names), false)
            .map_err(|e| context("invalid --free", e))?;
        let effects = effect_list(&self.effects)?;
        let max_effects = self.max_effects.unwrap_or(3);
        if max_effects == 0 {
            return Err("--max-effects must be at least 1".into());
        }
        Ok(DiagnoseOptions {
            holdout: self.holdout,
            effects,
            free,
            method: Method::default_rga(self.seed),
            max_effects,
            refine: !self.no_refine,
            intersample: IntersampleChoice::parse(self.intersample.as_deref().unwrap_or("zoh"))
                .map_err(|e| context("invalid --intersample", e))?,
        })
    }
}

/// The mechanism kind: --mechanism, else the kind of --params, else slider_crank.
fn kind(args: &Args) -> Result<Kind> {
    crate::inputs::mechanism_kind(args.mechanism.as_deref(), args.params.as_deref())
}

/// The kind a parameter file declares (`"kind"`, slider_crank when absent).
pub(crate) fn kind_of_params(path: &Path) -> Result<Kind> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| context(format!("cannot read parameter file {}", path.display()), e))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| context(format!("{}: parameters JSON", path.display()), e))?;
    Kind::of_json(&value).map_err(|e| context(path.display().to_string(), e))
}

/// Run `sc diagnose --mechanism axis`.
fn run_axis(args: &Args) -> Result<()> {
    let axis_only =
        |flag: &str| format!("{flag} applies to the slider-crank only, not to --mechanism axis");
    if args.free.is_some() {
        return Err(axis_only("--free").into());
    }
    if args.no_refine {
        return Err(axis_only("--no-refine").into());
    }
    if args.intersample.is_some() {
        return Err(axis_only("--intersample").into());
    }
    let effects = effect_list(&args.effects)?;
    crate::diagnose_axis::run(&crate::diagnose_axis::AxisArgs {
        traces: &args.traces,
        validate: &args.validate,
        holdout: args.holdout,
        effects,
        max_effects: args.max_effects.unwrap_or(5),
        reference: args.reference.as_deref(),
        params: args.params.as_deref(),
        added_drive: args.added_drive.clone(),
        known_force: args.known_force.clone(),
        idim: args.preprocess.idim(),
        counts_per_rev: args.counts_per_rev,
        time_scale: args.time_scale.unwrap_or(1.0),
        out: args.out.as_deref(),
        plots: args.plots.as_deref(),
        html: args.html.as_deref(),
    })
}

/// `--effects`: `all` (None) or a list.
fn effect_list(raw: &[String]) -> Result<Option<Vec<String>>> {
    let effects: Vec<String> = raw
        .iter()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if effects.iter().any(|e| e == "all") {
        if effects.len() > 1 {
            return Err("--effects: `all` cannot be combined with a list".into());
        }
        Ok(None)
    } else if effects.is_empty() {
        Err("--effects: give `all` or at least one identifier".into())
    } else {
        Ok(Some(effects))
    }
}

/// Run `sc diagnose`.
pub fn run(args: &Args) -> Result<()> {
    if kind(args)? == Kind::Axis {
        return run_axis(args);
    }
    for (flag, given) in [
        ("--known-force", args.known_force.is_some()),
        ("--reference", args.reference.is_some()),
        ("--added-drive", args.added_drive.is_some()),
    ]
    .into_iter()
    .chain(args.preprocess.given())
    {
        if given {
            return Err(format!("{flag} applies to --mechanism axis only").into());
        }
    }
    let opts = args.options()?;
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
    let (est, mut notes) = read_all(&args.traces, &read, Trace::read_csv_file)?;
    let (val, more) = read_all(&args.validate, &read, Trace::read_csv_file)?;
    notes.extend(more);
    let (mut report, curves) = diagnose(&est, &val, &params, &opts)?;
    notes.append(&mut report.notes);
    report.notes = notes;
    if let Some(dir) = &args.plots {
        let written = sc_report::plots::write_plots(dir, &curves)
            .map_err(|e| format!("cannot write the plots: {e}"))?;
        eprintln!("plots: {} files in {}", written.len(), dir.display());
    }
    let page = html
        .as_ref()
        .map(|_| sc_report::html::diagnosis_page(&report, &curves))
        .transpose()
        .map_err(|e| format!("cannot render the HTML report: {e}"))?;
    write_report(sink, &report, |out| summary(&report, out))?;
    crate::output::write_html(html, page)
}

/// Write a report's JSON to `sink` (atomically), then its summary for a person to stderr.
pub(crate) fn write_report<R: serde::Serialize>(
    sink: Sink,
    report: &R,
    summary: impl FnOnce(&str) -> String,
) -> Result<()> {
    let json = serde_json::to_string_pretty(report)?;
    let name = sink.name();
    sink.write(|w| writeln!(w, "{json}"))?;
    eprint!("{}", summary(&name));
    Ok(())
}

/// The summary for a person.
fn summary(r: &Report, out: &str) -> String {
    let mut s = String::new();
    s.push_str(&format!("verdict: {}\n", r.verdict.as_str()));
    s.push_str(&format!("{}\n", r.summary));
    let mut ladder: Vec<_> = r
        .candidates
        .iter()
        .filter(|c| c.delta_bic.is_some())
        .collect();
    ladder.sort_by(|a, b| {
        a.delta_bic
            .unwrap_or(f64::INFINITY)
            .total_cmp(&b.delta_bic.unwrap_or(f64::INFINITY))
    });
    s.push_str(
        "candidates against the baseline (held-out delta BIC: equation-error screen, then \
         output error of the refined shortlist, which decides; below -10 pays):\n",
    );
    for c in ladder.iter().take(6) {
        let label = match &c.variant {
            Some(v) => format!("{} ({v})", c.effect),
            None => c.effect.clone(),
        };
        let output = c
            .delta_bic_output
            .map_or_else(|| "-".to_string(), |d| format!("{d:.1}"));
        s.push_str(&format!(
            "  {label:<36} {:>10.1} {output:>10}\n",
            c.delta_bic.unwrap_or(f64::NAN)
        ));
    }
    for n in &r.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s.push_str(&format!("report written to {out} ({:.2} s)\n", r.elapsed_s));
    s
}

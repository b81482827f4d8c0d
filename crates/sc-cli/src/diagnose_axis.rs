//! `sc diagnose --mechanism axis`: the ladder of axis models on measured records (the EMPS
//! benchmark's servo axis), judged on held-out data; see `sc_core::axis::diagnose`.

use std::path::{Path, PathBuf};

use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::{diagnose_axis, AxisDiagnoseOptions, AxisRecord};
use sc_core::axis::AxisParams;
use sc_core::preprocess::IdimOptions;
use sc_core::trace::{AxisTrace, ReadOptions};

use crate::diagnose::{read_all, write_report};
use crate::error::Result;
use crate::output::Sink;

/// The axis preprocessing options shared by `sc diagnose` and `sc identify`.
#[derive(Debug, Clone, clap::Args)]
pub struct PreprocessArgs {
    /// Axis only: the preprocessing's low-pass cutoff, Hz [default: min(100 Hz, 0.2 fs)]
    #[arg(long, value_name = "HZ")]
    pub cutoff: Option<f64>,

    /// Axis only: the preprocessing's decimation factor [default: to the cutoff's Nyquist]
    #[arg(long, value_name = "N")]
    pub decimate: Option<usize>,

    /// Axis only: the recorded force was held over each sample period (a digital controller's
    /// zero-order hold); align it with the acceleration before fitting [default: as recorded]
    #[arg(long, verbatim_doc_comment)]
    pub held_force: bool,
}

impl PreprocessArgs {
    /// The IDIM-LS options they set (the rest at their defaults).
    pub fn idim(&self) -> IdimOptions {
        IdimOptions {
            cutoff_hz: self.cutoff,
            decimate: self.decimate,
            held_force: self.held_force,
            ..IdimOptions::default()
        }
    }

    /// Each flag with whether it was given (to reject them for a slider-crank).
    pub fn given(&self) -> [(&'static str, bool); 3] {
        [
            ("--cutoff", self.cutoff.is_some()),
            ("--decimate", self.decimate.is_some()),
            ("--held-force", self.held_force),
        ]
    }
}

/// The axis options of `sc diagnose`.
pub struct AxisArgs<'a> {
    pub traces: &'a [PathBuf],
    pub validate: &'a [PathBuf],
    pub holdout: f64,
    pub effects: Option<Vec<String>>,
    pub max_effects: usize,
    pub reference: Option<&'a Path>,
    /// An axis params file (`--params`): its controller, if any, is the records'.
    pub params: Option<&'a Path>,
    /// `--added-drive`: a column added to the controller's output.
    pub added_drive: Option<String>,
    pub known_force: Option<String>,
    pub idim: IdimOptions,
    pub counts_per_rev: Option<f64>,
    /// Seconds per unit of t ([`ReadOptions::time_scale`]).
    pub time_scale: f64,
    pub out: Option<&'a Path>,
    pub plots: Option<&'a Path>,
    pub html: Option<&'a Path>,
}

fn as_records(read: &[(String, AxisTrace)]) -> Vec<AxisRecord<'_>> {
    read.iter().map(|(n, tr)| AxisRecord::of(n, tr)).collect()
}

/// Run the axis diagnosis.
pub fn run(a: &AxisArgs) -> Result<()> {
    if a.max_effects == 0 {
        return Err("--max-effects must be at least 1".into());
    }
    let reference = a.reference.map(AxisParams::from_json_file).transpose()?;
    let params = a.params.map(AxisParams::from_json_file).transpose()?;
    // The records' controller: --params's, else --reference's.
    let controller = params
        .as_ref()
        .and_then(|p| p.controller)
        .or_else(|| reference.as_ref().and_then(|r| r.controller));
    if a.added_drive.is_some() && controller.is_none() {
        return Err(
            "--added-drive is for the closed-loop validation: give --params or \
                    --reference with a \"controller\""
                .into(),
        );
    }
    let opts = AxisDiagnoseOptions {
        idim: a.idim.clone(),
        holdout: a.holdout,
        effects: a.effects.clone(),
        known_force: a.known_force.clone(),
        max_effects: a.max_effects,
        reference,
        controller,
        added_drive: a.added_drive.clone(),
        ..AxisDiagnoseOptions::default()
    };
    let sink = Sink::open(a.out)?;
    let html = crate::output::html_sink(a.html, a.out)?;
    let read = ReadOptions {
        counts_per_rev: a.counts_per_rev,
        time_scale: a.time_scale,
        ..ReadOptions::default()
    };
    let (est, mut notes) = read_all(a.traces, &read, AxisTrace::read_csv_file)?;
    let (val, more) = read_all(a.validate, &read, AxisTrace::read_csv_file)?;
    notes.extend(more);
    if let Some(k) = &a.known_force {
        let anywhere = est
            .iter()
            .chain(&val)
            .any(|(_, tr)| tr.others.iter().any(|(n, _)| n == k));
        if !anywhere {
            return Err(format!(
                "--known-force {k}: no record has a column `{k}` (the records' extra columns: {})",
                extra_columns(&est, &val)
            )
            .into());
        }
    }
    let est_r = as_records(&est);
    let val_r = as_records(&val);
    let (mut report, curves) = diagnose_axis(
        &est_r,
        (!val_r.is_empty()).then_some(val_r.as_slice()),
        &opts,
    )?;
    notes.append(&mut report.notes);
    report.notes = notes;
    if let Some(dir) = a.plots {
        let written = sc_report::plots::axis::write_axis_plots(dir, &curves, &report)
            .map_err(|e| format!("cannot write the plots: {e}"))?;
        eprintln!("plots: {} files in {}", written.len(), dir.display());
    }
    let page = html
        .as_ref()
        .map(|_| sc_report::html::axis_diagnosis_page(&report, &curves))
        .transpose()
        .map_err(|e| format!("cannot render the HTML report: {e}"))?;
    write_report(sink, &report, |out| summary(&report, out))?;
    crate::output::write_html(html, page)
}

fn extra_columns(est: &[(String, AxisTrace)], val: &[(String, AxisTrace)]) -> String {
    let mut names: Vec<&str> = est
        .iter()
        .chain(val)
        .flat_map(|(_, tr)| tr.others.iter().map(|(n, _)| n.as_str()))
        .collect();
    names.sort();
    names.dedup();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn summary(r: &AxisReport, out: &str) -> String {
    let mut s = format!("verdict: {}\n{}", r.verdict.as_str(), r.summary);
    for n in &r.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s.push_str(&format!("report written to {out} ({:.2} s)\n", r.elapsed_s));
    s
}

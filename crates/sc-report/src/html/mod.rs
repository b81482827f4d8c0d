//! One self-contained HTML page of a result: `sc diagnose --html`, `sc identify --html` and the
//! wheel's `report_html`.
//!
//! The page is rendered from the result's JSON (the object `--out` writes, or the dict the
//! wheel returns), so the CLI and Python draw the same page; [`ReportKind::of`] tells the four
//! kinds apart by their keys. Figures are inline SVG: the caller passes those it has curves
//! for ([`render_with_curves`], which [`diagnosis_page`] and [`axis_diagnosis_page`] call, draws
//! all four of `--plots`); those the JSON alone allows (the gain ladder, and for an axis the
//! binned residual) are drawn when the caller has none, and a note says what is missing.
//!
//! Self-contained and safe: inline CSS, inline SVG and one small inline script (the copy
//! button), no external request; every text of the report (summaries, notes, file names) is
//! escaped ([`markup::escape`]), figures pass the SVG gate of [`svg`], and a
//! Content-Security-Policy ([`csp`]) forbids loading anything and any other script.

use serde::Serialize;
use serde_json::Value;

use sc_core::axis::diagnose::AxisCurves;
use sc_core::diagnose::{CandidateBar, Curves};

use crate::plots::identify::{identify_svg, IdentifyCurves};
use crate::plots::{axis::axis_svgs, slider_svgs, Svg};

mod axis;
mod csp;
mod diagnose;
mod identify;
pub mod markup;
mod page;
pub mod svg;
#[cfg(test)]
mod tests;

pub use page::{SCRIPT, STYLE};

/// What a result JSON is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportKind {
    /// `sc diagnose` (slider-crank): keys `baseline`, `findings`, `extended`, ...
    Diagnosis,
    /// `sc diagnose --mechanism axis`: `"mechanism": "axis"`, `ladder`, ...
    AxisDiagnosis,
    /// `sc identify` (slider-crank): keys `method`, `estimate`, `stderr`, ...
    Identification,
    /// `sc identify --mechanism axis`: `"method": "idim-ls"`, `estimates`, `rms_force`, ...
    AxisIdentification,
}

impl ReportKind {
    /// The kind of `report`, or an error saying what was expected.
    pub fn of(report: &Value) -> Result<ReportKind, String> {
        let has = |k: &str| report.get(k).is_some();
        if !report.is_object() {
            return Err(format!(
                "a report must be a JSON object, not {}",
                json_type(report)
            ));
        }
        if report["mechanism"] == "axis" && has("ladder") {
            Ok(ReportKind::AxisDiagnosis)
        } else if has("baseline") && has("findings") {
            Ok(ReportKind::Diagnosis)
        } else if has("estimates") && has("rms_force") {
            Ok(ReportKind::AxisIdentification)
        } else if has("method") && has("estimate") {
            Ok(ReportKind::Identification)
        } else {
            Err(
                "not a diagnosis report or an identification result: expected the keys of \
                 `sc diagnose` (baseline, findings, ...), `sc diagnose --mechanism axis` \
                 (mechanism, ladder, ...) or `sc identify` (method, estimate or estimates, ...)"
                    .into(),
            )
        }
    }

    /// True for the two diagnosis kinds.
    pub fn is_diagnosis(self) -> bool {
        matches!(self, ReportKind::Diagnosis | ReportKind::AxisDiagnosis)
    }
}

fn json_type(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// The page of `report` (any [`ReportKind`]) with `figures` (SVG of this crate's plots).
/// Without figures, a diagnosis gets those its JSON allows (see the module docs).
pub fn render(report: &Value, figures: &[Svg]) -> Result<String, String> {
    let kind = ReportKind::of(report)?;
    let (own, missing) = if figures.is_empty() {
        from_json_alone(kind, report)?
    } else {
        (Vec::new(), None)
    };
    let figures = if figures.is_empty() { &own } else { figures };
    let missing = missing.as_deref();
    match kind {
        ReportKind::Diagnosis => diagnose::page(report, figures, missing),
        ReportKind::AxisDiagnosis => axis::page(report, figures, missing),
        ReportKind::Identification => identify::page(report, figures, missing),
        ReportKind::AxisIdentification => identify::axis_page(report, figures, missing),
    }
}

/// The figures the JSON of `report` allows, and a note on the others.
fn from_json_alone(kind: ReportKind, report: &Value) -> Result<(Vec<Svg>, Option<String>), String> {
    let (command, function) = match kind {
        ReportKind::Diagnosis => ("sc diagnose --html", "slidercrank.diagnose"),
        ReportKind::AxisDiagnosis => ("sc diagnose --html", "slidercrank.diagnose_axis"),
        _ => ("sc identify --html", "slidercrank.identify"),
    };
    let note = format!(
        "This page was rendered from the result JSON alone, which carries no curves: the \
         figures of the measured records against the model are drawn by `{command}`, and by \
         `slidercrank.report_html` of the result that `{function}` returned."
    );
    let figures = match kind {
        ReportKind::Diagnosis => slider_svgs(&gain_curves(report))?
            .into_iter()
            .filter(|s| s.stem == "gain")
            .collect(),
        ReportKind::AxisDiagnosis => axis_svgs(&AxisCurves::default(), report, true)?,
        _ => Vec::new(),
    };
    Ok((figures, Some(note)))
}

/// The gain chart's bars from a diagnosis report's `candidates` (a selected effect is one of
/// its `findings` or `partial_findings`, in the extended model either way) and the threshold
/// from its `criterion`.
fn gain_curves(report: &Value) -> Curves {
    let selected: Vec<&str> = markup::items(&report["findings"])
        .iter()
        .chain(markup::items(&report["partial_findings"]).iter())
        .filter_map(|f| f["effect"].as_str())
        .collect();
    let candidates = markup::items(&report["candidates"])
        .iter()
        .map(|c| {
            let effect = c["effect"].as_str().unwrap_or("?");
            CandidateBar {
                label: match c["variant"].as_str() {
                    Some(v) => format!("{effect} ({v})"),
                    None => effect.to_string(),
                },
                delta_bic: c["delta_bic"].as_f64().unwrap_or(f64::NAN),
                selected: selected.contains(&effect),
            }
        })
        .collect();
    Curves {
        holdout: Vec::new(),
        candidates,
        threshold: report["criterion"]["threshold"]
            .as_f64()
            .unwrap_or(f64::NAN),
    }
}

fn to_json<R: Serialize>(report: &R) -> Result<Value, String> {
    serde_json::to_value(report).map_err(|e| format!("the report does not serialise: {e}"))
}

/// The curves behind a page's figures, as the run that made the report left them (the JSON
/// carries none): what `--plots` draws.
#[derive(Debug, Clone, Copy)]
pub enum PageCurves<'a> {
    /// A slider-crank diagnosis's curves: all four figures (gain first).
    Diagnosis(&'a Curves),
    /// An axis diagnosis's curves: its four figures, five with a controller (ladder first).
    AxisDiagnosis(&'a AxisCurves),
    /// An identification's (either kind's) compare figure.
    Identification(&'a IdentifyCurves),
}

/// The page of `report` (the result's JSON, any [`ReportKind`]) with every figure of
/// `curves`: the page of `--html`. The CLI and the wheel's `report_html` of a result they
/// have the curves of both render through here, so for the same run they write the same page.
pub fn render_with_curves(report: &Value, curves: PageCurves<'_>) -> Result<String, String> {
    let kind = ReportKind::of(report)?;
    let figures = match (kind, curves) {
        (ReportKind::Diagnosis, PageCurves::Diagnosis(c)) => {
            let mut figures = slider_svgs(c)?;
            figures.sort_by_key(|s| s.stem != "gain");
            figures
        }
        (ReportKind::AxisDiagnosis, PageCurves::AxisDiagnosis(c)) => axis_svgs(c, report, false)?,
        (
            ReportKind::Identification | ReportKind::AxisIdentification,
            PageCurves::Identification(c),
        ) => vec![identify_svg(c)?],
        (kind, _) => {
            return Err(format!(
                "the figures' curves are not those of this report (a {kind:?} report)"
            ))
        }
    };
    render(report, &figures)
}

/// The page of a slider-crank diagnosis with all four figures of `--plots` (gain first).
pub fn diagnosis_page(
    report: &sc_core::diagnose::Report,
    curves: &Curves,
) -> Result<String, String> {
    render_with_curves(&to_json(report)?, PageCurves::Diagnosis(curves))
}

/// The page of an axis diagnosis with the figures of `--plots` (ladder first; the closed-loop
/// one only when a controller was known).
pub fn axis_diagnosis_page(
    report: &sc_core::axis::diagnose::report::AxisReport,
    curves: &AxisCurves,
) -> Result<String, String> {
    render_with_curves(&to_json(report)?, PageCurves::AxisDiagnosis(curves))
}

/// The page of an identification (either kind's result, serialisable to its JSON) with the
/// compare figure of `curves` when given.
pub fn identification_page<R: Serialize>(
    report: &R,
    curves: Option<&IdentifyCurves>,
) -> Result<String, String> {
    let json = to_json(report)?;
    match curves {
        Some(c) => render_with_curves(&json, PageCurves::Identification(c)),
        None => render(&json, &[]),
    }
}

/// The names of the input files, for a subtitle: file names (without directories), those of
/// held-out tails once, joined.
fn data_names<'a>(names: impl Iterator<Item = &'a Value>) -> String {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        let Some(name) = n.as_str() else { continue };
        let name = name.strip_suffix(" (held out)").unwrap_or(name);
        let short = std::path::Path::new(name)
            .file_name()
            .map_or_else(|| name.to_string(), |f| f.to_string_lossy().into_owned());
        if !out.contains(&short) {
            out.push(short);
        }
    }
    if out.is_empty() {
        "no named data".into()
    } else {
        out.join(", ")
    }
}

/// A wall time in s, for a person.
fn elapsed(v: &Value) -> String {
    match v.as_f64() {
        Some(s) if s.is_finite() => format!("{s:.2} s"),
        _ => markup::MISSING.into(),
    }
}

/// The verdict in words.
fn verdict_words(verdict: &str) -> &'static str {
    match verdict {
        "effects_found" => "Effects found",
        "no_significant_effect" => "No significant effect",
        "unexplained_residual" => "Unexplained residual",
        _ => "Verdict unknown",
    }
}

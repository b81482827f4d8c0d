//! An identification job end to end, shared by the CLI and the wheel: complete each trace's
//! derivatives, fit, optionally refine by output error and use slider measurements, and say
//! what was done.

use serde::Serialize;

use super::fit::{identify, Fit, Method};
use super::refine::refine;
use super::rga::Generation;
use super::slider::{has_slider, with_slider, SliderGain};
use super::varpro::{grid_search, VarproOptions};
use super::{values_of, EquationData, FreeSet, IdentifyError};
use crate::derivative::{complete_derivatives, DerivativeError, DerivativeReport, WindowChoice};
use crate::trace::Trace;

/// Estimate omega and/or alpha where a trace lacks them (a Savitzky-Golay differentiator with
/// an automatic window); returns the completed trace and notes for the user.
pub fn prepare(trace: Trace) -> Result<(Trace, Vec<String>), DerivativeError> {
    if trace.omega.is_some() && trace.alpha.is_some() {
        return Ok((trace, Vec::new()));
    }
    let (completed, report) = complete_derivatives(&trace, WindowChoice::Auto)?;
    let mut notes = vec![derivative_note(&report)];
    notes.extend(report.notes.iter().map(|n| format!("derivatives: {n}")));
    Ok((completed, notes))
}

/// Sample indices `s` where a held current steps between samples `s - 1` and `s`: jumps
/// larger than 5 times the median jump and than 1e-9 of the largest current (for a
/// piecewise-constant profile every non-zero jump; for a sampled continuous one, none).
pub fn current_steps(iq: &[f64]) -> Vec<usize> {
    let jumps: Vec<f64> = iq.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if jumps.is_empty() {
        return Vec::new();
    }
    let mut sorted = jumps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let peak = iq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let floor = (5.0 * median).max(1e-9 * peak);
    jumps
        .iter()
        .enumerate()
        .filter(|(_, j)| **j > floor)
        .map(|(i, _)| i + 1)
        .collect()
}

/// [`prepare`] for the equation-error fit: also which samples of the completed trace to fit.
/// A smoothing differentiator whose window straddles a step of the held current fits one
/// polynomial across the kink that the step puts in the speed, so its acceleration is wrong
/// there; those samples are left out of the equation error (they stay in the trace, for the
/// output error and the re-simulation, which treat the step exactly). All are kept when
/// nothing was differentiated, or when fewer than half would remain (with a note).
pub fn prepare_for_fit(trace: Trace) -> Result<(Trace, Vec<bool>, Vec<String>), DerivativeError> {
    if trace.omega.is_some() && trace.alpha.is_some() {
        let n = trace.len();
        return Ok((trace, vec![true; n], Vec::new()));
    }
    let steps = current_steps(&trace.iq);
    let (completed, report) = complete_derivatives(&trace, WindowChoice::Auto)?;
    let mut notes = vec![derivative_note(&report)];
    notes.extend(report.notes.iter().map(|n| format!("derivatives: {n}")));
    let m = report.half_window;
    let mut keep = vec![true; completed.len()];
    if m > 0 {
        for s in &steps {
            // Original sample i (completed index i - m) straddles s when i - m < s <= i + m.
            let lo = s.saturating_sub(m);
            let hi = s + m - 1;
            for i in lo..=hi {
                if let Some(k) = i.checked_sub(m).and_then(|j| keep.get_mut(j)) {
                    *k = false;
                }
            }
        }
    }
    let dropped = keep.iter().filter(|k| !**k).count();
    if dropped > 0 {
        if 2 * dropped > keep.len() {
            keep.iter_mut().for_each(|k| *k = true);
            notes.push(format!(
                "the differentiator's window straddles a step of the current at {dropped} of                  {} samples; all are fitted (too few would remain), so expect biased                  accelerations near the {} steps",
                completed.len(),
                steps.len()
            ));
        } else {
            notes.push(format!(
                "equation error: {dropped} of {} samples left out, whose differentiator window                  straddles one of the current's {} steps",
                completed.len(),
                steps.len()
            ));
        }
    }
    Ok((completed, keep, notes))
}

/// The samples of `trace` where `keep` is true (all channels).
pub fn kept(trace: &Trace, keep: &[bool]) -> Trace {
    let pick = |v: &[f64]| -> Vec<f64> {
        v.iter()
            .zip(keep)
            .filter(|(_, k)| **k)
            .map(|(x, _)| *x)
            .collect()
    };
    Trace {
        t: pick(&trace.t),
        theta: pick(&trace.theta),
        omega: trace.omega.as_deref().map(pick),
        alpha: trace.alpha.as_deref().map(pick),
        iq: pick(&trace.iq),
        x_b: trace.x_b.as_deref().map(pick),
        v_b: trace.v_b.as_deref().map(pick),
    }
}

/// The note saying how the derivatives were estimated.
pub fn derivative_note(r: &DerivativeReport) -> String {
    let unit = if r.source.contains("measured omega") {
        "rad/s"
    } else {
        "rad"
    };
    let plural = if r.trimmed == 1 { "" } else { "s" };
    format!(
        "derivatives estimated ({}) with a Savitzky-Golay differentiator of order {} over {} \
         samples (half-window {}, dt = {} ms), signal noise {:.1e} {unit}; {} sample{plural} \
         trimmed at each end",
        r.source,
        r.order,
        2 * r.half_window + 1,
        r.half_window,
        (r.dt * 1e9).round() / 1e6,
        r.noise_rms,
        r.trimmed,
    )
}

/// What to do after the equation-error fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stages {
    /// Output-error refinement (`--refine`).
    pub refine: bool,
    /// Use slider measurements x_b, v_b when a trace has them (on by default in the CLI).
    pub slider: bool,
}

/// Output-error refinement figures.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RefineSummary {
    /// Weighted output-error sum of squares at the equation-error estimate.
    pub cost_before: f64,
    /// ... after refinement.
    pub cost_after: f64,
}

/// The fit and what the later stages contributed.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The final fit.
    pub fit: Fit,
    /// The refinement figures, if refined.
    pub refine: Option<RefineSummary>,
    /// The slider data's gain, if used.
    pub slider: Option<SliderGain>,
}

/// Fit `data` (built from `traces`) with `method`, then run the requested stages.
pub fn run(
    data: &EquationData,
    traces: &[&Trace],
    free: &FreeSet,
    method: &Method,
    stages: Stages,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<Outcome, IdentifyError> {
    let mut fit = identify(data, free, method, observe)?;
    let mut slider = None;
    let geometry_free = !free.nonlinear().is_empty();
    if stages.slider && geometry_free && has_slider(traces) {
        let (joint, gain) = with_slider(&fit, data, traces, free)?;
        fit = joint;
        slider = Some(gain);
    }
    let mut refined = None;
    if stages.refine {
        // Extra starts for the multi-start refinement: the best cells of a coarse separable
        // least-squares grid over the free geometry.
        let starts: Vec<super::Values> = if geometry_free {
            let grid = VarproOptions {
                grid: 21,
                starts: 24,
            };
            grid_search(data, &values_of(&fit.params), free, &grid)
                .0
                .into_iter()
                .map(|(v, _)| v)
                .collect()
        } else {
            Vec::new()
        };
        let r = refine(&fit, data, traces, free, &starts)?;
        refined = Some(RefineSummary {
            cost_before: r.cost_before,
            cost_after: r.cost_after,
        });
        fit = r.fit;
    }
    Ok(Outcome {
        fit,
        refine: refined,
        slider,
    })
}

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

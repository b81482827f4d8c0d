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
use crate::derivative::{
    complete_derivatives, DerivativeError, DerivativeReport, SgFilter, WindowChoice,
};
use crate::params::Params;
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

/// Original sample indices `s` where the crank reverses between samples `s - 1` and `s`
/// (the completed trace's speed changes sign; `trimmed` samples were cut from its start).
/// Coulomb friction switches there, so the acceleration jumps: a smoothing differentiator
/// across it is biased, as across a step of the current.
pub fn crank_reversals(completed: &Trace, trimmed: usize) -> Vec<usize> {
    let Some(w) = completed.omega.as_deref() else {
        return Vec::new();
    };
    w.windows(2)
        .enumerate()
        .filter(|(_, p)| p[0] * p[1] < 0.0)
        .map(|(j, _)| j + 1 + trimmed)
        .collect()
}

/// How the logged current behaves between samples (as MATLAB's `iddata` `InterSample`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Intersample {
    /// Held from each sample to the next (a drive that logs its own set-point).
    Zoh,
    /// Linear between samples (a sampled continuous current).
    Foh,
}

impl Intersample {
    /// Stable name (`zoh`, `foh`).
    pub fn name(self) -> &'static str {
        match self {
            Intersample::Zoh => "zoh",
            Intersample::Foh => "foh",
        }
    }
}

/// The user's choice: one reading, or `auto` (fit both, keep the likelier).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntersampleChoice {
    /// Held.
    Zoh,
    /// Linear.
    Foh,
    /// Both fitted; the one with the smaller equation-error sum of squares (the larger
    /// Gaussian likelihood on the same samples) is kept.
    #[default]
    Auto,
}

impl IntersampleChoice {
    /// Parse `zoh`, `foh` or `auto`.
    pub fn parse(name: &str) -> Result<IntersampleChoice, IdentifyError> {
        match name.trim() {
            "zoh" => Ok(IntersampleChoice::Zoh),
            "foh" => Ok(IntersampleChoice::Foh),
            "auto" => Ok(IntersampleChoice::Auto),
            other => Err(IdentifyError::Option {
                option: "intersample",
                reason: format!("unknown reading `{other}` (known: zoh, foh, auto)"),
            }),
        }
    }

    /// The readings to fit.
    pub fn readings(self) -> Vec<Intersample> {
        match self {
            IntersampleChoice::Zoh => vec![Intersample::Zoh],
            IntersampleChoice::Foh => vec![Intersample::Foh],
            IntersampleChoice::Auto => vec![Intersample::Zoh, Intersample::Foh],
        }
    }

    /// Stable name.
    pub fn name(self) -> &'static str {
        match self {
            IntersampleChoice::Zoh => "zoh",
            IntersampleChoice::Foh => "foh",
            IntersampleChoice::Auto => "auto",
        }
    }
}

/// The equation data of `prepared` (named traces) for each reading `choice` asks for, in
/// [`Intersample`] order; one (zoh) where no trace's readings differ (every acceleration
/// measured: the readings coincide).
pub fn equation_datas(
    choice: IntersampleChoice,
    prepared: &[(&str, &Prepared)],
    template: &Params,
) -> Result<Vec<(Intersample, EquationData)>, IdentifyError> {
    let sets: Vec<(&str, &[Trace; 2])> = prepared.iter().map(|(n, p)| (*n, &p.fitted)).collect();
    reading_datas(choice, &sets, readings_differ(prepared), template)
}

/// Whether any trace's two readings of the current differ ([`Prepared::readings_differ`]).
fn readings_differ(prepared: &[(&str, &Prepared)]) -> bool {
    prepared.iter().any(|(_, p)| p.readings_differ)
}

/// The equation data of the named per-reading samples `sets` for each reading `choice` asks
/// for (zoh alone where the readings do not differ).
fn reading_datas(
    choice: IntersampleChoice,
    sets: &[(&str, &[Trace; 2])],
    differ: bool,
    template: &Params,
) -> Result<Vec<ReadingData>, IdentifyError> {
    choice
        .readings()
        .into_iter()
        .filter(|r| *r == Intersample::Zoh || differ)
        .map(|reading| {
            let named: Vec<(&str, &Trace)> = sets
                .iter()
                .map(|(name, s)| (*name, &s[reading as usize]))
                .collect();
            EquationData::new(&named, template).map(|d| (reading, d))
        })
        .collect()
}

/// One reading of the current and its equation data.
pub type ReadingData = (Intersample, EquationData);

/// Half-windows (chosen, alternate) of the differentiators, samples.
pub type HalfWindows = (usize, usize);

/// The alternate equation-error samples of a trace ([`Prepared::alternate`]).
pub type Alternate = ([Trace; 2], HalfWindows);

/// [`equation_datas`] of the traces' alternate differentiator ([`Prepared::alternate`]),
/// with the half-windows (chosen, alternate) of the first trace; None unless every trace has
/// one.
pub fn alternate_datas(
    choice: IntersampleChoice,
    prepared: &[(&str, &Prepared)],
    template: &Params,
) -> Option<(Vec<ReadingData>, HalfWindows)> {
    let alts: Vec<(&str, &Alternate)> = prepared
        .iter()
        .map(|(name, p)| p.alternate.as_ref().map(|a| (*name, a)))
        .collect::<Option<_>>()?;
    let windows = alts.first()?.1 .1;
    let sets: Vec<(&str, &[Trace; 2])> = alts.iter().map(|(n, a)| (*n, &a.0)).collect();
    let datas = reading_datas(choice, &sets, readings_differ(prepared), template).ok()?;
    Some((datas, windows))
}

/// The derivative sensitivity of an equation-error estimate: how far the estimates move when
/// the differentiator's window is half as long again ([`run_readings`]).
#[derive(Debug, Clone, Serialize)]
pub struct DerivativeSensitivity {
    /// Half-windows of the chosen and of the alternate differentiator, samples.
    pub half_windows: (usize, usize),
    /// Alternate minus chosen estimate, per free parameter by name, in its unit.
    pub shift: std::collections::BTreeMap<String, f64>,
}

/// A trace prepared for identification.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The whole trace with its derivatives (the slider stage; the re-simulation's first
    /// state).
    pub trace: Trace,
    /// The same samples with the measured channels only (theta; omega, x_b, v_b where they
    /// were measured; no alpha): what the output error compares with. A speed differentiated
    /// from theta is smoothed and biased, and its noise is correlated: weighted as a
    /// measurement, it would pull the refinement away from what was measured.
    pub measured: Trace,
    /// The samples the equation error fits, with the current as each reading sees it at the
    /// differentiator's centre (held: the mean of the values held before and after the
    /// sample; linear: the sample itself), in [`Intersample`] order (zoh, foh).
    pub fitted: [Trace; 2],
    /// Whether the two readings' equation errors differ (false where the acceleration is
    /// measured: then both take the sample's current, and one fit serves both).
    pub readings_differ: bool,
    /// [`Prepared::fitted`] again with a differentiator window half as long again (same
    /// order), and its half-windows (chosen, alternate): the derivative sensitivity of the
    /// equation error ([`run_readings`]). None where nothing was differentiated or the trace
    /// is too short for the longer window.
    pub alternate: Option<Alternate>,
    /// The differentiator's (half-window, order), samples, where one was used.
    pub differentiator: Option<(usize, usize)>,
    /// The encoder lattice the angle was found on (and centred for), if any.
    pub lattice: Option<crate::encoder::Lattice>,
    /// What was done.
    pub notes: Vec<String>,
}

/// [`prepare`] for the equation-error fit.
///
/// - **Angle.** An angle on an encoder's lattice (exact, or under noise) is read as the middle
///   of each count ([`crate::encoder::centre_counts`], with a note): the counts sit half a
///   count below the angle on average.
/// - **Samples.** A smoothing differentiator whose window straddles a step of the held
///   current fits one polynomial across the kink that the step puts in the speed, so its
///   acceleration is wrong there; those samples are left out of the equation error (they stay
///   in the trace, for the output error and the re-simulation, which treat the step
///   exactly). So are those whose window straddles a reversal of the crank (a sign change of
///   the speed), where Coulomb friction switches and the acceleration jumps. All are kept
///   when nothing was differentiated, or when fewer than half would remain (with a note).
/// - **The current.** A centred differentiator's acceleration at sample i averages the motion
///   on both sides of t_i. A held current is `iq[i-1]` before t_i and `iq[i]` after, so the
///   torque that matches it is `K_t (iq[i-1] + iq[i]) / 2` (to first order: a held signal is
///   the continuous one delayed by half a sample); a linear one is `iq[i]`. Where the
///   acceleration is measured, both readings take `iq[i]`.
pub fn prepare_for_fit(mut trace: Trace) -> Result<Prepared, DerivativeError> {
    let lattice = crate::encoder::centre_counts(&mut trace.theta);
    // Only a differentiated trace gets an alternate window, prepared from the trace as read.
    let differentiated = trace.omega.is_none() || trace.alpha.is_none();
    let original = differentiated.then(|| trace.clone());
    let mut prepared = prepare_with(trace, WindowChoice::Auto)?;
    if let Some(lat) = lattice {
        prepared.prepared.notes.push(lat.note());
    }
    prepared.prepared.lattice = lattice;
    if let (Some((m, order)), Some(trace)) = (prepared.filter, original) {
        let m_alt = m + (m / 2).max(1);
        prepared.prepared.alternate = SgFilter::new(m_alt, order)
            .ok()
            .and_then(|f| prepare_with(trace, WindowChoice::Fixed(f)).ok())
            .map(|alt| (alt.prepared.fitted, (m, m_alt)));
    }
    Ok(prepared.prepared)
}

/// [`prepare_for_fit`] for a record measured like `like`: its angle on `like`'s lattice (if
/// any) centred without a search, its derivatives by `like`'s differentiator, no alternate.
/// The replica check's records ([`super::replica`]), processed as the data were.
pub fn prepare_like(mut trace: Trace, like: &Prepared) -> Result<Prepared, DerivativeError> {
    if let Some(lat) = like.lattice {
        lat.centre(&mut trace.theta);
    }
    let window = like
        .differentiator
        .and_then(|(m, order)| SgFilter::new(m, order).ok())
        .map_or(WindowChoice::Auto, WindowChoice::Fixed);
    Ok(prepare_with(trace, window)?.prepared)
}

/// A [`Prepared`] and the differentiator it used (half-window, order), if any.
struct WithFilter {
    prepared: Prepared,
    filter: Option<(usize, usize)>,
}

/// [`prepare_for_fit`] with the differentiator `window` (no alternate).
fn prepare_with(mut trace: Trace, window: WindowChoice) -> Result<WithFilter, DerivativeError> {
    if trace.omega.is_some() && trace.alpha.is_some() {
        let fitted = [trace.clone(), trace.clone()];
        // The measured channels: a copy without alpha (taken out, not copied and dropped).
        let alpha = trace.alpha.take();
        let measured = trace.clone();
        trace.alpha = alpha;
        return Ok(WithFilter {
            prepared: Prepared {
                measured,
                trace,
                fitted,
                readings_differ: false,
                alternate: None,
                differentiator: None,
                lattice: None,
                notes: Vec::new(),
            },
            filter: None,
        });
    }
    let raw_iq = trace.iq.clone();
    let (completed, report) = complete_derivatives(&trace, window)?;
    let current = current_steps(&trace.iq);
    let reversals = crank_reversals(&completed, report.trimmed);
    let mut steps: Vec<usize> = current.iter().chain(&reversals).copied().collect();
    steps.sort_unstable();
    steps.dedup();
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
                "the differentiator's window straddles a step of the current or a reversal of \
                 the crank at {dropped} of {} samples; all are fitted (too few would remain), \
                 so expect biased accelerations near the {} steps and reversals",
                completed.len(),
                steps.len()
            ));
        } else {
            notes.push(format!(
                "equation error: {dropped} of {} samples left out, whose differentiator window \
                 straddles one of the current's {} steps or one of the crank's {} reversals",
                completed.len(),
                current.len(),
                reversals.len()
            ));
        }
    }
    let foh = kept(&completed, &keep);
    let mut held = completed.clone();
    for (j, v) in held.iq.iter_mut().enumerate() {
        let i = j + report.trimmed;
        if i > 0 {
            *v = 0.5 * (raw_iq[i - 1] + raw_iq[i]);
        }
    }
    let zoh = kept(&held, &keep);
    let measured = Trace {
        omega: trace
            .omega
            .is_some()
            .then(|| completed.omega.clone())
            .flatten(),
        alpha: None,
        ..completed.clone()
    };
    let filter = (report.half_window > 0).then_some((report.half_window, report.order));
    Ok(WithFilter {
        filter,
        prepared: Prepared {
            measured,
            trace: completed,
            fitted: [zoh, foh],
            readings_differ: true,
            alternate: None,
            differentiator: filter,
            lattice: None,
            notes,
        },
    })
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

/// The records the stages after the equation-error fit work on, in the same order.
#[derive(Debug, Clone, Copy)]
pub struct Traces<'a> {
    /// With their derivatives completed ([`Prepared::trace`]): the slider stage and the
    /// re-simulation's first state.
    pub completed: &'a [&'a Trace],
    /// Their measured channels alone ([`Prepared::measured`]): the output error.
    pub measured: &'a [&'a Trace],
}

impl<'a> Traces<'a> {
    /// The same traces for both: every channel they carry is taken as measured.
    pub fn same(traces: &'a [&'a Trace]) -> Self {
        Traces {
            completed: traces,
            measured: traces,
        }
    }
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
    /// The reading of the current between samples that was used, and how it was chosen.
    pub intersample: Option<IntersampleReport>,
    /// The equation-error estimate's derivative sensitivity (the default fit alone, when the
    /// alternate data were given), folded into its standard errors.
    pub derivative_sensitivity: Option<DerivativeSensitivity>,
    /// The equation-error estimate's replica check ([`super::replica`]; the default fit
    /// alone, from [`run_prepared`]), folded into its standard errors.
    pub replica_check: Option<super::replica::ReplicaCheck>,
}

/// Which reading of the current was used ([`run_readings`]).
#[derive(Debug, Clone, Serialize)]
pub struct IntersampleReport {
    /// `zoh`, `foh` or `auto`, as asked.
    pub choice: &'static str,
    /// The reading used.
    pub used: Intersample,
    /// The equation-error sum of squares of each fitted reading at its optimum, N^2 m^2.
    pub equation_sse: std::collections::BTreeMap<&'static str, f64>,
}

/// The whole job on prepared traces, as the CLI and the wheel run it: the equation data of
/// each reading asked for and of the alternate differentiator, then [`run_readings`] over
/// the completed and the measured traces.
pub fn run_prepared(
    choice: IntersampleChoice,
    prepared: &[(&str, &Prepared)],
    template: &Params,
    free: &FreeSet,
    method: &Method,
    stages: Stages,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<Outcome, IdentifyError> {
    let datas = equation_datas(choice, prepared, template)?;
    let alternates = alternate_datas(choice, prepared, template);
    let completed: Vec<&Trace> = prepared.iter().map(|(_, p)| &p.trace).collect();
    let measured: Vec<&Trace> = prepared.iter().map(|(_, p)| &p.measured).collect();
    let mut out = run_readings(
        choice,
        &datas,
        alternates.as_ref().map(|(d, w)| (d.as_slice(), *w)),
        Traces {
            completed: &completed,
            measured: &measured,
        },
        free,
        method,
        stages,
        observe,
    )?;
    if out.refine.is_none() && out.slider.is_none() {
        let reading = out
            .intersample
            .as_ref()
            .map_or(Intersample::Zoh, |i| i.used);
        if let Some(check) =
            super::replica::check(&out.fit, prepared, template, free, method, reading)
        {
            if let Some((_, data)) = datas.iter().find(|(r, _)| *r == reading) {
                super::replica::correct(&mut out.fit, &check, data, free);
                out.replica_check = Some(check);
            }
        }
    }
    Ok(out)
}

/// [`run`] for each reading of the current in `datas` (equation data built from
/// [`Prepared::fitted`]), keeping the one whose equation-error fit has the smaller sum of
/// squares: on the same samples, with the same parameters, the larger Gaussian likelihood.
/// Ties go to the first (zoh). With `alternates` ([`alternate_datas`]) and neither
/// refinement nor slider data, the equation-error estimate's standard errors also carry its
/// derivative sensitivity ([`Outcome::derivative_sensitivity`]).
#[allow(clippy::too_many_arguments)]
pub fn run_readings(
    choice: IntersampleChoice,
    datas: &[(Intersample, EquationData)],
    alternates: Option<(&[ReadingData], HalfWindows)>,
    traces: Traces,
    free: &FreeSet,
    method: &Method,
    stages: Stages,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<Outcome, IdentifyError> {
    let mut out = run_readings_only(choice, datas, traces, free, method, stages, observe)?;
    if out.refine.is_none() && out.slider.is_none() {
        let used = out.intersample.as_ref().map(|i| i.used);
        if let Some((alt, windows)) = alternates {
            if let Some((_, data)) = alt.iter().find(|(r, _)| Some(*r) == used) {
                widen_by_derivative_sensitivity(&mut out, data, windows, free, method);
            }
        }
    }
    Ok(out)
}

/// Refit the equation error on `alt` (the same traces differentiated with a window half as
/// long again) and fold the shift of every estimate into its standard error (in quadrature):
/// the equation error's derivatives are biased by the noise they differentiate (errors in
/// the variables) and by smoothing, and both change with the window, while the standard
/// errors of one fit see neither. A warning says where a shift exceeds the standard error.
fn widen_by_derivative_sensitivity(
    out: &mut Outcome,
    alt: &EquationData,
    windows: HalfWindows,
    free: &FreeSet,
    method: &Method,
) {
    let Ok(other) = identify(alt, free, method, |_| true) else {
        return;
    };
    let fit = &mut out.fit;
    let names: Vec<&str> = fit.free.iter().map(|p| p.name()).collect();
    let shift: Vec<f64> = other
        .estimate
        .iter()
        .zip(&fit.estimate)
        .map(|(a, b)| a - b)
        .collect();
    if shift.len() != fit.uncertainty.stderr.len() || shift.iter().any(|d| !d.is_finite()) {
        return;
    }
    let mut worst: Option<(usize, f64)> = None;
    for (j, d) in shift.iter().enumerate() {
        let se = fit.uncertainty.stderr[j];
        let z = d.abs() / se;
        if z > 1.0 && worst.is_none_or(|w| z > w.1) {
            worst = Some((j, z));
        }
        fit.uncertainty.stderr[j] = se.hypot(*d);
    }
    if let Some((j, z)) = worst {
        fit.warnings.push(format!(
            "derivative sensitivity: with a differentiator window of {} instead of {} samples \
             the estimates move by up to {z:.1} standard errors ({} by {:+.3e}): the equation \
             error's derivatives are biased here (noise in the differentiated signals, or \
             smoothing); the standard errors include these shifts, and --refine compares \
             with the measurements instead",
            2 * windows.1 + 1,
            2 * windows.0 + 1,
            names[j],
            shift[j]
        ));
    }
    out.derivative_sensitivity = Some(DerivativeSensitivity {
        half_windows: windows,
        shift: names
            .iter()
            .map(|n| n.to_string())
            .zip(shift.iter().copied())
            .collect(),
    });
}

/// [`run_readings`] without the derivative sensitivity.
#[allow(clippy::too_many_arguments)]
fn run_readings_only(
    choice: IntersampleChoice,
    datas: &[(Intersample, EquationData)],
    traces: Traces,
    free: &FreeSet,
    method: &Method,
    stages: Stages,
    mut observe: impl FnMut(&Generation) -> bool,
) -> Result<Outcome, IdentifyError> {
    if let [(reading, data)] = datas {
        let mut out = run_with(data, traces, free, method, stages, *reading, observe)?;
        out.intersample = Some(IntersampleReport {
            choice: choice.name(),
            used: *reading,
            equation_sse: [(reading.name(), out.fit.sse)].into_iter().collect(),
        });
        return Ok(out);
    }
    let mut sse = std::collections::BTreeMap::new();
    let mut best: Option<(Intersample, Fit, usize)> = None;
    for (k, (reading, data)) in datas.iter().enumerate() {
        let fit = identify(data, free, method, &mut observe)?;
        sse.insert(reading.name(), fit.sse);
        if best.as_ref().is_none_or(|b| fit.sse < b.1.sse) {
            best = Some((*reading, fit, k));
        }
    }
    let (used, fit, k) =
        best.ok_or_else(|| IdentifyError::Unsupported("no reading of the current to fit".into()))?;
    let mut out = stages_after(fit, &datas[k].1, traces, free, stages, used)?;
    out.intersample = Some(IntersampleReport {
        choice: choice.name(),
        used,
        equation_sse: sse,
    });
    Ok(out)
}

/// Fit `data` (built from `traces`) with `method`, then run the requested stages (the
/// current held between samples in the output error; every channel of `traces` taken as
/// measured, [`Traces::same`]).
pub fn run(
    data: &EquationData,
    traces: &[&Trace],
    free: &FreeSet,
    method: &Method,
    stages: Stages,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<Outcome, IdentifyError> {
    run_with(
        data,
        Traces::same(traces),
        free,
        method,
        stages,
        Intersample::Zoh,
        observe,
    )
}

/// [`run`] with the current read as `reading` between samples in the output error.
pub fn run_with(
    data: &EquationData,
    traces: Traces,
    free: &FreeSet,
    method: &Method,
    stages: Stages,
    reading: Intersample,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<Outcome, IdentifyError> {
    let fit = identify(data, free, method, observe)?;
    stages_after(fit, data, traces, free, stages, reading)
}

/// The stages after the equation-error fit `fit` of `data`.
fn stages_after(
    mut fit: Fit,
    data: &EquationData,
    traces: Traces,
    free: &FreeSet,
    stages: Stages,
    reading: Intersample,
) -> Result<Outcome, IdentifyError> {
    let mut slider = None;
    let geometry_free = !free.nonlinear().is_empty();
    if stages.slider && geometry_free && has_slider(traces.completed) {
        let (joint, gain) = with_slider(&fit, data, traces.completed, free)?;
        fit = joint;
        slider = Some(gain);
    }
    let mut refined = None;
    if stages.refine {
        for (k, trace) in traces.completed.iter().enumerate() {
            crate::trace::limits::check_simulable(&trace.t, "output-error refinement").map_err(
                |reason| IdentifyError::Option {
                    option: "refine",
                    reason: format!("trace {}: {reason}", k + 1),
                },
            )?;
        }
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
        let r = refine(&fit, data, traces, free, &starts, reading)?;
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
        intersample: None,
        derivative_sensitivity: None,
        replica_check: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps are the jumps of a piecewise-constant current, and none of a sampled smooth one.
    #[test]
    fn current_steps_find_the_jumps_of_a_held_profile() {
        let square: Vec<f64> = (0..100)
            .map(|i| if (i / 25) % 2 == 0 { 0.7 } else { 0.1 })
            .collect();
        assert_eq!(current_steps(&square), vec![25, 50, 75]);
        let chirp: Vec<f64> = (0..1000)
            .map(|i| (0.01 * i as f64 * (1.0 + 0.002 * i as f64)).sin())
            .collect();
        assert!(current_steps(&chirp).is_empty());
        assert!(current_steps(&[0.4; 50]).is_empty());
    }

    /// A reversal of the crank (Coulomb friction switches, the acceleration jumps) is
    /// treated like a step of the current: samples whose window straddles it are left out
    /// of the equation error. The speed differentiated from theta completes the trace but is
    /// not among the measured channels that the output error compares with.
    #[test]
    fn reversals_are_left_out_and_estimated_speed_is_not_measured() {
        let n = 400;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let tr = Trace {
            theta: t.iter().map(|t| (2.0 * t).cos()).collect(),
            iq: vec![0.4; n],
            t,
            ..Trace::default()
        };
        let p = prepare_for_fit(tr).unwrap();
        let [zoh, _] = &p.fitted;
        let m = p
            .trace
            .t
            .first()
            .map(|t0| (t0 / 0.01).round() as usize)
            .unwrap();
        assert!(m > 0 && zoh.len() < p.trace.len());
        // omega = -2 sin(2 t) changes sign at t = pi/2 and pi.
        for rev in [std::f64::consts::FRAC_PI_2, std::f64::consts::PI] {
            assert!(zoh
                .t
                .iter()
                .all(|t| (t - rev).abs() > 0.01 * (m as f64 - 1.0)));
        }
        assert_eq!(
            crank_reversals(&p.trace, m).len(),
            2,
            "{:?}",
            crank_reversals(&p.trace, m)
        );
        assert!(p.trace.omega.is_some() && p.measured.omega.is_none());
        assert!(p.measured.alpha.is_none());
        assert_eq!(p.measured.theta, p.trace.theta);
    }

    /// The held reading's current at a sample is the mean of the values held before and
    /// after it; the linear reading's is the sample; samples straddling a step are dropped
    /// from both, not from the trace.
    #[test]
    fn the_readings_of_a_stepped_current() {
        let n = 200;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let iq: Vec<f64> = (0..n).map(|i| if i < 100 { 0.3 } else { 0.5 }).collect();
        let theta = t.iter().map(|t| 2.0 * t * t).collect();
        let tr = Trace {
            t,
            theta,
            iq,
            ..Trace::default()
        };
        let p = prepare_for_fit(tr).unwrap();
        let [zoh, foh] = &p.fitted;
        assert_eq!(zoh.len(), foh.len());
        assert!(zoh.len() < p.trace.len());
        // Far from the step both readings see the held value.
        assert_eq!((zoh.iq[0], foh.iq[0]), (0.3, 0.3));
        // Nothing left in either straddles the step at t = 1 s.
        let m = (p.trace.len() - zoh.len()) / 2;
        assert!(m > 0);
        assert!(zoh
            .t
            .iter()
            .all(|t| (t - 1.0).abs() > 0.01 * m as f64 - 1e-9));
        // A ramp: the held reading lags the sample by half a step.
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let tr = Trace {
            theta: t.iter().map(|t| 2.0 * t * t).collect(),
            iq: (0..n).map(|i| 0.001 * i as f64).collect(),
            t,
            ..Trace::default()
        };
        let q = prepare_for_fit(tr).unwrap();
        let shift = q.fitted[1].iq[0] - q.fitted[0].iq[0];
        assert!((shift - 0.0005).abs() < 1e-12, "{shift}");
    }
}

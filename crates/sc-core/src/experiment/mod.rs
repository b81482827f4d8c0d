//! Experiment design (`sc design-input`): the input current under which rival explanations of
//! the same data, a confounded group of the diagnosis, would predict measurably different
//! data, within the rig's limits.
//!
//! - The rivals ([`Rival`]): each a catalogue candidate with the model it was fitted to on the
//!   diagnosed data (the extended model with that candidate in the finding's place), or
//!   without one when the user names a rival the diagnosis did not fit.
//! - The criterion ([`criterion`]): for every ordered pair (i simulated, j refitted), the
//!   expected chi-square by which j, its parameters and the free masses refitted, misses
//!   i's data under the input, in the diagnosed data's equation-error noise (T-optimality);
//!   with the effective sample size of the diagnosis, an expected delta BIC. The objective is
//!   the weakest separable pair's evidence, with the D_s-optimality of the group's parameters
//!   as a second term (weight [`DesignOptions::ds_weight`], relative to the best menu
//!   profile's).
//! - The shape ([`profile`]): a piecewise-constant current of `segments` levels within the
//!   current limit, searched by the crate's real-coded genetic algorithm
//!   ([`crate::identify::rga`], seeded, bit-identical for any thread count) on thinned rows,
//!   then polished level by level (a pattern search) on every row. Runs that exceed the
//!   speed limit are infeasible.
//! - The comparison: the fixed menu of profiles the diagnosis used to propose (steps, square,
//!   sine, multisine, chirp, constant), each at the largest of 1, 0.75, 0.5, 0.25 times the
//!   current limit that stays within the speed limit, scored by the same criterion.
//!   An ordered pair (truth, fitted) in which the fitted rival imitates all but 1e-9 of the
//!   truth's own signature under every menu profile is declared inseparable: no input can
//!   tell them apart, and it does not count.

pub mod axis;
pub mod criterion;
pub mod from_report;
pub mod profile;
pub mod search;

use std::time::Instant;

use serde::Serialize;

pub use criterion::{Discrimination, Evaluator, PairScore};
use search::{search, Found, Span};

use crate::diagnose::candidates::Candidate;
use crate::diagnose::report::MeasurementModel;
use crate::params::Params;
use crate::regressor::Column;

/// Errors of a design.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// An option or limit is out of range (the message names it).
    #[error("{0}")]
    Option(String),
    /// The report cannot be used (the message names the field).
    #[error("{0}")]
    Report(String),
    /// No input could be evaluated.
    #[error("{0}")]
    Simulation(String),
}

/// The rig's limits and the experiment's sampling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    /// Largest |iq| the drive may be commanded, A.
    pub max_current_a: f64,
    /// Largest |omega| the crank may reach, rad/s (infinite: none).
    pub max_speed_rad_s: f64,
    /// Duration of the experiment, s.
    pub duration_s: f64,
    /// Sample period, s.
    pub dt_s: f64,
    /// Whether omega will be measured (recorded; the criterion takes the equation-error noise
    /// of the diagnosed data, whose omega was measured or not as the report says).
    pub omega_measured: bool,
}

/// The noise the criterion counts in: the diagnosed data's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Noise {
    /// RMS equation error a right model leaves, N m (the report's `residual.equation_rms`).
    pub equation_rms: f64,
    /// Effective samples per sample (1 over the residual's autocorrelation time), in (0, 1].
    pub effective_fraction: f64,
}

/// One rival explanation.
#[derive(Debug, Clone)]
pub struct Rival {
    /// The catalogue candidate.
    pub candidate: Candidate,
    /// The whole model with this rival in the finding's place, as fitted to the diagnosed
    /// data; None when unknown (the rival is then only ever refitted, never simulated).
    pub params: Option<Params>,
}

impl Rival {
    /// Its label (`torque_ripple (k = 2)`).
    pub fn label(&self) -> String {
        self.candidate.label()
    }
}

/// What to design for.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The rivals (at least two; at least one with a model).
    pub rivals: Vec<Rival>,
    /// The free base columns (the masses), refitted with every rival.
    pub base: Vec<Column>,
    /// The rig's limits.
    pub limits: Limits,
    /// The diagnosed data's noise (the fallback).
    pub noise: Noise,
    /// How the data were measured (the report's `residual.measurement`): with it, every input
    /// is judged in the noise a replica of its own run shows.
    pub measurement: Option<MeasurementModel>,
}

/// How to search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// The genetic algorithm's population (even).
    pub population: usize,
    /// Its generations.
    pub generations: usize,
    /// Seed of every random draw.
    pub seed: u64,
    /// Weight of the D_s term: the objective is ln(1 + evidence) exp(w (D_s - D_s,menu)).
    pub ds_weight: f64,
    /// Rows kept in the search (every n / this-th sample; the final figures use all).
    pub search_rows: usize,
    /// Halvings of the polishing pattern search's step (0: no polish).
    pub polish_halvings: usize,
}

impl Default for DesignOptions {
    fn default() -> Self {
        DesignOptions {
            population: 24,
            generations: 20,
            seed: 0,
            ds_weight: 0.1,
            search_rows: 1000,
            polish_halvings: 3,
        }
    }
}

/// One menu profile and its figures.
#[derive(Debug, Clone, Serialize)]
pub struct MenuEntry {
    /// The `--input` spec (at the level that keeps it within the limits).
    pub input: String,
    /// Its figures; None when it could not be evaluated within the limits.
    pub discrimination: Option<Discrimination>,
    /// Why not, if so.
    pub note: Option<String>,
}

/// The designed experiment.
#[derive(Debug, Clone, Serialize)]
pub struct InputDesign {
    /// The input to run, an `--input` spec of `sc simulate` (`sines:`, or the menu profile's
    /// when that separates better); the drive holds it at each sample ([`Self::t_s`],
    /// [`Self::iq_a`]).
    pub input: String,
    /// `designed` when the designer's profile separates best, `menu` when a menu profile does
    /// (then `input` is that profile), `none` when no pair of rivals can be separated.
    pub chosen: &'static str,
    /// The sample times, s (not in the JSON: the `csv:` table).
    #[serde(skip)]
    pub t_s: Vec<f64>,
    /// The current commanded at each sample and held to the next, A (not in the JSON).
    #[serde(skip)]
    pub iq_a: Vec<f64>,
    /// Each simulated rival's predictions under the proposal (not in the JSON).
    #[serde(skip)]
    pub predictions: Vec<Prediction>,
    /// The designed profile's figures.
    pub designed: Discrimination,
    /// The menu, each profile under the same limits.
    pub menu: Vec<MenuEntry>,
    /// The menu profile with the largest weakest-pair evidence, if any stayed within limits.
    pub best_menu: Option<String>,
    /// Designed minus best menu, of the weakest separable pair's expected delta BIC.
    pub gain_over_menu: Option<f64>,
    /// Ordered pairs (truth, fitted) no profile separates (the fitted rival imitates the truth
    /// under every profile).
    pub inseparable: Vec<(String, String)>,
    /// The limits respected.
    pub limits: Limits,
    /// The noise assumed.
    pub noise: Noise,
    /// Criterion evaluations.
    pub evaluations: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// Remarks.
    pub notes: Vec<String>,
}

/// What `sc design-input` writes as JSON: where the problem came from, and the design.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The report's finding and rivals, and how the limits were set.
    pub origin: from_report::Origin,
    /// The design.
    #[serde(flatten)]
    pub design: InputDesign,
}

/// Design the input that separates a diagnosis report's confounded group (`report`, its JSON)
/// with the overrides `o` ([`from_report::problem`], [`design_input`]).
pub fn design_for_report(
    report: &serde_json::Value,
    o: &from_report::Overrides,
    opts: &DesignOptions,
) -> Result<Summary, ExperimentError> {
    let (problem, origin) = from_report::problem(report, o)?;
    let design = design_input(&problem, opts)?;
    Ok(Summary { origin, design })
}

/// A rival's predicted measured channels under the proposed input, at its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// The rival's label.
    pub rival: String,
    /// Crank angle, rad.
    pub theta: Vec<f64>,
    /// Crank speed, rad/s.
    pub omega: Vec<f64>,
}

/// What `sc design-input` writes as JSON for an axis report.
#[derive(Debug, Clone, Serialize)]
pub struct AxisSummary {
    /// The rivals and how the limits were set.
    pub origin: from_report::Origin,
    /// The design.
    #[serde(flatten)]
    pub design: axis::AxisInputDesign,
}

/// Design the force profile that separates rivals named for an axis diagnosis report
/// ([`from_report::axis_problem`], [`axis::design_axis_input`]).
pub fn design_for_axis_report(
    report: &serde_json::Value,
    o: &from_report::Overrides,
    limits: &from_report::AxisOverrides,
    opts: &DesignOptions,
) -> Result<AxisSummary, ExperimentError> {
    let (problem, origin) = from_report::axis_problem(report, o, limits)?;
    let design = axis::design_axis_input(&problem, opts)?;
    Ok(AxisSummary { origin, design })
}

fn check_options(o: &DesignOptions) -> Result<(), ExperimentError> {
    let bad = |m: String| Err(ExperimentError::Option(m));
    if o.population < 4 || o.population % 2 != 0 {
        return bad(format!(
            "population must be an even number >= 4, got {}",
            o.population
        ));
    }
    if o.generations == 0 {
        return bad("generations must be at least 1".into());
    }
    if !(o.ds_weight >= 0.0 && o.ds_weight.is_finite()) {
        return bad(format!("ds_weight must be >= 0, got {}", o.ds_weight));
    }
    if o.search_rows < 10 {
        return bad(format!(
            "search_rows must be at least 10, got {}",
            o.search_rows
        ));
    }
    Ok(())
}

/// Design the input for `problem` (module doc).
pub fn design_input(
    problem: &Problem,
    opts: &DesignOptions,
) -> Result<InputDesign, ExperimentError> {
    let start = Instant::now();
    check_options(opts)?;
    criterion::check(&problem.limits, &problem.noise).map_err(ExperimentError::Option)?;
    if problem.rivals.len() < 2 {
        return Err(ExperimentError::Option(format!(
            "at least two rivals are needed, got {}",
            problem.rivals.len()
        )));
    }
    if problem.rivals.iter().all(|r| r.params.is_none()) {
        return Err(ExperimentError::Option(
            "no rival has a fitted model to simulate (name at least one of the report's \
             findings or its confounded effects)"
                .into(),
        ));
    }
    let lim = problem.limits;
    let ev = Evaluator::new(problem);
    let span = Span {
        level: lim.max_current_a,
        duration_s: lim.duration_s,
        dt_s: lim.dt_s,
        max_speed: lim.max_speed_rad_s,
        max_travel: f64::INFINITY,
    };
    let Found {
        input,
        chosen,
        t_s: times,
        samples,
        designed,
        menu,
        best_menu,
        gain_over_menu,
        inseparable,
        evaluations,
        mut notes,
    } = search(&ev, &span, opts)?;
    let iq_a: Vec<f64> = times.iter().map(|t| samples.iq(*t)).collect();
    let sim_opts = crate::simulate::SimOptions {
        t_end: lim.duration_s,
        dt: lim.dt_s,
        ..Default::default()
    };
    let predictions: Vec<Prediction> = problem
        .rivals
        .iter()
        .filter_map(|r| {
            let p = r.params.as_ref()?;
            let tr = crate::simulate::simulate(p, &samples, &sim_opts)
                .ok()?
                .trace;
            Some(Prediction {
                rival: r.label(),
                omega: tr.omega.unwrap_or_default(),
                theta: tr.theta,
            })
        })
        .collect();
    if problem.rivals.iter().any(|r| r.params.is_none()) {
        notes.push(format!(
            "no fitted model for {}: those rivals are only refitted to the others' data, \
             never simulated as the truth",
            problem
                .rivals
                .iter()
                .filter(|r| r.params.is_none())
                .map(Rival::label)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(InputDesign {
        input,
        chosen,
        t_s: times,
        iq_a,
        predictions,
        designed,
        menu,
        best_menu,
        gain_over_menu,
        inseparable,
        limits: lim,
        noise: problem.noise,
        evaluations,
        elapsed_s: start.elapsed().as_secs_f64(),
        notes,
    })
}

//! The work budget of an integration: a cap on the number of integrator steps, derived from
//! the record (its samples), so that an input with edges far denser than the samples
//! (`square:period=1e-9`), chattering friction or a tolerance that cannot be met ends in a
//! clear error within seconds instead of running for hours.
//!
//! The cap is [`BASE_STEPS`] plus the steps per sample ([`steps_per_sample`], default
//! [`DEFAULT_STEPS_PER_SAMPLE`]) times the samples, times the RK4 steps per sample where
//! those are set. Every step counts, those cut short at an input discontinuity
//! (breakpoint), an event or a kink included; the derivative evaluations are capped too
//! ([`EVALUATIONS_PER_STEP`] per budgeted step), since locating events costs evaluations. A caller that needs more sets
//! [`set_steps_per_sample`] (the CLI's `--max-steps-per-sample`).

use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::SimError;

use super::Stats;

/// Steps every run may take besides the per-sample budget.
pub const BASE_STEPS: u64 = 100_000;
/// Default budget of steps per output sample (per RK4 substep).
pub const DEFAULT_STEPS_PER_SAMPLE: u64 = 1_000;

static STEPS_PER_SAMPLE: AtomicU64 = AtomicU64::new(DEFAULT_STEPS_PER_SAMPLE);

/// The budget of steps per output sample in force (process-wide).
pub fn steps_per_sample() -> u64 {
    STEPS_PER_SAMPLE.load(Ordering::Relaxed)
}

/// Set the budget of steps per output sample for every later run (at least 1).
pub fn set_steps_per_sample(n: u64) {
    STEPS_PER_SAMPLE.store(n.max(1), Ordering::Relaxed);
}

/// The step cap of a run over `samples` output samples with `substeps` RK4 steps per sample
/// (1 for the adaptive method).
pub fn max_steps(samples: usize, substeps: u32) -> u64 {
    let per = steps_per_sample().saturating_mul(u64::from(substeps.max(1)));
    BASE_STEPS.saturating_add(per.saturating_mul(samples as u64))
}

/// Derivative evaluations allowed per budgeted step: RK4 takes 4 a step and the adaptive
/// method 7, and locating an event or a dead centre costs a few dozen more. A run whose every
/// step needs an event search (a crank so fast that it passes a dead centre in every step)
/// stops on this cap long before its step cap.
pub const EVALUATIONS_PER_STEP: u64 = 64;

/// The cap on derivative evaluations of a run with the step cap `max_steps`.
pub fn max_evaluations(max_steps: u64) -> u64 {
    max_steps.saturating_mul(EVALUATIONS_PER_STEP)
}

/// The error of a run that used up its budget at time `t` (s) of the span `t0..t_end`.
/// Names the likely cause from what the steps stopped at.
pub fn exceeded(stats: &Stats, budget: u64, t: f64, t0: f64, t_end: f64) -> SimError {
    let done = t - t0;
    let cause = if stats.breakpoints * 2 >= stats.steps {
        let every = done / stats.breakpoints.max(1) as f64;
        format!(
            "the input has {} discontinuities (edges) in the first {done:.3e} s, one every \
             {every:.3e} s, and every edge is a step boundary: the profile's edges are far \
             denser than the samples (e.g. a square wave's period far below the sample \
             period, or a `csv:` profile whose times are not in seconds)",
            stats.breakpoints
        )
    } else if stats.kinks * 4 >= stats.steps {
        format!(
            "the crank passed a dead centre {} times in {done:.3e} s, in nearly every step: a \
             speed far beyond any mechanism's (an absurd current or parameter)",
            stats.kinks
        )
    } else if stats.events * 4 >= stats.steps {
        format!(
            "{} friction events in {done:.3e} s: the friction mode chatters",
            stats.events
        )
    } else {
        format!(
            "the steps are too small for the span (smallest {:.3e} s over {:.3e} s): the \
             tolerance cannot be met economically, or the time span is not in seconds",
            stats.h_min,
            t_end - t0
        )
    };
    SimError::Budget {
        budget,
        t,
        t_end,
        cause,
    }
}

//! Diagnosis (`sc diagnose`): fit the baseline (the paper's Eq. 35 with the known motor) on the
//! estimation data, show what it gets wrong on held-out data, name the physical cause from the
//! catalogue of effects, extend the model and measure the gain, and say so plainly when
//! nothing in the catalogue pays or when a structured residual remains unexplained.
//!
//! The steps:
//! 1. **Data** ([`pieces`]): each trace's head for estimation and its tail held out
//!    (`holdout` fraction of its duration), or separate validation traces; derivatives
//!    completed per piece.
//! 2. **Baseline**: the identification of [`crate::identify`] (default RGA, seeded) over the
//!    free parameters (m1, m2, m3, r, l by default).
//! 3. **What it gets wrong** ([`holdout`], [`stats`]): simulated theta and omega on the
//!    held-out data (RMS, NRMSE fit %), the held-out equation error, its whiteness and its
//!    mean against crank angle, speed, the sign of v_B and iq.
//! 4. **The cause** ([`select`]): every catalogue effect is fitted on top of the current model
//!    and scored by a held-out delta BIC on the effective sample size; the best pays if below
//!    the threshold and the simulation improves; effects that explain the residual equally
//!    well and add nothing on top of each other are reported as confounded, with the input
//!    that would separate them ([`separate`]). Forward selection repeats up to
//!    `max_effects` times.
//! 5. **The verdict**: `effects_found`, `no_significant_effect`, or `unexplained_residual`.

pub mod candidates;
pub mod curves;
pub mod design;
pub mod forward;
pub mod holdout;
pub mod pieces;
pub mod refine;
pub mod regroup;
pub mod report;
pub mod run;
pub mod score;
pub mod sections;
pub mod select;
pub mod separate;
pub mod stats;

pub use curves::{CandidateBar, Curves, HoldoutCurves};
pub use report::{Finding, Report, Verdict};

use crate::identify::job::{Intersample, IntersampleChoice};
use crate::identify::{FreeSet, IdentifyError, Method};
use crate::params::Params;
use crate::trace::Trace;

/// Errors of a diagnosis.
#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    /// An option is out of range.
    #[error("{0}")]
    Option(String),
    /// The data cannot be used (names the trace).
    #[error("{0}")]
    Data(String),
    /// The baseline fit failed.
    #[error("baseline fit: {0}")]
    Identify(#[from] IdentifyError),
    /// The parameters are invalid.
    #[error(transparent)]
    Params(#[from] crate::error::ParamError),
}

/// Options of [`diagnose`].
#[derive(Debug, Clone)]
pub struct DiagnoseOptions {
    /// Fraction of each trace's duration held out at its end (ignored with validation traces).
    pub holdout: f64,
    /// Catalogue identifiers to try (None: all).
    pub effects: Option<Vec<String>>,
    /// The baseline's free parameters.
    pub free: FreeSet,
    /// The baseline's identification method.
    pub method: Method,
    /// Most effects forward selection adds.
    pub max_effects: usize,
    /// Refine the baseline and the extended model by output error ([`refine`]).
    pub refine: bool,
    /// How the traces' current behaves between samples, in every simulation of them: held
    /// (the default; a drive that logs its own set-point, and `sc simulate --hold`), linear
    /// (a sampled continuous current, such as `sc simulate`'s trace of a smooth profile
    /// without `--hold`, to within the profile's curvature between samples), or `Auto`: the
    /// diagnosis runs under both and keeps the one whose extended model has the smaller
    /// in-sample BIC on the estimation output error (the same samples and weights), with a
    /// note. (The baselines alone do not tell: a missing effect dominates their misfit.) The
    /// equation error reads the sample's own current under every reading.
    pub intersample: IntersampleChoice,
}

impl DiagnoseOptions {
    /// The defaults: 30 % held out, every effect, the masses m1, m2, m3 free (the geometry r,
    /// l known: it can be measured, and crank data alone trades it against the masses and the
    /// effects, docs/physics.md#identifiability), the default RGA with `seed`, at most 3 effects, refinement
    /// on.
    pub fn new(seed: u64) -> DiagnoseOptions {
        DiagnoseOptions {
            holdout: 0.3,
            effects: None,
            free: FreeSet::from_names(&["m1", "m2", "m3"]).expect("valid names"),
            method: Method::default_rga(seed),
            max_effects: 3,
            refine: true,
            intersample: IntersampleChoice::Zoh,
        }
    }
}

/// Diagnose `estimation` traces (with `validation` traces held out, or each trace's tail when
/// `validation` is empty) against the known parameters `template`.
pub fn diagnose(
    estimation: &[(String, Trace)],
    validation: &[(String, Trace)],
    template: &Params,
    opts: &DiagnoseOptions,
) -> Result<(Report, Curves), DiagnoseError> {
    let reading = match opts.intersample {
        IntersampleChoice::Zoh => Intersample::Zoh,
        IntersampleChoice::Foh => Intersample::Foh,
        IntersampleChoice::Auto => {
            let held = run::run(estimation, validation, template, opts, Intersample::Zoh)?;
            let linear = run::run(estimation, validation, template, opts, Intersample::Foh)?;
            let (zoh, foh) = (held.0.final_bic, linear.0.final_bic);
            let both_s = held.0.elapsed_s + linear.0.elapsed_s;
            // The held reading unless the linear one fits strictly better (ties, as on a
            // constant current, keep the default).
            let (mut kept, name) = if foh < zoh {
                (linear, "foh")
            } else {
                (held, "zoh")
            };
            kept.0.notes.push(format!(
                "intersample auto: {name} kept; the extended model's in-sample BIC on the \
                 estimation output error is {zoh:.1} with the current held (zoh) and {foh:.1} \
                 linear between samples (foh)"
            ));
            kept.0.elapsed_s = both_s;
            return Ok(kept);
        }
    };
    run::run(estimation, validation, template, opts, reading)
}

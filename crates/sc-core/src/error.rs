//! Typed errors of sc-core (thiserror). Each names what the user must fix: the field, the
//! file, the line and column.

use thiserror::Error;

/// Invalid parameters: bad JSON, unknown or missing keys, or values out of range.
#[derive(Debug, Error)]
pub enum ParamError {
    /// The JSON did not parse or did not match the schema (unknown or missing key, wrong type).
    /// serde_json's message carries the line and column.
    #[error("parameters JSON: {0}")]
    Json(#[source] serde_json::Error),
    /// The JSON parsed but does not match the schema at `path` (a wrong type, a missing or
    /// unknown key, a list where an object is needed).
    #[error("parameters JSON: `{path}`: {problem}")]
    Schema {
        /// Dotted JSON path, e.g. `effects.torque_ripple.psi` (`.` for the top level).
        path: String,
        /// What is wrong there.
        problem: String,
    },
    /// A value is out of its physical range.
    #[error("invalid parameter `{field}` = {}: {reason}", number(*.value))]
    Invalid {
        /// Dotted JSON path of the field, e.g. `mechanism.l`.
        field: String,
        /// The offending value.
        value: f64,
        /// What is wrong.
        reason: String,
    },
    /// The parameter file could not be read.
    #[error("cannot read parameter file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The parameters are for another mechanism kind than the one asked for.
    #[error("the parameters are for a `{found}` mechanism, but a `{expected}` is needed here (set \"kind\", or choose the mechanism with --mechanism)")]
    WrongKind {
        /// The kind the parameters declare.
        found: &'static str,
        /// The kind needed.
        expected: &'static str,
    },
    /// `"kind"` is not a known mechanism kind.
    #[error("unknown mechanism kind {0}: expected \"slider_crank\" or \"axis\"")]
    UnknownKind(String),
    /// An error inside a named file.
    #[error("{path}: {source}")]
    InFile {
        /// The file.
        path: String,
        /// The error inside it.
        #[source]
        source: Box<ParamError>,
    },
}

/// A number for a message: plain when moderate, in exponent form when huge or tiny (so 1e300
/// is not printed as 301 digits).
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e9).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

impl ParamError {
    pub(crate) fn invalid(field: &str, value: f64, reason: &str) -> Self {
        ParamError::Invalid {
            field: field.to_string(),
            value,
            reason: reason.to_string(),
        }
    }
}

/// Errors of the simulator.
#[derive(Debug, Error)]
pub enum SimError {
    /// An option is out of range (named).
    #[error("invalid simulation option `{option}` = {}: {reason}", number(*.value))]
    Option {
        /// The option, as the CLI spells it (`t_end`, `dt`, `rtol`, ...).
        option: &'static str,
        /// The offending value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// The state became non-finite (a stiff or exploding configuration).
    #[error("the state became non-finite at t = {t} s")]
    NonFinite {
        /// Time of failure, s.
        t: f64,
    },
    /// Mode switches repeat at one instant (a friction model that cannot decide).
    #[error("friction events chatter at t = {t} s (the mode cannot be decided)")]
    Chattering {
        /// Time of failure, s.
        t: f64,
    },
    /// The parameters are invalid.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The run was interrupted ([`crate::cancel::request`], e.g. Ctrl-C in Python).
    #[error("interrupted at t = {t} s")]
    Interrupted {
        /// Time reached, s.
        t: f64,
    },
    /// A fixed RK4 step moved the state further than the step can resolve
    /// ([`crate::integrate::System::unresolved`]): the run is unstable or far too coarse.
    #[error(
        "fixed-step RK4 cannot resolve the motion at t = {t} s: {cause}. The input drives the \
         mechanism far faster than the step follows: check the input's size and the \
         parameters, or shorten the step (--dt, --steps-per-sample) or use --method adaptive"
    )]
    Unresolved {
        /// Start of the step, s.
        t: f64,
        /// The step, s.
        h: f64,
        /// What moved how far, in words.
        cause: String,
    },
    /// The run used up its step budget ([`crate::integrate::budget`]).
    #[error(
        "the simulation exceeded its budget of {budget} integrator steps at t = {t} s (of \
         {t_end} s): {cause}"
    )]
    Budget {
        /// The step cap.
        budget: u64,
        /// Time reached, s.
        t: f64,
        /// End of the run, s.
        t_end: f64,
        /// The likely cause, in words.
        cause: String,
    },
    /// The adaptive integrator could not meet the tolerance.
    #[error("step size underflow at t = {t} s (h = {h} s): the tolerance cannot be met")]
    StepUnderflow {
        /// Time of failure, s.
        t: f64,
        /// Last step size tried, s.
        h: f64,
    },
}

/// A linear-algebra step could not be done: its input held a non-finite value (an overflow:
/// a value of the record or the parameters too large), or an iterative decomposition did not
/// converge within its iteration cap. nalgebra's SVD and eigen iterations never end on a
/// non-finite input, so every call checks first ([`crate::identify::lsq`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NumericError {
    /// A non-finite entry in the input of `what`.
    #[error(
        "{what}: a non-finite value (nan or inf) in its input; a value of the record or of \
         the parameters is so large that the arithmetic overflows"
    )]
    NonFinite {
        /// The computation, in words (e.g. `the least-squares solve`).
        what: &'static str,
    },
    /// The decomposition did not converge.
    #[error("{what}: the {method} did not converge within {iterations} iterations")]
    NoConvergence {
        /// The computation, in words.
        what: &'static str,
        /// The decomposition (`SVD`, `symmetric eigendecomposition`).
        method: &'static str,
        /// The cap.
        iterations: usize,
    },
}

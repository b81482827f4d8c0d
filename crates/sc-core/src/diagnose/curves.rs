//! The series behind `sc diagnose --plots`: measured versus baseline versus extended theta and
//! omega on the held-out data, the equation-error residual before and after (against time and
//! crank angle), and the held-out gain of every candidate effect. Kept apart from the report
//! JSON (which stays small); the CLI draws them.

/// One held-out piece (a trace's held-out tail, or a validation trace).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HoldoutCurves {
    /// Name of the piece (file name, with "(held out)" for a tail).
    pub name: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Measured crank angle, rad.
    pub theta_measured: Vec<f64>,
    /// Simulated by the baseline from the piece's first measured state, rad.
    pub theta_baseline: Vec<f64>,
    /// Simulated by the extended model, rad.
    pub theta_extended: Vec<f64>,
    /// Measured crank speed (estimated where the trace has none), rad/s.
    pub omega_measured: Vec<f64>,
    /// Simulated by the baseline, rad/s.
    pub omega_baseline: Vec<f64>,
    /// Simulated by the extended model, rad/s.
    pub omega_extended: Vec<f64>,
    /// Times of the equation-error samples (derivative edges trimmed), s.
    pub residual_t: Vec<f64>,
    /// Crank angle of those samples wrapped to [0, 2 pi), rad.
    pub residual_angle: Vec<f64>,
    /// Equation error of the baseline at those samples, N m.
    pub residual_baseline: Vec<f64>,
    /// Equation error of the extended model, N m.
    pub residual_extended: Vec<f64>,
}

/// The held-out score of one candidate effect (first forward-selection step).
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateBar {
    /// Catalogue identifier (with the variant, e.g. `torque_ripple (k = 6)`).
    pub label: String,
    /// Held-out delta BIC against the baseline (negative pays).
    pub delta_bic: f64,
    /// True when the effect was selected.
    pub selected: bool,
}

/// Everything the plots need.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curves {
    /// One entry per held-out piece.
    pub holdout: Vec<HoldoutCurves>,
    /// Every candidate's held-out score against the baseline, in catalogue order.
    pub candidates: Vec<CandidateBar>,
    /// The selection threshold on delta BIC (a candidate pays below it).
    pub threshold: f64,
}

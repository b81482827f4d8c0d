//! The diagnosis report: its JSON (stable field names, docs/formats.md#diagnosis-report-json) and the
//! paragraph for a person.

use std::collections::BTreeMap;

use serde::Serialize;

use super::holdout::Score;
use super::separate::Separation;
use super::stats::{Binned, Whiteness};
use crate::params::Params;

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// At least one catalogue effect pays on held-out data.
    EffectsFound,
    /// The baseline is adequate: nothing pays and no structured residual remains.
    NoSignificantEffect,
    /// Nothing in the catalogue pays, but the residual is structured.
    UnexplainedResidual,
}

impl Verdict {
    /// The JSON string.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::EffectsFound => "effects_found",
            Verdict::NoSignificantEffect => "no_significant_effect",
            Verdict::UnexplainedResidual => "unexplained_residual",
        }
    }
}

/// Tests of a model's held-out equation-error residual.
#[derive(Debug, Clone, Serialize)]
pub struct ResidualTests {
    /// RMS held-out equation error, N m.
    pub equation_rms: f64,
    /// Effective independent samples of the residual (n / autocorrelation time).
    pub effective_samples: f64,
    /// Autocorrelation, its 99 % band and the Ljung-Box test.
    pub whiteness: Whiteness,
    /// Mean residual against crank angle, theta_dot, the sign of v_B and iq, with F tests.
    pub structure: Vec<Binned>,
    /// The same residual's RMS on a replica of the data made by the model itself (its
    /// simulation with the estimated measurement noise, through the same derivative
    /// estimation), N m: what a right model leaves.
    pub replica_equation_rms: f64,
    /// The held-out output error's mean square (weighted theta, and omega where measured, in
    /// windows whose states are fitted with the model fixed) over that of the model's own
    /// replicas: about 1 for a right model, above it when the measurements hold structure
    /// the model cannot follow. None when it cannot be computed.
    pub output_ratio: Option<f64>,
    /// The measurement the replicas imitate (of the first held-out piece): estimated from the
    /// data with this model.
    pub measurement: Option<MeasurementModel>,
}

/// How the data were measured, as estimated from them: what a replica imitates
/// (`sc design-input` measures its rivals' predictions with it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeasurementModel {
    /// Encoder counts per revolution when theta lies on a lattice, else null.
    pub counts_per_rev: Option<u32>,
    /// Noise on theta beyond the lattice, rad.
    pub theta_noise_rad: f64,
    /// Noise on omega, rad/s (0 when not measured).
    pub omega_noise_rad_s: f64,
    /// Whether omega was measured.
    pub omega_measured: bool,
}

impl From<&crate::measure::Measurement> for MeasurementModel {
    fn from(m: &crate::measure::Measurement) -> Self {
        MeasurementModel {
            counts_per_rev: m.counts_per_rev,
            theta_noise_rad: m.theta_noise,
            omega_noise_rad_s: m.omega_noise,
            omega_measured: !m.drop_omega,
        }
    }
}

impl MeasurementModel {
    /// The measurement of a new run like the data (`seed` for the noise).
    pub fn measurement(&self, seed: u64) -> crate::measure::Measurement {
        crate::measure::Measurement {
            counts_per_rev: self.counts_per_rev,
            theta_noise: self.theta_noise_rad,
            omega_noise: self.omega_noise_rad_s,
            drop_omega: !self.omega_measured,
            drop_alpha: true,
            drop_slider: true,
            seed,
        }
    }
}

/// A model and how it predicts the held-out data.
#[derive(Debug, Clone, Serialize)]
pub struct Section {
    /// The full parameter object (`sc simulate --params` accepts it).
    pub parameters: Params,
    /// Simulated against measured on the held-out data.
    pub holdout: Score,
    /// Tests of its held-out residual.
    pub residual_tests: ResidualTests,
}

/// What one selected effect gained on the held-out data.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Gain {
    /// Held-out omega RMS before adding the effect, rad/s.
    pub omega_rms_before: f64,
    /// ... after.
    pub omega_rms_after: f64,
    /// Held-out theta RMS before, rad.
    pub theta_rms_before: f64,
    /// ... after.
    pub theta_rms_after: f64,
    /// Held-out omega fit before, percent.
    pub fit_percent_before: f64,
    /// ... after.
    pub fit_percent_after: f64,
    /// Held-out equation-error delta BIC of adding it (the screen that chose which
    /// candidates to refine; negative pays).
    pub delta_bic: f64,
    /// Effective held-out samples behind it.
    pub effective_samples: f64,
    /// Held-out output-error delta BIC of the refined models, window states estimated (the
    /// criterion: below the threshold pays).
    pub delta_bic_output: f64,
    /// When a structured residual remains (verdict `unexplained_residual`, the finding then
    /// listed under [`Report::partial_findings`]): the same evidence on the effective sample
    /// size of that residual itself, whose structure counts as correlated error
    /// ([`structured_evidence`]); how much of the gain survives that structure. None
    /// otherwise.
    pub delta_bic_output_structured: Option<f64>,
}

/// One selected effect.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// Catalogue identifier.
    pub effect: String,
    /// Its parameters, JSON keys of docs/formats.md#effect-catalogue, in the extended model.
    pub parameters: BTreeMap<String, f64>,
    /// Their standard errors.
    pub stderr: BTreeMap<String, f64>,
    /// The held-out gain of adding it.
    pub gain: Gain,
    /// Effects that explain the residual equally well on this data (and add nothing on top).
    pub confounded_with: Vec<String>,
    /// How the group was ranked: `held-out data` (not confounded), `estimation data
    /// (in-sample BIC)`, or `catalogue order (the data cannot rank them)`.
    pub ranked_by: String,
    /// For a confounded group: the input that would separate them best.
    pub separation: Option<Separation>,
    /// Each confounded effect as fitted in this one's place on the same data (the other
    /// findings and the masses refitted with it): what `sc design-input` simulates when that
    /// rival is the truth.
    pub rivals: Vec<RivalFit>,
}

/// A confounded effect fitted in a finding's place.
#[derive(Debug, Clone, Serialize)]
pub struct RivalFit {
    /// Catalogue identifier.
    pub effect: String,
    /// Its parameters (JSON keys of docs/formats.md#effect-catalogue).
    pub parameters: BTreeMap<String, f64>,
}

/// The score of one candidate at the first selection step (the "ladder").
#[derive(Debug, Clone, Serialize)]
pub struct CandidateScore {
    /// Catalogue identifier.
    pub effect: String,
    /// The variant (`k = 6` for the ripple), if any.
    pub variant: Option<String>,
    /// Held-out equation-error delta BIC against the baseline (the screen); null when the
    /// fit is unphysical.
    pub delta_bic: Option<f64>,
    /// Held-out output-error delta BIC after refinement, window states estimated, for the
    /// shortlisted candidates (the criterion).
    pub delta_bic_output: Option<f64>,
    /// Held-out simulated omega RMS of the baseline plus this effect (shortlisted), rad/s.
    pub omega_rms: Option<f64>,
    /// Why it was not scored (e.g. a negative friction coefficient).
    pub note: Option<String>,
}

/// The selection criterion, stated.
#[derive(Debug, Clone, Serialize)]
pub struct Criterion {
    /// In words.
    pub statement: String,
    /// A candidate pays below this delta BIC.
    pub threshold: f64,
    /// Confounded candidates' delta BICs are within this margin.
    pub confound_margin: f64,
}

/// An input file and its role.
#[derive(Debug, Clone, Serialize)]
pub struct Piece {
    /// Name.
    pub name: String,
    /// `estimation` or `holdout`.
    pub role: &'static str,
    /// Samples used (after derivative edges).
    pub samples: usize,
    /// Time span, s.
    pub span_s: (f64, f64),
    /// Largest |iq| of its samples, A (what the rig delivered: `sc design-input`'s default
    /// current limit).
    pub iq_abs_max: f64,
    /// Largest |omega| of its samples (measured or estimated), rad/s.
    pub omega_abs_max: Option<f64>,
    /// Whether omega was measured (else estimated from theta).
    pub omega_measured: bool,
    /// How its current was read between samples in every simulation: `zoh` (held) or
    /// `foh` (linear).
    pub intersample: &'static str,
    /// What was done to it (derivatives).
    pub notes: Vec<String>,
}

/// The report of `sc diagnose`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Always `slider_crank` (the axis report says `axis`; both share this schema:
    /// docs/formats.md#diagnosis-report-json).
    pub mechanism: &'static str,
    /// The baseline's free parameters (`m1`, `m2`, `m3` by default; `--free`).
    pub free: Vec<String>,
    /// The baseline (Eq. 35 with the known motor), fitted on the estimation data.
    pub baseline: Section,
    /// Effects selected, in order.
    pub findings: Vec<Finding>,
    /// With the verdict `unexplained_residual`: the effects the selection added (then
    /// `findings` is empty). Each improves the fit, but with a structured residual left,
    /// something outside the catalogue is at work, and each may as well be the catalogue's
    /// nearest match to it: none is named as a cause. Their evidence on that residual is
    /// [`Gain::delta_bic_output_structured`]. Empty with any other verdict.
    pub partial_findings: Vec<Finding>,
    /// The extended model.
    pub extended: Section,
    /// The verdict.
    pub verdict: Verdict,
    /// What the extended model leaves: its held-out residual tests (the same object as
    /// `extended.residual_tests`, at the top level as in the axis report).
    pub residual: ResidualTests,
    /// A paragraph in words.
    pub summary: String,
    /// Every candidate's score against the baseline.
    pub candidates: Vec<CandidateScore>,
    /// The criterion.
    pub criterion: Criterion,
    /// The data.
    pub data: Vec<Piece>,
    /// Remarks (e.g. candidates skipped).
    pub notes: Vec<String>,
    /// The crank-angle encoder's zero as the extended model estimates it (a nuisance of
    /// every output-error model; its value is `extended.parameters.theta_offset`). Null
    /// with `--no-refine`.
    pub encoder_zero: Option<EncoderZero>,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// The extended model's in-sample BIC on the estimation output error (what
    /// `intersample: Auto` compares between the readings; not in the JSON).
    #[serde(skip)]
    pub final_bic: f64,
}

/// The encoder's zero ([`crate::params::Params::theta_offset`]) that the output error
/// estimates with every model: what the encoder reads minus the mechanical angle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EncoderZero {
    /// The estimate, rad.
    pub theta_offset_rad: f64,
    /// Its standard error, rad (the larger of the Gauss-Newton and jackknife figures).
    pub stderr_rad: f64,
}

impl EncoderZero {
    /// Whether the estimate lies 2 standard errors from zero.
    pub fn significant(&self) -> bool {
        self.theta_offset_rad.abs() > 2.0 * self.stderr_rad
    }
}

fn pct(before: f64, after: f64) -> String {
    if before > 0.0 && before.is_finite() && after.is_finite() {
        format!("{:.0} %", 100.0 * (1.0 - after / before))
    } else {
        "n/a".into()
    }
}

fn params_text(f: &Finding) -> String {
    f.parameters
        .iter()
        .map(|(k, v)| match f.stderr.get(k) {
            Some(s) if s.is_finite() => format!("{k} = {v:.4e} +- {s:.1e}"),
            _ => format!("{k} = {v}"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The paragraph for a person.
pub fn summary(r: &Report) -> String {
    let b = &r.baseline.holdout;
    let e = &r.extended.holdout;
    let mut s = format!(
        "On the held-out data the baseline (Eq. 35 with the known motor) predicts omega with \
         RMS error {:.3e} rad/s (fit {:.1} %) and theta with {:.3e} rad; its equation error is \
         {:.3e} N m RMS against {:.3e} N m that the model leaves on a replica of its own.",
        b.omega_rms,
        b.fit_percent,
        b.theta_rms,
        r.baseline.residual_tests.equation_rms,
        r.baseline.residual_tests.replica_equation_rms,
    );
    match r.verdict {
        _ if !r.findings.is_empty() => {
            for f in &r.findings {
                s.push_str(&format!(
                    " Cause: {} ({}), held-out output-error delta BIC {:.1}; adding it cuts \
                     the omega error from {:.3e} to {:.3e} rad/s ({}).",
                    f.effect,
                    params_text(f),
                    f.gain.delta_bic_output,
                    f.gain.omega_rms_before,
                    f.gain.omega_rms_after,
                    pct(f.gain.omega_rms_before, f.gain.omega_rms_after),
                ));
                if !f.confounded_with.is_empty() {
                    s.push_str(&format!(
                        " On this data it cannot be told from {} (each explains the residual \
                         about as well, and neither adds anything on top of the other)",
                        f.confounded_with.join(", ")
                    ));
                    match &f.separation {
                        Some(sep) if !sep.separable => s.push_str(&format!(
                            "; no input separates them: each imitates the others' data under \
                             every profile tried (likeness {:.3} here), so they differ only \
                             through known terms or not at all; knowing another parameter \
                             would tell them apart.",
                            sep.likeness_here
                        )),
                        Some(sep) => {
                            let bic = |v: Option<f64>| {
                                v.map_or_else(|| "-".to_string(), |v| format!("{v:.1}"))
                            };
                            if sep.chosen == "menu" {
                                s.push_str(&format!(
                                    "; the input `{}` (the fixed menu's best; the quick search \
                                     of the diagnosis found none better, sc design-input \
                                     searches further) would separate them: expected delta \
                                     BIC of the weakest pair {}; likeness {:.3} here.",
                                    sep.input,
                                    bic(sep.delta_bic),
                                    sep.likeness_here
                                ));
                            } else {
                                s.push_str(&format!(
                                    "; the designed input `{}` would separate them: expected \
                                     delta BIC of the weakest pair {} (the fixed menu's best, \
                                     {}: {}); likeness {:.3} here.",
                                    sep.input,
                                    bic(sep.delta_bic),
                                    sep.menu_input.as_deref().unwrap_or("none"),
                                    bic(sep.menu_delta_bic),
                                    sep.likeness_here
                                ));
                            }
                            if !sep.inseparable.is_empty() {
                                let pairs: Vec<String> = sep
                                    .inseparable
                                    .iter()
                                    .map(|(a, b)| format!("{a} and {b}"))
                                    .collect();
                                s.push_str(&format!(
                                    " No input separates {} (the second imitates the first \
                                     under every profile).",
                                    pairs.join("; ")
                                ));
                            }
                        }
                        None => s.push('.'),
                    }
                }
            }
            s.push_str(&format!(
                " The extended model predicts omega with RMS error {:.3e} rad/s (fit {:.1} %).",
                e.omega_rms, e.fit_percent
            ));
        }
        Verdict::NoSignificantEffect => s.push_str(
            " No catalogue effect pays on the held-out data and the residual is what the model \
             itself leaves: no significant effect.",
        ),
        Verdict::EffectsFound => {}
        Verdict::UnexplainedResidual => s.push_str(
            " No catalogue effect explains it: the residual is structured beyond what the model \
             leaves on its own replica (unexplained residual).",
        ),
    }
    if !r.partial_findings.is_empty() {
        let names: Vec<&str> = r
            .partial_findings
            .iter()
            .map(|f| f.effect.as_str())
            .collect();
        s.push_str(&format!(
            " The selection added {}, which improves the fit; with a structured residual left, \
             something outside the catalogue is at work, and what was added may be the \
             catalogue's nearest match to it: not named as a cause (partial_findings).",
            names.join(", ")
        ));
    }
    if let Some(z) = r.encoder_zero.filter(EncoderZero::significant) {
        s.push_str(&format!(
            " The encoder reads the crank's angle plus {:.2e} +- {:.1e} rad (encoder_zero, \
             estimated with every model; an encoder that rounds down to whole counts reads \
             half a count low, 7.7e-4 rad at 4096 counts).",
            z.theta_offset_rad, z.stderr_rad
        ));
    }
    s
}

/// A finding's held-out output-error evidence `delta_bic` (on `n_eff` effective samples, `dk`
/// more parameters) moved onto `n_structured` effective samples: `n ln(SSE_new / SSE_old)` is
/// rescaled by `n_structured / n_eff` and the penalty taken at `n_structured` (never more
/// samples than `n_eff`). The replica's `n_eff` counts measurement noise only; with structure
/// left in the residual, that structure is correlated error too, and its autocorrelation time
/// is the likelihood's own.
pub fn structured_evidence(delta_bic: f64, dk: f64, n_eff: f64, n_structured: f64) -> f64 {
    let n_s = n_structured.clamp(1.0, n_eff.max(1.0));
    (delta_bic - dk * n_eff.ln()) * n_s / n_eff + dk * n_s.ln()
}

/// Ratio of a residual's RMS to its replica's above which it counts as unexplained.
pub const UNEXPLAINED_RATIO: f64 = 1.5;

/// Ratio of the held-out output error's mean square to its replicas' above which it counts as
/// unexplained ([`ResidualTests::output_ratio`]). On the 156-case sweep (docs/diagnose-accuracy.md,
/// session 14) no null trace came above 1.64 and every disturbance outside the catalogue
/// above 4.1; right models lay between 0.5 and 1.93 but for one at 20 ms (2.54, called
/// unexplained with the hidden effect among the partial findings).
pub const UNEXPLAINED_OUTPUT_RATIO: f64 = 2.0;

/// True when the held-out residual is structured beyond what the model leaves on its replica.
///
/// One criterion, the likelihood of what was measured: where the output-error test exists
/// (models refined by output error), the output error's mean square above
/// [`UNEXPLAINED_OUTPUT_RATIO`] times the replicas' decides alone. The equation error of a
/// model fitted by output error carries the bias of differentiated noise, which is not
/// structure (on the 156-case sweep two right models came out at 1.53 and 1.62 times their
/// replica's equation-error RMS and 1.04 and 1.05 times its output error), and at 20 ms its
/// derivatives hide what the angle shows. Without refinement, the equation error's RMS above
/// [`UNEXPLAINED_RATIO`] times the replica's.
pub fn unexplained(t: &ResidualTests) -> bool {
    match t.output_ratio {
        Some(r) => r > UNEXPLAINED_OUTPUT_RATIO,
        None => t.equation_rms > UNEXPLAINED_RATIO * t.replica_equation_rms,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tests_with(equation_ratio: f64, output_ratio: Option<f64>) -> ResidualTests {
        let noise: Vec<f64> = (0..64)
            .map(|k| ((k * 37 % 11) as f64 - 5.0) * 1e-3)
            .collect();
        ResidualTests {
            equation_rms: equation_ratio * 1e-3,
            effective_samples: 64.0,
            whiteness: super::super::stats::whiteness(&noise, 8),
            structure: Vec::new(),
            replica_equation_rms: 1e-3,
            output_ratio,
            measurement: None,
        }
    }

    #[test]
    fn the_output_error_test_alone_decides_where_it_exists() {
        // A right model refined by output error: its equation error carries the bias of
        // differentiated noise (1.6 x its replica's) but its output error is the replicas'.
        assert!(!unexplained(&tests_with(1.6, Some(1.05))));
        // Structure in the measured channels, whatever the equation error says.
        assert!(unexplained(&tests_with(1.0, Some(2.5))));
        // Without refinement the equation error decides.
        assert!(unexplained(&tests_with(1.6, None)));
        assert!(!unexplained(&tests_with(1.2, None)));
    }

    #[test]
    fn structured_evidence_rescales_the_likelihood_term_and_the_penalty() {
        let (n, dk) = (400.0f64, 2.0);
        // n ln(SSE ratio) = -100, so the evidence is -100 + 2 ln 400.
        let d = -100.0 + dk * n.ln();
        // The same effective size: unchanged.
        assert!((structured_evidence(d, dk, n, n) - d).abs() < 1e-12);
        // A residual correlated over ten samples: a tenth of the likelihood term, the
        // penalty at 40 samples.
        let ten = structured_evidence(d, dk, n, 40.0);
        assert!((ten - (-10.0 + dk * 40.0f64.ln())).abs() < 1e-12);
        assert!(ten > super::super::select::THRESHOLD);
        // Never more samples than the replica's count.
        assert!((structured_evidence(d, dk, n, 4000.0) - d).abs() < 1e-12);
    }
}

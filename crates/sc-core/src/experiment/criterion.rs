//! The discrimination criterion of an input: how well each rival, refitted, can imitate the
//! data another rival would produce under it.
//!
//! For an ordered pair (i true, j fitted), rival i is simulated under the input (RK4, from
//! rest) and its exact trace turned into the rows of the reduced equation of motion, Eq. 35,
//! written as a linear regression in the masses and every catalogue column
//! ([`crate::regressor`], [`crate::diagnose::design`]). Rival j, with the free masses, is
//! fitted to those rows by least squares with i's own columns held at zero. What it cannot
//! fit, `SSE_ij`, over the equation-error noise variance of the diagnosed data, is the
//! expected chi-square `chi2_ij` by which j would lose on data measured under this input
//! (T-optimality, Atkinson and Fedorov 1975, in the likelihood the diagnosis screens with).
//! On the diagnosis's effective sample size `n_eff` (the samples over the residual's
//! autocorrelation time) the evidence is `n_eff ln(1 + chi2 / n)` and the expected delta BIC
//! adds the difference in parameter counts, `(k_j - k_i) ln n_eff`.

use nalgebra::DMatrix;
use serde::Serialize;

use super::{Limits, Noise, Problem, Rival};
use crate::diagnose::design::{Design, Subset};
use crate::diagnose::holdout::equation_residuals;
use crate::diagnose::pieces::Piece;
use crate::diagnose::report::MeasurementModel;
use crate::diagnose::separate::likeness;
use crate::diagnose::stats::effective_samples;
use crate::identify::job::{kept, prepare};
use crate::input::Input;
use crate::params::Params;
use crate::regressor::Column;
use crate::simulate::{simulate, CrankMode, SimOptions};
use crate::trace::Trace;

/// One ordered pair's figures.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PairScore {
    /// The rival simulated (the truth), its label.
    pub truth: String,
    /// The rival refitted to it.
    pub fitted: String,
    /// Expected chi-square of the misfit (SSE over the noise variance).
    pub chi2: f64,
    /// Expected log-likelihood evidence against the fitted rival, `n_eff ln(1 + chi2 / n)`.
    pub evidence: f64,
    /// Expected delta BIC of the fitted rival against the truth (positive: the data reject
    /// it), the evidence plus `(k_fitted - k_truth) ln n_eff`.
    pub delta_bic: f64,
    /// Whether any input can separate the two (false: their columns are the same on every
    /// profile tried, e.g. a k = 1 torque ripple and a crank imbalance); inseparable pairs do
    /// not count in the minima.
    pub separable: bool,
    /// The largest canonical correlation of the two rivals' columns on the truth's simulated
    /// data, the masses projected out (1: the data cannot tell them apart; [`likeness`]).
    /// None when not computed (inside the search).
    pub likeness: Option<f64>,
    /// The share of the truth's own signature (what the base alone leaves of its data) that
    /// the fitted rival cannot imitate: 0 when it imitates all of it (a rival whose columns
    /// span the truth's, as a spring's preload spans an external force), up to 1.
    pub share: f64,
}

/// What an input achieves.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Discrimination {
    /// Every ordered pair with a simulated truth.
    pub pairs: Vec<PairScore>,
    /// The smallest expected delta BIC over the separable pairs (the weakest discrimination);
    /// None without a separable pair.
    pub min_delta_bic: Option<f64>,
    /// The smallest evidence over the separable pairs (the design's objective).
    pub min_evidence: f64,
    /// D_s: the log determinant of the group's information matrix (the rivals' columns
    /// jointly, the masses as nuisance), per parameter, in noise units; None when singular.
    /// Comparable between inputs, not across problems (it carries the parameters' units).
    pub d_s: Option<f64>,
    /// The largest likeness of any pair (1: two rivals indistinguishable). None when not
    /// computed (inside the search).
    pub likeness: Option<f64>,
    /// Largest |input|: the current, A (an axis: the force, N).
    pub peak_input: f64,
    /// Largest speed of any simulated rival: |omega|, rad/s (an axis: |q_d|, m/s).
    pub peak_speed: f64,
    /// An axis: the largest travel (max q - min q) of any simulated rival, m; None for a
    /// crank.
    pub peak_travel: Option<f64>,
    /// Whether the run stays within the speed limit.
    pub within_limits: bool,
    /// The equation-error noise the figures count in: what the first rival's model leaves on
    /// a replica of its own run under this input, measured like the diagnosed data and its
    /// derivatives estimated as the diagnosis does (when the report gives the measurement);
    /// else the diagnosed data's.
    pub noise: Noise,
}

/// Evaluates inputs for one problem.
pub struct Evaluator<'p> {
    problem: &'p Problem,
    /// The design's columns: the base, then every rival's.
    columns: Vec<Column>,
    base_idx: Vec<usize>,
    /// Each rival's column indices.
    cols_of: Vec<Vec<usize>>,
    /// The ordered pairs (truth, fitted), truths with parameters only.
    pairs: Vec<(usize, usize)>,
}

/// Default current-lag time constant for a lag rival without one, s.
const DEFAULT_T_C: f64 = 2e-3;

impl<'p> Evaluator<'p> {
    /// The evaluator of `problem`.
    pub fn new(problem: &'p Problem) -> Evaluator<'p> {
        let mut columns = problem.base.clone();
        for r in &problem.rivals {
            for c in &r.candidate.columns {
                if !columns.contains(c) {
                    columns.push(*c);
                }
            }
        }
        let index = |c: &Column| columns.iter().position(|k| k == c).expect("listed");
        let base_idx = problem.base.iter().map(index).collect();
        let cols_of = problem
            .rivals
            .iter()
            .map(|r| r.candidate.columns.iter().map(index).collect())
            .collect();
        let mut pairs = Vec::new();
        for (i, ri) in problem.rivals.iter().enumerate() {
            if ri.params.is_none() {
                continue;
            }
            for j in 0..problem.rivals.len() {
                if j != i {
                    pairs.push((i, j));
                }
            }
        }
        Evaluator {
            problem,
            columns,
            base_idx,
            cols_of,
            pairs,
        }
    }

    /// The ordered pairs (truth, fitted) as rival indices.
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    fn t_c(r: &Rival) -> f64 {
        r.params
            .as_ref()
            .and_then(|p| p.effects.current_lag.map(|l| l.t_c))
            .unwrap_or(DEFAULT_T_C)
    }

    /// The figures of `input`: the rivals simulated at the problem's sample period, the rows
    /// thinned to every `thin`-th sample (the figures scaled back to all samples), the pairs
    /// marked by `separable` (one flag per pair; all true when empty), and the likeness
    /// computed when `with_likeness`. Err when a rival's simulation fails.
    pub fn evaluate(
        &self,
        input: &Input,
        thin: usize,
        separable: &[bool],
        with_likeness: bool,
    ) -> Result<Discrimination, String> {
        let Problem {
            rivals,
            limits,
            noise,
            ..
        } = self.problem;
        let thin = thin.max(1);
        let opts = SimOptions {
            t_end: limits.duration_s,
            dt: limits.dt_s,
            ..SimOptions::default()
        };
        let mut designs: Vec<Option<Design>> = vec![None; rivals.len()];
        let mut peak_speed = 0.0f64;
        let mut peak_current = 0.0f64;
        let mut n = 0usize;
        let mut first_truth: Option<(&Params, Trace)> = None;
        for (i, r) in rivals.iter().enumerate() {
            let Some(p) = &r.params else { continue };
            let sim = simulate(p, input, &opts).map_err(|e| format!("{}: {e}", r.label()))?;
            let tr = sim.trace.clone();
            if let Some(w) = &tr.omega {
                peak_speed = w.iter().fold(peak_speed, |a, v| a.max(v.abs()));
            }
            peak_current = tr.iq.iter().fold(peak_current, |a, v| a.max(v.abs()));
            n = tr.len();
            // Rows only where the crank moves: held by static friction, the equation of
            // motion does not hold (the friction takes any value up to its capacity).
            let moving: Vec<usize> = (0..tr.len())
                .filter(|k| sim.modes.get(*k) != Some(&CrankMode::Stuck))
                .collect();
            let rows = if moving.len() == tr.len() {
                thinned(&tr, thin)
            } else {
                let mut keep = vec![false; tr.len()];
                moving.iter().for_each(|k| keep[*k] = true);
                thinned(&kept(&tr, &keep), thin)
            };
            let piece = Piece::exact("designed input", rows);
            designs[i] = Some(
                Design::new(p, &[piece], &self.columns)
                    .ok_or_else(|| format!("{}: not a valid model", r.label()))?,
            );
            if first_truth.is_none() {
                first_truth = Some((p, tr));
            }
        }
        if !peak_speed.is_finite() {
            return Err("the simulation diverged".into());
        }
        let noise = match (&self.problem.measurement, first_truth) {
            (Some(m), Some((p, tr))) => replica_noise(p, &tr, m).unwrap_or(*noise),
            _ => *noise,
        };
        let n_f = n as f64;
        let n_eff = (n_f * noise.effective_fraction).max(2.0);
        let var = noise.equation_rms * noise.equation_rms;
        let mut pairs = Vec::with_capacity(self.pairs.len());
        // Per truth: its own signature (what the base alone cannot fit) and the floor its
        // whole structure leaves (round-off, and samples where the sampled equation holds only
        // nearly), on which both figures of each pair stand.
        let own_fits: Vec<Option<(f64, f64)>> = designs
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let d = d.as_ref()?;
                let sse = |s: &Subset| d.fit(s).map(|f| f.sse).unwrap_or(0.0) * thin as f64;
                let mut own_cols = self.base_idx.clone();
                for c in &self.cols_of[i] {
                    if !own_cols.contains(c) {
                        own_cols.push(*c);
                    }
                }
                let alone = Subset {
                    cols: self.base_idx.clone(),
                    t_c: None,
                    zero: self.cols_of[i].clone(),
                };
                let own = Subset {
                    cols: own_cols,
                    t_c: rivals[i].candidate.lag.then(|| Self::t_c(&rivals[i])),
                    zero: Vec::new(),
                };
                Some((sse(&alone), sse(&own)))
            })
            .collect();
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let d = designs[i].as_ref().expect("a truth has a design");
            let mut cols = self.base_idx.clone();
            for c in &self.cols_of[j] {
                if !cols.contains(c) {
                    cols.push(*c);
                }
            }
            let zero: Vec<usize> = self.cols_of[i]
                .iter()
                .filter(|c| !cols.contains(c))
                .copied()
                .collect();
            let subset = Subset {
                cols,
                t_c: rivals[j].candidate.lag.then(|| Self::t_c(&rivals[j])),
                zero,
            };
            let sse = d.fit(&subset).map(|f| f.sse).unwrap_or(0.0) * thin as f64;
            let (signature, floor) = own_fits[i].expect("a truth has a design");
            let chi2 = sse / var;
            let evidence = n_eff * (chi2 / n_f).ln_1p();
            let dk = rivals[j].candidate.dof() as f64 - rivals[i].candidate.dof() as f64;
            pairs.push(PairScore {
                truth: rivals[i].label(),
                fitted: rivals[j].label(),
                chi2,
                evidence,
                delta_bic: evidence + dk * n_eff.ln(),
                separable: separable.get(k).copied().unwrap_or(true),
                likeness: with_likeness.then(|| self.pair_likeness(d, i, j)),
                share: share(
                    sse - floor,
                    signature - floor,
                    d.y.iter().map(|v| v * v).sum::<f64>() * thin as f64,
                ),
            });
        }
        let counted = pairs.iter().filter(|p| p.separable);
        let min_delta_bic = counted.clone().map(|p| p.delta_bic).reduce(f64::min);
        let min_evidence = counted.map(|p| p.evidence).fold(f64::INFINITY, f64::min);
        let first = designs
            .iter()
            .flatten()
            .next()
            .ok_or("no rival has a model to simulate")?;
        let d_s = self.d_s(first, thin as f64 / var);
        let likeness = pairs.iter().filter_map(|p| p.likeness).reduce(f64::max);
        Ok(Discrimination {
            pairs,
            min_delta_bic,
            min_evidence: if min_evidence.is_finite() {
                min_evidence
            } else {
                0.0
            },
            d_s,
            likeness,
            peak_input: peak_current,
            peak_speed,
            peak_travel: None,
            within_limits: peak_speed <= limits.max_speed_rad_s,
            noise,
        })
    }

    /// The canonical correlation of rivals `a` and `b` on `d`.
    fn pair_likeness(&self, d: &Design, a: usize, b: usize) -> f64 {
        let rivals = &self.problem.rivals;
        let t_c = if rivals[a].candidate.lag {
            Self::t_c(&rivals[a])
        } else {
            Self::t_c(&rivals[b])
        };
        likeness(
            d,
            &self.base_idx,
            &rivals[a].candidate,
            &rivals[b].candidate,
            t_c,
        )
    }

    /// ln det of the Schur complement of the base in the information matrix of the base and
    /// the group's columns, scaled by `w` (thinning over the noise variance), per group
    /// column. None when singular or without group columns.
    fn d_s(&self, d: &Design, w: f64) -> Option<f64> {
        let mut group: Vec<usize> = Vec::new();
        for cols in &self.cols_of {
            for c in cols {
                if !group.contains(c) && !self.base_idx.contains(c) {
                    group.push(*c);
                }
            }
        }
        if group.is_empty() {
            return None;
        }
        let nb = self.base_idx.len();
        let mut cols = self.base_idx.clone();
        cols.extend(&group);
        let x = DMatrix::from_fn(d.len(), cols.len(), |i, k| d.x[cols[k]][i]);
        let g = x.transpose() * &x * w;
        let k = group.len();
        let m = if nb == 0 {
            g
        } else {
            let gbb = g.view((0, 0), (nb, nb)).into_owned();
            let gbg = g.view((0, nb), (nb, k)).into_owned();
            let ggg = g.view((nb, nb), (k, k)).into_owned();
            let inv = gbb.cholesky()?.inverse();
            ggg - gbg.transpose() * inv * gbg
        };
        let chol = m.cholesky()?;
        let logdet: f64 = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
        logdet.is_finite().then(|| logdet / k as f64)
    }
}

/// Seed of the replica's measurement noise (the same draw for every input: common random
/// numbers, so that inputs are compared on their merits).
const REPLICA_SEED: u64 = 1;

/// Equation residuals of `params` on `tr` (centred on its counts when quantised) once its
/// derivatives are estimated as the diagnosis estimates its data's.
fn differentiated_residuals(params: &Params, tr: Trace, m: &MeasurementModel) -> Option<Vec<f64>> {
    let mut tr = tr;
    if let Some(n) = m.counts_per_rev {
        let half = std::f64::consts::PI / n as f64;
        tr.theta.iter_mut().for_each(|t| *t += half);
    }
    let (prepared, _) = prepare(tr.clone()).ok()?;
    let piece = Piece {
        name: "replica".into(),
        trace: prepared,
        raw: tr,
        omega_measured: m.omega_measured,
        // A designed experiment's current is held: `sc design-input` writes its profile so.
        reading: crate::identify::job::Intersample::Zoh,
        lead_t: Vec::new(),
        lead_iq: Vec::new(),
        notes: Vec::new(),
    };
    equation_residuals(params, &[piece])
}

/// The equation-error noise of a measured run `tr` of `params`: the residual of its replica
/// (measured by `m`, differentiated as the diagnosis does) less that of the same run
/// unmeasured (differentiated alike), so what the measurement noise becomes through the
/// derivative estimation under this input, without the systematic error that differentiating
/// fast motion at a coarse sample period adds to every rival alike (and that the diagnosis's
/// output-error judgement does not see). None when it cannot be made.
fn replica_noise(params: &Params, tr: &Trace, m: &MeasurementModel) -> Option<Noise> {
    let measured = m.measurement(REPLICA_SEED).apply(tr);
    let exact = crate::measure::Measurement {
        counts_per_rev: None,
        theta_noise: 0.0,
        omega_noise: 0.0,
        ..m.measurement(REPLICA_SEED)
    }
    .apply(tr);
    let with = differentiated_residuals(params, measured, m)?;
    let without = differentiated_residuals(
        params,
        exact,
        &MeasurementModel {
            counts_per_rev: None,
            ..*m
        },
    )?;
    if with.len() != without.len() || with.len() < 10 {
        return None;
    }
    let r: Vec<f64> = with.iter().zip(&without).map(|(a, b)| a - b).collect();
    let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
    let fraction = (effective_samples(&r) / r.len() as f64).clamp(1e-6, 1.0);
    (rms > 0.0 && rms.is_finite()).then_some(Noise {
        equation_rms: rms,
        effective_fraction: fraction,
    })
}

/// What share of the truth's own signature `signature` (an SSE) the fitted rival leaves
/// (`sse`); 0 when the signature is round-off against the data's scale `scale` (sum of squares
/// of the rows' target): a truth whose effect the rest of its own model already spans has no
/// signature any input could show.
pub(super) fn share(sse: f64, signature: f64, scale: f64) -> f64 {
    if signature > 1e-12 * scale && signature > 0.0 {
        (sse / signature).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Every `thin`-th sample of `tr` (all for 1).
fn thinned(tr: &Trace, thin: usize) -> Trace {
    if thin <= 1 {
        return tr.clone();
    }
    let keep: Vec<bool> = (0..tr.len()).map(|k| k % thin == 0).collect();
    kept(tr, &keep)
}

/// Whether `limits` and `noise` can be used (a message naming the field otherwise).
pub(super) fn check(limits: &Limits, noise: &Noise) -> Result<(), String> {
    let pos = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(format!("{name} must be a positive number, got {v}"))
        }
    };
    pos("max_current", limits.max_current_a)?;
    if limits.max_speed_rad_s.is_nan() || limits.max_speed_rad_s <= 0.0 {
        return Err(format!(
            "max_speed must be positive, got {}",
            limits.max_speed_rad_s
        ));
    }
    pos("duration", limits.duration_s)?;
    pos("dt", limits.dt_s)?;
    if limits.duration_s < 10.0 * limits.dt_s {
        return Err(format!(
            "duration ({} s) must span at least 10 sample periods ({} s)",
            limits.duration_s, limits.dt_s
        ));
    }
    if limits.duration_s / limits.dt_s > 2e6 {
        return Err(format!(
            "duration / dt = {:.0} samples is more than 2,000,000",
            limits.duration_s / limits.dt_s
        ));
    }
    pos("noise equation_rms", noise.equation_rms)?;
    if !(noise.effective_fraction > 0.0 && noise.effective_fraction <= 1.0) {
        return Err(format!(
            "noise effective_fraction must be in (0, 1], got {}",
            noise.effective_fraction
        ));
    }
    Ok(())
}

impl super::search::Discriminator for Evaluator<'_> {
    fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    fn label(&self, rival: usize) -> String {
        self.problem.rivals[rival].label()
    }

    fn evaluate(
        &self,
        input: &Input,
        thin: usize,
        separable: &[bool],
        with_likeness: bool,
    ) -> Result<Discrimination, String> {
        Evaluator::evaluate(self, input, thin, separable, with_likeness)
    }
}

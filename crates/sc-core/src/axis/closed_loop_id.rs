//! Closed-loop identification of an axis (issue 17): the two answers of the EMPS benchmark's
//! authors to the bias of least squares on closed-loop data.
//!
//! On a closed loop the force responds to the measured position, noise included, so the
//! regressor `X` (built from the differentiated noisy q) and the force error are correlated, and
//! IDIM-LS is biased in principle. Both methods below take the regressor's noise out by
//! simulating the loop: the axis model of the current estimate, under the record's controller
//! ([`super::controller`]) and reference, gives noise-free `q_s`, preprocessed exactly as the
//! measured q is, so that its rows match the measured rows sample for sample.
//!
//! - **IDIM-IV** (Janot, Vandanjon, Gautier, "A generic instrumental variable approach for
//!   industrial robot identification", 2014): the instruments `Z = X(q_s)`, and
//!   `p = (Z^T X)^-1 Z^T u`, with `X` and `u` the measured ones. Iterated, each simulation
//!   from the previous estimate, until the estimate stops moving.
//! - **DIDIM** (Gautier, Janot, Vandanjon, "A new closed-loop output error method for
//!   parameter identification of robot dynamics", 2013): the closed-loop output error
//!   `u - u_s(p)`, minimised by Gauss-Newton with the inverse model's linearisation
//!   `d u_s / d p ~ X(q_s)`: `p <- p + (X_s^T X_s)^-1 X_s^T (u - u_s(p))`, iterated. (Where
//!   the simulated data satisfy the inverse model exactly, `u_s = X_s p` and the step is the
//!   paper's `p = (X_s^T X_s)^-1 X_s^T u`; after preprocessing they do only nearly.)
//!
//! Both start from the IDIM-LS estimate. Standard errors: the cluster-robust sandwich over 20
//! contiguous blocks of rows, `A^-1 (sum_c g_c g_c^T) A^-T`, `g_c = Z_c^T r_c` (Z the
//! instruments, or X_s for DIDIM; `A = Z^T X` or `X_s^T X_s`), which holds for a residual
//! correlated in time either way; `stderr_white` keeps the white-residual
//! `s^2 (Z^T X)^-1 Z^T Z (X^T Z)^-1` and `s^2 (X_s^T X_s)^-1`. (IDIM-LS's inflation by the
//! residual's autocorrelation time, [`super::fit`], is at least 1: on the closed loop's blue
//! residual it over-covers, 100 % within 2 standard errors with a median |error| of 0.07-0.5
//! standard errors over 20 seeds, which is why these two use the sandwich.)

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::closed_loop::{simulate_closed_loop, ClosedLoopOptions, ClosedLoopRun};
use super::controller::Controller;
use super::diagnose::{prepare, AxisDiagnoseError, AxisDiagnoseOptions, AxisRecord};
use super::fit::Samples;
use super::model::AxisModel;
use super::regressor::{params_from, AxisColumn};
use crate::identify::robust::{blocks, equation_blocks};
use crate::preprocess::Prepared;

/// How an axis is identified.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum AxisMethod {
    /// Least squares on the inverse model (the benchmark's reference).
    #[serde(rename = "idim-ls")]
    IdimLs,
    /// Instrumental variables from the simulated closed loop.
    #[serde(rename = "idim-iv")]
    IdimIv,
    /// Closed-loop output error on the force (Gauss-Newton, inverse-model Jacobian).
    #[serde(rename = "didim")]
    Didim,
}

impl AxisMethod {
    /// The CLI's and the JSON's name.
    pub fn name(self) -> &'static str {
        match self {
            AxisMethod::IdimLs => "idim-ls",
            AxisMethod::IdimIv => "idim-iv",
            AxisMethod::Didim => "didim",
        }
    }

    /// Parse a name (`idim-ls`, `idim-iv`, `didim`).
    pub fn parse(s: &str) -> Option<Self> {
        [AxisMethod::IdimLs, AxisMethod::IdimIv, AxisMethod::Didim]
            .into_iter()
            .find(|m| m.name() == s)
    }
}

/// One record's rows for the fit: the measured regressor's inputs and force at the moving
/// samples, owned.
#[derive(Debug, Clone, Default)]
pub(crate) struct Rows {
    pub(crate) q: Vec<f64>,
    pub(crate) qd: Vec<f64>,
    pub(crate) qdd: Vec<f64>,
    pub(crate) u: Vec<f64>,
}

impl Rows {
    /// The samples `keep` of a prepared record.
    pub(crate) fn of(p: &Prepared, keep: &[usize]) -> Rows {
        let cut = |v: &[f64]| keep.iter().map(|&k| v[k]).collect();
        Rows {
            q: cut(&p.q),
            qd: cut(&p.qd),
            qdd: cut(&p.qdd),
            u: cut(&p.u),
        }
    }

    pub(crate) fn samples(&self) -> Samples<'_> {
        Samples {
            q: &self.q,
            qd: &self.qd,
            qdd: &self.qdd,
            u: &self.u,
        }
    }
}

/// The closed-loop run of `coef` on one record: under the records' controller, following the
/// record's reference from its first position at its first difference's speed, with the
/// added drive (none on a record without that column).
pub(crate) fn run_record(
    rec: &AxisRecord,
    cols: &[AxisColumn],
    coef: &[f64],
    ctrl: &Controller,
    added_drive: Option<&str>,
) -> Result<ClosedLoopRun, AxisDiagnoseError> {
    let q_ref = rec.q_ref.ok_or_else(|| AxisDiagnoseError::Option {
        option: "controller",
        reason: format!(
            "{}: a closed loop needs the reference position (a `q_ref` column)",
            rec.name
        ),
    })?;
    // A record without the column has none added (the callers check that some record has it).
    let added =
        added_drive.and_then(|name| rec.others.iter().find(|(n, _)| *n == name).map(|(_, v)| *v));
    let params = params_from(cols, coef);
    let model = AxisModel::new(&params).map_err(|e| AxisDiagnoseError::Simulation {
        record: rec.name.to_string(),
        reason: format!("the estimate is not a valid axis model: {e}"),
    })?;
    // The record's first state: its first position, moving at its first difference's speed.
    let qd0 = match (rec.q.get(1), rec.t.get(1)) {
        (Some(q1), Some(t1)) if *t1 > rec.t[0] => (q1 - rec.q[0]) / (t1 - rec.t[0]),
        _ => 0.0,
    };
    let opts = ClosedLoopOptions {
        q0: rec.q[0],
        qd0,
        added_drive: added,
        ..ClosedLoopOptions::default()
    };
    simulate_closed_loop(&model, ctrl, rec.t, q_ref, &opts).map_err(|e| {
        AxisDiagnoseError::Simulation {
            record: rec.name.to_string(),
            reason: e.to_string(),
        }
    })
}

/// Check that some record has the added-drive column, and note those that lack it.
pub(crate) fn check_added_drive(
    records: &[&AxisRecord],
    added_drive: Option<&str>,
    notes: &mut Vec<String>,
) -> Result<(), AxisDiagnoseError> {
    let Some(name) = added_drive else {
        return Ok(());
    };
    let has = |r: &&AxisRecord| r.others.iter().any(|(n, _)| *n == name);
    if !records.iter().any(has) {
        return Err(AxisDiagnoseError::Option {
            option: "added_drive",
            reason: format!("no record has a column `{name}`"),
        });
    }
    for r in records.iter().filter(|r| !has(r)) {
        notes.push(format!(
            "{}: no column `{name}`; no drive is added there in closed loop",
            r.name
        ));
    }
    Ok(())
}

/// The simulated record `run`, preprocessed as the measured one, at the measured record's
/// kept samples `keep`.
pub(crate) fn simulated_rows(
    rec: &AxisRecord,
    run: &ClosedLoopRun,
    measured: &Prepared,
    keep: &[usize],
    opts: &AxisDiagnoseOptions,
) -> Result<Rows, AxisDiagnoseError> {
    let sim = AxisRecord {
        name: rec.name,
        t: rec.t,
        q: &run.q,
        u: &run.u,
        q_ref: None,
        others: vec![],
    };
    let plain = AxisDiagnoseOptions {
        known_force: None,
        ..opts.clone()
    };
    let piece = prepare(&sim, &plain, &mut Vec::new())?;
    debug_assert_eq!(piece.prep.index, measured.index);
    Ok(Rows::of(&piece.prep, keep))
}

/// `A^T B` and `A^T u` of the columns over paired rows (A from `a`, B from `b`, u from `b`).
fn cross(a: &[Rows], b: &[Rows], cols: &[AxisColumn], y: &[Rows]) -> (DMatrix<f64>, DVector<f64>) {
    let p = cols.len();
    let mut ab = DMatrix::zeros(p, p);
    let mut ay = DVector::zeros(p);
    let (mut ra, mut rb) = (vec![0.0; p], vec![0.0; p]);
    for ((ra_rows, rb_rows), ry) in a.iter().zip(b).zip(y) {
        for k in 0..ra_rows.u.len() {
            for (j, c) in cols.iter().enumerate() {
                ra[j] = c.value(ra_rows.q[k], ra_rows.qd[k], ra_rows.qdd[k]);
                rb[j] = c.value(rb_rows.q[k], rb_rows.qd[k], rb_rows.qdd[k]);
            }
            for i in 0..p {
                ay[i] += ra[i] * ry.u[k];
                for j in 0..p {
                    ab[(i, j)] += ra[i] * rb[j];
                }
            }
        }
    }
    (ab, ay)
}

/// One step's estimate with its standard errors.
#[derive(Debug, Clone)]
pub(crate) struct Step {
    pub(crate) coef: Vec<f64>,
    pub(crate) stderr: Vec<f64>,
    pub(crate) stderr_white: Vec<f64>,
    /// Residual sum of squares of the method's residual, N^2.
    pub(crate) sse: f64,
    pub(crate) n: usize,
}

/// The method's next estimate from the measured rows and the rows simulated under the
/// current estimate `coef`:
/// - IDIM-IV: `(Z^T X)^-1 Z^T u`, residual `u - X p`;
/// - DIDIM: the Gauss-Newton step `p + (X_s^T X_s)^-1 X_s^T (u - u_s)` on the closed-loop
///   force error `u - u_s`, the simulated force preprocessed as the measured one is. Its fixed
///   point is where the simulated force matches the measured one (in the projection onto the
///   regressor), so what the preprocessing does to both (the filter, the held force's half
///   sample) cancels. The residual is `u - u_s` at `coef`.
pub(crate) fn step(
    method: AxisMethod,
    measured: &[Rows],
    simulated: &[Rows],
    cols: &[AxisColumn],
    coef: &[f64],
) -> Result<Step, AxisDiagnoseError> {
    let p = cols.len();
    let n: usize = measured.iter().map(|r| r.u.len()).sum();
    if n <= p {
        return Err(AxisDiagnoseError::TooFew(format!(
            "fewer samples ({n}) than parameters ({p})"
        )));
    }
    let singular = || AxisDiagnoseError::TooFew("the normal equations are singular".into());
    let (next, resid, inv, zz) = match method {
        AxisMethod::Didim => {
            let error: Vec<Rows> = measured
                .iter()
                .zip(simulated)
                .map(|(m, s)| Rows {
                    u: m.u.iter().zip(&s.u).map(|(a, b)| a - b).collect(),
                    ..s.clone()
                })
                .collect();
            let (xx, xe) = cross(simulated, simulated, cols, &error);
            let inv = xx.try_inverse().ok_or_else(singular)?;
            let delta = &inv * xe;
            let next: Vec<f64> = coef.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
            let resid: Vec<f64> = error.iter().flat_map(|e| e.u.iter().copied()).collect();
            (next, resid, inv, None)
        }
        _ => {
            let (zx, zu) = cross(simulated, measured, cols, measured);
            let inv = zx.try_inverse().ok_or_else(singular)?;
            let next: Vec<f64> = (&inv * zu).iter().copied().collect();
            let mut resid = Vec::with_capacity(n);
            for m in measured {
                resid.extend(m.samples().residual(cols, &next));
            }
            let (zz, _) = cross(simulated, simulated, cols, measured);
            (next, resid, inv, Some(zz))
        }
    };
    let sse: f64 = resid.iter().map(|r| r * r).sum();
    let s2 = sse / (n - p) as f64;
    let cov = match &zz {
        Some(zz) => &inv * zz * inv.transpose() * s2,
        None => &inv * s2,
    };
    let stderr_white: Vec<f64> = (0..p).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    // The instruments (IV) or the simulated regressor (DIDIM), row by row, for the sandwich.
    let scores: Vec<f64> = simulated
        .iter()
        .flat_map(|r| {
            (0..r.u.len())
                .flat_map(move |k| cols.iter().map(move |c| c.value(r.q[k], r.qd[k], r.qdd[k])))
        })
        .collect();
    let stderr = cluster_sandwich(&inv, &scores, &resid, p);
    Ok(Step {
        stderr,
        stderr_white,
        coef: next,
        sse,
        n,
    })
}

/// Cluster-robust standard errors `sqrt(diag(A^-1 (sum_c g_c g_c^T) A^-T G / (G - 1)))`,
/// `g_c = Z_c^T r_c` over [`equation_blocks`] contiguous blocks of rows (White 1980; Liang &
/// Zeger 1986, as [`crate::identify::robust::clustered_stderr`]), with `A^-1` the method's
/// inverse normal matrix (`(Z^T X)^-1` or `(X_s^T X_s)^-1`) and `z` the rows of Z (or X_s),
/// `p` per row. Unlike a scalar autocorrelation time, the sandwich also credits a residual
/// that is anti-correlated in time (the loop's response to sensor noise, which the
/// controller's velocity difference makes blue) with the smaller variance it gives.
fn cluster_sandwich(inv: &DMatrix<f64>, z: &[f64], resid: &[f64], p: usize) -> Vec<f64> {
    let n = resid.len();
    let clusters = blocks(n, equation_blocks(n));
    let g = clusters.len();
    let mut meat = DMatrix::<f64>::zeros(p, p);
    for c in &clusters {
        let mut score = DVector::<f64>::zeros(p);
        for k in c.clone() {
            for j in 0..p {
                score[j] += z[k * p + j] * resid[k];
            }
        }
        meat += &score * score.transpose();
    }
    let cov = inv * meat * inv.transpose() * (g as f64 / (g.max(2) - 1) as f64);
    (0..p).map(|j| cov[(j, j)].max(0.0).sqrt()).collect()
}

/// The position and force errors of a model in closed loop on one record.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopError {
    /// The record.
    pub file: String,
    /// Samples compared.
    pub samples: usize,
    /// RMS of simulated minus measured position, m.
    pub rms_position: f64,
    /// Largest |simulated - measured position|, m.
    pub max_position: f64,
    /// RMS of simulated minus measured force, N.
    pub rms_force: f64,
    /// The measured force's RMS, N (the scale of `rms_force`).
    pub force_rms: f64,
    /// RMS of the loop's own tracking error q_ref - q, m (the scale of `rms_position`).
    pub tracking_rms: f64,
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n.max(1) as f64).sqrt()
}

impl ClosedLoopError {
    /// The errors of `run` against the whole record `rec`.
    pub(crate) fn of(rec: &AxisRecord, run: &ClosedLoopRun) -> Self {
        Self::over(rec, run, 0..rec.t.len())
    }

    /// The errors of `run` against the record `rec` over the samples `range`.
    pub(crate) fn over(
        rec: &AxisRecord,
        run: &ClosedLoopRun,
        range: std::ops::Range<usize>,
    ) -> Self {
        let q_ref = rec.q_ref.unwrap_or(rec.q);
        let r = range.clone();
        let dq = || {
            run.q[r.clone()]
                .iter()
                .zip(&rec.q[r.clone()])
                .map(|(a, b)| a - b)
        };
        ClosedLoopError {
            file: rec.name.to_string(),
            samples: range.len(),
            rms_position: rms(dq()),
            max_position: dq().map(f64::abs).fold(0.0, f64::max),
            rms_force: rms(run.u[r.clone()]
                .iter()
                .zip(&rec.u[r.clone()])
                .map(|(a, b)| a - b)),
            force_rms: rms(rec.u[r.clone()].iter().copied()),
            tracking_rms: rms(q_ref[r.clone()].iter().zip(&rec.q[r]).map(|(a, b)| a - b)),
        }
    }
}

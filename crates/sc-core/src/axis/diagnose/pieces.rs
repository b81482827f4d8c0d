//! The records of an axis diagnosis as preprocessed pieces: IDIM-LS preprocessing (with an
//! optional known force added to the drive), the split into estimation and held-out samples,
//! the samples at rest left out, and the open-loop velocity simulation from the measured force.

use nalgebra::SVector;

use super::super::fit::Samples;
use super::super::model::AxisModel;
use super::super::params::AxisParams;
use super::{AxisDiagnoseError, AxisDiagnoseOptions, AxisRecord};
use crate::input::Input;
use crate::integrate::{integrate, Method};
use crate::preprocess::{idim, Prepared};
use crate::simulate::DriveSystem;

/// A record preprocessed, with what the simulation needs.
pub(crate) struct Piece {
    pub(crate) name: String,
    pub(crate) prep: Prepared,
    /// The samples that move (|q_d| >= the rest velocity): what fits and scores use.
    pub(crate) moving: Prepared,
    /// Raw time and drive (+ known force) over the piece's raw span, for the simulation.
    pub(crate) raw_t: Vec<f64>,
    pub(crate) raw_u: Vec<f64>,
    /// Index into raw_t of each prepared sample.
    pub(crate) at: Vec<usize>,
}

impl Piece {
    pub(crate) fn samples(&self) -> Samples<'_> {
        Samples {
            q: &self.moving.q,
            qd: &self.moving.qd,
            qdd: &self.moving.qdd,
            u: &self.moving.u,
        }
    }

    /// Prepared samples in `range` as a new piece (the held-out tail of a record).
    pub(crate) fn split(&self, range: std::ops::Range<usize>, rest: f64) -> Piece {
        let keep: Vec<usize> = range.clone().collect();
        let prep = select(&self.prep, &keep);
        let (a, b) = (self.at[range.start], self.at[range.end - 1]);
        Piece {
            name: self.name.clone(),
            raw_t: self.raw_t[a..=b].to_vec(),
            raw_u: self.raw_u[a..=b].to_vec(),
            at: self.at[range].iter().map(|k| k - a).collect(),
            moving: moving(&prep, rest),
            prep,
        }
    }
}

/// The samples `keep` of a prepared record.
fn select(p: &Prepared, keep: &[usize]) -> Prepared {
    let cut = |v: &Vec<f64>| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let mut out = p.clone();
    out.t = cut(&p.t);
    out.q = cut(&p.q);
    out.qd = cut(&p.qd);
    out.qdd = cut(&p.qdd);
    out.u = cut(&p.u);
    out.others = p.others.iter().map(|(n, v)| (n.clone(), cut(v))).collect();
    out.index = keep.iter().map(|&k| p.index[k]).collect();
    out
}

/// The samples of `p` that move: |q_d| >= `rest`.
fn moving(p: &Prepared, rest: f64) -> Prepared {
    let keep: Vec<usize> = (0..p.qd.len()).filter(|&k| p.qd[k].abs() >= rest).collect();
    select(p, &keep)
}

pub(crate) fn prepare(
    rec: &AxisRecord,
    opts: &AxisDiagnoseOptions,
    notes: &mut Vec<String>,
) -> Result<Piece, AxisDiagnoseError> {
    let mut u = rec.u.to_vec();
    if let Some(name) = &opts.known_force {
        match rec.others.iter().find(|(n, _)| n == name) {
            Some((_, f)) => {
                for (a, b) in u.iter_mut().zip(f.iter()) {
                    *a += b;
                }
            }
            None => notes.push(format!(
                "{}: no column `{name}`; the known force is taken as 0 there",
                rec.name
            )),
        }
    }
    let prep = idim(rec.t, rec.q, &u, &rec.others, &opts.idim).map_err(|source| {
        AxisDiagnoseError::Preprocess {
            record: rec.name.to_string(),
            source,
        }
    })?;
    Ok(Piece {
        name: rec.name.to_string(),
        at: prep.index.clone(),
        moving: prep.clone(),
        raw_t: rec.t.to_vec(),
        raw_u: u,
        prep,
    })
}

/// The rest velocity, m/s: the option, or 1 % of the largest |q_d| of the prepared records.
pub(crate) fn rest_velocity(
    option: Option<f64>,
    prepared: &[Piece],
) -> Result<f64, AxisDiagnoseError> {
    match option {
        Some(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Some(v) => Err(AxisDiagnoseError::Option {
            option: "rest_velocity",
            reason: format!("{v} must be a finite speed >= 0"),
        }),
        None => {
            let top = prepared
                .iter()
                .flat_map(|p| p.prep.qd.iter())
                .fold(0.0_f64, |a, v| a.max(v.abs()));
            if top > 0.0 {
                Ok(0.01 * top)
            } else {
                Err(AxisDiagnoseError::TooFew(
                    "the axis never moves in the estimation records (q is constant)".into(),
                ))
            }
        }
    }
}

/// Simulate the model open-loop from the measured force (sampled and held at the raw rate)
/// from the piece's first prepared sample, with the preprocessed velocity there; returns
/// the simulated velocity at the prepared samples, or None when the simulation fails.
pub(crate) fn simulate_velocity(
    params: &AxisParams,
    piece_t: &[f64],
    piece_u: &[f64],
    at: &[usize],
    q0: f64,
    qd0: f64,
) -> Option<Vec<f64>> {
    let model = AxisModel::new(params).ok()?;
    let (a, b) = (at[0], *at.last()?);
    let t0 = piece_t[a];
    let times: Vec<f64> = piece_t[a..=b].iter().map(|t| t - t0).collect();
    let force = Input::Csv {
        file: "(measured force)".into(),
        t: times.clone(),
        iq: piece_u[a..=b].to_vec(),
    };
    let sys = DriveSystem::new(&model, &force);
    let sol = integrate(&sys, &times, SVector::from([q0, qd0, 0.0]), Method::RK4).ok()?;
    Some(at.iter().map(|k| sol.states[k - a][1]).collect())
}

//! The derivative sensitivity of IDIM-LS: the same least squares on the same samples,
//! preprocessed with the low-pass cutoff lowered by [`CUTOFF_RATIO`] (same order, decimation,
//! trim and force alignment), and the shift of every estimate folded into its standard error
//! in quadrature.
//!
//! Why: IDIM-LS differentiates the filtered position twice, so noise on q (sensor noise, an
//! encoder's quantisation) reaches the regressor's q_dd column. Noise in a regressor biases
//! least squares (errors in the variables: the mass is pulled towards zero), and the
//! standard errors of one fit do not see it: they come from the force residual alone. White
//! noise on q gives q_dd a variance that grows as the fifth power of the cutoff (the band of
//! (2 pi f)^4 up to it), so at the cutoff / 1.5 it is 1.5^5 = 7.6 times smaller, and the shift
//! between the two fits is about 87 % of the first one's bias. The smoothing of the Coulomb
//! step (the forward-backward filter rounds the force's step while sgn(q_d) stays sharp)
//! changes with the cutoff too. Where the data are clean the two fits agree and the standard
//! errors do not change. The slider-crank's identification does the same with its
//! differentiator's window ([`crate::identify::job`], "derivative sensitivity").

use std::collections::BTreeMap;

use serde::Serialize;

use super::closed_loop_id::Rows;
use super::diagnose::{prepare, AxisDiagnoseOptions, AxisRecord};
use super::fit::{coefficients, Samples};
use super::regressor::AxisColumn;
use crate::preprocess::{IdimOptions, IdimReport, Prepared};

/// The alternate preprocessing's cutoff is the used one divided by this.
pub const CUTOFF_RATIO: f64 = 1.5;

/// What the alternate fit moved (serialised in reports as `derivative_sensitivity`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisSensitivity {
    /// The preprocessing's cutoff, Hz.
    pub cutoff_hz: f64,
    /// The alternate fit's cutoff, Hz.
    pub alternate_cutoff_hz: f64,
    /// Alternate estimate minus estimate, by column name, in the columns' units. Each
    /// reported standard error is sqrt(stderr^2 + shift^2).
    pub shift: BTreeMap<&'static str, f64>,
}

/// The preprocessing of the alternate fit: `used` (the resolved choices of `opts`) with the
/// cutoff divided by [`CUTOFF_RATIO`], the decimation and trim kept, so that the kept samples
/// are the same instants.
pub fn alternate_idim(opts: &IdimOptions, used: &IdimReport) -> IdimOptions {
    IdimOptions {
        order: used.order,
        cutoff_hz: Some(used.cutoff_hz / CUTOFF_RATIO),
        decimate: Some(used.decimate),
        trim_s: Some(used.trim_s),
        held_force: opts.held_force,
    }
}

/// The alternate record's rows at the raw-sample indices of `like` (the samples a fit used),
/// skipping any the alternate did not keep.
pub(crate) fn at_samples(alt: &Prepared, like: &Prepared) -> Rows {
    let keep: Vec<usize> = like
        .index
        .iter()
        .filter_map(|k| alt.index.binary_search(k).ok())
        .collect();
    Rows::of(alt, &keep)
}

/// Fit `cols` on the alternate samples and return the shift from `coef`; None where the
/// alternate fit fails or gives a non-finite shift.
pub(crate) fn shift(alt: &[Rows], cols: &[AxisColumn], coef: &[f64]) -> Option<Vec<f64>> {
    let samples: Vec<Samples> = alt.iter().map(Rows::samples).collect();
    let (other, _) = coefficients(&samples, cols)?;
    let d: Vec<f64> = other.iter().zip(coef).map(|(a, b)| a - b).collect();
    d.iter().all(|v| v.is_finite()).then_some(d)
}

/// The records preprocessed at the lower cutoff, at the samples a fit used.
pub(crate) struct Alternate {
    rows: Vec<Rows>,
    cutoff_hz: f64,
    alternate_cutoff_hz: f64,
}

/// The records preprocessed as `opts` with the cutoff lowered ([`alternate_idim`] of each
/// record's own resolved choices, `used`), at the samples of `like` (one per record, in
/// order); the cutoffs are the first record's. None where a record cannot be preprocessed so.
pub(crate) fn alternate(
    records: &[AxisRecord],
    used: &[&IdimReport],
    like: &[&Prepared],
    opts: &AxisDiagnoseOptions,
) -> Option<Alternate> {
    let mut out = Vec::with_capacity(records.len());
    for ((rec, used), like) in records.iter().zip(used).zip(like) {
        let alt = AxisDiagnoseOptions {
            idim: alternate_idim(&opts.idim, used),
            ..opts.clone()
        };
        let piece = prepare(rec, &alt, &mut Vec::new()).ok()?;
        out.push(at_samples(&piece.prep, like));
    }
    let cutoff_hz = used.first()?.cutoff_hz;
    Some(Alternate {
        rows: out,
        cutoff_hz,
        alternate_cutoff_hz: cutoff_hz / CUTOFF_RATIO,
    })
}

/// The derivative sensitivity of the fit `coef` of `cols`: the alternate fit on `alt`
/// ([`alternate`]), its shift folded into `stderr`, and a note where a shift exceeds the
/// standard error.
pub(crate) fn apply(
    alt: &Alternate,
    cols: &[AxisColumn],
    coef: &[f64],
    stderr: &mut [f64],
) -> Option<(AxisSensitivity, Option<String>)> {
    let d = shift(&alt.rows, cols, coef)?;
    let worst = widen(stderr, &d);
    let sens = AxisSensitivity {
        cutoff_hz: alt.cutoff_hz,
        alternate_cutoff_hz: alt.alternate_cutoff_hz,
        shift: cols
            .iter()
            .map(AxisColumn::name)
            .zip(d.iter().copied())
            .collect(),
    };
    let note = worst.map(|(j, z)| note(&sens, cols[j].name(), z, d[j]));
    Some((sens, note))
}

/// Fold `shift` into `stderr` in quadrature; the column whose shift is the most standard
/// errors (the ones before widening), with that number, where it is more than one.
pub(crate) fn widen(stderr: &mut [f64], shift: &[f64]) -> Option<(usize, f64)> {
    let mut worst: Option<(usize, f64)> = None;
    for (j, (s, d)) in stderr.iter_mut().zip(shift).enumerate() {
        let z = d.abs() / *s;
        if z > 1.0 && worst.is_none_or(|w| z > w.1) {
            worst = Some((j, z));
        }
        *s = s.hypot(*d);
    }
    worst
}

/// The note for a shift of `z` standard errors of column `name` by `shift`.
pub(crate) fn note(sens: &AxisSensitivity, name: &str, z: f64, shift: f64) -> String {
    format!(
        "derivative sensitivity: with the low-pass cutoff at {:.4} Hz instead of {:.4} Hz the \
         IDIM-LS estimates move by up to {z:.1} standard errors ({name} by {shift:+.3e}): noise \
         on the position, differentiated twice, biases least squares (errors in the variables), \
         and the filter's smoothing of the friction step moves with the cutoff; the standard \
         errors include these shifts",
        sens.alternate_cutoff_hz, sens.cutoff_hz
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shift is folded in quadrature, and the worst column is the one whose shift is the
    /// most of its own (unwidened) standard errors.
    #[test]
    fn widen_folds_in_quadrature_and_names_the_worst() {
        let mut se = vec![3.0, 1.0, 2.0];
        let worst = widen(&mut se, &[4.0, -2.0, 1.0]);
        assert_eq!(se, vec![5.0, 5f64.sqrt(), 5f64.sqrt()]);
        assert_eq!(worst, Some((1, 2.0)));
        let mut se = vec![1.0, 1.0];
        assert_eq!(widen(&mut se, &[0.5, -0.9]), None);
    }
}

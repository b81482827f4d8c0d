//! The zero-phase Butterworth low-pass: the design of [`butter`](super::butter) applied
//! forward and backward as `scipy.signal.sosfiltfilt` applies it (scipy 1.17): the record
//! padded at each end by odd extension, each pass started at the steady state of a step.
//!
//! The pieces are scipy's: [`sosfilt`] (the cascade in direct form II transposed),
//! [`lfilter_zi`] and [`sosfilt_zi`] (the initial states), [`padlen`], [`odd_extension`] and
//! [`sosfiltfilt`]. They round as scipy's do, so that the output matches scipy's to
//! round-off even at low cutoffs, where the cascade's steady state is ill-conditioned.

use super::butter::{lowpass_sections, Section};
use super::{check_finite, PreprocessError, MAX_ORDER};

/// The smallest cutoff, as a fraction of the Nyquist frequency, that the design accepts.
pub(crate) const MIN_CUTOFF_RATIO: f64 = 1e-6;

/// A designed digital Butterworth low-pass in second-order sections.
#[derive(Debug, Clone)]
pub(crate) struct LowPass {
    order: usize,
    sos: Vec<Section>,
    /// The sections' states at rest under a unit step ([`sosfilt_zi`]).
    zi: Vec<[f64; 2]>,
    /// Samples of odd extension added at each end, as scipy's default `padlen`: 3 times the
    /// number of taps, `3 (2 n_sections + 1 - #(sections with b2 = a2 = 0))`. The input must
    /// be longer than this.
    pad: usize,
}

impl LowPass {
    /// Designs the filter; checks the order (1 to [`MAX_ORDER`]), the sample rate and the
    /// cutoff (0 < cutoff < fs / 2), all in Hz, so that the design is defined.
    pub(crate) fn new(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<Self, PreprocessError> {
        if order == 0 || order > MAX_ORDER {
            return Err(PreprocessError::Order(order));
        }
        if !(fs_hz.is_finite() && fs_hz > 0.0) {
            return Err(PreprocessError::SampleRate(fs_hz));
        }
        let nyquist_hz = 0.5 * fs_hz;
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < nyquist_hz) {
            return Err(PreprocessError::Cutoff {
                cutoff_hz,
                nyquist_hz,
                sample_rate_hz: fs_hz,
            });
        }
        // A cutoff at a tiny fraction of the Nyquist frequency puts the poles at z = 1 in
        // floating point (at 1e-6 the DC gain is already off by up to 1e-5): a wrong time unit.
        if cutoff_hz < MIN_CUTOFF_RATIO * nyquist_hz {
            return Err(PreprocessError::CutoffRatio {
                cutoff_hz,
                nyquist_hz,
            });
        }
        // scipy's normalisation: Wn = cutoff / (fs / 2).
        let sos = lowpass_sections(order, cutoff_hz / nyquist_hz);
        let zi = sosfilt_zi(&sos);
        let all_finite = sos
            .iter()
            .flat_map(|s| s.b.iter().chain(s.a.iter()))
            .chain(zi.iter().flatten())
            .all(|c| c.is_finite());
        if sos.is_empty() || !all_finite {
            return Err(PreprocessError::Design(format!(
                "order {order}, cutoff {cutoff_hz} Hz at {fs_hz} Hz gave unusable sections"
            )));
        }
        Ok(Self {
            order,
            pad: padlen(&sos),
            sos,
            zi,
        })
    }

    /// Forward-backward filtering of `x` (column `field`, for the errors), scipy's
    /// `sosfiltfilt` with its default padding.
    pub(crate) fn apply(&self, field: &str, x: &[f64]) -> Result<Vec<f64>, PreprocessError> {
        let too_short = || PreprocessError::TooShort {
            field: field.to_string(),
            len: x.len(),
            min: self.pad + 1,
            reason: format!(
                "the order-{} forward-backward filter pads {} samples at each end",
                self.order, self.pad
            ),
        };
        if x.len() <= self.pad {
            return Err(too_short());
        }
        check_finite(field, x)?;
        sosfiltfilt(&self.sos, &self.zi, self.pad, x).ok_or_else(too_short)
    }
}

/// Zero-phase low-pass filtering: a digital Butterworth filter of `order` (1 to 10) with its
/// -3 dB frequency at `cutoff_hz`, for samples at `fs_hz`, run forward then backward
/// (`scipy.signal.sosfiltfilt(scipy.signal.butter(order, cutoff_hz, fs=fs_hz, output='sos'), x)`).
///
/// The overall response is |H(f)|^2 with no phase shift: 1/2 (-6 dB) at the cutoff. As in
/// scipy, the ends are padded by odd extension (`2 x[0] - x[k]`) of 3 (2 ceil(order / 2) + 1)
/// samples, less 3 for an odd order, and the filter states start at the step-response steady
/// state; `x` must be longer than that padding (at least 16 samples for order 4).
///
/// Errors: the order, a cutoff not in (0, fs / 2), a bad sample rate, a too short or
/// non-finite `x`.
pub fn filtfilt_lowpass(
    x: &[f64],
    order: usize,
    cutoff_hz: f64,
    fs_hz: f64,
) -> Result<Vec<f64>, PreprocessError> {
    LowPass::new(order, cutoff_hz, fs_hz)?.apply("x", x)
}

/// Runs `x` through the cascade `sos` in place, scipy's `sosfilt`: per sample and section,
/// direct form II transposed,
///
/// ```text
/// y     = b0 x + z[0]
/// z[0]' = b1 x - a1 y + z[1]
/// z[1]' = b2 x - a2 y
/// ```
///
/// and the section's y is the next one's x. `zi` holds one state per section: the initial
/// states on entry, the final ones on return (a section without a state is not run).
pub(crate) fn sosfilt(sos: &[Section], zi: &mut [[f64; 2]], x: &mut [f64]) {
    for v in x.iter_mut() {
        let mut cur = *v;
        for (s, z) in sos.iter().zip(zi.iter_mut()) {
            let y = s.b[0] * cur + z[0];
            z[0] = s.b[1] * cur - s.a[1] * y + z[1];
            z[1] = s.b[2] * cur - s.a[2] * y;
            cur = y;
        }
        *v = cur;
    }
}

/// The state of one section at rest under a unit step, scipy's `lfilter_zi`: the fixed point
/// zi = A zi + B of the direct form II transposed, i.e. (I - A) zi = B with
/// I - A = [[1 + a1, -1], [a2, 1]] and B = [b1 - a1 b0, b2 - a2 b0]. In exact arithmetic
/// zi[0] = (B0 + B1) / (1 + a1 + a2) and zi[1] = B1 - a2 zi[0]; the output is then b0 + zi[0]
/// = H(1) at every step.
///
/// The 2 x 2 system is solved as scipy's LAPACK (OpenBLAS `dgesv` on x86-64) does: partial
/// pivoting, the multiplier as a product with the pivot's reciprocal, and one fused
/// multiply-add in the forward substitution. For a pole pair near z = 1 the system is
/// ill-conditioned (1 + a1 + a2 = |1 - p|^2, about 1e-5 at 1e-3 of the Nyquist frequency), so
/// the order of the rounding shows in the filtered output (up to 3e-11 of the signal there);
/// this order reproduces scipy's states to the bit. A singular system (a pole at z = 1) gives
/// non-finite values.
pub(crate) fn lfilter_zi(s: &Section) -> [f64; 2] {
    let [b0, b1, b2] = s.b;
    let [_, a1, a2] = s.a;
    let rhs0 = b1 - a1 * b0;
    let rhs1 = b2 - a2 * b0;
    let m00 = 1.0 + a1;
    if m00.abs() >= a2.abs() {
        // pivot 1 + a1: L = [[1, 0], [l, 1]], U = [[1 + a1, -1], [0, 1 + l]]
        let l = a2 * (1.0 / m00);
        let y1 = (-rhs0).mul_add(l, rhs1);
        let x1 = y1 / (1.0 + l);
        let x0 = (rhs0 + x1) / m00;
        [x0, x1]
    } else {
        // rows swapped, pivot a2: L = [[1, 0], [l, 1]], U = [[a2, 1], [0, -1 - l]]
        let l = m00 * (1.0 / a2);
        let y1 = (-rhs1).mul_add(l, rhs0);
        let x1 = y1 / (-1.0 - l);
        let x0 = (rhs1 - x1) / a2;
        [x0, x1]
    }
}

/// The states of the cascade at rest under a unit step, scipy's `sosfilt_zi`: each section's
/// [`lfilter_zi`] scaled by the DC gain of the sections before it (the section sees the
/// step times that gain), sum(b) / sum(a) per section.
pub(crate) fn sosfilt_zi(sos: &[Section]) -> Vec<[f64; 2]> {
    let mut scale = 1.0;
    sos.iter()
        .map(|s| {
            let [z0, z1] = lfilter_zi(s);
            let zi = [scale * z0, scale * z1];
            scale *= (s.b[0] + s.b[1] + s.b[2]) / (s.a[0] + s.a[1] + s.a[2]);
            zi
        })
        .collect()
}

/// scipy's default `padlen` of `sosfiltfilt`, in samples: 3 times the number of taps,
/// 2 n_sections + 1, less the smaller of the counts of sections with b2 = 0 and with a2 = 0
/// (one tap fewer for an odd order).
pub(crate) fn padlen(sos: &[Section]) -> usize {
    let bzeros = sos.iter().filter(|s| s.b[2] == 0.0).count();
    let azeros = sos.iter().filter(|s| s.a[2] == 0.0).count();
    3 * (2 * sos.len() + 1 - bzeros.min(azeros))
}

/// `x` with `pad` samples of odd extension at each end (scipy's `odd_ext`): before x[0] come
/// 2 x[0] - x[pad], ..., 2 x[0] - x[1], after x[n-1] come 2 x[n-1] - x[n-2], ...,
/// 2 x[n-1] - x[n-1-pad]. The extension continues a straight line through each end
/// unchanged. `None` unless `x` is longer than `pad`.
pub(crate) fn odd_extension(x: &[f64], pad: usize) -> Option<Vec<f64>> {
    let n = x.len();
    if n <= pad {
        return None;
    }
    let (first, last) = (x[0], x[n - 1]);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend(x[1..=pad].iter().rev().map(|&v| 2.0 * first - v));
    ext.extend_from_slice(x);
    ext.extend(x[n - 1 - pad..n - 1].iter().rev().map(|&v| 2.0 * last - v));
    Some(ext)
}

/// Forward-backward filtering, scipy's `sosfiltfilt` with `padtype='odd'`: `x` extended by
/// [`odd_extension`] of `pad` samples, filtered by [`sosfilt`] from the states `zi` (those of
/// [`sosfilt_zi`] for `sos`) times the first extended sample, reversed, filtered again from
/// `zi` times the first reversed sample, reversed back, and the padding dropped. `None` unless
/// `x` is longer than `pad`.
pub(crate) fn sosfiltfilt(
    sos: &[Section],
    zi: &[[f64; 2]],
    pad: usize,
    x: &[f64],
) -> Option<Vec<f64>> {
    let mut y = odd_extension(x, pad)?;
    for _pass in 0..2 {
        let start = y[0];
        let mut z: Vec<[f64; 2]> = zi.iter().map(|z| [z[0] * start, z[1] * start]).collect();
        sosfilt(sos, &mut z, &mut y);
        y.reverse();
    }
    Some(y[pad..pad + x.len()].to_vec())
}

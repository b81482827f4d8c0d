//! The zero-phase Butterworth low-pass, designed and applied by `sci-rs` (a port of
//! `scipy.signal.butter(..., output='sos')` and `scipy.signal.sosfiltfilt`).

use sci_rs::signal::filter::design::{
    butter_dyn, DigitalFilter, FilterBandType, FilterOutputType, Sos,
};
use sci_rs::signal::filter::sosfiltfilt_dyn;

use super::{check_finite, PreprocessError, MAX_ORDER};

/// The smallest cutoff, as a fraction of the Nyquist frequency, that the design accepts.
pub(crate) const MIN_CUTOFF_RATIO: f64 = 1e-6;

/// A designed digital Butterworth low-pass in second-order sections.
#[derive(Debug, Clone)]
pub(crate) struct LowPass {
    order: usize,
    sos: Vec<Sos<f64>>,
    /// Samples of odd extension added at each end, as scipy's default `padlen`: 3 times the
    /// number of taps, `3 (2 n_sections + 1 - #(sections with b2 = a2 = 0))`. The input must
    /// be longer than this.
    pad: usize,
}

impl LowPass {
    /// Designs the filter; checks the order (1 to [`MAX_ORDER`]), the sample rate and the
    /// cutoff (0 < cutoff < fs / 2), all in Hz, so that `sci-rs` cannot panic.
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
        // A cutoff at a tiny fraction of the Nyquist frequency puts every pole at z = 1 in
        // floating point (sci-rs's zpk2sos then fails an assertion): a wrong time unit.
        if cutoff_hz < MIN_CUTOFF_RATIO * nyquist_hz {
            return Err(PreprocessError::CutoffRatio {
                cutoff_hz,
                nyquist_hz,
            });
        }
        let design = butter_dyn(
            order,
            vec![cutoff_hz],
            Some(FilterBandType::Lowpass),
            Some(false),
            Some(FilterOutputType::Sos),
            Some(fs_hz),
        );
        let sos = match design {
            DigitalFilter::Sos(s) => s.sos,
            _ => return Err(PreprocessError::Design("no second-order sections".into())),
        };
        let all_finite = sos
            .iter()
            .all(|s| s.b.iter().chain(s.a.iter()).all(|c| c.is_finite()));
        if sos.is_empty() || !all_finite {
            return Err(PreprocessError::Design(format!(
                "order {order}, cutoff {cutoff_hz} Hz at {fs_hz} Hz gave unusable sections"
            )));
        }
        // The same count as sci-rs's sosfiltfilt_dyn (and scipy's): a first-order section
        // (b2 = a2 = 0) has one tap fewer.
        let bzeros = sos.iter().filter(|s| s.b[2] == 0.0).count();
        let azeros = sos.iter().filter(|s| s.a[2] == 0.0).count();
        let ntaps = 2 * sos.len() + 1 - bzeros.min(azeros);
        Ok(Self {
            order,
            sos,
            pad: 3 * ntaps,
        })
    }

    /// Forward-backward filtering of `x` (column `field`, for the errors), scipy's
    /// `sosfiltfilt` with its default padding.
    pub(crate) fn apply(&self, field: &str, x: &[f64]) -> Result<Vec<f64>, PreprocessError> {
        if x.len() <= self.pad {
            return Err(PreprocessError::TooShort {
                field: field.to_string(),
                len: x.len(),
                min: self.pad + 1,
                reason: format!(
                    "the order-{} forward-backward filter pads {} samples at each end",
                    self.order, self.pad
                ),
            });
        }
        check_finite(field, x)?;
        Ok(sosfiltfilt_dyn(x.iter(), &self.sos))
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

//! The errors of the preprocessing; each names the option or column and its value.

use thiserror::Error;

/// Why [`idim`](super::idim) or [`filtfilt_lowpass`](super::filtfilt_lowpass) refused its input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PreprocessError {
    /// The Butterworth order is 0 or above [`MAX_ORDER`](super::MAX_ORDER).
    #[error("option `order` = {0}: the Butterworth order must be 1 to 10")]
    Order(usize),
    /// The cutoff is not in (0, Nyquist).
    #[error(
        "option `cutoff_hz` = {cutoff_hz} Hz: must be positive and below the Nyquist frequency \
         {nyquist_hz} Hz (sample rate {sample_rate_hz} Hz)"
    )]
    Cutoff {
        /// The requested cutoff, Hz.
        cutoff_hz: f64,
        /// Half the sample rate, Hz.
        nyquist_hz: f64,
        /// The sample rate, Hz.
        sample_rate_hz: f64,
    },
    /// The cutoff is below `MIN_CUTOFF_RATIO` (1e-6) of the
    /// Nyquist frequency: no usable digital filter exists (typically a wrong time unit).
    #[error(
        "option `cutoff_hz` = {cutoff_hz} Hz is below 1e-6 of the Nyquist frequency \
         {nyquist_hz:e} Hz: no usable filter can be designed; check the sample period (is t \
         in seconds?) or raise the cutoff"
    )]
    CutoffRatio {
        /// The requested cutoff, Hz.
        cutoff_hz: f64,
        /// Half the sample rate, Hz.
        nyquist_hz: f64,
    },
    /// The sample rate given to [`filtfilt_lowpass`](super::filtfilt_lowpass) is not finite and positive.
    #[error("`fs_hz` = {0} Hz: the sample rate must be finite and positive")]
    SampleRate(f64),
    /// The decimation factor is 0.
    #[error("option `decimate` = 0: the decimation factor must be at least 1")]
    Decimate,
    /// The trimmed edge is negative or not finite.
    #[error("option `trim_s` = {0} s: the trimmed edge must be finite and non-negative")]
    Trim(f64),
    /// A column's length differs from that of `t`.
    #[error("column `{field}` has {len} samples but `t` has {expected}: the lengths must agree")]
    LengthMismatch {
        /// The column.
        field: String,
        /// Its length.
        len: usize,
        /// The length of `t`.
        expected: usize,
    },
    /// A sample is NaN or infinite.
    #[error("column `{field}`: sample {index} is {value}, not a finite number")]
    NonFinite {
        /// The column.
        field: String,
        /// The first offending sample.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The time steps are not uniform to 1 %.
    #[error(
        "column `t` is not uniformly sampled: the step after sample {index} (t = {t} s) is \
         {step} s, more than 1 % away from the median step {median_step} s"
    )]
    NonUniform {
        /// The first sample whose step to the next one is off.
        index: usize,
        /// Its time, s.
        t: f64,
        /// That step, s.
        step: f64,
        /// The median step, s.
        median_step: f64,
    },
    /// The median time step is not positive: `t` does not increase.
    #[error("column `t`: the median time step is {0} s; the time must increase")]
    NotIncreasing(f64),
    /// A column is too short for the operation.
    #[error("column `{field}` has {len} samples, at least {min} are needed ({reason})")]
    TooShort {
        /// The column.
        field: String,
        /// Its length.
        len: usize,
        /// The minimum.
        min: usize,
        /// What needs them.
        reason: String,
    },
    /// Too few samples remain after trimming and decimation.
    #[error(
        "too few samples: {samples_out} left of {samples_in} after trimming {trimmed} at each end \
         (option `trim_s`) and decimating by {decimate} (option `decimate`); at least {min} are needed"
    )]
    TooFewSamples {
        /// Samples in the input record.
        samples_in: usize,
        /// Samples trimmed at each end.
        trimmed: usize,
        /// The decimation factor.
        decimate: usize,
        /// Samples that would be left.
        samples_out: usize,
        /// The minimum, [`MIN_SAMPLES_OUT`](super::MIN_SAMPLES_OUT).
        min: usize,
    },
    /// The design gave non-finite sections or initial states (not expected for any input the
    /// other checks accept; not a user error).
    #[error("Butterworth design: {0}")]
    Design(String),
}

//! Preprocessing of a measured axis record for inverse-model identification (IDIM-LS), as
//! documented by the EMPS benchmark (A. Janot, M. Gautier, M. Brunot, "Data Set and Reference
//! Models of EMPS", Nonlinear System Identification Benchmarks, 2019; see `data/emps/README.md`).
//!
//! [`idim`] takes the sampled time `t` (s), position `q` (m or rad), actuator force or torque
//! `u` (N or N m) and any further columns, and
//! 1. low-passes `q` with a zero-phase Butterworth filter, [`filtfilt_lowpass`] (forward and
//!    backward: the response is |H|^2 with no phase lag; 4th order, cutoff 100 Hz at 1 kHz by
//!    default);
//! 2. differentiates the filtered `q` by [`central_difference`] to get `qd`, and `qd` again to
//!    get `qdd`;
//! 3. low-passes `u` and every further column with the *same* filter ("parallel filtering":
//!    the force and the regressor columns then see the same transfer function, so the filter
//!    does not bias the least-squares fit of `u = X p`);
//! 4. drops an edge at each end, where the filter and the one-sided differences are
//!    transient, and keeps every `decimate`-th sample (the low-pass is the anti-aliasing
//!    filter: by default the decimated Nyquist frequency equals the cutoff).
//!
//! The filter design (`butter.rs`) and the forward-backward filtering (`filter.rs`) are this
//! crate's own transcription of `scipy.signal.butter(..., output='sos')` and
//! `scipy.signal.sosfiltfilt`, rounding as scipy does, with scipy's default edge handling (odd
//! extension of 3 x the number of taps at each end, filter states started at the
//! step-response steady state); the tests compare the sections, the initial states, the
//! frequency response and the filtered output with scipy's.

mod butter;
mod diff;
mod error;
mod filter;
mod idim;

pub use diff::central_difference;
pub use error::PreprocessError;
pub use filter::filtfilt_lowpass;
pub use idim::{idim, IdimOptions, IdimReport, Prepared};

/// The highest Butterworth order accepted.
pub const MAX_ORDER: usize = 10;

/// The fewest samples [`idim`] may return.
pub const MIN_SAMPLES_OUT: usize = 20;

/// Relative tolerance on the time steps of `t` around their median.
pub const UNIFORM_TOLERANCE: f64 = 0.01;

/// The first non-finite sample of column `field`, as an error.
fn check_finite(field: &str, x: &[f64]) -> Result<(), PreprocessError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(PreprocessError::NonFinite {
            field: field.to_string(),
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;

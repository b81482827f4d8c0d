//! The digital Butterworth low-pass in second-order sections, designed as
//! `scipy.signal.butter(order, wn, output='sos')` designs it (scipy 1.17), step by step:
//!
//! 1. [`analog_poles`], scipy's `buttap`: the order-N analog prototype, N poles evenly spaced
//!    on the unit circle of the left half s-plane (cutoff 1 rad/s), no finite zeros, gain 1;
//! 2. [`prewarp`]: the analog cutoff that the bilinear transform maps onto the digital cutoff;
//! 3. [`bilinear_lowpass`], scipy's `lp2lp_zpk` then `bilinear_zpk`: the poles scaled to that
//!    cutoff and mapped by z = (4 + s) / (4 - s); the N zeros at s = infinity land on z = -1
//!    and the gain keeps the DC gain H(z = 1) at 1;
//! 4. [`sections`], scipy's `zpk2sos` with its default ('nearest') pairing for these poles and
//!    zeros: a conjugate pole pair per section, with two of the zeros; for an odd order the
//!    real pole shares a section with a pole at z = 0 (a first-order denominator), and one
//!    extra zero at z = 0 joins the zeros.
//!
//! Each step rounds as scipy's does: the complex division is numpy's (Smith's method with a
//! reciprocal), the order of every product and sum is scipy's, and the sections come in
//! scipy's order with the gain in the first. The sections are then scipy's to the last bit
//! (the tests compare them), which matters below 1e-2 of the Nyquist frequency, where the
//! poles crowd z = 1 and rounding in the coefficients is amplified by 1 / |1 - p|^2 in the
//! filtered output.

use std::f64::consts::PI;

use nalgebra::Complex;

/// One second-order section, H(z) = (b0 + b1 z^-1 + b2 z^-2) / (a0 + a1 z^-1 + a2 z^-2) with
/// a0 = 1, one row of scipy's `sos` array (`[b0, b1, b2, a0, a1, a2]`). A first-order
/// section has b2 = a2 = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Section {
    /// Numerator coefficients b0, b1, b2.
    pub(crate) b: [f64; 3],
    /// Denominator coefficients a0 = 1, a1, a2.
    pub(crate) a: [f64; 3],
}

/// The digital Butterworth low-pass of `order` (at least 1) with its -3 dB frequency at `wn`,
/// a fraction of the Nyquist frequency in (0, 1): `scipy.signal.butter(order, wn,
/// output='sos')`. The sections may be non-finite or unstable only for a cutoff so close to 0
/// that the poles round onto z = 1; the caller checks.
pub(crate) fn lowpass_sections(order: usize, wn: f64) -> Vec<Section> {
    let (poles, gain) = bilinear_lowpass(&analog_poles(order), prewarp(wn));
    sections(&poles, gain)
}

/// The poles of the order-`order` analog Butterworth prototype (cutoff 1 rad/s), scipy's
/// `buttap`: p_m = -exp(i pi m / (2 N)) for m = -N + 1, -N + 3, ..., N - 1, in that order.
/// For an odd order the middle one (m = 0) is exactly -1.
pub(crate) fn analog_poles(order: usize) -> Vec<Complex<f64>> {
    let n = order as f64;
    // numpy divides the complex angle i pi m by 2N as a complex division: a product with the
    // reciprocal.
    let inv = 1.0 / (2.0 * n);
    (0..order)
        .map(|j| {
            let m = 2.0 * j as f64 - (n - 1.0);
            let theta = (PI * m) * inv;
            Complex::new(-theta.cos(), -theta.sin())
        })
        .collect()
}

/// The analog cutoff, rad/s, that the bilinear transform at scipy's normalised sample rate
/// fs = 2 maps onto the digital cutoff `wn` (a fraction of the Nyquist frequency):
/// 2 fs tan(pi wn / fs) = 4 tan(pi wn / 2). Frequency warping: the bilinear transform maps the
/// analog frequency Omega onto the digital 2 atan(Omega / 4) rad/sample.
pub(crate) fn prewarp(wn: f64) -> f64 {
    4.0 * (PI * wn / 2.0).tan()
}

/// The digital poles and gain of the analog all-pole low-pass with prototype poles `analog`
/// scaled to the cutoff `wo` (rad/s): scipy's `lp2lp_zpk` (poles wo p, gain wo^N) then
/// `bilinear_zpk` at fs = 2 (z = (4 + s) / (4 - s), gain times Re(1 / prod(4 - s))). The
/// relative degree N puts N zeros at z = -1, implied here.
pub(crate) fn bilinear_lowpass(analog: &[Complex<f64>], wo: f64) -> (Vec<Complex<f64>>, f64) {
    const FS2: f64 = 4.0;
    let scaled: Vec<Complex<f64>> = analog.iter().map(|p| p * wo).collect();
    let mut prod = Complex::new(1.0, 0.0);
    for p in &scaled {
        prod *= Complex::new(FS2 - p.re, -p.im);
    }
    let gain = wo.powf(analog.len() as f64) * numpy_div(Complex::new(1.0, 0.0), prod).re;
    let poles = scaled
        .iter()
        .map(|p| {
            numpy_div(
                Complex::new(FS2 + p.re, p.im),
                Complex::new(FS2 - p.re, -p.im),
            )
        })
        .collect();
    (poles, gain)
}

/// The second-order sections of the digital low-pass with `poles` (those of
/// [`bilinear_lowpass`]: conjugate pairs and, for an odd count, one real pole), as many zeros
/// at z = -1 and the overall `gain`, grouped as scipy's `zpk2sos` ('nearest' pairing) does:
///
/// - for an odd count a pole and a zero at z = 0 are added, so that every section has two;
/// - poles are taken closest to the unit circle first; a complex pole brings its conjugate, the
///   real pole brings the pole at 0 (a section with a2 = 0);
/// - each takes the two remaining zeros nearest to it (z = 0 while it is left and nearer than
///   -1, i.e. for Re p > -1/2), giving b = [1, 2, 1] or [1, 1, 0];
/// - the first taken is the last section, and the gain multiplies the first section's b.
pub(crate) fn sections(poles: &[Complex<f64>], gain: f64) -> Vec<Section> {
    // The candidates in scipy's order (`_cplxreal`): the upper-half complex poles by real part,
    // then the real pole. Ties in closeness go to the earlier one, as numpy's argmin does.
    let mut candidates: Vec<Complex<f64>> = poles.iter().filter(|p| p.im > 0.0).copied().collect();
    candidates.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
    candidates.extend(poles.iter().filter(|p| p.im == 0.0).copied());
    let mut minus_ones = poles.len();
    let mut origin_zero = poles.len() % 2 == 1;
    let mut take_zero = |p: Complex<f64>| -> f64 {
        // |p - 0| < |p - (-1)|; a tie goes to -1, which comes first in scipy's zero list.
        if origin_zero && (minus_ones == 0 || p.norm() < Complex::new(1.0 + p.re, p.im).norm()) {
            origin_zero = false;
            0.0
        } else {
            minus_ones = minus_ones.saturating_sub(1);
            -1.0
        }
    };
    let mut taken = Vec::with_capacity(candidates.len());
    while !candidates.is_empty() {
        let mut worst = 0;
        for (i, p) in candidates.iter().enumerate() {
            if (1.0 - p.norm()).abs() < (1.0 - candidates[worst].norm()).abs() {
                worst = i;
            }
        }
        let p = candidates.remove(worst);
        let a = if p.im == 0.0 {
            [1.0, -p.re, 0.0]
        } else {
            [1.0, -(p.re + p.re), p.re * p.re + p.im * p.im]
        };
        let (z1, z2) = (take_zero(p), take_zero(p));
        taken.push(Section {
            b: [1.0, -(z1 + z2), z1 * z2],
            a,
        });
    }
    taken.reverse();
    if let Some(first) = taken.first_mut() {
        for c in &mut first.b {
            *c *= gain;
        }
    }
    taken
}

/// `a / b` as numpy computes it (Smith's method, with the reciprocal of the scaled
/// denominator), so that the poles round as scipy's do. NaN for b = 0.
pub(crate) fn numpy_div(a: Complex<f64>, b: Complex<f64>) -> Complex<f64> {
    if b.re.abs() >= b.im.abs() {
        let rat = b.im / b.re;
        let scl = 1.0 / (b.re + b.im * rat);
        Complex::new((a.re + a.im * rat) * scl, (a.im - a.re * rat) * scl)
    } else {
        let rat = b.re / b.im;
        let scl = 1.0 / (b.im + b.re * rat);
        Complex::new((a.re * rat + a.im) * scl, (a.im * rat - a.re) * scl)
    }
}

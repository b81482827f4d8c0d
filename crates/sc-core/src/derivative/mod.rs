//! Smoothing differentiators: Savitzky-Golay filters with a window chosen from the sample rate
//! and the noise, and [`complete_derivatives`], which fills in the crank speed and acceleration
//! of a trace that lacks them.
//!
//! The paper differentiates the measured speed to get the acceleration. A plain difference
//! quotient amplifies the noise by 1/dt per derivative, so sc uses local least-squares
//! polynomial fits instead (Savitzky & Golay, *Smoothing and differentiation of data by
//! simplified least squares procedures*, Anal. Chem. 36 (1964) 1627-1639): around every sample,
//! a polynomial of order p is fitted to the 2m+1 samples of a symmetric window, and its
//! derivative at the centre is the estimate. The fit is linear in the data, so it is one FIR
//! filter per derivative order, [`SgFilter::coefficients`]; being symmetric (even derivatives)
//! or antisymmetric (odd ones), it has no phase lag. The first and last m samples have no full
//! window and are trimmed rather than extrapolated.
//!
//! ## The automatic window ([`WindowChoice::Auto`])
//!
//! The smoothing filters have order [`AUTO_ORDER`] = 6. The first-derivative filter is then
//! exact for polynomials up to degree 6 (bias from the 7th derivative of the signal on), the
//! second-derivative one up to degree 7 (a symmetric filter also annihilates the next odd power;
//! bias from the 8th derivative on). On the test runs order 6 was the most robust of orders
//! 2 to 8.
//!
//! 1. **Noise.** For white noise of standard deviation sigma, the k-th finite difference has
//!    variance C(2k, k) sigma^2, while a motion of angular frequency w contributes about
//!    (2 sin(w dt / 2))^k times its amplitude, i.e. relative to the noise (sin(w dt / 2))^k.
//!    [`estimate_noise`] takes, for k = 4..=12, the mean square of the k-th differences with
//!    the largest 5 % left out (isolated corners of the signal, e.g. at the slider's dead centres,
//!    would otherwise count as noise), corrects it for that trimming (Gaussian), divides by
//!    C(2k, k) and keeps the smallest (the motion only inflates them). Checked on the paper's
//!    run (test `noise_estimate_of_white_noise_and_of_clean_motion`): at 1 ms the motion's share
//!    is 5e-8 rad at k = 4, 3e-10 at k = 6 and round-off (3e-14) at k = 11, negligible against
//!    encoder noise (2 pi / 4096 / sqrt 12 = 4.4e-4 rad). At 20 ms it is not: the slider-crank's
//!    harmonics (several per turn, at up to 0.3 rad per sample) reach the Nyquist frequency;
//!    k = 4..6 give 4.5e-3 to 2.8e-3 rad and k = 12 tightens this only to 1.6e-3 rad, an upper
//!    bound made of motion the sampling cannot resolve. That case is recognised (the estimates
//!    fall with k, which white noise does not do) and reported in a note. On white noise the
//!    estimate is unbiased to about 1 % (the minimum over k costs a few percent on short
//!    traces: 4.1e-4 for 4.4e-4 rad on the 2001-sample run).
//! 2. **Mean squared error.** For each candidate half-window m (every m up to 10, then steps of
//!    about 10 %), with c the coefficients of the derivative that matters most (alpha when both
//!    come from theta, else the one derivative computed):
//!    - variance: sigma^2 sum c_j^2 (exact for white noise);
//!    - bias: the difference between this filter's output and that of the filter of order p + 2
//!      on the same window (whose bias is smaller by two more Taylor terms) estimates the bias;
//!      its mean square over the trace, less the noise it carries, sigma^2 sum (c_j - c'_j)^2,
//!      is the squared bias (floored at 0).
//!
//!    The half-window minimising their sum is chosen. The search stops once the squared bias
//!    exceeds 100 times the best error found. m lies in [p/2 + 1, n/4] = [4, n/4], at most
//!    [`AUTO_MAX_HALF_WINDOW`], and at most the number of samples in which the crank turns
//!    [`AUTO_MAX_CRANK_TRAVEL`] = 0.5 rad at its RMS speed ([`crank_travel_cap`]). That is the
//!    signal's time scale: the dynamics repeat with the crank angle (the inertia M(theta),
//!    gravity and the slider lever have several harmonics per turn).
//! 3. **No smoothing?** If the shortest smoothing window wins (clean or coarsely sampled data),
//!    it is compared with the interpolating filter on the same 9 samples (order 8: the central
//!    finite-difference stencil, which does not smooth). Taking the latter's bias as negligible,
//!    it is better when the smoothing filter's squared bias, D - sigma^2 |c_s - c_i|^2 with D
//!    the mean square difference of the two outputs, exceeds the extra variance
//!    sigma^2 (|c_i|^2 - |c_s|^2). Since |c_i|^2 = |c_s|^2 + |c_i - c_s|^2 (the least-squares
//!    filter is the minimum-norm one), pure noise gives D / (2 sigma^2 |c_i - c_s|^2) = 0.5 and
//!    the break-even is 1; sigma being an upper bound here, the switch is made above 0.75.
//!
//! With clean data (noise at round-off level) the variance term vanishes: the shortest window
//! wins and then the unsmoothed stencil. With noisy data the window widens until the bias
//! catches up with the noise. On the test runs (1, 5 and 20 ms, clean and noisy, from theta and
//! from omega) the automatic choice's alpha error is within 1.3 times that of the best fixed
//! filter of order 6 or 8 (test `auto_window_is_near_the_best_fixed_filter`).
//!
//! ## Accuracy
//!
//! Relative RMS errors on the trimmed samples against reference solutions (adaptive, rtol
//! 1e-12): the paper's Sec. 5.2 run (`const:0.4`, 2 s; alpha has small corners at the slider's
//! dead centres, which limit the clean 1 ms case) and a smooth run (no slider friction,
//! `sine:offset=0.3,amp=0.3,freq=2`). Noise: Gaussian, seeded, 4.4e-4 rad on theta (like
//! 4096-count quantisation), real rounding to 4096 counts, or 0.01 rad/s on omega. "from
//! omega": omega measured, alpha = d omega/dt. m, p: the half-window and order chosen. The test
//! `accuracy_table` prints this table and asserts bounds about 1.5 times these values.
//!
//! | run | dt | from | noise | m, p | omega error | alpha error |
//! |---|---|---|---|---|---|---|
//! | paper | 1 ms | theta | clean | 4, 8 | 4.9e-8 | 1.1e-5 |
//! | paper | 1 ms | omega | clean | 4, 8 | (measured) | 2.1e-5 |
//! | paper | 1 ms | theta | 4.4e-4 rad | 33, 6 | 1.4e-3 | 3.2e-2 |
//! | paper | 1 ms | theta | 4096 counts | 33, 6 | 1.3e-3 | 2.8e-2 |
//! | paper | 1 ms | omega | 0.01 rad/s | 21, 6 | (measured) | 7.3e-3 |
//! | paper | 20 ms | theta | clean | 4, 8 | 6.0e-3 | 4.6e-2 |
//! | paper | 20 ms | omega | clean | 4, 8 | (measured) | 1.2e-1 |
//! | paper | 20 ms | theta | 4.4e-4 rad | 4, 8 | 6.2e-3 | 5.3e-2 |
//! | paper | 20 ms | theta | 4096 counts | 4, 8 | 6.4e-3 | 6.1e-2 |
//! | paper | 20 ms | omega | 0.01 rad/s | 4, 8 | (measured) | 1.2e-1 |
//! | smooth | 1 ms | theta | clean | 4, 8 | 2.2e-10 | 2.0e-9 |
//! | smooth | 1 ms | omega | clean | 4, 8 | (measured) | 1.0e-8 |
//! | smooth | 1 ms | theta | 4.4e-4 rad | 31, 6 | 2.6e-3 | 4.1e-2 |
//! | smooth | 1 ms | theta | 4096 counts | 31, 6 | 2.7e-3 | 4.3e-2 |
//! | smooth | 1 ms | omega | 0.01 rad/s | 17, 6 | (measured) | 7.0e-3 |
//! | smooth | 20 ms | theta | clean | 4, 8 | 1.5e-2 | 7.6e-2 |
//! | smooth | 20 ms | omega | clean | 4, 8 | (measured) | 1.7e-1 |
//! | smooth | 20 ms | theta | 4.4e-4 rad | 4, 8 | 1.5e-2 | 8.2e-2 |
//! | smooth | 20 ms | theta | 4096 counts | 4, 8 | 1.5e-2 | 8.1e-2 |
//! | smooth | 20 ms | omega | 0.01 rad/s | 4, 8 | (measured) | 1.7e-1 |
//!
//! At the paper's 20 ms the acceleration is only good to 5-8 % from theta, and to 12-17 % by
//! the paper's own practice of differentiating the measured speed: the sampling, not the noise,
//! limits it. At 1 ms the noise does (3-4 % from an encoder of 4096 counts, 0.7 % from a speed
//! measured to 0.01 rad/s).

use nalgebra::{DMatrix, DVector};

use crate::trace::{Trace, TraceError};

/// Order of the polynomial fits of [`WindowChoice::Auto`].
pub const AUTO_ORDER: usize = 6;

/// Largest half-window [`WindowChoice::Auto`] considers, samples.
pub const AUTO_MAX_HALF_WINDOW: usize = 1000;

/// Threshold of the test for the unsmoothed (interpolating) filter (module documentation).
const UNSMOOTHED_RATIO: f64 = 0.75;

/// Largest crank travel over a half-window of [`WindowChoice::Auto`], rad (see
/// [`crank_travel_cap`]).
pub const AUTO_MAX_CRANK_TRAVEL: f64 = 0.5;

/// A Savitzky-Golay filter: least-squares fit of a polynomial of order `order` to the
/// `2 half_window + 1` samples of a symmetric window, evaluated (or differentiated) at its centre.
///
/// The fit needs at least as many samples as coefficients, `2 half_window + 1 >= order + 1`
/// (with equality the polynomial interpolates: the central finite-difference stencil); a filter
/// with fewer fits the polynomial of order `2 half_window` instead. See [`SgFilter::new`] for a
/// checked constructor. The coefficients come from normal equations on a scaled abscissa, good
/// to about 1e-12 up to order 8 and degrading beyond order 10 or so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SgFilter {
    /// Half-window m: the window is the 2m + 1 samples i - m ..= i + m.
    pub half_window: usize,
    /// Polynomial order p.
    pub order: usize,
}

impl SgFilter {
    /// A filter of half-window `half_window` and order `order`, checked: the window must have at
    /// least as many samples as the polynomial has coefficients (`2 half_window >= order`).
    pub fn new(half_window: usize, order: usize) -> Result<SgFilter, DerivativeError> {
        let f = SgFilter { half_window, order };
        if 2 * half_window < order {
            return Err(DerivativeError::Filter {
                half_window,
                order,
                reason: format!(
                    "the window of {} samples is too short for a polynomial of order {order} \
                     (it needs at least {})",
                    f.window(),
                    order + 1
                ),
            });
        }
        Ok(f)
    }

    /// Window length 2m + 1, samples.
    pub fn window(&self) -> usize {
        2 * self.half_window + 1
    }

    /// The order actually fitted: `order`, or `2 half_window` if the window is too short.
    fn effective_order(&self) -> usize {
        self.order.min(2 * self.half_window)
    }

    /// The FIR coefficients c_j, j = -m..=m (index j + m), of the `deriv`-th derivative at the
    /// window centre for sample period `dt` (s): the estimate is sum_j c_j y\[i + j\], in units of
    /// y / s^deriv. `deriv = 0` smooths.
    ///
    /// Computed from the least-squares normal equations: with u_j = j/m (scaled for
    /// conditioning) and G\[a\]\[b\] = sum_j u_j^(a+b), a, b = 0..=p, the fitted polynomial
    /// sum_k a_k u^k has a = G^-1 A^T y, so c_j = deriv! / (m dt)^deriv sum_k (G^-1)\[deriv\]\[k\]
    /// u_j^k. The odd moments are exactly zero and the coefficients are mirrored, so they are
    /// exactly symmetric (even `deriv`) or antisymmetric (odd). A derivative beyond the order is
    /// zero (all coefficients 0).
    ///
    /// ```
    /// use sc_core::derivative::SgFilter;
    /// let f = SgFilter { half_window: 2, order: 2 };
    /// // the classic 5-point quadratic smoother (-3, 12, 17, 12, -3) / 35
    /// let c = f.coefficients(0, 1.0);
    /// for (c, e) in c.iter().zip([-3.0, 12.0, 17.0, 12.0, -3.0]) {
    ///     assert!((c - e / 35.0).abs() < 1e-15);
    /// }
    /// ```
    pub fn coefficients(&self, deriv: usize, dt: f64) -> Vec<f64> {
        let m = self.half_window;
        let p = self.effective_order();
        let mut c = vec![0.0; 2 * m + 1];
        if deriv > p {
            return c;
        }
        if m == 0 {
            c[0] = 1.0; // deriv = 0 = p here
            return c;
        }
        let mf = m as f64;
        // moments S_k = sum_{j=-m..m} u_j^k, exactly 0 for odd k
        let mut moments = vec![0.0; 2 * p + 1];
        for (k, s) in moments.iter_mut().enumerate() {
            if k % 2 == 0 {
                let tail: f64 = (1..=m).map(|j| (j as f64 / mf).powi(k as i32)).sum();
                *s = 2.0 * tail + if k == 0 { 1.0 } else { 0.0 };
            }
        }
        let g = DMatrix::from_fn(p + 1, p + 1, |a, b| moments[a + b]);
        let mut e = DVector::zeros(p + 1);
        e[deriv] = 1.0;
        let z = match g.clone().cholesky() {
            Some(ch) => ch.solve(&e),
            None => match g.lu().solve(&e) {
                Some(z) => z,
                None => return vec![f64::NAN; 2 * m + 1], // unreachable: G is positive definite
            },
        };
        let factorial: f64 = (1..=deriv).map(|k| k as f64).product();
        let scale = factorial / (mf * dt).powi(deriv as i32);
        let sign = if deriv % 2 == 0 { 1.0 } else { -1.0 };
        for j in 0..=m {
            let u = j as f64 / mf;
            // Horner over the coefficients of the right parity (the others are 0)
            let mut v = 0.0;
            for k in (0..=p).rev() {
                v = v * u + z[k];
            }
            c[m + j] = scale * v;
            c[m - j] = sign * scale * v;
        }
        if deriv % 2 == 1 {
            c[m] = 0.0;
        }
        c
    }

    /// Apply the filter: the `deriv`-th derivative (units of y / s^deriv) at samples
    /// m ..= n - 1 - m, so the result has `y.len() - 2m` values (none if the signal is shorter
    /// than the window). `dt` is the sample period, s.
    ///
    /// The sum is taken over differences y\[i + j\] - y\[i\] (the coefficients of a derivative sum
    /// to zero), which keeps the round-off of a large offset (e.g. many turns of theta) out.
    ///
    /// ```
    /// use sc_core::derivative::SgFilter;
    /// let f = SgFilter { half_window: 3, order: 4 };
    /// let dt = 0.01;
    /// let y: Vec<f64> = (0..20).map(|i| (i as f64 * dt).powi(3)).collect();
    /// let d2 = f.apply(&y, 2, dt);
    /// assert_eq!(d2.len(), 20 - 6);
    /// assert!((d2[0] - 6.0 * 0.03).abs() < 1e-9); // y'' = 6 t at t = 3 dt
    /// ```
    pub fn apply(&self, y: &[f64], deriv: usize, dt: f64) -> Vec<f64> {
        let c = self.coefficients(deriv, dt);
        convolve(&c, self.half_window, deriv, y, 1)
    }

    /// Noise gain sqrt(sum c_j^2) of the `deriv`-th derivative, 1/s^deriv: white noise of
    /// standard deviation sigma on y gives noise sigma times this on the output.
    pub fn noise_gain(&self, deriv: usize, dt: f64) -> f64 {
        self.coefficients(deriv, dt)
            .iter()
            .map(|c| c * c)
            .sum::<f64>()
            .sqrt()
    }
}

/// The filter with coefficients `c` (half-window m, derivative `deriv`, so (anti)symmetric)
/// evaluated at every `stride`-th sample from m on.
///
/// Each output sums its terms in the order j = 1..=m. For stride 1 the loops are interchanged
/// (one pass over the samples per coefficient, which vectorises) with the same operations in
/// the same order per output, so the result is the same to the bit.
fn convolve(c: &[f64], m: usize, deriv: usize, y: &[f64], stride: usize) -> Vec<f64> {
    let n = y.len();
    if n < 2 * m + 1 {
        return Vec::new();
    }
    let odd = deriv % 2 == 1;
    if stride <= 1 {
        let len = n - 2 * m;
        let mid = &y[m..m + len];
        let mut acc = vec![0.0; len];
        for j in 1..=m {
            let cj = c[m + j];
            let (hi, lo) = (&y[m + j..m + j + len], &y[m - j..m - j + len]);
            if odd {
                for (((s, h), l), y0) in acc.iter_mut().zip(hi).zip(lo).zip(mid) {
                    *s += cj * ((h - y0) - (l - y0));
                }
            } else {
                for (((s, h), l), y0) in acc.iter_mut().zip(hi).zip(lo).zip(mid) {
                    *s += cj * ((h - y0) + (l - y0));
                }
            }
        }
        if deriv == 0 {
            for (s, y0) in acc.iter_mut().zip(mid) {
                *s += y0;
            }
        }
        return acc;
    }
    (m..n - m)
        .step_by(stride)
        .map(|i| {
            let y0 = y[i];
            let mut acc = 0.0;
            for j in 1..=m {
                let (a, b) = (y[i + j] - y0, y[i - j] - y0);
                acc += c[m + j] * if odd { a - b } else { a + b };
            }
            if deriv == 0 {
                acc + y0
            } else {
                acc
            }
        })
        .collect()
}

/// Estimated standard deviation of the white noise on `y` (units of y), from its 4th to 12th
/// finite differences (see the module documentation): the smallest over k = 4..=12 of
/// sqrt(trimmed mean square of the k-th differences / C(2k, k)), the largest 5 % left out and
/// corrected for. Where the motion, not the noise, dominates the differences, this is an upper
/// bound. Returns 0 for fewer than 6 samples.
pub fn estimate_noise(y: &[f64]) -> f64 {
    estimate_noise_pooled(&[y])
}

/// The noise level of `measured` ([`estimate_noise`]) beside a model's simulation of it:
/// the smaller of the estimate from the signal itself and the pooled estimate from `left`,
/// what the model leaves of the signal in windows each simulated from its own first state
/// ([`estimate_noise_pooled`]; empty: the signal's own estimate).
///
/// The estimate is an upper bound where the motion dominates the high-order differences, as
/// it does at 20 ms: there the signal's own estimate can be several times the noise. What a
/// model leaves over a short window holds far less motion (a drift from the window's first
/// state, the smooth trace of an effect it lacks), so its differences show the noise.
pub fn estimate_noise_beside(measured: &[f64], left: &[Vec<f64>]) -> f64 {
    let own = estimate_noise(measured);
    let parts: Vec<&[f64]> = left.iter().map(Vec::as_slice).collect();
    let beside = estimate_noise_pooled(&parts);
    if beside > 0.0 && beside < own {
        beside
    } else {
        own
    }
}

/// [`estimate_noise`] over several stretches of one signal's noise at once: the differences
/// are taken within each stretch (none across the joins) and their squares pooled. Returns 0
/// where no stretch has 6 samples.
pub fn estimate_noise_pooled(parts: &[&[f64]]) -> f64 {
    let est = noise_by_order_pooled(parts);
    let best = est.iter().copied().fold(f64::INFINITY, f64::min);
    if best.is_finite() {
        best
    } else {
        0.0
    }
}

/// Orders of the finite differences used by [`estimate_noise`]: 4..=12.
const NOISE_ORDERS: usize = 9;

/// The noise estimates from the 4th to 12th differences (infinite where too short).
fn noise_by_order(y: &[f64]) -> [f64; NOISE_ORDERS] {
    noise_by_order_pooled(&[y])
}

/// [`noise_by_order`] with the k-th differences of every part pooled.
fn noise_by_order_pooled(parts: &[&[f64]]) -> [f64; NOISE_ORDERS] {
    // E[x^2 ; |x| < a] / P(|x| < a) = sigma^2 (1 - 2 a phi(a) / (2 Phi(a) - 1)), a = 1.95996
    const KEEP: f64 = 0.95;
    const TRIM_FACTOR: f64 = 0.758_9;
    let mut est = [f64::INFINITY; NOISE_ORDERS];
    let mut ds: Vec<Vec<f64>> = parts.iter().map(|y| y.to_vec()).collect();
    for k in 1..=(NOISE_ORDERS + 3) {
        for d in &mut ds {
            *d = d.windows(2).map(|w| w[1] - w[0]).collect();
        }
        if k < 4 {
            continue;
        }
        let mut sq: Vec<f64> = ds
            .iter()
            .filter(|d| d.len() >= 2)
            .flat_map(|d| d.iter().map(|x| x * x))
            .collect();
        if sq.is_empty() {
            break;
        }
        let keep = ((sq.len() as f64 * KEEP).ceil() as usize).clamp(1, sq.len());
        if keep < sq.len() {
            sq.select_nth_unstable_by(keep, f64::total_cmp); // the smallest `keep` come first
        }
        let ms = sq[..keep].iter().sum::<f64>() / keep as f64 / TRIM_FACTOR;
        let binom: f64 = (1..=k).map(|i| (k + i) as f64 / i as f64).product();
        est[k - 4] = (ms / binom).sqrt();
    }
    est
}

/// How [`complete_derivatives`] chooses its filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WindowChoice {
    /// Order [`AUTO_ORDER`], half-window from the noise and the signal (module documentation).
    #[default]
    Auto,
    /// This filter.
    Fixed(SgFilter),
}

/// What [`complete_derivatives`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeReport {
    /// What was computed from what, e.g. "omega and alpha from theta", "alpha from measured
    /// omega", "omega from theta (alpha measured)", or "nothing: omega and alpha measured".
    pub source: String,
    /// Half-window m of the filter, samples (0 when nothing was computed).
    pub half_window: usize,
    /// Polynomial order of the filter (0 when nothing was computed).
    pub order: usize,
    /// Sample period, s (the mean step when nothing was computed; 0 for a single sample).
    pub dt: f64,
    /// Estimated noise (standard deviation) of the differentiated signal, in its units: rad for
    /// theta, rad/s for omega (0 when nothing was computed).
    pub noise_rms: f64,
    /// Samples dropped at each end (= half_window).
    pub trimmed: usize,
    /// Further remarks (e.g. a window capped by the signal's time scale).
    pub notes: Vec<String>,
}

/// Errors of [`complete_derivatives`] and [`auto_window`].
#[derive(Debug, thiserror::Error)]
pub enum DerivativeError {
    /// The trace itself is invalid.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The sample times are not uniformly spaced.
    #[error(
        "the sample period is not uniform (steps from {min} s to {max} s, median {median} s); \
         the Savitzky-Golay differentiator needs uniformly sampled data: resample the trace \
         or supply omega and alpha"
    )]
    NonUniform {
        /// Smallest step, s.
        min: f64,
        /// Largest step, s.
        max: f64,
        /// Median step, s.
        median: f64,
    },
    /// The filter cannot compute what is asked.
    #[error("filter half_window = {half_window}, order = {order}: {reason}")]
    Filter {
        /// The half-window.
        half_window: usize,
        /// The order.
        order: usize,
        /// What is wrong.
        reason: String,
    },
    /// Too few samples for the window.
    #[error("{n} samples are too few: the filter window needs {window}")]
    TooShort {
        /// Samples available.
        n: usize,
        /// Window length needed.
        window: usize,
    },
}

/// The result of [`auto_window`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoWindow {
    /// The chosen filter.
    pub filter: SgFilter,
    /// Estimated noise (standard deviation) of the signal, its units ([`estimate_noise`]).
    pub noise_rms: f64,
    /// Estimated mean squared error of the derivative with this filter, (units / s^deriv)^2.
    pub mse: f64,
    /// The half-window is the largest allowed and the error estimate was still falling there.
    pub at_limit: bool,
    /// The shortest smoothing window still cost more in bias than it saved in noise, so the
    /// filter is the interpolating one (order 2m: the central finite-difference stencil through
    /// the window), which does not smooth.
    pub unsmoothed: bool,
    /// The sampling looks coarse for the motion: the 4th to 6th differences fall with the order
    /// (white noise keeps them level) and are far above round-off (the noise estimate exceeds
    /// 1e-3 of the RMS change per sample), so `noise_rms` is an upper
    /// bound made of unresolved motion and the accuracy is limited by the sample rate.
    pub coarse: bool,
}

/// The automatic choice for the `deriv`-th derivative of `y` sampled at `dt` (s), fitting
/// polynomials of order `order`, with half-windows from `order / 2 + 1` up to the smallest of
/// `max_half_window`, n/4 and [`AUTO_MAX_HALF_WINDOW`] (module documentation).
pub fn auto_window(
    y: &[f64],
    deriv: usize,
    dt: f64,
    order: usize,
    max_half_window: usize,
) -> Result<AutoWindow, DerivativeError> {
    let n = y.len();
    let m_min = order / 2 + 1;
    if n < 2 * m_min + 1 {
        return Err(DerivativeError::TooShort {
            n,
            window: 2 * m_min + 1,
        });
    }
    if deriv > order {
        return Err(DerivativeError::Filter {
            half_window: m_min,
            order,
            reason: format!("a polynomial of order {order} has no derivative {deriv}"),
        });
    }
    let est = noise_by_order(y);
    let sigma = estimate_noise(y);
    let var_noise = sigma * sigma;
    let m_max = (n / 4)
        .min(AUTO_MAX_HALF_WINDOW)
        .min(max_half_window)
        .max(m_min);

    let mut best = (m_min, f64::INFINITY);
    let mut m = m_min;
    let mut stopped = false;
    loop {
        let f = SgFilter {
            half_window: m,
            order,
        };
        let r = SgFilter {
            half_window: m,
            order: order + 2,
        };
        let c = f.coefficients(deriv, dt);
        let cr = r.coefficients(deriv, dt);
        let n_out = n - 2 * m;
        let stride = n_out.div_ceil(20_000).max(1);
        let a = convolve(&c, m, deriv, y, stride);
        let b = convolve(&cr, m, deriv, y, stride);
        let d2 = a.iter().zip(&b).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / a.len() as f64;
        let diff_gain: f64 = c.iter().zip(&cr).map(|(a, b)| (a - b).powi(2)).sum();
        let bias2 = (d2 - var_noise * diff_gain).max(0.0);
        let var = var_noise * c.iter().map(|c| c * c).sum::<f64>();
        let mse = bias2 + var;
        if mse < best.1 {
            best = (m, mse);
        }
        if bias2 > 100.0 * best.1 {
            stopped = true;
            break;
        }
        if m >= m_max {
            break;
        }
        m = if m < 10 {
            m + 1
        } else {
            ((m as f64 * 1.1).round() as usize).min(m_max)
        };
    }
    // No smoothing at all? When the shortest smoothing window wins, compare it with the
    // interpolating filter of the same window (see the module documentation, step 3).
    let mut filter = SgFilter {
        half_window: best.0,
        order,
    };
    let mut unsmoothed = false;
    if best.0 == m_min && 2 * m_min > order {
        let interp = SgFilter {
            half_window: m_min,
            order: 2 * m_min,
        };
        let (cs, ci) = (
            filter.coefficients(deriv, dt),
            interp.coefficients(deriv, dt),
        );
        let stride = (n - 2 * m_min).div_ceil(20_000).max(1);
        let a = convolve(&cs, m_min, deriv, y, stride);
        let b = convolve(&ci, m_min, deriv, y, stride);
        let d2 = a.iter().zip(&b).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / a.len() as f64;
        let gs: f64 = cs.iter().map(|c| c * c).sum();
        let gi: f64 = ci.iter().map(|c| c * c).sum();
        let dc: f64 = cs.iter().zip(&ci).map(|(a, b)| (a - b).powi(2)).sum();
        let need = var_noise * (gi - gs + dc);
        if d2 > UNSMOOTHED_RATIO * need {
            filter = interp;
            unsmoothed = true;
        }
    }
    // typical change per sample, to tell round-off from unresolved motion
    let step = (y.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    Ok(AutoWindow {
        filter,
        noise_rms: sigma,
        mse: best.1,
        at_limit: !stopped && best.0 == m_max && m_max > m_min,
        unsmoothed,
        coarse: est[2] < 0.8 * est[0] && sigma > 1e-3 * step,
    })
}

/// Largest half-window (samples) over which the crank turns at most [`AUTO_MAX_CRANK_TRAVEL`] rad
/// at the RMS crank speed of `theta` (rad, sampled uniformly): the dynamics repeat with the
/// crank angle, so a window must not span much of a turn. `usize::MAX` for a crank at rest.
pub fn crank_travel_cap(theta: &[f64]) -> usize {
    if theta.len() < 2 {
        return usize::MAX;
    }
    let ms =
        theta.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / (theta.len() - 1) as f64;
    let step = ms.sqrt(); // rad per sample
    if step > 0.0 {
        let cap = (AUTO_MAX_CRANK_TRAVEL / step).floor();
        if cap < usize::MAX as f64 {
            return cap as usize;
        }
    }
    usize::MAX
}

/// Fill in `omega` and/or `alpha` of a trace where they are absent.
///
/// - `omega` absent: omega = d theta/dt and (if absent too) alpha = d^2 theta/dt^2, from the same
///   filter, chosen for the highest derivative computed (alpha if both are absent);
/// - `omega` measured, `alpha` absent: alpha = d omega/dt (the paper's practice);
/// - both present: nothing is done (the trace is returned as is, `trimmed` 0).
///
/// Returns the trace trimmed by the half-window m at each end (every channel, `t` too, cut to
/// samples m ..= n - 1 - m) with omega and alpha present, and a report of what was used.
/// Needs a valid trace ([`Trace::validate`]) with a uniform sample period
/// ([`Trace::uniform_dt`]) and at least one full window of samples.
///
/// ```
/// use sc_core::derivative::{complete_derivatives, WindowChoice};
/// use sc_core::Trace;
/// // theta = 3 t^2 sampled at 10 ms: omega = 6 t, alpha = 6
/// let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
/// let tr = Trace { theta: t.iter().map(|t| 3.0 * t * t).collect(), iq: vec![0.4; 100],
///                  t, ..Trace::default() };
/// let (out, report) = complete_derivatives(&tr, WindowChoice::Auto)?;
/// assert_eq!(report.source, "omega and alpha from theta");
/// assert_eq!(out.len(), 100 - 2 * report.trimmed);
/// assert_eq!(out.t[0], tr.t[report.trimmed]);
/// let (omega, alpha) = (out.omega.unwrap(), out.alpha.unwrap());
/// assert!((omega[0] - 6.0 * out.t[0]).abs() < 1e-9);
/// assert!(alpha.iter().all(|a| (a - 6.0).abs() < 1e-6));
/// # Ok::<(), sc_core::derivative::DerivativeError>(())
/// ```
pub fn complete_derivatives(
    trace: &Trace,
    choice: WindowChoice,
) -> Result<(Trace, DerivativeReport), DerivativeError> {
    trace.validate("trace", 0)?;
    let n = trace.len();
    if trace.omega.is_some() && trace.alpha.is_some() {
        let dt = if n > 1 {
            (trace.t[n - 1] - trace.t[0]) / (n - 1) as f64
        } else {
            0.0
        };
        return Ok((
            trace.clone(),
            DerivativeReport {
                source: "nothing: omega and alpha measured".into(),
                half_window: 0,
                order: 0,
                dt,
                noise_rms: 0.0,
                trimmed: 0,
                notes: Vec::new(),
            },
        ));
    }
    if n < 3 {
        return Err(DerivativeError::TooShort { n, window: 3 });
    }
    let dt = trace.uniform_dt().ok_or_else(|| {
        let mut steps: Vec<f64> = trace.t.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        DerivativeError::NonUniform {
            min: steps[0],
            max: steps[steps.len() - 1],
            median: steps[steps.len() / 2],
        }
    })?;

    // what to differentiate
    let (signal, target, source) = match (&trace.omega, &trace.alpha) {
        (None, None) => (&trace.theta, 2, "omega and alpha from theta"),
        (None, Some(_)) => (&trace.theta, 1, "omega from theta (alpha measured)"),
        (Some(omega), _) => (omega, 1, "alpha from measured omega"),
    };
    let mut notes = Vec::new();
    let (filter, sigma) = match choice {
        WindowChoice::Auto => {
            let cap = crank_travel_cap(&trace.theta);
            let auto = auto_window(signal, target, dt, AUTO_ORDER, cap)?;
            let m = auto.filter.half_window;
            if auto.at_limit {
                let why = if m == cap {
                    format!("{AUTO_MAX_CRANK_TRAVEL} rad of crank travel at the RMS speed")
                } else if m == n / 4 {
                    "a quarter of the trace".to_string()
                } else {
                    "the largest considered".to_string()
                };
                notes.push(format!(
                    "half-window limited to {m} samples ({why}); the error estimate was still \
                     falling there"
                ));
            }
            if auto.unsmoothed {
                notes.push(format!(
                    "no smoothing: even the shortest smoothing window ({} samples, order {}) \
                     costs more in bias than it saves in noise, so the {}-sample central \
                     difference stencil (order {}) is used",
                    2 * m + 1,
                    AUTO_ORDER,
                    2 * m + 1,
                    auto.filter.order
                ));
            }
            if auto.coarse {
                notes.push(format!(
                    "the sampling is coarse for this motion: the high-order differences of the \
                     signal are dominated by the motion, not by noise (they fall with the order), \
                     so the noise estimate {:.3e} is an upper bound and the accuracy of the \
                     derivatives is limited by the sample rate",
                    auto.noise_rms
                ));
            }
            (auto.filter, auto.noise_rms)
        }
        WindowChoice::Fixed(f) => {
            let f = SgFilter::new(f.half_window, f.order)?;
            if f.order < target {
                return Err(DerivativeError::Filter {
                    half_window: f.half_window,
                    order: f.order,
                    reason: format!(
                        "derivative {target} is needed, so the order must be at least {target}"
                    ),
                });
            }
            if n < f.window() {
                return Err(DerivativeError::TooShort {
                    n,
                    window: f.window(),
                });
            }
            (f, estimate_noise(signal))
        }
    };
    let m = filter.half_window;
    let cut = |v: &Vec<f64>| v[m..n - m].to_vec();
    let mut out = Trace {
        t: cut(&trace.t),
        theta: cut(&trace.theta),
        omega: trace.omega.as_ref().map(cut),
        alpha: trace.alpha.as_ref().map(cut),
        iq: cut(&trace.iq),
        x_b: trace.x_b.as_ref().map(cut),
        v_b: trace.v_b.as_ref().map(cut),
    };
    match (&trace.omega, &trace.alpha) {
        (None, alpha) => {
            out.omega = Some(filter.apply(&trace.theta, 1, dt));
            if alpha.is_none() {
                out.alpha = Some(filter.apply(&trace.theta, 2, dt));
            }
        }
        (Some(omega), _) => out.alpha = Some(filter.apply(omega, 1, dt)),
    }
    Ok((
        out,
        DerivativeReport {
            source: source.into(),
            half_window: m,
            order: filter.order,
            dt,
            noise_rms: sigma,
            trimmed: m,
            notes,
        },
    ))
}

#[cfg(test)]
mod tests;

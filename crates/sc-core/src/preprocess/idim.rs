//! [`idim`]: the whole preprocessing, its options and its report.

use serde::Serialize;

use super::filter::LowPass;
use super::{
    central_difference, check_finite, PreprocessError, MIN_SAMPLES_OUT, UNIFORM_TOLERANCE,
};

/// Options of the IDIM-LS preprocessing (EMPS benchmark, Janot, Gautier, Brunot 2019).
/// `Default` is the documented EMPS practice: 4th order, automatic cutoff, decimation and trim.
#[derive(Debug, Clone, PartialEq)]
pub struct IdimOptions {
    /// Butterworth order, 1 to [`MAX_ORDER`](super::MAX_ORDER); default 4.
    pub order: usize,
    /// Cutoff (-3 dB of one pass, -6 dB of the forward-backward pair), Hz.
    /// `None`: min(100 Hz, 0.2 fs).
    pub cutoff_hz: Option<f64>,
    /// Keep every `decimate`-th sample. `None`: max(1, floor(1.01 fs / (2 cutoff))), i.e. the
    /// Nyquist frequency of the decimated record is the cutoff (5 at 1 kHz and 100 Hz; the 1 %
    /// allowance makes a clock slightly slow, like EMPS's 999.976 Hz, still give 5).
    pub decimate: Option<usize>,
    /// Edge dropped at each end, s, rounded to the nearest sample. `None`: 10 / cutoff (ten
    /// periods of the cutoff; 0.1 s at 100 Hz), at least 5 samples.
    pub trim_s: Option<f64>,
    /// The recorded force u_k was held over [t_k, t_k+1) (a zero-order hold, as a digital
    /// controller applies it). The acceleration by central differences of central differences
    /// then sees `(u[k-2] + 3 u[k-1] + 3 u[k] + u[k+1]) / 8`, not u_k (exactly so for a pure
    /// inertia), so u is replaced by that average before filtering. Without it the force leads
    /// the acceleration by half a sample. Default false (the EMPS benchmark's practice).
    pub held_force: bool,
}

impl Default for IdimOptions {
    fn default() -> Self {
        Self {
            order: 4,
            cutoff_hz: None,
            decimate: None,
            trim_s: None,
            held_force: false,
        }
    }
}

/// What [`idim`] did, with every automatic choice resolved (serialises with these names).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdimReport {
    /// Butterworth order.
    pub order: usize,
    /// Cutoff, Hz.
    pub cutoff_hz: f64,
    /// Sample rate of the input, 1 / median time step, Hz.
    pub sample_rate_hz: f64,
    /// Decimation factor.
    pub decimate: usize,
    /// Requested edge at each end, s.
    pub trim_s: f64,
    /// Input samples dropped at each end (at least; the decimation may drop a few more at the end).
    pub trimmed_samples_each_end: usize,
    /// Samples in the input record.
    pub samples_in: usize,
    /// Samples in the prepared record.
    pub samples_out: usize,
    /// `"butterworth forward-backward (zero phase)"`.
    pub filter: String,
    /// `"central differences"`.
    pub derivative: String,
    /// `"as recorded"`, or `"held: (u[k-2] + 3 u[k-1] + 3 u[k] + u[k+1]) / 8"` with
    /// [`IdimOptions::held_force`].
    pub force_alignment: String,
}

/// The preprocessed record, every column at the kept (decimated) sample instants.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// Time, s (the input's, at the kept samples).
    pub t: Vec<f64>,
    /// Filtered position, unit of the input `q` (m or rad).
    pub q: Vec<f64>,
    /// Velocity, unit of `q` per s.
    pub qd: Vec<f64>,
    /// Acceleration, unit of `q` per s^2.
    pub qdd: Vec<f64>,
    /// Filtered force or torque, unit of the input `u`.
    pub u: Vec<f64>,
    /// The further columns, filtered, under their names, in input order.
    pub others: Vec<(String, Vec<f64>)>,
    /// Index in the input record of each kept sample.
    pub index: Vec<usize>,
    /// What was done.
    pub report: IdimReport,
}

/// IDIM-LS preprocessing of a measured axis record (EMPS benchmark, Janot, Gautier, Brunot
/// 2019): zero-phase Butterworth low-pass of `q`, `qd` and `qdd` by central differences of the
/// filtered `q`, the same low-pass on `u` and on every column of `others` (parallel filtering),
/// then the edges trimmed and the record decimated; see the [module docs](super).
///
/// `t` in s, uniformly sampled (every step within 1 % of the median step, which sets the
/// sample rate); `q`, `u` and the `others` columns as long as `t`, all finite.
///
/// Errors: columns of different lengths, non-finite values, non-uniform or non-increasing `t`,
/// an order of 0 or above 10, a cutoff not below the Nyquist frequency, `decimate` = 0, a
/// negative `trim_s`, a record too short for the filter or leaving fewer than
/// [`MIN_SAMPLES_OUT`] samples.
pub fn idim(
    t: &[f64],
    q: &[f64],
    u: &[f64],
    others: &[(&str, &[f64])],
    opts: &IdimOptions,
) -> Result<Prepared, PreprocessError> {
    let n = t.len();
    let columns = [("q", q), ("u", u)]
        .into_iter()
        .chain(others.iter().copied());
    for (field, x) in columns.clone() {
        if x.len() != n {
            return Err(PreprocessError::LengthMismatch {
                field: field.to_string(),
                len: x.len(),
                expected: n,
            });
        }
    }
    check_finite("t", t)?;
    for (field, x) in columns {
        check_finite(field, x)?;
    }
    let dt = uniform_step(t)?;
    let fs = 1.0 / dt;

    let cutoff_hz = opts.cutoff_hz.unwrap_or(f64::min(100.0, 0.2 * fs));
    let filter = LowPass::new(opts.order, cutoff_hz, fs)?;
    let decimate = match opts.decimate {
        Some(0) => return Err(PreprocessError::Decimate),
        Some(d) => d,
        None => ((1.01 * fs / (2.0 * cutoff_hz)).floor() as usize).max(1),
    };
    let (trim_s, trimmed) = match opts.trim_s {
        Some(s) if !(s.is_finite() && s >= 0.0) => return Err(PreprocessError::Trim(s)),
        Some(s) => (s, (s * fs).round() as usize),
        None => {
            let s = 10.0 / cutoff_hz;
            (s, ((s * fs).round() as usize).max(5))
        }
    };
    let index = kept_indices(n, trimmed, decimate);
    if index.len() < MIN_SAMPLES_OUT {
        return Err(PreprocessError::TooFewSamples {
            samples_in: n,
            trimmed,
            decimate,
            samples_out: index.len(),
            min: MIN_SAMPLES_OUT,
        });
    }

    let qf = filter.apply("q", q)?;
    let qd = central_difference(&qf, dt);
    let qdd = central_difference(&qd, dt);
    let uf = if opts.held_force {
        filter.apply("u", &held_alignment(u))?
    } else {
        filter.apply("u", u)?
    };
    let pick = |x: &[f64]| index.iter().map(|&k| x[k]).collect::<Vec<f64>>();
    let mut others_out = Vec::with_capacity(others.len());
    for (name, x) in others {
        others_out.push((name.to_string(), pick(&filter.apply(name, x)?)));
    }
    let report = IdimReport {
        order: opts.order,
        cutoff_hz,
        sample_rate_hz: fs,
        decimate,
        trim_s,
        trimmed_samples_each_end: trimmed,
        samples_in: n,
        samples_out: index.len(),
        filter: "butterworth forward-backward (zero phase)".into(),
        derivative: "central differences".into(),
        force_alignment: if opts.held_force {
            "held: (u[k-2] + 3 u[k-1] + 3 u[k] + u[k+1]) / 8".into()
        } else {
            "as recorded".into()
        },
    };
    Ok(Prepared {
        t: pick(t),
        q: pick(&qf),
        qd: pick(&qd),
        qdd: pick(&qdd),
        u: pick(&uf),
        others: others_out,
        index,
        report,
    })
}

/// A force held over each sample period, seen at the sample instants through the acceleration
/// stencil of [`idim`]: with `m q_dd = u` piecewise constant, the second difference
/// `q[j+1] - 2 q[j] + q[j-1]` is `(u[j-1] + u[j]) dt^2 / (2 m)`, and the central difference of
/// central differences is `(D[k-1] + 2 D[k] + D[k+1]) / (4 dt^2)` of those, which gives the
/// weights 1, 3, 3, 1 (/8) on u[k-2..=k+1]. The indices are clamped at the ends (which the trim
/// drops).
fn held_alignment(u: &[f64]) -> Vec<f64> {
    let n = u.len();
    let at = |k: isize| u[k.clamp(0, n as isize - 1) as usize];
    (0..n as isize)
        .map(|k| (at(k - 2) + 3.0 * at(k - 1) + 3.0 * at(k) + at(k + 1)) / 8.0)
        .collect()
}

/// The median time step of `t`, s, after checking that every step is within
/// [`UNIFORM_TOLERANCE`] of it.
fn uniform_step(t: &[f64]) -> Result<f64, PreprocessError> {
    if t.len() < MIN_SAMPLES_OUT {
        return Err(PreprocessError::TooShort {
            field: "t".into(),
            len: t.len(),
            min: MIN_SAMPLES_OUT,
            reason: "the prepared record needs that many".into(),
        });
    }
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let m = sorted.len();
    let median = if m % 2 == 1 {
        sorted[m / 2]
    } else {
        0.5 * (sorted[m / 2 - 1] + sorted[m / 2])
    };
    if median <= 0.0 {
        return Err(PreprocessError::NotIncreasing(median));
    }
    if let Some(index) = steps
        .iter()
        .position(|s| (s - median).abs() > UNIFORM_TOLERANCE * median)
    {
        return Err(PreprocessError::NonUniform {
            index,
            t: t[index],
            step: steps[index],
            median_step: median,
        });
    }
    Ok(median)
}

/// Indices kept: from `trimmed` to `n - 1 - trimmed`, every `decimate`-th.
fn kept_indices(n: usize, trimmed: usize, decimate: usize) -> Vec<usize> {
    if trimmed.saturating_mul(2).saturating_add(1) > n {
        return Vec::new();
    }
    (trimmed..n - trimmed).step_by(decimate).collect()
}

//! Residual statistics: autocorrelation with its confidence band and the Ljung-Box test
//! (whiteness), the integrated autocorrelation time and the effective sample size it implies,
//! and the residual's mean per bin of a regressor (crank angle, speed, sign of v_B, iq) with a
//! one-way analysis-of-variance F test on the effective sample size.

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor};

/// Normalised autocorrelation r_k, k = 1..=max_lag, of the mean-removed series.
pub fn autocorrelation(x: &[f64], max_lag: usize) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let lags = Lags::new(x);
    (1..=max_lag.min(n - 1)).map(|k| lags.at(k)).collect()
}

/// The mean-removed series and its energy, for autocorrelations lag by lag.
struct Lags {
    d: Vec<f64>,
    c0: f64,
}

impl Lags {
    fn new(x: &[f64]) -> Self {
        let mean = x.iter().sum::<f64>() / x.len().max(1) as f64;
        let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
        let c0 = d.iter().map(|v| v * v).sum();
        Lags { d, c0 }
    }

    /// r_k (0 for a constant series).
    fn at(&self, k: usize) -> f64 {
        let n = self.d.len();
        if self.c0 > 0.0 {
            self.d[..n - k]
                .iter()
                .zip(&self.d[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / self.c0
        } else {
            0.0
        }
    }
}

/// Integrated autocorrelation time `tau = 1 + 2 sum_k r_k` with Sokal's automatic window (the
/// smallest M with M >= 5 tau(M)), at least 1 and at most n / 4: white noise gives 1, a
/// residual smoothed over m samples about m. The lags are computed only up to the window.
pub fn autocorrelation_time(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 8 {
        return 1.0;
    }
    let lags = Lags::new(x);
    let mut tau = 1.0;
    for m in 1..=n / 4 {
        tau += 2.0 * lags.at(m);
        if m as f64 >= 5.0 * tau {
            break;
        }
    }
    tau.clamp(1.0, n as f64 / 4.0)
}

/// Effective number of independent samples of a residual: n / tau.
pub fn effective_samples(x: &[f64]) -> f64 {
    x.len() as f64 / autocorrelation_time(x)
}

/// Delta BIC of a model with sum of squares `sse_new` and `dk` more parameters against one
/// with `sse_old`, on `n_eff` effective samples: `n_eff ln(sse_new / sse_old) + dk ln(n_eff)`
/// (negative: the new model pays; below -10 is "very strong" on Kass and Raftery's scale).
pub fn delta_bic(sse_old: f64, sse_new: f64, dk: f64, n_eff: f64) -> f64 {
    let ratio = sse_new / sse_old;
    if ratio > 0.0 && ratio.is_finite() {
        n_eff * ratio.ln() + dk * n_eff.ln()
    } else if ratio == 0.0 {
        f64::NEG_INFINITY
    } else {
        f64::INFINITY
    }
}

/// The whiteness test of a residual.
#[derive(Debug, Clone, Serialize)]
pub struct Whiteness {
    /// Lags tested, 1..=lags.
    pub lags: usize,
    /// r_k at each lag.
    pub autocorrelation: Vec<f64>,
    /// The 99 % band of white noise, +-2.576 / sqrt(n).
    pub band: f64,
    /// Lags outside the band.
    pub outside: usize,
    /// Ljung-Box statistic Q = n (n + 2) sum r_k^2 / (n - k).
    pub ljung_box_q: f64,
    /// Its p-value against chi-square with `lags` degrees of freedom.
    pub p_value: f64,
    /// True when white at the 1 % level (p >= 0.01).
    pub white: bool,
    /// Integrated autocorrelation time, samples.
    pub autocorrelation_time: f64,
}

/// Whiteness test over `lags` lags (at most n / 4).
pub fn whiteness(x: &[f64], lags: usize) -> Whiteness {
    let n = x.len();
    let lags = lags.min(n / 4).max(1);
    let r = autocorrelation(x, lags);
    let nf = n as f64;
    let band = 2.576 / nf.sqrt();
    let q = nf
        * (nf + 2.0)
        * r.iter()
            .enumerate()
            .map(|(k, rk)| rk * rk / (nf - (k + 1) as f64))
            .sum::<f64>();
    let p_value = ChiSquared::new(lags as f64)
        .map(|d| 1.0 - d.cdf(q))
        .unwrap_or(f64::NAN);
    Whiteness {
        lags,
        outside: r.iter().filter(|v| v.abs() > band).count(),
        autocorrelation: r,
        band,
        ljung_box_q: q,
        white: p_value >= 0.01,
        p_value,
        autocorrelation_time: autocorrelation_time(x),
    }
}

/// The residual's mean per bin of one regressor.
#[derive(Debug, Clone, Serialize)]
pub struct Binned {
    /// What the bins are of (`crank_angle`, `omega`, `sign_v_b`, `iq`), with its unit.
    pub against: String,
    /// Bin centres, in the regressor's unit.
    pub centres: Vec<f64>,
    /// Mean residual per bin, N m.
    pub mean: Vec<f64>,
    /// Samples per bin.
    pub count: Vec<usize>,
    /// Share of the residual's variance explained by the bin means (correlation ratio eta^2).
    pub eta2: f64,
    /// p-value of the one-way F test with the denominator's degrees of freedom from the
    /// effective sample size (the residual is not white).
    pub p_value: f64,
}

/// Bin `r` by `v` into `edges.len() - 1` bins (values outside go to the end bins) and test
/// whether the bin means differ.
pub fn binned(against: &str, v: &[f64], r: &[f64], edges: &[f64], n_eff: f64) -> Binned {
    let nb = edges.len().saturating_sub(1).max(1);
    let mut sum = vec![0.0; nb];
    let mut count = vec![0usize; nb];
    for (x, e) in v.iter().zip(r) {
        let b = edges[1..nb]
            .iter()
            .take_while(|edge| x >= edge)
            .count()
            .min(nb - 1);
        sum[b] += e;
        count[b] += 1;
    }
    let n: usize = count.iter().sum();
    let grand = r.iter().sum::<f64>() / n.max(1) as f64;
    let mean: Vec<f64> = sum
        .iter()
        .zip(&count)
        .map(|(s, c)| if *c > 0 { s / *c as f64 } else { f64::NAN })
        .collect();
    let total: f64 = r.iter().map(|e| (e - grand).powi(2)).sum();
    let between: f64 = mean
        .iter()
        .zip(&count)
        .filter(|(_, c)| **c > 0)
        .map(|(m, c)| *c as f64 * (m - grand).powi(2))
        .sum();
    let groups = count.iter().filter(|c| **c > 0).count();
    let eta2 = if total > 0.0 { between / total } else { 0.0 };
    let df1 = groups.saturating_sub(1) as f64;
    let df2 = (n_eff - groups as f64).max(1.0);
    let p_value = if df1 >= 1.0 && eta2 < 1.0 {
        let f = (eta2 / df1) / ((1.0 - eta2) / df2);
        FisherSnedecor::new(df1, df2)
            .map(|d| 1.0 - d.cdf(f))
            .unwrap_or(f64::NAN)
    } else if df1 >= 1.0 {
        0.0
    } else {
        1.0
    };
    let centres = edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    Binned {
        against: against.into(),
        centres,
        mean,
        count,
        eta2,
        p_value,
    }
}

/// `n + 1` edges from `lo` to `hi`.
pub fn edges(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect()
}

/// Edges at the quantiles of `v` (bins of equal counts), `n` bins.
pub fn quantile_edges(v: &[f64], n: usize) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return vec![0.0, 1.0];
    }
    let mut e: Vec<f64> = (0..=n).map(|i| s[((s.len() - 1) * i) / n]).collect();
    e.dedup();
    if e.len() < 2 {
        e.push(e[0] + 1.0);
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::gauss;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn white(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| gauss(&mut rng)).collect()
    }

    /// White noise passes the Ljung-Box test at about the nominal rate, and its
    /// autocorrelation time is about 1; a moving average over m samples is not white and has
    /// a time of about m.
    #[test]
    fn whiteness_and_autocorrelation_time() {
        let mut rejected = 0;
        for seed in 0..200 {
            let x = white(1000, seed);
            let w = whiteness(&x, 20);
            if !w.white {
                rejected += 1;
            }
            assert!(
                (w.autocorrelation_time - 1.0).abs() < 0.5,
                "{}",
                w.autocorrelation_time
            );
        }
        // 1 % nominal: 2 of 200 expected; allow sampling spread.
        assert!(rejected <= 8, "{rejected} of 200 white series rejected");
        let x = white(5000, 7);
        let m = 10;
        let ma: Vec<f64> = x
            .windows(m)
            .map(|w| w.iter().sum::<f64>() / m as f64)
            .collect();
        let w = whiteness(&ma, 20);
        assert!(!w.white && w.p_value < 1e-10);
        let tau = autocorrelation_time(&ma);
        assert!((tau / m as f64 - 1.0).abs() < 0.25, "tau {tau}");
    }

    /// A residual that depends on the bin variable is detected; noise is not.
    #[test]
    fn binned_structure() {
        let n = 2000;
        let x = white(n, 3);
        let angle: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.01) % std::f64::consts::TAU)
            .collect();
        let e = edges(0.0, std::f64::consts::TAU, 24);
        let noise = binned("crank_angle", &angle, &x, &e, n as f64);
        assert!(noise.p_value > 0.01, "{}", noise.p_value);
        let structured: Vec<f64> = x
            .iter()
            .zip(&angle)
            .map(|(v, a)| v + 0.5 * (6.0 * a).sin())
            .collect();
        let s = binned("crank_angle", &angle, &structured, &e, n as f64);
        assert!(
            s.p_value < 1e-10 && s.eta2 > 0.05,
            "{} {}",
            s.p_value,
            s.eta2
        );
        assert_eq!(s.count.iter().sum::<usize>(), n);
    }
}

//! The position ripple's period: a scan of the model's residual over ripple frequencies fine
//! enough for the record's travel, then the best few refined on the joint least squares.
//!
//! A ripple `a_c sin(2 pi q / P) + a_s cos(2 pi q / P)` over a travel R covers R / P periods,
//! and a relative period error e shifts its phase by up to e R / P cycles across the record:
//! the in-sample fit as a function of the frequency f = 1 / P has dips of width about 1 / R.
//! A logarithmic grid of periods (the old search, 2.5-4.3 % apart) steps over them once the
//! record spans more than ~20 periods (docs/axis-diagnose-accuracy.md, S1). So:
//!
//! 1. **Scan.** The residual r of the model without the ripple is projected on sin and cos at
//!    frequencies from 1 / hi to 1 / lo, spaced 1 / (4 R) (four per dip): the drop of
//!    r's sum of squares by the 2 x 2 least squares at each (a periodogram in q, the
//!    Lomb-Scargle form, evaluated by a rotating phasor per sample).
//! 2. **Refine.** The [`CANDIDATES`] highest local maxima are refined by golden-section search
//!    of the joint least squares (every column refitted) within one scan step either side, and
//!    the period of least in-sample sum of squares is returned.
//!
//! Deterministic: sequential sums in sample order, ties to the lower frequency.

use super::super::fit::{coefficients, Samples};
use super::ladder::columns;

/// Local maxima of the scan refined on the joint fit.
pub const CANDIDATES: usize = 3;

/// Golden-section iterations per candidate: the bracket, two scan steps (half a dip), shrinks
/// by 0.618 each, to 4.5e-4 of itself, a phase error below 3e-4 cycles across the travel.
const GOLDEN_ITERATIONS: usize = 16;

/// Most frequencies scanned (a bound on the work for a record of very long travel).
const MAX_FREQUENCIES: usize = 20_000;

/// The ripple period (m) that fits best in sample, with the other `effects`, between `lo` =
/// 4 max|dq| (four samples per period at the fastest speed) and `hi` = half the travel; None
/// where the record has no such range or the fits fail.
pub fn best_period(effects: &[&'static str], est: &[Samples]) -> Option<f64> {
    let (mut lo, mut travel) = (0.0_f64, 0.0_f64);
    for e in est {
        let step =
            e.q.windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f64::max);
        lo = lo.max(4.0 * step);
        let (a, b) =
            e.q.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
        travel = travel.max(b - a);
    }
    let hi = 0.5 * travel;
    if !(lo > 0.0 && hi > 2.0 * lo && travel.is_finite()) {
        return None;
    }
    let base = columns(effects, 1.0);
    let (coef, _) = coefficients(est, &base)?;
    let resid: Vec<Vec<f64>> = est.iter().map(|e| e.residual(&base, &coef)).collect();
    let (f_lo, f_hi) = (1.0 / hi, 1.0 / lo);
    let df = (1.0 / (4.0 * travel)).max((f_hi - f_lo) / MAX_FREQUENCIES as f64);
    let count = ((f_hi - f_lo) / df).floor() as usize + 1;
    let gain = scan(est, &resid, f_lo, df, count);
    let mut with: Vec<&'static str> = effects.to_vec();
    with.push("position_ripple");
    let sse_at = |f: f64| coefficients(est, &columns(&with, 1.0 / f)).map(|(_, s)| s);
    let mut best: Option<(f64, f64)> = None;
    for k in peaks(&gain, CANDIDATES) {
        let f0 = f_lo + k as f64 * df;
        let (a, b) = ((f0 - df).max(f_lo), (f0 + df).min(f_hi));
        if let Some((f, sse)) = golden(&sse_at, a, b) {
            if best.is_none_or(|(s, _)| sse < s) {
                best = Some((sse, f));
            }
        }
    }
    best.map(|(_, f)| 1.0 / f)
}

/// The drop of the residual's sum of squares by a sin-cos fit at each frequency
/// `f_lo + k df`, k < `count`.
fn scan(est: &[Samples], resid: &[Vec<f64>], f_lo: f64, df: f64, count: usize) -> Vec<f64> {
    // Per frequency: sums of r s, r c, s s, c c, s c.
    let mut acc = vec![[0.0_f64; 5]; count];
    let tau = std::f64::consts::TAU;
    for (e, r) in est.iter().zip(resid) {
        for (q, r) in e.q.iter().zip(r) {
            let (mut s, mut c) = (tau * f_lo * q).sin_cos();
            let (ws, wc) = (tau * df * q).sin_cos();
            for a in acc.iter_mut() {
                a[0] += r * s;
                a[1] += r * c;
                a[2] += s * s;
                a[3] += c * c;
                a[4] += s * c;
                (s, c) = (s * wc + c * ws, c * wc - s * ws);
            }
        }
    }
    acc.iter()
        .map(|[rs, rc, ss, cc, sc]| {
            let det = ss * cc - sc * sc;
            if det > 1e-12 * (ss * cc).max(f64::MIN_POSITIVE) {
                (cc * rs * rs - 2.0 * sc * rs * rc + ss * rc * rc) / det
            } else {
                0.0
            }
        })
        .collect()
}

/// The indices of the `n` highest local maxima of `v` (ends included), highest first; ties to
/// the lower index.
fn peaks(v: &[f64], n: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..v.len())
        .filter(|&k| {
            let left = k == 0 || v[k] >= v[k - 1];
            let right = k + 1 == v.len() || v[k] > v[k + 1];
            left && right && v[k].is_finite()
        })
        .collect();
    idx.sort_by(|&a, &b| v[b].total_cmp(&v[a]).then(a.cmp(&b)));
    idx.truncate(n);
    idx
}

/// The minimum of `f` on [a, b] by golden-section search: (argument, value); None where `f`
/// fails at the start.
fn golden(f: &impl Fn(f64) -> Option<f64>, a: f64, b: f64) -> Option<(f64, f64)> {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (a, b);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let (mut f1, mut f2) = (f(x1)?, f(x2)?);
    for _ in 0..GOLDEN_ITERATIONS {
        if f1 <= f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - g * (b - a);
            f1 = f(x1).unwrap_or(f64::INFINITY);
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + g * (b - a);
            f2 = f(x2).unwrap_or(f64::INFINITY);
        }
    }
    Some(if f1 <= f2 { (x1, f1) } else { (x2, f2) })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The phasor scan gives the 2 x 2 least-squares drop computed directly, and the peak is at
    /// the frequency of a sinusoid in q.
    #[test]
    fn the_scan_is_the_direct_sin_cos_fit_and_peaks_at_the_ripple() {
        let q: Vec<f64> = (0..3000).map(|k| 0.3 * (k as f64 * 2e-3).sin()).collect();
        let r: Vec<f64> = q
            .iter()
            .map(|q| 0.7 * (std::f64::consts::TAU * q / 0.023 + 0.4).sin())
            .collect();
        let zeros = vec![0.0; q.len()];
        let est = [Samples {
            q: &q,
            qd: &zeros,
            qdd: &zeros,
            u: &r,
        }];
        let (f_lo, df, count) = (5.0, 0.4, 200);
        let gain = scan(&est, std::slice::from_ref(&r), f_lo, df, count);
        for k in [0, 37, 199] {
            let f = f_lo + k as f64 * df;
            let (s, c): (Vec<f64>, Vec<f64>) = q
                .iter()
                .map(|q| (std::f64::consts::TAU * f * q).sin_cos())
                .unzip();
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
            let (ss, cc, sc) = (dot(&s, &s), dot(&c, &c), dot(&s, &c));
            let (rs, rc) = (dot(&r, &s), dot(&r, &c));
            let direct = (cc * rs * rs - 2.0 * sc * rs * rc + ss * rc * rc) / (ss * cc - sc * sc);
            assert!(
                (gain[k] - direct).abs() < 1e-9 * direct.max(1.0),
                "{k}: {} {direct}",
                gain[k]
            );
        }
        let top = peaks(&gain, 1)[0];
        assert!((f_lo + top as f64 * df - 1.0 / 0.023).abs() <= df, "{top}");
    }

    /// Golden-section search finds the minimum of a parabola to the bracket's precision
    /// (0.618^16 = 4.5e-4 of it).
    #[test]
    fn golden_finds_the_minimum() {
        let (x, v) = golden(&|x: f64| Some((x - 0.3).powi(2) + 1.0), 0.0, 1.0).unwrap();
        assert!(
            (x - 0.3).abs() < 4.6e-4 && (v - 1.0).abs() < 3e-7,
            "{x} {v}"
        );
        assert_eq!(peaks(&[1.0, 3.0, 2.0, 2.0, 5.0], 2), vec![4, 1]);
    }
}

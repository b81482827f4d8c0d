//! Is the held-out residual's excess localized in time? The residual is cut into windows; a
//! window is flagged when its RMS exceeds twice the 99th percentile of the estimation
//! residual's window RMS (what the model leaves where it is right), or four times its median
//! when that is lower (a disturbance in the estimation data too). The excess is *localized*
//! when at least three windows are flagged, they cover at most 30 % of the time and carry at
//! least 25 % of the held-out sum of squares. Flagged windows are then compared with the
//! change points of the record's other columns (e.g. the EMPS `pulses`), to say what they
//! coincide with.

use serde::Serialize;

/// A column whose change points fall in the flagged windows.
#[derive(Debug, Clone, Serialize)]
pub struct Coincidence {
    /// The column's name.
    pub column: String,
    /// Changes of the column in the held-out records (runs of changing samples).
    pub changes: usize,
    /// How many of them lie in (or within one window of) a flagged window.
    pub in_flagged: usize,
}

/// The localization test.
#[derive(Debug, Clone, Serialize)]
pub struct Localized {
    /// Window length, s.
    pub window_s: f64,
    /// 99th percentile of the estimation residual's window RMS, N.
    pub reference_rms: f64,
    /// Flagging threshold, N: min(2 x reference, 4 x the estimation windows' median RMS).
    pub threshold_rms: f64,
    /// Held-out windows.
    pub windows: usize,
    /// Flagged windows.
    pub flagged: usize,
    /// Share of the held-out time they cover.
    pub time_fraction: f64,
    /// Share of the held-out sum of squares they carry.
    pub energy_fraction: f64,
    /// Start times of the first flagged windows, s.
    pub first_times: Vec<f64>,
    /// Median spacing of consecutive flagged windows' starts, s (a repeating disturbance).
    pub median_spacing_s: Option<f64>,
    /// The verdict of the test.
    pub localized: bool,
    /// Columns whose changes coincide with the flagged windows (at least half of them).
    pub coincides_with: Vec<Coincidence>,
}

fn window_rms(r: &[f64], w: usize) -> Vec<f64> {
    r.chunks(w)
        .filter(|c| c.len() * 2 >= w)
        .map(|c| (c.iter().map(|v| v * v).sum::<f64>() / c.len() as f64).sqrt())
        .collect()
}

/// Run the test. `est` and `held` are residual series (one per record) sampled every `dt` s;
/// `held_t` the held-out sample times; `others` the held-out records' other columns at the
/// same samples.
pub fn test(
    est: &[Vec<f64>],
    held: &[(Vec<f64>, Vec<f64>)],
    others: &[Vec<(String, Vec<f64>)>],
    dt: f64,
    window_s: f64,
) -> Localized {
    let w = ((window_s / dt).round() as usize).max(2);
    let mut ref_w: Vec<f64> = est.iter().flat_map(|r| window_rms(r, w)).collect();
    ref_w.sort_by(f64::total_cmp);
    let quantile = |q: f64| {
        if ref_w.is_empty() {
            f64::NAN
        } else {
            ref_w[((ref_w.len() - 1) as f64 * q).round() as usize]
        }
    };
    let reference = quantile(0.99);
    // Twice the estimation's 99th percentile, or four times its median when that is lower
    // (a disturbance present in the estimation data too raises the percentile, not the median).
    let threshold = (2.0 * reference).min(4.0 * quantile(0.5));
    let (mut windows, mut flagged, mut sse, mut sse_flag) = (0, 0, 0.0, 0.0);
    let mut starts = Vec::new();
    let mut flagged_spans: Vec<Vec<(f64, f64)>> = Vec::new();
    for (t, r) in held {
        let mut spans = Vec::new();
        for (k, c) in r.chunks(w).enumerate() {
            let s: f64 = c.iter().map(|v| v * v).sum();
            sse += s;
            if c.len() * 2 < w {
                continue;
            }
            windows += 1;
            if (s / c.len() as f64).sqrt() > threshold {
                flagged += 1;
                sse_flag += s;
                let t0 = t[k * w];
                starts.push(t0);
                spans.push((t0, t0 + w as f64 * dt));
            }
        }
        flagged_spans.push(spans);
    }
    let mut gaps: Vec<f64> = starts
        .windows(2)
        .map(|p| p[1] - p[0])
        .filter(|g| *g > 1.5 * w as f64 * dt)
        .collect();
    gaps.sort_by(f64::total_cmp);
    let median_spacing_s = (!gaps.is_empty()).then(|| gaps[gaps.len() / 2]);
    let time_fraction = flagged as f64 / windows.max(1) as f64;
    let energy_fraction = if sse > 0.0 { sse_flag / sse } else { 0.0 };
    let localized = flagged >= 3 && time_fraction <= 0.3 && energy_fraction >= 0.25;
    let margin = w as f64 * dt;
    let mut coincides: Vec<Coincidence> = Vec::new();
    for (rec, cols) in others.iter().enumerate() {
        let (t, _) = &held[rec];
        for (name, v) in cols {
            let scale = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
            // A change is a maximal run of consecutive changing samples (a filtered step
            // changes over several samples), dated at its first.
            let moving: Vec<bool> = (1..v.len())
                .map(|k| (v[k] - v[k - 1]).abs() > 1e-3 * scale.max(f64::MIN_POSITIVE))
                .collect();
            let changes: Vec<f64> = (0..moving.len())
                .filter(|&k| moving[k] && (k == 0 || !moving[k - 1]))
                .map(|k| t[k + 1])
                .collect();
            let inside = changes
                .iter()
                .filter(|tc| {
                    flagged_spans[rec]
                        .iter()
                        .any(|(a, b)| **tc >= a - margin && **tc <= b + margin)
                })
                .count();
            if let Some(c) = coincides.iter_mut().find(|c| &c.column == name) {
                c.changes += changes.len();
                c.in_flagged += inside;
            } else {
                coincides.push(Coincidence {
                    column: name.clone(),
                    changes: changes.len(),
                    in_flagged: inside,
                });
            }
        }
    }
    coincides.retain(|c| c.changes > 0 && 2 * c.in_flagged >= c.changes);
    Localized {
        window_s: w as f64 * dt,
        reference_rms: reference,
        threshold_rms: threshold,
        windows,
        flagged,
        time_fraction,
        energy_fraction,
        first_times: starts.iter().take(10).copied().collect(),
        median_spacing_s,
        localized,
        coincides_with: coincides,
    }
}

//! Data helpers shared by all figures: what is plottable, value extents and the ranges taken
//! from them, runs of plottable points, clipping to a band, thinning, and number formatting.

use std::ops::Range;

/// Values beyond this magnitude are treated like non-finite ones (skipped), so that axis spans
/// and offsets stay finite.
const PLOTTABLE_LIMIT: f64 = 1e300;
/// A line run longer than this is thinned (keeping each bucket's minimum and maximum).
pub(super) const MAX_LINE_POINTS: usize = 4000;
/// [`MAX_LINE_POINTS`] of a narrow layout: a phone-width panel is about 300 px wide, and a
/// bucket's lowest and highest point per pixel column is all it can show.
pub(super) const NARROW_LINE_POINTS: usize = 800;
/// A scatter series longer than this is thinned by a regular stride.
pub(crate) const MAX_SCATTER_POINTS: usize = 10_000;
/// [`MAX_SCATTER_POINTS`] of a narrow layout.
pub(crate) const NARROW_SCATTER_POINTS: usize = 600;

/// A point in data coordinates.
pub(crate) type Point = (f64, f64);

/// Finite and not absurdly large.
pub(crate) fn plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= PLOTTABLE_LIMIT
}

/// The range spanned by some values (empty when none is plottable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Extent {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

impl Extent {
    const EMPTY: Extent = Extent {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
    };

    /// The extent of the plottable values among `values`.
    pub(crate) fn of(values: impl IntoIterator<Item = f64>) -> Extent {
        values
            .into_iter()
            .filter(|v| plottable(*v))
            .fold(Extent::EMPTY, |e, v| Extent {
                lo: e.lo.min(v),
                hi: e.hi.max(v),
            })
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    pub(crate) fn span(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.hi - self.lo
        }
    }

    fn union(self, other: Extent) -> Extent {
        Extent {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// An axis range: the extent widened by `fraction` of its span on each side; `0..1` when
    /// empty, and a small window around a single value.
    pub(crate) fn padded(&self, fraction: f64) -> Range<f64> {
        if self.is_empty() {
            return 0.0..1.0;
        }
        let (lo, hi) = (self.lo, self.hi);
        let span = hi - lo;
        let scale = lo.abs().max(hi.abs());
        if span <= 1e-9 * scale || span == 0.0 {
            let half = (0.05 * scale).max(0.5);
            return (lo - half)..(hi + half);
        }
        (lo - fraction * span)..(hi + fraction * span)
    }
}

/// The vertical extent for a panel: the reference (measured) extent, widened to include the
/// other series but by at most the reference's span on each side. Without a reference, all.
pub(super) fn focus(reference: Extent, others: Extent) -> Extent {
    if reference.is_empty() {
        return others;
    }
    if others.is_empty() {
        return reference;
    }
    let reach = reference
        .span()
        .max(1e-9 * reference.lo.abs().max(reference.hi.abs()));
    let reach = if reach > 0.0 { reach } else { 1.0 };
    let widened = Extent {
        lo: others.lo.max(reference.lo - reach),
        hi: others.hi.min(reference.hi + reach),
    };
    if widened.is_empty() {
        reference
    } else {
        reference.union(widened)
    }
}

/// The runs of consecutive plottable `(t + shift, v)` points; a non-plottable value ends a run.
/// Ragged input is cut to the shorter of `t` and `v`.
pub(super) fn finite_runs(t: &[f64], v: &[f64], shift: f64) -> Vec<Vec<Point>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (&t, &v) in t.iter().zip(v) {
        let x = t + shift;
        if plottable(x) && plottable(v) {
            run.push((x, v));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// Cut a polyline to the horizontal band `y`: the parts inside it, with the crossing points
/// added (plotters would otherwise squash off-range points onto the border).
pub(super) fn clip_to_band(run: &[Point], y: Range<f64>) -> Vec<Vec<Point>> {
    let inside = |p: &Point| p.1 >= y.start && p.1 <= y.end;
    if run.len() == 1 {
        return if inside(&run[0]) {
            vec![run.to_vec()]
        } else {
            Vec::new()
        };
    }
    let mut parts = Vec::new();
    let mut part: Vec<Point> = Vec::new();
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], y.clone()) {
            Some(c) => {
                if !c.starts_at_p || part.is_empty() {
                    if !part.is_empty() {
                        parts.push(std::mem::take(&mut part));
                    }
                    part.push(c.from);
                }
                part.push(c.to);
                if !c.ends_at_q {
                    parts.push(std::mem::take(&mut part));
                }
            }
            None => {
                if !part.is_empty() {
                    parts.push(std::mem::take(&mut part));
                }
            }
        }
    }
    if !part.is_empty() {
        parts.push(part);
    }
    parts
}

/// The part of a segment inside a band.
struct Clipped {
    from: Point,
    to: Point,
    /// `from` is the segment's start (not a crossing).
    starts_at_p: bool,
    /// `to` is the segment's end (not a crossing).
    ends_at_q: bool,
}

/// The part of the segment `p`-`q` inside the band `y`; `None` when it misses the band.
fn clip_segment(p: Point, q: Point, y: Range<f64>) -> Option<Clipped> {
    let dy = q.1 - p.1;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    if dy == 0.0 {
        if p.1 < y.start || p.1 > y.end {
            return None;
        }
    } else {
        let (ta, tb) = ((y.start - p.1) / dy, (y.end - p.1) / dy);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 > t1 {
            return None;
        }
    }
    let at = |t: f64| (p.0 + t * (q.0 - p.0), p.1 + t * dy);
    Some(Clipped {
        from: if t0 == 0.0 { p } else { at(t0) },
        to: if t1 == 1.0 { q } else { at(t1) },
        starts_at_p: t0 == 0.0,
        ends_at_q: t1 == 1.0,
    })
}

/// Thin a long polyline to about `max` points, keeping each bucket's lowest and highest point
/// (in order), so spikes survive.
pub(super) fn thin_line(run: Vec<Point>, max: usize) -> Vec<Point> {
    let buckets = (max / 2).max(1);
    if run.len() <= max {
        return run;
    }
    let size = run.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for chunk in run.chunks(size) {
        let by_y = |a: &&Point, b: &&Point| a.1.total_cmp(&b.1);
        let (Some(lo), Some(hi)) = (chunk.iter().min_by(by_y), chunk.iter().max_by(by_y)) else {
            continue;
        };
        if lo.0 <= hi.0 {
            out.extend([*lo, *hi]);
        } else {
            out.extend([*hi, *lo]);
        }
    }
    out
}

/// Thin a scatter series to at most about `max` points by a regular stride.
pub(crate) fn thin_points(points: Vec<Point>, max: usize) -> Vec<Point> {
    if points.len() <= max {
        return points;
    }
    let stride = points.len().div_ceil(max.max(1));
    points.into_iter().step_by(stride).collect()
}

/// sign(x) log10(1 + |x|): linear near zero, logarithmic for large magnitudes.
pub(super) fn signed_log(x: f64) -> f64 {
    x.signum() * x.abs().ln_1p() / std::f64::consts::LN_10
}

/// Root mean square of the plottable values, if any.
pub(crate) fn rms<'a>(values: impl IntoIterator<Item = &'a f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .filter(|v| plottable(**v))
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (n > 0 && sum.is_finite()).then(|| (sum / n as f64).sqrt())
}

/// A compact human-readable number.
pub(crate) fn format_number(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() || v == 0.0 {
        format!("{v}")
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.2e}")
    } else if a < 10.0 {
        format!("{v:.2}")
    } else if a < 100.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

/// At most `max` characters of `s`, with an ellipsis when cut.
pub(super) fn truncate_chars(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        return s.to_string();
    }
    s.chars().take(max.saturating_sub(1)).collect::<String>() + "…"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_clip_lines_to_the_band() {
        let run = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, 0.5)];
        let parts = clip_to_band(&run, -1.0..1.0);
        assert_eq!(
            parts,
            vec![
                vec![(0.0, 0.0), (0.5, 1.0)],
                vec![(1.5, 1.0), (2.0, 0.0), (3.0, 0.5)]
            ]
        );
        assert!(clip_to_band(&[(0.0, 5.0), (1.0, 6.0)], -1.0..1.0).is_empty());
        assert_eq!(clip_to_band(&[(0.0, 0.0)], -1.0..1.0).len(), 1);
    }

    #[test]
    fn plots_thinning_keeps_extremes() {
        let run: Vec<Point> = (0..100_000)
            .map(|i| (i as f64, if i == 54_321 { 9.0 } else { 0.0 }))
            .collect();
        let thin = thin_line(run, 1000);
        assert!(thin.len() <= 1000);
        assert!(thin.contains(&(54_321.0, 9.0)));
        assert!(thin.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(thin_points(vec![(0.0, 0.0); 50], 20).len(), 17);
    }

    #[test]
    fn plots_helpers() {
        assert_eq!(signed_log(0.0), 0.0);
        assert!((signed_log(-999.0) + 3.0).abs() < 1e-12);
        assert!((signed_log(1e6) - 6.0).abs() < 1e-6);
        assert_eq!(
            finite_runs(&[0.0, 1.0, 2.0, 3.0], &[1.0, f64::NAN, 2.0, 3.0], 1.0).len(),
            2
        );
        assert_eq!(Extent::of([f64::NAN]).padded(0.1), 0.0..1.0);
        assert_eq!(Extent::of([2.0]).padded(0.1), 1.5..2.5);
        let focused = focus(Extent::of([0.0, 1.0]), Extent::of([-0.5, 1e6]));
        assert_eq!((focused.lo, focused.hi), (-0.5, 2.0));
        assert_eq!(format_number(-1.2e6), "-1.20e6");
        assert_eq!(format_number(-350.0), "-350");
        assert_eq!(format_number(-3.0), "-3.00");
        assert_eq!(truncate_chars("abcdef", 4), "abc…");
        assert_eq!(rms([&3.0, &f64::NAN, &4.0]), Some(12.5_f64.sqrt()));
    }
}

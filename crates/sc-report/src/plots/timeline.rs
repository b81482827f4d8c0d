//! Curves against time: the [`Timeline`] placing the held-out pieces end to end, the time
//! panels drawing [`TimeSeries`] on it with piece separators and names, and [`FixedTicks`].

use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use sc_core::diagnose::HoldoutCurves;

use super::series::{
    clip_to_band, finite_runs, focus, plottable, thin_line, Extent, Point, MAX_LINE_POINTS,
    NARROW_LINE_POINTS,
};
use super::style::{fit_text, note_no_data, text_style, tick_label};
use super::{narrow, to_string};

const SEPARATOR_COLOR: RGBColor = RGBColor(150, 150, 150);

/// One curve across the held-out pieces.
pub(crate) struct TimeSeries<'a> {
    pub(crate) style: ShapeStyle,
    /// Per piece (same order as the timeline's pieces): times and values.
    pub(crate) parts: Vec<(&'a [f64], &'a [f64])>,
    /// The vertical range is set by the reference series (the measurement); the others are
    /// clipped when they run far off it (a diverging simulation would flatten everything).
    pub(crate) reference: bool,
}

/// Where each held-out piece sits on the shared time axis: in order, end to end, with a small
/// gap, so that pieces whose own clocks overlap (validation traces all start at 0) do not
/// overlap on the plot. A lone piece keeps its own times.
pub(crate) struct Timeline {
    /// Per piece: the shift added to its times and its placed start and end (`None` when the
    /// piece has no plottable time).
    placed: Vec<Option<Placed>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Placed {
    shift: f64,
    start: f64,
    end: f64,
}

impl Timeline {
    pub(super) fn new(pieces: &[HoldoutCurves]) -> Timeline {
        Timeline::of_extents(
            pieces
                .iter()
                .map(|p| Extent::of(p.t.iter().chain(&p.residual_t).copied()))
                .collect(),
        )
    }

    /// The timeline of pieces spanning `own` (each piece's own time extent), in order.
    pub(crate) fn of_extents(own: Vec<Extent>) -> Timeline {
        let total: f64 = own.iter().filter(|e| !e.is_empty()).map(Extent::span).sum();
        let gap = if total > 0.0 && total.is_finite() {
            0.02 * total
        } else {
            1.0
        };
        let mut cursor: Option<f64> = None;
        let placed = own
            .iter()
            .map(|e| {
                if e.is_empty() {
                    return None;
                }
                let start = cursor.unwrap_or(e.lo);
                let end = start + e.span();
                cursor = Some(end + gap);
                Some(Placed {
                    shift: start - e.lo,
                    start,
                    end,
                })
            })
            .collect();
        Timeline { placed }
    }

    /// The time axis over all placed pieces.
    fn extent(&self) -> Extent {
        Extent::of(self.placed.iter().flatten().flat_map(|p| [p.start, p.end]))
    }

    /// Where to draw the boundaries between consecutive pieces.
    fn separators(&self) -> Vec<f64> {
        let placed: Vec<&Placed> = self.placed.iter().flatten().collect();
        placed
            .windows(2)
            .map(|w| 0.5 * (w[0].end + w[1].start))
            .filter(|x| plottable(*x))
            .collect()
    }

    pub(crate) fn x_desc(&self) -> String {
        if self.placed.iter().flatten().count() > 1 {
            "time (s); held-out pieces placed end to end".to_string()
        } else {
            "time (s)".to_string()
        }
    }

    /// [`Timeline::x_desc`] for an area: shorter in a narrow layout.
    pub(crate) fn x_desc_for<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> String {
        if narrow(area) && self.placed.iter().flatten().count() > 1 {
            "time (s), pieces end to end".to_string()
        } else {
            self.x_desc()
        }
    }
}

/// One panel of curves against time: mesh, piece separators and names (one per piece of the
/// timeline), the series.
pub(super) fn draw_time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    timeline: &Timeline,
    names: &[&str],
    series: &[TimeSeries],
    x_desc: &str,
    y_desc: &str,
) -> Result<(), String> {
    draw_time_panel_ticks(area, timeline, names, series, x_desc, y_desc, false)
}

/// [`draw_time_panel`]; with `clean_zero`, a value tick within round-off of zero is labelled
/// "0.0" (plotters' own labels may print it as "-0.0").
pub(crate) fn draw_time_panel_ticks<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    timeline: &Timeline,
    names: &[&str],
    series: &[TimeSeries],
    x_desc: &str,
    y_desc: &str,
    clean_zero: bool,
) -> Result<(), String> {
    let runs: Vec<Vec<Vec<Point>>> = series.iter().map(|s| series_runs(s, timeline)).collect();
    let y_of = |reference: bool| {
        Extent::of(
            series
                .iter()
                .zip(&runs)
                .filter(|(s, _)| s.reference == reference)
                .flat_map(|(_, r)| r.iter().flatten().map(|p| p.1)),
        )
    };
    let y = focus(y_of(true), y_of(false));
    let y_range = y.padded(0.05);
    let narrow = narrow(area);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_top(26) // room for the piece names
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(timeline.extent().padded(0.0), y_range.clone())
        .map_err(to_string)?;
    let span = y_range.end - y_range.start;
    let snapped = |v: &f64| tick_label(*v, span);
    let (x_desc, y_desc) = if narrow {
        axis_descs(area, &chart, x_desc, y_desc)?
    } else {
        (x_desc.to_string(), y_desc.to_string())
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235));
    if narrow {
        mesh.x_labels(NARROW_X_LABELS).y_labels(NARROW_Y_LABELS);
    }
    if clean_zero {
        mesh.y_label_formatter(&snapped);
    }
    mesh.draw().map_err(to_string)?;
    for x in timeline.separators() {
        let line = [(x, y_range.start), (x, y_range.end)];
        let style = SEPARATOR_COLOR.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(line, 6, 4, style))
            .map_err(to_string)?;
    }
    label_pieces(area, &chart, timeline, names, y_range.end)?;
    for (s, runs) in series.iter().zip(runs) {
        let clipped = runs.iter().flat_map(|r| clip_to_band(r, y_range.clone()));
        for run in clipped {
            if let [point] = run[..] {
                // An isolated sample: a dot, as a one-point line draws nothing.
                let dot = Circle::new(point, 2, s.style.color.filled());
                chart.draw_series([dot]).map_err(to_string)?;
                continue;
            }
            let run = thin_line(
                run,
                if narrow {
                    NARROW_LINE_POINTS
                } else {
                    MAX_LINE_POINTS
                },
            );
            chart
                .draw_series(LineSeries::new(run, s.style))
                .map_err(to_string)?;
        }
    }
    if y.is_empty() {
        note_no_data(&chart.plotting_area().strip_coord_spec())?;
    }
    Ok(())
}

/// Tick labels along each axis of a narrow layout (plotters' default is 10), so that they do
/// not crowd a phone-width panel.
pub(crate) const NARROW_X_LABELS: usize = 4;
pub(crate) const NARROW_Y_LABELS: usize = 5;

/// The axis descriptions of a narrow chart on `area`, each cut to the length of its axis.
pub(crate) fn axis_descs<DB: DrawingBackend, X: Ranged, Y: Ranged>(
    area: &DrawingArea<DB, Shift>,
    chart: &ChartContext<DB, Cartesian2d<X, Y>>,
    x_desc: &str,
    y_desc: &str,
) -> Result<(String, String), String> {
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let style = text_style(17.0);
    let fit = |text: &str, room: i32| -> Result<String, String> {
        Ok(fit_text(area, text, &style, room)?.unwrap_or_default())
    };
    Ok((
        fit(x_desc, xs.end - xs.start)?,
        fit(y_desc, ys.end - ys.start)?,
    ))
}

/// The plottable runs of `series`, placed on the timeline.
fn series_runs(series: &TimeSeries, timeline: &Timeline) -> Vec<Vec<Point>> {
    series
        .parts
        .iter()
        .zip(&timeline.placed)
        .filter_map(|(&(t, v), placed)| placed.map(|p| finite_runs(t, v, p.shift)))
        .flatten()
        .collect()
}

/// Write each piece's name just above the plotting area, at the piece's start, cut to fit
/// before the next piece.
fn label_pieces<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    timeline: &Timeline,
    names: &[&str],
    y_top: f64,
) -> Result<(), String> {
    let placed: Vec<(&str, Placed)> = names
        .iter()
        .zip(&timeline.placed)
        .filter_map(|(name, p)| p.map(|p| (*name, p)))
        .collect();
    let (area_x, area_y) = area.get_base_pixel();
    let plot_right = chart.plotting_area().get_pixel_range().0.end;
    let style = text_style(14.0)
        .color(&RGBColor(80, 80, 80))
        .pos(Pos::new(HPos::Left, VPos::Bottom));
    for (i, (name, p)) in placed.iter().enumerate() {
        let (x0, y0) = chart.backend_coord(&(p.start, y_top));
        let x1 = match placed.get(i + 1) {
            Some((_, next)) => chart.backend_coord(&(next.start, y_top)).0,
            None => plot_right,
        };
        let Some(text) = fit_text(area, name, &style, (x1 - x0 - 8).max(0))? else {
            continue;
        };
        area.draw_text(&text, &style, (x0 - area_x + 2, y0 - area_y - 4))
            .map_err(to_string)?;
    }
    Ok(())
}

/// A linear axis with ticks at given values (plotters' `WithKeyPoints` cannot take a label
/// formatter over `f64`).
pub(crate) struct FixedTicks {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl FixedTicks {
    pub(crate) fn new(range: Range<f64>, ticks: Vec<f64>) -> FixedTicks {
        FixedTicks {
            inner: range.into(),
            ticks,
        }
    }
}

impl Ranged for FixedTicks {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::crank::fixtures::{hostile_curves, sample_curves};

    #[test]
    fn plots_timeline_places_pieces_end_to_end() {
        let curves = sample_curves();
        let timeline = Timeline::new(&curves.holdout);
        let a = timeline.placed[0].unwrap();
        let b = timeline.placed[1].unwrap();
        assert_eq!((a.shift, a.start), (0.0, 8.0));
        assert!(b.start > a.end);
        assert_eq!(b.shift, b.start);
        assert_eq!(timeline.separators().len(), 1);
        assert!(Timeline::new(&hostile_curves().holdout).placed[1].is_none());
    }
}

//! The figures of `sc diagnose --mechanism axis --plots DIR`, drawn from [`AxisCurves`] and the
//! [`AxisReport`] with the machinery of [`crate::plots`] (bundled font, atomic PNG + SVG
//! writing, title and legend strip, time panels, thinning, ranges):
//!
//! - `axis_force`: the measured force against the inertia-only and the final model's
//!   predictions on the held-out records, and the final model's residual, against time;
//! - `axis_velocity`: the velocity from the preprocessing against the final model simulated
//!   open loop from the measured force, and their difference, against time;
//! - `axis_residual_velocity`: the held-out residual of both models against velocity, as
//!   points, with the binned means as lines;
//! - `axis_ladder`: the gain ladder, one row per rung, with its held-out RMS force error (bars,
//!   annotated with the rung's delta BIC) and RMS velocity error (log scale).
//!
//! Held-out records are placed end to end on the time axis. Non-finite values are skipped and
//! a figure without data still gets written, with a "no data" note.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::AxisCurves;

use crate::plots::{
    draw_time_panel_ticks, fit_text, format_number, note_no_data, plottable, rms, text_style,
    thin_points, tick_label, title_and_legend, to_string, widest_text, write_figures, Extent,
    FigureSpec, FixedTicks, Point, Swatch, TimeSeries, Timeline, BASELINE_COLOR, EXTENDED_COLOR,
    MAX_SCATTER_POINTS, MEASURED_COLOR,
};

/// The binned means are drawn darker than the points they summarise.
const BASELINE_MEAN_COLOR: RGBColor = RGBColor(120, 10, 10);
const FINAL_MEAN_COLOR: RGBColor = RGBColor(8, 48, 107);
/// The rungs between the inertia-only one and the final one.
const INTERMEDIATE_COLOR: RGBColor = RGBColor(150, 195, 225);
const ZERO_LINE_COLOR: RGBColor = RGBColor(120, 120, 120);

/// Write the four axis figures into `dir` (created if missing), each as `.png` and `.svg`, and
/// return the paths written, in order.
pub fn write_axis_plots(
    dir: &Path,
    curves: &AxisCurves,
    report: &AxisReport,
) -> Result<Vec<PathBuf>, String> {
    write_summarised(dir, curves, &Summary::of(curves, report))
}

fn write_summarised(
    dir: &Path,
    curves: &AxisCurves,
    summary: &Summary,
) -> Result<Vec<PathBuf>, String> {
    let figures = AxisFigure::ALL.map(|figure| Axis {
        figure,
        curves,
        summary,
    });
    write_figures(dir, &figures)
}

// ---------------------------------------------------------------------------------------------
// What the figures take from the report
// ---------------------------------------------------------------------------------------------

/// The parts of the report the figures draw.
#[derive(Debug, Clone, Default)]
struct Summary {
    /// Per held-out record, its name.
    names: Vec<String>,
    /// The ladder, inertia only first.
    rungs: Vec<RungBar>,
    /// The residual against velocity, binned: inertia only, final.
    binned: [BinnedMeans; 2],
    /// Effects in the final model.
    final_effects: usize,
}

/// One rung of the ladder.
#[derive(Debug, Clone)]
struct RungBar {
    label: String,
    /// Held-out RMS force error, N.
    force_rms: f64,
    /// Held-out RMS simulated-velocity error, m/s (`None`: the simulation failed).
    velocity_rms: Option<f64>,
    /// Held-out delta BIC against the rung above (`None` for the first).
    delta_bic: Option<f64>,
}

/// Mean residual per velocity bin.
#[derive(Debug, Clone, Default)]
struct BinnedMeans {
    centres: Vec<f64>,
    mean: Vec<f64>,
    count: Vec<usize>,
}

impl Summary {
    fn of(curves: &AxisCurves, report: &AxisReport) -> Summary {
        // The held-out records: the validation records, else the tail of each estimation one.
        let (files, tail) = if report.data.validation.is_empty() {
            (&report.data.estimation, true)
        } else {
            (&report.data.validation, false)
        };
        let records = curves.t.len().max(curves.velocity_t.len());
        let names = (0..records)
            .map(|i| match files.get(i) {
                Some(info) => {
                    let name = Path::new(&info.file)
                        .file_name()
                        .map_or_else(|| info.file.clone(), |n| n.to_string_lossy().into());
                    if tail {
                        format!("{name} (held-out tail)")
                    } else {
                        name
                    }
                }
                None => format!("record {}", i + 1),
            })
            .collect();
        let rungs = if report.ladder.is_empty() {
            curves
                .labels
                .iter()
                .zip(&curves.ladder_force_rms)
                .map(|(label, &force_rms)| RungBar {
                    label: label.clone(),
                    force_rms,
                    velocity_rms: None,
                    delta_bic: None,
                })
                .collect()
        } else {
            report
                .ladder
                .iter()
                .map(|r| RungBar {
                    label: match (r.added, r.removed) {
                        (_, Some(gone)) => format!("− {gone}"),
                        (Some(effect), None) => format!("+ {effect}"),
                        (None, None) if r.effects.is_empty() => "inertia only".to_string(),
                        (None, None) => format!("+ {}", r.effects.join(" + ")),
                    },
                    force_rms: r.heldout_rms_force,
                    velocity_rms: r.heldout_rms_velocity,
                    delta_bic: r.delta_bic,
                })
                .collect()
        };
        let binned = report
            .residual
            .versus_velocity
            .each_ref()
            .map(|b| BinnedMeans {
                centres: b.centres.clone(),
                mean: b.mean.clone(),
                count: b.count.clone(),
            });
        Summary {
            names,
            rungs,
            binned,
            final_effects: report.effects.len(),
        }
    }

    /// The names of the first `n` records (placeholders past the known ones).
    fn record_names(&self, n: usize) -> Vec<String> {
        (0..n)
            .map(|i| {
                self.names
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("record {}", i + 1))
            })
            .collect()
    }

    /// How many effects the final model has, for its legend entries.
    fn effects_detail(&self) -> Option<String> {
        Some(match self.final_effects {
            0 => "no effect".to_string(),
            1 => "1 effect".to_string(),
            n => format!("{n} effects"),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------------

/// The figures, in the order they are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AxisFigure {
    Force,
    Velocity,
    ResidualVelocity,
    Ladder,
}

impl AxisFigure {
    const ALL: [AxisFigure; 4] = [
        AxisFigure::Force,
        AxisFigure::Velocity,
        AxisFigure::ResidualVelocity,
        AxisFigure::Ladder,
    ];
}

/// One axis figure with its data.
struct Axis<'a> {
    figure: AxisFigure,
    curves: &'a AxisCurves,
    summary: &'a Summary,
}

impl FigureSpec for Axis<'_> {
    fn stem(&self) -> &'static str {
        match self.figure {
            AxisFigure::Force => "axis_force",
            AxisFigure::Velocity => "axis_velocity",
            AxisFigure::ResidualVelocity => "axis_residual_velocity",
            AxisFigure::Ladder => "axis_ladder",
        }
    }

    /// The ladder grows taller with the rungs.
    fn size(&self) -> (u32, u32) {
        match self.figure {
            AxisFigure::Force | AxisFigure::Velocity => (1200, 800),
            AxisFigure::ResidualVelocity => (1100, 700),
            AxisFigure::Ladder => {
                let rows = u32::try_from(self.summary.rungs.len()).unwrap_or(u32::MAX);
                (
                    1200,
                    rows.saturating_mul(64).saturating_add(190).clamp(480, 4000),
                )
            }
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        match self.figure {
            AxisFigure::Force => draw_force(root, self.curves, self.summary),
            AxisFigure::Velocity => draw_velocity(root, self.curves, self.summary),
            AxisFigure::ResidualVelocity => draw_residual_velocity(root, self.curves, self.summary),
            AxisFigure::Ladder => draw_ladder(root, &self.summary.rungs),
        }
    }
}

/// Record `i` of `v`, empty when missing.
fn record(v: &[Vec<f64>], i: usize) -> &[f64] {
    v.get(i).map_or(&[], Vec::as_slice)
}

/// The timeline of `n` records with times `t`.
fn timeline_of(t: &[Vec<f64>], n: usize) -> Timeline {
    Timeline::of_extents(
        (0..n)
            .map(|i| Extent::of(record(t, i).iter().copied()))
            .collect(),
    )
}

/// One curve over all `n` records: times `t`, values `v`.
fn series<'a>(
    t: &'a [Vec<f64>],
    v: &'a [Vec<f64>],
    n: usize,
    style: ShapeStyle,
    reference: bool,
) -> TimeSeries<'a> {
    TimeSeries {
        style,
        parts: (0..n).map(|i| (record(t, i), record(v, i))).collect(),
        reference,
    }
}

/// "RMS error x unit" of the plottable values, if any.
fn rms_detail<'a>(values: impl IntoIterator<Item = &'a f64>, unit: &str) -> Option<String> {
    rms(values).map(|r| format!("RMS error {} {unit}", compact(r)))
}

/// A value for a label: three significant digits without exponent in the usual ranges
/// (0.00490, 4.09, 38.9), else [`format_number`].
fn compact(v: f64) -> String {
    if (1e-4..1e5).contains(&v.abs()) {
        let s = significant(v.abs(), 3);
        if v < 0.0 {
            format!("-{s}")
        } else {
            s
        }
    } else {
        format_number(v)
    }
}

/// A legend entry: "what (detail, detail)", or just "what".
fn legend_name(what: &str, details: &[Option<String>]) -> String {
    let details: Vec<&str> = details.iter().flatten().map(String::as_str).collect();
    if details.is_empty() {
        what.to_string()
    } else {
        format!("{what} ({})", details.join(", "))
    }
}

/// `axis_force`: measured and predicted force (top), the final residual (bottom), against time.
fn draw_force<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &AxisCurves,
    summary: &Summary,
) -> Result<(), String> {
    let baseline_name = legend_name(
        "inertia only",
        &[rms_detail(curves.residual_baseline.iter().flatten(), "N")],
    );
    let final_name = legend_name(
        "final model",
        &[
            summary.effects_detail(),
            rms_detail(curves.residual_final.iter().flatten(), "N"),
        ],
    );
    let body = title_and_legend(
        root,
        "Held-out force: measured vs predicted by the inertia-only and the final model",
        &[
            ("measured (preprocessed)", Swatch::Line(MEASURED_COLOR)),
            (&baseline_name, Swatch::Line(BASELINE_COLOR)),
            (&final_name, Swatch::Line(EXTENDED_COLOR)),
        ],
    )?;
    let n = curves.t.len();
    let timeline = timeline_of(&curves.t, n);
    let names = summary.record_names(n);
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let x_desc = timeline.x_desc();
    let (top, bottom) = body.split_vertically(body.dim_in_pixel().1 * 3 / 5);
    let t = &curves.t;
    let predicted = [
        series(
            t,
            &curves.predicted_baseline,
            n,
            BASELINE_COLOR.stroke_width(2),
            false,
        ),
        series(
            t,
            &curves.predicted_final,
            n,
            EXTENDED_COLOR.stroke_width(2),
            false,
        ),
        series(t, &curves.force, n, MEASURED_COLOR.stroke_width(1), true),
    ];
    draw_time_panel_ticks(
        &top,
        &timeline,
        &names,
        &predicted,
        &x_desc,
        "force (N)",
        true,
    )?;
    let residual = [series(
        t,
        &curves.residual_final,
        n,
        EXTENDED_COLOR.stroke_width(1),
        false,
    )];
    draw_time_panel_ticks(
        &bottom,
        &timeline,
        &names,
        &residual,
        &x_desc,
        "final model residual (N)",
        true,
    )
}

/// `axis_velocity`: measured and simulated velocity (top), their difference (bottom), against
/// time.
fn draw_velocity<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &AxisCurves,
    summary: &Summary,
) -> Result<(), String> {
    let n = curves.velocity_t.len();
    let error: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            record(&curves.velocity_final, i)
                .iter()
                .zip(record(&curves.velocity, i))
                .map(|(sim, measured)| sim - measured)
                .collect()
        })
        .collect();
    let final_name = legend_name(
        "final model simulated open loop from the measured force",
        &[
            summary.effects_detail(),
            rms_detail(error.iter().flatten(), "m/s"),
        ],
    );
    let body = title_and_legend(
        root,
        "Held-out velocity: from the preprocessing vs simulated by the final model",
        &[
            (
                "velocity from the preprocessing",
                Swatch::Line(MEASURED_COLOR),
            ),
            (&final_name, Swatch::Line(EXTENDED_COLOR)),
        ],
    )?;
    let timeline = timeline_of(&curves.velocity_t, n);
    let names = summary.record_names(n);
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let x_desc = timeline.x_desc();
    let (top, bottom) = body.split_vertically(body.dim_in_pixel().1 * 3 / 5);
    let t = &curves.velocity_t;
    let velocity = [
        series(
            t,
            &curves.velocity_final,
            n,
            EXTENDED_COLOR.stroke_width(2),
            false,
        ),
        series(t, &curves.velocity, n, MEASURED_COLOR.stroke_width(1), true),
    ];
    draw_time_panel_ticks(
        &top,
        &timeline,
        &names,
        &velocity,
        &x_desc,
        "velocity q_d (m/s)",
        true,
    )?;
    let error = [series(t, &error, n, EXTENDED_COLOR.stroke_width(1), false)];
    draw_time_panel_ticks(
        &bottom,
        &timeline,
        &names,
        &error,
        &x_desc,
        "simulated − preprocessed (m/s)",
        true,
    )
}

/// The value of the curve (`t`, `v`) at time `at`: the sample at that time, else linearly
/// interpolated between its neighbours; NaN outside the curve. `t` is ascending.
fn value_at(t: &[f64], v: &[f64], at: f64) -> f64 {
    let n = t.len().min(v.len());
    let (t, v) = (&t[..n], &v[..n]);
    let k = t.partition_point(|x| *x < at);
    if k < n && t[k] == at {
        return v[k];
    }
    if k == 0 || k >= n {
        return f64::NAN;
    }
    let (t0, t1) = (t[k - 1], t[k]);
    let w = (at - t0) / (t1 - t0);
    v[k - 1] + w * (v[k] - v[k - 1])
}

/// The plottable (velocity, residual) points of all records, thinned.
fn residual_points(curves: &AxisCurves, residual: &[Vec<f64>]) -> Vec<Point> {
    let points: Vec<Point> = (0..curves.t.len())
        .flat_map(|i| {
            let (vt, v) = (record(&curves.velocity_t, i), record(&curves.velocity, i));
            record(&curves.t, i)
                .iter()
                .zip(record(residual, i))
                .map(move |(&t, &r)| (value_at(vt, v, t), r))
        })
        .filter(|(q_d, r)| plottable(*q_d) && plottable(*r))
        .collect();
    thin_points(points, MAX_SCATTER_POINTS)
}

/// The plottable (centre, mean) points of the bins holding samples.
fn binned_line(b: &BinnedMeans) -> Vec<Point> {
    b.centres
        .iter()
        .zip(&b.mean)
        .zip(&b.count)
        .filter(|((c, m), count)| **count > 0 && plottable(**c) && plottable(**m))
        .map(|((c, m), _)| (*c, *m))
        .collect()
}

/// `axis_residual_velocity`: the held-out residual of both models against velocity, as points,
/// with the binned means as lines.
fn draw_residual_velocity<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &AxisCurves,
    summary: &Summary,
) -> Result<(), String> {
    let rms_of = |r: &[Vec<f64>]| rms(r.iter().flatten()).map(|r| format!("RMS {} N", compact(r)));
    let baseline_name = legend_name("inertia only", &[rms_of(&curves.residual_baseline)]);
    let final_name = legend_name("final model", &[rms_of(&curves.residual_final)]);
    let body = title_and_legend(
        root,
        "Held-out force residual vs velocity, with the mean per velocity bin",
        &[
            (&baseline_name, Swatch::Dot(BASELINE_COLOR)),
            (&final_name, Swatch::Dot(EXTENDED_COLOR)),
            (
                "binned mean, inertia only",
                Swatch::Line(BASELINE_MEAN_COLOR),
            ),
            ("binned mean, final", Swatch::Line(FINAL_MEAN_COLOR)),
        ],
    )?;
    let scatter = [
        (
            residual_points(curves, &curves.residual_baseline),
            BASELINE_COLOR,
        ),
        (
            residual_points(curves, &curves.residual_final),
            EXTENDED_COLOR,
        ),
    ];
    let means = [
        (binned_line(&summary.binned[0]), BASELINE_MEAN_COLOR),
        (binned_line(&summary.binned[1]), FINAL_MEAN_COLOR),
    ];
    let all = || scatter.iter().chain(&means).flat_map(|(p, _)| p.iter());
    let x = Extent::of(all().map(|p| p.0));
    let y = Extent::of(all().map(|p| p.1));
    let (x_range, y_range) = (x.padded(0.03), y.padded(0.05));
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), y_range.clone())
        .map_err(to_string)?;
    let (x_span, y_span) = (x_range.end - x_range.start, y_range.end - y_range.start);
    chart
        .configure_mesh()
        .x_desc("velocity q_d (m/s)")
        .y_desc("held-out force residual (N)")
        .x_label_formatter(&|v| tick_label(*v, x_span))
        .y_label_formatter(&|v| tick_label(*v, y_span))
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(to_string)?;
    if x.is_empty() {
        return note_no_data(&chart.plotting_area().strip_coord_spec());
    }
    draw_zero_lines(&mut chart, &x_range, &y_range)?;
    for (points, color) in &scatter {
        let style = color.mix(0.35).filled();
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 2, style)))
            .map_err(to_string)?;
    }
    for (points, color) in &means {
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(3),
            ))
            .map_err(to_string)?;
        chart
            .draw_series(points.iter().map(|&p| {
                EmptyElement::at(p)
                    + Circle::new((0, 0), 5, color.filled())
                    + Circle::new((0, 0), 5, WHITE.stroke_width(1))
            }))
            .map_err(to_string)?;
    }
    Ok(())
}

/// Thin grey lines at x = 0 and y = 0, where inside the ranges.
fn draw_zero_lines<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x: &Range<f64>,
    y: &Range<f64>,
) -> Result<(), String> {
    let style = ZERO_LINE_COLOR.stroke_width(1);
    if x.contains(&0.0) {
        chart
            .draw_series(LineSeries::new([(0.0, y.start), (0.0, y.end)], style))
            .map_err(to_string)?;
    }
    if y.contains(&0.0) {
        chart
            .draw_series(LineSeries::new([(x.start, 0.0), (x.end, 0.0)], style))
            .map_err(to_string)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The ladder
// ---------------------------------------------------------------------------------------------

/// The colour of rung `i` of `n`: inertia only, intermediate, final.
fn rung_color(i: usize, n: usize) -> RGBColor {
    if i == 0 {
        BASELINE_COLOR
    } else if i + 1 == n {
        EXTENDED_COLOR
    } else {
        INTERMEDIATE_COLOR
    }
}

/// "ΔBIC -381.5" (the rung's held-out gain over the rung above; negative pays).
fn delta_bic_text(d: f64) -> String {
    if d.is_finite() && d.abs() < 1e5 {
        format!("ΔBIC {d:.1}")
    } else {
        format!("ΔBIC {}", format_number(d))
    }
}

/// A positive value with `digits` significant digits, without exponent: 0.00490, 0.477, 38.9.
fn significant(v: f64, digits: i32) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let decimals = (digits - 1 - v.log10().floor() as i32).clamp(0, 12);
    format!("{v:.*}", decimals as usize)
}

/// The label of the tick at log10 value `x`: 0.005, 0.01, 2, or 1.00e-300 out of the usual
/// range.
fn log_tick_label(x: f64) -> String {
    let v = 10f64.powf(x);
    if (1e-4..1e5).contains(&v) {
        significant(v, 1)
    } else {
        format_number(v)
    }
}

/// Ticks of a log10 axis spanning `range` (in decades): 1, 2 and 5 times the powers of ten,
/// or only the powers when that would crowd the axis.
fn log_ticks(range: &Range<f64>) -> Vec<f64> {
    if !(range.start.is_finite() && range.end.is_finite()) {
        return Vec::new();
    }
    let (lo, hi) = (range.start.floor() as i32, range.end.ceil() as i32);
    let decades = (lo..=hi).map(f64::from);
    let mantissas: &[f64] = if hi - lo > 4 {
        &[1.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    decades
        .flat_map(|k| mantissas.iter().map(move |m| k + m.log10()))
        .filter(|x| *x >= range.start && *x <= range.end)
        .collect()
}

/// `axis_ladder`: per rung (top to bottom), held-out RMS force error as bars annotated with the
/// delta BIC (left) and held-out RMS velocity error on a log scale (right).
fn draw_ladder<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rungs: &[RungBar],
) -> Result<(), String> {
    let body = title_and_legend(
        root,
        "Gain ladder: held-out errors as effects are added or dropped (ΔBIC vs the rung above)",
        &[
            ("inertia only", Swatch::Block(BASELINE_COLOR)),
            ("intermediate rung", Swatch::Block(INTERMEDIATE_COLOR)),
            ("final model", Swatch::Block(EXTENDED_COLOR)),
        ],
    )?;
    let n = rungs.len();
    let (width, _) = body.dim_in_pixel();
    // The row labels, cut to fit a quarter of the width.
    let max_label_area = width / 4;
    let mut labels = Vec::with_capacity(n);
    for rung in rungs {
        let room = i32::try_from(max_label_area).unwrap_or(i32::MAX) - 20;
        let label = fit_text(&body, &rung.label, &text_style(15.0), room)?;
        labels.push(label.unwrap_or_default());
    }
    let (left, right) = body.split_horizontally(width * 3 / 5);
    let y_range = -0.5..(n.max(1) as f64 - 0.5);
    let y_ticks: Vec<f64> = (0..n).map(|i| i as f64).collect();
    // Row `i` (rung order) sits at y = n - 1 - i, so the first rung is on top.
    let row_y = |i: usize| (n - 1 - i) as f64;
    let row_label = |v: &f64| -> String {
        let row = v.round();
        if row < 0.0 || row >= n as f64 {
            return String::new();
        }
        labels[n - 1 - row as usize].clone()
    };

    // Left: force.
    let force = Extent::of(rungs.iter().map(|r| r.force_rms).chain([0.0]));
    let label_width = widest_text(&left, &labels, &text_style(15.0))?;
    let mut chart = ChartBuilder::on(&left)
        .margin(12)
        .margin_right(20)
        .x_label_area_size(50)
        .y_label_area_size((label_width + 20).clamp(60, max_label_area.max(60)))
        .build_cartesian_2d(
            0.0..force.hi.max(f64::MIN_POSITIVE) * 1.08,
            FixedTicks::new(y_range.clone(), y_ticks.clone()),
        )
        .map_err(to_string)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc("held-out RMS force error (N)")
        .y_label_formatter(&row_label)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(to_string)?;
    if n == 0 {
        note_no_data(&chart.plotting_area().strip_coord_spec())?;
    }
    let plot_right = chart.plotting_area().get_pixel_range().0.end;
    for (i, rung) in rungs.iter().enumerate() {
        let y = row_y(i);
        let drawn = plottable(rung.force_rms);
        let mut text = if drawn {
            format!("{} N", compact(rung.force_rms))
        } else {
            format!("not plottable ({})", format_number(rung.force_rms))
        };
        if let Some(d) = rung.delta_bic {
            text.push_str(&format!("   {}", delta_bic_text(d)));
        }
        let end = if drawn {
            let corners = [(0.0, y - 0.32), (rung.force_rms, y + 0.32)];
            let color = rung_color(i, n);
            chart
                .draw_series([Rectangle::new(corners, color.filled())])
                .map_err(to_string)?;
            rung.force_rms
        } else {
            0.0
        };
        // Past the bar's end when there is room, else inside it, in white.
        let style = text_style(15.0);
        let (w, _) = left.estimate_text_size(&text, &style).map_err(to_string)?;
        let end_px = chart.backend_coord(&(end, y)).0;
        let fits_outside =
            !drawn || end_px + 8 + i32::try_from(w).unwrap_or(i32::MAX / 4) <= plot_right;
        let (style, dx) = if fits_outside {
            (style.pos(Pos::new(HPos::Left, VPos::Center)), 8)
        } else {
            let style = style.color(&WHITE);
            (style.pos(Pos::new(HPos::Right, VPos::Center)), -8)
        };
        chart
            .draw_series([EmptyElement::at((end, y)) + Text::new(text, (dx, 0), style)])
            .map_err(to_string)?;
    }

    // Right: velocity, log scale, as stems from the left edge.
    let logs: Vec<Option<f64>> = rungs
        .iter()
        .map(|r| {
            r.velocity_rms
                .filter(|v| plottable(*v) && *v > 0.0)
                .map(f64::log10)
        })
        .collect();
    let texts: Vec<Option<String>> = logs
        .iter()
        .map(|x| x.map(|x| format!("{} m/s", compact(10f64.powf(x)))))
        .collect();
    let style = text_style(15.0);
    let mut text_width = 0;
    for text in texts.iter().flatten() {
        text_width = text_width.max(right.estimate_text_size(text, &style).map_err(to_string)?.0);
    }
    let extent = Extent::of(logs.iter().flatten().copied());
    let x_range = if extent.is_empty() {
        -3.0..0.0
    } else {
        // Room on the right for the values printed past the points.
        let plot_width = f64::from(right.dim_in_pixel().0.saturating_sub(52).max(1));
        let share = ((f64::from(text_width) + 24.0) / plot_width).min(0.5);
        let lo_pad = (0.08 * extent.span()).max(0.15);
        let hi_pad = ((extent.span() + lo_pad) * share / (1.0 - share)).max(0.1);
        (extent.lo - lo_pad)..(extent.hi + hi_pad)
    };
    let mut chart = ChartBuilder::on(&right)
        .margin(12)
        .margin_right(30)
        .x_label_area_size(50)
        .y_label_area_size(10)
        .build_cartesian_2d(
            FixedTicks::new(x_range.clone(), log_ticks(&x_range)),
            FixedTicks::new(y_range, y_ticks),
        )
        .map_err(to_string)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc("held-out RMS velocity error (m/s, log scale)")
        .x_label_formatter(&|v| log_tick_label(*v))
        .y_label_formatter(&|_| String::new())
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(to_string)?;
    if n == 0 {
        return note_no_data(&chart.plotting_area().strip_coord_spec());
    }
    let plot_right = chart.plotting_area().get_pixel_range().0.end;
    for (i, (rung, text)) in rungs.iter().zip(texts).enumerate() {
        let y = row_y(i);
        let (Some(x), Some(text)) = (logs[i], text) else {
            let text = match rung.velocity_rms {
                None => "simulation failed".to_string(),
                Some(v) => format!("not plottable ({})", format_number(v)),
            };
            let style = style.pos(Pos::new(HPos::Left, VPos::Center));
            chart
                .draw_series(
                    [EmptyElement::at((x_range.start, y)) + Text::new(text, (8, 0), style)],
                )
                .map_err(to_string)?;
            continue;
        };
        let color = rung_color(i, n);
        chart
            .draw_series(LineSeries::new(
                [(x_range.start, y), (x, y)],
                color.stroke_width(4),
            ))
            .map_err(to_string)?;
        chart
            .draw_series([EmptyElement::at((x, y))
                + Circle::new((0, 0), 7, color.filled())
                + Circle::new((0, 0), 7, BLACK.stroke_width(1))])
            .map_err(to_string)?;
        let (w, _) = right.estimate_text_size(&text, &style).map_err(to_string)?;
        let x_px = chart.backend_coord(&(x, y)).0;
        let fits_right = x_px + 14 + i32::try_from(w).unwrap_or(i32::MAX / 4) <= plot_right;
        // Past the point, else above the stem.
        let (anchor, offset) = if fits_right {
            (HPos::Left, (14, 0))
        } else {
            (HPos::Right, (0, -18))
        };
        let style = style.pos(Pos::new(anchor, VPos::Center));
        chart
            .draw_series([EmptyElement::at((x, y)) + Text::new(text, offset, style)])
            .map_err(to_string)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;
    use std::fs;

    use super::*;

    /// Two held-out records (the second's clock overlapping the first's) of a sine velocity
    /// with Coulomb and viscous friction the inertia-only model misses, a few rest gaps and a
    /// pulse train in the final residual; a five-rung ladder.
    fn sample() -> (AxisCurves, Summary) {
        let mut c = AxisCurves::default();
        for (t0, n) in [(0.0, 1500), (0.0, 900)] {
            let vt: Vec<f64> = (0..n).map(|i| t0 + i as f64 * 0.005).collect();
            let v: Vec<f64> = vt
                .iter()
                .map(|t| 0.12 * (2.0 * PI * 0.4 * t).sin())
                .collect();
            let moving: Vec<usize> = (0..n).filter(|&i| v[i].abs() > 0.002).collect();
            let t: Vec<f64> = moving.iter().map(|&i| vt[i]).collect();
            let q_dd = |t: f64| 0.12 * 2.0 * PI * 0.4 * (2.0 * PI * 0.4 * t).cos();
            let friction = |v: f64| 25.0 * v.signum() + 200.0 * v;
            let pulse = |t: f64| if (t % 0.48) < 0.02 { 15.0 } else { 0.0 };
            let force: Vec<f64> = moving
                .iter()
                .map(|&i| 95.0 * q_dd(vt[i]) + friction(v[i]) + pulse(vt[i]))
                .collect();
            let base: Vec<f64> = t.iter().map(|&t| 95.0 * q_dd(t)).collect();
            let fin: Vec<f64> = moving
                .iter()
                .map(|&i| 95.0 * q_dd(vt[i]) + friction(v[i]) + 0.5 * (7.0 * vt[i]).sin())
                .collect();
            c.residual_baseline
                .push(force.iter().zip(&base).map(|(f, p)| f - p).collect());
            c.residual_final
                .push(force.iter().zip(&fin).map(|(f, p)| f - p).collect());
            c.velocity_final.push(
                vt.iter()
                    .zip(&v)
                    .map(|(t, v)| v + 0.004 * t.sin())
                    .collect(),
            );
            c.force.push(force);
            c.predicted_baseline.push(base);
            c.predicted_final.push(fin);
            c.t.push(t);
            c.velocity.push(v);
            c.velocity_t.push(vt);
        }
        let centres: Vec<f64> = (0..12).map(|k| -0.13 + k as f64 * 0.0236).collect();
        let binned = |step: f64| BinnedMeans {
            mean: centres
                .iter()
                .map(|&v| step * v.signum() + 200.0 * v)
                .collect(),
            count: vec![400; 12],
            centres: centres.clone(),
        };
        let rung = |label: &str, force_rms, velocity_rms, delta_bic| RungBar {
            label: label.into(),
            force_rms,
            velocity_rms,
            delta_bic,
        };
        let summary = Summary {
            names: vec!["pulses.csv".into(), "other.csv".into()],
            rungs: vec![
                rung("inertia only", 38.9, Some(0.477), None),
                rung("+ viscous_friction", 10.5, Some(0.0173), Some(-381.5)),
                rung("+ coulomb_friction", 5.44, Some(0.0158), Some(-201.6)),
                rung("+ offset_force", 4.35, Some(0.00645), Some(-65.5)),
                rung("+ asymmetric_friction", 4.09, Some(0.0049), Some(-96.6)),
            ],
            binned: [binned(25.0), binned(0.5)],
            final_effects: 4,
        };
        (c, summary)
    }

    /// Curves and a summary with everything that can go wrong: NaN and inf, absurd values,
    /// ragged and single-sample records, records missing from some curves, a failed simulation.
    fn hostile() -> (AxisCurves, Summary) {
        let nasty = vec![
            1.0,
            f64::NAN,
            f64::INFINITY,
            1e308,
            -1e308,
            2.0,
            f64::NEG_INFINITY,
        ];
        let c = AxisCurves {
            t: vec![
                vec![0.0, 0.1, f64::NAN, 0.3, 0.4, 0.5, 0.6],
                vec![f64::NAN; 3],
                vec![],
            ],
            force: vec![nasty.clone(), vec![1.0]],
            predicted_baseline: vec![vec![1e300, -1e300]],
            predicted_final: vec![],
            velocity_t: vec![vec![0.0, 0.2, 0.1], vec![1.0]],
            velocity: vec![nasty.clone()],
            velocity_final: vec![vec![f64::NAN; 2]],
            residual_baseline: vec![nasty.clone(), vec![3.0]],
            residual_final: vec![vec![5.0]],
            labels: vec!["x".repeat(300)],
            ladder_force_rms: vec![f64::NAN],
        };
        let rung = |force_rms, velocity_rms, delta_bic| RungBar {
            label: "y".repeat(200),
            force_rms,
            velocity_rms,
            delta_bic,
        };
        let summary = Summary {
            names: vec![],
            rungs: vec![
                rung(f64::NAN, None, None),
                rung(f64::INFINITY, Some(0.0), Some(f64::NAN)),
                rung(1e308, Some(-1.0), Some(-1e308)),
                rung(0.0, Some(1e-300), Some(f64::INFINITY)),
                rung(3.0, Some(f64::NAN), Some(2.0)),
            ],
            binned: [
                BinnedMeans {
                    centres: vec![f64::NAN, 1.0],
                    mean: vec![1.0, f64::INFINITY, 3.0],
                    count: vec![0, 5],
                },
                BinnedMeans::default(),
            ],
            final_effects: 0,
        };
        (c, summary)
    }

    const STEMS: [&str; 4] = [
        "axis_force",
        "axis_velocity",
        "axis_residual_velocity",
        "axis_ladder",
    ];

    /// Write the figures into a fresh directory and check all eight files.
    fn check_written(curves: &AxisCurves, summary: &Summary) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("plots");
        let written = write_summarised(&out, curves, summary).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        let expected: Vec<String> = STEMS
            .iter()
            .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
            .collect();
        assert_eq!(names, expected);
        for (path, figure) in written
            .iter()
            .zip(AxisFigure::ALL.iter().flat_map(|f| [*f, *f]))
        {
            let bytes = fs::read(path).unwrap();
            if path.extension().unwrap() == "png" {
                let image = image::load_from_memory(&bytes).unwrap();
                let size = Axis {
                    figure,
                    curves,
                    summary,
                }
                .size();
                assert_eq!((image.width(), image.height()), size, "{}", path.display());
            } else {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.contains("<svg"), "{}", path.display());
                assert!(text.trim_end().ends_with("</svg>"), "{}", path.display());
            }
        }
        assert_eq!(fs::read_dir(&out).unwrap().count(), 8);
        dir
    }

    fn svg(dir: &tempfile::TempDir, stem: &str) -> String {
        fs::read_to_string(dir.path().join("plots").join(format!("{stem}.svg"))).unwrap()
    }

    #[test]
    fn axis_plots_write_eight_valid_files() {
        let (curves, summary) = sample();
        let dir = check_written(&curves, &summary);
        for stem in STEMS {
            assert!(!svg(&dir, stem).contains("no data"), "{stem}");
        }
        let ladder = svg(&dir, "axis_ladder");
        for text in [
            "+ asymmetric_friction",
            "ΔBIC -381.5",
            "38.9 N",
            "0.00490 m/s",
        ] {
            assert!(ladder.contains(text), "{text}");
        }
        assert!(svg(&dir, "axis_force").contains("pulses.csv"));
        assert!(svg(&dir, "axis_velocity").contains("velocity q_d (m/s)"));
        assert!(svg(&dir, "axis_residual_velocity").contains("binned mean, final"));
    }

    #[test]
    fn axis_plots_of_empty_data_say_no_data() {
        let dir = check_written(&AxisCurves::default(), &Summary::default());
        for stem in STEMS {
            assert!(svg(&dir, stem).contains("no data"), "{stem}");
        }
    }

    #[test]
    fn axis_plots_survive_non_finite_and_ragged_data() {
        let (curves, summary) = hostile();
        let dir = check_written(&curves, &summary);
        assert!(svg(&dir, "axis_ladder").contains("simulation failed"));
    }

    #[test]
    fn axis_plots_replace_existing_files() {
        let dir = check_written(&AxisCurves::default(), &Summary::default());
        let (curves, summary) = sample();
        write_summarised(&dir.path().join("plots"), &curves, &summary).unwrap();
        assert_eq!(fs::read_dir(dir.path().join("plots")).unwrap().count(), 8);
        assert!(!svg(&dir, "axis_ladder").contains("no data"));
    }

    #[test]
    fn axis_plots_helpers() {
        let (t, v) = ([0.0, 1.0, 2.0], [10.0, 20.0, 40.0]);
        assert_eq!(value_at(&t, &v, 1.0), 20.0);
        assert_eq!(value_at(&t, &v, 1.5), 30.0);
        assert!(value_at(&t, &v, -1.0).is_nan());
        assert!(value_at(&t, &v, 2.5).is_nan());
        assert!(value_at(&t, &v[..1], 1.0).is_nan());
        assert!(value_at(&[], &[], 0.0).is_nan());
        assert_eq!(significant(0.0049, 3), "0.00490");
        assert_eq!(significant(0.4774, 3), "0.477");
        assert_eq!(significant(38.935, 3), "38.9");
        assert_eq!(significant(0.005, 1), "0.005");
        assert_eq!(significant(1.0, 1), "1");
        let ticks = log_ticks(&(-2.5..-0.2));
        assert_eq!(ticks.len(), 7); // 0.005 0.01 0.02 0.05 0.1 0.2 0.5
        assert_eq!(log_ticks(&(-12.0..3.0)).len(), 16);
        assert!(log_ticks(&(f64::NAN..1.0)).is_empty());
        assert_eq!(delta_bic_text(-381.52), "ΔBIC -381.5");
        assert_eq!(log_tick_label(-2.0), "0.01");
        assert_eq!(log_tick_label(-300.0), "1.00e-300");
        assert_eq!(compact(-0.004904), "-0.00490");
        assert_eq!(compact(2e6), "2.00e6");
        assert_eq!(rung_color(0, 3), BASELINE_COLOR);
        assert_eq!(rung_color(1, 3), INTERMEDIATE_COLOR);
        assert_eq!(rung_color(2, 3), EXTENDED_COLOR);
        let line = binned_line(&hostile().1.binned[0]);
        assert_eq!(line, vec![]);
    }

    /// Render the sample figures (and the empty and hostile sets under `empty/` and `hostile/`)
    /// for a look: `SC_PLOTS_DEMO=/tmp/plots_demo cargo test -p sc-cli axis_plots_demo --
    /// --ignored`.
    #[test]
    #[ignore = "writes sample figures to $SC_PLOTS_DEMO for inspection"]
    fn axis_plots_demo() {
        let dir = std::env::var_os("SC_PLOTS_DEMO").unwrap_or_else(|| "/tmp/plots_demo".into());
        let dir = Path::new(&dir);
        let (curves, summary) = sample();
        assert_eq!(write_summarised(dir, &curves, &summary).unwrap().len(), 8);
        let empty = write_summarised(
            &dir.join("empty"),
            &AxisCurves::default(),
            &Summary::default(),
        );
        assert_eq!(empty.unwrap().len(), 8);
        let (curves, summary) = hostile();
        let hostile = write_summarised(&dir.join("hostile"), &curves, &summary);
        assert_eq!(hostile.unwrap().len(), 8);
    }
}

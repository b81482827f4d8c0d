//! `residual_time` and `residual_angle`: the equation-error residual of baseline and extended
//! against time and against crank angle.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::diagnose::{Curves, HoldoutCurves};

use super::piece_names;
use crate::plots::series::{
    format_number, plottable, rms, thin_points, Extent, Point, MAX_SCATTER_POINTS,
    NARROW_SCATTER_POINTS,
};
use crate::plots::style::{
    angle_label, note_no_data, text_style, title_and_legend, Swatch, BASELINE_COLOR, EXTENDED_COLOR,
};
use crate::plots::timeline::{draw_time_panel, FixedTicks, TimeSeries, Timeline, NARROW_Y_LABELS};
use crate::plots::{narrow, to_string};

/// `residual_time`: baseline and extended residual against time, pieces end to end.
pub(super) fn draw_residual_time<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &Curves,
) -> Result<(), String> {
    let (baseline_name, extended_name) = residual_names(curves);
    let body = title_and_legend(
        root,
        "Equation-error residual on held-out data vs time",
        &[
            (&baseline_name, Swatch::Line(BASELINE_COLOR)),
            (&extended_name, Swatch::Line(EXTENDED_COLOR)),
        ],
    )?;
    let timeline = Timeline::new(&curves.holdout);
    let series = |color: RGBColor, f: fn(&HoldoutCurves) -> &[f64]| TimeSeries {
        style: color.stroke_width(1),
        parts: curves
            .holdout
            .iter()
            .map(|p| (p.residual_t.as_slice(), f(p)))
            .collect(),
        reference: false,
    };
    let series = [
        series(BASELINE_COLOR, |p| &p.residual_baseline),
        series(EXTENDED_COLOR, |p| &p.residual_extended),
    ];
    let x_desc = timeline.x_desc_for(&body);
    draw_time_panel(
        &body,
        &timeline,
        &piece_names(&curves.holdout),
        &series,
        &x_desc,
        "residual torque (N m)",
    )
}

/// `residual_angle`: baseline and extended residual against crank angle, as points.
pub(super) fn draw_residual_angle<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &Curves,
) -> Result<(), String> {
    let (baseline_name, extended_name) = residual_names(curves);
    let body = title_and_legend(
        root,
        "Equation-error residual on held-out data vs crank angle",
        &[
            (&baseline_name, Swatch::Dot(BASELINE_COLOR)),
            (&extended_name, Swatch::Dot(EXTENDED_COLOR)),
        ],
    )?;
    let scatter = |f: fn(&HoldoutCurves) -> &[f64]| -> Vec<Point> {
        let points: Vec<Point> = curves
            .holdout
            .iter()
            .flat_map(|p| p.residual_angle.iter().zip(f(p)))
            .filter(|(a, r)| plottable(**a) && plottable(**r))
            .map(|(a, r)| (a.rem_euclid(TAU), *r))
            .collect();
        let most = if narrow(root) {
            NARROW_SCATTER_POINTS
        } else {
            MAX_SCATTER_POINTS
        };
        thin_points(points, most)
    };
    let baseline = scatter(|p| &p.residual_baseline);
    let extended = scatter(|p| &p.residual_extended);
    let y = Extent::of(baseline.iter().chain(&extended).map(|p| p.1));
    let ticks = vec![0.0, FRAC_PI_2, PI, 3.0 * FRAC_PI_2, TAU];
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(FixedTicks::new(0.0..TAU, ticks), y.padded(0.05))
        .map_err(to_string)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc("crank angle theta mod 2π (rad)")
        .y_desc("residual torque (N m)")
        .x_label_formatter(&|v| angle_label(*v))
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235));
    if narrow(root) {
        mesh.y_labels(NARROW_Y_LABELS);
    }
    mesh.draw().map_err(to_string)?;
    for (points, color) in [(&baseline, BASELINE_COLOR), (&extended, EXTENDED_COLOR)] {
        let style = color.mix(0.45).filled();
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 2, style)))
            .map_err(to_string)?;
    }
    if y.is_empty() {
        note_no_data(&chart.plotting_area().strip_coord_spec())?;
    }
    Ok(())
}

/// Legend names of the two residual series, with their RMS over all pieces.
fn residual_names(curves: &Curves) -> (String, String) {
    let name = |what: &str, residual: fn(&HoldoutCurves) -> &[f64]| {
        let values = curves.holdout.iter().flat_map(residual);
        match rms(values) {
            Some(r) => format!("{what} (RMS {} N m)", format_number(r)),
            None => what.to_string(),
        }
    };
    (
        name("baseline", |p| &p.residual_baseline),
        name("extended", |p| &p.residual_extended),
    )
}

//! `compare`: measured, baseline and extended theta and omega on the held-out pieces.

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::diagnose::{Curves, HoldoutCurves};

use super::piece_names;
use crate::plots::style::{
    title_and_legend, Swatch, BASELINE_COLOR, EXTENDED_COLOR, MEASURED_COLOR,
};
use crate::plots::timeline::{draw_time_panel, TimeSeries, Timeline};

/// `compare`: theta (top) and omega (bottom) against time, pieces end to end.
pub(super) fn draw_compare<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &Curves,
) -> Result<(), String> {
    let body = title_and_legend(
        root,
        "Held-out prediction: measured vs baseline vs extended model",
        &[
            ("measured", Swatch::Line(MEASURED_COLOR)),
            ("baseline", Swatch::Line(BASELINE_COLOR)),
            ("extended", Swatch::Line(EXTENDED_COLOR)),
        ],
    )?;
    let timeline = Timeline::new(&curves.holdout);
    let (top, bottom) = body.split_vertically(body.dim_in_pixel().1 / 2);
    let theta = compare_series(&curves.holdout, |p| {
        [&p.theta_measured, &p.theta_baseline, &p.theta_extended]
    });
    let omega = compare_series(&curves.holdout, |p| {
        [&p.omega_measured, &p.omega_baseline, &p.omega_extended]
    });
    let x_desc = timeline.x_desc_for(&body);
    let names = piece_names(&curves.holdout);
    draw_time_panel(&top, &timeline, &names, &theta, &x_desc, "theta (rad)")?;
    draw_time_panel(&bottom, &timeline, &names, &omega, &x_desc, "omega (rad/s)")
}

/// The measured, baseline and extended curves that `pick` takes from each piece, in drawing
/// order: the thin measured line last, on top.
fn compare_series(
    pieces: &[HoldoutCurves],
    pick: fn(&HoldoutCurves) -> [&[f64]; 3],
) -> Vec<TimeSeries<'_>> {
    let curves = [
        (1, BASELINE_COLOR, 2),
        (2, EXTENDED_COLOR, 2),
        (0, MEASURED_COLOR, 1),
    ];
    curves
        .into_iter()
        .map(|(k, color, width)| TimeSeries {
            style: color.stroke_width(width),
            parts: pieces
                .iter()
                .map(|p| (p.t.as_slice(), pick(p)[k]))
                .collect(),
            reference: k == 0,
        })
        .collect()
}

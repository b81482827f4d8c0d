//! `axis_velocity`: the velocity from the preprocessing against the final model simulated open
//! loop from the measured force, and their difference, against time.

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::axis::diagnose::AxisCurves;

use super::{legend_name, record, rms_detail, series, timeline_of, Summary};
use crate::plots::style::{title_and_legend, Swatch, EXTENDED_COLOR, MEASURED_COLOR};
use crate::plots::timeline::draw_time_panel_ticks;

/// `axis_velocity`: measured and simulated velocity (top), their difference (bottom), against
/// time.
pub(super) fn draw_velocity<DB: DrawingBackend>(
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
    let x_desc = timeline.x_desc_for(&body);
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
        if crate::plots::narrow(&body) {
            "difference (m/s)"
        } else {
            "simulated − preprocessed (m/s)"
        },
        true,
    )
}

//! `axis_force`: the measured force against the inertia-only and the final model's predictions
//! on the held-out records, and the final model's residual, against time.

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::axis::diagnose::AxisCurves;

use super::{legend_name, rms_detail, series, timeline_of, Summary};
use crate::plots::style::{
    title_and_legend, Swatch, BASELINE_COLOR, EXTENDED_COLOR, MEASURED_COLOR,
};
use crate::plots::timeline::draw_time_panel_ticks;

/// `axis_force`: measured and predicted force (top), the final residual (bottom), against time.
pub(super) fn draw_force<DB: DrawingBackend>(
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
    let x_desc = timeline.x_desc_for(&body);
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
        if crate::plots::narrow(&body) {
            "residual (N)"
        } else {
            "final model residual (N)"
        },
        true,
    )
}

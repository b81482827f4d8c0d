//! `axis_closed_loop`: the held-out records in closed loop under the records' controller: the
//! measured tracking error q − q_ref against the final model's simulated q_s − q_ref and their
//! difference q_s − q, the measured force against the final model's closed-loop force and
//! their difference, against time.

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::axis::diagnose::AxisCurves;

use super::{compact, legend_name, record, series, timeline_of, Summary};
use crate::plots::series::rms;
use crate::plots::style::{title_and_legend, Swatch, EXTENDED_COLOR, MEASURED_COLOR};
use crate::plots::timeline::draw_time_panel_ticks;

/// Micrometres per metre: the tracking errors are drawn in µm.
const MICRO: f64 = 1e6;

/// `axis_closed_loop`, four panels against time: measured and simulated tracking error, their
/// difference (the position error, too small to see in the first), measured and simulated
/// force, their difference.
pub(super) fn draw_closed_loop<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &AxisCurves,
    summary: &Summary,
) -> Result<(), String> {
    let n = curves.closed_loop_t.len();
    let micro = |v: &[Vec<f64>]| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| record(v, i).iter().map(|x| x * MICRO).collect())
            .collect()
    };
    let tracking = micro(&curves.closed_loop_tracking);
    let tracking_final = micro(&curves.closed_loop_tracking_final);
    // Simulated minus measured, record by record (a ragged record is cut to the shorter).
    let difference = |simulated: &[Vec<f64>], measured: &[Vec<f64>]| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                record(simulated, i)
                    .iter()
                    .zip(record(measured, i))
                    .map(|(s, m)| s - m)
                    .collect()
            })
            .collect()
    };
    // q_s − q, the difference of the two tracking errors (q_ref cancels).
    let position_error = difference(&tracking_final, &tracking);
    let force_error = difference(&curves.closed_loop_force_final, &curves.closed_loop_force);
    let tracking_rms = rms(tracking.iter().flatten()).map(compact);
    let position_rms = rms(position_error.iter().flatten()).map(compact);
    let force_rms = rms(force_error.iter().flatten()).map(compact);
    let (measured_name, final_name) = if crate::plots::narrow(root) {
        // A phone's legend entry is cut to its width: short names, so that the errors show.
        (
            legend_name(
                "measured",
                &[tracking_rms.map(|r| format!("RMS tracking {r} µm"))],
            ),
            legend_name(
                "simulated",
                &[match (&position_rms, &force_rms) {
                    (Some(p), Some(f)) => Some(format!("RMS error {p} µm, {f} N")),
                    (Some(p), None) => Some(format!("RMS error {p} µm")),
                    (None, Some(f)) => Some(format!("RMS error {f} N")),
                    (None, None) => None,
                }],
            ),
        )
    } else {
        (
            legend_name(
                "measured",
                &[tracking_rms.map(|r| format!("RMS tracking error {r} µm"))],
            ),
            legend_name(
                "final model simulated in closed loop",
                &[
                    summary.effects_detail(),
                    position_rms.map(|r| format!("RMS position error {r} µm")),
                    force_rms.map(|r| format!("RMS force error {r} N")),
                ],
            ),
        )
    };
    let title = if n > 0 {
        "Held-out closed loop: measured vs the final model simulated under the records' controller"
    } else if summary.closed_loop {
        "Held-out records in closed loop (no data: the closed-loop simulation failed)"
    } else {
        "Held-out records in closed loop (no data: no controller given)"
    };
    let body = title_and_legend(
        root,
        title,
        &[
            (&measured_name, Swatch::Line(MEASURED_COLOR)),
            (&final_name, Swatch::Line(EXTENDED_COLOR)),
        ],
    )?;
    let timeline = timeline_of(&curves.closed_loop_t, n);
    let names = summary.record_names(n);
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let x_desc = timeline.x_desc_for(&body);
    let narrow = crate::plots::narrow(&body);
    let height = body.dim_in_pixel().1;
    let (tracking_area, rest) = body.split_vertically(height * 30 / 100);
    let (position_area, rest) = rest.split_vertically(height * 20 / 100);
    let (force_area, force_error_area) = rest.split_vertically(height * 30 / 100);
    let t = &curves.closed_loop_t;
    let tracking_series = [
        series(t, &tracking_final, n, EXTENDED_COLOR.stroke_width(2), false),
        series(t, &tracking, n, MEASURED_COLOR.stroke_width(1), true),
    ];
    draw_time_panel_ticks(
        &tracking_area,
        &timeline,
        &names,
        &tracking_series,
        &x_desc,
        if narrow {
            "q − q_ref (µm)"
        } else {
            "tracking error q − q_ref (µm)"
        },
        true,
    )?;
    let position_error = [series(
        t,
        &position_error,
        n,
        EXTENDED_COLOR.stroke_width(1),
        false,
    )];
    draw_time_panel_ticks(
        &position_area,
        &timeline,
        &names,
        &position_error,
        &x_desc,
        if narrow {
            "q_s − q (µm)"
        } else {
            "simulated − measured q (µm)"
        },
        true,
    )?;
    let force = [
        series(
            t,
            &curves.closed_loop_force_final,
            n,
            EXTENDED_COLOR.stroke_width(2),
            false,
        ),
        series(
            t,
            &curves.closed_loop_force,
            n,
            MEASURED_COLOR.stroke_width(1),
            true,
        ),
    ];
    draw_time_panel_ticks(
        &force_area,
        &timeline,
        &names,
        &force,
        &x_desc,
        "force (N)",
        true,
    )?;
    let force_error = [series(
        t,
        &force_error,
        n,
        EXTENDED_COLOR.stroke_width(1),
        false,
    )];
    draw_time_panel_ticks(
        &force_error_area,
        &timeline,
        &names,
        &force_error,
        &x_desc,
        if narrow {
            "difference (N)"
        } else {
            "simulated − measured force (N)"
        },
        true,
    )
}

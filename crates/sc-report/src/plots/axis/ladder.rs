//! `axis_ladder`: the gain ladder, one row per rung, with its held-out RMS force error (bars,
//! annotated with the rung's delta BIC) and RMS velocity error (log scale).

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{compact, significant, RungBar};
use crate::plots::series::{format_number, plottable, Extent};
use crate::plots::style::{
    fit_text, note_no_data, text_style, title_and_legend, widest_text, Swatch, BASELINE_COLOR,
    EXTENDED_COLOR,
};
use crate::plots::timeline::{FixedTicks, NARROW_X_LABELS};
use crate::plots::{narrow, to_string};

/// The rungs between the inertia-only one and the final one.
const INTERMEDIATE_COLOR: RGBColor = RGBColor(150, 195, 225);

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
pub(super) fn draw_ladder<DB: DrawingBackend>(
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
    let (width, height) = body.dim_in_pixel();
    let narrow = narrow(root);
    // The row labels, cut to fit a quarter of the width (of a narrow layout, two fifths).
    let max_label_area = if narrow { width * 2 / 5 } else { width / 4 };
    let mut labels = Vec::with_capacity(n);
    for rung in rungs {
        let room = i32::try_from(max_label_area).unwrap_or(i32::MAX) - 20;
        let label = fit_text(&body, &rung.label, &text_style(15.0), room)?;
        labels.push(label.unwrap_or_default());
    }
    // Force on the left, velocity on the right; in a narrow layout, one above the other,
    // each with the row labels.
    let (left, right) = if narrow {
        body.split_vertically(height / 2)
    } else {
        body.split_horizontally(width * 3 / 5)
    };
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
    let mut mesh = chart.configure_mesh();
    mesh.disable_y_mesh()
        .x_desc(if narrow {
            "RMS force error (N)"
        } else {
            "held-out RMS force error (N)"
        })
        .y_label_formatter(&row_label)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235));
    if narrow {
        mesh.x_labels(NARROW_X_LABELS);
    }
    mesh.draw().map_err(to_string)?;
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
    let label_area = if narrow {
        (label_width + 20).clamp(60, max_label_area.max(60))
    } else {
        10
    };
    let ticks = log_ticks(&x_range);
    // A narrow axis keeps every other tick when there are many.
    let ticks = if narrow && ticks.len() > 5 {
        ticks.into_iter().step_by(2).collect()
    } else {
        ticks
    };
    let mut chart = ChartBuilder::on(&right)
        .margin(12)
        .margin_right(30)
        .x_label_area_size(50)
        .y_label_area_size(label_area)
        .build_cartesian_2d(
            FixedTicks::new(x_range.clone(), ticks),
            FixedTicks::new(y_range, y_ticks),
        )
        .map_err(to_string)?;
    let no_label = |_: &f64| String::new();
    let y_label: &dyn Fn(&f64) -> String = if narrow { &row_label } else { &no_label };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc(if narrow {
            "velocity error (m/s, log)"
        } else {
            "held-out RMS velocity error (m/s, log scale)"
        })
        .x_label_formatter(&|v| log_tick_label(*v))
        .y_label_formatter(y_label)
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
    use super::*;

    #[test]
    fn axis_plots_ladder_helpers() {
        let ticks = log_ticks(&(-2.5..-0.2));
        assert_eq!(ticks.len(), 7); // 0.005 0.01 0.02 0.05 0.1 0.2 0.5
        assert_eq!(log_ticks(&(-12.0..3.0)).len(), 16);
        assert!(log_ticks(&(f64::NAN..1.0)).is_empty());
        assert_eq!(delta_bic_text(-381.52), "ΔBIC -381.5");
        assert_eq!(log_tick_label(-2.0), "0.01");
        assert_eq!(log_tick_label(-300.0), "1.00e-300");
        assert_eq!(rung_color(0, 3), BASELINE_COLOR);
        assert_eq!(rung_color(1, 3), INTERMEDIATE_COLOR);
        assert_eq!(rung_color(2, 3), EXTENDED_COLOR);
    }
}

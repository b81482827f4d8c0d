//! `gain`: the held-out delta BIC of every candidate effect, as bars.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use sc_core::diagnose::{CandidateBar, Curves};

use crate::plots::series::{format_number, signed_log, truncate_chars, Extent};
use crate::plots::style::{
    fit_text, note_no_data, text_style, title_and_legend, widest_text, Swatch,
};
use crate::plots::timeline::{FixedTicks, NARROW_X_LABELS};
use crate::plots::{narrow, to_string};

const SELECTED_COLOR: RGBColor = RGBColor(44, 160, 44);
const UNSELECTED_COLOR: RGBColor = RGBColor(170, 170, 170);

/// `gain`: one horizontal bar per candidate (catalogue order, top to bottom), on a signed
/// log scale, selected ones highlighted, with the threshold and the zero line.
pub(super) fn draw_gain<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &Curves,
) -> Result<(), String> {
    let threshold_name = format!("threshold (ΔBIC = {})", format_number(curves.threshold));
    let body = title_and_legend(
        root,
        "Held-out gain of each candidate effect",
        &[
            ("selected", Swatch::Block(SELECTED_COLOR)),
            ("not selected", Swatch::Block(UNSELECTED_COLOR)),
            (&threshold_name, Swatch::Dashed(BLACK)),
        ],
    )?;
    let bars = &curves.candidates;
    let n = bars.len();
    let narrow = narrow(root);
    let max_label_width = body.dim_in_pixel().0 * 2 / 5;
    let mut labels = Vec::with_capacity(n);
    for b in bars {
        let label = truncate_chars(&b.label, 40);
        // (Only a narrow layout's label area is too small for 40 characters.)
        let label = if narrow {
            let room = i32::try_from(max_label_width).unwrap_or(i32::MAX) - 20;
            fit_text(&body, &label, &text_style(15.0), room)?.unwrap_or_default()
        } else {
            label
        };
        labels.push(label);
    }
    // The signed log keeps every finite value (even 1e308) in range.
    let threshold = curves
        .threshold
        .is_finite()
        .then(|| signed_log(curves.threshold));
    let x = Extent::of(
        bars.iter()
            .filter(|b| b.delta_bic.is_finite())
            .map(|b| signed_log(b.delta_bic))
            .chain([0.0])
            .chain(threshold),
    );
    let y_range = -0.5..(n.max(1) as f64 - 0.5);
    let y_ticks: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let label_width = widest_text(&body, &labels, &text_style(15.0))?;
    let label_area = (label_width + 20).clamp(60, max_label_width.max(60));
    // Room for the value printed at the end of each bar: a fixed share of the span, or in a
    // narrow layout (where that share is a few pixels) the widest value's width on each side.
    let x_range = if narrow {
        let values: Vec<String> = bars.iter().map(|b| value_text(b.delta_bic)).collect();
        let room = f64::from(widest_text(&body, &values, &text_style(14.0))? + 14);
        let plot = f64::from(body.dim_in_pixel().0.saturating_sub(label_area + 32));
        let bare = x.padded(0.0); // (a window around a lone value)
        let span = bare.end - bare.start;
        let pad = if plot > 2.0 * room + 40.0 {
            room * span / (plot - 2.0 * room)
        } else {
            span
        };
        (bare.start - pad)..(bare.end + pad)
    } else {
        x.padded(0.18)
    };
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_right(20)
        .x_label_area_size(50)
        .y_label_area_size(label_area)
        .build_cartesian_2d(x_range, FixedTicks::new(y_range, y_ticks))
        .map_err(to_string)?;
    let row_label = |v: &f64| -> String {
        let row = v.round();
        if row < 0.0 || row >= n as f64 {
            return String::new();
        }
        labels[n - 1 - row as usize].clone()
    };
    let x_desc = if narrow {
        "held-out ΔBIC (signed log)"
    } else {
        "held-out ΔBIC vs baseline, drawn as sign(x)·log10(1+|x|); negative pays"
    };
    let mut mesh = chart.configure_mesh();
    mesh.disable_y_mesh()
        .x_desc(x_desc)
        .y_label_formatter(&row_label)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235));
    if narrow {
        mesh.x_labels(NARROW_X_LABELS);
    }
    mesh.draw().map_err(to_string)?;
    if n == 0 {
        return note_no_data(&chart.plotting_area().strip_coord_spec());
    }
    let (y0, y1) = (-0.5, n as f64 - 0.5);
    // The threshold goes under the bars and their values.
    if let Some(t) = threshold {
        let style = BLACK.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new([(t, y0), (t, y1)], 8, 6, style))
            .map_err(to_string)?;
    }
    for (i, bar) in bars.iter().enumerate() {
        draw_bar(&mut chart, (n - 1 - i) as f64, bar)?;
    }
    chart
        .draw_series(LineSeries::new(
            [(0.0, y0), (0.0, y1)],
            BLACK.stroke_width(1),
        ))
        .map(|_| ())
        .map_err(to_string)
}

/// One candidate's bar at row `y`, with its value printed past the bar's end.
fn draw_bar<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, FixedTicks>>,
    y: f64,
    bar: &CandidateBar,
) -> Result<(), String> {
    if !bar.delta_bic.is_finite() {
        // At the zero line, towards the wider side of the chart.
        let x_range = chart.x_range();
        let (anchor, dx) = if x_range.end.abs() >= x_range.start.abs() {
            (HPos::Left, 6)
        } else {
            (HPos::Right, -6)
        };
        let style = text_style(14.0).pos(Pos::new(anchor, VPos::Center));
        let text = format!("ΔBIC not finite ({})", bar.delta_bic);
        return chart
            .draw_series([EmptyElement::at((0.0, y)) + Text::new(text, (dx, 0), style)])
            .map(|_| ())
            .map_err(to_string);
    }
    let x = signed_log(bar.delta_bic);
    let color = if bar.selected {
        SELECTED_COLOR
    } else {
        UNSELECTED_COLOR
    };
    let corners = [(0.0, y - 0.35), (x, y + 0.35)];
    chart
        .draw_series([Rectangle::new(corners, color.filled())])
        .map_err(to_string)?;
    if bar.selected {
        chart
            .draw_series([Rectangle::new(corners, BLACK.stroke_width(2))])
            .map_err(to_string)?;
    }
    let (anchor, dx) = if x < 0.0 {
        (HPos::Right, -6)
    } else {
        (HPos::Left, 6)
    };
    let style = text_style(14.0).pos(Pos::new(anchor, VPos::Center));
    let text = value_text(bar.delta_bic);
    chart
        .draw_series([EmptyElement::at((x, y)) + Text::new(text, (dx, 0), style)])
        .map(|_| ())
        .map_err(to_string)
}

/// The value printed past a finite bar's end.
fn value_text(delta_bic: f64) -> String {
    format_number(delta_bic)
}

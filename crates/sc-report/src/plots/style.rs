//! Text and legend styling shared by all figures: the colours of measured, baseline and
//! extended curves, text styles, the title and legend strip with its swatches, the "no data"
//! note, text measuring and fitting, and tick labels.

use std::f64::consts::FRAC_PI_2;

use plotters::coord::Shift;
use plotters::data::float::FloatPrettyPrinter;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{to_string, FONT};

/// Height of the legend strip under each title, px.
const LEGEND_HEIGHT: u32 = 30;

pub(crate) const MEASURED_COLOR: RGBColor = RGBColor(60, 60, 60);
pub(crate) const BASELINE_COLOR: RGBColor = RGBColor(214, 39, 40);
pub(crate) const EXTENDED_COLOR: RGBColor = RGBColor(31, 119, 180);

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Dot(RGBColor),
    Block(RGBColor),
}

pub(crate) fn text_style(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font())
}

/// Draw the title and a one-row legend under it (outside the plotting areas, so it never hides
/// data); return the area left for the charts.
pub(crate) fn title_and_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[(&str, Swatch)],
) -> Result<DrawingArea<DB, Shift>, String> {
    let body = root.titled(title, text_style(24.0)).map_err(to_string)?;
    let (legend, body) = body.split_vertically(LEGEND_HEIGHT);
    draw_legend(&legend, entries)?;
    Ok(body)
}

/// One centred row of swatches and names.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(&str, Swatch)],
) -> Result<(), String> {
    const SWATCH: i32 = 30;
    const SPACING: i32 = 28;
    let style = text_style(16.0).pos(Pos::new(HPos::Left, VPos::Center));
    let mut widths = Vec::with_capacity(entries.len());
    for (name, _) in entries {
        let (w, _) = area.estimate_text_size(name, &style).map_err(to_string)?;
        widths.push(i32::try_from(w).unwrap_or(i32::MAX / 4));
    }
    let total: i32 = widths.iter().map(|w| SWATCH + 6 + w + SPACING).sum::<i32>() - SPACING;
    let (width, height) = area.dim_in_pixel();
    let mut x = ((width as i32 - total) / 2).max(4);
    let y = height as i32 / 2;
    for ((name, swatch), w) in entries.iter().zip(widths) {
        draw_swatch(area, *swatch, x, y, SWATCH)?;
        area.draw_text(name, &style, (x + SWATCH + 6, y))
            .map_err(to_string)?;
        x += SWATCH + 6 + w + SPACING;
    }
    Ok(())
}

fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    x: i32,
    y: i32,
    len: i32,
) -> Result<(), String> {
    let line = |color: RGBColor, from: i32, to: i32| {
        PathElement::new(vec![(from, y), (to, y)], color.stroke_width(3))
    };
    match swatch {
        Swatch::Line(color) => area.draw(&line(color, x, x + len)),
        Swatch::Dashed(color) => {
            (0..3).try_for_each(|k| area.draw(&line(color, x + 12 * k, x + 12 * k + 7)))
        }
        Swatch::Dot(color) => area.draw(&Circle::new((x + len / 2, y), 5, color.filled())),
        Swatch::Block(color) => area.draw(&Rectangle::new(
            [(x + 3, y - 8), (x + len - 3, y + 8)],
            color.filled(),
        )),
    }
    .map_err(to_string)
}

/// Write "no data" in the middle of a plotting area.
pub(crate) fn note_no_data<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let style = text_style(28.0)
        .color(&RGBColor(120, 120, 120))
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw_text("no data", &style, (w as i32 / 2, h as i32 / 2))
        .map_err(to_string)
}

/// The widest of `texts` in px.
pub(crate) fn widest_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    texts: &[String],
    style: &TextStyle,
) -> Result<u32, String> {
    let mut widest = 0;
    for text in texts {
        let (w, _) = area.estimate_text_size(text, style).map_err(to_string)?;
        widest = widest.max(w);
    }
    Ok(widest)
}

/// `text`, cut (with an ellipsis) to fit `max_width` px; `None` when not even one character
/// fits.
pub(crate) fn fit_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle,
    max_width: i32,
) -> Result<Option<String>, String> {
    let max_width = u32::try_from(max_width).unwrap_or(0);
    let chars: Vec<char> = text.chars().collect();
    for keep in (1..=chars.len()).rev() {
        let candidate = if keep == chars.len() {
            text.to_string()
        } else {
            chars[..keep].iter().collect::<String>() + "…"
        };
        let (w, _) = area
            .estimate_text_size(&candidate, style)
            .map_err(to_string)?;
        if w <= max_width {
            return Ok(Some(candidate));
        }
    }
    Ok(None)
}

/// plotters' own label of an f64 tick (see `RangedCoordf64`), but "0.0" for a value within
/// round-off of zero on an axis spanning `span` (plotters may print it as "-0.0").
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let v = if v.abs() <= 1e-9 * span.abs() { 0.0 } else { v };
    FloatPrettyPrinter {
        allow_scientific: false,
        min_decimal: 1,
        max_decimal: 5,
    }
    .print(v)
}

/// Tick label for a multiple of pi/2.
pub(super) fn angle_label(v: f64) -> String {
    let quarter_turns = (v / FRAC_PI_2).round() as i64;
    match quarter_turns {
        0 => "0".to_string(),
        1 => "π/2".to_string(),
        2 => "π".to_string(),
        3 => "3π/2".to_string(),
        4 => "2π".to_string(),
        _ => format!("{v:.2}"),
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn plots_angle_label() {
        assert_eq!(angle_label(PI), "π");
    }
}

//! Text and legend styling shared by all figures: the colours of measured, baseline and
//! extended curves, text styles, the title and legend strip with its swatches, the "no data"
//! note, text measuring and fitting, and tick labels.

use std::f64::consts::FRAC_PI_2;

use plotters::coord::Shift;
use plotters::data::float::FloatPrettyPrinter;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{narrow, to_string, FONT};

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
/// data); return the area left for the charts. In a narrow layout ([`narrow`]) the page's
/// heading titles the figure, so there is no title, and the legend takes as many rows as its
/// entries need (an entry wider than the figure is cut to fit).
pub(crate) fn title_and_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[(&str, Swatch)],
) -> Result<DrawingArea<DB, Shift>, String> {
    if narrow(root) {
        let rows = legend_rows(root, entries)?;
        let height = u32::try_from(rows.len()).unwrap_or(1) * NARROW_LEGEND_ROW + 8;
        let (legend, body) = root.split_vertically(height);
        for (k, row) in rows.iter().enumerate() {
            let y = 4 + NARROW_LEGEND_ROW as i32 * k as i32 + NARROW_LEGEND_ROW as i32 / 2;
            draw_legend_row(&legend, row, y)?;
        }
        return Ok(body);
    }
    let body = root.titled(title, text_style(24.0)).map_err(to_string)?;
    let (legend, body) = body.split_vertically(LEGEND_HEIGHT);
    let row = legend_entries(&legend, entries, None)?;
    draw_legend_row(&legend, &row, legend.dim_in_pixel().1 as i32 / 2)?;
    Ok(body)
}

/// Height of a legend row in a narrow layout, px.
const NARROW_LEGEND_ROW: u32 = 26;
/// Length of a legend swatch and the gaps after it and between entries, px.
const SWATCH: i32 = 30;
const SWATCH_GAP: i32 = 6;
const ENTRY_GAP: i32 = 28;

/// A legend entry as drawn: its name (cut to fit), swatch and the name's width in px.
struct Entry {
    name: String,
    swatch: Swatch,
    width: i32,
}

fn legend_style() -> TextStyle<'static> {
    text_style(16.0).pos(Pos::new(HPos::Left, VPos::Center))
}

/// The entries measured; with `max_width`, each name cut to fit that width with its swatch.
fn legend_entries<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(&str, Swatch)],
    max_width: Option<i32>,
) -> Result<Vec<Entry>, String> {
    let style = legend_style();
    let mut out = Vec::with_capacity(entries.len());
    for (name, swatch) in entries {
        let name = match max_width {
            Some(room) => {
                fit_text(area, name, &style, room - SWATCH - SWATCH_GAP)?.unwrap_or_default()
            }
            None => name.to_string(),
        };
        let (w, _) = area.estimate_text_size(&name, &style).map_err(to_string)?;
        out.push(Entry {
            name,
            swatch: *swatch,
            width: i32::try_from(w).unwrap_or(i32::MAX / 4),
        });
    }
    Ok(out)
}

/// The entries packed into rows that fit the width of `area`, in order.
fn legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(&str, Swatch)],
) -> Result<Vec<Vec<Entry>>, String> {
    let room = area.dim_in_pixel().0 as i32 - 8;
    let mut rows: Vec<Vec<Entry>> = Vec::new();
    let mut used = 0;
    for entry in legend_entries(area, entries, Some(room))? {
        let w = SWATCH + SWATCH_GAP + entry.width;
        match rows.last_mut() {
            Some(row) if used + ENTRY_GAP + w <= room => {
                used += ENTRY_GAP + w;
                row.push(entry);
            }
            _ => {
                used = w;
                rows.push(vec![entry]);
            }
        }
    }
    if rows.is_empty() {
        rows.push(Vec::new());
    }
    Ok(rows)
}

/// One centred row of swatches and names at height `y` of `area`.
fn draw_legend_row<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    row: &[Entry],
    y: i32,
) -> Result<(), String> {
    let style = legend_style();
    let total: i32 = row
        .iter()
        .map(|e| SWATCH + SWATCH_GAP + e.width + ENTRY_GAP)
        .sum::<i32>()
        - ENTRY_GAP;
    let width = area.dim_in_pixel().0 as i32;
    let mut x = ((width - total) / 2).max(4);
    for e in row {
        draw_swatch(area, e.swatch, x, y, SWATCH)?;
        area.draw_text(&e.name, &style, (x + SWATCH + SWATCH_GAP, y))
            .map_err(to_string)?;
        x += SWATCH + SWATCH_GAP + e.width + ENTRY_GAP;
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

//! The figures of `sc diagnose --plots DIR`, drawn from [`Curves`] with `plotters`:
//!
//! - `compare`: measured, baseline and extended theta and omega on the held-out pieces;
//! - `residual_time`: the equation-error residual of baseline and extended against time;
//! - `residual_angle`: the same residuals against crank angle, as points;
//! - `gain`: the held-out delta BIC of every candidate effect, as bars.
//!
//! Each figure is written as PNG and SVG, each file atomically (rendered to a temporary file in
//! the target directory, then renamed onto the target). Text uses the DejaVu Sans font bundled
//! in `assets/` (registered with plotters' pure-Rust `ab_glyph` renderer), so no system font or
//! fontconfig is needed. Non-finite values are skipped, ragged series are cut to the shorter
//! length, and a figure without data still gets written, with a "no data" note.
//!
//! The machinery (font, atomic writing through [`write_figures`] and [`FigureSpec`], title and
//! legend strip, time panels, thinning, ranges) is shared with the axis figures in
//! `plots_axis`.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::data::float::FloatPrettyPrinter;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;
use sc_core::diagnose::{CandidateBar, Curves, HoldoutCurves};

/// The family name the bundled font is registered under (plotters' default family).
const FONT: &str = "sans-serif";
/// DejaVu Sans, see `assets/DejaVuSans-LICENSE.txt`.
const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Values beyond this magnitude are treated like non-finite ones (skipped), so that axis spans
/// and offsets stay finite.
const PLOTTABLE_LIMIT: f64 = 1e300;
/// A line run longer than this is thinned (keeping each bucket's minimum and maximum).
const MAX_LINE_POINTS: usize = 4000;
/// A scatter series longer than this is thinned by a regular stride.
pub(crate) const MAX_SCATTER_POINTS: usize = 10_000;
/// Height of the legend strip under each title, px.
const LEGEND_HEIGHT: u32 = 30;

pub(crate) const MEASURED_COLOR: RGBColor = RGBColor(60, 60, 60);
pub(crate) const BASELINE_COLOR: RGBColor = RGBColor(214, 39, 40);
pub(crate) const EXTENDED_COLOR: RGBColor = RGBColor(31, 119, 180);
const SELECTED_COLOR: RGBColor = RGBColor(44, 160, 44);
const UNSELECTED_COLOR: RGBColor = RGBColor(170, 170, 170);
const SEPARATOR_COLOR: RGBColor = RGBColor(150, 150, 150);

/// Write the four figures into `dir` (created if missing), each as `.png` and `.svg`, and
/// return the paths written, in order.
pub fn write_plots(dir: &Path, curves: &Curves) -> Result<Vec<PathBuf>, String> {
    write_figures(
        dir,
        &Figure::ALL.map(|figure| SliderFigure { figure, curves }),
    )
}

/// A figure [`write_figures`] can render: its file name, its size and how to draw it on any
/// plotters backend (the background is already white).
pub(crate) trait FigureSpec {
    /// File name without extension.
    fn stem(&self) -> &'static str;
    /// Image size in px.
    fn size(&self) -> (u32, u32);
    /// Draw the figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Write `figures` into `dir` (created if missing), each as `.png` and `.svg`, each file
/// atomically, and return the paths written, in order.
pub(crate) fn write_figures<F: FigureSpec>(
    dir: &Path,
    figures: &[F],
) -> Result<Vec<PathBuf>, String> {
    register_bundled_font()?;
    fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut written = Vec::with_capacity(2 * figures.len());
    for figure in figures {
        for format in [Format::Png, Format::Svg] {
            let path = dir.join(format!("{}.{}", figure.stem(), format.extension()));
            write_atomically(dir, &path, figure, format)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}

/// Register the bundled font with plotters, once per process.
fn register_bundled_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the bundled font DejaVuSans.ttf cannot be read".to_string())
        })
        .clone()
}

// ---------------------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------------------

/// The figures, in the order they are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Figure {
    Compare,
    ResidualTime,
    ResidualAngle,
    Gain,
}

impl Figure {
    const ALL: [Figure; 4] = [
        Figure::Compare,
        Figure::ResidualTime,
        Figure::ResidualAngle,
        Figure::Gain,
    ];

    /// File name without extension.
    fn stem(self) -> &'static str {
        match self {
            Figure::Compare => "compare",
            Figure::ResidualTime => "residual_time",
            Figure::ResidualAngle => "residual_angle",
            Figure::Gain => "gain",
        }
    }

    /// Image size in px. The gain chart grows taller when there are many candidates.
    fn size(self, curves: &Curves) -> (u32, u32) {
        match self {
            Figure::Compare => (1200, 800),
            Figure::ResidualTime | Figure::ResidualAngle => (1000, 600),
            Figure::Gain => {
                let rows = u32::try_from(curves.candidates.len()).unwrap_or(u32::MAX);
                (
                    1000,
                    rows.saturating_mul(26).saturating_add(160).clamp(600, 4000),
                )
            }
        }
    }
}

/// One slider-crank figure with its data.
struct SliderFigure<'a> {
    figure: Figure,
    curves: &'a Curves,
}

impl FigureSpec for SliderFigure<'_> {
    fn stem(&self) -> &'static str {
        self.figure.stem()
    }

    fn size(&self) -> (u32, u32) {
        self.figure.size(self.curves)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_figure(root, self.figure, self.curves)
    }
}

/// The two file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// Render `figure` into a temporary file in `dir`, then rename it onto `target`. On error the
/// temporary file is removed and `target` is untouched.
fn write_atomically<F: FigureSpec>(
    dir: &Path,
    target: &Path,
    figure: &F,
    format: Format,
) -> Result<(), String> {
    let mut builder = tempfile::Builder::new();
    // The extension stays last: the PNG encoder picks the format from it.
    let prefix = format!(".{}.", figure.stem());
    let suffix = format!(".tmp.{}", format.extension());
    builder.prefix(&prefix).suffix(&suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Like a plain `File::create`: 0o666 less the umask (tempfile's default is 0o600).
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    let temp = builder
        .tempfile_in(dir)
        .map_err(|e| format!("cannot create a temporary file in {}: {e}", dir.display()))?
        .into_temp_path();
    match format {
        Format::Png => render_png(&temp, figure)?,
        Format::Svg => render_svg(&temp, figure)?,
    }
    fs::File::open(&temp)
        .and_then(|f| f.sync_all())
        .map_err(|e| format!("cannot sync the temporary file: {e}"))?;
    temp.persist(target)
        .map_err(|e| format!("cannot rename the temporary file onto it: {}", e.error))
}

fn render_png<F: FigureSpec>(path: &Path, figure: &F) -> Result<(), String> {
    let root = BitMapBackend::new(path, figure.size()).into_drawing_area();
    root.fill(&WHITE).map_err(to_string)?;
    figure.draw(&root)?;
    root.present().map_err(to_string)
}

fn render_svg<F: FigureSpec>(path: &Path, figure: &F) -> Result<(), String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size()).into_drawing_area();
        root.fill(&WHITE).map_err(to_string)?;
        figure.draw(&root)?;
        root.present().map_err(to_string)?;
    }
    fs::write(path, svg).map_err(to_string)
}

pub(crate) fn to_string<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

// ---------------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------------

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: Figure,
    curves: &Curves,
) -> Result<(), String> {
    match figure {
        Figure::Compare => draw_compare(root, curves),
        Figure::ResidualTime => draw_residual_time(root, curves),
        Figure::ResidualAngle => draw_residual_angle(root, curves),
        Figure::Gain => draw_gain(root, curves),
    }
}

/// `compare`: theta (top) and omega (bottom) against time, pieces end to end.
fn draw_compare<DB: DrawingBackend>(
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
    let x_desc = timeline.x_desc();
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

/// `residual_time`: baseline and extended residual against time, pieces end to end.
fn draw_residual_time<DB: DrawingBackend>(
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
    let x_desc = timeline.x_desc();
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
fn draw_residual_angle<DB: DrawingBackend>(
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
        thin_points(points, MAX_SCATTER_POINTS)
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
    chart
        .configure_mesh()
        .x_desc("crank angle theta mod 2π (rad)")
        .y_desc("residual torque (N m)")
        .x_label_formatter(&|v| angle_label(*v))
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(to_string)?;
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

/// `gain`: one horizontal bar per candidate (catalogue order, top to bottom), on a signed
/// log scale, selected ones highlighted, with the threshold and the zero line.
fn draw_gain<DB: DrawingBackend>(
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
    let labels: Vec<String> = bars.iter().map(|b| truncate_chars(&b.label, 40)).collect();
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
    let max_label_width = body.dim_in_pixel().0 * 2 / 5;
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_right(20)
        .x_label_area_size(50)
        .y_label_area_size((label_width + 20).clamp(60, max_label_width.max(60)))
        // Room for the value printed at the end of each bar.
        .build_cartesian_2d(x.padded(0.18), FixedTicks::new(y_range, y_ticks))
        .map_err(to_string)?;
    let row_label = |v: &f64| -> String {
        let row = v.round();
        if row < 0.0 || row >= n as f64 {
            return String::new();
        }
        labels[n - 1 - row as usize].clone()
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc("held-out ΔBIC vs baseline, drawn as sign(x)·log10(1+|x|); negative pays")
        .y_label_formatter(&row_label)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(to_string)?;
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
    let text = format_number(bar.delta_bic);
    chart
        .draw_series([EmptyElement::at((x, y)) + Text::new(text, (dx, 0), style)])
        .map(|_| ())
        .map_err(to_string)
}

/// The held-out pieces' names, for the time panels.
fn piece_names(pieces: &[HoldoutCurves]) -> Vec<&str> {
    pieces.iter().map(|p| p.name.as_str()).collect()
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

// ---------------------------------------------------------------------------------------------
// Time panels
// ---------------------------------------------------------------------------------------------

/// One curve across the held-out pieces.
pub(crate) struct TimeSeries<'a> {
    pub(crate) style: ShapeStyle,
    /// Per piece (same order as the timeline's pieces): times and values.
    pub(crate) parts: Vec<(&'a [f64], &'a [f64])>,
    /// The vertical range is set by the reference series (the measurement); the others are
    /// clipped when they run far off it (a diverging simulation would flatten everything).
    pub(crate) reference: bool,
}

/// Where each held-out piece sits on the shared time axis: in order, end to end, with a small
/// gap, so that pieces whose own clocks overlap (validation traces all start at 0) do not
/// overlap on the plot. A lone piece keeps its own times.
pub(crate) struct Timeline {
    /// Per piece: the shift added to its times and its placed start and end (`None` when the
    /// piece has no plottable time).
    placed: Vec<Option<Placed>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Placed {
    shift: f64,
    start: f64,
    end: f64,
}

impl Timeline {
    fn new(pieces: &[HoldoutCurves]) -> Timeline {
        Timeline::of_extents(
            pieces
                .iter()
                .map(|p| Extent::of(p.t.iter().chain(&p.residual_t).copied()))
                .collect(),
        )
    }

    /// The timeline of pieces spanning `own` (each piece's own time extent), in order.
    pub(crate) fn of_extents(own: Vec<Extent>) -> Timeline {
        let total: f64 = own.iter().filter(|e| !e.is_empty()).map(Extent::span).sum();
        let gap = if total > 0.0 && total.is_finite() {
            0.02 * total
        } else {
            1.0
        };
        let mut cursor: Option<f64> = None;
        let placed = own
            .iter()
            .map(|e| {
                if e.is_empty() {
                    return None;
                }
                let start = cursor.unwrap_or(e.lo);
                let end = start + e.span();
                cursor = Some(end + gap);
                Some(Placed {
                    shift: start - e.lo,
                    start,
                    end,
                })
            })
            .collect();
        Timeline { placed }
    }

    /// The time axis over all placed pieces.
    fn extent(&self) -> Extent {
        Extent::of(self.placed.iter().flatten().flat_map(|p| [p.start, p.end]))
    }

    /// Where to draw the boundaries between consecutive pieces.
    fn separators(&self) -> Vec<f64> {
        let placed: Vec<&Placed> = self.placed.iter().flatten().collect();
        placed
            .windows(2)
            .map(|w| 0.5 * (w[0].end + w[1].start))
            .filter(|x| plottable(*x))
            .collect()
    }

    pub(crate) fn x_desc(&self) -> String {
        if self.placed.iter().flatten().count() > 1 {
            "time (s); held-out pieces placed end to end".to_string()
        } else {
            "time (s)".to_string()
        }
    }
}

/// One panel of curves against time: mesh, piece separators and names (one per piece of the
/// timeline), the series.
fn draw_time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    timeline: &Timeline,
    names: &[&str],
    series: &[TimeSeries],
    x_desc: &str,
    y_desc: &str,
) -> Result<(), String> {
    draw_time_panel_ticks(area, timeline, names, series, x_desc, y_desc, false)
}

/// [`draw_time_panel`]; with `clean_zero`, a value tick within round-off of zero is labelled
/// "0.0" (plotters' own labels may print it as "-0.0").
pub(crate) fn draw_time_panel_ticks<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    timeline: &Timeline,
    names: &[&str],
    series: &[TimeSeries],
    x_desc: &str,
    y_desc: &str,
    clean_zero: bool,
) -> Result<(), String> {
    let runs: Vec<Vec<Vec<Point>>> = series.iter().map(|s| series_runs(s, timeline)).collect();
    let y_of = |reference: bool| {
        Extent::of(
            series
                .iter()
                .zip(&runs)
                .filter(|(s, _)| s.reference == reference)
                .flat_map(|(_, r)| r.iter().flatten().map(|p| p.1)),
        )
    };
    let y = focus(y_of(true), y_of(false));
    let y_range = y.padded(0.05);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_top(26) // room for the piece names
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(timeline.extent().padded(0.0), y_range.clone())
        .map_err(to_string)?;
    let span = y_range.end - y_range.start;
    let snapped = |v: &f64| tick_label(*v, span);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235));
    if clean_zero {
        mesh.y_label_formatter(&snapped);
    }
    mesh.draw().map_err(to_string)?;
    for x in timeline.separators() {
        let line = [(x, y_range.start), (x, y_range.end)];
        let style = SEPARATOR_COLOR.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(line, 6, 4, style))
            .map_err(to_string)?;
    }
    label_pieces(area, &chart, timeline, names, y_range.end)?;
    for (s, runs) in series.iter().zip(runs) {
        let clipped = runs.iter().flat_map(|r| clip_to_band(r, y_range.clone()));
        for run in clipped {
            if let [point] = run[..] {
                // An isolated sample: a dot, as a one-point line draws nothing.
                let dot = Circle::new(point, 2, s.style.color.filled());
                chart.draw_series([dot]).map_err(to_string)?;
                continue;
            }
            let run = thin_line(run, MAX_LINE_POINTS);
            chart
                .draw_series(LineSeries::new(run, s.style))
                .map_err(to_string)?;
        }
    }
    if y.is_empty() {
        note_no_data(&chart.plotting_area().strip_coord_spec())?;
    }
    Ok(())
}

/// The plottable runs of `series`, placed on the timeline.
fn series_runs(series: &TimeSeries, timeline: &Timeline) -> Vec<Vec<Point>> {
    series
        .parts
        .iter()
        .zip(&timeline.placed)
        .filter_map(|(&(t, v), placed)| placed.map(|p| finite_runs(t, v, p.shift)))
        .flatten()
        .collect()
}

/// Write each piece's name just above the plotting area, at the piece's start, cut to fit
/// before the next piece.
fn label_pieces<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    timeline: &Timeline,
    names: &[&str],
    y_top: f64,
) -> Result<(), String> {
    let placed: Vec<(&str, Placed)> = names
        .iter()
        .zip(&timeline.placed)
        .filter_map(|(name, p)| p.map(|p| (*name, p)))
        .collect();
    let (area_x, area_y) = area.get_base_pixel();
    let plot_right = chart.plotting_area().get_pixel_range().0.end;
    let style = text_style(14.0)
        .color(&RGBColor(80, 80, 80))
        .pos(Pos::new(HPos::Left, VPos::Bottom));
    for (i, (name, p)) in placed.iter().enumerate() {
        let (x0, y0) = chart.backend_coord(&(p.start, y_top));
        let x1 = match placed.get(i + 1) {
            Some((_, next)) => chart.backend_coord(&(next.start, y_top)).0,
            None => plot_right,
        };
        let Some(text) = fit_text(area, name, &style, (x1 - x0 - 8).max(0))? else {
            continue;
        };
        area.draw_text(&text, &style, (x0 - area_x + 2, y0 - area_y - 4))
            .map_err(to_string)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Shared drawing helpers
// ---------------------------------------------------------------------------------------------

/// A linear axis with ticks at given values (plotters' `WithKeyPoints` cannot take a label
/// formatter over `f64`).
pub(crate) struct FixedTicks {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl FixedTicks {
    pub(crate) fn new(range: Range<f64>, ticks: Vec<f64>) -> FixedTicks {
        FixedTicks {
            inner: range.into(),
            ticks,
        }
    }
}

impl Ranged for FixedTicks {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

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
fn angle_label(v: f64) -> String {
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

// ---------------------------------------------------------------------------------------------
// Data helpers
// ---------------------------------------------------------------------------------------------

/// A point in data coordinates.
pub(crate) type Point = (f64, f64);

/// Finite and not absurdly large.
pub(crate) fn plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= PLOTTABLE_LIMIT
}

/// The range spanned by some values (empty when none is plottable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Extent {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

impl Extent {
    const EMPTY: Extent = Extent {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
    };

    /// The extent of the plottable values among `values`.
    pub(crate) fn of(values: impl IntoIterator<Item = f64>) -> Extent {
        values
            .into_iter()
            .filter(|v| plottable(*v))
            .fold(Extent::EMPTY, |e, v| Extent {
                lo: e.lo.min(v),
                hi: e.hi.max(v),
            })
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    pub(crate) fn span(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.hi - self.lo
        }
    }

    fn union(self, other: Extent) -> Extent {
        Extent {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// An axis range: the extent widened by `fraction` of its span on each side; `0..1` when
    /// empty, and a small window around a single value.
    pub(crate) fn padded(&self, fraction: f64) -> Range<f64> {
        if self.is_empty() {
            return 0.0..1.0;
        }
        let (lo, hi) = (self.lo, self.hi);
        let span = hi - lo;
        let scale = lo.abs().max(hi.abs());
        if span <= 1e-9 * scale || span == 0.0 {
            let half = (0.05 * scale).max(0.5);
            return (lo - half)..(hi + half);
        }
        (lo - fraction * span)..(hi + fraction * span)
    }
}

/// The vertical extent for a panel: the reference (measured) extent, widened to include the
/// other series but by at most the reference's span on each side. Without a reference, all.
fn focus(reference: Extent, others: Extent) -> Extent {
    if reference.is_empty() {
        return others;
    }
    if others.is_empty() {
        return reference;
    }
    let reach = reference
        .span()
        .max(1e-9 * reference.lo.abs().max(reference.hi.abs()));
    let reach = if reach > 0.0 { reach } else { 1.0 };
    let widened = Extent {
        lo: others.lo.max(reference.lo - reach),
        hi: others.hi.min(reference.hi + reach),
    };
    if widened.is_empty() {
        reference
    } else {
        reference.union(widened)
    }
}

/// The runs of consecutive plottable `(t + shift, v)` points; a non-plottable value ends a run.
/// Ragged input is cut to the shorter of `t` and `v`.
fn finite_runs(t: &[f64], v: &[f64], shift: f64) -> Vec<Vec<Point>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (&t, &v) in t.iter().zip(v) {
        let x = t + shift;
        if plottable(x) && plottable(v) {
            run.push((x, v));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// Cut a polyline to the horizontal band `y`: the parts inside it, with the crossing points
/// added (plotters would otherwise squash off-range points onto the border).
fn clip_to_band(run: &[Point], y: Range<f64>) -> Vec<Vec<Point>> {
    let inside = |p: &Point| p.1 >= y.start && p.1 <= y.end;
    if run.len() == 1 {
        return if inside(&run[0]) {
            vec![run.to_vec()]
        } else {
            Vec::new()
        };
    }
    let mut parts = Vec::new();
    let mut part: Vec<Point> = Vec::new();
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], y.clone()) {
            Some(c) => {
                if !c.starts_at_p || part.is_empty() {
                    if !part.is_empty() {
                        parts.push(std::mem::take(&mut part));
                    }
                    part.push(c.from);
                }
                part.push(c.to);
                if !c.ends_at_q {
                    parts.push(std::mem::take(&mut part));
                }
            }
            None => {
                if !part.is_empty() {
                    parts.push(std::mem::take(&mut part));
                }
            }
        }
    }
    if !part.is_empty() {
        parts.push(part);
    }
    parts
}

/// The part of a segment inside a band.
struct Clipped {
    from: Point,
    to: Point,
    /// `from` is the segment's start (not a crossing).
    starts_at_p: bool,
    /// `to` is the segment's end (not a crossing).
    ends_at_q: bool,
}

/// The part of the segment `p`-`q` inside the band `y`; `None` when it misses the band.
fn clip_segment(p: Point, q: Point, y: Range<f64>) -> Option<Clipped> {
    let dy = q.1 - p.1;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    if dy == 0.0 {
        if p.1 < y.start || p.1 > y.end {
            return None;
        }
    } else {
        let (ta, tb) = ((y.start - p.1) / dy, (y.end - p.1) / dy);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 > t1 {
            return None;
        }
    }
    let at = |t: f64| (p.0 + t * (q.0 - p.0), p.1 + t * dy);
    Some(Clipped {
        from: if t0 == 0.0 { p } else { at(t0) },
        to: if t1 == 1.0 { q } else { at(t1) },
        starts_at_p: t0 == 0.0,
        ends_at_q: t1 == 1.0,
    })
}

/// Thin a long polyline to about `max` points, keeping each bucket's lowest and highest point
/// (in order), so spikes survive.
fn thin_line(run: Vec<Point>, max: usize) -> Vec<Point> {
    let buckets = (max / 2).max(1);
    if run.len() <= max {
        return run;
    }
    let size = run.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for chunk in run.chunks(size) {
        let by_y = |a: &&Point, b: &&Point| a.1.total_cmp(&b.1);
        let (Some(lo), Some(hi)) = (chunk.iter().min_by(by_y), chunk.iter().max_by(by_y)) else {
            continue;
        };
        if lo.0 <= hi.0 {
            out.extend([*lo, *hi]);
        } else {
            out.extend([*hi, *lo]);
        }
    }
    out
}

/// Thin a scatter series to at most about `max` points by a regular stride.
pub(crate) fn thin_points(points: Vec<Point>, max: usize) -> Vec<Point> {
    if points.len() <= max {
        return points;
    }
    let stride = points.len().div_ceil(max.max(1));
    points.into_iter().step_by(stride).collect()
}

/// sign(x) log10(1 + |x|): linear near zero, logarithmic for large magnitudes.
fn signed_log(x: f64) -> f64 {
    x.signum() * x.abs().ln_1p() / std::f64::consts::LN_10
}

/// Root mean square of the plottable values, if any.
pub(crate) fn rms<'a>(values: impl IntoIterator<Item = &'a f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .filter(|v| plottable(**v))
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (n > 0 && sum.is_finite()).then(|| (sum / n as f64).sqrt())
}

/// A compact human-readable number.
pub(crate) fn format_number(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() || v == 0.0 {
        format!("{v}")
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.2e}")
    } else if a < 10.0 {
        format!("{v:.2}")
    } else if a < 100.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

/// At most `max` characters of `s`, with an ellipsis when cut.
fn truncate_chars(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        return s.to_string();
    }
    s.chars().take(max.saturating_sub(1)).collect::<String>() + "…"
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two held-out pieces (a tail and a validation trace whose clocks overlap) with a sine
    /// omega, a baseline that misses a position-dependent torque and an extended model that
    /// catches most of it; ten candidates with mixed signs and 1e6 magnitudes.
    fn sample_curves() -> Curves {
        let piece = |name: &str, t0: f64, n: usize| {
            let t: Vec<f64> = (0..n).map(|i| t0 + i as f64 * 0.005).collect();
            let omega = |t: f64, err: f64| 8.0 + 3.0 * (2.0 * PI * 0.7 * t).sin() + err * t.sin();
            let theta = |t: f64, err: f64| {
                8.0 * t - 3.0 / (2.0 * PI * 0.7) * (2.0 * PI * 0.7 * t).cos() + err * t * t
            };
            let residual_t: Vec<f64> = t[5..n - 5].to_vec();
            let angle: Vec<f64> = residual_t
                .iter()
                .map(|&t| theta(t, 0.0).rem_euclid(TAU))
                .collect();
            let ripple = |a: f64, k: f64| 0.4 * k * (6.0 * a).sin() + 0.05 * (37.0 * a).cos();
            HoldoutCurves {
                name: name.to_string(),
                theta_measured: t
                    .iter()
                    .map(|&t| theta(t, 0.0) + 0.01 * (50.0 * t).sin())
                    .collect(),
                theta_baseline: t.iter().map(|&t| theta(t, -0.3)).collect(),
                theta_extended: t.iter().map(|&t| theta(t, -0.02)).collect(),
                omega_measured: t
                    .iter()
                    .map(|&t| omega(t, 0.0) + 0.05 * (80.0 * t).sin())
                    .collect(),
                omega_baseline: t.iter().map(|&t| omega(t, -0.8)).collect(),
                omega_extended: t.iter().map(|&t| omega(t, -0.05)).collect(),
                residual_baseline: angle.iter().map(|&a| ripple(a, 1.0)).collect(),
                residual_extended: angle.iter().map(|&a| ripple(a, 0.1)).collect(),
                residual_angle: angle,
                residual_t,
                t,
            }
        };
        let bars = [
            ("coulomb_friction", -1.2e6, true),
            ("viscous_friction", -350.0, true),
            ("torque_ripple (k = 6)", -4.2e4, true),
            ("torque_ripple (k = 2)", 12.0, false),
            ("stribeck", -3.0, false),
            ("backlash", 2.5e6, false),
            ("link_compliance", 0.4, false),
            ("motor_inertia_offset", -8.0, false),
            ("slider_friction (position dependent)", 950.0, false),
            ("gravity_offset", 0.0, false),
        ];
        Curves {
            holdout: vec![
                piece("run1.csv (held out)", 8.0, 800),
                piece("val1.csv", 0.0, 1200),
            ],
            candidates: bars
                .iter()
                .map(|&(label, delta_bic, selected)| CandidateBar {
                    label: label.to_string(),
                    delta_bic,
                    selected,
                })
                .collect(),
            threshold: -10.0,
        }
    }

    /// Curves with everything that can go wrong: NaN and inf, absurd magnitudes, ragged and
    /// single-sample series, a constant series, a piece without times, NaN threshold.
    fn hostile_curves() -> Curves {
        let nasty = vec![
            1.0,
            f64::NAN,
            f64::INFINITY,
            1e308,
            -1e308,
            2.0,
            f64::NEG_INFINITY,
        ];
        let ragged = HoldoutCurves {
            name: "ragged".repeat(50),
            t: vec![0.0, 0.1, f64::NAN, 0.3, 0.4, 0.5, 0.6],
            theta_measured: nasty.clone(),
            theta_baseline: vec![1e300, -1e300],
            theta_extended: vec![],
            omega_measured: vec![3.0; 7],
            omega_baseline: vec![f64::NAN; 7],
            omega_extended: vec![3.0],
            residual_t: vec![0.2],
            residual_angle: vec![-1.0, 100.0, f64::NAN],
            residual_baseline: nasty.clone(),
            residual_extended: vec![5.0],
        };
        let no_time = HoldoutCurves {
            name: "no time".into(),
            t: vec![f64::NAN; 3],
            theta_measured: vec![1.0; 3],
            ..HoldoutCurves::default()
        };
        let bar = |label: &str, delta_bic: f64| CandidateBar {
            label: label.into(),
            delta_bic,
            selected: true,
        };
        Curves {
            holdout: vec![ragged, no_time, HoldoutCurves::default()],
            candidates: vec![
                bar("nan", f64::NAN),
                bar("inf", f64::INFINITY),
                bar("huge", -1e308),
                bar("-inf", f64::NEG_INFINITY),
                bar("", 1e-300),
                bar(&"x".repeat(300), -5.0),
            ],
            threshold: f64::NAN,
        }
    }

    /// Write the figures into a fresh directory and check all eight files.
    fn check_written(curves: &Curves) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("plots");
        let written = write_plots(&out, curves).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        let expected: Vec<String> = ["compare", "residual_time", "residual_angle", "gain"]
            .iter()
            .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
            .collect();
        assert_eq!(names, expected);
        for (path, figure) in written
            .iter()
            .zip(Figure::ALL.iter().flat_map(|f| [*f, *f]))
        {
            let bytes = fs::read(path).unwrap();
            if path.extension().unwrap() == "png" {
                assert!(
                    bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                    "{}",
                    path.display()
                );
                let image = image::load_from_memory(&bytes).unwrap();
                let (w, h) = figure.size(curves);
                assert_eq!(
                    (image.width(), image.height()),
                    (w, h),
                    "{}",
                    path.display()
                );
            } else {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.contains("<svg"), "{}", path.display());
                assert!(text.trim_end().ends_with("</svg>"), "{}", path.display());
            }
        }
        // Only the targets remain: no temporary files.
        assert_eq!(fs::read_dir(&out).unwrap().count(), 8);
        dir
    }

    fn svg(dir: &tempfile::TempDir, stem: &str) -> String {
        fs::read_to_string(dir.path().join("plots").join(format!("{stem}.svg"))).unwrap()
    }

    #[test]
    fn plots_write_eight_valid_files() {
        let curves = sample_curves();
        let dir = check_written(&curves);
        assert_eq!(Figure::Compare.size(&curves), (1200, 800));
        assert_eq!(Figure::Gain.size(&curves), (1000, 600));
        let gain = svg(&dir, "gain");
        assert!(gain.contains("torque_ripple (k = 6)"));
        assert!(gain.contains("-1.20e6"));
        assert!(gain.contains("-4.20e4"));
        assert!(svg(&dir, "compare").contains("val1.csv"));
        assert!(!svg(&dir, "compare").contains("no data"));
    }

    #[test]
    fn plots_of_empty_curves_say_no_data() {
        let dir = check_written(&Curves::default());
        for stem in ["compare", "residual_time", "residual_angle", "gain"] {
            assert!(svg(&dir, stem).contains("no data"), "{stem}");
        }
    }

    #[test]
    fn plots_survive_non_finite_and_ragged_data() {
        check_written(&hostile_curves());
    }

    #[test]
    fn plots_replace_existing_files() {
        let dir = check_written(&Curves::default());
        let out = dir.path().join("plots");
        write_plots(&out, &sample_curves()).unwrap();
        assert_eq!(fs::read_dir(&out).unwrap().count(), 8);
        assert!(!svg(&dir, "gain").contains("no data"));
    }

    #[test]
    fn plots_report_an_unusable_directory() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("taken");
        fs::write(&file, "x").unwrap();
        let err = write_plots(&file, &Curves::default()).unwrap_err();
        assert!(err.contains("taken"), "{err}");
    }

    #[test]
    fn plots_timeline_places_pieces_end_to_end() {
        let curves = sample_curves();
        let timeline = Timeline::new(&curves.holdout);
        let a = timeline.placed[0].unwrap();
        let b = timeline.placed[1].unwrap();
        assert_eq!((a.shift, a.start), (0.0, 8.0));
        assert!(b.start > a.end);
        assert_eq!(b.shift, b.start);
        assert_eq!(timeline.separators().len(), 1);
        assert!(Timeline::new(&hostile_curves().holdout).placed[1].is_none());
    }

    #[test]
    fn plots_clip_lines_to_the_band() {
        let run = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, 0.5)];
        let parts = clip_to_band(&run, -1.0..1.0);
        assert_eq!(
            parts,
            vec![
                vec![(0.0, 0.0), (0.5, 1.0)],
                vec![(1.5, 1.0), (2.0, 0.0), (3.0, 0.5)]
            ]
        );
        assert!(clip_to_band(&[(0.0, 5.0), (1.0, 6.0)], -1.0..1.0).is_empty());
        assert_eq!(clip_to_band(&[(0.0, 0.0)], -1.0..1.0).len(), 1);
    }

    #[test]
    fn plots_thinning_keeps_extremes() {
        let run: Vec<Point> = (0..100_000)
            .map(|i| (i as f64, if i == 54_321 { 9.0 } else { 0.0 }))
            .collect();
        let thin = thin_line(run, 1000);
        assert!(thin.len() <= 1000);
        assert!(thin.contains(&(54_321.0, 9.0)));
        assert!(thin.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(thin_points(vec![(0.0, 0.0); 50], 20).len(), 17);
    }

    #[test]
    fn plots_helpers() {
        assert_eq!(signed_log(0.0), 0.0);
        assert!((signed_log(-999.0) + 3.0).abs() < 1e-12);
        assert!((signed_log(1e6) - 6.0).abs() < 1e-6);
        assert_eq!(
            finite_runs(&[0.0, 1.0, 2.0, 3.0], &[1.0, f64::NAN, 2.0, 3.0], 1.0).len(),
            2
        );
        assert_eq!(Extent::of([f64::NAN]).padded(0.1), 0.0..1.0);
        assert_eq!(Extent::of([2.0]).padded(0.1), 1.5..2.5);
        let focused = focus(Extent::of([0.0, 1.0]), Extent::of([-0.5, 1e6]));
        assert_eq!((focused.lo, focused.hi), (-0.5, 2.0));
        assert_eq!(angle_label(PI), "π");
        assert_eq!(format_number(-1.2e6), "-1.20e6");
        assert_eq!(format_number(-350.0), "-350");
        assert_eq!(format_number(-3.0), "-3.00");
        assert_eq!(truncate_chars("abcdef", 4), "abc…");
        assert_eq!(rms([&3.0, &f64::NAN, &4.0]), Some(12.5_f64.sqrt()));
    }

    /// Render the sample figures (and the empty and hostile sets under `empty/` and `hostile/`)
    /// for a look: `SC_PLOTS_DEMO=/tmp/plots_demo cargo test -p sc-cli plots_demo -- --ignored`.
    #[test]
    #[ignore = "writes sample figures to $SC_PLOTS_DEMO for inspection"]
    fn plots_demo() {
        let dir = std::env::var_os("SC_PLOTS_DEMO").unwrap_or_else(|| "/tmp/plots_demo".into());
        let dir = Path::new(&dir);
        assert_eq!(write_plots(dir, &sample_curves()).unwrap().len(), 8);
        assert_eq!(
            write_plots(&dir.join("empty"), &Curves::default())
                .unwrap()
                .len(),
            8
        );
        assert_eq!(
            write_plots(&dir.join("hostile"), &hostile_curves())
                .unwrap()
                .len(),
            8
        );
    }
}

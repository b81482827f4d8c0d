//! The figures of `sc diagnose --plots DIR` (and of the `--html` page), drawn from [`Curves`]
//! with `plotters`:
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
//! [`axis`], and with the compare figures of an identification in [`identify`]. For a page,
//! [`svgs`] renders figures to SVG text instead of files, each twice: at its size and in a
//! narrow layout for a phone ([`NARROW_WIDTH`] px wide; the drawing code asks [`narrow`] and
//! leaves out the title, wraps the legend, draws fewer ticks and shorter axis labels).
//!
//! [`Curves`]: sc_core::diagnose::Curves

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

pub mod axis;
mod crank;
pub mod identify;
mod raster;
mod series;
mod style;
mod timeline;

#[cfg(test)]
pub(crate) use crank::fixtures as crank_fixtures;
pub use crank::{slider_svgs, write_plots};
pub use raster::{read_png, RgbImage};

/// A figure rendered to SVG text (plotters escapes every text it draws), for inlining in a page.
#[derive(Debug, Clone, PartialEq)]
pub struct Svg {
    /// The figure's file name without extension under `--plots` (`compare`, `axis_ladder`, ...).
    pub stem: &'static str,
    /// The SVG document, `<svg ...>...</svg>`, with a `viewBox` of its size in px.
    pub text: String,
    /// The same figure laid out for a narrow screen ([`NARROW_WIDTH`] px wide, no title, the
    /// legend wrapped, fewer ticks), which a page shows instead on a phone: scaled to a phone's
    /// width, the wide figure's text would be a third of its size.
    pub narrow: Option<String>,
}

/// The width of a figure's narrow layout, px: at 375 CSS px a page shows it about 330 px
/// wide, so its smallest text (14 px in plotters' units, 11.3 px in the SVG) reads at 9 px
/// or more. Drawing code lays out a canvas this narrow for a phone ([`narrow`]).
pub const NARROW_WIDTH: u32 = 400;

/// Whether `area` belongs to a figure's narrow layout (see [`Svg::narrow`]).
pub(crate) fn narrow<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> bool {
    area.dim_in_pixel().0 <= NARROW_WIDTH
}

/// The family name the bundled font is registered under (plotters' default family).
const FONT: &str = "sans-serif";
/// DejaVu Sans, see `assets/DejaVuSans-LICENSE.txt`.
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// A figure [`write_figures`] can render: its file name, its size and how to draw it on any
/// plotters backend (the background is already white).
pub(crate) trait FigureSpec {
    /// File name without extension.
    fn stem(&self) -> &'static str;
    /// Image size in px.
    fn size(&self) -> (u32, u32);
    /// Image size of the narrow layout for a page on a phone, px: [`NARROW_WIDTH`] wide.
    fn narrow_size(&self) -> (u32, u32);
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

/// Render `figures` to SVG text for a page, in order, each in both layouts.
pub(crate) fn svgs<F: FigureSpec>(figures: &[F]) -> Result<Vec<Svg>, String> {
    register_bundled_font()?;
    figures
        .iter()
        .map(|f| {
            Ok(Svg {
                stem: f.stem(),
                text: svg_text(f)?,
                narrow: Some(svg_text(&Narrow(f))?),
            })
        })
        .collect()
}

/// Write `figures` in their narrow layout into `dir`, as PNG and SVG (for a look at them).
#[cfg(test)]
pub(crate) fn write_narrow_figures<F: FigureSpec>(
    dir: &Path,
    figures: &[F],
) -> Result<Vec<PathBuf>, String> {
    let narrow: Vec<Narrow<'_, F>> = figures.iter().map(Narrow).collect();
    write_figures(dir, &narrow)
}

/// A figure drawn at its narrow size.
struct Narrow<'a, F>(&'a F);

impl<F: FigureSpec> FigureSpec for Narrow<'_, F> {
    fn stem(&self) -> &'static str {
        self.0.stem()
    }

    fn size(&self) -> (u32, u32) {
        self.0.narrow_size()
    }

    fn narrow_size(&self) -> (u32, u32) {
        self.0.narrow_size()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        self.0.draw(root)
    }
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
    let (width, height) = figure.size();
    let mut pixels = vec![0; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(to_string)?;
        figure.draw(&root)?;
        root.present().map_err(to_string)?;
    }
    let bytes = raster::encode_rgb(width, height, &pixels)?;
    fs::write(path, bytes).map_err(to_string)
}

fn render_svg<F: FigureSpec>(path: &Path, figure: &F) -> Result<(), String> {
    fs::write(path, svg_text(figure)?).map_err(to_string)
}

/// `figure` as an SVG document (the bundled font must be registered, for text measuring).
fn svg_text<F: FigureSpec>(figure: &F) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size()).into_drawing_area();
        root.fill(&WHITE).map_err(to_string)?;
        figure.draw(&root)?;
        root.present().map_err(to_string)?;
    }
    Ok(svg)
}

pub(crate) fn to_string<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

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
//! [`axis`].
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
mod series;
mod style;
mod timeline;

pub use crank::write_plots;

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

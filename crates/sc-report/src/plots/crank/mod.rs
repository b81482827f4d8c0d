//! The slider-crank figures of `sc diagnose --plots DIR` (see [`crate::plots`]): which figures,
//! their file names and sizes, and the [`FigureSpec`] that draws each one.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::diagnose::{Curves, HoldoutCurves};

use super::{svgs, write_figures, FigureSpec, Svg};

mod compare;
#[cfg(test)]
pub(crate) mod fixtures;
mod gain;
mod residual;

use compare::draw_compare;
use gain::draw_gain;
use residual::{draw_residual_angle, draw_residual_time};

/// Write the four figures into `dir` (created if missing), each as `.png` and `.svg`, and
/// return the paths written, in order.
pub fn write_plots(dir: &Path, curves: &Curves) -> Result<Vec<PathBuf>, String> {
    write_figures(
        dir,
        &Figure::ALL.map(|figure| SliderFigure { figure, curves }),
    )
}

/// The four figures as SVG text, in the order [`write_plots`] writes them.
pub fn slider_svgs(curves: &Curves) -> Result<Vec<Svg>, String> {
    svgs(&Figure::ALL.map(|figure| SliderFigure { figure, curves }))
}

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

    /// Image size of the narrow layout, px (the gain chart grows with the candidates).
    fn narrow_size(self, curves: &Curves) -> (u32, u32) {
        let w = super::NARROW_WIDTH;
        match self {
            Figure::Compare => (w, 560),
            Figure::ResidualTime | Figure::ResidualAngle => (w, 340),
            Figure::Gain => {
                let rows = u32::try_from(curves.candidates.len()).unwrap_or(u32::MAX);
                (
                    w,
                    rows.saturating_mul(24).saturating_add(130).clamp(320, 4000),
                )
            }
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

    fn narrow_size(&self) -> (u32, u32) {
        self.figure.narrow_size(self.curves)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_figure(root, self.figure, self.curves)
    }
}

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

/// The held-out pieces' names, for the time panels.
fn piece_names(pieces: &[HoldoutCurves]) -> Vec<&str> {
    pieces.iter().map(|p| p.name.as_str()).collect()
}

#[cfg(test)]
mod tests {
    use std::fs;

    use super::fixtures::{hostile_curves, sample_curves};
    use super::*;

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
                let image = crate::plots::read_png(&bytes).unwrap();
                let (w, h) = figure.size(curves);
                assert_eq!((image.width, image.height), (w, h), "{}", path.display());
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
        let curves = sample_curves();
        let figures = Figure::ALL.map(|figure| SliderFigure {
            figure,
            curves: &curves,
        });
        assert_eq!(
            crate::plots::write_narrow_figures(&dir.join("narrow"), &figures)
                .unwrap()
                .len(),
            8
        );
    }
}

//! The figures of `sc diagnose --mechanism axis --plots DIR`, drawn from [`AxisCurves`] and the
//! [`AxisReport`] with the machinery of [`crate::plots`] (bundled font, atomic PNG + SVG
//! writing, title and legend strip, time panels, thinning, ranges):
//!
//! - `axis_force`: the measured force against the inertia-only and the final model's
//!   predictions on the held-out records, and the final model's residual, against time;
//! - `axis_velocity`: the velocity from the preprocessing against the final model simulated
//!   open loop from the measured force, and their difference, against time;
//! - `axis_residual_velocity`: the held-out residual of both models against velocity, as
//!   points, with the binned means as lines;
//! - `axis_ladder`: the gain ladder, one row per rung, with its held-out RMS force error (bars,
//!   annotated with the rung's delta BIC) and RMS velocity error (log scale);
//! - `axis_closed_loop`: when the records' controller is known, the held-out records in closed
//!   loop: the measured tracking error q - q_ref against the final model's simulated
//!   q_s - q_ref and their difference q_s - q (µm), the measured force against the final
//!   model's closed-loop force and their difference (N), against time, with the RMS position
//!   and force errors in the legend.
//!
//! Held-out records are placed end to end on the time axis. Non-finite values are skipped and
//! a figure without data still gets written, with a "no data" note (`axis_closed_loop`
//! without a controller: "no data: no controller given"), so that a run always leaves the same
//! files and replaces every one of an earlier run. A page leaves `axis_closed_loop` out when
//! there are no closed-loop curves ([`axis_svgs`]).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::AxisCurves;

use serde_json::Value;

use crate::plots::series::{format_number, rms, Extent, MAX_SCATTER_POINTS};
use crate::plots::timeline::{TimeSeries, Timeline};
use crate::plots::{svgs, to_string, write_figures, FigureSpec, Svg};

mod closed_loop;
#[cfg(test)]
mod fixtures;
mod force;
mod ladder;
mod residual;
mod velocity;

use closed_loop::draw_closed_loop;
use force::draw_force;
use ladder::draw_ladder;
use residual::draw_residual_velocity;
use velocity::draw_velocity;

/// Write the five axis figures into `dir` (created if missing), each as `.png` and `.svg`, and
/// return the paths written, in order (`axis_closed_loop` too without a controller, with its
/// "no data" note).
pub fn write_axis_plots(
    dir: &Path,
    curves: &AxisCurves,
    report: &AxisReport,
) -> Result<Vec<PathBuf>, String> {
    let json = serde_json::to_value(report).map_err(to_string)?;
    write_summarised(dir, curves, &Summary::of(curves, &json))
}

/// The axis figures as SVG text for a page, from the curves and the report's JSON: those
/// [`write_axis_plots`] writes, the ladder first, then in its order; `axis_closed_loop` only
/// when there are closed-loop curves (the records' controller was known). With empty curves (a
/// report given as JSON alone), only the ladder and the binned residual have data: pass
/// `only_from_report` to get just those two.
pub fn axis_svgs(
    curves: &AxisCurves,
    report: &Value,
    only_from_report: bool,
) -> Result<Vec<Svg>, String> {
    let summary = Summary::of(curves, report);
    let figures: Vec<Axis> = AxisFigure::ALL
        .into_iter()
        .filter(|f| {
            !only_from_report || matches!(f, AxisFigure::Ladder | AxisFigure::ResidualVelocity)
        })
        .filter(|f| *f != AxisFigure::ClosedLoop || !curves.closed_loop_t.is_empty())
        .map(|figure| Axis {
            figure,
            curves,
            summary: &summary,
            scatter_max: PAGE_SCATTER_POINTS,
        })
        .collect();
    let mut out = svgs(&figures)?;
    // On a page the ladder, the gain of each model, comes first.
    out.sort_by_key(|s| s.stem != "axis_ladder");
    Ok(out)
}

fn write_summarised(
    dir: &Path,
    curves: &AxisCurves,
    summary: &Summary,
) -> Result<Vec<PathBuf>, String> {
    let figures = AxisFigure::ALL.map(|figure| Axis {
        figure,
        curves,
        summary,
        scatter_max: MAX_SCATTER_POINTS,
    });
    write_figures(dir, &figures)
}

// ---------------------------------------------------------------------------------------------
// What the figures take from the report
// ---------------------------------------------------------------------------------------------

/// The parts of the report the figures draw.
#[derive(Debug, Clone, Default)]
struct Summary {
    /// Per held-out record, its name.
    names: Vec<String>,
    /// The ladder, inertia only first.
    rungs: Vec<RungBar>,
    /// The residual against velocity, binned: inertia only, final.
    binned: [BinnedMeans; 2],
    /// Effects in the final model.
    final_effects: usize,
    /// Whether the report has closed-loop results (the records' controller was known).
    closed_loop: bool,
}

/// One rung of the ladder.
#[derive(Debug, Clone)]
struct RungBar {
    label: String,
    /// Held-out RMS force error, N.
    force_rms: f64,
    /// Held-out RMS simulated-velocity error, m/s (`None`: the simulation failed).
    velocity_rms: Option<f64>,
    /// Held-out delta BIC against the rung above (`None` for the first).
    delta_bic: Option<f64>,
}

/// Mean residual per velocity bin.
#[derive(Debug, Clone, Default)]
struct BinnedMeans {
    centres: Vec<f64>,
    mean: Vec<f64>,
    count: Vec<usize>,
}

impl Summary {
    /// What the figures take from a report, read from its JSON
    /// (docs/formats.md#axis-diagnosis-report-json), so that a report given as JSON alone (the
    /// wheel's dict) draws the same.
    fn of(curves: &AxisCurves, report: &Value) -> Summary {
        let list = |v: &Value| v.as_array().cloned().unwrap_or_default();
        let text = |v: &Value| v.as_str().map(str::to_string);
        let number = |v: &Value| v.as_f64();
        // The held-out records: the validation records, else the tail of each estimation one.
        let validation = list(&report["data"]["validation"]);
        let (files, tail) = if validation.is_empty() {
            (list(&report["data"]["estimation"]), true)
        } else {
            (validation, false)
        };
        let records = curves
            .t
            .len()
            .max(curves.velocity_t.len())
            .max(curves.closed_loop_t.len());
        let names = (0..records)
            .map(
                |i| match files.get(i).and_then(|info| text(&info["file"])) {
                    Some(file) => {
                        let name = Path::new(&file)
                            .file_name()
                            .map_or_else(|| file.clone(), |n| n.to_string_lossy().into());
                        if tail {
                            format!("{name} (held-out tail)")
                        } else {
                            name
                        }
                    }
                    None => format!("record {}", i + 1),
                },
            )
            .collect();
        let ladder = list(&report["ladder"]);
        let rungs = if ladder.is_empty() {
            curves
                .labels
                .iter()
                .zip(&curves.ladder_force_rms)
                .map(|(label, &force_rms)| RungBar {
                    label: label.clone(),
                    force_rms,
                    velocity_rms: None,
                    delta_bic: None,
                })
                .collect()
        } else {
            ladder
                .iter()
                .map(|r| {
                    let effects: Vec<String> =
                        list(&r["effects"]).iter().filter_map(text).collect();
                    RungBar {
                        label: match (text(&r["added"]), text(&r["removed"])) {
                            (_, Some(gone)) => format!("− {gone}"),
                            (Some(effect), None) => format!("+ {effect}"),
                            (None, None) if effects.is_empty() => "inertia only".to_string(),
                            (None, None) => format!("+ {}", effects.join(" + ")),
                        },
                        force_rms: number(&r["heldout_rms_force"]).unwrap_or(f64::NAN),
                        velocity_rms: number(&r["heldout_rms_velocity"]),
                        delta_bic: number(&r["delta_bic"]),
                    }
                })
                .collect()
        };
        let binned = [0, 1].map(|k| {
            let b = &report["residual"]["versus_velocity"][k];
            let numbers = |key: &str| -> Vec<f64> {
                list(&b[key])
                    .iter()
                    .map(|v| number(v).unwrap_or(f64::NAN))
                    .collect()
            };
            BinnedMeans {
                centres: numbers("centres"),
                mean: numbers("mean"),
                count: list(&b["count"])
                    .iter()
                    .map(|v| v.as_u64().unwrap_or(0) as usize)
                    .collect(),
            }
        });
        Summary {
            names,
            rungs,
            binned,
            final_effects: list(&report["effects"]).len(),
            closed_loop: report["closed_loop"].is_object()
                || ladder.iter().any(|r| r["closed_loop"].is_object()),
        }
    }

    /// The names of the first `n` records (placeholders past the known ones).
    fn record_names(&self, n: usize) -> Vec<String> {
        (0..n)
            .map(|i| {
                self.names
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("record {}", i + 1))
            })
            .collect()
    }

    /// How many effects the final model has, for its legend entries.
    fn effects_detail(&self) -> Option<String> {
        Some(match self.final_effects {
            0 => "no effect".to_string(),
            1 => "1 effect".to_string(),
            n => format!("{n} effects"),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------------

/// The figures, in the order they are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AxisFigure {
    Force,
    Velocity,
    ResidualVelocity,
    Ladder,
    ClosedLoop,
}

impl AxisFigure {
    const ALL: [AxisFigure; 5] = [
        AxisFigure::Force,
        AxisFigure::Velocity,
        AxisFigure::ResidualVelocity,
        AxisFigure::Ladder,
        AxisFigure::ClosedLoop,
    ];
}

/// One axis figure with its data.
struct Axis<'a> {
    figure: AxisFigure,
    curves: &'a AxisCurves,
    summary: &'a Summary,
    /// Most points per scatter series (the residual against velocity).
    scatter_max: usize,
}

/// On a page the residual scatter is thinned further: each point is an SVG element.
const PAGE_SCATTER_POINTS: usize = 1500;

impl FigureSpec for Axis<'_> {
    fn stem(&self) -> &'static str {
        match self.figure {
            AxisFigure::Force => "axis_force",
            AxisFigure::Velocity => "axis_velocity",
            AxisFigure::ResidualVelocity => "axis_residual_velocity",
            AxisFigure::Ladder => "axis_ladder",
            AxisFigure::ClosedLoop => "axis_closed_loop",
        }
    }

    /// The ladder grows taller with the rungs; the closed loop has four panels.
    fn size(&self) -> (u32, u32) {
        match self.figure {
            AxisFigure::Force | AxisFigure::Velocity => (1200, 800),
            AxisFigure::ClosedLoop => (1200, 1200),
            AxisFigure::ResidualVelocity => (1100, 700),
            AxisFigure::Ladder => {
                let rows = u32::try_from(self.summary.rungs.len()).unwrap_or(u32::MAX);
                (
                    1200,
                    rows.saturating_mul(64).saturating_add(190).clamp(480, 4000),
                )
            }
        }
    }

    /// The narrow ladder stacks its two charts, so it grows twice as fast with the rungs.
    fn narrow_size(&self) -> (u32, u32) {
        let w = crate::plots::NARROW_WIDTH;
        match self.figure {
            AxisFigure::Force | AxisFigure::Velocity => (w, 580),
            AxisFigure::ClosedLoop => (w, 1000),
            AxisFigure::ResidualVelocity => (w, 420),
            AxisFigure::Ladder => {
                let rows = u32::try_from(self.summary.rungs.len()).unwrap_or(u32::MAX);
                (
                    w,
                    rows.saturating_mul(60).saturating_add(220).clamp(400, 4000),
                )
            }
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        match self.figure {
            AxisFigure::Force => draw_force(root, self.curves, self.summary),
            AxisFigure::Velocity => draw_velocity(root, self.curves, self.summary),
            AxisFigure::ResidualVelocity => {
                draw_residual_velocity(root, self.curves, self.summary, self.scatter_max)
            }
            AxisFigure::Ladder => draw_ladder(root, &self.summary.rungs),
            AxisFigure::ClosedLoop => draw_closed_loop(root, self.curves, self.summary),
        }
    }
}

/// Record `i` of `v`, empty when missing.
fn record(v: &[Vec<f64>], i: usize) -> &[f64] {
    v.get(i).map_or(&[], Vec::as_slice)
}

/// The timeline of `n` records with times `t`.
fn timeline_of(t: &[Vec<f64>], n: usize) -> Timeline {
    Timeline::of_extents(
        (0..n)
            .map(|i| Extent::of(record(t, i).iter().copied()))
            .collect(),
    )
}

/// One curve over all `n` records: times `t`, values `v`.
fn series<'a>(
    t: &'a [Vec<f64>],
    v: &'a [Vec<f64>],
    n: usize,
    style: ShapeStyle,
    reference: bool,
) -> TimeSeries<'a> {
    TimeSeries {
        style,
        parts: (0..n).map(|i| (record(t, i), record(v, i))).collect(),
        reference,
    }
}

/// "RMS error x unit" of the plottable values, if any.
fn rms_detail<'a>(values: impl IntoIterator<Item = &'a f64>, unit: &str) -> Option<String> {
    rms(values).map(|r| format!("RMS error {} {unit}", compact(r)))
}

/// A value for a label: three significant digits without exponent in the usual ranges
/// (0.00490, 4.09, 38.9), else [`format_number`].
fn compact(v: f64) -> String {
    if (1e-4..1e5).contains(&v.abs()) {
        let s = significant(v.abs(), 3);
        if v < 0.0 {
            format!("-{s}")
        } else {
            s
        }
    } else {
        format_number(v)
    }
}

/// A legend entry: "what (detail, detail)", or just "what".
fn legend_name(what: &str, details: &[Option<String>]) -> String {
    let details: Vec<&str> = details.iter().flatten().map(String::as_str).collect();
    if details.is_empty() {
        what.to_string()
    } else {
        format!("{what} ({})", details.join(", "))
    }
}

/// A positive value with `digits` significant digits, without exponent: 0.00490, 0.477, 38.9.
fn significant(v: f64, digits: i32) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let decimals = (digits - 1 - v.log10().floor() as i32).clamp(0, 12);
    format!("{v:.*}", decimals as usize)
}

#[cfg(test)]
mod tests {
    use std::fs;

    use super::fixtures::{hostile, sample};
    use super::*;

    const STEMS: [&str; 5] = [
        "axis_force",
        "axis_velocity",
        "axis_residual_velocity",
        "axis_ladder",
        "axis_closed_loop",
    ];

    /// Write the figures into a fresh directory and check all ten files.
    fn check_written(curves: &AxisCurves, summary: &Summary) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("plots");
        let written = write_summarised(&out, curves, summary).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        let expected: Vec<String> = STEMS
            .iter()
            .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
            .collect();
        assert_eq!(names, expected);
        for (path, figure) in written
            .iter()
            .zip(AxisFigure::ALL.iter().flat_map(|f| [*f, *f]))
        {
            let bytes = fs::read(path).unwrap();
            if path.extension().unwrap() == "png" {
                let image = crate::plots::read_png(&bytes).unwrap();
                let size = Axis {
                    figure,
                    curves,
                    summary,
                    scatter_max: MAX_SCATTER_POINTS,
                }
                .size();
                assert_eq!((image.width, image.height), size, "{}", path.display());
            } else {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.contains("<svg"), "{}", path.display());
                assert!(text.trim_end().ends_with("</svg>"), "{}", path.display());
            }
        }
        assert_eq!(fs::read_dir(&out).unwrap().count(), 10);
        dir
    }

    fn svg(dir: &tempfile::TempDir, stem: &str) -> String {
        fs::read_to_string(dir.path().join("plots").join(format!("{stem}.svg"))).unwrap()
    }

    #[test]
    fn axis_plots_write_ten_valid_files() {
        let (curves, summary) = sample();
        let dir = check_written(&curves, &summary);
        for stem in STEMS {
            assert!(!svg(&dir, stem).contains("no data"), "{stem}");
        }
        let ladder = svg(&dir, "axis_ladder");
        for text in [
            "+ asymmetric_friction",
            "ΔBIC -381.5",
            "38.9 N",
            "0.00490 m/s",
        ] {
            assert!(ladder.contains(text), "{text}");
        }
        assert!(svg(&dir, "axis_force").contains("pulses.csv"));
        assert!(svg(&dir, "axis_velocity").contains("velocity q_d (m/s)"));
        assert!(svg(&dir, "axis_residual_velocity").contains("binned mean, final"));
    }

    /// Closed-loop curves of a quantised sine tracking error, simulated off by ±0.8 µm and
    /// ±1.5 N: the figure draws the four panels, and the legend names both curves with the
    /// RMS errors.
    #[test]
    fn axis_closed_loop_figure_draws_tracking_and_force() {
        let (curves, summary) = sample();
        let dir = check_written(&curves, &summary);
        let text = svg(&dir, "axis_closed_loop");
        for needle in [
            "Held-out closed loop",
            "measured (RMS tracking error ",
            " µm)",
            "final model simulated in closed loop (4 effects, RMS position error 0.800 µm, \
             RMS force error 1.50 N)",
            "tracking error q − q_ref (µm)",
            "simulated − measured q (µm)",
            "force (N)",
            "simulated − measured force (N)",
            "time (s); held-out pieces placed end to end",
            "pulses.csv",
            "other.csv",
        ] {
            assert!(text.contains(needle), "no `{needle}`");
        }
        assert!(!text.contains("no data"));
        // Each panel draws its curves: two, one, two and one per record.
        assert!(text.matches("<polyline").count() >= 12);
    }

    #[test]
    fn axis_plots_of_empty_data_say_no_data() {
        let dir = check_written(&AxisCurves::default(), &Summary::default());
        for stem in STEMS {
            assert!(svg(&dir, stem).contains("no data"), "{stem}");
        }
        assert!(svg(&dir, "axis_closed_loop").contains("no data: no controller given"));
        // A controller known but no curves: the simulation failed.
        let summary = Summary {
            closed_loop: true,
            ..Summary::default()
        };
        let dir = check_written(&AxisCurves::default(), &summary);
        let text = svg(&dir, "axis_closed_loop");
        assert!(text.contains("no data: the closed-loop simulation failed"));
    }

    /// A page shows the closed loop only with its curves; the report's JSON alone has none.
    #[test]
    fn axis_svgs_show_the_closed_loop_only_with_its_curves() {
        let (curves, _) = sample();
        let report = serde_json::json!({"effects": ["a", "b"], "closed_loop": {}});
        let stems = |curves: &AxisCurves, alone: bool| -> Vec<&'static str> {
            let svgs = axis_svgs(curves, &report, alone).unwrap();
            svgs.iter().map(|s| s.stem).collect()
        };
        assert_eq!(
            stems(&curves, false),
            [
                "axis_ladder",
                "axis_force",
                "axis_velocity",
                "axis_residual_velocity",
                "axis_closed_loop"
            ]
        );
        let open_loop = AxisCurves {
            closed_loop_t: Vec::new(),
            ..curves.clone()
        };
        assert_eq!(
            stems(&open_loop, false),
            [
                "axis_ladder",
                "axis_force",
                "axis_velocity",
                "axis_residual_velocity"
            ]
        );
        assert_eq!(
            stems(&AxisCurves::default(), true),
            ["axis_ladder", "axis_residual_velocity"]
        );
        let page = axis_svgs(&curves, &report, false).unwrap();
        let closed = page.iter().find(|s| s.stem == "axis_closed_loop").unwrap();
        assert!(closed
            .text
            .contains("2 effects, RMS position error 0.800 µm"));
        let narrow = closed.narrow.as_deref().unwrap();
        for needle in [
            "simulated (RMS error 0.800 µm, 1.50 N)",
            "q_s − q (µm)",
            "difference (N)",
        ] {
            assert!(narrow.contains(needle), "no `{needle}`");
        }
    }

    #[test]
    fn axis_plots_survive_non_finite_and_ragged_data() {
        let (curves, summary) = hostile();
        let dir = check_written(&curves, &summary);
        assert!(svg(&dir, "axis_ladder").contains("simulation failed"));
        let closed = svg(&dir, "axis_closed_loop");
        assert!(closed.contains("Held-out closed loop") && !closed.contains("controller given"));
    }

    #[test]
    fn axis_plots_replace_existing_files() {
        let dir = check_written(&AxisCurves::default(), &Summary::default());
        let (curves, summary) = sample();
        write_summarised(&dir.path().join("plots"), &curves, &summary).unwrap();
        assert_eq!(fs::read_dir(dir.path().join("plots")).unwrap().count(), 10);
        assert!(!svg(&dir, "axis_ladder").contains("no data"));
        assert!(!svg(&dir, "axis_closed_loop").contains("no data"));
    }

    #[test]
    fn axis_plots_helpers() {
        assert_eq!(significant(0.0049, 3), "0.00490");
        assert_eq!(significant(0.4774, 3), "0.477");
        assert_eq!(significant(38.935, 3), "38.9");
        assert_eq!(significant(0.005, 1), "0.005");
        assert_eq!(significant(1.0, 1), "1");
        assert_eq!(compact(-0.004904), "-0.00490");
        assert_eq!(compact(2e6), "2.00e6");
    }

    /// Render the sample figures (and the empty and hostile sets under `empty/` and `hostile/`)
    /// for a look: `SC_PLOTS_DEMO=/tmp/plots_demo cargo test -p sc-report axis_plots_demo --
    /// --ignored`.
    #[test]
    #[ignore = "writes sample figures to $SC_PLOTS_DEMO for inspection"]
    fn axis_plots_demo() {
        let dir = std::env::var_os("SC_PLOTS_DEMO").unwrap_or_else(|| "/tmp/plots_demo".into());
        let dir = Path::new(&dir);
        let (curves, summary) = sample();
        assert_eq!(write_summarised(dir, &curves, &summary).unwrap().len(), 10);
        let empty = write_summarised(
            &dir.join("empty"),
            &AxisCurves::default(),
            &Summary::default(),
        );
        assert_eq!(empty.unwrap().len(), 10);
        let (curves, summary) = hostile();
        let hostile = write_summarised(&dir.join("hostile"), &curves, &summary);
        assert_eq!(hostile.unwrap().len(), 10);
        let (curves, summary) = sample();
        let figures = AxisFigure::ALL.map(|figure| Axis {
            figure,
            curves: &curves,
            summary: &summary,
            scatter_max: PAGE_SCATTER_POINTS,
        });
        let narrow = crate::plots::write_narrow_figures(&dir.join("narrow"), &figures);
        assert_eq!(narrow.unwrap().len(), 10);
    }
}

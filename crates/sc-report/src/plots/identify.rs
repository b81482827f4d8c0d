//! The compare figure of an identification (`sc identify --html`): each measured record
//! against the identified model, records placed end to end on the time axis.
//!
//! - slider-crank: theta and omega re-simulated with the estimate on each trace's own iq from
//!   its first measured state ([`sc_core::identify::report::resimulate`]), against the
//!   measured ones;
//! - axis: the force the identified model predicts from the preprocessed motion
//!   (IDIM-LS: `u = m q_dd + effects(q, q_d)`), against the preprocessed measured force, and
//!   their difference.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::axis::diagnose::AxisRecord;
use sc_core::axis::regressor::columns_of;
use sc_core::axis::AxisParams;
use sc_core::identify::job::Intersample;
use sc_core::identify::report::resimulate;
use sc_core::preprocess::{idim, IdimOptions};
use sc_core::{Params, Trace};

use super::series::Extent;
use super::style::{title_and_legend, Swatch, BASELINE_COLOR, EXTENDED_COLOR, MEASURED_COLOR};
use super::timeline::{draw_time_panel, draw_time_panel_ticks, TimeSeries, Timeline};
use super::{svgs, FigureSpec, Svg};

/// One slider-crank trace, measured and re-simulated.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CrankPiece {
    /// The trace's name (its file name).
    pub name: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Measured crank angle, rad.
    pub theta_measured: Vec<f64>,
    /// Re-simulated crank angle, rad (empty when the simulation failed).
    pub theta_model: Vec<f64>,
    /// Measured (or estimated) crank speed, rad/s (empty when the trace has none).
    pub omega_measured: Vec<f64>,
    /// Re-simulated crank speed, rad/s.
    pub omega_model: Vec<f64>,
}

/// One axis record after preprocessing, measured and predicted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AxisPiece {
    /// The record's name (its file name).
    pub name: String,
    /// Times of the preprocessed samples, s.
    pub t: Vec<f64>,
    /// Preprocessed measured force, N.
    pub force_measured: Vec<f64>,
    /// Force the identified model predicts from the preprocessed motion, N.
    pub force_model: Vec<f64>,
    /// `force_measured - force_model`, N.
    pub residual: Vec<f64>,
}

/// The curves of an identification's compare figure.
#[derive(Debug, Clone, PartialEq)]
pub enum IdentifyCurves {
    /// A slider-crank fit.
    SliderCrank(Vec<CrankPiece>),
    /// An axis fit (IDIM-LS).
    Axis(Vec<AxisPiece>),
}

fn file_name(name: &str) -> String {
    Path::new(name)
        .file_name()
        .map_or_else(|| name.to_string(), |n| n.to_string_lossy().into_owned())
}

/// Re-simulate `params` on every named trace, its iq read as `reading` between samples.
pub fn crank_curves(
    params: &Params,
    traces: &[(&str, &Trace)],
    reading: Intersample,
) -> IdentifyCurves {
    let pieces = traces
        .iter()
        .map(|(name, tr)| {
            let (theta_model, omega_model) = resimulate(params, tr, reading).unwrap_or_default();
            CrankPiece {
                name: file_name(name),
                t: tr.t.clone(),
                theta_measured: tr.theta.clone(),
                theta_model,
                omega_measured: tr.omega.clone().unwrap_or_default(),
                omega_model,
            }
        })
        .collect();
    IdentifyCurves::SliderCrank(pieces)
}

/// Preprocess every record as the identification did (`opts`) and predict its force with
/// `params`. A record the preprocessing refuses is left out.
pub fn axis_curves(
    params: &AxisParams,
    records: &[AxisRecord],
    opts: &IdimOptions,
) -> IdentifyCurves {
    let (cols, coef) = columns_of(params);
    let pieces = records
        .iter()
        .filter_map(|r| {
            let p = idim(r.t, r.q, r.u, &[], opts).ok()?;
            let mut model = vec![0.0; p.t.len()];
            for (col, c) in cols.iter().zip(&coef) {
                for (m, x) in model.iter_mut().zip(col.over(&p.q, &p.qd, &p.qdd)) {
                    *m += c * x;
                }
            }
            let residual = p.u.iter().zip(&model).map(|(u, m)| u - m).collect();
            Some(AxisPiece {
                name: file_name(r.name),
                t: p.t,
                force_measured: p.u,
                force_model: model,
                residual,
            })
        })
        .collect();
    IdentifyCurves::Axis(pieces)
}

/// The compare figure as SVG text (stem `identify_compare`).
pub fn identify_svg(curves: &IdentifyCurves) -> Result<Svg, String> {
    let mut out = svgs(&[Compare(curves)])?;
    Ok(out.remove(0))
}

struct Compare<'a>(&'a IdentifyCurves);

impl FigureSpec for Compare<'_> {
    fn stem(&self) -> &'static str {
        "identify_compare"
    }

    fn size(&self) -> (u32, u32) {
        (1200, 800)
    }

    fn narrow_size(&self) -> (u32, u32) {
        (super::NARROW_WIDTH, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        match self.0 {
            IdentifyCurves::SliderCrank(p) => draw_crank(root, p),
            IdentifyCurves::Axis(p) => draw_axis(root, p),
        }
    }
}

fn timeline<'a>(times: impl Iterator<Item = &'a Vec<f64>>) -> Timeline {
    Timeline::of_extents(times.map(|t| Extent::of(t.iter().copied())).collect())
}

/// A curve over all pieces: times and values `pick`ed from each.
fn series<'a, P>(
    pieces: &'a [P],
    t: fn(&P) -> &[f64],
    pick: fn(&P) -> &[f64],
    style: ShapeStyle,
    reference: bool,
) -> TimeSeries<'a> {
    TimeSeries {
        style,
        parts: pieces.iter().map(|p| (t(p), pick(p))).collect(),
        reference,
    }
}

fn draw_crank<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pieces: &[CrankPiece],
) -> Result<(), String> {
    let body = title_and_legend(
        root,
        "Identified model re-simulated on each trace's own iq vs measured",
        &[
            ("measured", Swatch::Line(MEASURED_COLOR)),
            ("identified model", Swatch::Line(EXTENDED_COLOR)),
        ],
    )?;
    let tl = timeline(pieces.iter().map(|p| &p.t));
    let names: Vec<&str> = pieces.iter().map(|p| p.name.as_str()).collect();
    let x_desc = if pieces.len() > 1 {
        "time (s); traces placed end to end"
    } else {
        "time (s)"
    };
    let theta = [
        series(
            pieces,
            |p| &p.t,
            |p| &p.theta_model,
            EXTENDED_COLOR.stroke_width(2),
            false,
        ),
        series(
            pieces,
            |p| &p.t,
            |p| &p.theta_measured,
            MEASURED_COLOR.stroke_width(1),
            true,
        ),
    ];
    let omega = [
        series(
            pieces,
            |p| &p.t,
            |p| &p.omega_model,
            EXTENDED_COLOR.stroke_width(2),
            false,
        ),
        series(
            pieces,
            |p| &p.t,
            |p| &p.omega_measured,
            MEASURED_COLOR.stroke_width(1),
            true,
        ),
    ];
    let (top, bottom) = body.split_vertically(body.dim_in_pixel().1 / 2);
    draw_time_panel(&top, &tl, &names, &theta, x_desc, "theta (rad)")?;
    draw_time_panel(&bottom, &tl, &names, &omega, x_desc, "omega (rad/s)")
}

fn draw_axis<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pieces: &[AxisPiece],
) -> Result<(), String> {
    let body = title_and_legend(
        root,
        "Force predicted by the identified model vs measured (preprocessed records)",
        &[
            ("measured", Swatch::Line(MEASURED_COLOR)),
            ("identified model", Swatch::Line(EXTENDED_COLOR)),
            ("residual", Swatch::Line(BASELINE_COLOR)),
        ],
    )?;
    let tl = timeline(pieces.iter().map(|p| &p.t));
    let names: Vec<&str> = pieces.iter().map(|p| p.name.as_str()).collect();
    let x_desc = if pieces.len() > 1 {
        "time (s); records placed end to end"
    } else {
        "time (s)"
    };
    let force = [
        series(
            pieces,
            |p| &p.t,
            |p| &p.force_model,
            EXTENDED_COLOR.stroke_width(2),
            false,
        ),
        series(
            pieces,
            |p| &p.t,
            |p| &p.force_measured,
            MEASURED_COLOR.stroke_width(1),
            true,
        ),
    ];
    let residual = [series(
        pieces,
        |p| &p.t,
        |p| &p.residual,
        BASELINE_COLOR.stroke_width(1),
        true,
    )];
    let (top, bottom) = body.split_vertically(body.dim_in_pixel().1 * 3 / 5);
    draw_time_panel(&top, &tl, &names, &force, x_desc, "force u (N)")?;
    draw_time_panel_ticks(
        &bottom,
        &tl,
        &names,
        &residual,
        x_desc,
        "residual (N)",
        true,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identify_compare_of_empty_curves_says_no_data() {
        for curves in [
            IdentifyCurves::SliderCrank(Vec::new()),
            IdentifyCurves::Axis(Vec::new()),
        ] {
            let svg = identify_svg(&curves).unwrap();
            assert_eq!(svg.stem, "identify_compare");
            assert!(svg.text.contains("no data"), "{curves:?}");
        }
    }

    #[test]
    fn identify_compare_draws_both_kinds() {
        let t: Vec<f64> = (0..50).map(|i| 0.02 * i as f64).collect();
        let wave: Vec<f64> = t.iter().map(|t| (3.0 * t).sin()).collect();
        let crank = IdentifyCurves::SliderCrank(vec![CrankPiece {
            name: "a<b>.csv".into(),
            t: t.clone(),
            theta_measured: wave.clone(),
            theta_model: wave.clone(),
            omega_measured: Vec::new(),
            omega_model: wave.clone(),
        }]);
        let svg = identify_svg(&crank).unwrap().text;
        assert!(svg.contains("a&lt;b&gt;.csv") && !svg.contains("a<b>"));
        assert!(svg.contains("omega (rad/s)") && svg.contains("<polyline"));
        let axis = IdentifyCurves::Axis(vec![AxisPiece {
            name: "r.csv".into(),
            t: t.clone(),
            force_measured: wave.clone(),
            force_model: wave.clone(),
            residual: vec![0.0; t.len()],
        }]);
        let svg = identify_svg(&axis).unwrap().text;
        assert!(svg.contains("force u (N)") && svg.contains("residual (N)"));
    }
}

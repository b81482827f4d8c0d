//! `axis_residual_velocity`: the held-out residual of both models against velocity, as points,
//! with the binned means as lines.

use std::ops::Range;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use sc_core::axis::diagnose::AxisCurves;

use super::{compact, legend_name, record, BinnedMeans, Summary};
use crate::plots::series::{plottable, rms, thin_points, Extent, Point, NARROW_SCATTER_POINTS};
use crate::plots::style::{
    note_no_data, text_style, tick_label, title_and_legend, Swatch, BASELINE_COLOR, EXTENDED_COLOR,
};
use crate::plots::timeline::{NARROW_X_LABELS, NARROW_Y_LABELS};
use crate::plots::{narrow, to_string};

/// The binned means are drawn darker than the points they summarise.
const BASELINE_MEAN_COLOR: RGBColor = RGBColor(120, 10, 10);
const FINAL_MEAN_COLOR: RGBColor = RGBColor(8, 48, 107);
const ZERO_LINE_COLOR: RGBColor = RGBColor(120, 120, 120);

/// The value of the curve (`t`, `v`) at time `at`: the sample at that time, else linearly
/// interpolated between its neighbours; NaN outside the curve. `t` is ascending.
fn value_at(t: &[f64], v: &[f64], at: f64) -> f64 {
    let n = t.len().min(v.len());
    let (t, v) = (&t[..n], &v[..n]);
    let k = t.partition_point(|x| *x < at);
    if k < n && t[k] == at {
        return v[k];
    }
    if k == 0 || k >= n {
        return f64::NAN;
    }
    let (t0, t1) = (t[k - 1], t[k]);
    let w = (at - t0) / (t1 - t0);
    v[k - 1] + w * (v[k] - v[k - 1])
}

/// The plottable (velocity, residual) points of all records, thinned.
fn residual_points(curves: &AxisCurves, residual: &[Vec<f64>], max: usize) -> Vec<Point> {
    let points: Vec<Point> = (0..curves.t.len())
        .flat_map(|i| {
            let (vt, v) = (record(&curves.velocity_t, i), record(&curves.velocity, i));
            record(&curves.t, i)
                .iter()
                .zip(record(residual, i))
                .map(move |(&t, &r)| (value_at(vt, v, t), r))
        })
        .filter(|(q_d, r)| plottable(*q_d) && plottable(*r))
        .collect();
    thin_points(points, max)
}

/// The plottable (centre, mean) points of the bins holding samples.
fn binned_line(b: &BinnedMeans) -> Vec<Point> {
    b.centres
        .iter()
        .zip(&b.mean)
        .zip(&b.count)
        .filter(|((c, m), count)| **count > 0 && plottable(**c) && plottable(**m))
        .map(|((c, m), _)| (*c, *m))
        .collect()
}

/// `axis_residual_velocity`: the held-out residual of both models against velocity, as points
/// (each series thinned to about `scatter_max`), with the binned means as lines.
pub(super) fn draw_residual_velocity<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &AxisCurves,
    summary: &Summary,
    scatter_max: usize,
) -> Result<(), String> {
    let rms_of = |r: &[Vec<f64>]| rms(r.iter().flatten()).map(|r| format!("RMS {} N", compact(r)));
    let baseline_name = legend_name("inertia only", &[rms_of(&curves.residual_baseline)]);
    let final_name = legend_name("final model", &[rms_of(&curves.residual_final)]);
    let body = title_and_legend(
        root,
        "Held-out force residual vs velocity, with the mean per velocity bin",
        &[
            (&baseline_name, Swatch::Dot(BASELINE_COLOR)),
            (&final_name, Swatch::Dot(EXTENDED_COLOR)),
            (
                "binned mean, inertia only",
                Swatch::Line(BASELINE_MEAN_COLOR),
            ),
            ("binned mean, final", Swatch::Line(FINAL_MEAN_COLOR)),
        ],
    )?;
    let narrow = narrow(root);
    let scatter_max = if narrow {
        scatter_max.min(NARROW_SCATTER_POINTS)
    } else {
        scatter_max
    };
    let scatter = [
        (
            residual_points(curves, &curves.residual_baseline, scatter_max),
            BASELINE_COLOR,
        ),
        (
            residual_points(curves, &curves.residual_final, scatter_max),
            EXTENDED_COLOR,
        ),
    ];
    let means = [
        (binned_line(&summary.binned[0]), BASELINE_MEAN_COLOR),
        (binned_line(&summary.binned[1]), FINAL_MEAN_COLOR),
    ];
    let all = || scatter.iter().chain(&means).flat_map(|(p, _)| p.iter());
    let x = Extent::of(all().map(|p| p.0));
    let y = Extent::of(all().map(|p| p.1));
    let (x_range, y_range) = (x.padded(0.03), y.padded(0.05));
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), y_range.clone())
        .map_err(to_string)?;
    let (x_span, y_span) = (x_range.end - x_range.start, y_range.end - y_range.start);
    let x_label = |v: &f64| tick_label(*v, x_span);
    let y_label = |v: &f64| tick_label(*v, y_span);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc("velocity q_d (m/s)")
        .y_desc("held-out force residual (N)")
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .label_style(text_style(15.0))
        .axis_desc_style(text_style(17.0))
        .light_line_style(RGBColor(235, 235, 235));
    if narrow {
        mesh.x_labels(NARROW_X_LABELS).y_labels(NARROW_Y_LABELS);
    }
    mesh.draw().map_err(to_string)?;
    if x.is_empty() {
        return note_no_data(&chart.plotting_area().strip_coord_spec());
    }
    draw_zero_lines(&mut chart, &x_range, &y_range)?;
    for (points, color) in &scatter {
        let style = color.mix(0.35).filled();
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 2, style)))
            .map_err(to_string)?;
    }
    for (points, color) in &means {
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(3),
            ))
            .map_err(to_string)?;
        chart
            .draw_series(points.iter().map(|&p| {
                EmptyElement::at(p)
                    + Circle::new((0, 0), 5, color.filled())
                    + Circle::new((0, 0), 5, WHITE.stroke_width(1))
            }))
            .map_err(to_string)?;
    }
    Ok(())
}

/// Thin grey lines at x = 0 and y = 0, where inside the ranges.
fn draw_zero_lines<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x: &Range<f64>,
    y: &Range<f64>,
) -> Result<(), String> {
    let style = ZERO_LINE_COLOR.stroke_width(1);
    if x.contains(&0.0) {
        chart
            .draw_series(LineSeries::new([(0.0, y.start), (0.0, y.end)], style))
            .map_err(to_string)?;
    }
    if y.contains(&0.0) {
        chart
            .draw_series(LineSeries::new([(x.start, 0.0), (x.end, 0.0)], style))
            .map_err(to_string)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::hostile;
    use super::*;

    #[test]
    fn axis_plots_value_at_and_binned_line() {
        let (t, v) = ([0.0, 1.0, 2.0], [10.0, 20.0, 40.0]);
        assert_eq!(value_at(&t, &v, 1.0), 20.0);
        assert_eq!(value_at(&t, &v, 1.5), 30.0);
        assert!(value_at(&t, &v, -1.0).is_nan());
        assert!(value_at(&t, &v, 2.5).is_nan());
        assert!(value_at(&t, &v[..1], 1.0).is_nan());
        assert!(value_at(&[], &[], 0.0).is_nan());
        let line = binned_line(&hostile().1.binned[0]);
        assert_eq!(line, vec![]);
    }
}

//! PLACEHOLDER being written by a helper.
use std::path::{Path, PathBuf};

use sc_core::axis::diagnose::report::AxisReport;
use sc_core::axis::diagnose::AxisCurves;

pub fn write_axis_plots(
    _dir: &Path,
    _curves: &AxisCurves,
    _report: &AxisReport,
) -> Result<Vec<PathBuf>, String> {
    Err("not written yet".into())
}

//! Separable least squares (variable projection, Golub & Pereyra 1973): the equation is linear
//! in the masses and C_d, so for any geometry (r, l) they are solved exactly, and only the
//! nonlinear parameters are searched. Here the search is a deterministic grid over the free
//! nonlinear parameters' domain (l > r enforced), whose best cells seed a local polish.

use rayon::prelude::*;

use super::lsq::solve_linear;
use super::{EquationData, FreeSet, Values};

/// Grid options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VarproOptions {
    /// Grid points per free nonlinear parameter.
    pub grid: usize,
    /// How many of the best grid points are polished.
    pub starts: usize,
}

impl Default for VarproOptions {
    fn default() -> Self {
        VarproOptions {
            grid: 41,
            starts: 3,
        }
    }
}

impl VarproOptions {
    /// Check the options (grid 2..=1000 points per parameter, at least one start).
    pub fn validate(&self) -> Result<(), super::IdentifyError> {
        if !(2..=1000).contains(&self.grid) {
            return Err(super::IdentifyError::Option {
                option: "grid",
                reason: format!("must be 2..=1000 points per parameter, got {}", self.grid),
            });
        }
        if self.starts == 0 {
            return Err(super::IdentifyError::Option {
                option: "starts",
                reason: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// The projected sum of squares at the nonlinear values in `v` (linear ones solved), with the
/// completed values; None for an invalid geometry.
pub fn projected(data: &EquationData, v: &Values, free: &FreeSet) -> Option<(Values, f64)> {
    solve_linear(data, v, &free.linear())
}

/// Evaluate the grid and return the best `starts` points (completed values, projected SSE),
/// best first. Deterministic: the grid is fixed and ties are broken by grid order.
pub fn grid_search(
    data: &EquationData,
    base: &Values,
    free: &FreeSet,
    opts: &VarproOptions,
) -> (Vec<(Values, f64)>, u64) {
    let nl = free.nonlinear();
    let g = opts.grid.max(2);
    // Interior grid (cell centres) so that zero-size geometries are never evaluated.
    let axis = |lo: f64, hi: f64| -> Vec<f64> {
        (0..g)
            .map(|i| lo + (i as f64 + 0.5) / g as f64 * (hi - lo))
            .collect()
    };
    let axes: Vec<Vec<f64>> = nl
        .iter()
        .map(|p| {
            let (lo, hi) = free.bounds[p.index()];
            axis(lo, hi)
        })
        .collect();
    let total: usize = axes.iter().map(Vec::len).product::<usize>().max(1);
    let mut points: Vec<(usize, Values, f64)> = (0..total)
        .into_par_iter()
        .filter_map(|idx| {
            let mut v = *base;
            let mut rest = idx;
            for (p, ax) in nl.iter().zip(&axes) {
                v[p.index()] = ax[rest % ax.len()];
                rest /= ax.len();
            }
            projected(data, &v, free).map(|(v, sse)| (idx, v, sse))
        })
        .collect();
    points.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
    let best = points
        .into_iter()
        .take(opts.starts.max(1))
        .map(|(_, v, sse)| (v, sse))
        .collect();
    (best, total as u64)
}

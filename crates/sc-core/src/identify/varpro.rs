//! Separable least squares (variable projection, Golub & Pereyra 1973): the equation is linear
//! in the masses and C_d, so for any geometry (r, l) they are solved exactly, and only the
//! nonlinear parameters are searched. The search is deterministic: a coarse grid over the free
//! nonlinear parameters' domain (l > r enforced) ranks starting points, and from the best few a
//! Levenberg-Marquardt on the reduced problem (residuals of the projected fit, a function of
//! r and l alone, with the masses re-solved at every point) finds the optimum. A linear
//! parameter the projection drives below zero hands over to a bounded polish of every free
//! parameter.

use rayon::prelude::*;

use super::lsq::solve_linear;
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::DMatrix;

use super::polish::{difference, fd_step, levenberg_marquardt_with, LmOptions};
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
            grid: 10,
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

/// Every point of the grid over the free nonlinear parameters (`g` cell centres per axis,
/// so zero-size geometries are never evaluated), as (index, completed values, projected SSE)
/// for the valid ones, in index order; and the axis lengths. Index `i` has coordinate
/// `i % g` on the first axis, `(i / g) % g` on the second.
fn grid_points(
    data: &EquationData,
    base: &Values,
    free: &FreeSet,
    g: usize,
) -> (Vec<(usize, Values, f64)>, Vec<usize>) {
    let nl = free.nonlinear();
    let g = g.max(2);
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
    let point = |idx: usize| {
        let mut v = *base;
        let mut rest = idx;
        for (p, ax) in nl.iter().zip(&axes) {
            v[p.index()] = ax[rest % ax.len()];
            rest /= ax.len();
        }
        projected(data, &v, free).map(|(v, sse)| (idx, v, sse))
    };
    let points = if crate::parallel::pays(total * data.len()) {
        (0..total).into_par_iter().filter_map(point).collect()
    } else {
        (0..total).filter_map(point).collect()
    };
    (points, axes.iter().map(Vec::len).collect())
}

/// Evaluate the grid and return the best `starts` points (completed values, projected SSE),
/// best first, and the points evaluated. Deterministic: the grid is fixed and ties are
/// broken by grid order.
pub fn grid_search(
    data: &EquationData,
    base: &Values,
    free: &FreeSet,
    opts: &VarproOptions,
) -> (Vec<(Values, f64)>, u64) {
    let (mut points, dims) = grid_points(data, base, free, opts.grid);
    let total = dims.iter().product::<usize>().max(1) as u64;
    points.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
    let best = points
        .into_iter()
        .take(opts.starts.max(1))
        .map(|(_, v, sse)| (v, sse))
        .collect();
    (best, total)
}

/// Evaluate the grid and return its best `starts` local minima (points below each of their
/// up to 3^d - 1 neighbours, an invalid neighbour counting as infinite; ties by grid order),
/// best first, and the points evaluated. Distinct basins, so no two starts descend into the
/// same optimum from adjacent cells.
pub fn grid_minima(
    data: &EquationData,
    base: &Values,
    free: &FreeSet,
    opts: &VarproOptions,
) -> (Vec<(Values, f64)>, u64) {
    let (points, dims) = grid_points(data, base, free, opts.grid);
    let total = dims.iter().product::<usize>().max(1);
    let mut sse = vec![f64::INFINITY; total];
    for (i, _, s) in &points {
        sse[*i] = *s;
    }
    let key = |i: usize| (sse[i], i);
    let below = |a: (f64, usize), b: (f64, usize)| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1);
    let is_minimum = |i: usize| {
        // Walk the offsets {-1, 0, 1}^d around i's multi-index.
        let coords: Vec<usize> = {
            let mut rest = i;
            dims.iter()
                .map(|d| {
                    let c = rest % d;
                    rest /= d;
                    c
                })
                .collect()
        };
        let neighbours = 3usize.pow(dims.len() as u32);
        (0..neighbours).all(|code| {
            let (mut j, mut stride, mut rest, mut inside) = (0usize, 1usize, code, true);
            for (d, c) in dims.iter().zip(&coords) {
                let off = (rest % 3) as isize - 1;
                rest /= 3;
                let cj = *c as isize + off;
                inside &= (0..*d as isize).contains(&cj);
                j += cj.max(0) as usize * stride;
                stride *= d;
            }
            !inside || j == i || below(key(i), key(j))
        })
    };
    let mut minima: Vec<(usize, Values, f64)> = points
        .into_iter()
        .filter(|(i, _, s)| s.is_finite() && is_minimum(*i))
        .collect();
    minima.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
    let best = minima
        .into_iter()
        .take(opts.starts.max(1))
        .map(|(_, v, sse)| (v, sse))
        .collect();
    (best, total as u64)
}

/// The reduced problem's solver settings: convergence on the step and on the undamped
/// Gauss-Newton step's predicted decrease (`gtol`), not on an iteration cap.
const REDUCED_LM: LmOptions = LmOptions {
    max_iter: 100,
    ftol: 1e-12,
    xtol: 1e-10,
    fd_step: 1e-7,
    gtol: 1e-12,
    geodesic: false,
};

/// Samples the coarse grid ranks its points on, at most (a thinned copy of longer data:
/// ranking needs the shape of the landscape, not its last digit).
pub const GRID_SAMPLES: usize = 512;

/// The outcome of [`reduced`]: completed values, the sum of squares, equation-error passes.
#[derive(Debug, Clone, Copy)]
pub struct Reduced {
    /// The six values: the nonlinear ones found, the free linear ones solved at them.
    pub values: Values,
    /// Sum of squared equation errors there, N^2 m^2.
    pub sse: f64,
    /// Passes over the samples (a projection counts two: normal equations and residuals).
    pub evaluations: u64,
}

/// Levenberg-Marquardt on the reduced problem from `v0`: minimise over the free nonlinear
/// parameters (within their bounds) the residuals `y - X(r, l) p(r, l)` with `p` the free
/// linear parameters solved exactly at each point. Its Jacobian (forward differences of the
/// projected residuals) approximates the full Golub-Pereyra one. None when `v0` is not a
/// valid geometry.
pub fn reduced(data: &EquationData, v0: &Values, free: &FreeSet) -> Option<Reduced> {
    let nl = free.nonlinear();
    let lin = free.linear();
    if nl.is_empty() {
        let (values, sse) = solve_linear(data, v0, &lin)?;
        return Some(Reduced {
            values,
            sse,
            evaluations: 1,
        });
    }
    let n = data.len();
    let passes = AtomicU64::new(0);
    let place = |x: &[f64]| {
        let mut v = *v0;
        for (p, x) in nl.iter().zip(x) {
            v[p.index()] = *x;
        }
        v
    };
    let project = |x: &[f64], out: &mut [f64]| -> bool {
        passes.fetch_add(2, Ordering::Relaxed);
        solve_linear(data, &place(x), &lin).is_some_and(|(v, _)| data.residuals(&v, out))
    };
    let x0: Vec<f64> = nl.iter().map(|p| v0[p.index()]).collect();
    let (lower, upper): (Vec<f64>, Vec<f64>) = nl.iter().map(|p| free.bounds[p.index()]).unzip();
    // Forward differences (one projection per column), backward at an upper bound or an
    // infeasible point.
    let jac = |x: &[f64], r: &[f64]| {
        let column = |j: usize| {
            let h = fd_step(REDUCED_LM.fd_step, x[j], lower[j], upper[j]);
            let side = |target: f64| {
                let mut xs = x.to_vec();
                xs[j] = target;
                let mut out = vec![0.0; n];
                (xs[j] != x[j] && project(&xs, &mut out)).then_some((xs[j], out))
            };
            match side((x[j] + h).min(upper[j])) {
                Some(plus) => difference(Some(plus), None, (x[j], r)),
                None => difference(None, side((x[j] - h).max(lower[j])), (x[j], r)),
            }
        };
        let cols: Vec<Vec<f64>> = if crate::parallel::pays(x.len() * n) {
            (0..x.len()).into_par_iter().map(column).collect()
        } else {
            (0..x.len()).map(column).collect()
        };
        DMatrix::from_fn(n, x.len(), |i, j| cols[j][i])
    };
    let res = levenberg_marquardt_with(project, jac, &x0, &lower, &upper, n, &REDUCED_LM)?;
    let (values, sse) = solve_linear(data, &place(&res.x), &lin)?;
    Some(Reduced {
        values,
        sse,
        evaluations: passes.into_inner() + 1,
    })
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::identify::polish::levenberg_marquardt;
    use crate::identify::{values_of, FreeSet};
    use crate::{simulate, Input, Params, SimOptions};

    /// A chirp trace of the paper's mechanism with noise on alpha (so the optimum has a
    /// non-zero residual and is not the truth).
    fn noisy_chirp() -> EquationData {
        let mut tr = simulate(
            &Params::paper(),
            &Input::parse("chirp:amp=0.6,f0=0.2,f1=3", 2.0).unwrap(),
            &SimOptions::default(),
        )
        .unwrap()
        .trace;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for a in tr.alpha.as_mut().unwrap() {
            *a += rng.random_range(-10.0..10.0);
        }
        EquationData::new(&[("chirp", &tr)], &Params::paper()).unwrap()
    }

    /// Variable projection's theorem (Golub & Pereyra 1973): the reduced problem's minimiser,
    /// with the linear parameters solved there, is the full problem's minimiser. Checked
    /// against a Levenberg-Marquardt over all five parameters from the same point.
    #[test]
    fn the_reduced_optimum_is_the_full_one() {
        let data = noisy_chirp();
        let free = FreeSet::paper(false);
        let mut v0 = values_of(&Params::paper());
        v0[3] *= 1.2;
        v0[4] *= 0.85;
        let red = reduced(&data, &v0, &free).unwrap();
        let params = &free.free;
        let x0: Vec<f64> = params.iter().map(|p| red.values[p.index()]).collect();
        let f = |x: &[f64], out: &mut [f64]| {
            let mut v = v0;
            for (p, x) in params.iter().zip(x) {
                v[p.index()] = *x;
            }
            data.residuals(&v, out)
        };
        let (lower, upper) = free.polish_bounds();
        let full =
            levenberg_marquardt(f, &x0, &lower, &upper, data.len(), &LmOptions::default()).unwrap();
        for (i, p) in params.iter().enumerate() {
            let (a, b) = (red.values[p.index()], full.x[i]);
            assert!((a - b).abs() <= 1e-6 * b.abs(), "{}: {a} vs {b}", p.name());
        }
        assert!(
            red.sse <= full.cost * (1.0 + 1e-9),
            "{} vs {}",
            red.sse,
            full.cost
        );
        // Not the truth: the noise moved the optimum, so the comparison is not trivial.
        assert!(
            (red.values[0] / 0.232 - 1.0).abs() > 1e-4,
            "{:?}",
            red.values
        );
    }

    /// Every start of `grid_minima` is below its grid neighbours, the grid's best point is
    /// among them, and they are distinct.
    #[test]
    fn grid_minima_are_local_minima_with_the_best_first() {
        let data = noisy_chirp();
        let free = FreeSet::paper(false);
        let base = values_of(&Params::paper());
        let opts = VarproOptions {
            grid: 12,
            starts: 5,
        };
        let (minima, n) = grid_minima(&data, &base, &free, &opts);
        assert_eq!(n, 144);
        let (best, _) = grid_search(&data, &base, &free, &VarproOptions { starts: 1, ..opts });
        assert_eq!(minima[0].0, best[0].0);
        let h = [0.1 / 12.0, 1.0 / 12.0];
        for (v, sse) in &minima {
            for dr in [-1.0, 0.0, 1.0] {
                for dl in [-1.0, 0.0, 1.0] {
                    let mut w = *v;
                    w[3] += dr * h[0];
                    w[4] += dl * h[1];
                    let inside = (0.0..0.1).contains(&w[3]) && (0.0..1.0).contains(&w[4]);
                    if let (true, Some((_, s))) = (inside, projected(&data, &w, &free)) {
                        assert!(s >= *sse, "neighbour {dr},{dl} of {v:?}: {s} < {sse}");
                    }
                }
            }
        }
        for (i, a) in minima.iter().enumerate() {
            for b in &minima[..i] {
                assert!(a.0[3] != b.0[3] || a.0[4] != b.0[4]);
            }
        }
    }
}

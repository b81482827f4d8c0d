//! A bounded Levenberg-Marquardt least-squares solver (Marquardt 1963, with diagonal scaling)
//! for the local polish after a global search, and for output-error refinement. Jacobians are
//! central differences, their columns evaluated in parallel when they take long enough to pay
//! for the pool ([`crate::parallel::ordered_map`]; deterministic: each column is computed by
//! one thread, and results are collected in order).

use nalgebra::{DMatrix, DVector};

/// Options of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Maximum iterations.
    pub max_iter: usize,
    /// Stop when the relative cost decrease of an accepted step falls below this.
    pub ftol: f64,
    /// Stop when the relative step falls below this.
    pub xtol: f64,
    /// Relative finite-difference step.
    pub fd_step: f64,
    /// When positive, the `ftol`/`xtol` tests stop the solver only if the undamped
    /// Gauss-Newton step at the new point also predicts a relative cost decrease below
    /// this, or is itself below `xtol` relative: a small step taken under heavy damping is
    /// not convergence. 0 turns it off.
    pub gtol: f64,
    /// Geodesic acceleration (Transtrum and Sethna, 2012): each step v gains the second-order
    /// term a / 2, where a solves the same damped system for the residuals' second derivative
    /// along v (one more evaluation per trial step), and a step whose 2 |a| / |v| (in the
    /// scaled coordinates) exceeds [`GEODESIC_RATIO`] is refused like one that raises the
    /// cost. It follows curved valleys that plain Levenberg-Marquardt crawls along: the
    /// multiple-shooting fits of a phase and an amplitude against the masses, for one.
    pub geodesic: bool,
}

/// The largest 2 |a| / |v| of an accelerated step ([`LmOptions::geodesic`]): Transtrum and
/// Sethna's 0.75.
pub const GEODESIC_RATIO: f64 = 0.75;

/// The relative step of the finite difference along v that gives the second derivative.
const GEODESIC_H: f64 = 0.1;

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iter: 100,
            ftol: 1e-15,
            xtol: 1e-13,
            fd_step: 1e-6,
            gtol: 0.0,
            geodesic: false,
        }
    }
}

/// The outcome.
#[derive(Debug, Clone)]
pub struct LmResult {
    /// The estimate.
    pub x: Vec<f64>,
    /// Final sum of squares.
    pub cost: f64,
    /// The residuals at `x`.
    pub residuals: Vec<f64>,
    /// The Jacobian at `x` (rows: residuals, columns: parameters).
    pub jacobian: DMatrix<f64>,
    /// Iterations.
    pub iterations: usize,
    /// Residual-vector evaluations.
    pub evaluations: u64,
}

/// Minimise `sum f(x)_i^2` within `lower <= x <= upper`. `f` writes the residuals into its
/// output slice (of length `n_res`) and returns false where `x` is infeasible.
pub fn levenberg_marquardt<F>(
    f: F,
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    n_res: usize,
    opts: &LmOptions,
) -> Option<LmResult>
where
    F: Fn(&[f64], &mut [f64]) -> bool + Sync,
{
    let jac = |x: &[f64], r: &[f64]| jacobian(&f, x, r, lower, upper, opts.fd_step);
    levenberg_marquardt_with(&f, jac, x0, lower, upper, n_res, opts)
}

/// [`levenberg_marquardt`] with the Jacobian from `jac(x, r(x))` (for problems whose
/// Jacobian has a structure the dense central differences would waste, such as the
/// block-sparse one of multiple shooting, [`super::shooting`]). Each Jacobian is counted as
/// `2 k` evaluations.
pub fn levenberg_marquardt_with<F, J>(
    f: F,
    jac_of: J,
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    n_res: usize,
    opts: &LmOptions,
) -> Option<LmResult>
where
    F: Fn(&[f64], &mut [f64]) -> bool + Sync,
    J: Fn(&[f64], &[f64]) -> DMatrix<f64>,
{
    let k = x0.len();
    let mut evaluations = 0u64;
    let eval = |x: &[f64], evaluations: &mut u64| -> Option<Vec<f64>> {
        let mut r = vec![0.0; n_res];
        *evaluations += 1;
        f(x, &mut r).then_some(r)
    };
    let cost_of = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut x: Vec<f64> = x0
        .iter()
        .zip(lower.iter().zip(upper))
        .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
        .collect();
    let mut r = eval(&x, &mut evaluations)?;
    let mut cost = cost_of(&r);
    let mut mu: f64 = 1e-3;
    let mut iterations = 0;
    let mut jac = jac_of(&x, &r);
    evaluations += 2 * k as u64;
    let mut converging = false;
    while iterations < opts.max_iter {
        iterations += 1;
        let jtr = jac.tr_mul(&DVector::from_column_slice(&r));
        // A parameter held at a bound by the descent direction is out of the step (with
        // `gtol` on, the projected variant; otherwise the step is clamped into the box).
        let held = |i: usize| {
            opts.gtol > 0.0
                && ((x[i] <= lower[i] && jtr[i] > 0.0) || (x[i] >= upper[i] && jtr[i] < 0.0))
        };
        // The step from the SVD of the column-scaled Jacobian (Marquardt's scaling: the
        // damping mu D^2 with D^2 = diag(J^T J) is mu I in scaled coordinates), not from the
        // normal equations, whose condition number is the square of the Jacobian's: in the
        // curved, ill-conditioned valleys of output error the normal equations lose the
        // step's direction to round-off long before the SVD does.
        let root: Vec<f64> = (0..k).map(|i| jac.column(i).norm().max(1e-150)).collect();
        let scaled = DMatrix::from_fn(
            n_res,
            k,
            |i, j| {
                if held(j) {
                    0.0
                } else {
                    jac[(i, j)] / root[j]
                }
            },
        );
        if !r.iter().all(|v| v.is_finite()) {
            break;
        }
        // (Checked: finite input and an iteration cap, or no step.)
        let Ok(svd) = super::lsq::tall_svd(scaled, Some(&r), "the polish's step") else {
            break;
        };
        let (vt, Some(ur)) = (&svd.v_t, svd.ut_r.as_ref()) else {
            break;
        };
        let sigma = &svd.singular_values;
        let smax = sigma.iter().fold(0.0f64, |a, v| a.max(*v));
        let cut = 1e-12 * smax;
        if converging {
            // The decrease an undamped Gauss-Newton step predicts, sum (u_i^T r)^2, and that
            // step's size; near a zero-residual optimum the step predicts removing the whole
            // (tiny) cost, yet a step below `xtol` relative is convergence.
            let pred: f64 = (0..sigma.len())
                .filter(|i| sigma[*i] > cut)
                .map(|i| ur[i] * ur[i])
                .sum();
            let step = (0..k)
                .map(|j| {
                    let z: f64 = (0..sigma.len())
                        .filter(|i| sigma[*i] > cut)
                        .map(|i| vt[(i, j)] * ur[i] / sigma[i])
                        .sum();
                    (z / root[j]).abs() / x[j].abs().max(1e-12)
                })
                .fold(0.0, f64::max);
            if pred <= opts.gtol * cost.max(f64::MIN_POSITIVE) || step <= opts.xtol {
                break;
            }
            converging = false;
            mu = mu.min(1e-3);
        }
        // The damped solve for a right-hand side y, given U^T y: -V diag(s / (s^2 + mu)) U^T y
        // in scaled coordinates, returned unscaled.
        let damped = |uy: &DVector<f64>, mu: f64| -> Vec<f64> {
            (0..k)
                .map(|j| {
                    let z: f64 = (0..sigma.len())
                        .filter(|i| sigma[*i] > cut)
                        .map(|i| vt[(i, j)] * sigma[i] / (sigma[i] * sigma[i] + mu) * uy[i])
                        .sum();
                    -z / root[j]
                })
                .collect()
        };
        let mut accepted = false;
        for _ in 0..30 {
            let step = damped(ur, mu);
            let x_new: Vec<f64> = match opts.geodesic {
                false => (0..k)
                    .map(|i| (x[i] + step[i]).clamp(lower[i], upper[i]))
                    .collect(),
                true => {
                    let inside = |x: &[f64]| (0..k).all(|i| x[i] >= lower[i] && x[i] <= upper[i]);
                    let plain: Vec<f64> = (0..k).map(|i| x[i] + step[i]).collect();
                    let probe: Vec<f64> = (0..k).map(|i| x[i] + GEODESIC_H * step[i]).collect();
                    if !inside(&plain) || !inside(&probe) {
                        // At a bound: the plain step, clamped.
                        (0..k).map(|i| plain[i].clamp(lower[i], upper[i])).collect()
                    } else {
                        // r'' along v = 2/h ((r(x + h v) - r(x)) / h - J v).
                        let Some(r_h) = eval(&probe, &mut evaluations) else {
                            mu *= 10.0;
                            continue;
                        };
                        let jv = &jac * DVector::from_column_slice(&step);
                        let r_vv: Vec<f64> = (0..n_res)
                            .map(|i| 2.0 / GEODESIC_H * ((r_h[i] - r[i]) / GEODESIC_H - jv[i]))
                            .collect();
                        let Some(u_rvv) = svd.ut(&r_vv) else {
                            break;
                        };
                        let acc = damped(&u_rvv, mu);
                        let norm = |v: &[f64]| {
                            (0..k).map(|j| (v[j] * root[j]).powi(2)).sum::<f64>().sqrt()
                        };
                        if 2.0 * norm(&acc) > GEODESIC_RATIO * norm(&step) {
                            mu *= 10.0;
                            continue;
                        }
                        (0..k)
                            .map(|i| (plain[i] + 0.5 * acc[i]).clamp(lower[i], upper[i]))
                            .collect()
                    }
                }
            };
            match eval(&x_new, &mut evaluations) {
                Some(r_new) if cost_of(&r_new) < cost => {
                    let c_new = cost_of(&r_new);
                    let rel_decrease = (cost - c_new) / cost.max(f64::MIN_POSITIVE);
                    let rel_step = (0..k)
                        .map(|i| (x_new[i] - x[i]).abs() / x[i].abs().max(1e-12))
                        .fold(0.0, f64::max);
                    x = x_new;
                    r = r_new;
                    cost = c_new;
                    mu = (mu * 0.3).max(1e-15);
                    accepted = true;
                    if rel_decrease < opts.ftol || rel_step < opts.xtol {
                        if opts.gtol > 0.0 {
                            converging = true;
                        } else {
                            iterations = opts.max_iter;
                        }
                    }
                    break;
                }
                _ => mu *= 10.0,
            }
        }
        if !accepted {
            break;
        }
        jac = jac_of(&x, &r);
        evaluations += 2 * k as u64;
    }
    Some(LmResult {
        x,
        cost,
        residuals: r,
        jacobian: jac,
        iterations,
        evaluations,
    })
}

/// Central-difference Jacobian at `x` with residuals `r0`; one-sided where a bound or an
/// infeasible point is in the way.
pub(crate) fn jacobian<F>(
    f: &F,
    x: &[f64],
    r0: &[f64],
    lower: &[f64],
    upper: &[f64],
    rel: f64,
) -> DMatrix<f64>
where
    F: Fn(&[f64], &mut [f64]) -> bool + Sync,
{
    let (k, n_res) = (x.len(), r0.len());
    let side = |j: usize, target: f64| -> Option<(f64, Vec<f64>)> {
        let mut xs = x.to_vec();
        xs[j] = target;
        let mut r = vec![0.0; n_res];
        (xs[j] != x[j] && f(&xs, &mut r)).then_some((xs[j], r))
    };
    // A column may be a few microseconds of equation error or a whole simulation: the pool
    // only when the columns take long enough to pay for it.
    let cols: Vec<Vec<f64>> = crate::parallel::ordered_map(k, |j| {
        let h = fd_step(rel, x[j], lower[j], upper[j]);
        let plus = side(j, (x[j] + h).min(upper[j]));
        let minus = side(j, (x[j] - h).max(lower[j]));
        difference(plus, minus, (x[j], r0))
    });
    DMatrix::from_fn(n_res, k, |i, j| cols[j][i])
}

/// The finite-difference step of a parameter at `x` within `[lower, upper]`: `rel` times its
/// size, which is |x| or, where that is smaller, 1e-3 of a finite box's width. A box open on
/// one side (the masses and damping are bounded below only) gives no width: its size is
/// |x| (floored at 1e-6), never infinity, which would turn the difference into a secant to
/// the far bound (exact for the equation error, linear in those parameters, but not for the
/// output error).
pub(crate) fn fd_step(rel: f64, x: f64, lower: f64, upper: f64) -> f64 {
    let width = (upper - lower).abs();
    let size = if width.is_finite() {
        x.abs().max(1e-3 * width)
    } else {
        x.abs().max(1e-6)
    };
    rel * size.max(1e-12)
}

/// The difference quotient of residuals from the two sides' (point, residuals) and the
/// centre's: central with both sides, one-sided with one (a bound or an infeasible point in
/// the way), zeros with none.
pub(crate) fn difference(
    plus: Option<(f64, Vec<f64>)>,
    minus: Option<(f64, Vec<f64>)>,
    centre: (f64, &[f64]),
) -> Vec<f64> {
    type Side<'a> = (f64, &'a [f64]);
    let (hi, lo): (Side, Side) = match (&plus, &minus) {
        (Some((xp, rp)), Some((xm, rm))) => ((*xp, rp), (*xm, rm)),
        (Some((xp, rp)), None) => ((*xp, rp), centre),
        (None, Some((xm, rm))) => (centre, (*xm, rm)),
        (None, None) => return vec![0.0; centre.1.len()],
    };
    let d = hi.0 - lo.0;
    hi.1.iter().zip(lo.1).map(|(a, b)| (a - b) / d).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10 (y - x^2), 1 - x), minimum (1, 1).
    #[test]
    fn solves_rosenbrock() {
        let f = |x: &[f64], r: &mut [f64]| {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        };
        let res = levenberg_marquardt(
            f,
            &[-1.2, 1.0],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            2,
            &LmOptions::default(),
        )
        .unwrap();
        assert!(
            (res.x[0] - 1.0).abs() < 1e-8 && (res.x[1] - 1.0).abs() < 1e-8,
            "{:?}",
            res.x
        );
    }

    /// Geodesic acceleration follows a curved valley in far fewer iterations than plain
    /// Levenberg-Marquardt (105 against 504 here), to the same minimum: Rosenbrock's valley
    /// made a hundred times narrower (r = (1000 (y - x^2), 1 - x)). A tall fit of a sine's
    /// amplitude, frequency and phase (the tall-SVD path, U^T applied to the second
    /// derivative) reaches its minimum too.
    #[test]
    fn geodesic_acceleration_follows_a_curved_valley() {
        let narrow = |x: &[f64], r: &mut [f64]| {
            r[0] = 1000.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        };
        let t: Vec<f64> = (0..60).map(|i| 0.2 * i as f64).collect();
        let sine = |x: &[f64], r: &mut [f64]| {
            for (ri, ti) in r.iter_mut().zip(&t) {
                *ri = x[0] * (x[1] * ti + x[2]).sin() - 2.0 * (0.7 * ti + 0.3).sin();
            }
            true
        };
        let run = |geodesic: bool, which: usize| {
            let opts = LmOptions {
                max_iter: 2000,
                ftol: 1e-12,
                xtol: 1e-12,
                gtol: 1e-12,
                geodesic,
                ..LmOptions::default()
            };
            match which {
                0 => levenberg_marquardt(narrow, &[-1.2, 1.0], &[-5.0; 2], &[5.0; 2], 2, &opts),
                _ => levenberg_marquardt(
                    sine,
                    &[1.0, 0.66, 0.0],
                    &[0.0, 0.0, -4.0],
                    &[10.0, 2.0, 4.0],
                    60,
                    &opts,
                ),
            }
            .unwrap()
        };
        for (which, truth) in [(0, vec![1.0, 1.0]), (1, vec![2.0, 0.7, 0.3])] {
            let (plain, fast) = (run(false, which), run(true, which));
            for res in [&plain, &fast] {
                for (x, t) in res.x.iter().zip(&truth) {
                    assert!((x - t).abs() < 1e-7, "{which}: {:?}", res.x);
                }
            }
            // (On the sine, from a start in its basin, both take about ten.)
            assert!(
                which == 1 || 2 * fast.iterations <= plain.iterations,
                "{which}: {} against {}",
                fast.iterations,
                plain.iterations
            );
        }
    }

    /// A parameter bounded below only (as the masses are) gets a true derivative, not the
    /// secant to its bound: r = x^2 at x = 1 has dr/dx = 2 (the secant to 0 gives 1).
    #[test]
    fn one_sided_box_gives_a_derivative_not_a_secant() {
        let f = |x: &[f64], r: &mut [f64]| {
            r[0] = x[0] * x[0];
            true
        };
        for (lo, hi) in [(0.0, f64::INFINITY), (f64::NEG_INFINITY, 5.0), (0.0, 5.0)] {
            let j = jacobian(&f, &[1.0], &[1.0], &[lo], &[hi], 1e-6);
            assert!((j[(0, 0)] - 2.0).abs() < 1e-6, "{lo}..{hi}: {}", j[(0, 0)]);
        }
        assert!(fd_step(1e-6, 0.0, 0.0, f64::INFINITY) > 0.0);
        assert!(fd_step(1e-6, 0.0, 0.0, f64::INFINITY).is_finite());
    }

    #[test]
    fn respects_bounds() {
        let f = |x: &[f64], r: &mut [f64]| {
            r[0] = x[0] - 3.0;
            true
        };
        let res =
            levenberg_marquardt(f, &[0.0], &[-1.0], &[1.0], 1, &LmOptions::default()).unwrap();
        assert_eq!(res.x[0], 1.0);
    }
}
